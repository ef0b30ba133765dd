"""Planes, planar faces of triangle meshes, and convex polygons in 3D.

A polygon is ``(k, 3) float`` vertices in order, counter-clockwise seen from the side its
normal points to (the right-hand rule over the vertices gives the normal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from .tolerances import TOL


@dataclass(frozen=True)
class PlanarFace:
    """A set of coplanar triangles of a mesh with one outward normal.

    ``normal: (3,)`` unit, pointing out of the solid (the triangles' winding);
    ``offset``: the plane is ``normal . x = offset``; ``area``: total triangle area;
    ``triangles: (k,) int`` indices into the mesh's faces.
    """

    normal: np.ndarray
    offset: float
    area: float
    triangles: np.ndarray


def triangle_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals ``(m, 3)`` and areas ``(m,)`` of triangles ``faces: (m, 3) int`` over
    ``vertices: (n, 3)``.  Degenerate triangles get a zero normal and zero area."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(cross, axis=1)
    areas = 0.5 * norm
    safe = np.where(norm > 0, norm, 1.0)
    normals = cross / safe[:, None]
    normals[norm <= 0] = 0.0
    return normals, areas


def planar_faces(
    vertices: np.ndarray,
    faces: np.ndarray,
    angle_tol: float = TOL.normal_cos,
    dist_tol: float = TOL.plane_distance,
) -> list[PlanarFace]:
    """Group the triangles of a mesh into planar faces, largest area first.

    Two triangles belong to one face when their normals agree within ``angle_tol``
    (``1 - n1 . n2``) and their planes within ``dist_tol`` metres.  Coplanar triangles that
    are not connected (two panels in one plane) share a face here: split them with
    :func:`face_polygons`.
    """
    normals, areas = triangle_normals(vertices, faces)
    valid = areas > TOL.min_triangle_area
    idx = np.flatnonzero(valid)
    if idx.size == 0:
        return []
    n = normals[idx]
    d = np.einsum("ij,ij->i", n, vertices[faces[idx, 0]])
    a = areas[idx]
    order = np.argsort(-a, kind="stable")
    unassigned = np.ones(idx.size, dtype=bool)
    result: list[PlanarFace] = []
    for i in order:
        if not unassigned[i]:
            continue
        cand = np.flatnonzero(unassigned)
        same = (n[cand] @ n[i] > 1.0 - angle_tol) & (np.abs(d[cand] - d[i]) < dist_tol)
        members = cand[same]
        unassigned[members] = False
        w = a[members]
        normal = (n[members] * w[:, None]).sum(axis=0)
        normal /= np.linalg.norm(normal)
        offset = float((d[members] * w).sum() / w.sum())
        result.append(PlanarFace(normal, offset, float(w.sum()), idx[members]))
    result.sort(key=lambda f: -f.area)
    return result


def plane_basis(normal: np.ndarray) -> np.ndarray:
    """Two unit vectors ``(2, 3)`` (u, v) with (u, v, normal) right-handed and orthonormal."""
    nx, ny, nz = (float(c) for c in normal)
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / length, ny / length, nz / length
    if abs(nx) < 0.9:  # u = (1, 0, 0) x n
        ux, uy, uz = 0.0, -nz, ny
    else:  # u = (0, 1, 0) x n
        ux, uy, uz = nz, 0.0, -nx
    lu = math.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / lu, uy / lu, uz / lu
    # v = n x u
    return np.array([[ux, uy, uz], [ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux]])


def face_polygons(
    vertices: np.ndarray, faces: np.ndarray, face: PlanarFace
) -> list[tuple[np.ndarray, list[np.ndarray]]]:
    """Boundary of a planar face as polygons, one per connected component.

    Returns ``[(outer: (k, 3), holes: [(h, 3), ...]), ...]``, each ring counter-clockwise
    about ``face.normal`` (holes clockwise), collinear vertices removed, each vertex snapped
    to the mesh vertex it came from so no accuracy is lost in the 2D round trip.
    """
    basis = plane_basis(face.normal)
    origin = vertices[faces[face.triangles[0], 0]]
    used = np.unique(faces[face.triangles])
    local = (vertices[used] - origin) @ basis.T
    remap = np.full(vertices.shape[0], -1)
    remap[used] = np.arange(used.size)
    tris = remap[faces[face.triangles]]
    geoms = shapely.polygons(local[tris])
    merged = shapely.union_all(geoms, grid_size=None)
    if not merged.is_valid:
        merged = shapely.make_valid(merged)
    parts = [g for g in getattr(merged, "geoms", [merged]) if g.geom_type == "Polygon" and g.area > 0]
    offset_point = origin + face.normal * (face.offset - face.normal @ origin)

    def lift(ring_coords: np.ndarray) -> np.ndarray:
        pts = np.asarray(ring_coords)[:-1]
        pts = drop_collinear(pts)
        # snap back to the originating mesh vertices
        dist = np.linalg.norm(local[None, :, :] - pts[:, None, :], axis=2)
        nearest = dist.argmin(axis=1)
        snapped = dist[np.arange(pts.shape[0]), nearest] < TOL.snap
        out = offset_point + pts @ basis
        out[snapped] = vertices[used[nearest[snapped]]]
        return out

    result = []
    for poly in sorted(parts, key=lambda p: -p.area):
        poly = shapely.geometry.polygon.orient(poly, 1.0)
        outer = lift(np.asarray(poly.exterior.coords))
        holes = [lift(np.asarray(r.coords)) for r in poly.interiors]
        result.append((outer, holes))
    return result


def drop_collinear(pts: np.ndarray, tol: float = TOL.collinear) -> np.ndarray:
    """Remove vertices of a closed 2D ring ``(k, 2)`` that lie on the segment of their
    neighbours (and repeated vertices)."""
    if 3 < pts.shape[0] <= _SMALL_RING and pts.ndim == 2 and pts.shape[1] == 2 and pts.dtype == np.float64:
        return _drop_collinear_small(pts, tol)
    return _drop_collinear_arrays(pts, tol)


def _drop_collinear_arrays(pts: np.ndarray, tol: float) -> np.ndarray:
    """:func:`drop_collinear` in numpy (long rings)."""
    while pts.shape[0] > 3:
        prev = np.concatenate([pts[-1:], pts[:-1]])
        nxt = np.concatenate([pts[1:], pts[:1]])
        a = pts - prev
        b = nxt - pts
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        la = np.sqrt(a[:, 0] ** 2 + a[:, 1] ** 2)
        lb = np.sqrt(b[:, 0] ** 2 + b[:, 1] ** 2)
        bad = (np.abs(cross) <= tol * np.maximum(la * lb, 1e-300)) | (la < TOL.snap)
        if not bad.any():
            break
        pts = np.delete(pts, int(np.flatnonzero(bad)[0]), axis=0)
    return pts


def _drop_collinear_small(pts: np.ndarray, tol: float) -> np.ndarray:
    """:func:`drop_collinear` of a short ring in plain floats: the same arithmetic, the same
    vertices dropped (the first bad one each round), ``pts`` itself when none is."""
    P = pts.tolist()
    snap = TOL.snap
    dropped = False
    while len(P) > 3:
        k = len(P)
        bad = -1
        for i in range(k):
            px, py = P[i - 1]
            x, y = P[i]
            nx, ny = P[i + 1 - k]
            ax, ay, bx, by = x - px, y - py, nx - x, ny - y
            la = math.sqrt(ax * ax + ay * ay)
            if abs(ax * by - ay * bx) <= tol * max(la * math.sqrt(bx * bx + by * by), 1e-300) or la < snap:
                bad = i
                break
        if bad < 0:
            break
        del P[bad]
        dropped = True
    return np.array(P) if dropped else pts


def polygon_normal(polygon: np.ndarray) -> np.ndarray:
    """Unit normal ``(3,)`` of a planar polygon ``(k, 3)`` by Newell's method (right-hand
    rule over the vertex order)."""
    p = np.asarray(polygon, dtype=float)
    q = np.roll(p, -1, axis=0)
    n = np.array(
        [
            ((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])).sum(),
            ((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])).sum(),
            ((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])).sum(),
        ]
    )
    length = np.linalg.norm(n)
    return n / length if length > 0 else n


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of ``a, b: (n, 3)`` (several times faster than np.cross on
    small arrays)."""
    out = np.empty((a.shape[0], 3))  # what np.stack(..., axis=1) gives, without its overhead
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def row_norms(a: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """``np.linalg.norm(a, axis=1)`` of a float array ``(n, d)``, bit for bit, without its
    per-call overhead (most of the cost on a few rows)."""
    return np.sqrt(np.add.reduce(a * a, axis=1, keepdims=keepdims))


def mean_rows(a: np.ndarray) -> np.ndarray:
    """``a.mean(axis=0)`` of a float array, bit for bit, without the call overhead."""
    return np.add.reduce(a, axis=0) / a.shape[0]


def polygon_area(polygon: np.ndarray) -> float:
    """Area of a planar polygon ``(k, 3)``."""
    p = np.asarray(polygon, dtype=float)
    q = np.concatenate([p[1:], p[:1]])
    n = np.add.reduce(cross_rows(p, q), axis=0)
    return 0.5 * math.sqrt(n.dot(n))  # np.linalg.norm(n), the same arithmetic


def is_convex(polygon: np.ndarray, normal: np.ndarray, tol: float = TOL.collinear) -> bool:
    """True when the polygon ``(k, 3)`` turns left (about ``normal``) at every vertex."""
    p = np.asarray(polygon, dtype=float)
    a = p - np.concatenate([p[-1:], p[:-1]])
    b = np.concatenate([p[1:], p[:1]]) - p
    turn = cross_rows(a, b) @ normal
    scale = row_norms(a) * row_norms(b)
    return bool((turn >= -tol * scale).all())


def planarity_error(polygon: np.ndarray, normal: np.ndarray) -> float:
    """Largest distance (m) of the polygon's vertices from its mean plane along ``normal``."""
    p = np.asarray(polygon, dtype=float)
    d = p @ normal
    return float(np.abs(d - d.mean()).max())


def convex_parts(outer: np.ndarray, holes: list[np.ndarray], normal: np.ndarray) -> list[np.ndarray]:
    """Split a planar polygon (``outer: (k, 3)`` CCW about ``normal``, optional holes) into
    convex polygons covering it exactly (Hertel-Mehlhorn over a constrained Delaunay
    triangulation: at most four times the optimal number of parts).  A convex polygon
    without holes comes back as it is."""
    if not holes and is_convex(outer, normal):
        return [outer]
    basis = plane_basis(normal)
    origin = outer[0]
    allpts = np.vstack([outer] + holes)
    local_all = (allpts - origin) @ basis.T
    k = outer.shape[0]
    shell = local_all[:k]
    hole_rings = []
    start = k
    for h in holes:
        hole_rings.append(local_all[start : start + h.shape[0]])
        start += h.shape[0]
    poly = shapely.Polygon(shell, hole_rings)
    tris = shapely.constrained_delaunay_triangles(poly)
    # index triangle vertices back into allpts
    pieces: list[list[int]] = []
    for t in getattr(tris, "geoms", [tris]):
        coords = np.asarray(t.exterior.coords)[:-1]
        ids = [int(np.linalg.norm(local_all - c, axis=1).argmin()) for c in coords]
        if _signed_area2(local_all[ids]) < 0:
            ids.reverse()
        pieces.append(ids)
    pieces = _hertel_mehlhorn(pieces, local_all)
    return [allpts[ids] for ids in pieces]


def _signed_area2(p: np.ndarray) -> float:
    return float((p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]).sum())


def _is_convex_2d(p: np.ndarray) -> bool:
    a = p - np.roll(p, 1, axis=0)
    b = np.roll(p, -1, axis=0) - p
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    scale = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    return bool((cross >= -TOL.collinear * scale).all())


def _hertel_mehlhorn(pieces: list[list[int]], pts: np.ndarray) -> list[list[int]]:
    """Greedily remove diagonals between CCW convex pieces while the union stays convex."""
    merged = True
    while merged:
        merged = False
        edge_owner: dict[tuple[int, int], int] = {}
        for pi, ids in enumerate(pieces):
            for a, b in zip(ids, ids[1:] + ids[:1]):
                edge_owner[(a, b)] = pi
        for (a, b), pi in sorted(edge_owner.items()):
            pj = edge_owner.get((b, a))
            if pj is None or pj == pi:
                continue
            P, Q = pieces[pi], pieces[pj]
            i = P.index(a)
            # P has a->b; Q has b->a. Union ring: P from b around to a, then Q from a around to b.
            p_rot = P[P.index(b):] + P[: P.index(b)]  # starts at b, ends at a
            q_rot = Q[Q.index(a):] + Q[: Q.index(a)]  # starts at a, ends at b
            ring = p_rot + q_rot[1:-1]
            del i
            if _is_convex_2d(pts[ring]):
                pieces = [p for k, p in enumerate(pieces) if k not in (pi, pj)] + [ring]
                merged = True
                break
    # tidy: drop collinear vertices introduced by merges
    out = []
    for ids in pieces:
        ring = list(ids)
        changed = True
        while changed and len(ring) > 3:
            changed = False
            for k in range(len(ring)):
                a, b, c = pts[ring[k - 1]], pts[ring[k]], pts[ring[(k + 1) % len(ring)]]
                u, v = b - a, c - b
                if abs(u[0] * v[1] - u[1] * v[0]) <= TOL.collinear * np.linalg.norm(u) * np.linalg.norm(v):
                    ring.pop(k)
                    changed = True
                    break
        out.append(ring)
    out.sort(key=lambda r: min(r))
    return out


def point_in_convex(point: np.ndarray, polygon: np.ndarray, normal: np.ndarray, margin: float = 0.0) -> bool:
    """True when ``point: (3,)`` projected on the polygon's plane lies inside the convex
    ``polygon: (k, 3)`` (CCW about ``normal``), allowing ``margin`` metres outside."""
    p = np.asarray(polygon, dtype=float)
    edges = np.concatenate([p[1:], p[:1]]) - p
    inward = cross_rows(np.broadcast_to(normal, edges.shape), edges)
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    return bool((((point - p) * inward).sum(axis=1) >= -margin).all())


def point_in_ring_2d(point: np.ndarray, ring: np.ndarray, margin: float = 0.0) -> bool:
    """True when ``point: (2,)`` is inside the closed ring ``ring: (k, 2)`` (any
    orientation, concave allowed; even-odd rule) or within ``margin`` of its boundary."""
    x, y = float(point[0]), float(point[1])
    a = np.asarray(ring, dtype=float)
    if a.shape[0] <= _SMALL_RING:
        return _point_in_small_ring(x, y, a.tolist(), margin)
    b = np.roll(a, -1, axis=0)
    crosses = ((a[:, 1] > y) != (b[:, 1] > y)) & (
        x < (b[:, 0] - a[:, 0]) * (y - a[:, 1]) / np.where(b[:, 1] != a[:, 1], b[:, 1] - a[:, 1], 1.0) + a[:, 0]
    )
    if int(crosses.sum()) % 2 == 1:
        return True
    if margin <= 0:
        return False
    e = b - a
    t = np.clip(((x - a[:, 0]) * e[:, 0] + (y - a[:, 1]) * e[:, 1]) / np.maximum((e**2).sum(axis=1), 1e-300), 0.0, 1.0)
    d2 = (a[:, 0] + t * e[:, 0] - x) ** 2 + (a[:, 1] + t * e[:, 1] - y) ** 2
    return bool(d2.min() <= margin * margin)


#: rings up to this many vertices are tested in plain floats (numpy calls cost more)
_SMALL_RING = 32


def _point_in_small_ring(x: float, y: float, ring: list, margin: float) -> bool:
    """:func:`point_in_ring_2d` on a list of vertices, the same arithmetic in plain floats
    (the same answer to the bit)."""
    k = len(ring)
    inside = False
    for i in range(k):
        ax, ay = ring[i][0], ring[i][1]
        bx, by = ring[i + 1 - k][0], ring[i + 1 - k][1]
        if (ay > y) != (by > y) and x < (bx - ax) * (y - ay) / (by - ay if by != ay else 1.0) + ax:
            inside = not inside
    if inside:
        return True
    if margin <= 0:
        return False
    best = math.inf
    for i in range(k):
        ax, ay = ring[i][0], ring[i][1]
        ex, ey = ring[i + 1 - k][0] - ax, ring[i + 1 - k][1] - ay
        t = ((x - ax) * ex + (y - ay) * ey) / max(ex * ex + ey * ey, 1e-300)
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t  # (a NaN stays NaN, as np.clip leaves it)
        d2 = (ax + t * ex - x) ** 2 + (ay + t * ey - y) ** 2
        if d2 < best or d2 != d2:
            best = d2
    return bool(best <= margin * margin)


def convex_hull_2d(P: np.ndarray) -> np.ndarray:
    """The convex hull of ``P: (k, 2)`` counter-clockwise from its lowest corner (the
    leftmost of the lowest), by GEOS (shapely: already loaded, where scipy's qhull would add
    a quarter of a second to a cold ``bimclimb compile``); ValueError when the points span
    no area or hold a non-finite number (as scipy's ConvexHull)."""
    P = np.asarray(P, dtype=float)
    if not np.isfinite(P).all():
        raise ValueError("no convex hull: a point is not finite")
    hull = shapely.convex_hull(shapely.multipoints(P))
    if not isinstance(hull, shapely.Polygon) or hull.area <= 0:
        raise ValueError("no convex hull: the points span no area")
    ring = np.asarray(hull.exterior.coords, dtype=float)[:-1]
    if _signed_area2(ring) < 0:
        ring = ring[::-1]
    start = int(np.lexsort((ring[:, 0], ring[:, 1]))[0])
    return np.roll(ring, -start, axis=0)

