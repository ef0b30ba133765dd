"""Convex hulls as closed triangle meshes with outward faces (the obstacle shape a planner
collides against).

A hull is ``vertices: (n, 3)`` and ``faces: (m, 3)`` int, each triangle counter-clockwise
seen from outside (right-hand rule = outward normal).  Right prisms get theirs without
qhull: the 2D hull of the profile, extruded.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .polygon import convex_hull_2d, cross_rows, row_norms

#: sides of the polygon circumscribing a circle profile (area 1.3 % above the circle's)
CIRCLE_SIDES = 16


@dataclass(frozen=True)
class HullMesh:
    """``vertices: (n, 3)``, ``faces: (m, 3)`` outward triangles; ``facets``: the planar
    faces, grouped by corner count, each group an ``(k, s)`` array of index polygons
    (counter-clockwise from outside), from which :meth:`canonical` triangulates
    independently of how the hull was found."""

    vertices: np.ndarray
    faces: np.ndarray
    facets: tuple[np.ndarray, ...] | None = None

    @property
    def volume(self) -> float:
        return mesh_volume(self.vertices, self.faces)

    def transformed(self, matrix: np.ndarray) -> "HullMesh":
        """The hull in the frame ``matrix: (4, 4)`` maps its coordinates to; a mirroring
        matrix (negative determinant) reverses the triangles so they stay outward."""
        R, t = matrix[:3, :3], matrix[:3, 3]
        v = self.vertices @ R.T + t
        if np.linalg.det(R) > 0:
            return HullMesh(v, self.faces, self.facets)
        return HullMesh(v, self.faces[:, ::-1], None if self.facets is None else tuple(g[:, ::-1] for g in self.facets))

    def with_depth(self, depth: float) -> "HullMesh":
        """A :func:`prism_hull` of positive depth at another positive depth."""
        n = self.vertices.shape[0] // 2
        V = self.vertices.copy()
        V[n:, 2] = depth
        return HullMesh(V, self.faces, self.facets)

    def canonical(self, digits: int = 9) -> "HullMesh":
        """The same hull with vertices in lexicographic order (z, y, x; rounded to
        ``digits``) and each facet fanned from its first vertex in that order, faces sorted:
        two hulls of one point set get the same arrays whichever way they were computed."""
        V = self.vertices
        q = np.round(V, digits)
        order = np.lexsort((q[:, 0], q[:, 1], q[:, 2]))
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size)
        tris = []
        for group in self.facets if self.facets is not None else (self.faces,):
            P = rank[group]
            k, s = P.shape
            first = np.argmin(P, axis=1)
            P = P[np.arange(k)[:, None], (first[:, None] + np.arange(s)) % s]
            fan = np.arange(1, s - 1)
            T = np.empty((k, s - 2, 3), dtype=P.dtype)
            T[:, :, 0] = P[:, :1]
            T[:, :, 1] = P[:, fan]
            T[:, :, 2] = P[:, fan + 1]
            tris.append(T.reshape(-1, 3))
        F = np.concatenate(tris) if len(tris) > 1 else tris[0]
        F = F[np.lexsort((F[:, 2], F[:, 1], F[:, 0]))]
        return HullMesh(V[order], F, None)


def mesh_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh (positive for outward faces)."""
    if len(faces) == 0:
        return 0.0
    v = np.asarray(vertices, dtype=float)
    c = v.mean(axis=0)
    a, b, d = v[faces[:, 0]] - c, v[faces[:, 1]] - c, v[faces[:, 2]] - c
    return float(np.einsum("ij,ij->i", a, np.cross(b, d)).sum() / 6.0)


def convex_hull(points: np.ndarray) -> HullMesh:
    """Convex hull of ``points: (n, 3)``; raises ValueError when they span no volume.  A
    vertex that qhull keeps on a straight side of a facet, or next to a twin (within
    :data:`STRAIGHT` of the side its neighbours span: a vault's merged facets, a slab part's
    doubled corners) is dropped, the straightest first, one at a time, so no facet is fanned
    into a triangle whose normal is rounding; every point stays within that of the hull."""
    pts = np.asarray(points, dtype=float)
    hull = _qhull(pts)
    for _ in range(64):
        i = _straightest_corner(hull)
        if i is None:
            break
        hull = _qhull(np.delete(hull.vertices, i, axis=0))
    return hull


def _straightest_corner(hull: "HullMesh") -> int | None:
    """The vertex a facet passes straightest through (:data:`STRAIGHT`, the nearest
    relatively to the side its neighbours span), or None."""
    V = hull.vertices
    best, at = STRAIGHT, None
    for g in hull.facets or ():
        rel = _side_offsets(V[np.roll(g, 1, axis=1)], V[g], V[np.roll(g, -1, axis=1)])
        k = np.unravel_index(int(np.argmin(rel)), rel.shape)
        if rel[k] <= best:
            best, at = float(rel[k]), int(g[k])
    return at


def _qhull(pts: np.ndarray) -> HullMesh:
    from scipy.spatial import ConvexHull, QhullError  # deferred: a second of imports
    try:
        h = ConvexHull(pts)
    except (QhullError, ValueError) as exc:
        raise ValueError(f"no convex hull: the points span no volume ({str(exc).splitlines()[0]})") from None
    used = np.unique(h.simplices)
    remap = np.full(pts.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    faces = remap[h.simplices]
    V = pts[used]
    # qhull's simplices have no consistent winding: orient each along its facet's outward normal
    a, b, c = V[faces[:, 0]], V[faces[:, 1]], V[faces[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), h.equations[:, :3]) < 0
    faces[flip] = faces[flip][:, ::-1]
    # facets: qhull triangulates each merged facet with the facet's own hyperplane
    _, group = np.unique(h.equations, axis=0, return_inverse=True)
    group = group.ravel()
    facets: list[np.ndarray] = []
    for g in range(int(group.max()) + 1):
        tri = faces[group == g]
        if tri.shape[0] == 1:
            facets.append(tri[0])
            continue
        idx = np.unique(tri)
        n = h.equations[group == g][0, :3]
        P = V[idx]
        c = P.mean(axis=0)
        u = P[0] - c
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        ang = np.arctan2((P - c) @ w, (P - c) @ u)
        facets.append(idx[np.argsort(ang)])
    by_size: dict[int, list[np.ndarray]] = {}
    for f in facets:
        by_size.setdefault(f.size, []).append(f)
    return HullMesh(V, faces, tuple(np.array(by_size[k]) for k in sorted(by_size)))


#: a hull's corner within this fraction of the side joining its two neighbours (of that
#: side's length) from that side lies on it, or is a twin of one of them: it is dropped, as
#: the triangle fanned over it would have no area and a normal made of rounding (a Tekla
#: purlin's profile had one; its hull's plane then cut 17 m through the member).  One
#: measure for a profile's 2D hull and a mesh's 3D one, so both paths drop alike.
STRAIGHT = 1e-9


def _side_offsets(prev: np.ndarray, at: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """Each corner ``at``'s distance from the side ``prev``-``nxt`` joining its neighbours,
    over that side's length squared (``(..., d)`` points, d = 2 or 3); 0 where the
    neighbours meet."""
    a, side = at - prev, nxt - prev
    if a.shape[-1] == 2:
        area2 = np.abs(a[..., 0] * side[..., 1] - a[..., 1] * side[..., 0])
    else:
        area2 = np.linalg.norm(np.cross(a, side), axis=-1)
    length2 = np.einsum("...i,...i", side, side)
    return np.where(length2 > 0, area2 / np.where(length2 > 0, length2, 1.0), 0.0)


def _hull_2d_ccw(P: np.ndarray) -> np.ndarray:
    """The convex hull of ``P: (k, 2)``, counter-clockwise, without corners on straight
    sides (:data:`STRAIGHT`); ``P`` itself when it already is such a polygon."""
    e = P[np.r_[1:len(P), 0]] - P
    e1 = e[np.r_[1:len(e), 0]]
    cross = e[:, 0] * e1[:, 1] - e[:, 1] * e1[:, 0]
    # convex and counter-clockwise: every turn left, off the side its neighbours span (the
    # side is e + e1), and one turn in all (not a polygon winding twice, such as a prism's
    # two caps projected onto each other)
    side = e + e1
    if (cross > STRAIGHT * np.einsum("ij,ij->i", side, side)).all() and \
            abs(np.arctan2(cross, (e * e1).sum(axis=1)).sum() - 2 * np.pi) < 1e-6:
        return P
    return _drop_straight(convex_hull_2d(P))


def _drop_straight(P: np.ndarray) -> np.ndarray:
    """The convex polygon ``P: (k, 2)`` without its corners on the sides joining their
    neighbours (:data:`STRAIGHT`): the straightest first, one at a time, as its neighbours'
    change (of two twins one stays), as :func:`convex_hull` does in 3D."""
    while P.shape[0] > 3:
        rel = _side_offsets(np.roll(P, 1, axis=0), P, np.roll(P, -1, axis=0))
        i = int(np.argmin(rel))
        if rel[i] > STRAIGHT:
            break
        P = np.delete(P, i, axis=0)
    return P


def circumscribed_polygon(centre: np.ndarray, radius: float, sides: int = CIRCLE_SIDES) -> np.ndarray:
    """A regular polygon ``(sides, 2)`` CCW whose edges touch the circle (it contains it)."""
    R = radius / math.cos(math.pi / sides)
    a = 2 * math.pi * (np.arange(sides) + 0.5) / sides
    return np.asarray(centre, dtype=float) + R * np.stack([np.cos(a), np.sin(a)], axis=1)


@functools.lru_cache(maxsize=8)
def _unit_polygon(sides: int) -> np.ndarray:
    p = circumscribed_polygon(np.zeros(2), 1.0, sides)
    p.setflags(write=False)
    return p


def prism_volume(hull: HullMesh) -> float:
    """Volume of a hull made by :func:`prism_hull` (shoelace area x depth)."""
    n = hull.vertices.shape[0] // 2
    x, y = hull.vertices[:n, 0], hull.vertices[:n, 1]
    area = 0.5 * float(x @ np.roll(y, -1) - y @ np.roll(x, -1))
    return abs(area * float(hull.vertices[n, 2]))


@functools.lru_cache(maxsize=256)
def _prism_template(n: int) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Outward triangles and facet groups of the prism over an n-gon (bottom 0..n-1 at
    z = 0, top n..2n-1), for a positive depth."""
    i = np.arange(n)
    j = (i + 1) % n
    fan = np.arange(1, n - 1)
    faces = np.concatenate([
        np.stack([np.zeros(n - 2, dtype=np.int64), fan + 1, fan], axis=1),            # bottom, -Z
        np.stack([np.full(n - 2, n), n + fan, n + fan + 1], axis=1),                  # top, +Z
        np.stack([i, j, n + j], axis=1),                                              # sides
        np.stack([i, n + j, n + i], axis=1),
    ]).astype(np.int64)
    caps = np.stack([np.arange(n)[::-1], np.arange(n, 2 * n)]).astype(np.int64)
    quads = np.stack([i, j, n + j, n + i], axis=1).astype(np.int64)
    groups = (quads, caps) if n > 4 else ((np.concatenate([caps, quads]),) if n == 4 else (caps, quads))
    for a in (faces, *groups):
        a.setflags(write=False)
    return faces, groups


def prism_hull(profile: np.ndarray, depth: float, radius: float | None = None) -> HullMesh:
    """Hull of the right prism of ``profile: (k, 2)`` (CCW, z = 0) extruded to z = ``depth``
    (> 0); a circle profile (``radius`` set, ``profile`` its inscribed polygon) gets a
    circumscribed polygon so the hull contains the true cylinder."""
    P = np.asarray(profile, dtype=float)
    if radius is not None:
        P = circumscribed_polygon(P.mean(axis=0), radius)
    P = _hull_2d_ccw(P)
    n = P.shape[0]
    V = np.zeros((2 * n, 3))
    V[:n, :2] = P
    V[n:, :2] = P
    V[n:, 2] = depth
    faces, groups = _prism_template(n)
    if depth < 0:
        return HullMesh(V, faces[:, ::-1], tuple(g[:, ::-1] for g in groups))
    return HullMesh(V, faces, groups)


def face_planes(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals ``(k, 3)`` and offsets ``(k,)`` (``n . x <= d`` inside) of a
    convex hull's triangles, leaving out those without area (their normals are rounding; a
    hull from another tool may have them): the other triangles of their facet carry its
    plane."""
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(b - a, c - a)
    area2 = np.linalg.norm(n, axis=1)
    longest = np.max([np.einsum("ij,ij->i", x, x) for x in (b - a, c - b, a - c)], axis=0)
    keep = area2 > 1e-9 * longest
    n = n[keep] / area2[keep, None]
    return n, np.einsum("ij,ij->i", n, a[keep])


def inside(hull: HullMesh, points: np.ndarray) -> np.ndarray:
    """Signed distance ``(n,)`` of ``points`` outside the hull's face planes (max over
    faces; <= 0 inside)."""
    n, d = face_planes(hull.vertices, hull.faces)
    return (np.asarray(points, dtype=float) @ n.T - d).max(axis=1)


def cylinder_hull(p0: np.ndarray, p1: np.ndarray, radius: float, sides: int = CIRCLE_SIDES) -> HullMesh:
    """Hull of the cylinder {p0, p1, radius}: the prism of its circumscribed polygon, the
    polygon's phase fixed by the axis direction alone (from the end lower in z, y, x) so
    every computation of one cylinder gives one hull."""
    from .polygon import plane_basis

    a, b = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    qa, qb = tuple(np.round(a, 9)[::-1]), tuple(np.round(b, 9)[::-1])
    if qb < qa:
        a, b = b, a
    d = b - a
    length = float(np.linalg.norm(d))
    axis = d / length if length > 0 else np.array([0.0, 0.0, 1.0])
    basis = plane_basis(axis)
    local = prism_hull(_unit_polygon(sides) * radius, length)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = basis[0], basis[1], axis, a
    if np.linalg.det(T[:3, :3]) < 0:
        T[:3, 1] = -T[:3, 1]
    return local.transformed(T)


def is_round_section(points: np.ndarray, p0: np.ndarray, p1: np.ndarray, radius: float,
                     min_points: int = 16) -> bool:
    """True when ``points`` (a meshed prism's vertices) all lie on the cylinder's mantle
    and its section has at least ``min_points`` corners: a tessellated circle."""
    d = np.asarray(p1, dtype=float) - p0
    L = np.linalg.norm(d)
    if L == 0 or radius <= 0:
        return False
    a = d / L
    rel = np.asarray(points, dtype=float) - p0
    t = rel @ a
    radial = np.linalg.norm(rel - t[:, None] * a, axis=1)
    return bool(points.shape[0] >= 2 * min_points and np.abs(radial - radius).max() <= 1e-6 * max(radius, 1e-3))


def canonical_batch(V: np.ndarray, groups: tuple[np.ndarray, ...], digits: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`HullMesh.canonical` of E hulls sharing one facet structure at once:
    ``V: (E, m, 3)`` their vertices, ``groups`` their facet groups; returns the sorted
    vertices ``(E, m, 3)`` and triangles ``(E, t, 3)``."""
    # (np.take_along_axis / put_along_axis spelt out as the fancy indexing they do: the
    # same arrays, without their per-call overhead, which is most of the cost on a few hulls)
    E, m, _ = V.shape
    q = np.round(V, digits)
    order = np.lexsort((q[:, :, 0], q[:, :, 1], q[:, :, 2]), axis=-1)
    rank = np.empty_like(order)
    rows2 = np.arange(E)[:, None]
    rank[rows2, order] = np.arange(m)
    rows = rows2[:, :, None]
    tris = []
    for group in groups:
        k, s = group.shape
        P = rank[rows, group[None]]  # (E, k, s)
        first = np.argmin(P, axis=2)
        P = P[rows, np.arange(k)[None, :, None], (first[:, :, None] + np.arange(s)) % s]
        fan = np.arange(1, s - 1)
        T = np.empty((E, k, s - 2, 3), dtype=P.dtype)
        T[..., 0] = P[:, :, :1]
        T[..., 1] = P[:, :, fan]
        T[..., 2] = P[:, :, fan + 1]
        tris.append(T.reshape(E, -1, 3))
    F = np.concatenate(tris, axis=1) if len(tris) > 1 else tris[0]
    idx = np.lexsort((F[:, :, 2], F[:, :, 1], F[:, :, 0]), axis=-1)
    F = F[rows2, idx]
    Vs = V[rows2, order]
    return Vs, F


def transform_batch(V_local: np.ndarray, matrices: np.ndarray) -> np.ndarray:
    """``V_local: (E, m, 3)`` through ``matrices: (E, 4, 4)``."""
    return np.einsum("emj,eij->emi", V_local, matrices[:, :3, :3]) + matrices[:, None, :3, 3]


def cylinder_hulls_batch(p0: np.ndarray, p1: np.ndarray, radius: np.ndarray, sides: int = CIRCLE_SIDES
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Canonical hulls of E cylinders (see :func:`cylinder_hull`) at once: vertices
    ``(E, 2 sides, 3)`` and triangles."""
    a, b = np.asarray(p0, dtype=float).copy(), np.asarray(p1, dtype=float).copy()
    qa, qb = np.round(a, 9), np.round(b, 9)
    swap = (qb[:, 2] < qa[:, 2]) | ((qb[:, 2] == qa[:, 2]) & ((qb[:, 1] < qa[:, 1]) | (
        (qb[:, 1] == qa[:, 1]) & (qb[:, 0] < qa[:, 0]))))
    a[swap], b[swap] = b[swap], a[swap].copy()
    d = b - a
    L = row_norms(d)
    n = d / np.where(L > 0, L, 1.0)[:, None]
    n[L == 0] = (0.0, 0.0, 1.0)
    # plane_basis, vectorised
    u = np.where((np.abs(n[:, 0]) < 0.9)[:, None],
                 np.stack([np.zeros_like(L), -n[:, 2], n[:, 1]], axis=1),
                 np.stack([n[:, 2], np.zeros_like(L), -n[:, 0]], axis=1))
    u /= row_norms(u, keepdims=True)
    v = cross_rows(n, u)
    P = _unit_polygon(sides)
    k = P.shape[0]
    local = np.zeros((len(L), 2 * k, 3))
    local[:, :k, :2] = P[None] * radius[:, None, None]
    local[:, k:, :2] = local[:, :k, :2]
    local[:, k:, 2] = L[:, None]
    T = np.zeros((len(L), 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3], T[:, 3, 3] = u, v, n, a, 1.0
    _, groups = _prism_template(k)
    return canonical_batch(transform_batch(local, T), groups)
