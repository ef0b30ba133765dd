"""Stage 7, assemble: stage outputs -> the :class:`~bimclimb.climbmap.ClimbingMap` model.

Deterministic: walls are ordered by (GlobalId, part), markers by (dictionary, id), frames by
(kind, GlobalId); coordinates are rounded to 1e-10 m so the same input gives the same bytes.
"""

from __future__ import annotations

import numpy as np

from ..climbmap import SCHEMA_VERSION, ClimbingMap, Frame, Marker, Source, Wall
from .frames import FrameOut
from .markers import MarkerOut
from .walls import WallPart

DIGITS = 10


def _r(a) -> list:
    arr = np.asarray(a, dtype=float)
    out = np.round(arr, DIGITS) + 0.0  # + 0.0 turns -0.0 into 0.0
    return out.tolist()


def _key(p: np.ndarray) -> tuple:
    """Order of points: lowest z first, then y, then x (rounded so noise cannot flip it)."""
    q = np.round(np.asarray(p, dtype=float), 9)
    return (q[2], q[1], q[0])


def canonical_polygon(poly: np.ndarray) -> np.ndarray:
    """The same cyclic polygon starting at its lowest vertex (see :func:`_key`), so both
    geometry paths write the same bytes."""
    start = min(range(poly.shape[0]), key=lambda i: _key(poly[i]))
    return np.roll(poly, -start, axis=0)


def canonical_ends(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A cylinder's ends with the lower one first."""
    return (p0, p1) if _key(p0) <= _key(p1) else (p1, p0)


def _unit(n: np.ndarray) -> list[float]:
    n = np.asarray(n, dtype=float)
    return _r(n / np.linalg.norm(n))


def assemble(source: Source, walls: list[WallPart], markers: list[MarkerOut], frames: list[FrameOut]) -> ClimbingMap:
    walls = sorted(walls, key=lambda w: (w.info.guid, w.part))
    wall_ids: dict[tuple[int, int], list[int]] = {}
    for i, w in enumerate(walls):
        wall_ids.setdefault((w.panel_index, w.face_index), []).append(i)

    from ..kernels.polygon import point_in_convex

    marker_models = []
    by_wall: dict[int, list[int]] = {}
    for m in sorted(markers, key=lambda m: (m.spec.dictionary, m.spec.marker_id)):
        candidates = wall_ids.get((m.panel_index, m.face_index), [])
        centre = m.corners.mean(axis=0)
        wall_id = next(
            (i for i in candidates if point_in_convex(centre, walls[i].polygon, walls[i].normal, 1e-6)),
            candidates[0] if candidates else -1,
        )
        by_wall.setdefault(wall_id, []).append(m.spec.marker_id)
        marker_models.append(
            Marker.model_construct(
                id=m.spec.marker_id,
                dictionary=m.spec.dictionary,
                size=round(m.size, DIGITS),
                wall_id=wall_id,
                guid=m.spec.info.guid,
                name=m.spec.info.name,
                ifc_class=m.spec.info.ifc_class,
                storey=m.spec.info.storey,
                corners=_r(m.corners),
                T_world_marker=_r(m.T_world_marker),
                fit_residual=float(np.round(m.residual, 12)),
            )
        )
    wall_models = [
        Wall.model_construct(
            id=i,
            guid=w.info.guid,
            part=w.part,
            name=w.info.name,
            ifc_class=w.info.ifc_class,
            curtain_wall=w.info.container,
            storey=w.info.storey,
            polygon=_r(canonical_polygon(w.polygon)),
            normal=_unit(w.normal),
            area=round(w.area, DIGITS),
            thickness=round(w.thickness, DIGITS),
            side=w.side,
            marker_ids=sorted(by_wall.get(i, [])),
        )
        for i, w in enumerate(walls)
    ]
    frames = sorted(frames, key=lambda f: (f.kind, f.info.guid))
    ends = [canonical_ends(f.cylinder.p0, f.cylinder.p1) for f in frames]
    # round every end and radius in one call each (thousands of members)
    p0s = _r(np.array([e[0] for e in ends]).reshape(-1, 3))
    p1s = _r(np.array([e[1] for e in ends]).reshape(-1, 3))
    radii = _r(np.array([f.cylinder.radius for f in frames], dtype=float))
    frame_models = [
        Frame.model_construct(
            id=i,
            guid=f.info.guid,
            name=f.info.name,
            ifc_class=f.info.ifc_class,
            kind=f.kind,
            storey=f.info.storey,
            p0=p0s[i],
            p1=p1s[i],
            radius=radii[i],
            exact=f.cylinder.exact,
        )
        for i, f in enumerate(frames)
    ]
    # the stage outputs are typed and checked already: build the models without
    # re-validating thousands of entries (tests validate compiled maps against the schema)
    return ClimbingMap.model_construct(
        schema_version=SCHEMA_VERSION, units="m", frame="world",
        source=source, walls=wall_models, markers=marker_models, frames=frame_models,
    )
