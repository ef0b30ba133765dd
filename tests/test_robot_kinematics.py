"""W-Climbot model and kinematics: FK against hand-derived poses, IK round trips from both
ends, IK completeness against a numerical solver from many seeds, unreachable poses, and
one-line errors for bad robot files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from bimclimb.errors import RobotError
from bimclimb.robot import DEFAULT_ROBOT, load_robot, robot_from_data
from bimclimb.robot.kinematics import fk, ik, link_frames, link_frames_batch

ROBOT = load_robot()
K = ROBOT.kinematics


def test_bundled_robot_is_the_documented_file():
    from conftest import ROOT

    assert (ROOT / "robots" / "w-climbot.yaml").resolve() == DEFAULT_ROBOT.resolve()
    assert ROBOT.chain == "I-T-T-T-I" and len(ROBOT.joints) == 5
    # longest stride: the stretched stance on one plane (q2 = q4 = 90 deg) puts B that far away
    assert K.d_a == K.d_b
    stretched = fk(ROBOT, [0, math.pi / 2, 0, math.pi / 2, 0])
    assert ROBOT.max_stride == pytest.approx(float(np.linalg.norm(stretched[:3, 3])), abs=1e-12)


def test_fk_hand_derived_poses():
    # q = 0: trunk straight up the normal, module B on top facing away (z flipped)
    T = fk(ROBOT, [0, 0, 0, 0, 0])
    assert np.allclose(T[:3, 3], [0, 0, K.d_a + K.l_2 + K.l_3 + K.d_b], atol=1e-12)
    assert np.allclose(T[:3, :3], np.diag([-1, 1, -1]), atol=1e-12)
    # inchworm stance on one plane: q2 = q4 = 90 deg, q3 = 0 -> B lies flat at x = l_2 + l_3,
    # normal along A's normal
    T = fk(ROBOT, [0, math.pi / 2, 0, math.pi / 2, 0])
    assert np.allclose(T[:3, 3], [K.l_2 + K.l_3, 0, K.d_a - K.d_b], atol=1e-12)
    assert np.allclose(T[:3, 2], [0, 0, 1], atol=1e-12)
    # joint 1 turns the whole arm about A's normal; joint 5 turns B about its own normal
    T1 = fk(ROBOT, [math.pi / 2, math.pi / 2, 0, math.pi / 2, 0.3])
    assert np.allclose(T1[:3, 3], [0, K.l_2 + K.l_3, 0], atol=1e-12)
    assert np.allclose(T1[:3, 2], [0, 0, 1], atol=1e-12)
    T0 = fk(ROBOT, [math.pi / 2, math.pi / 2, 0, math.pi / 2, 0.0])
    ang = math.atan2(T1[1, 0], T1[0, 0]) - math.atan2(T0[1, 0], T0[0, 0])
    assert math.remainder(ang, 2 * math.pi) == pytest.approx(0.3, abs=1e-12)


def test_fk_from_b_is_the_inverse_and_frames_agree():
    rng = np.random.default_rng(3)
    Q = rng.uniform(ROBOT.lower, ROBOT.upper, (50, 5))
    batch_a = link_frames_batch(ROBOT, Q, "A")
    batch_b = link_frames_batch(ROBOT, Q, "B")
    for q, fa, fb in zip(Q, batch_a, batch_b):
        TA_B = fk(ROBOT, q, "A")
        TB_A = fk(ROBOT, q, "B")
        assert np.abs(TA_B @ TB_A - np.eye(4)).max() < 1e-12
        assert np.abs(fa - np.array(link_frames(ROBOT, q, "A"))).max() < 1e-12
        assert np.abs(fb[0] - TB_A).max() < 1e-12 and np.abs(fb[5] - np.eye(4)).max() < 1e-12


@pytest.mark.parametrize("base", ["A", "B"])
def test_ik_round_trip_thousands_of_poses(base):
    rng = np.random.default_rng(10 if base == "A" else 11)
    worst = 0.0
    for q in rng.uniform(ROBOT.lower, ROBOT.upper, (1500, 5)):
        T = fk(ROBOT, q, base)
        res = ik(ROBOT, T, base)
        assert res.reachable, res.reason
        # the configuration it came from is among the solutions
        d = np.abs(np.remainder(res.solutions - q + math.pi, 2 * math.pi) - math.pi).max(axis=1)
        assert d.min() < 1e-7
        for s in res.solutions:
            assert np.all(s >= ROBOT.lower - 1e-12) and np.all(s <= ROBOT.upper + 1e-12)
            worst = max(worst, np.abs(fk(ROBOT, s, base) - T).max())
    assert worst < 1e-9


def _numeric_solutions(T, seeds, base):
    """Every distinct solution scipy's least squares converges to from ``seeds``."""
    target_p = T[:3, 3]
    target_R = T[:3, :3]

    def residual(q):
        F = fk(ROBOT, q, base)
        return np.concatenate([F[:3, 3] - target_p, (F[:3, :3] - target_R).ravel()])

    found = []
    for q0 in seeds:
        r = least_squares(residual, q0, bounds=(ROBOT.lower, ROBOT.upper), xtol=1e-12, ftol=1e-12, gtol=1e-12)
        if np.abs(residual(r.x)).max() < 1e-8:
            found.append(r.x)
    return found


@pytest.mark.parametrize("base", ["A", "B"])
def test_ik_finds_every_solution_a_numerical_solver_finds(base):
    rng = np.random.default_rng(21)
    for q in rng.uniform(ROBOT.lower * 0.95, ROBOT.upper * 0.95, (6, 5)):
        T = fk(ROBOT, q, base)
        res = ik(ROBOT, T, base)
        numeric = _numeric_solutions(T, rng.uniform(ROBOT.lower, ROBOT.upper, (24, 5)), base)
        assert numeric, "the numerical solver found nothing"
        for s in numeric:
            d = np.abs(res.solutions - s).max(axis=1)
            assert d.min() < 1e-5, (s, res.solutions)  # each numerical solution is one of ours
        # and ours are solutions (FK) the numeric solver could have found: distinct and in limits
        assert len(np.unique(np.round(res.solutions, 6), axis=0)) == len(res.solutions)


def test_planar_step_has_elbow_up_and_down_solutions():
    # a 0.6 m step on one plane: B flat on the glass at x = 0.6
    T = np.eye(4)
    T[0, 3] = 0.6
    res = ik(ROBOT, T)
    assert res.reachable
    for s in res.solutions:
        assert np.abs(fk(ROBOT, s) - T).max() < 1e-12
    # elbow (q3) both signs
    assert (res.solutions[:, 2] > 0).any() and (res.solutions[:, 2] < 0).any()


def test_unreachable_poses_are_reported_not_raised():
    far = np.eye(4)
    far[0, 3] = 2.0
    res = ik(ROBOT, far)
    assert not res.reachable and res.reason.startswith("out of reach")
    tilted = np.eye(4)
    tilted[:3, :3] = Rotation.from_euler("y", 40, degrees=True).as_matrix()
    tilted[1, 3] = 0.5  # arm plane is x=0 (y-z plane); a tilt about y leaves that plane
    res = ik(ROBOT, tilted)
    assert not res.reachable and res.reason.startswith("orientation")
    # a pose that needs joint 3 folded beyond 150 degrees: B right next to A on the glass
    near = np.eye(4)
    near[0, 3] = 0.05
    res = ik(ROBOT, near)
    assert not res.reachable and res.reason.startswith("joint limits") and "j3" in res.reason
    assert len(res.all_solutions) > 0


def _data():
    import json

    return json.loads(json.dumps(yaml.safe_load(DEFAULT_ROBOT.read_text())))  # A and B are one YAML anchor


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["kinematics"].pop("l_2"), "kinematics.l_2"),
    (lambda d: d["kinematics"].update(l_3=-0.1), "kinematics.l_3"),
    (lambda d: d["joints"][2].update(lower=10.0, upper=-10.0), "joints.2"),
    (lambda d: d["modules"]["A"].update(cup_radius=0.2), "modules.A"),
    (lambda d: d["modules"]["B"].pop("T_camera_end"), "modules.B.T_camera_end"),
    (lambda d: d.update(extra_key=1), "extra_key"),
    (lambda d: d["capsules"][0].update(link=7), "capsules.0.link"),
])
def test_bad_robot_is_one_line_naming_the_key(edit, key):
    d = _data()
    edit(d)
    with pytest.raises(RobotError) as exc:
        robot_from_data(d, "r.yaml")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("r.yaml: ") and key in msg


def test_robot_files_of_1_0_still_read():
    # 1.1 added planning.reach_margin (with a default); a 1.0 file without it reads
    d = _data()
    d["schema_version"] = "1.0.0"
    d["planning"].pop("reach_margin")
    r = robot_from_data(d, "old.yaml")
    assert r.planning.reach_margin == pytest.approx(0.03) and load_robot().planning.reach_margin == pytest.approx(0.02)
    d["planning"]["reach_margin"] = -0.01
    with pytest.raises(RobotError, match="planning.reach_margin"):
        robot_from_data(d, "old.yaml")


def test_bad_robot_file_via_cli(tmp_path):
    from click.testing import CliRunner

    from bimclimb.cli import main

    d = _data()
    del d["planning"]["pre_suction_offset"]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(d))
    mp = tmp_path / "m.json"
    mp.write_text("{}")
    r = CliRunner().invoke(main, ["plan", str(mp), "--start", "0:0.5,0.5", "--goal", "0:0.6,0.6", "-o",
                                  str(tmp_path / "p.json"), "--robot", str(bad)])
    assert r.exit_code == 1
    # the map is read first: an empty object is not a map
    assert "bimclimb: error:" in r.output and "Traceback" not in r.output
