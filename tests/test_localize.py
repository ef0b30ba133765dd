"""Localisation (bimclimb.localize) and `bimclimb localize`, on rendered views."""

from __future__ import annotations

import json
import math
import re

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from bimclimb.camera import Camera, write_camera, write_hand_eye
from bimclimb.cli import main
from bimclimb.errors import InputError
from bimclimb.io import write_map
from bimclimb.kernels.se3 import invert
from bimclimb.localize import Localizer, name_time, refine_edges, tum_line, tum_text
from bimclimb.localize.pose import ippe_square
from bimclimb.render import RenderOptions, look_at, marker_frame, render_view, synthetic_map, view_from

K = np.array([[902.3, 0.0, 641.2], [0.0, 899.1, 358.7], [0.0, 0.0, 1.0]])
CAM = Camera(K, [-0.05, 0.03, 3e-4, -2e-4, 0.0], 1280, 720)
# a marker far from the origin, as on a real façade (numbers ~100 m)
T_WM = marker_frame([105.31, 48.22, 4.30], [0.4226, -0.9063, 0.0], [0.9063, 0.4226, 0.0])
MAP = synthetic_map([{"id": 7, "T_world_marker": T_WM}])
T_CE = np.eye(4)
T_CE[:3, :3] = cv2.Rodrigues(np.array([0.17, 0.0, 0.09]))[0]
T_CE[:3, 3] = [0.0, 0.06, 0.09]  # the suction cup 60 mm below, 90 mm ahead of the camera


def rot_deg(A, B) -> float:
    c = (np.trace(A[:3, :3].T @ B[:3, :3]) - 1) / 2
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def pos_mm(A, B) -> float:
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3])) * 1000


CLEAN_VIEWS = [(0.12, 0.0, 0.0, 0.0, (0, 0)), (0.17, 20.0, 60.0, 30.0, (180, -90)),
               (0.22, 30.0, 200.0, -70.0, (-250, 120)), (0.17, 10.0, 300.0, 150.0, (60, 40))]


@pytest.fixture(scope="module")
def clean_views():
    out = []
    for i, (d, off, az, roll, aim) in enumerate(CLEAN_VIEWS):
        T = view_from(T_WM, d, off, az, roll, aim, CAM)
        img, truth = render_view(MAP, CAM, T, RenderOptions(supersample=3, blur_sigma=0.5, noise_sigma=1.0, seed=i))
        out.append((T, img, truth))
    return out


# ------------------------------------------------------------------------------------------
# accuracy
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["fused", "nearest"])
def test_clean_views_accuracy_and_hand_eye(clean_views, method):
    loc = Localizer(MAP, CAM, T_CE, method=method)
    for T, img, _ in clean_views:
        rec = loc.locate(img, "view")
        assert rec.ok, rec.reason
        assert rec.marker_ids == [7] and rec.rejected == []
        assert pos_mm(rec.T_world_camera, T) < 0.35  # measured: 0.11 mm at worst
        assert rot_deg(rec.T_world_camera, T) < 0.3
        truth_end = T @ T_CE  # eq. 14 with a non-identity hand-eye
        assert pos_mm(rec.T_world_end, truth_end) < 0.2  # measured: 0.058 mm at worst
        np.testing.assert_allclose(rec.T_world_end, rec.T_world_camera @ T_CE, atol=1e-12)
        assert rec.reprojection_error_px < 0.2
        cov = rec.covariance
        assert cov.shape == (6, 6) and np.allclose(cov, cov.T) and np.linalg.eigvalsh(cov).min() > -1e-15
        assert 0 < rec.sigma_position_m * 1000 < 3.0


def test_edge_refinement_beats_the_detector_corners(clean_views):
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                  cv2.aruco.DetectorParameters())
    for _, img, truth in clean_views:
        corners, _, _ = det.detectMarkers(img)
        raw = corners[0][0].astype(np.float64)
        expected = np.array(truth["markers"][0]["corners_px"])
        fit = refine_edges(img, raw, CAM, 6)
        assert fit.ok
        assert np.abs(fit.pixels - expected).max() < 0.1
        assert np.abs(fit.pixels - expected).max() < 0.5 * np.abs(raw - expected).max()


def test_hard_view_with_motion_blur_and_noise():
    T = view_from(T_WM, 0.22, 55.0, 30.0, 20.0, (100, 50), CAM)
    opts = RenderOptions(supersample=3, blur_sigma=1.0, motion_length=7.0, motion_angle=35.0, gain=0.4,
                         noise_sigma=4.0, seed=11)
    img, _ = render_view(MAP, CAM, T, opts)
    rec = Localizer(MAP, CAM, T_CE).locate(img)
    assert rec.ok and pos_mm(rec.T_world_end, T @ T_CE) < 0.5  # measured: 0.16 mm


# ------------------------------------------------------------------------------------------
# several markers, ambiguity, map validation
# ------------------------------------------------------------------------------------------
O = np.array([50.0, 20.0, 3.0])
N = np.array([0.0, -1.0, 0.0])
X = np.array([1.0, 0.0, 0.0])


def test_fused_uses_every_marker_and_beats_nearest():
    specs = [{"id": 3, "T_world_marker": marker_frame(O, N, X)},
             {"id": 4, "T_world_marker": marker_frame(O + [0.25, 0, 0], N, X)},
             {"id": 5, "T_world_marker": marker_frame(O + [0.0, 0, 0.2], N, X), "size": 0.06,
              "dictionary": "DICT_5X5_100"},
             {"id": 6, "T_world_marker": marker_frame(O + [0.25, 0, 0.2], N, X), "size": 0.06,
              "dictionary": "DICT_5X5_100"}]
    cmap = synthetic_map(specs)
    centre = marker_frame(O + [0.125, 0, 0.1], N, X)
    errs = {"fused": [], "nearest": []}
    for i, (d, off, az) in enumerate([(0.7, 5.0, 20.0), (0.8, 20.0, 150.0), (0.65, 12.0, 270.0)]):
        T = view_from(centre, d, off, az, 0.0, (0, 0), CAM)
        img, truth = render_view(cmap, CAM, T, RenderOptions(supersample=2, noise_sigma=1.5, blur_sigma=0.6, seed=i))
        assert len(truth["visible_ids"]) == 4
        fused = Localizer(cmap, CAM).locate(img)
        assert fused.ok and sorted(fused.marker_ids) == [3, 4, 5, 6]
        assert {m["dictionary"] for m in fused.markers} == {"DICT_4X4_50", "DICT_5X5_100"}
        errs["fused"].append(pos_mm(fused.T_world_camera, T))
        nearest = Localizer(cmap, CAM, method="nearest").locate(img)
        assert len(nearest.marker_ids) <= 1
        errs["nearest"].append(pos_mm(nearest.T_world_camera, T) if nearest.ok else float("inf"))
    assert max(errs["fused"]) < 0.6  # measured: 0.20 mm at worst
    assert np.mean(errs["fused"]) < 0.5 * np.mean(errs["nearest"])


def test_ippe_ambiguity_resolved():
    """Near-frontal small marker, OpenCV's sub-pixel corners: IPPE's first solution is the
    flipped one; polishing both and keeping the better gets the right one."""
    A = marker_frame(O, N, X)
    cmap = synthetic_map([{"id": 3, "T_world_marker": A, "size": 0.05}])
    rng = np.random.default_rng(3)
    T = view_from(A, 0.3, rng.uniform(0, 3), rng.uniform(0, 360), rng.uniform(-180, 180), (0, 0), CAM)
    img, _ = render_view(cmap, CAM, T, RenderOptions(supersample=2, noise_sigma=2, seed=3, blur_sigma=0.8))
    bare = Localizer(cmap, CAM, method="nearest", refine="subpix", polish=False).locate(img)
    assert rot_deg(bare.T_world_camera, T) > 2.5  # the wrong one of the pair
    picked = Localizer(cmap, CAM, method="nearest", refine="subpix").locate(img)
    assert rot_deg(picked.T_world_camera, T) < 0.5
    assert rot_deg(Localizer(cmap, CAM).locate(img).T_world_camera, T) < 0.5


def test_lone_far_marker_ambiguity_needs_a_second_marker_or_a_prior():
    A = marker_frame(O, N, X)
    B = marker_frame(O + [0.30, 0, 0], N, X)
    one = synthetic_map([{"id": 3, "T_world_marker": A}])
    two = synthetic_map([{"id": 3, "T_world_marker": A},
                         {"id": 12, "T_world_marker": B, "size": 0.06, "dictionary": "DICT_5X5_100"}])
    T = view_from(A, 0.6, 4.0, 40.0, 0.0, (-120, 0), CAM)
    img, _ = render_view(two, CAM, T, RenderOptions(supersample=2, noise_sigma=1.5, seed=1, blur_sigma=0.6))
    lone = Localizer(one, CAM, method="nearest").locate(img)
    assert not lone.ok and "ambiguous" in lone.reason
    assert lone.rejected[0]["id"] == 3 and "ambiguous" in lone.rejected[0]["reason"]
    # a rough prior (the robot's kinematics, here the truth turned by 3 deg) settles it
    prior = T.copy()
    prior[:3, :3] = prior[:3, :3] @ cv2.Rodrigues(np.array([0.0, math.radians(3.0), 0.0]))[0]
    settled = Localizer(one, CAM, method="nearest").locate(img, prior_T_world_camera=prior)
    assert settled.ok and rot_deg(settled.T_world_camera, T) < 2.0
    both = Localizer(two, CAM).locate(img)
    assert both.ok and sorted(both.marker_ids) == [3, 12] and pos_mm(both.T_world_camera, T) < 2.0


def test_marker_seen_from_behind_through_the_glass_is_rejected():
    # marker 3 faces the camera; marker 8 (DICT_4X4_50 id 8 reads as itself in a mirror) is on
    # a panel whose front faces away: the camera sees its back through the glass
    A = marker_frame(O, N, X)
    B = marker_frame(O + [0.12, 0.05, 0.0], -N, X)
    cmap = synthetic_map([{"id": 3, "T_world_marker": A}, {"id": 8, "T_world_marker": B, "size": 0.06}])
    T = look_at(O + [0.06, -0.45, 0.0], O + [0.06, 0.0, 0.0], up=[0, 0, 1])
    img, truth = render_view(cmap, CAM, T, RenderOptions(supersample=2, noise_sigma=1.0, seed=2))
    assert {(m["id"], m["front"]) for m in truth["markers"]} == {(3, True), (8, False)}
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                  cv2.aruco.DetectorParameters())
    assert sorted(np.ravel(det.detectMarkers(img)[1]).tolist()) == [3, 8]  # OpenCV reads both
    rec = Localizer(cmap, CAM).locate(img)
    assert rec.ok and rec.marker_ids == [3]
    (rej,) = rec.rejected
    assert rej["id"] == 8 and rej["reason"].startswith("seen from behind")
    assert pos_mm(rec.T_world_camera, T) < 5.0  # one 40 mm marker at 0.45 m


def test_map_markers_facing_away_from_their_wall_are_flagged():
    bad = synthetic_map([{"id": 3, "T_world_marker": marker_frame(O, N, X)}])
    data = json.loads(bad.to_json())
    data["walls"][0]["normal"] = [0.0, 1.0, 0.0]
    from bimclimb.climbmap import load_map_data
    from bimclimb.errors import MapFormatError

    with pytest.raises(MapFormatError, match="walls"):  # the checking reader refuses such a map
        load_map_data(data)
    loc = Localizer(load_map_data(data, check=False), CAM)  # built without the checks: flagged
    assert loc.map_warnings and "faces away" in loc.map_warnings[0]


def test_ids_not_in_the_map_are_ignored():
    A = marker_frame(O, N, X)
    rendered = synthetic_map([{"id": 3, "T_world_marker": A},
                              {"id": 9, "T_world_marker": marker_frame(O + [0.1, 0, 0], N, X)}])
    known = synthetic_map([{"id": 3, "T_world_marker": A}])
    T = view_from(marker_frame(O + [0.05, 0, 0], N, X), 0.35, 10.0, 0.0, 0.0, (0, 0), CAM)
    img, _ = render_view(rendered, CAM, T, RenderOptions(supersample=2, seed=4))
    rec = Localizer(known, CAM).locate(img)
    assert rec.ok and rec.marker_ids == [3]
    assert rec.rejected == [{"id": 9, "dictionary": "DICT_4X4_50", "reason": "not in map"}]


def test_no_marker_in_view_and_size_mismatch(clean_views):
    loc = Localizer(MAP, CAM)
    rec = loc.locate(np.full((720, 1280), 40, np.uint8), "empty.png")
    assert not rec.ok and rec.reason == "no map marker in view"
    T, img, _ = clean_views[1]
    small = cv2.resize(img, (640, 360), interpolation=cv2.INTER_AREA)
    with pytest.raises(InputError, match=r"small.png: image is 640x360 but the camera is calibrated for 1280x720"):
        loc.locate(small, "small.png")
    rec = Localizer(MAP, CAM, rescale=True).locate(small, "small.png")
    assert rec.ok and pos_mm(rec.T_world_camera, T) < 0.3  # half resolution; measured: 0.10 mm
    with pytest.raises(InputError, match="aspect ratio"):
        Localizer(MAP, CAM, rescale=True).locate(np.zeros((500, 640), np.uint8), "odd.png")


# ------------------------------------------------------------------------------------------
# outputs and the command line
# ------------------------------------------------------------------------------------------
TUM_LINE = re.compile(r"^-?\d+\.\d+( -?\d+\.\d+){7}$")


def test_tum_format_exact():
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.array([0.1, -2.0, 0.3]))[0]
    T[:3, 3] = [105.3, -48.2, 4.3]
    line = tum_line(1690000000.25, T)
    assert TUM_LINE.match(line) and len(line.split(" ")) == 8 and line == line.strip()
    q = np.array([float(v) for v in line.split(" ")[4:]])
    assert abs(np.linalg.norm(q) - 1) < 1e-8 and q[3] >= 0

    class R:
        ok, T_world_end, time = True, T, 2.0

    text = tum_text([R()], comment="test")
    lines = text.splitlines()
    assert lines[0] == "# test" and lines[1].startswith("#") and TUM_LINE.match(lines[2])
    assert not any(line != line.rstrip() for line in lines) and "\t" not in text


def test_name_time():
    assert name_time("frame_1690000000.123456.png") == pytest.approx(1690000000.123456)
    assert name_time("1690000000123456789.png") == pytest.approx(1690000000.123456789)
    assert name_time("img_1690000000123.jpg") == pytest.approx(1690000000.123)
    assert name_time("frame_0042.png") is None and name_time("view.png") is None


@pytest.fixture(scope="module")
def cli_scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("scene")
    write_map(d / "map.json", MAP)
    write_camera(d / "cam.yaml", CAM, dialect="ros")
    write_hand_eye(d / "handeye.yaml", T_CE, camera_to_gripper=True)  # as calibrateHandEye gives it
    poses = [{"name": f"frame_{i:04d}", "T_world_camera": view_from(T_WM, d_, off, az, 0.0).tolist()}
             for i, (d_, off, az) in enumerate([(0.12, 0.0, 0.0), (0.17, 15.0, 90.0), (0.22, 25.0, 200.0)])]
    (d / "poses.json").write_text(json.dumps(poses))
    r = CliRunner().invoke(main, ["render", str(d / "map.json"), "--camera", str(d / "cam.yaml"),
                                  "--poses", str(d / "poses.json"), "-o", str(d / "imgs"), "--supersample", "2",
                                  "--noise", "1", "--blur", "0.5", "--hand-eye", str(d / "handeye.yaml"),
                                  "--hand-eye-is-camera-to-gripper"])
    assert r.exit_code == 0, r.output
    return d


def test_cli_end_to_end(cli_scene):
    d = cli_scene
    imgs = d / "imgs"
    (imgs / "frame_0003.png").write_bytes(b"not a png")  # unreadable: a warning, and the run goes on
    out, tum, rep = d / "poses.jsonl", d / "poses.tum", d / "report.json"
    r = CliRunner().invoke(main, ["localize", str(imgs), "--map", str(d / "map.json"), "--camera",
                                  str(d / "cam.yaml"), "--hand-eye", str(d / "handeye.yaml"),
                                  "--hand-eye-is-camera-to-gripper", "-o", str(out), "--tum", str(tum),
                                  "--fps", "10", "--report", str(rep)])
    assert r.exit_code == 0, r.output
    assert "warning" in r.output and "frame_0003.png" in r.output
    recs = [json.loads(line) for line in out.read_text().splitlines()]
    assert [x["image"] for x in recs] == ["frame_0000.png", "frame_0001.png", "frame_0002.png", "frame_0003.png"]
    truth = {t["image"]: t for t in map(json.loads, (imgs / "truth.jsonl").read_text().splitlines())}
    for x in recs[:3]:
        assert x["ok"] and x["marker_ids"] == [7] and x["rejected"] == []
        for key in ("T_world_camera", "T_world_end", "reprojection_error_px", "covariance"):
            assert x[key] is not None
        assert pos_mm(np.array(x["T_world_end"]), np.array(truth[x["image"]]["T_world_end"])) < 0.3  # measured: 0.094
        assert np.array(x["covariance"]).shape == (6, 6)
    assert recs[3]["ok"] is False and recs[3]["reason"].startswith("unreadable image")
    lines = tum.read_text().splitlines()
    assert lines[0].startswith("#") and lines[1].startswith("#")
    body = lines[2:]
    assert len(body) == 3 and all(TUM_LINE.match(line) for line in body)
    assert [float(line.split(" ")[0]) for line in body] == [0.0, 0.1, 0.2]
    report = json.loads(rep.read_text())
    assert report["images"] == 4 and report["ok"] == 3 and report["unreadable"] == 1
    assert report["ms_per_image"]["median"] > 0 and report["ms_per_image"]["p95"] >= report["ms_per_image"]["median"]
    assert report["total_seconds"] > 0


def test_cli_single_image_stdout_method_and_errors(cli_scene, tmp_path):
    d = cli_scene
    img = d / "imgs" / "frame_0001.png"
    args = ["--map", str(d / "map.json"), "--camera", str(d / "cam.yaml")]
    r = CliRunner().invoke(main, ["localize", str(img), *args, "--method", "nearest", "-q"])
    assert r.exit_code == 0, r.output
    (rec,) = [json.loads(line) for line in r.output.splitlines()]
    assert rec["ok"] and rec["method"] == "nearest"
    # another size: an error naming the image, unless --rescale
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), cv2.resize(cv2.imread(str(img), cv2.IMREAD_UNCHANGED), (640, 360),
                                       interpolation=cv2.INTER_AREA))
    r = CliRunner().invoke(main, ["localize", str(small), *args])
    assert r.exit_code == 1 and "bimclimb: error: small.png: image is 640x360" in r.output
    r = CliRunner().invoke(main, ["localize", str(small), *args, "--rescale", "-q"])
    assert r.exit_code == 0 and json.loads(r.output)["ok"]
    # --tum without times in the names nor --fps: image i is at i / 30 s, and the summary says so
    r = CliRunner().invoke(main, ["localize", str(small), *args, "--rescale", "--tum", str(tmp_path / "x.tum")])
    assert r.exit_code == 0, r.output
    assert "index / 30 fps" in r.output
    (line,) = [x for x in (tmp_path / "x.tum").read_text().splitlines() if not x.startswith("#")]
    assert TUM_LINE.match(line) and float(line.split(" ")[0]) == 0.0
    r = CliRunner().invoke(main, ["localize", str(tmp_path / "missing"), *args])
    assert r.exit_code == 1 and "no such file or folder" in r.output


def test_tum_output_reads_in_evo(cli_scene, tmp_path):
    """evo, the trajectory evaluation tool the TUM file is for, reads it back: the positions and
    orientations of T_world_end, and zero error against the rendered truth's TUM file."""
    from evo.core import metrics, sync
    from evo.tools import file_interface

    d = cli_scene
    tum = tmp_path / "est.tum"
    r = CliRunner().invoke(main, ["localize", str(d / "imgs"), "--map", str(d / "map.json"), "--camera",
                                  str(d / "cam.yaml"), "--hand-eye", str(d / "handeye.yaml"),
                                  "--hand-eye-is-camera-to-gripper", "--tum", str(tum), "-q", "-o", str(tmp_path / "p.jsonl")])
    assert r.exit_code == 0, r.output
    est = file_interface.read_tum_trajectory_file(str(tum))
    truth = [json.loads(x) for x in (d / "imgs" / "truth.jsonl").read_text().splitlines()]
    assert est.num_poses == len(truth)
    ref_text = "".join(tum_line(i / 30, np.array(t["T_world_end"])) + "\n" for i, t in enumerate(truth))
    (tmp_path / "ref.tum").write_text(ref_text)
    ref = file_interface.read_tum_trajectory_file(str(tmp_path / "ref.tum"))
    np.testing.assert_allclose(est.timestamps, ref.timestamps, atol=1e-6)
    ref, est = sync.associate_trajectories(ref, est)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    assert ape.get_statistic(metrics.StatisticsType.max) < 0.3e-3  # metres; the localiser's 0.1 mm


def test_cli_tum_from_frame_counters_default_fps(cli_scene, tmp_path):
    """render's own names (frame_0000...) are frame counters: time = index / 30 s without --fps;
    with --fps, index / fps; names that carry timestamps keep them."""
    d = cli_scene
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    for i in range(3):
        (imgs / f"frame_{i:04d}.png").write_bytes((d / "imgs" / f"frame_{i:04d}.png").read_bytes())
    args = ["--map", str(d / "map.json"), "--camera", str(d / "cam.yaml"), "-q"]

    def tum_times(*extra):
        tum = tmp_path / "t.tum"
        r = CliRunner().invoke(main, ["localize", str(imgs), *args, "--tum", str(tum), *extra])
        assert r.exit_code == 0, r.output
        return [float(x.split(" ")[0]) for x in tum.read_text().splitlines() if not x.startswith("#")]

    assert tum_times() == pytest.approx([0.0, 1 / 30, 2 / 30], abs=1e-6)  # TUM keeps microseconds
    assert tum_times("--fps", "4") == pytest.approx([0.0, 0.25, 0.5])
    for i, stamp in enumerate(["1690000000.100", "1690000000.350", "1690000000.600"]):
        (imgs / f"frame_{i:04d}.png").rename(imgs / f"cam_{stamp}.png")
    assert tum_times() == pytest.approx([1690000000.1, 1690000000.35, 1690000000.6])


def test_cli_video(cli_scene, tmp_path):
    d = cli_scene
    video = tmp_path / "swing.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (1280, 720))
    if not writer.isOpened():
        pytest.skip("no MJPG writer in this OpenCV build")
    for i in range(3):
        frame = cv2.imread(str(d / "imgs" / f"frame_{i:04d}.png"), cv2.IMREAD_COLOR)
        writer.write(frame)
    writer.release()
    r = CliRunner().invoke(main, ["localize", str(video), "--map", str(d / "map.json"), "--camera",
                                  str(d / "cam.yaml"), "--tum", str(tmp_path / "v.tum"), "-q"])
    assert r.exit_code == 0, r.output
    recs = [json.loads(line) for line in r.output.splitlines()]
    assert [x["image"] for x in recs] == [f"swing.avi#{i:06d}" for i in range(3)]
    assert all(x["ok"] for x in recs)
    assert [x["time"] for x in recs] == pytest.approx([0.0, 0.04, 0.08])


def test_ippe_square_solutions_face_the_camera(clean_views):
    T, _, truth = clean_views[0]
    ideal = CAM.undistort_pixels(np.array(truth["markers"][0]["corners_px"]))
    sols = ippe_square(ideal, 0.04, CAM.K)
    assert 1 <= len(sols) <= 2 and sols[0][1] < 1e-4
    T_cm = invert(T) @ T_WM
    assert np.abs(sols[0][0] - T_cm).max() < 1e-5
    # a camera straight in front sees R_camera_marker ~ diag(1, -1, -1) (facts.md)
    assert np.abs(np.abs(np.diag(T_cm[:3, :3])) - 1).max() < 1e-9


def test_cli_with_a_kalibr_camchain_gives_the_ros_calibrations_pose(cli_scene, tmp_path):
    """The same camera written as a Kalibr camchain (cam0, radtan) localises the same image
    to the same pose as its ROS camera_info file."""
    d = cli_scene
    chain = tmp_path / "camchain.yaml"
    write_camera(chain, CAM, dialect="kalibr")
    img = str(d / "imgs" / "frame_0001.png")
    out = []
    for cam in (d / "cam.yaml", chain):
        r = CliRunner().invoke(main, ["localize", img, "--map", str(d / "map.json"), "--camera", str(cam),
                                      "--method", "nearest", "-q"])
        assert r.exit_code == 0, r.output
        out.append(np.array(json.loads(r.output)["T_world_camera"]))
    assert np.abs(out[0] - out[1]).max() < 1e-9
