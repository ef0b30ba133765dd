"""The synthetic view renderer (bimclimb.render) and `bimclimb render`."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from bimclimb.camera import Camera, write_camera
from bimclimb.cli import main
from bimclimb.errors import InputError
from bimclimb.io import write_map
from bimclimb.kernels.se3 import invert
from bimclimb.render import (
    RenderOptions,
    look_at,
    marker_frame,
    motion_kernel,
    read_poses,
    render_view,
    synthetic_map,
    view_from,
)

K = np.array([[902.3, 0.0, 641.2], [0.0, 899.1, 358.7], [0.0, 0.0, 1.0]])
CAM = Camera(K, [-0.05, 0.03, 3e-4, -2e-4, 0.0], 1280, 720)
T_WM = marker_frame([105.31, 48.22, 4.30], [0.4226, -0.9063, 0.0], [0.9063, 0.4226, 0.0])
MAP = synthetic_map([{"id": 7, "T_world_marker": T_WM}])


def _detector(refine=cv2.aruco.CORNER_REFINE_SUBPIX):
    p = cv2.aruco.DetectorParameters()
    p.cornerRefinementMethod = refine
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), p)


def _project_with_opencv(T_world_camera, T_world_marker, size, camera):
    h = size / 2
    obj = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]])
    T_cm = invert(T_world_camera) @ T_world_marker
    rvec = cv2.Rodrigues(T_cm[:3, :3])[0]
    px, _ = cv2.projectPoints(obj, rvec, T_cm[:3, 3], camera.K, camera.dist)
    return px.reshape(4, 2)


@pytest.mark.parametrize("distance,off,az,roll", [(0.17, 25.0, 40.0, 10.0), (0.12, 0.0, 0.0, -30.0)])
def test_rendered_marker_detected_with_id_and_corners(distance, off, az, roll):
    T = view_from(T_WM, distance, off, az, roll, (150.0, -60.0), CAM)
    img, truth = render_view(MAP, CAM, T, RenderOptions(supersample=3, blur_sigma=0.5, noise_sigma=1.0))
    assert img.shape == (720, 1280) and img.dtype == np.uint8
    corners, ids, _ = _detector().detectMarkers(img)
    assert np.ravel(ids).tolist() == [7]
    (m,) = truth["markers"]
    assert m["front"] and m["in_image"]
    expected = _project_with_opencv(T, T_WM, 0.04, CAM)
    np.testing.assert_allclose(m["corners_px"], expected, atol=1e-9)  # the truth is cv2.projectPoints
    assert np.abs(corners[0][0] - expected).max() < 0.5


def test_distortion_applied_as_cv2_projectPoints():
    """A strongly distorted lens, the marker near the image corner: the rendered marker lies
    where cv2.projectPoints says, not where the pinhole model would put it."""
    strong = Camera(K, [-0.32, 0.12, 1e-3, -8e-4, -0.02], 1280, 720)
    T = view_from(T_WM, 0.25, 15.0, 200.0, 20.0, (-420.0, 230.0), strong)
    img, _ = render_view(MAP, strong, T, RenderOptions(supersample=3))
    corners, ids, _ = _detector().detectMarkers(img)
    assert np.ravel(ids).tolist() == [7]
    expected = _project_with_opencv(T, T_WM, 0.04, strong)
    pinhole = _project_with_opencv(T, T_WM, 0.04, Camera(K, [], 1280, 720))
    assert np.abs(expected - pinhole).max() > 15  # the distortion matters here ...
    assert np.abs(corners[0][0] - expected).max() < 0.5  # ... and the renderer follows it
    # the straight edges of the marker are straight again in the image undistorted by OpenCV
    und = cv2.undistort(img, strong.K, strong.dist)
    c2, _, _ = _detector().detectMarkers(und)
    assert np.abs(c2[0][0] - pinhole).max() < 0.6


def test_deterministic_with_a_seed():
    T = view_from(T_WM, 0.2, 20.0, 10.0, 0.0, (0.0, 0.0), CAM)
    opts = {"supersample": 2, "noise_sigma": 3.0, "occluders": 2, "motion_length": 4.0, "motion_angle": 30.0}
    a, ta = render_view(MAP, CAM, T, RenderOptions(seed=5, **opts))
    b, tb = render_view(MAP, CAM, T, RenderOptions(seed=5, **opts))
    c, _ = render_view(MAP, CAM, T, RenderOptions(seed=6, **opts))
    assert np.array_equal(a, b) and ta == tb
    assert not np.array_equal(a, c)
    assert len(ta["occluders"]) == 2


def test_photometric_options_and_kernels():
    k = motion_kernel(7.0, 30.0)
    assert abs(k.sum() - 1) < 1e-6 and np.allclose(k, k[::-1, ::-1])  # centred: no shift
    T = view_from(T_WM, 0.2, 0.0, 0.0, 0.0, (0.0, 0.0), CAM)
    bright, _ = render_view(MAP, CAM, T, RenderOptions(supersample=1))
    dim, _ = render_view(MAP, CAM, T, RenderOptions(supersample=1, gain=0.4))
    assert dim.mean() < 0.5 * bright.mean()
    colour, _ = render_view(MAP, CAM, T, RenderOptions(supersample=1, color=True))
    assert colour.shape == (720, 1280, 3)
    with pytest.raises(InputError, match="behind"):
        render_view(MAP, CAM, T, RenderOptions(behind="sideways"))


def test_marker_seen_from_behind_is_mirrored_or_hidden():
    # id 8 of DICT_4X4_50 reads as itself in a mirror: seen from behind it is detected
    T_wm = marker_frame([2.0, 1.0, 1.5], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])  # faces +y
    m = synthetic_map([{"id": 8, "T_world_marker": T_wm}])
    T = look_at([2.0, 0.82, 1.5], [2.0, 1.0, 1.5])  # a camera at -y, looking at its back
    img, truth = render_view(m, CAM, T, RenderOptions(supersample=2))
    assert truth["markers"][0]["front"] is False and truth["visible_ids"] == []
    corners, ids, _ = _detector().detectMarkers(img)
    assert np.ravel(ids).tolist() == [8]
    # the detector reads the mirror image: the same four points, but the marker's own TL, TR,
    # BR, BL run counter-clockwise in the image, the detector's clockwise
    expected = np.array(truth["markers"][0]["corners_px"])
    got = corners[0][0]
    assert max(np.linalg.norm(expected - p, axis=1).min() for p in got) < 1.0

    def area(q):
        return 0.5 * np.sum(q[:, 0] * np.roll(q[:, 1], -1) - np.roll(q[:, 0], -1) * q[:, 1])

    assert area(got) > 0 > area(expected)
    hidden, _ = render_view(m, CAM, T, RenderOptions(supersample=2, behind="hide"))
    assert hidden.std() < 8  # only the glass


def test_read_poses_json_and_jsonl(tmp_path):
    T = look_at([0, -1, 1], [0, 0, 1]).tolist()
    (tmp_path / "p.json").write_text(json.dumps([{"name": "a", "T_world_camera": T}]))
    (tmp_path / "p.jsonl").write_text(json.dumps({"name": "b", "T_world_camera": T}) + "\n"
                                      + json.dumps({"name": "c", "T_world_camera": T, "options": {"gain": 0.5}}) + "\n")
    assert [p["name"] for p in read_poses(tmp_path / "p.json")] == ["a"]
    assert [p["name"] for p in read_poses(tmp_path / "p.jsonl")] == ["b", "c"]
    (tmp_path / "bad.json").write_text(json.dumps([{"name": "a"}]))
    with pytest.raises(InputError, match="bad.json: pose 0: key T_world_camera missing"):
        read_poses(tmp_path / "bad.json")


def test_render_cli(tmp_path):
    write_map(tmp_path / "map.json", MAP)
    write_camera(tmp_path / "cam.yaml", CAM)
    poses = [{"name": f"v{i}", "T_world_camera": view_from(T_WM, 0.15 + 0.03 * i, 10.0 * i, 30.0, 0.0).tolist()}
             for i in range(2)]
    (tmp_path / "poses.json").write_text(json.dumps(poses))
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["render", str(tmp_path / "map.json"), "--camera", str(tmp_path / "cam.yaml"),
                                  "--poses", str(tmp_path / "poses.json"), "-o", str(out), "--supersample", "2",
                                  "--noise", "1.5", "--motion-blur", "3", "45", "--seed", "4"])
    assert r.exit_code == 0, r.output
    truth = [json.loads(line) for line in (out / "truth.jsonl").read_text().splitlines()]
    assert [t["name"] for t in truth] == ["v0", "v1"]
    for t in truth:
        img = cv2.imread(str(out / t["image"]), cv2.IMREAD_UNCHANGED)
        assert img.shape == (720, 1280)
        assert t["visible_ids"] == [["DICT_4X4_50", 7]]
        np.testing.assert_allclose(t["T_world_camera"], poses[truth.index(t)]["T_world_camera"])
    bad = CliRunner().invoke(main, ["render", str(tmp_path / "map.json"), "--camera", str(tmp_path / "nope.yaml"),
                                    "--poses", str(tmp_path / "poses.json"), "-o", str(out)])
    assert bad.exit_code == 1 and "bimclimb: error: " in bad.output and "nope.yaml" in bad.output
