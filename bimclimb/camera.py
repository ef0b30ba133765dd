"""Camera calibration (intrinsics + lens distortion) and the hand-eye transform.

Readers
-------
* :func:`read_camera` reads

  - OpenCV ``cv::FileStorage`` files (YAML 1.2 with ``!!opencv-matrix`` as OpenCV 5 writes them,
    the ``%YAML:1.0`` of OpenCV 4, XML or JSON): keys ``camera_matrix``,
    ``distortion_coefficients``, ``image_width``, ``image_height`` and optionally
    ``fisheye_model`` (non-zero: fisheye) or ``distortion_model`` (a string);
  - ROS ``camera_info`` calibration YAML (``camera_calibration`` / ``camera_info_manager``):
    ``camera_matrix: {rows, cols, data}``, ``distortion_coefficients: {rows, cols, data}``,
    ``distortion_model`` (``plumb_bob``, ``rational_polynomial``, ``equidistant`` = fisheye),
    ``image_width``, ``image_height``;
  - a dumped ``sensor_msgs/CameraInfo`` message (``K``/``k``, ``D``/``d``, ``width``,
    ``height``, ``distortion_model``);
  - a Kalibr calibration (``camchain.yaml``: ``cam0`` with ``intrinsics``,
    ``distortion_model`` radtan / equidistant / none, ``distortion_coeffs``, ``resolution``;
    the first camera of a chain).

  Errors are one line naming the file and the key.
* :func:`read_hand_eye` reads ``T_camera_end`` (the swinging end in the camera frame, so that
  ``T_world_end = T_world_camera · T_camera_end``) from YAML / JSON / FileStorage.

The pinhole model is OpenCV's (``cv2.projectPoints``: k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [tx ty]]]]);
the fisheye model is ``cv2.fisheye`` (equidistant, k1..k4).  Pixel coordinates follow OpenCV:
the centre of the top-left pixel is (0, 0).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .io import write_atomic
from .kernels.se3 import invert

PINHOLE = "pinhole"
FISHEYE = "fisheye"
_PINHOLE_DIST_SIZES = (4, 5, 8, 12, 14)
_ROS_MODELS = {
    "plumb_bob": PINHOLE,
    "rational_polynomial": PINHOLE,
    "pinhole": PINHOLE,
    "radtan": PINHOLE,
    "equidistant": FISHEYE,
    "fisheye": FISHEYE,
    "kannala_brandt": FISHEYE,
}
#: largest focal length, principal point coordinate and image side (pixels) a calibration may
#: hold, and largest |distortion coefficient|: beyond them a file is damaged, not a camera
MAX_PIXELS = 1e6
MAX_DISTORTION = 1e6
#: iterate the undistortion until converged (OpenCV's default is a fixed 5 iterations)
_UNDISTORT_CRITERIA = (3, 100, 1e-10)  # TermCriteria COUNT + EPS


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated camera: ``K`` (3x3), distortion ``dist`` and the calibrated image size."""

    K: np.ndarray
    dist: np.ndarray
    width: int
    height: int
    model: str = PINHOLE
    name: str | None = field(default=None)

    def __post_init__(self):
        K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        dist = np.asarray(self.dist if self.dist is not None else [], dtype=np.float64).ravel()
        if K[0, 1] != 0:
            raise ValueError("camera matrix with skew (K[0][1] != 0): OpenCV's projection ignores it")
        if self.model not in (PINHOLE, FISHEYE):
            raise ValueError(f"camera model {self.model!r} is not 'pinhole' or 'fisheye'")
        if self.model == FISHEYE:
            if dist.size == 0:
                dist = np.zeros(4)
            if dist.size != 4:
                raise ValueError(f"a fisheye camera takes 4 distortion coefficients, not {dist.size}")
        elif dist.size and dist.size not in _PINHOLE_DIST_SIZES:
            raise ValueError(f"{dist.size} distortion coefficients (OpenCV takes 4, 5, 8, 12 or 14)")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)
        object.__setattr__(self, "_distorted", bool(dist.size) and bool(np.any(dist != 0)))
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))

    # -- properties -----------------------------------------------------------------------
    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.width, self.height

    @property
    def has_distortion(self) -> bool:
        return self._distorted

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    def __repr__(self) -> str:
        return (f"Camera({self.model}, {self.width}x{self.height}, fx={self.K[0, 0]:.2f}, fy={self.K[1, 1]:.2f}, "
                f"cx={self.K[0, 2]:.2f}, cy={self.K[1, 2]:.2f}, dist={np.round(self.dist, 6).tolist()})")

    # -- geometry -------------------------------------------------------------------------
    def scaled(self, width: int, height: int) -> Camera:
        """The same camera for images resized to ``width`` x ``height`` (binning / resizing, not
        cropping).  Pixel centres map as ``u' = (u + 0.5) * s - 0.5``."""
        sx = width / self.width
        sy = height / self.height
        K = self.K.copy()
        K[0, 0] *= sx
        K[0, 1] *= sx
        K[1, 1] *= sy
        K[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
        K[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
        return Camera(K, self.dist.copy(), width, height, self.model, self.name)

    def project(self, points_camera: np.ndarray) -> np.ndarray:
        """Pixels ``(n, 2)`` of points ``(n, 3)`` given in the camera frame (lens distortion applied)."""
        import cv2

        pts = np.asarray(points_camera, dtype=np.float64).reshape(-1, 1, 3)
        if pts.shape[0] == 0:
            return np.zeros((0, 2))
        zero = np.zeros(3)
        if self.model == FISHEYE:
            out, _ = cv2.fisheye.projectPoints(pts, zero, zero, self.K, self.dist)
        else:
            out, _ = cv2.projectPoints(pts, zero, zero, self.K, self.dist)
        return out.reshape(-1, 2)

    def distort_normalized(self, xy: np.ndarray) -> np.ndarray:
        """Pixels of ideal normalized image coordinates ``(n, 2)`` (x/z, y/z): the lens model of
        ``cv2.projectPoints`` / ``cv2.fisheye.projectPoints``, evaluated in numpy (the OpenCV
        call costs more than the arithmetic for a few thousand points)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        d = self.dist
        if self.model == PINHOLE and d.size == 14 and np.any(d[12:] != 0):  # tilted sensor: OpenCV
            return self.project(np.column_stack([xy, np.ones(len(xy))]))
        x, y = xy[:, 0], xy[:, 1]
        if self.model == FISHEYE:
            r = np.hypot(x, y)
            th = np.arctan(r)
            th2 = th * th
            thd = th * (1 + th2 * (d[0] + th2 * (d[1] + th2 * (d[2] + th2 * d[3]))))
            scale = np.where(r > 1e-12, thd / np.where(r > 1e-12, r, 1.0), 1.0)
            xd, yd = x * scale, y * scale
        elif d.size == 0:
            xd, yd = x, y
        else:
            k = np.zeros(12)
            k[: min(12, d.size)] = d[:12]
            k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = k
            r2 = x * x + y * y
            radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
            xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r2 * r2
            yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r2 * r2
        K = self.K
        return np.column_stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]])

    def distort_ideal(self, ideal_pixels: np.ndarray) -> np.ndarray:
        """Observed pixels of ideal pixel coordinates (the inverse of :meth:`undistort_pixels`)."""
        ideal_pixels = np.asarray(ideal_pixels, dtype=np.float64).reshape(-1, 2)
        if not self.has_distortion:
            return ideal_pixels.copy()
        K = self.K
        return self.distort_normalized((ideal_pixels - K[:2, 2]) / np.array([K[0, 0], K[1, 1]]))

    def undistort_pixels(self, pixels: np.ndarray, normalized: bool = False) -> np.ndarray:
        """Ideal (distortion-free) coordinates of observed ``pixels (n, 2)``: pixels of the
        pinhole camera ``K`` (default) or normalized coordinates (x/z, y/z)."""
        import cv2

        px = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if px.shape[0] == 0:
            return np.zeros((0, 2))
        P = np.eye(3) if normalized else self.K
        if not self.has_distortion:
            if not normalized:
                return px.reshape(-1, 2).copy()
            return (px.reshape(-1, 2) - self.K[:2, 2]) / np.array([self.K[0, 0], self.K[1, 1]])
        if self.model == FISHEYE:
            out = cv2.fisheye.undistortPoints(px, self.K, self.dist, R=np.eye(3), P=P, criteria=(3, 100, 1e-12))
        else:
            out = cv2.undistortPoints(px, self.K, self.dist, R=None, P=P, criteria=_UNDISTORT_CRITERIA)
        return out.reshape(-1, 2)

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.model, "width": self.width, "height": self.height,
                "K": self.K.tolist(), "dist": self.dist.tolist()}


# ----------------------------------------------------------------------------------------------
# reading
# ----------------------------------------------------------------------------------------------
def read_camera(path: str | Path) -> Camera:
    """Read a camera calibration file (OpenCV FileStorage, ROS camera_info or Kalibr YAML)."""
    path = Path(path)
    text = _read_text(path)
    if _looks_like_filestorage(path, text):
        return _read_filestorage_camera(path)
    data = _load_yaml_or_json(path, text)
    if data is None:  # PyYAML could not read it: try OpenCV's reader before giving up
        return _read_filestorage_camera(path)
    if not isinstance(data, dict):
        raise InputError(f"{path}: not a camera calibration (top level is not a mapping)")
    return _camera_from_mapping(path, data)


def _read_text(path: Path) -> str:
    """The file's text (undecodable bytes replaced: FileStorage files may carry them in
    comments); one-line :class:`InputError` naming the file otherwise."""
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None


def _looks_like_filestorage(path: Path, text: str) -> bool:
    head = text.lstrip()[:200]
    return ("opencv-matrix" in text or head.startswith(("%YAML:", "<?xml")) or path.suffix.lower() == ".xml"
            or '"type_id"' in text)


def _load_yaml_or_json(path: Path, text: str) -> Any:
    import yaml

    if path.suffix.lower() == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}: not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
        except RecursionError:
            raise InputError(f"{path}: unreadable (lists or mappings nested too deeply)") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return None
    except RecursionError:
        raise InputError(f"{path}: unreadable (lists or mappings nested too deeply)") from None


def _open_filestorage(path: Path, what: str):
    """``cv2.FileStorage`` opened for reading, or a one-line :class:`InputError`."""
    import cv2

    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if b"!!binary" in raw:  # OpenCV's base64 reader can loop forever on damaged data
        raise InputError(f"{path}: not a readable {what} file (!!binary data is not supported; "
                         "write the numbers as text)")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # SystemError: the parser's error escaped the binding
        raise InputError(f"{path}: not a readable {what} file ({_cv_message(exc)})") from None
    if not fs.isOpened():
        raise InputError(f"{path}: not a readable {what} file")
    return fs


def _read_filestorage_camera(path: Path) -> Camera:
    import cv2

    fs = _open_filestorage(path, "calibration")
    try:
        K = _fs_matrix(fs, path, "camera_matrix", required=True)
        dist = _fs_matrix(fs, path, "distortion_coefficients", required=False)
        if dist is None:
            dist = _fs_matrix(fs, path, "dist_coeffs", required=False)
        if dist is None:
            raise InputError(f"{path}: key distortion_coefficients missing")
        width = _fs_int(fs, path, "image_width")
        height = _fs_int(fs, path, "image_height")
        model = PINHOLE
        node = fs.getNode("fisheye_model")
        if not node.empty() and node.isInt() and int(node.real()):
            model = FISHEYE
        node = fs.getNode("distortion_model")
        if not node.empty() and node.isString():
            model = _model_name(path, node.string())
    except (cv2.error, SystemError) as exc:
        raise InputError(f"{path}: not a readable calibration file ({_cv_message(exc)})") from None
    finally:
        fs.release()
    return _make_camera(path, K, dist, width, height, model)


#: OpenCV's FileStorage assertions, in words
_CV_MESSAGES = (
    ("nelems == m.total()", "the matrix data do not hold rows x cols numbers"),
    ("sizes_node.empty()", "a matrix without rows, cols or data"),
    ("readRawData", "the matrix data are not a plain list of numbers"),
    ("symbolToType", "unknown matrix element type (dt)"),
    ("Insufficient memory", "the matrix is too large"),
    ("isMap()", "the file is not a mapping of keys"),
)


def _cv_message(exc: Exception) -> str:
    if isinstance(exc, SystemError) and (exc.__cause__ or exc.__context__) is not None:
        exc = exc.__cause__ or exc.__context__
    raw = str(exc)
    for needle, words in _CV_MESSAGES:
        if needle in raw:
            return words
    text = raw.strip().splitlines()
    for line in text:
        if "error:" in line:
            return line.split("error:", 1)[1].strip()
    return text[-1] if text else "OpenCV error"


def _fs_matrix(fs, path: Path, key: str, required: bool) -> np.ndarray | None:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        if required:
            raise InputError(f"{path}: key {key} missing")
        return None
    import cv2

    if node.isSeq():  # a plain list of numbers
        return np.array([node.at(i).real() for i in range(node.size())], dtype=np.float64)
    try:
        mat = node.mat()
    except (cv2.error, SystemError) as exc:
        raise InputError(f"{path}: key {key} is not a readable matrix ({_cv_message(exc)})") from None
    if mat is None:
        raise InputError(f"{path}: key {key} is not a matrix")
    return np.asarray(mat, dtype=np.float64)


def _fs_int(fs, path: Path, key: str) -> int:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        raise InputError(f"{path}: key {key} missing")
    if not (node.isInt() or node.isReal()):
        raise InputError(f"{path}: key {key} is not a number")
    value = node.real()
    if not math.isfinite(value) or value != int(value) or value <= 0:
        raise InputError(f"{path}: key {key} is not a positive integer ({value})")
    return int(value)


def _camera_from_mapping(path: Path, data: dict) -> Camera:
    lower = {str(k).lower(): k for k in data}
    if "camera_matrix" in data:  # ROS camera_calibration YAML
        K = _ros_matrix(path, data, "camera_matrix")
        dkey = "distortion_coefficients" if "distortion_coefficients" in data else None
        if dkey is None:
            raise InputError(f"{path}: key distortion_coefficients missing")
        dist = _ros_matrix(path, data, dkey)
        width = _pos_int(path, data, "image_width")
        height = _pos_int(path, data, "image_height")
        model = _model_name(path, data.get("distortion_model", "plumb_bob"))
        return _make_camera(path, K, dist, width, height, model)
    if "k" in lower:  # a sensor_msgs/CameraInfo message dump (ROS 1: K D; ROS 2: k d)
        K = _flat_matrix(path, data[lower["k"]], lower["k"])
        dkey = lower.get("d")
        if dkey is None:
            raise InputError(f"{path}: key D missing")
        dist = _flat_matrix(path, data[dkey], dkey)
        width = _pos_int(path, data, lower.get("width", "width"))
        height = _pos_int(path, data, lower.get("height", "height"))
        model = _model_name(path, data.get(lower.get("distortion_model", "distortion_model"), "plumb_bob"))
        return _make_camera(path, K, dist, width, height, model)
    kalibr = _kalibr_camera(path, data)
    if kalibr is not None:
        return kalibr
    raise InputError(f"{path}: key camera_matrix missing")


#: Kalibr's distortion models as OpenCV's (radtan's k1 k2 r1 r2 are OpenCV's k1 k2 p1 p2)
_KALIBR_MODELS = {"radtan": PINHOLE, "none": PINHOLE, "equidistant": FISHEYE}


def _kalibr_camera(path: Path, data: dict) -> Camera | None:
    """A Kalibr calibration (``camchain.yaml``, ``camchain-imucam.yaml``: ``cam0``, ``cam1``
    ... each with ``camera_model``, ``intrinsics: [fu, fv, pu, pv]``, ``distortion_model``,
    ``distortion_coeffs``, ``resolution: [w, h]``; or one such camera at the top level): its
    first camera, or None when ``data`` is not one."""
    cams = sorted((k for k, v in data.items() if re.fullmatch(r"cam\d+", str(k)) and isinstance(v, dict)),
                  key=lambda k: int(str(k)[3:]))
    if cams:
        node, where = data[cams[0]], f"{cams[0]}."
    elif "intrinsics" in data and "camera_model" in data:
        node, where = data, ""
    else:
        return None
    kind = str(node.get("camera_model", "pinhole")).strip().lower()
    if kind != "pinhole":
        raise InputError(f"{path}: key {where}camera_model is {kind!r}; only Kalibr's pinhole model maps to "
                         "OpenCV's lens models")
    if "intrinsics" not in node:
        raise InputError(f"{path}: key {where}intrinsics missing")
    intr = _flat_matrix(path, node["intrinsics"], where + "intrinsics").ravel()
    if intr.size != 4:
        raise InputError(f"{path}: key {where}intrinsics has {intr.size} numbers, expected [fu, fv, pu, pv]")
    fu, fv, pu, pv = intr.tolist()
    name = str(node.get("distortion_model", "none")).strip().lower()
    if name not in _KALIBR_MODELS:
        raise InputError(f"{path}: key {where}distortion_model: unknown model {name!r} "
                         f"(known: {', '.join(sorted(_KALIBR_MODELS))})")
    dist = _flat_matrix(path, node.get("distortion_coeffs", []), where + "distortion_coeffs").ravel()
    if name == "none" and dist.size and np.any(dist != 0):
        raise InputError(f"{path}: key {where}distortion_coeffs given with distortion_model none")
    if name == "radtan" and dist.size != 4:
        raise InputError(f"{path}: key {where}distortion_coeffs has {dist.size} numbers, radtan takes 4 (k1 k2 r1 r2)")
    res = node.get("resolution")
    size = _flat_matrix(path, res, where + "resolution").ravel() if res is not None else np.zeros(0)
    if size.size != 2:
        raise InputError(f"{path}: key {where}resolution missing or not [width, height]")
    width = _pos_int(path, {f"{where}resolution[0]": size[0].item()}, f"{where}resolution[0]")
    height = _pos_int(path, {f"{where}resolution[1]": size[1].item()}, f"{where}resolution[1]")
    K = np.array([[fu, 0.0, pu], [0.0, fv, pv], [0.0, 0.0, 1.0]])
    return _make_camera(path, K, dist if dist.size else np.zeros(4), width, height, _KALIBR_MODELS[name])


def _ros_matrix(path: Path, data: dict, key: str) -> np.ndarray:
    node = data.get(key)
    if isinstance(node, dict):
        if "data" not in node:
            raise InputError(f"{path}: key {key}.data missing")
        values = _flat_matrix(path, node["data"], f"{key}.data")
        rows, cols = node.get("rows"), node.get("cols")
        if rows is not None and cols is not None:
            try:
                rows, cols = int(rows), int(cols)
            except (TypeError, ValueError, OverflowError):
                raise InputError(f"{path}: {key}.rows/cols are not integers") from None
            if rows * cols != values.size:
                raise InputError(f"{path}: {key} says {rows}x{cols} but holds {values.size} numbers")
            return values.reshape(rows, cols)
        return values
    return _flat_matrix(path, node, key)


def _flat_matrix(path: Path, node: Any, key: str) -> np.ndarray:
    try:
        arr = np.asarray(node, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{path}: key {key} is not a list of numbers") from None
    if arr.dtype == object or arr.ndim > 2:
        raise InputError(f"{path}: key {key} is not a list of numbers")
    return arr


def _pos_int(path: Path, data: dict, key: str) -> int:
    if key not in data:
        raise InputError(f"{path}: key {key} missing")
    value = data[key]
    if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
            or value != int(value) or value <= 0):
        raise InputError(f"{path}: key {key} is not a positive integer ({value!r})")
    return int(value)


def _model_name(path: Path, name: Any) -> str:
    key = str(name).strip().lower()
    if key not in _ROS_MODELS:
        raise InputError(f"{path}: key distortion_model: unknown model {name!r} "
                         f"(known: {', '.join(sorted(_ROS_MODELS))})")
    return _ROS_MODELS[key]


def _make_camera(path: Path, K: np.ndarray, dist: np.ndarray, width: int, height: int, model: str) -> Camera:
    K = np.asarray(K, dtype=np.float64)
    if K.size != 9 or (K.ndim == 2 and K.shape != (3, 3)):
        shape = "x".join(str(s) for s in K.shape) if K.ndim == 2 else f"{K.size} numbers"
        raise InputError(f"{path}: key camera_matrix is {shape}, expected 3x3")
    K = K.reshape(3, 3)
    if (not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0 or abs(K[2, 2] - 1) > 1e-9
            or np.any(K[2, :2] != 0) or K[1, 0] != 0):
        raise InputError(f"{path}: key camera_matrix is not a camera matrix [[fx 0 cx] [0 fy cy] [0 0 1]]")
    if K[0, 1] != 0:
        raise InputError(f"{path}: key camera_matrix has a skew of {K[0, 1]} (OpenCV's lens model ignores skew)")
    if np.abs(K).max() > MAX_PIXELS:
        raise InputError(f"{path}: key camera_matrix holds a number beyond {MAX_PIXELS:g} pixels")
    if max(width, height) > MAX_PIXELS:
        raise InputError(f"{path}: image size {width}x{height} is beyond {MAX_PIXELS:g} pixels")
    dist = np.asarray(dist, dtype=np.float64)
    if dist.ndim == 2 and 1 not in dist.shape:
        raise InputError(f"{path}: key distortion_coefficients is {dist.shape[0]}x{dist.shape[1]}, expected 1xN")
    dist = dist.ravel()
    if not np.all(np.isfinite(dist)):
        raise InputError(f"{path}: key distortion_coefficients holds a non-finite number")
    if dist.size and np.abs(dist).max() > MAX_DISTORTION:
        raise InputError(f"{path}: key distortion_coefficients holds a number beyond {MAX_DISTORTION:g}")
    if model == FISHEYE:
        if dist.size == 5 and dist[4] == 0:  # ROS tools sometimes pad equidistant to 5
            dist = dist[:4]
        if dist.size != 4:
            raise InputError(f"{path}: key distortion_coefficients has {dist.size} numbers, a fisheye camera takes 4")
    elif dist.size not in (0,) + _PINHOLE_DIST_SIZES:
        raise InputError(f"{path}: key distortion_coefficients has {dist.size} numbers "
                         "(OpenCV takes 4, 5, 8, 12 or 14)")
    return Camera(K, dist, width, height, model, name=path.name)


# ----------------------------------------------------------------------------------------------
# writing
# ----------------------------------------------------------------------------------------------
def write_camera(path: str | Path, camera: Camera, dialect: str = "opencv") -> None:
    """Write ``camera``: ``dialect="opencv"`` through ``cv2.FileStorage`` (the format follows
    the suffix: .yaml/.yml, .json, .xml), ``"ros"`` (camera_info calibration YAML) or
    ``"kalibr"`` (a camchain of one camera, ``cam0``; pinhole with k1 k2 p1 p2, or fisheye)."""
    path = Path(path)
    if dialect == "opencv":
        import cv2

        suffix = path.suffix.lower() if path.suffix.lower() in (".yaml", ".yml", ".json", ".xml") else ".yaml"
        fs = cv2.FileStorage("calibration" + suffix, cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
        fs.write("image_width", int(camera.width))
        fs.write("image_height", int(camera.height))
        fs.write("camera_matrix", camera.K)
        fs.write("distortion_coefficients", camera.dist.reshape(1, -1) if camera.dist.size else np.zeros((1, 5)))
        fs.write("fisheye_model", 1 if camera.model == FISHEYE else 0)
        write_atomic(path, fs.releaseAndGetString())
    elif dialect == "ros":
        dist = camera.dist if camera.dist.size else np.zeros(5)
        if camera.model == FISHEYE:
            model = "equidistant"
        else:
            model = "plumb_bob" if dist.size <= 5 else "rational_polynomial"
            if dist.size == 4:
                dist = np.append(dist, 0.0)
        P = np.zeros((3, 4))
        P[:, :3] = camera.K
        lines = [
            f"image_width: {camera.width}",
            f"image_height: {camera.height}",
            f"camera_name: {camera.name or 'camera'}",
            "camera_matrix:", "  rows: 3", "  cols: 3", f"  data: {_yaml_list(camera.K.ravel())}",
            f"distortion_model: {model}",
            "distortion_coefficients:", "  rows: 1", f"  cols: {dist.size}", f"  data: {_yaml_list(dist)}",
            "rectification_matrix:", "  rows: 3", "  cols: 3", f"  data: {_yaml_list(np.eye(3).ravel())}",
            "projection_matrix:", "  rows: 3", "  cols: 4", f"  data: {_yaml_list(P.ravel())}",
        ]
        write_atomic(path, "\n".join(lines) + "\n")
    elif dialect == "kalibr":
        dist = camera.dist if camera.dist.size else np.zeros(4)
        if camera.model == FISHEYE:
            model = "equidistant"
        elif dist.size > 4 and np.any(dist[4:] != 0):
            raise ValueError("Kalibr's radtan model holds k1 k2 p1 p2 only: this camera has k3 or more")
        else:
            model = "radtan"
        fx, fy, cx, cy = camera.K[0, 0], camera.K[1, 1], camera.K[0, 2], camera.K[1, 2]
        lines = ["cam0:", "  camera_model: pinhole", f"  intrinsics: {_yaml_list([fx, fy, cx, cy])}",
                 f"  distortion_model: {model}", f"  distortion_coeffs: {_yaml_list(dist[:4])}",
                 f"  resolution: [{camera.width}, {camera.height}]"]
        write_atomic(path, "\n".join(lines) + "\n")
    else:
        raise ValueError(f"unknown camera file dialect {dialect!r} (opencv, ros, kalibr)")


def _yaml_list(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


# ----------------------------------------------------------------------------------------------
# hand-eye
# ----------------------------------------------------------------------------------------------
_T_KEYS_CAMERA_END = ("T_camera_end", "T_camera_gripper", "T_cam_end")
_T_KEYS_END_CAMERA = ("T_end_camera", "T_gripper_camera", "T_cam2gripper", "cam2gripper")
_T_KEYS_PLAIN = ("T", "transform", "matrix", "hand_eye")
_R_KEYS_END_CAMERA = (("R_cam2gripper", "t_cam2gripper"), ("R_end_camera", "t_end_camera"))
_R_KEYS_CAMERA_END = (("R_camera_end", "t_camera_end"),)
_R_KEYS_PLAIN = (("R", "t"), ("rotation", "translation"))


def read_hand_eye(path: str | Path | None, inverse: bool = False) -> np.ndarray:
    """``T_camera_end (4, 4)`` from a YAML / JSON / FileStorage file; ``None`` gives identity.

    Accepted contents: a bare 4x4 list; ``T_camera_end`` (4x4); ``T_end_camera`` or OpenCV's
    ``R_cam2gripper`` + ``t_cam2gripper`` (inverted, as named); an unnamed ``T`` / ``R`` + ``t``
    (``R`` 3x3, a rotation vector of 3 or a quaternion ``[x, y, z, w]``).  ``inverse=True``
    says an unnamed transform is ``cv2.calibrateHandEye`` output (camera-to-gripper, that is
    ``T_end_camera``) and inverts it.  Optional ``units: mm`` scales the translation to metres.
    """
    if path is None:
        return np.eye(4)
    path = Path(path)
    text = _read_text(path)
    if _looks_like_filestorage(path, text):
        data = _filestorage_to_dict(path)
    else:
        data = _load_yaml_or_json(path, text)
        if data is None:
            data = _filestorage_to_dict(path)
    named, T = _hand_eye_from_data(path, data)
    if named is not None and inverse and named == "camera_end":
        raise InputError(f"{path}: holds T_camera_end, but the camera-to-gripper flag says it is T_end_camera")
    if named == "end_camera" or (named is None and inverse):
        T = invert(T)
    return T


def _filestorage_to_dict(path: Path) -> dict:
    import cv2

    fs = _open_filestorage(path, "hand-eye")
    try:
        return _filestorage_items(fs)
    except (cv2.error, SystemError) as exc:
        raise InputError(f"{path}: not a readable hand-eye file ({_cv_message(exc)})") from None
    finally:
        fs.release()


def _filestorage_items(fs) -> dict:
    out: dict[str, Any] = {}
    root = fs.root()
    for key in root.keys():  # noqa: SIM118 (a cv2.FileNode, not a dict)
        node = root.getNode(key)
        if node.isString():
            out[key] = node.string()
        elif node.isInt() or node.isReal():
            out[key] = node.real()
        elif node.isSeq():
            out[key] = [node.at(i).real() for i in range(node.size())]
        else:
            mat = node.mat()
            if mat is not None:
                out[key] = np.asarray(mat, dtype=np.float64).tolist()
    return out


def _hand_eye_from_data(path: Path, data: Any) -> tuple[str | None, np.ndarray]:
    scale = 1.0
    if isinstance(data, dict):
        units = data.get("units", "m")
        if units not in ("m", "mm"):
            raise InputError(f"{path}: key units must be m or mm, not {units!r}")
        scale = 0.001 if units == "mm" else 1.0
        for named, keys in (("camera_end", _T_KEYS_CAMERA_END), ("end_camera", _T_KEYS_END_CAMERA),
                            (None, _T_KEYS_PLAIN)):
            for key in keys:
                if key in data:
                    return named, _as_transform(path, data[key], key, scale)
        for named, pairs in (("end_camera", _R_KEYS_END_CAMERA), ("camera_end", _R_KEYS_CAMERA_END),
                             (None, _R_KEYS_PLAIN)):
            for rkey, tkey in pairs:
                if rkey in data or tkey in data:
                    if rkey not in data:
                        raise InputError(f"{path}: key {rkey} missing (beside {tkey})")
                    if tkey not in data:
                        raise InputError(f"{path}: key {tkey} missing (beside {rkey})")
                    R = _as_rotation(path, data[rkey], rkey)
                    t = _flat_matrix(path, data[tkey], tkey).ravel()
                    if t.size != 3:
                        raise InputError(f"{path}: key {tkey} has {t.size} numbers, expected 3")
                    return named, _rigid(path, R, t * scale, rkey)
        raise InputError(f"{path}: key T_camera_end missing (or T_end_camera, R + t, R_cam2gripper + t_cam2gripper)")
    if isinstance(data, list):
        return None, _as_transform(path, data, "matrix", 1.0)
    raise InputError(f"{path}: not a hand-eye transform (expected a mapping or a 4x4 list)")


def _as_transform(path: Path, node: Any, key: str, scale: float) -> np.ndarray:
    arr = _flat_matrix(path, node, key)
    if arr.size == 16:
        T = arr.reshape(4, 4)
    elif arr.size == 12:
        T = np.vstack([arr.reshape(3, 4), [0, 0, 0, 1]])
    else:
        shape = "x".join(str(s) for s in arr.shape)
        raise InputError(f"{path}: key {key} is {shape}, expected 4x4")
    if np.abs(T[3] - np.array([0, 0, 0, 1.0])).max() > 1e-9:
        raise InputError(f"{path}: key {key}: the last row is not 0 0 0 1")
    return _rigid(path, T[:3, :3], T[:3, 3] * scale, key)


def _as_rotation(path: Path, node: Any, key: str) -> np.ndarray:
    arr = _flat_matrix(path, node, key)
    if arr.size == 9:
        return arr.reshape(3, 3)
    if arr.size == 3:
        import cv2

        return cv2.Rodrigues(arr.reshape(3, 1))[0]
    if arr.size == 4:
        from scipy.spatial.transform import Rotation

        q = arr.ravel()
        if abs(np.linalg.norm(q) - 1) > 1e-3:
            raise InputError(f"{path}: key {key}: quaternion is not unit length")
        return Rotation.from_quat(q).as_matrix()
    raise InputError(f"{path}: key {key} has {arr.size} numbers, expected 3x3, a rotation vector or a quaternion")


def _rigid(path: Path, R: np.ndarray, t: np.ndarray, key: str) -> np.ndarray:
    R = np.asarray(R, dtype=np.float64)
    if not np.all(np.isfinite(R)) or not np.all(np.isfinite(t)):
        raise InputError(f"{path}: key {key} holds a non-finite number")
    if np.abs(t).max(initial=0.0) > 1e6:
        raise InputError(f"{path}: key {key}: a translation beyond 1e6 m is not a hand-eye transform")
    if np.abs(R).max() > 1.001 or np.abs(R.T @ R - np.eye(3)).max() > 1e-3 or np.linalg.det(R) < 0:
        raise InputError(f"{path}: key {key}: the rotation is not orthonormal (or is a reflection)")
    U, _, Vt = np.linalg.svd(R)  # re-orthonormalise printed rounding away
    R = U @ Vt
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t, dtype=np.float64).ravel()
    return T


def write_hand_eye(path: str | Path, T_camera_end: np.ndarray, camera_to_gripper: bool = False) -> None:
    """Write ``T_camera_end`` as YAML (JSON when the suffix is .json).  ``camera_to_gripper``
    writes its inverse under the unnamed key ``T``, as ``cv2.calibrateHandEye`` output would be
    (read it back with ``inverse=True``)."""
    path = Path(path)
    T = np.asarray(T_camera_end, dtype=np.float64)
    if camera_to_gripper:
        data = {"T": invert(T).tolist()}
    else:
        data = {"T_camera_end": T.tolist()}
    if path.suffix.lower() == ".json":
        write_atomic(path, json.dumps(data, indent=1) + "\n")
    else:
        key = next(iter(data))
        rows = "\n".join(f"  - {_yaml_list(row)}" for row in data[key])
        write_atomic(path, f"# T_camera_end maps the swinging end's frame to the camera frame; metres\n{key}:\n{rows}\n")


__all__ = ["FISHEYE", "PINHOLE", "Camera", "read_camera", "read_hand_eye", "write_camera", "write_hand_eye"]
