"""The simulated climb: both runs share their errors, the corrected run localises from rendered
pixels only (a blinded camera makes it dead-reckon), the outputs are readable."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from bimclimb.cli import main
from bimclimb.simulate import SimSettings, simulate

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "facade_ifc4_m.ifc"


def run(args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def climb(tmp_path_factory):
    """A marker grid on two panels of the sample façade, compiled, and a short plan across them."""
    from bimclimb.compiler.pipeline import compile_model

    d = tmp_path_factory.mktemp("sim")
    walls = compile_model(SAMPLE).map.walls
    guids = ",".join(walls[i].guid for i in (11, 3))
    res = run(["markers", "place", SAMPLE, "-o", d / "f.ifc", "--spacing", "0.3", "--dictionary", "DICT_4X4_250",
               "--walls", guids, "-q"])
    assert res.exit_code == 0, res.output
    assert run(["compile", d / "f.ifc", "-o", d / "f.map.json", "-q"]).exit_code == 0
    res = run(["plan", d / "f.map.json", "--start", "11:0.3,0.4", "--goal", "3:0.6,1.2", "-o", d / "p.json", "-q"])
    assert res.exit_code == 0, res.output
    from bimclimb.io import read_map
    from bimclimb.plan import read_plan

    return d, read_map(d / "f.map.json"), read_plan(d / "p.json")


FAST = SimSettings.model_validate({"render": {"supersample": 1}, "save_images": False})


def test_corrected_climb_tracks_the_plan(climb):
    _, m, plan = climb
    a, b, _s, sim = simulate(m, plan, settings=FAST, seed=1)
    assert len(a.rows) == len(b.rows) == len(plan.steps) + 1
    # the same initial placement error in both runs (the same draws)
    assert a.rows[0]["actual"] == b.rows[0]["actual"] and a.rows[0]["deviation_mm"] > 0
    da, db = a.deviations_mm()[1:], b.deviations_mm()[1:]
    assert da[-1] > 60                                  # open loop drifts
    assert db.max() < 20                                # closed loop stays on the plan
    # localisation scored against the simulated truth (never used by the controller)
    fixes = [o for o in b.observations if o.ok]
    assert len(fixes) >= len(plan.steps)
    assert max(o.error_mm for o in fixes) < 15
    # every actual foothold: the cup lies on the as-built glass (shapely), on its wall's plane
    for r in b.rows[1:]:
        assert r["on_glass"] is True
        w = sim.world.walls[r["wall_id"]]
        off = (np.asarray(r["actual"]) - np.asarray(w.polygon[0])) @ np.asarray(w.normal)
        assert abs(off) < 1e-6


def test_blind_camera_means_dead_reckoning(climb, monkeypatch):
    """No shortcut through the true pose: with every rendered image blank, nothing is localised
    and the corrected run can only dead-reckon."""
    from bimclimb import render

    _, m, plan = climb
    real = render.render_view

    def blank(*args, **kwargs):
        img, truth = real(*args, **kwargs)
        return np.full_like(img, 40), truth

    monkeypatch.setattr(render, "render_view", blank)
    a, b, s, _ = simulate(m, plan, settings=FAST, seed=1)
    assert not any(o.ok for o in b.observations)
    assert all(r["base_source"] in ("plan", "dead-reckoning") for r in b.rows[1:])
    assert b.deviations_mm()[-1] > 0.5 * a.deviations_mm()[-1]
    assert any("dead reckoning" in msg for msg in s["messages"])


def test_cli_writes_every_output(climb, tmp_path):
    d, m, plan = climb
    out = tmp_path / "run"
    res = run(["simulate", d / "f.map.json", "--plan", d / "p.json", "--seed", "2", "-o", out,
               "--set", "render.supersample=1"])
    assert res.exit_code == 0, res.output
    assert "reduction: mean" in res.output
    doc = json.loads((out / "run.json").read_text())
    assert doc["seed"] == 2 and set(doc["runs"]) == {"uncorrected", "corrected"}
    rows = list(csv.DictReader((out / "footholds.csv").open()))
    assert len(rows) == 2 * (len(plan.steps) + 1)
    dev = {(r["run"], int(r["step"])): float(r["deviation_mm"]) for r in rows}
    for r in doc["runs"]["corrected"]:       # CSV and JSON agree, and the deviation is |actual - planned|
        assert dev[("corrected", r["step"])] == pytest.approx(r["deviation_mm"])
        assert r["deviation_mm"] == pytest.approx(1000 * np.linalg.norm(np.subtract(r["actual"], r["planned"])), abs=2e-3)
    s = doc["summary"]
    mo = np.mean([r["deviation_mm"] for r in doc["runs"]["uncorrected"][1:]][-6:])
    assert s["uncorrected"]["final_six_mean_mm"] == pytest.approx(mo, abs=1e-3)
    import cv2

    png = cv2.imread(str(out / "deviation.png"))
    assert png is not None and png.shape[1] > 400
    images = [o["image"] for o in doc["observations"] if o["image"]]
    assert images and all((out / p).is_file() for p in images)
    assert cv2.imread(str(out / images[0]), cv2.IMREAD_UNCHANGED).shape == (480, 640)
    # MCAP: map, scene, both runs' module frames over time
    from mcap.reader import make_reader

    topics, _children = {}, set()
    with open(out / "climb.mcap", "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            topics[channel.topic] = topics.get(channel.topic, 0) + 1
    assert {"/bimclimb/map", "/bimclimb/scene", "/tf", "/bimclimb/sim/scene"} <= set(topics)
    assert topics["/tf"] > 2 * len(plan.steps)
    from bimclimb.mcap_export import read_map_from_mcap

    assert len(read_map_from_mcap(out / "climb.mcap").walls) == len(m.walls)
    # the poses files are what `bimclimb view --poses` reads
    from bimclimb.preview import read_poses

    assert len(read_poses(out / "poses_corrected.jsonl")) == len(plan.steps)


def test_cli_bad_input(climb, tmp_path):
    d, _m, _plan = climb
    other = json.loads((d / "p.json").read_text())
    other["map_source"] = "x.ifc sha256:" + "0" * 64
    (tmp_path / "other.json").write_text(json.dumps(other))
    res = run(["simulate", d / "f.map.json", "--plan", tmp_path / "other.json", "-o", tmp_path / "r"])
    assert res.exit_code == 1 and res.output.startswith("bimclimb: error: ") and "another map" in res.output
    assert not (tmp_path / "r").exists()
    (tmp_path / "bad.yaml").write_text("errors:\n  initial_yaw_deg: -1\n")
    res = run(["simulate", d / "f.map.json", "--plan", d / "p.json", "--config", tmp_path / "bad.yaml", "-o", tmp_path / "r"])
    assert res.exit_code == 1 and "errors.initial_yaw_deg" in res.output


def test_settings_schema_file_is_current():
    from bimclimb.simulate.model import settings_json_schema_text

    path = Path(__file__).resolve().parents[1] / "schemas" / "sim-settings.schema.json"
    assert path.read_text() == settings_json_schema_text(), "schemas/ is stale: run `make schema`"


def test_sample_settings_file_is_the_defaults():
    """samples/sim.yaml spells out every default (and validates)."""
    from bimclimb.simulate.model import load_settings

    sample = Path(__file__).resolve().parents[1] / "samples" / "sim.yaml"
    assert load_settings(sample) == SimSettings()
    assert load_settings(None, {"errors.initial_yaw_deg": 2.0}).errors.initial_yaw_deg == 2.0


def test_turned_look_poses_keep_the_cup_over_the_foothold(climb):
    # the fallback above the corrected foothold turns the module about its normal: the cup stays
    # at the observation point, the camera (off the cup's axis) moves to another patch of glass
    from bimclimb.kernels.se3 import invert
    from bimclimb.robot import load_robot
    from bimclimb.simulate.climb import Simulation

    _, m, plan = climb
    robot = load_robot()
    sim = Simulation(m, plan, robot, FAST, seed=0)
    T = np.array(plan.footholds[1].T_world_foothold)
    above = sim.above(T, FAST.observe_offset)
    c_end = invert(np.asarray(robot.modules.A.T_camera_end, float))[:3, 3]    # camera centre in the end frame
    cams = []
    for Tt in sim.turned(T):
        assert np.allclose(Tt[:3, 3], above[:3, 3], atol=1e-12) and np.allclose(Tt[:3, 2], T[:3, 2], atol=1e-12)
        cams.append(Tt[:3, :3] @ c_end + Tt[:3, 3])
    cam0 = above[:3, :3] @ c_end + above[:3, 3]
    off = np.hypot(*c_end[:2])
    # turned by +-90 and 180 degrees: the camera sits sqrt(2) r and 2 r from where it was
    assert np.allclose([np.linalg.norm(c - cam0) for c in cams], [np.sqrt(2) * off, np.sqrt(2) * off, 2 * off])
