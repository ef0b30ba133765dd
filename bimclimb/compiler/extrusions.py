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

import hashlib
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
    #: the profile's vertex mean (x, y), shared by every prism of the profile; None: computed
    centre: tuple[float, float] | None = None

    @property
    def vertices(self) -> np.ndarray:
        """World vertices ``(2k, 3)``: the profile at z = 0, then at z = depth."""
        k = self.profile.shape[0]
        local = np.zeros((2 * k, 3))
        local[:k, :2] = self.profile
        local[k:, :2] = self.profile
        local[k:, 2] = self.depth
        return local @ self.matrix[:3, :3].T + self.matrix[:3, 3]

    @property
    def centroid(self) -> np.ndarray:
        """Mean of the vertices, world ``(3,)``."""
        cx, cy = self.centre if self.centre is not None else self.profile.mean(axis=0)
        m = self.matrix
        z = 0.5 * self.depth
        return m[:3, 0] * cx + m[:3, 1] * cy + m[:3, 2] * z + m[:3, 3]


class _Unsupported(Exception):
    pass


class PlacementResolver:
    """World matrices of ``IfcLocalPlacement`` chains and of axis placements, each entity
    computed once (placements, directions and points are shared across elements)."""

    def __init__(self, unit_scale: float):
        self.scale = unit_scale
        self.cache: dict[int, np.ndarray] = {}
        self.axes: dict[int, np.ndarray] = {}
        self.by_content: dict[tuple, np.ndarray] = {}

    def __call__(self, placement) -> np.ndarray:
        if placement is None:
            return _EYE
        key = placement.id()
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        if placement.is_a() != "IfcLocalPlacement":
            raise _Unsupported(placement.is_a())
        # IfcLocalPlacement (PlacementRelTo, RelativePlacement), by position
        parent = self(placement.get_argument(0))
        m = parent @ self.axis(placement.get_argument(1))
        self.cache[key] = m
        return m

    def axis(self, p) -> np.ndarray:
        """4x4 of an IfcAxis2Placement3D / 2D, cached by entity."""
        if p is None:
            return _EYE
        key = p.id()
        hit = self.axes.get(key)
        if hit is None:
            # exporters write one placement per element, many with equal numbers
            content = _axis_content(p)
            hit = self.by_content.get(content)
            if hit is None:
                hit = self.by_content[content] = _axis_matrix(content, self.scale)
                hit.setflags(write=False)
            self.axes[key] = hit
        return hit


_EYE = np.eye(4)
_EYE.setflags(write=False)


def _unit(v: Sequence[float]) -> tuple[float, float, float]:
    x, y, z = (tuple(v) + (0.0, 0.0, 0.0))[:3]
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0:
        raise _Unsupported("zero direction")
    return x / n, y / n, z / n


def axis2placement(p, scale: float) -> np.ndarray:
    """4x4 of an IfcAxis2Placement3D / 2D (location scaled to metres), in plain floats.

    Attributes are read by position (the same in IFC2X3, IFC4 and IFC4X3):
    IfcAxis2Placement3D (Location, Axis, RefDirection), IfcAxis2Placement2D (Location,
    RefDirection), IfcCartesianPoint (Coordinates), IfcDirection (DirectionRatios)."""
    if p is None:
        return np.eye(4)
    return _axis_matrix(_axis_content(p), scale)


def _axis_content(p) -> tuple:
    """What :func:`axis2placement` reads of ``p``: (class, location, axis or None, reference
    direction or None), plain tuples."""
    cls = p.is_a()
    location = p.get_argument(0)
    loc = tuple(location.get_argument(0)) if location is not None else (0.0, 0.0, 0.0)
    if cls == "IfcAxis2Placement3D":
        axis, ref = p.get_argument(1), p.get_argument(2)
        return cls, loc, None if axis is None else axis.get_argument(0), None if ref is None else ref.get_argument(0)
    if cls == "IfcAxis2Placement2D":
        ref = p.get_argument(1)
        return cls, loc, None, None if ref is None else ref.get_argument(0)
    return cls, loc, None, None


def _axis_matrix(content: tuple, scale: float) -> np.ndarray:
    cls, loc, axis, ref = content
    if cls == "IfcAxis2Placement3D":
        zx, zy, zz = _unit(axis) if axis is not None else (0.0, 0.0, 1.0)
        xx, xy, xz = _unit(ref) if ref is not None else (1.0, 0.0, 0.0)
        dot = xx * zx + xy * zy + xz * zz
        if abs(dot) > 1 - 1e-12:  # degenerate RefDirection: fall back to a default X
            xx, xy, xz = (1.0, 0.0, 0.0) if abs(zx) < 0.9 else (0.0, 1.0, 0.0)
            dot = xx * zx + xy * zy + xz * zz
        xx, xy, xz = _unit((xx - dot * zx, xy - dot * zy, xz - dot * zz))
        yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
        lx, ly, lz = (loc + (0.0, 0.0, 0.0))[:3]
        return np.array(
            [[xx, yx, zx, lx * scale], [xy, yy, zy, ly * scale], [xz, yz, zz, lz * scale], [0.0, 0.0, 0.0, 1.0]]
        )
    if cls == "IfcAxis2Placement2D":
        xx, xy, _ = _unit(tuple(ref)[:2]) if ref is not None else (1.0, 0.0, 0.0)
        m = np.eye(4)
        m[0, 0], m[1, 0], m[0, 1], m[1, 1] = xx, xy, -xy, xx
        m[0, 3], m[1, 3] = loc[0] * scale, loc[1] * scale
        return m
    raise _Unsupported(cls)


def _profile_points(profile, scale: float) -> tuple[np.ndarray, float | None, str]:
    """(points (k, 2) CCW in metres, circle radius or None, cache key, the points' mean)."""
    cls = profile.is_a()
    # attributes by position (see _profile_content); only parameterized profiles have a Position
    parameterized = cls == "IfcRectangleProfileDef" or cls == "IfcCircleProfileDef"
    pos = profile.get_argument(_PROFILE_POSITION) if parameterized else None
    P = axis2placement(pos, scale) if pos is not None else np.eye(4)
    if cls == "IfcRectangleProfileDef":
        hx, hy = 0.5 * profile.get_argument(3) * scale, 0.5 * profile.get_argument(4) * scale
        if hx <= 0 or hy <= 0:
            raise _Unsupported("empty rectangle")
        pts = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        radius = None
    elif cls == "IfcCircleProfileDef":
        r = profile.get_argument(3) * scale
        if r <= 0:
            raise _Unsupported("empty circle")
        pts = np.empty((64, 2))  # what np.c_[r cos a, r sin a] gives, without its overhead
        pts[:, 0] = r * _CIRCLE_COS
        pts[:, 1] = r * _CIRCLE_SIN
        radius = r
    elif cls == "IfcArbitraryClosedProfileDef":
        curve = profile.get_argument(_PROFILE_CURVE)
        kind = curve.is_a()
        if kind == "IfcPolyline":
            pts = np.array([p.get_argument(0)[:2] for p in curve.get_argument(0)], dtype=float) * scale
        elif kind == "IfcIndexedPolyCurve" and not curve.get_argument(1):
            pts = np.array([c[:2] for c in curve.get_argument(0).get_argument(0)], dtype=float) * scale
        else:
            raise _Unsupported(kind)
        if pts.shape[0] >= 2 and _allclose2(pts[0].tolist(), pts[-1].tolist()):
            pts = pts[:-1]
        if pts.shape[0] < 3:
            raise _Unsupported("degenerate profile")
        x, y = pts[:, 0], pts[:, 1]
        area2 = float((x * np.concatenate([y[1:], y[:1]]) - np.concatenate([x[1:], x[:1]]) * y).sum())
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
    # keyed by value, so equal profiles of distinct entities share their analysis
    key = hashlib.blake2b(np.round(pts, 12).tobytes() + repr(radius).encode(), digest_size=12).hexdigest()
    pts.setflags(write=False)  # shared by every prism of equal profile
    return pts, radius, key, tuple(float(v) for v in pts.mean(axis=0))


_CIRCLE_ANGLES = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
_CIRCLE_COS, _CIRCLE_SIN = np.cos(_CIRCLE_ANGLES), np.sin(_CIRCLE_ANGLES)

# attribute positions: IfcParameterizedProfileDef (ProfileType, ProfileName, Position, ...),
# IfcRectangleProfileDef (..., XDim, YDim), IfcCircleProfileDef (..., Radius),
# IfcArbitraryClosedProfileDef (ProfileType, ProfileName, OuterCurve), IfcPolyline (Points),
# IfcIndexedPolyCurve (Points, Segments), IfcCartesianPointList (CoordList); the same in
# IFC2X3, IFC4 and IFC4X3
_PROFILE_POSITION, _PROFILE_CURVE = 2, 2


def _profile_content(profile) -> tuple | None:
    """Everything :func:`_profile_points` reads from ``profile``, as a hashable tuple
    (equal tuples, equal results), or None when the profile is of another kind."""
    cls = profile.is_a()
    if cls == "IfcRectangleProfileDef" or cls == "IfcCircleProfileDef":
        pos = profile.get_argument(_PROFILE_POSITION)
        if pos is not None:
            if pos.is_a() != "IfcAxis2Placement2D":
                return None
            loc, ref = pos.get_argument(0), pos.get_argument(1)
            pos = (None if loc is None else loc.get_argument(0), None if ref is None else ref.get_argument(0))
        if cls == "IfcCircleProfileDef":
            return cls, pos, profile.get_argument(3)
        return cls, pos, profile.get_argument(3), profile.get_argument(4)
    if cls == "IfcArbitraryClosedProfileDef":
        curve = profile.get_argument(_PROFILE_CURVE)
        kind = curve.is_a()
        if kind == "IfcPolyline":
            return cls, kind, tuple(p.get_argument(0) for p in curve.get_argument(0))
        if kind == "IfcIndexedPolyCurve" and not curve.get_argument(1):
            return cls, kind, tuple(curve.get_argument(0).get_argument(0))
    return None


def _allclose2(a: list, b: list) -> bool:
    """``np.allclose(a, b)`` of two 2-vectors, in plain floats (the same arithmetic)."""
    return all(u == v or abs(u - v) <= 1e-8 + 1e-5 * abs(v) for u, v in zip(a, b))


def _simple_polygon(pts: np.ndarray) -> bool:
    if _convex_ring(pts):  # most profiles: no need for shapely's general test
        return True
    import shapely

    return bool(shapely.Polygon(pts).is_valid)


def _convex_ring(pts: np.ndarray) -> bool:
    """True when the ring ``pts: (k, 2)`` turns strictly left at every vertex and its edge
    directions go round once (turns summing to 2 pi, not 4 pi as a star's): a convex
    polygon, which is simple.  False leaves the question to shapely."""
    P = pts.tolist()
    k = len(P)
    if not 3 <= k <= 64:
        return False
    total = 0.0
    for i in range(k):
        px, py = P[i - 1]
        x, y = P[i]
        nx, ny = P[i + 1 - k]
        ax, ay, bx, by = x - px, y - py, nx - x, ny - y
        cross = ax * by - ay * bx
        if not cross > 0:
            return False
        total += math.atan2(cross, ax * bx + ay * by)
    return abs(total - 2 * math.pi) < 1.0


def _cto3d_content(op) -> tuple:
    """What :func:`_cto3d` reads of ``op`` (an IfcCartesianTransformationOperator3D: Axis1,
    Axis2, LocalOrigin, Scale, Axis3), hashable."""
    def ratios(d):
        return None if d is None else d.get_argument(0)

    if op.is_a() != "IfcCartesianTransformationOperator3D":
        raise _Unsupported(op.is_a())
    origin = op.get_argument(2)
    return (op.is_a(), ratios(op.get_argument(0)), ratios(op.get_argument(1)),
            None if origin is None else origin.get_argument(0), op.get_argument(3), ratios(op.get_argument(4)))


def _cto3d(op, scale: float) -> np.ndarray:
    """4x4 of an IfcCartesianTransformationOperator3D with unit scale (else unsupported)."""
    if not op.is_a("IfcCartesianTransformationOperator3D") or op.is_a("IfcCartesianTransformationOperator3DnonUniform"):
        raise _Unsupported(op.is_a())
    if op.Scale not in (None, 1.0):
        raise _Unsupported("scaled mapped item")
    x = np.array(_unit(op.Axis1.DirectionRatios) if op.Axis1 is not None else (1.0, 0.0, 0.0))
    z = np.array(_unit(op.Axis3.DirectionRatios) if op.Axis3 is not None else (0.0, 0.0, 1.0))
    if op.Axis2 is not None:
        y = np.array(_unit(op.Axis2.DirectionRatios))
        if abs(np.cross(z, x) @ y - 1) > 1e-9:
            raise _Unsupported("non-orthonormal or mirrored mapped item")
    x = np.array(_unit(x - (x @ z) * z))
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(z, x), z
    m[:3, 3] = np.array(op.LocalOrigin.Coordinates[:3], dtype=float) * scale
    return m


# Attribute positions, the same in IFC2X3, IFC4 and IFC4X3 (``get_argument(i)`` is about 4x
# faster than reading by name in ifcopenshell 0.9, and this is the hot loop of large models):
_PRODUCT_PLACEMENT, _PRODUCT_SHAPE = 5, 6  # IfcProduct
_SHAPE_REPRESENTATIONS = 2  # IfcProductDefinitionShape
_REP_IDENTIFIER, _REP_ITEMS = 1, 3  # IfcShapeRepresentation
_SOLID_AREA, _SOLID_POSITION, _SOLID_DIRECTION, _SOLID_DEPTH = 0, 1, 2, 3  # IfcExtrudedAreaSolid


class PrismReader:
    """Reads right prisms from IFC parameters; caches profiles, placements and directions."""

    def __init__(self, model_file: ifcopenshell.file, unit_scale: float):
        self.scale = unit_scale
        self.placements = PlacementResolver(unit_scale)
        self.profiles: dict[int, tuple] = {}
        self.by_content: dict[tuple, tuple | Exception] = {}
        self.content_hits = 0
        self.mapped: dict[int, tuple] = {}
        self.mapped_by_content: dict[tuple, tuple] = {}
        self.sources: dict[int, tuple] = {}
        self.operators: dict[tuple, np.ndarray] = {}
        self.directions: dict[int, tuple] = {}
        self.solids: dict[int, tuple] = {}  # mapped extrusions, by entity
        self.with_features = _elements_with_features(model_file)

    def _body_item(self, product):
        bodies = []
        for r in product.get_argument(_PRODUCT_SHAPE).get_argument(_SHAPE_REPRESENTATIONS):
            if r.get_argument(_REP_IDENTIFIER) == "Body":
                items = r.get_argument(_REP_ITEMS)
                if items:
                    bodies.append(items)
        if len(bodies) != 1:
            raise _Unsupported("not one body representation")
        items = bodies[0]
        if len(items) != 1:
            raise _Unsupported("body is not one item")
        item = items[0]
        if item.is_a() != "IfcMappedItem":
            return item, None
        key = item.id()
        hit = self.mapped.get(key)
        if hit is None:
            # IfcMappedItem (MappingSource, MappingTarget); IfcRepresentationMap
            # (MappingOrigin, MappedRepresentation): one source per type, read once
            source = item.get_argument(0)
            inner_item, origin = self._source(source)
            target = item.get_argument(1)
            content = _cto3d_content(target)
            # exporters write one mapped item per occurrence, most with one operator: the
            # product of a type's origin and an operator is made once
            both = (source.id(), content)
            hit = self.mapped_by_content.get(both)
            if hit is None:
                op = self.operators.get(content)
                if op is None:
                    op = self.operators[content] = _cto3d(target, self.scale)
                hit = self.mapped_by_content[both] = (inner_item, op @ origin)
            self.mapped[key] = hit
        return hit

    def _source(self, source) -> tuple:
        key = source.id()
        hit = self.sources.get(key)
        if hit is None:
            inner = source.get_argument(1)
            items = inner.get_argument(_REP_ITEMS)
            if len(items) != 1:
                raise _Unsupported("mapped body is not one item")
            origin = source.get_argument(0)
            if not origin.is_a("IfcAxis2Placement3D"):
                raise _Unsupported("2D mapping origin")
            hit = self.sources[key] = (items[0], self.placements.axis(origin))
        return hit

    def _profile(self, profile):
        key = profile.id()
        hit = self.profiles.get(key)
        if hit is None:
            # exporters write one profile entity per element but few distinct profiles:
            # the points are cached on the profile's numbers, not only on its entity
            content = _profile_content(profile)
            hit = self.by_content.get(content) if content is not None else None
            if hit is None:
                try:
                    hit = _profile_points(profile, self.scale)
                except _Unsupported as exc:
                    hit = exc
                if content is not None:
                    self.by_content[content] = hit
            else:
                self.content_hits += 1
            self.profiles[key] = hit
        if isinstance(hit, Exception):
            raise hit
        return hit

    def __call__(self, product) -> Prism:
        """The right prism of ``product``'s body, or :class:`_Unsupported`."""
        if product.id() in self.with_features:
            raise _Unsupported("openings or projections")
        item, mapped = self._body_item(product)
        # a type's extrusion (the item its occurrences map) is read once, on its first
        # occurrence, in the order an unmapped one is read
        shared = self.solids.get(item.id()) if mapped is not None else None
        if shared is not None:
            depth, pts, radius, pkey, centre, solid = shared
            placement = self.placements(product.get_argument(_PRODUCT_PLACEMENT))
            return Prism(key=f"{pkey}/{depth:.12g}", placement=placement, matrix=placement @ mapped @ solid,
                         profile=pts, depth=depth, radius=radius, centre=centre)
        if item.is_a() != "IfcExtrudedAreaSolid":
            raise _Unsupported(item.is_a())
        direction = item.get_argument(_SOLID_DIRECTION)
        d = self.directions.get(direction.id())
        if d is None:
            d = self.directions[direction.id()] = _unit(direction.get_argument(0))
        if abs(d[2] - 1.0) > 1e-12:
            raise _Unsupported("oblique extrusion")
        depth = float(item.get_argument(_SOLID_DEPTH)) * self.scale
        if depth <= 0:
            raise _Unsupported("zero depth")
        pts, radius, pkey, centre = self._profile(item.get_argument(_SOLID_AREA))
        placement = self.placements(product.get_argument(_PRODUCT_PLACEMENT))
        solid = self.placements.axis(item.get_argument(_SOLID_POSITION))
        if mapped is not None:
            self.solids[item.id()] = (depth, pts, radius, pkey, centre, solid)
        matrix = placement @ solid if mapped is None else placement @ mapped @ solid
        return Prism(key=f"{pkey}/{depth:.12g}", placement=placement, matrix=matrix, profile=pts, depth=depth, radius=radius,
                     centre=centre)


def _elements_with_features(model_file: ifcopenshell.file) -> set[int]:
    """Ids of elements voided by openings or carrying projections (their body is not the
    plain extrusion)."""
    out: set[int] = set()
    for rel in model_file.by_type("IfcRelVoidsElement"):
        if rel.RelatingBuildingElement is not None:  # None: a dangling reference
            out.add(rel.RelatingBuildingElement.id())
    for cls in ("IfcRelProjectsElement",):
        try:
            for rel in model_file.by_type(cls):
                if rel.RelatingElement is not None:
                    out.add(rel.RelatingElement.id())
        except RuntimeError:
            pass
    return out


def read_prisms(
    model_file: ifcopenshell.file, elements: Sequence[ElementInfo], unit_scale: float
) -> dict[str, Prism]:
    """Prisms of every element of ``elements`` that is one right extrusion."""
    reader = PrismReader(model_file, unit_scale)
    out: dict[str, Prism] = {}
    for e in elements:
        product = model_file.by_id(e.step_id)
        try:
            out[e.guid] = reader(product)
        except (_Unsupported, AttributeError, TypeError, ValueError, RuntimeError):
            continue
    return out
