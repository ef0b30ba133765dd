"""Stage 4, walls (EXTRACTWALL): a panel's two large faces, then its climbable face.

Faces come from the panel's geometry, not from its extrusion direction: exporters extrude
panels along their height as often as through the glass.  A panel is a thin solid; its two
largest faces are parallel and opposite.  The climbable one is the face carrying a marker,
else the exterior face (the one facing away from the building's centre).  Its boundary
becomes one or more convex polygons, counter-clockwise about the outward normal.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..kernels.polygon import convex_parts, face_polygons, mean_rows, planar_faces, polygon_area, row_norms
from ..kernels.tolerances import TOL
from ..report import plural
from .classify import ElementInfo, Issue
from .extrusions import Prism
from .geometry import Mesh, Shape


@dataclass(frozen=True)
class FaceCandidate:
    """One of a thin solid's two large faces, in world coordinates."""

    normal: np.ndarray  # (3,) unit, out of the solid
    offset: float  # plane: normal . x = offset
    #: the face's polygons [(outer (k, 3), [holes])] in the shape's local frame (``matrix``)
    local_polygons: list
    area: float
    centroid: np.ndarray  # (3,)
    #: the face split into convex polygons (CCW about normal) with their areas, in the
    #: shape's local frame, and that frame (T_world_local)
    local_parts: tuple[tuple[np.ndarray, float], ...] = ()
    matrix: np.ndarray | None = None
    holes: int = 0
    #: largest distance of an outer vertex from the centroid (m)
    radius: float = 0.0

    @functools.cached_property
    def polygons(self) -> tuple[tuple[np.ndarray, tuple[np.ndarray, ...]], ...]:
        """(outer (k, 3), holes) in world coordinates (made when first asked: most panels'
        faces are never looked at)."""
        R, t = self.matrix[:3, :3], self.matrix[:3, 3]
        RT = R.T
        return tuple((outer @ RT + t, tuple(h @ RT + t for h in hs)) for outer, hs in self.local_polygons)

    @property
    def parts(self) -> tuple[tuple[np.ndarray, float], ...]:
        """Convex parts in world coordinates (computed for the chosen faces only)."""
        R, t = self.matrix[:3, :3], self.matrix[:3, 3]
        return tuple((p @ R.T + t, a) for p, a in self.local_parts)


@dataclass(frozen=True)
class LargeFaces:
    faces: tuple[FaceCandidate, FaceCandidate]
    thickness: float


@dataclass(frozen=True)
class PanelFaces:
    info: ElementInfo
    faces: tuple[FaceCandidate, FaceCandidate]
    thickness: float


@dataclass(frozen=True)
class WallPart:
    """A convex climbable polygon of one panel."""

    info: ElementInfo
    part: int
    polygon: np.ndarray  # (k, 3) CCW about normal
    normal: np.ndarray
    area: float
    thickness: float
    side: str  # "marker" | "exterior"
    panel_index: int
    face_index: int


# A local face: (normal (3,), offset, [(outer (k,3), [holes])], area), in the shape's frame.
_LocalFace = tuple[np.ndarray, float, list, float]


def _pick_pair(faces: list[_LocalFace]):
    """The largest face and the largest one opposite it, checked to be a thin solid's;
    faces sorted by area, largest first.  Returns ((a, b, thickness), None) or (None, why)."""
    if len(faces) < 2:
        return None, "not a solid (fewer than two planar faces)"
    first = faces[0]
    second = next((f for f in faces[1:] if f[0] @ first[0] < -(1.0 - TOL.normal_cos * 10)), None)
    if second is None:
        return None, "not a thin solid (its largest face has no parallel opposite face)"
    thickness = abs(first[1] + second[1])
    if thickness > TOL.thin_ratio * np.sqrt(first[3]):
        return None, f"not a thin solid (thickness {thickness:.4g} m for a face of {first[3]:.4g} m^2)"
    if abs(first[3] - second[3]) > TOL.face_area_ratio * first[3]:
        return None, (f"not a thin solid (its two large faces differ in area: "
                      f"{first[3]:.4g} and {second[3]:.4g} m^2)")
    others = [f for f in faces if f is not first and f is not second]
    if others and others[0][3] > 0.9 * second[3]:
        return None, "not a thin solid (a third face is as large as the two main ones)"
    return (first, second, thickness), None


def _mesh_local_faces(mesh: Mesh) -> list[_LocalFace]:
    out = []
    for f in planar_faces(mesh.local, mesh.faces)[:8]:
        polys = [(outer, list(holes)) for outer, holes in face_polygons(mesh.local, mesh.faces, f)]
        out.append((f.normal, f.offset, polys, f.area))
    return out


def _prism_local_faces(prism: Prism) -> list[_LocalFace]:
    """The faces of a right prism, exactly: two caps and one quad per profile edge.

    The side faces' numbers are made for every edge at once (elementwise numpy, the same
    bits as edge by edge); each face's arrays are rows of those, laid out in memory as
    the per-edge arrays were (what the later matrix products see)."""
    P = prism.profile
    d = prism.depth
    k = P.shape[0]
    Pn = np.concatenate([P[1:], P[:1]])
    area2 = float((P[:, 0] * Pn[:, 1] - Pn[:, 0] * P[:, 1]).sum())
    top = np.empty((k, 3))
    top[:, :2] = P
    top[:, 2] = d
    bottom = np.empty((k, 3))
    bottom[:, :2] = P
    bottom[:, 2] = 0.0
    faces: list[_LocalFace] = [
        (np.array([0.0, 0.0, 1.0]), d, [(top, [])], 0.5 * area2),
        (np.array([0.0, 0.0, -1.0]), 0.0, [(bottom[::-1], [])], 0.5 * area2),
    ]
    if prism.radius is None:
        E = Pn - P
        lengths = np.hypot(E[:, 0], E[:, 1])
        N = np.zeros((k, 3))
        N[:, 0] = E[:, 1] / lengths
        N[:, 1] = -E[:, 0] / lengths
        Q = np.empty((k, 4, 3))
        Q[:, 0, :2] = P
        Q[:, 1, :2] = Pn
        Q[:, 2, :2] = Pn
        Q[:, 3, :2] = P
        Q[:, :2, 2] = 0.0
        Q[:, 2:, 2] = d
        sides = (lengths * d).tolist()
        for i in range(k):
            n = N[i]
            faces.append((n, float(n[:2] @ P[i]), [(Q[i], [])], sides[i]))
    faces.sort(key=lambda f: -f[3])
    return faces


def _convex_local(face: _LocalFace) -> tuple[tuple[np.ndarray, float], ...]:
    """Convex parts of a local face, with areas (a rigid placement keeps both)."""
    n_local, _, polys, _ = face
    return tuple(
        (part, polygon_area(part)) for outer, holes in polys for part in convex_parts(outer, list(holes), n_local)
    )


def _face_extent(face: _LocalFace) -> tuple[np.ndarray, float, int]:
    """(centroid of the outer vertices, their largest distance from it, number of holes)
    of a local face; a rigid placement keeps the last two."""
    allpts = np.concatenate([outer for outer, _ in face[2]])
    c = mean_rows(allpts)
    return c, float(row_norms(allpts - c).max()), sum(len(h) for _, h in face[2])


def _to_world(face: _LocalFace, matrix: np.ndarray, parts=(), extent=None) -> FaceCandidate:
    n_local, offset, polys, area = face
    c_local, radius, holes = extent if extent is not None else _face_extent(face)
    R = matrix[:3, :3]
    t = matrix[:3, 3]
    n = R @ n_local
    return FaceCandidate(
        normal=n,
        offset=float(offset + n @ t),
        local_polygons=polys,
        area=float(area),  # a rigid placement keeps areas
        centroid=R @ c_local + t,
        local_parts=parts,
        matrix=matrix,
        holes=holes,
        radius=radius,
    )


class LargeFaceFinder:
    """The two large faces of thin solids, analysed once per distinct local shape."""

    def __init__(self, convex: bool = True):
        self.cache: dict[str, tuple] = {}
        self.convex = convex  # also split the faces into convex parts (walls need them, markers not)

    def __call__(self, shape: Shape) -> tuple[LargeFaces | None, str | None]:
        key = ("p" if isinstance(shape, Prism) else "m") + shape.key
        if key not in self.cache:
            local = _prism_local_faces(shape) if isinstance(shape, Prism) else _mesh_local_faces(shape)
            pair, reason = _pick_pair(local)
            parts = (_convex_local(pair[0]), _convex_local(pair[1])) if pair is not None and self.convex else ((), ())
            extents = (_face_extent(pair[0]), _face_extent(pair[1])) if pair is not None else None
            self.cache[key] = (pair, reason, parts, extents)
        pair, reason, parts, extents = self.cache[key]
        if pair is None:
            return None, reason
        a, b, thickness = pair
        m = shape.matrix
        faces = (_to_world(a, m, parts[0], extents[0]), _to_world(b, m, parts[1], extents[1]))
        return LargeFaces(faces, float(thickness)), None


def extract_panel_faces(
    panels: tuple[ElementInfo, ...], shapes: dict[str, Shape], finder: LargeFaceFinder | None = None
) -> tuple[list[PanelFaces], list[Issue]]:
    """Both large faces of every panel that has a shape; an issue for each one that is not
    a thin solid (reported with its GlobalId, never raised)."""
    finder = finder or LargeFaceFinder()
    out: list[PanelFaces] = []
    issues: list[Issue] = []
    for info in panels:
        shape = shapes.get(info.guid)
        if shape is None:
            continue
        large, reason = finder(shape)
        if large is None:
            pieces = _pieces(shape)
            if pieces > 1:  # a window without IfcPlate parts: its body is frame, sashes and glass
                reason += (f"; its body is {pieces} separate solids (a window's frame, sashes and glass?) and it "
                           "has no IfcPlate part to take as the panel")
            issues.append(Issue(info.guid, info.ifc_class, f"panel skipped: {reason}", "not-thin-solid"))
            continue
        out.append(PanelFaces(info, large.faces, large.thickness))
    return out, issues


def _pieces(shape: Shape) -> int:
    """How many separate solids (connected components) a meshed shape holds; 1 for a prism."""
    if not isinstance(shape, Mesh):
        return 1
    from ..kernels.decompose import components

    return len(components(shape.local, shape.faces))


#: a computed building centre nearer than this (m) to an unmarked panel's plane leaves its
#: exterior side uncertain (a building is metres deep; a model of its façade alone is not)
SIDE_MARGIN = 0.5


def choose_walls(
    panels: list[PanelFaces],
    marker_faces: dict[int, set[int]],
    centre: np.ndarray,
    centre_given: bool = False,
) -> tuple[list[WallPart], list[Issue]]:
    """The climbable face(s) of every panel, split into convex parts.

    ``marker_faces``: panel index -> indices (0/1) of its faces that carry markers.
    ``centre``: the building's centre; a face without markers is climbable when it faces
    away from it (an ``ambiguous-side`` warning when a computed centre, not
    ``centre_given`` by the rules, lies within :data:`SIDE_MARGIN` of its plane).  A panel
    with markers on both faces gives both faces.
    """
    walls: list[WallPart] = []
    issues: list[Issue] = []
    for pi, pf in enumerate(panels):
        chosen = sorted(marker_faces.get(pi, ()))
        side = "marker"
        if not chosen:
            side = "exterior"
            d = [float(f.normal @ (f.centroid - centre)) for f in pf.faces]
            if abs(d[0] - d[1]) < 1e-6:
                issues.append(Issue(pf.info.guid, pf.info.ifc_class,
                                    "exterior side ambiguous (the building centre lies in the panel's plane); "
                                    "took the face whose normal points to +x/+y/+z; "
                                    "add a marker or set building_centre in --rules",
                                    "ambiguous-side"))
                key = [tuple(np.round(f.normal, 9)) for f in pf.faces]
                chosen = [0 if key[0] >= key[1] else 1]
            else:
                chosen = [0 if d[0] > d[1] else 1]
                # half the gap between the faces' distances: the centre's from the mid-plane
                if not centre_given and abs(d[0] - d[1]) < 2 * SIDE_MARGIN:
                    issues.append(Issue(pf.info.guid, pf.info.ifc_class,
                                        f"exterior side uncertain (the building centre lies {abs(d[0] - d[1]) / 2:.3g} m "
                                        "from the panel's plane: a model of the façade alone?); took the face facing "
                                        "away from it; add a marker or set building_centre in --rules",
                                        "ambiguous-side"))
        elif len(chosen) == 2:
            issues.append(Issue(pf.info.guid, pf.info.ifc_class,
                                "markers on both faces of one panel: both faces are climbable walls", "two-sided"))
        part = 0
        for fi in chosen:
            face = pf.faces[fi]
            if face.holes:
                issues.append(Issue(pf.info.guid, pf.info.ifc_class,
                                    f"panel face has {plural(face.holes, 'hole')}: split around them", "holes"))
            for poly, area in face.parts:
                walls.append(WallPart(pf.info, part, poly, face.normal, area, pf.thickness, side, pi, fi))
                part += 1
    return walls, issues
