"""Sample inputs of the localisation half of the walkthrough (README): a camera calibration in
both dialects bimclimb reads, a hand-eye calibration, camera poses in front of the sample
façade's markers, and the plan of a climb on its walls.  Deterministic (no randomness, fixed
numbers), written by ``make samples`` beside the IFC models."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..camera import Camera, write_camera, write_hand_eye
from ..render import view_from
from .truth import load_truth, truth_path

#: the suction-module camera of the walkthrough: 1280x720, f ~ 900 px, mild barrel distortion
CAMERA = Camera(np.array([[902.3, 0.0, 641.2], [0.0, 899.1, 358.7], [0.0, 0.0, 1.0]]),
                np.array([-0.05, 0.03, 3e-4, -2e-4, 0.0]), 1280, 720, name="suction_module_camera")

#: (marker id, distance m, off-axis deg, azimuth deg, roll deg) of each sample view
VIEWS = ((0, 0.18, 0.0, 0.0, 0.0), (1, 0.15, 12.0, 40.0, 10.0), (2, 0.22, 20.0, 200.0, -15.0),
         (10, 0.20, 8.0, 90.0, 0.0), (20, 0.25, 15.0, 300.0, 30.0), (22, 0.17, 5.0, 120.0, -5.0))


def hand_eye() -> np.ndarray:
    """``T_camera_end``: the suction cup's centre 60 mm below and 90 mm ahead of the camera,
    the camera tilted 10 degrees about its x axis and 5 about its z axis."""
    rx, rz = math.radians(10.0), math.radians(5.0)
    Rx = np.array([[1, 0, 0], [0, math.cos(rx), -math.sin(rx)], [0, math.sin(rx), math.cos(rx)]])
    Rz = np.array([[math.cos(rz), -math.sin(rz), 0], [math.sin(rz), math.cos(rz), 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Rx
    T[:3, 3] = [0.0, 0.060, 0.090]
    return T


def sample_poses(truth: dict) -> list[dict]:
    """Camera poses (``{"name", "T_world_camera"}``) looking at markers of the façade."""
    by_id = {m["id"]: m for m in truth["markers"]}
    poses = []
    for i, (marker_id, distance, off, az, roll) in enumerate(VIEWS):
        T = view_from(by_id[marker_id]["T_world_marker"], distance, off, az, roll)
        poses.append({"name": f"view_{i:04d}", "T_world_camera": np.round(T, 12).tolist()})
    return poses


#: the sample climb: from wall 11 to wall 2 of the compiled facade_ifc4_m.ifc (WALL:u,v, metres
#: on the wall seen from its climbing side; see ``bimclimb plan --help``)
PLAN_START, PLAN_GOAL = "11:0.3,0.4", "2:0.6,0.75"


def sample_plan_json(climbing_map) -> str:
    """The PLAN.json ``bimclimb plan`` writes for the sample climb with the bundled W-Climbot
    (its report's planning time set to 0 and every number rounded to 1e-9, so the file is the
    same on every machine)."""
    from ..plan import Plan
    from ..plan import plan as make_plan

    p = make_plan(climbing_map, PLAN_START, PLAN_GOAL)
    data = _rounded(p.model_copy(update={"report": p.report.model_copy(update={"seconds": 0.0})}).model_dump(mode="json"))
    return Plan.model_validate(data).to_json()


def _rounded(value, digits: int = 9):
    if isinstance(value, float):
        return round(value, digits) + 0.0  # + 0.0: no negative zero
    if isinstance(value, list):
        return [_rounded(v, digits) for v in value]
    if isinstance(value, dict):
        return {k: _rounded(v, digits) for k, v in value.items()}
    return value


def write_localization_samples(out_dir: str | Path, facade_ifc: str | Path) -> list[Path]:
    """Write camera.yaml (OpenCV FileStorage), camera_info.yaml (ROS), camchain.yaml (Kalibr),
    hand_eye.yaml, poses.json and plan.json (planned by ``bimclimb plan``) into ``out_dir``;
    poses and plan follow ``facade_ifc``."""
    from ..compiler.pipeline import compile_model

    out = Path(out_dir)
    paths = [out / "camera.yaml", out / "camera_info.yaml", out / "hand_eye.yaml", out / "poses.json", out / "plan.json",
             out / "camchain.yaml"]
    write_camera(paths[0], CAMERA, dialect="opencv")
    write_camera(paths[1], CAMERA, dialect="ros")
    write_camera(paths[5], CAMERA, dialect="kalibr")
    write_hand_eye(paths[2], hand_eye())
    truth = load_truth(truth_path(facade_ifc))
    paths[3].write_text(json.dumps(sample_poses(truth), indent=1) + "\n")
    paths[4].write_text(sample_plan_json(compile_model(facade_ifc).map))
    return paths
