"""Stage 7, assemble: stage outputs -> the :class:`~bimclimb.climbmap.ClimbingMap` model.

Deterministic: walls are ordered by (GlobalId, part), markers by (dictionary, id), frames by
(kind, GlobalId); coordinates are rounded to 1e-10 m so the same input gives the same bytes.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import ValidationError

from ..climbmap import SCHEMA_VERSION, ClimbingMap, Source
from ..errors import ModelError, validation_message
from .frames import FrameOut
from .markers import MarkerOut
from .walls import WallPart

DIGITS = 10


def _r(a) -> list:
    arr = np.asarray(a, dtype=float)
    out = np.round(arr, DIGITS) + 0.0  # + 0.0 turns -0.0 into 0.0
    return out.tolist()


# Order of points: lowest z first, then y, then x, on coordinates rounded to 1e-9 m so
# noise cannot flip it.


def canonical_polygon(poly: np.ndarray) -> np.ndarray:
    """The same cyclic polygon starting at its lowest vertex, so both geometry paths write
    the same bytes."""
    q = np.round(poly, 9)
    start = int(np.lexsort((q[:, 0], q[:, 1], q[:, 2]))[0])
    return np.concatenate([poly[start:], poly[:start]]) if start else poly


def canonical_ends(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cylinder ends ``(n, 3)`` each, swapped row by row so the lower end comes first."""
    a, b = np.round(p0, 9), np.round(p1, 9)
    swap = (b[:, 2] < a[:, 2]) | ((b[:, 2] == a[:, 2]) & ((b[:, 1] < a[:, 1]) | ((b[:, 1] == a[:, 1]) & (b[:, 0] < a[:, 0]))))
    return np.where(swap[:, None], p1, p0), np.where(swap[:, None], p0, p1)


def _validated(data: dict) -> ClimbingMap:
    """The map validated by pydantic's public API in one call (its Rust core walks the whole
    tree: about as fast as building unvalidated models entry by entry in Python); a value
    the format refuses is a :class:`~bimclimb.errors.ModelError` naming the element's GlobalId."""
    try:
        return ClimbingMap.model_validate(data)
    except ValidationError as exc:
        loc = exc.errors()[0].get("loc", ())
        guid = None
        if len(loc) >= 2 and loc[0] in ("walls", "markers", "frames") and isinstance(loc[1], int):
            guid = data[loc[0]][loc[1]].get("guid")
        raise ModelError(f"{guid or data['source'].file}: {validation_message(exc)}") from None



def _hull_rows(hulls: list) -> list[dict | None]:
    """Hulls as map rows, every vertex rounded in one call (thousands of hulls)."""
    present = [h for h in hulls if h is not None]
    if not present:
        return [None] * len(hulls)
    verts = _r(np.concatenate([h.vertices for h in present]))
    faces = np.concatenate([h.faces for h in present]).tolist()
    out: list[dict | None] = []
    at = fat = 0
    for h in hulls:
        if h is None:
            out.append(None)
            continue
        n, m = h.vertices.shape[0], h.faces.shape[0]
        out.append({"vertices": verts[at:at + n], "faces": faces[fat:fat + m]})
        at += n
        fat += m
    return out


def _polygon_rows(polygons: list[np.ndarray]) -> list[list]:
    """Polygons ``(k, 3)`` as rounded nested lists, every vertex rounded in one call."""
    if not polygons:
        return []
    flat = _r(np.concatenate([np.asarray(p, dtype=float).reshape(-1, 3) for p in polygons]))
    out = []
    at = 0
    for p in polygons:
        n = len(p)
        out.append(flat[at:at + n])
        at += n
    return out


def _canonical_polygon_rows(polygons: list[np.ndarray]) -> list[list]:
    """``_polygon_rows([canonical_polygon(p) for p in polygons])``, the same lists: every
    vertex rounded (to 1e-9 m for the order, to ``DIGITS`` for the map) in one call each,
    each polygon's lowest vertex found on those plain floats (lexsort's order: z, y, x, the
    first of equals)."""
    if not polygons:
        return []
    stacked = np.concatenate([np.asarray(p, dtype=float).reshape(-1, 3) for p in polygons])
    keys = np.round(stacked, 9).tolist()
    flat = _r(stacked)
    out = []
    at = 0
    for p in polygons:
        n = len(p)
        ring = keys[at:at + n]
        start = min(range(n), key=lambda i: (ring[i][2], ring[i][1], ring[i][0]))
        rows = flat[at:at + n]
        out.append(rows[start:] + rows[:start] if start else rows)
        at += n
    return out


def _cylinder_rows(decompositions: list) -> list[list[dict] | None]:
    """Cylinder decompositions as map rows, every end and radius rounded in one call each."""
    present = [d for d in decompositions if d is not None]
    if not present:
        return [None] * len(decompositions)
    p0 = _r(np.concatenate([d.p0 for d in present]))
    p1 = _r(np.concatenate([d.p1 for d in present]))
    radii = _r(np.concatenate([d.radius for d in present]))
    out: list[list[dict] | None] = []
    at = 0
    for d in decompositions:
        if d is None:
            out.append(None)
            continue
        out.append([{"p0": p0[k], "p1": p1[k], "radius": radii[k]} for k in range(at, at + len(d))])
        at += len(d)
    return out

def _unit(n: np.ndarray) -> list[float]:
    n = np.asarray(n, dtype=float)
    return _r(n / np.linalg.norm(n))


def _unit_rows(normals: list[np.ndarray]) -> list[list[float]]:
    """``[_unit(n) for n in normals]``, the same lists: each vector divided by its
    ``np.linalg.norm`` (the same dot product), all rounded in one call."""
    if not normals:
        return []
    units = []
    for n in normals:
        n = np.asarray(n, dtype=float).ravel()
        units.append(n / math.sqrt(n.dot(n)))
    return _r(np.array(units))


def assemble(source: Source, walls: list[WallPart], markers: list[MarkerOut], frames: list[FrameOut]) -> ClimbingMap:
    walls = sorted(walls, key=lambda w: (w.info.guid, w.part))
    wall_ids: dict[tuple[int, int], list[int]] = {}
    for i, w in enumerate(walls):
        wall_ids.setdefault((w.panel_index, w.face_index), []).append(i)

    from ..kernels.polygon import point_in_convex

    marker_rows = []
    by_wall: dict[int, list[int]] = {}
    markers = sorted(markers, key=lambda m: (m.spec.dictionary, m.spec.marker_id))
    # every marker's corners and pose rounded in one call each (thousands of markers)
    corners = _r(np.array([m.corners for m in markers], dtype=float).reshape(-1, 4, 3))
    poses = _r(np.array([m.T_world_marker for m in markers], dtype=float).reshape(-1, 4, 4))
    residuals = np.round(np.array([m.residual for m in markers], dtype=float), 12).tolist()
    for k, m in enumerate(markers):
        candidates = wall_ids.get((m.panel_index, m.face_index), [])
        if len(candidates) == 1:
            wall_id = candidates[0]
        else:
            centre = m.corners.mean(axis=0)
            wall_id = next(
                (i for i in candidates if point_in_convex(centre, walls[i].polygon, walls[i].normal, 1e-6)),
                candidates[0] if candidates else -1,
            )
        by_wall.setdefault(wall_id, []).append(m.spec.marker_id)
        marker_rows.append(
            {
                "id": m.spec.marker_id,
                "dictionary": m.spec.dictionary,
                "size": round(m.size, DIGITS),
                "wall_id": wall_id,
                "guid": m.spec.info.guid,
                "name": m.spec.info.name,
                "ifc_class": m.spec.info.ifc_class,
                "storey": m.spec.info.storey,
                "corners": corners[k],
                "T_world_marker": poses[k],
                "fit_residual": residuals[k],
            }
        )
    polygons = _canonical_polygon_rows([w.polygon for w in walls])
    normals = _unit_rows([w.normal for w in walls])
    wall_rows = [
        {
            "id": i,
            "guid": w.info.guid,
            "part": w.part,
            "name": w.info.name,
            "ifc_class": w.info.ifc_class,
            "curtain_wall": w.info.container,
            "storey": w.info.storey,
            "polygon": polygons[i],
            "normal": normals[i],
            "area": round(w.area, DIGITS),
            "thickness": round(w.thickness, DIGITS),
            "side": w.side,
            "marker_ids": sorted(by_wall.get(i, [])),
        }
        for i, w in enumerate(walls)
    ]
    frames = sorted(frames, key=lambda f: (f.kind, f.info.guid))
    # order and round every end and radius in one call each (thousands of members)
    e0, e1 = canonical_ends(np.array([f.cylinder.p0 for f in frames]).reshape(-1, 3),
                            np.array([f.cylinder.p1 for f in frames]).reshape(-1, 3))
    p0s, p1s = _r(e0), _r(e1)
    radii = _r(np.array([f.cylinder.radius for f in frames], dtype=float))
    hulls = _hull_rows([f.hull for f in frames])
    parts = _cylinder_rows([f.cylinders for f in frames])
    frame_rows = [
        {
            "id": i,
            "guid": f.info.guid,
            "name": f.info.name,
            "ifc_class": f.info.ifc_class,
            "kind": f.kind,
            "storey": f.info.storey,
            "p0": p0s[i],
            "p1": p1s[i],
            "radius": radii[i],
            "exact": f.cylinder.exact,
            "hull": hulls[i],
            "cylinders": parts[i],
        }
        for i, f in enumerate(frames)
    ]
    return _validated({
        "schema_version": SCHEMA_VERSION, "units": "m", "frame": "world",
        "source": source, "walls": wall_rows, "markers": marker_rows, "frames": frame_rows,
    })
