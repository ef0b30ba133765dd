"""The geometry stage's fast path: straight extrusions read from their IFC parameters.

Most panels, mullions, transoms, markers and many beams and columns are one
``IfcExtrudedAreaSolid`` of a rectangle, circle or polyline profile, extruded at right
angles to it.  Their geometry is a right prism known exactly from a few attributes, so they
need no meshing: reading them costs tens of microseconds an element against a few hundred
for the geometry kernel.  Anything else — booleans, openings, oblique or tapered extrusions,
curved or hollow profiles, scaled mapped items, several Body items — goes to the kernel
(:mod:`.geometry`).  ``tests/test_fast_path.py`` proves both paths give the same map.

Length contract: ``ifc_length * unit_scale = metres``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import ifcopenshell
import numpy as np

from ..kernels.polygon import drop_collinear
from .classify import ElementInfo


@dataclass(frozen=True)
class Prism:
    """A right prism: ``profile: (k, 2)`` (CCW, metres) in the XY plane of
    ``matrix: (4, 4)`` (T_world_solid), extruded along +Z of that frame by ``depth``.
    A circle profile has ``radius`` set and ``profile`` as its 64-gon (for bounds only).
    ``placement`` is the element's object placement (T_world_element); ``key`` identifies
    the local shape (profile, depth) for caching per-shape analysis."""

    key: str
    placement: np.ndarray
    matrix: np.ndarray
    profile: np.ndarray
    depth: float
    radius: float | None = None

    @property
    def vertices(self) -> np.ndarray:
        """World vertices ``(2k, 3)``: the profile at z = 0, then at z = depth."""
        k = self.profile.shape[0]
        local = np.zeros((2 * k, 3))
        local[:k, :2] = self.profile
        local[k:, :2] = self.profile
        local[k:, 2] = self.depth
        return local @ self.matrix[:3, :3].T + self.matrix[:3, 3]


class _Unsupported(Exception):
    pass


class PlacementResolver:
    """World matrices of ``IfcLocalPlacement`` chains, each placement computed once."""

    def __init__(self, unit_scale: float):
        self.scale = unit_scale
        self.cache: dict[int, np.ndarray] = {}

    def __call__(self, placement) -> np.ndarray:
        if placement is None:
            return np.eye(4)
        key = placement.id()
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        if not placement.is_a("IfcLocalPlacement"):
            raise _Unsupported(placement.is_a())
        parent = self(placement.PlacementRelTo)
        m = parent @ axis2placement(placement.RelativePlacement, self.scale)
        self.cache[key] = m
        return m


def _unit(v: Sequence[float]) -> np.ndarray:
    a = np.array(v, dtype=float)
    n = math.sqrt(float(a @ a))
    if n == 0:
        raise _Unsupported("zero direction")
    return a / n


def axis2placement(p, scale: float) -> np.ndarray:
    """4x4 of an IfcAxis2Placement3D / 2D (location scaled to metres)."""
    m = np.eye(4)
    if p is None:
        return m
    loc = p.Location.Coordinates if p.Location is not None else (0.0, 0.0, 0.0)
    if p.is_a("IfcAxis2Placement3D"):
        z = _unit(p.Axis.DirectionRatios) if p.Axis is not None else np.array([0.0, 0.0, 1.0])
        x = _unit(p.RefDirection.DirectionRatios) if p.RefDirection is not None else np.array([1.0, 0.0, 0.0])
        if abs(x @ z) > 1 - 1e-12:  # degenerate RefDirection: IFC falls back to a default X
            x = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = _unit(x - (x @ z) * z)
        y = np.cross(z, x)
        m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
        m[:3, 3] = np.array(loc[:3], dtype=float) * scale
        return m
    if p.is_a("IfcAxis2Placement2D"):
        x = _unit(tuple(p.RefDirection.DirectionRatios)[:2]) if p.RefDirection is not None else np.array([1.0, 0.0])
        m[:2, 0] = x
        m[:2, 1] = (-x[1], x[0])
        m[:2, 3] = np.array(loc[:2], dtype=float) * scale
        return m
    raise _Unsupported(p.is_a())


def _profile_points(profile, scale: float) -> tuple[np.ndarray, float | None, str]:
    """(points (k, 2) CCW in metres, circle radius or None, cache key)."""
    cls = profile.is_a()
    pos = getattr(profile, "Position", None)
    P = axis2placement(pos, scale) if pos is not None else np.eye(4)
    if cls == "IfcRectangleProfileDef":
        hx, hy = 0.5 * profile.XDim * scale, 0.5 * profile.YDim * scale
        if hx <= 0 or hy <= 0:
            raise _Unsupported("empty rectangle")
        pts = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        radius = None
    elif cls == "IfcCircleProfileDef":
        r = profile.Radius * scale
        if r <= 0:
            raise _Unsupported("empty circle")
        a = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
        pts = np.c_[r * np.cos(a), r * np.sin(a)]
        radius = r
    elif cls == "IfcArbitraryClosedProfileDef":
        curve = profile.OuterCurve
        if curve.is_a("IfcPolyline"):
            pts = np.array([p.Coordinates[:2] for p in curve.Points], dtype=float) * scale
        elif curve.is_a("IfcIndexedPolyCurve") and not curve.Segments:
            pts = np.array([c[:2] for c in curve.Points.CoordList], dtype=float) * scale
        else:
            raise _Unsupported(curve.is_a())
        if pts.shape[0] >= 2 and np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]
        if pts.shape[0] < 3:
            raise _Unsupported("degenerate profile")
        area2 = float((pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1]).sum())
        if area2 == 0:
            raise _Unsupported("zero-area profile")
        if area2 < 0:
            pts = pts[::-1]
        if not _simple_polygon(pts):
            raise _Unsupported("self-intersecting profile")
        radius = None
    else:
        raise _Unsupported(cls)
    pts = pts @ P[:2, :2].T + P[:2, 3]
    if radius is None:
        pts = drop_collinear(pts)  # as the mesh path merges collinear side faces
    return pts, radius, f"p{profile.id()}"


def _simple_polygon(pts: np.ndarray) -> bool:
    import shapely

    return bool(shapely.Polygon(pts).is_valid)


def _cto3d(op, scale: float) -> np.ndarray:
    """4x4 of an IfcCartesianTransformationOperator3D with unit scale (else unsupported)."""
    if not op.is_a("IfcCartesianTransformationOperator3D") or op.is_a("IfcCartesianTransformationOperator3DnonUniform"):
        raise _Unsupported(op.is_a())
    if op.Scale not in (None, 1.0):
        raise _Unsupported("scaled mapped item")
    x = _unit(op.Axis1.DirectionRatios) if op.Axis1 is not None else np.array([1.0, 0.0, 0.0])
    z = _unit(op.Axis3.DirectionRatios) if op.Axis3 is not None else np.array([0.0, 0.0, 1.0])
    if op.Axis2 is not None:
        y = _unit(op.Axis2.DirectionRatios)
        if abs(np.cross(z, x) @ y - 1) > 1e-9:
            raise _Unsupported("non-orthonormal or mirrored mapped item")
    x = _unit(x - (x @ z) * z)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(z, x), z
    m[:3, 3] = np.array(op.LocalOrigin.Coordinates[:3], dtype=float) * scale
    return m


def _body_item(product, scale: float):
    reps = [
        r
        for r in product.Representation.Representations
        if r.RepresentationIdentifier == "Body" and r.Items
    ]
    if len(reps) != 1 or len(reps[0].Items) != 1:
        raise _Unsupported("body is not one item")
    item = reps[0].Items[0]
    mapped = np.eye(4)
    if item.is_a("IfcMappedItem"):
        source = item.MappingSource
        inner = source.MappedRepresentation
        if len(inner.Items) != 1:
            raise _Unsupported("mapped body is not one item")
        origin = source.MappingOrigin
        if not origin.is_a("IfcAxis2Placement3D"):
            raise _Unsupported("2D mapping origin")
        return inner.Items[0], _cto3d(item.MappingTarget, scale) @ axis2placement(origin, scale)
    return item, mapped


def read_prism(product, placements: PlacementResolver) -> Prism:
    """The right prism of ``product``'s body, or :class:`_Unsupported`."""
    if getattr(product, "HasOpenings", None):
        raise _Unsupported("openings")
    if getattr(product, "HasProjections", None):
        raise _Unsupported("projections")
    item, mapped = _body_item(product, placements.scale)
    if not item.is_a("IfcExtrudedAreaSolid") or item.is_a("IfcExtrudedAreaSolidTapered"):
        raise _Unsupported(item.is_a())
    d = _unit(item.ExtrudedDirection.DirectionRatios)
    if abs(d[2] - 1.0) > 1e-12:
        raise _Unsupported("oblique extrusion")
    depth = float(item.Depth) * placements.scale
    if depth <= 0:
        raise _Unsupported("zero depth")
    pts, radius, pkey = _profile_points(item.SweptArea, placements.scale)
    placement = placements(product.ObjectPlacement)
    solid = axis2placement(item.Position, placements.scale) if item.Position is not None else np.eye(4)
    matrix = placement @ mapped @ solid
    return Prism(key=f"{pkey}/{depth!r}", placement=placement, matrix=matrix, profile=pts, depth=depth, radius=radius)


def read_prisms(
    model_file: ifcopenshell.file, elements: Sequence[ElementInfo], unit_scale: float
) -> dict[str, Prism]:
    """Prisms of every element of ``elements`` that is one right extrusion."""
    placements = PlacementResolver(unit_scale)
    out: dict[str, Prism] = {}
    for e in elements:
        product = model_file.by_id(e.step_id)
        try:
            out[e.guid] = read_prism(product, placements)
        except (_Unsupported, AttributeError, TypeError, ValueError):
            continue
    return out
