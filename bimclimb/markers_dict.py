"""OpenCV's predefined ArUco dictionaries: names and sizes (ids are 0 .. size-1).

Kept as a table so the compiler need not import OpenCV; a test checks it against
``cv2.aruco.getPredefinedDictionary``.
"""

from __future__ import annotations

DICTIONARIES: dict[str, int] = {
    **{f"DICT_{b}X{b}_{n}": n for b in (4, 5, 6, 7) for n in (50, 100, 250, 1000)},
    "DICT_ARUCO_ORIGINAL": 1024,
    "DICT_APRILTAG_16h5": 30,
    "DICT_APRILTAG_25h9": 35,
    "DICT_APRILTAG_36h10": 2320,
    "DICT_APRILTAG_36h11": 587,
    "DICT_ARUCO_MIP_36h12": 250,
}


def dictionary_size(name: str) -> int | None:
    """Number of ids in the dictionary ``name`` (case-insensitive prefix ``DICT_`` optional),
    or None when it is not an OpenCV predefined dictionary."""
    return DICTIONARIES.get(canonical_name(name) or "")


def canonical_name(name: str) -> str | None:
    key = name.strip()
    if not key.upper().startswith("DICT_"):
        key = "DICT_" + key
    for known in DICTIONARIES:
        if known.upper() == key.upper():
            return known
    return None
