"""Stage 6, markers (EXTRACTMARKER): corners, T_world_marker (eq. 8-13), host wall.

A marker is a thin square solid on a panel face.  Its visible face is the one away from the
panel; its four vertices are the corners, ordered TL, TR, BR, BL with +x of the marker frame
{A} along the element placement's X axis projected onto the face, z the face's outward
normal and y = z x x.  ``T_world_marker`` is fitted by SVD to the {A} corners
(±s/2, ±s/2, 0), and its RMS residual kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from ..aruco import corners_in_marker_frame
from ..errors import ModelError
from ..kernels.polygon import mean_rows, plane_basis, point_in_ring_2d, row_norms
from ..kernels.se3 import fit_rigid_batch
from ..kernels.tolerances import TOL
from .classify import Issue, MarkerSpec
from .geometry import Shape
from .walls import LargeFaceFinder, PanelFaces


@dataclass(frozen=True)
class MarkerOut:
    spec: MarkerSpec
    size: float
    corners: np.ndarray  # (4, 3) TL, TR, BR, BL
    T_world_marker: np.ndarray  # (4, 4)
    residual: float
    panel_index: int
    face_index: int




def _marker_quads(spec: MarkerSpec, shape: Shape, finder: LargeFaceFinder):
    """The marker solid's two large faces: [(quad (4, 3), normal, offset)] x 2, world."""
    guid = spec.info.guid
    large, reason = finder(shape)
    if large is None:
        raise ModelError(f"marker {guid}: geometry is not a thin square solid ({reason})")
    out = []
    for f in large.faces:
        if len(f.polygons) != 1 or f.polygons[0][1] or f.polygons[0][0].shape[0] != 4:
            n = f.polygons[0][0].shape[0] if f.polygons else 0
            raise ModelError(f"marker {guid}: geometry is not a square (its face has {n} corners)")
        out.append((f.polygons[0][0], f.normal, f.offset))
    return out


def _square_size(guid: str, quad: np.ndarray) -> float:
    # np.linalg.norm and .mean() spelt out: the same arithmetic (the same bits) without
    # their per-call overhead, which on 4 x 3 arrays is most of the cost
    edges = np.concatenate([quad[1:], quad[:1]]) - quad
    sides = row_norms(edges)
    d0, d1 = quad[2] - quad[0], quad[3] - quad[1]
    diag = math.sqrt(d0 @ d0), math.sqrt(d1 @ d1)
    s = float(mean_rows(sides))
    if np.abs(sides - s).max() > TOL.marker_square or abs(diag[0] - diag[1]) > TOL.marker_square * 1.5:
        raise ModelError(
            f"marker {guid}: geometry is not a square (sides {', '.join(f'{x * 1000:.2f}' for x in sides)} mm)"
        )
    return s


class _FaceIndex:
    """Lookup of panel faces near a point: those whose centroid lies within the largest
    face's reach of it, in index order.  Up to :attr:`SCAN` faces, one numpy pass over their
    centroids a query; above, a cKDTree (importing scipy.spatial costs a quarter of a second
    of a cold ``bimclimb compile``, more than the scans of a small model's markers)."""

    SCAN = 4096

    def __init__(self, panels: list[PanelFaces]):
        self.entries = [(pi, fi, f) for pi, p in enumerate(panels) for fi, f in enumerate(p.faces)]
        self.tree = None
        if self.entries:
            self.centroids = np.array([f.centroid for _, _, f in self.entries], dtype=float)
            self.radius = max(f.radius for _, _, f in self.entries) + 0.01
            if len(self.entries) > self.SCAN:
                from scipy.spatial import cKDTree

                self.tree = cKDTree(self.centroids)

    def near(self, point: np.ndarray):
        if not self.entries:
            return []
        if self.tree is not None:
            found = sorted(self.tree.query_ball_point(point, self.radius))
        else:
            d = self.centroids - point
            found = np.flatnonzero(np.einsum("ij,ij->i", d, d) <= self.radius * self.radius).tolist()
        return [self.entries[i] for i in found]


def _far_from(face, point: np.ndarray, margin: float) -> bool:
    """True when ``point`` projected on the face's plane lies clearly beyond the disc about
    its centroid holding all its polygons (``face.radius``) grown by ``margin``: then
    :func:`_inside` is False (the neighbouring panels of a flat façade, cheaply)."""
    d = point - face.centroid
    dn = float(d @ face.normal)
    reach = (face.radius + margin) * 1.001 + 1e-6  # slack well above rounding
    return float(d @ d) - dn * dn > reach * reach


def _inside(face, point: np.ndarray, margin: float) -> bool:
    """The point projected on the face lies in one of its polygons (not in a hole)."""
    basis = plane_basis(face.normal)
    o = face.centroid
    p2 = (point - o) @ basis.T
    for outer, holes in face.polygons:
        if point_in_ring_2d(p2, (outer - o) @ basis.T, margin) and not any(
            point_in_ring_2d(p2, (h - o) @ basis.T, -1.0) for h in holes
        ):
            return True
    return False


def extract_markers(
    markers: tuple[MarkerSpec, ...],
    shapes: dict[str, Shape],
    panels: list[PanelFaces],
    finder: LargeFaceFinder | None = None,
) -> tuple[list[MarkerOut], list[Issue]]:
    """Solve every marker; :class:`ModelError` for a marker on no panel, a non-square
    marker, or two markers with one id in one dictionary."""
    issues: list[Issue] = []
    solved: list[tuple] = []
    if not markers:
        return [], issues
    finder = finder or LargeFaceFinder()
    index = _FaceIndex(panels)
    for spec in markers:
        guid = spec.info.guid
        shape = shapes.get(guid)
        if shape is None:
            continue
        (qa, na, oa), (qb, nb, ob) = _marker_quads(spec, shape, finder)
        centre = mean_rows(np.concatenate([qa, qb]))
        means = {id(qa): mean_rows(qa), id(qb): mean_rows(qb)}
        host = None
        for pi, fi, face in index.near(centre):
            facing = face.normal @ na
            if abs(facing) < 1.0 - 1e-4:
                continue
            # the marker's visible face has the panel face's normal; its back face lies on it
            vis, back = ((qa, oa), (qb, ob)) if facing > 0 else ((qb, ob), (qa, oa))
            back_d = float(face.normal @ means[id(back[0])] - face.offset)
            vis_d = float(face.normal @ means[id(vis[0])] - face.offset)
            if not (-1e-4 <= back_d <= TOL.marker_plane and vis_d > back_d):
                continue
            if _far_from(face, centre, TOL.marker_margin) or not _inside(face, centre, TOL.marker_margin):
                continue
            host = (pi, fi, face, vis[0])
            break
        if host is None:
            raise ModelError(f"marker {guid} (id {spec.marker_id}): lies on no climbable panel face")
        pi, fi, face, quad = host
        size = _square_size(guid, quad)
        if spec.size is not None and abs(spec.size - size) > TOL.marker_size:
            issues.append(Issue(guid, spec.info.ifc_class,
                                f"Size property {spec.size * 1000:.2f} mm differs from the geometry's "
                                f"{size * 1000:.2f} mm; using the geometry", "marker-size"))
        corners = _order_corners(quad, face.normal, shape.placement[:3, 0])
        solved.append((spec, size, corners, pi, fi))
    # eq. 8-13 for every marker at once
    T, rms = fit_rigid_batch(
        np.array([corners_in_marker_frame(s[1]) for s in solved]).reshape(-1, 4, 3),
        np.array([s[2] for s in solved]).reshape(-1, 4, 3),
    )
    out = [MarkerOut(spec, size, corners, T[i], float(rms[i]), pi, fi)
           for i, (spec, size, corners, pi, fi) in enumerate(solved)]
    _check_unique(out)
    return out, issues


def _order_corners(quad: np.ndarray, normal: np.ndarray, x_axis: np.ndarray) -> np.ndarray:
    """TL, TR, BR, BL of ``quad: (4, 3)`` given the face's outward ``normal`` and the
    placement's X axis (the marker image's right).  The edge direction nearest the
    projected X axis is taken as +x, so a placement a few degrees off still gives the order
    an installer expects."""
    z = normal / math.sqrt(normal @ normal)
    x = x_axis - (x_axis @ z) * z
    if x @ x < 1e-18:  # X along the normal: fall back to the first edge
        x = quad[1] - quad[0]
    edges = np.concatenate([quad[1:], quad[:1]]) - quad
    dirs = edges / row_norms(edges)[:, None]
    x = dirs[int(np.argmax(dirs @ x))]  # snap to the nearest edge direction
    (zx, zy, zz), (xx, xy, xz) = z.tolist(), x.tolist()  # (plain floats: the same products)
    y = np.array([zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx])
    rel = quad - mean_rows(quad)
    u, v = (rel @ x).tolist(), (rel @ y).tolist()
    # TL, TR, BR, BL: the corners farthest along (-x+y), (x+y), (x-y), (-x-y)
    return quad[[_argmax([b - a for a, b in zip(u, v)]), _argmax([a + b for a, b in zip(u, v)]),
                 _argmax([a - b for a, b in zip(u, v)]), _argmax([-a - b for a, b in zip(u, v)])]]


def _argmax(values: list[float]) -> int:
    """``np.argmax`` of a short list: the first largest (the first NaN, if any)."""
    best = 0
    for i, value in enumerate(values):
        if value != value:
            return i
        if value > values[best]:
            best = i
    return best


def _check_unique(markers: list[MarkerOut]) -> None:
    seen: dict[tuple[str, int], str] = {}
    for m in sorted(markers, key=lambda m: m.spec.info.guid):
        key = (m.spec.dictionary, m.spec.marker_id)
        if key in seen:
            raise ModelError(
                f"markers {seen[key]} and {m.spec.info.guid} share id {m.spec.marker_id} in {m.spec.dictionary}"
            )
        seen[key] = m.spec.info.guid
