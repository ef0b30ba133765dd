"""Camera calibration and hand-eye readers (bimclimb.camera)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from bimclimb.camera import FISHEYE, PINHOLE, Camera, read_camera, read_hand_eye, write_camera, write_hand_eye
from bimclimb.errors import InputError

K = np.array([[902.3, 0.0, 641.2], [0.0, 899.1, 358.7], [0.0, 0.0, 1.0]])
DIST5 = np.array([-0.05, 0.03, 3e-4, -2e-4, 0.001])


def _rigid(rvec, t):
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))[0]
    T[:3, 3] = t
    return T


# ------------------------------------------------------------------------------------------
# intrinsics
# ------------------------------------------------------------------------------------------
def test_opencv_filestorage_written_by_bimclimb_round_trips(tmp_path):
    cam = Camera(K, DIST5, 1280, 720)
    path = tmp_path / "cam.yaml"
    write_camera(path, cam)
    text = path.read_text()
    assert text.startswith("%YAML 1.2") and "!!opencv-matrix" in text  # OpenCV 5's dialect
    back = read_camera(path)
    assert back.model == PINHOLE and (back.width, back.height) == (1280, 720)
    np.testing.assert_allclose(back.K, K)
    np.testing.assert_allclose(back.dist, DIST5)


def test_opencv_filestorage_written_by_cv2_directly(tmp_path):
    dist8 = np.array([[-0.2, 0.05, 1e-3, -1e-3, 0.01, 0.1, 0.02, 0.003]])
    path = tmp_path / "calib.yml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", dist8)
    fs.write("avg_reprojection_error", 0.21)
    fs.release()
    cam = read_camera(path)
    assert cam.size == (640, 480)
    np.testing.assert_allclose(cam.dist, dist8.ravel())
    # and an OpenCV 4 file (%YAML:1.0, which PyYAML rejects)
    old = tmp_path / "old.yaml"
    old.write_text(
        "%YAML:1.0\n---\nimage_width: 1280\nimage_height: 720\n"
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
        "   data: [ 902.3, 0., 641.2, 0., 899.1, 358.7, 0., 0., 1. ]\n"
        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
        "   data: [ -0.05, 0.03, 3.0e-4, -2.0e-4, 0.001 ]\n")
    cam = read_camera(old)
    np.testing.assert_allclose(cam.K, K)
    np.testing.assert_allclose(cam.dist, DIST5)


ROS_TEXT = """image_width: 1280
image_height: 720
camera_name: swing_cam
camera_matrix:
  rows: 3
  cols: 3
  data: [902.3, 0.0, 641.2, 0.0, 899.1, 358.7, 0.0, 0.0, 1.0]
distortion_model: {model}
distortion_coefficients:
  rows: 1
  cols: {n}
  data: [{dist}]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [902.3, 0.0, 641.2, 0.0, 0.0, 899.1, 358.7, 0.0, 0.0, 0.0, 1.0, 0.0]
"""


@pytest.mark.parametrize("model,dist,expect", [
    ("plumb_bob", [-0.05, 0.03, 3e-4, -2e-4, 0.001], PINHOLE),
    ("rational_polynomial", [-0.2, 0.05, 1e-3, -1e-3, 0.01, 0.1, 0.02, 0.003], PINHOLE),
    ("equidistant", [0.1, -0.02, 0.003, -0.001], FISHEYE),
])
def test_ros_camera_info_yaml_by_hand(tmp_path, model, dist, expect):
    path = tmp_path / "ost.yaml"
    path.write_text(ROS_TEXT.format(model=model, n=len(dist), dist=", ".join(map(str, dist))))
    cam = read_camera(path)
    assert cam.model == expect and cam.size == (1280, 720)
    np.testing.assert_allclose(cam.K, K)
    np.testing.assert_allclose(cam.dist, dist)


def test_ros_writer_and_message_dump(tmp_path):
    cam = Camera(K, [0.1, -0.02, 0.003, -0.001], 1280, 720, FISHEYE)
    write_camera(tmp_path / "ros.yaml", cam, dialect="ros")
    back = read_camera(tmp_path / "ros.yaml")
    assert back.model == FISHEYE
    np.testing.assert_allclose(back.dist, cam.dist)
    msg = tmp_path / "info.yaml"  # `ros2 topic echo /camera_info --once`
    msg.write_text("height: 720\nwidth: 1280\ndistortion_model: plumb_bob\n"
                   f"d: {DIST5.tolist()}\nk: {K.ravel().tolist()}\n")
    np.testing.assert_allclose(read_camera(msg).dist, DIST5)


def _one_line(exc) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_missing_key_and_wrong_size_name_file_and_key(tmp_path):
    ros = tmp_path / "ros.yaml"
    ros.write_text(ROS_TEXT.format(model="plumb_bob", n=5, dist="0, 0, 0, 0, 0").replace("image_height: 720\n", ""))
    with pytest.raises(InputError) as exc:
        read_camera(ros)
    assert "ros.yaml" in _one_line(exc) and "image_height" in _one_line(exc)

    bad = tmp_path / "bad.yaml"
    bad.write_text(ROS_TEXT.format(model="plumb_bob", n=5, dist="0, 0, 0, 0, 0").replace(
        "  rows: 3\n  cols: 3\n  data: [902.3, 0.0, 641.2, 0.0, 899.1, 358.7, 0.0, 0.0, 1.0]",
        "  rows: 2\n  cols: 3\n  data: [902.3, 0.0, 641.2, 0.0, 899.1, 358.7]"))
    with pytest.raises(InputError) as exc:
        read_camera(bad)
    msg = _one_line(exc)
    assert "bad.yaml" in msg and "camera_matrix" in msg and "2x3" in msg and "3x3" in msg

    six = tmp_path / "six.yaml"
    six.write_text(ROS_TEXT.format(model="plumb_bob", n=6, dist="0, 0, 0, 0, 0, 0"))
    with pytest.raises(InputError, match="six.yaml: key distortion_coefficients"):
        read_camera(six)

    fs_path = tmp_path / "fs.yaml"
    fs = cv2.FileStorage(str(fs_path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", DIST5.reshape(1, -1))
    fs.release()
    with pytest.raises(InputError) as exc:
        read_camera(fs_path)
    assert "fs.yaml" in _one_line(exc) and "image_height" in _one_line(exc)

    fs = cv2.FileStorage(str(fs_path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("camera_matrix", np.eye(4))
    fs.write("distortion_coefficients", DIST5.reshape(1, -1))
    fs.release()
    with pytest.raises(InputError, match=r"fs.yaml: key camera_matrix is 4x4, expected 3x3"):
        read_camera(fs_path)

    with pytest.raises(InputError, match="nope.yaml: no such file"):
        read_camera(tmp_path / "nope.yaml")


def test_lens_model_round_trips_and_scaling():
    px = np.random.default_rng(0).uniform([0, 0], [1280, 720], (500, 2))
    for cam in (Camera(K, DIST5, 1280, 720), Camera(K, [0.1, -0.02, 0.003, -0.001], 1280, 720, FISHEYE)):
        ideal = cam.undistort_pixels(px)
        np.testing.assert_allclose(cam.distort_ideal(ideal), px, atol=1e-6)
        # the numpy lens model is OpenCV's
        xy = cam.undistort_pixels(px[:20], normalized=True)
        np.testing.assert_allclose(cam.distort_normalized(xy), cam.project(np.column_stack([xy, np.ones(20)])),
                                   atol=1e-9)
    half = Camera(K, DIST5, 1280, 720).scaled(640, 360)
    assert half.size == (640, 360)
    np.testing.assert_allclose(half.K[0, 0], K[0, 0] / 2)
    np.testing.assert_allclose(half.K[0, 2], (K[0, 2] + 0.5) / 2 - 0.5)
    with pytest.raises(ValueError, match="skew"):
        Camera(np.array([[900, 1.0, 640], [0, 900, 360], [0, 0, 1.0]]), [], 1280, 720)


# ------------------------------------------------------------------------------------------
# hand-eye
# ------------------------------------------------------------------------------------------
T_CE = _rigid([0.1, -0.2, 0.3], [0.01, 0.06, 0.09])


def test_hand_eye_identity_when_omitted():
    np.testing.assert_array_equal(read_hand_eye(None), np.eye(4))


def test_hand_eye_yaml_json_and_inversion_flag(tmp_path):
    write_hand_eye(tmp_path / "he.yaml", T_CE)
    np.testing.assert_allclose(read_hand_eye(tmp_path / "he.yaml"), T_CE, atol=1e-12)
    with pytest.raises(InputError, match="he.yaml: holds T_camera_end"):
        read_hand_eye(tmp_path / "he.yaml", inverse=True)
    # calibrateHandEye output stored unnamed: the flag inverts it
    write_hand_eye(tmp_path / "c2g.json", T_CE, camera_to_gripper=True)
    assert "T" in json.loads((tmp_path / "c2g.json").read_text())
    np.testing.assert_allclose(read_hand_eye(tmp_path / "c2g.json", inverse=True), T_CE, atol=1e-12)
    np.testing.assert_allclose(read_hand_eye(tmp_path / "c2g.json"), np.linalg.inv(T_CE), atol=1e-12)
    # a bare 4x4 list, R + t with a rotation vector, millimetres
    (tmp_path / "bare.json").write_text(json.dumps(T_CE.tolist()))
    np.testing.assert_allclose(read_hand_eye(tmp_path / "bare.json"), T_CE, atol=1e-12)
    rv = cv2.Rodrigues(T_CE[:3, :3])[0].ravel().tolist()
    (tmp_path / "rt.yaml").write_text(f"units: mm\nR: {rv}\nt: {(T_CE[:3, 3] * 1000).tolist()}\n")
    np.testing.assert_allclose(read_hand_eye(tmp_path / "rt.yaml"), T_CE, atol=1e-9)


def test_hand_eye_errors_name_the_key(tmp_path):
    (tmp_path / "a.yaml").write_text("R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n")
    with pytest.raises(InputError, match="a.yaml: key t missing"):
        read_hand_eye(tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text("T_camera_end: [[1, 0, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n")
    with pytest.raises(InputError, match="b.yaml: key T_camera_end: the rotation is not orthonormal"):
        read_hand_eye(tmp_path / "b.yaml")
    (tmp_path / "c.yaml").write_text("T_camera_end: [1, 2, 3]\n")
    with pytest.raises(InputError, match="c.yaml: key T_camera_end is 3, expected 4x4"):
        read_hand_eye(tmp_path / "c.yaml")


def test_calibrate_hand_eye_output_with_the_flag(tmp_path):
    """cv2.calibrateHandEye returns camera-to-gripper; the flag turns it into T_camera_end."""
    rng = np.random.default_rng(3)
    T_end_camera = np.linalg.inv(T_CE)       # what calibrateHandEye estimates
    T_base_target = _rigid([0.2, 0.1, -0.3], [0.5, 0.1, 0.2])
    R_g2b, t_g2b, R_t2c, t_t2c = [], [], [], []
    for _ in range(12):
        T_base_end = _rigid(rng.normal(0, 0.6, 3), rng.normal(0, 0.2, 3) + [0.4, 0, 0.4])
        T_camera_target = np.linalg.inv(T_base_end @ T_end_camera) @ T_base_target
        R_g2b.append(T_base_end[:3, :3])
        t_g2b.append(T_base_end[:3, 3])
        R_t2c.append(T_camera_target[:3, :3])
        t_t2c.append(T_camera_target[:3, 3])
    R, t = cv2.calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c)
    fs = cv2.FileStorage(str(tmp_path / "handeye.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("R", R)
    fs.write("t", t)
    fs.release()
    np.testing.assert_allclose(read_hand_eye(tmp_path / "handeye.yaml", inverse=True), T_CE, atol=1e-6)
    # OpenCV's own names say which way it goes: inverted without the flag
    fs = cv2.FileStorage(str(tmp_path / "named.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("R_cam2gripper", R)
    fs.write("t_cam2gripper", t)
    fs.release()
    np.testing.assert_allclose(read_hand_eye(tmp_path / "named.yaml"), T_CE, atol=1e-6)


def _kalibr_radtan(xy: np.ndarray, k1: float, k2: float, r1: float, r2: float) -> np.ndarray:
    """Kalibr's radial-tangential model on normalized points, written out from its paper's
    formula (not OpenCV's code)."""
    x, y = xy[:, 0], xy[:, 1]
    rr = x * x + y * y
    radial = 1 + k1 * rr + k2 * rr * rr
    return np.stack([x * radial + 2 * r1 * x * y + r2 * (rr + 2 * x * x),
                     y * radial + r1 * (rr + 2 * y * y) + 2 * r2 * x * y], axis=1)


def test_kalibr_camchain_first_camera(tmp_path):
    """A Kalibr camchain (the calibration of most visual-inertial rigs): cam0's pinhole
    intrinsics and radtan distortion, whose projections are Kalibr's formula's."""
    p = tmp_path / "camchain-imucam.yaml"
    p.write_text(
        "cam0:\n"
        "  T_cam_imu:\n  - [1, 0, 0, 0.01]\n  - [0, 1, 0, 0.0]\n  - [0, 0, 1, 0.0]\n  - [0, 0, 0, 1]\n"
        "  camera_model: pinhole\n"
        "  intrinsics: [612.5, 611.25, 322.75, 241.5]\n"
        "  distortion_model: radtan\n"
        "  distortion_coeffs: [-0.21, 0.045, 0.0011, -0.0007]\n"
        "  resolution: [640, 480]\n"
        "  rostopic: /cam0/image_raw\n"
        "cam1:\n"
        "  camera_model: pinhole\n  intrinsics: [1, 1, 1, 1]\n  distortion_model: radtan\n"
        "  distortion_coeffs: [0, 0, 0, 0]\n  resolution: [10, 10]\n")
    cam = read_camera(p)
    assert cam.model == PINHOLE and (cam.width, cam.height) == (640, 480)
    assert np.allclose(cam.K, [[612.5, 0, 322.75], [0, 611.25, 241.5], [0, 0, 1]], atol=0)
    rng = np.random.default_rng(3)
    P = np.c_[rng.uniform(-0.4, 0.4, (50, 2)), np.ones(50)] * rng.uniform(1, 3, (50, 1))
    xy = _kalibr_radtan(P[:, :2] / P[:, 2:], -0.21, 0.045, 0.0011, -0.0007)
    expect = xy * [612.5, 611.25] + [322.75, 241.5]
    assert np.abs(cam.project(P) - expect).max() < 1e-9


def test_kalibr_equidistant_is_fisheye_and_other_models_are_refused(tmp_path):
    p = tmp_path / "cam.yaml"
    p.write_text("cam0:\n  camera_model: pinhole\n  intrinsics: [300, 300, 320, 240]\n"
                 "  distortion_model: equidistant\n  distortion_coeffs: [0.1, -0.02, 0.003, -0.0004]\n"
                 "  resolution: [640, 480]\n")
    cam = read_camera(p)
    assert cam.model == FISHEYE and np.allclose(cam.dist, [0.1, -0.02, 0.003, -0.0004], atol=0)
    for body, words in (("camera_model: omni", "cam0.camera_model is 'omni'"),
                        ("distortion_model: fov", "unknown model 'fov'"),
                        ("distortion_coeffs: [0.1, 0.2, 0.3]", "radtan takes 4"),
                        ("intrinsics: [300, 300, 320]", "expected [fu, fv, pu, pv]"),
                        ("resolution: [640]", "resolution missing")):
        base = {"camera_model": "pinhole", "intrinsics": "[300, 300, 320, 240]", "distortion_model": "radtan",
                "distortion_coeffs": "[0.1, 0.0, 0.0, 0.0]", "resolution": "[640, 480]"}
        key, value = body.split(": ", 1)
        base[key] = value
        p.write_text("cam0:\n" + "".join(f"  {k}: {v}\n" for k, v in base.items()))
        with pytest.raises(InputError) as err:
            read_camera(p)
        assert str(p) in str(err.value) and words in str(err.value), str(err.value)
