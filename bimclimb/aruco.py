"""The ArUco conventions, in one place: dictionary names, marker cell grids, corner order.

- **Dictionaries**: OpenCV's predefined ones, by name (``DICT_4X4_50``; the ``DICT_`` prefix
  and the case are optional on input, :func:`canonical_name`).  Their sizes are kept as a
  table (:data:`DICTIONARIES`) so the compiler and the validator need not import OpenCV; a
  test checks it against ``cv2.aruco.getPredefinedDictionary``.
- **Cell grid** (:func:`marker_cells`): the marker's modules *including* its one-module black
  border, ``(n, n)`` bool with **True = black**, row 0 at the top of the marker image (+y of
  the marker frame {A}), column 0 at its left (-x of {A}) — exactly
  ``cv2.aruco.generateImageMarker(d, id, n, borderBits=1) < 128``.  Every drawing of a
  marker (PDF sheets, renders, 3D preview, MCAP scene) is made from this one grid.
- **Corner order**: TL, TR, BR, BL of the marker image (:data:`CORNER_ORDER`), the order of
  ``cv2.aruco.ArucoDetector.detectMarkers``' corners; in {A} (origin at the centre of the
  visible face, +x right, +y up, +z out of the face, see ``docs/conventions.md``)
  they are (-s/2, s/2, 0), (s/2, s/2, 0), (s/2, -s/2, 0), (-s/2, -s/2, 0)
  (:func:`corners_in_marker_frame`, :func:`marker_corners_world`).

OpenCV is imported only by the functions that need it.
"""

from __future__ import annotations

from functools import cache, lru_cache

import numpy as np

from .errors import InputError

DICTIONARIES: dict[str, int] = {
    **{f"DICT_{b}X{b}_{n}": n for b in (4, 5, 6, 7) for n in (50, 100, 250, 1000)},
    "DICT_ARUCO_ORIGINAL": 1024,
    "DICT_APRILTAG_16h5": 30,
    "DICT_APRILTAG_25h9": 35,
    "DICT_APRILTAG_36h10": 2320,
    "DICT_APRILTAG_36h11": 587,
    "DICT_ARUCO_MIP_36h12": 250,
}

#: the dictionary of markers when nothing says otherwise
DEFAULT_DICTIONARY = "DICT_4X4_50"

#: the order of a marker's four corners everywhere (map, detector, renders, sheets)
CORNER_ORDER = ("TL", "TR", "BR", "BL")

# (x, y) signs of TL, TR, BR, BL in {A}
_CORNER_SIGNS = np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])


# ----------------------------------------------------------------------------------------
# dictionaries
# ----------------------------------------------------------------------------------------
def canonical_name(name: str) -> str | None:
    """OpenCV's spelling of the dictionary ``name`` (``DICT_`` prefix and case optional),
    or None when it is not an OpenCV predefined dictionary."""
    return _canonical_name(name) if type(name) is str else _canonical_name.__wrapped__(name)


@lru_cache(maxsize=1024)  # (a compile asks once per marker, of a few names)
def _canonical_name(name: str) -> str | None:
    key = name.strip()
    if not key.upper().startswith("DICT_"):
        key = "DICT_" + key
    for known in DICTIONARIES:
        if known.upper() == key.upper():
            return known
    return None


def dictionary_size(name: str) -> int | None:
    """Number of ids in the dictionary ``name`` (ids are 0 .. size-1), or None when it is
    not an OpenCV predefined dictionary."""
    return DICTIONARIES.get(canonical_name(name) or "")


def require_dictionary(name: str) -> str:
    """:func:`canonical_name`, or :class:`InputError` naming the valid ones."""
    canon = canonical_name(name)
    if canon is None:
        raise InputError(f"unknown dictionary {name!r} (valid: {', '.join(DICTIONARIES)})")
    return canon


def check_id(dictionary: str, marker_id: int) -> str:
    """The canonical dictionary name; :class:`InputError` when ``marker_id`` is not one of its ids."""
    name = require_dictionary(dictionary)
    if not 0 <= int(marker_id) < DICTIONARIES[name]:
        raise InputError(f"marker id {marker_id} is not in {name} (ids 0..{DICTIONARIES[name] - 1})")
    return name


@cache
def cv2_dictionary(name: str):
    """OpenCV's ``cv2.aruco.Dictionary`` of ``name`` (:class:`InputError` when unknown)."""
    import cv2

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, require_dictionary(name)))


def marker_modules(dictionary: str) -> int:
    """Side of the cell grid in modules: the dictionary's bits plus the two border modules."""
    return int(cv2_dictionary(dictionary).markerSize) + 2


# ----------------------------------------------------------------------------------------
# cell grids and images
# ----------------------------------------------------------------------------------------
@lru_cache(maxsize=1024)
def marker_cells(dictionary: str, marker_id: int) -> np.ndarray:
    """The marker's cells, black border included: ``(n, n)`` bool, **True = black**, row 0
    at the top of the marker image (+y of {A}), column 0 at its left.  Read-only.
    :class:`InputError` for an unknown dictionary or an id outside it."""
    import cv2

    name = check_id(dictionary, marker_id)
    d = cv2_dictionary(name)
    n = int(d.markerSize) + 2
    img = cv2.aruco.generateImageMarker(d, int(marker_id), n, borderBits=1)
    cells = np.asarray(img) < 128
    cells.setflags(write=False)
    return cells


def marker_image(dictionary: str, marker_id: int, module_px: int = 1, quiet_zone: int = 0) -> np.ndarray:
    """Grey ``uint8`` image of the marker (0 black, 255 white), ``module_px`` pixels a
    module, with ``quiet_zone`` modules of white around the black border."""
    img = np.where(marker_cells(dictionary, marker_id), 0, 255).astype(np.uint8)
    if quiet_zone:
        img = np.pad(img, int(quiet_zone), constant_values=255)
    return np.kron(img, np.ones((int(module_px), int(module_px)), np.uint8)) if module_px != 1 else img


# ----------------------------------------------------------------------------------------
# corners
# ----------------------------------------------------------------------------------------
def corners_in_marker_frame(size: float) -> np.ndarray:
    """``(4, 3)``: TL, TR, BR, BL of a marker of side ``size`` in its own frame {A}."""
    h = float(size) / 2.0
    out = np.zeros((4, 3))  # np.column_stack([signs * h, zeros]), without its overhead
    out[:, :2] = _CORNER_SIGNS * h
    return out


def corners_2d(size: float) -> np.ndarray:
    """``(4, 2)``: TL, TR, BR, BL of a square of side ``size`` centred at the origin, in its
    own (right, up) axes."""
    return _CORNER_SIGNS * (float(size) / 2.0)


def marker_corners_world(T_world_marker, size: float) -> np.ndarray:
    """``(4, 3)``: TL, TR, BR, BL in world of a marker of side ``size`` at ``T_world_marker``."""
    T = np.asarray(T_world_marker, dtype=float)
    return corners_in_marker_frame(size) @ T[:3, :3].T + T[:3, 3]
