"""Several cylinders whose union encloses a shape, for obstacles one cylinder fits badly
(a railing, an L-shaped or a slab-like member).

The shape (a triangle mesh) is split into its connected components (a railing's rail and
posts); each component is covered through its convex hull, either by its own smallest
cylinder or by a hexagonal tiling of its footprint across one of its principal axes: every
tile's piece of the hull (hull ∩ hexagonal prism) gets the cylinder along that axis holding
the piece exactly (its footprint's smallest circle, its lowest and highest points over the
footprint).  A union of pieces of the hulls holds the shape, so the union of their
cylinders does.  Per component the fewest cylinders within the volume target win.

Hexagons, not squares: a disc holds a hexagon with 1.21x its area, a square with 1.57x.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from .cylinder import Cylinder, enveloping_cylinder, min_circle_floats, min_enclosing_circle
from .hull import HullMesh, convex_hull
from .polygon import plane_basis

#: cylinders per component at most
MAX_CYLINDERS = 48
#: cylinders per component of a mesh that is not a prism (their tiles are clipped in 3D)
MESH_LIMIT = 32
#: per-component volume target, below the element's 1.5x bound to leave room for rounding
COMPONENT_TARGET = 1.45


def components(vertices: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """Vertex index arrays of the mesh's connected components (sharing vertices), in order
    of their first vertex."""
    from scipy.sparse import coo_matrix  # only meshes that are not prisms need it
    from scipy.sparse.csgraph import connected_components

    n = vertices.shape[0]
    f = np.asarray(faces, dtype=np.int64)
    rows = np.concatenate([f[:, 0], f[:, 1]])
    cols = np.concatenate([f[:, 1], f[:, 2]])
    g = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
    k, labels = connected_components(g, directed=False)
    used = np.zeros(n, dtype=bool)
    used[f.ravel()] = True
    out = [np.flatnonzero((labels == i) & used) for i in range(k)]
    return [c for c in out if c.size]


class _Piecewise:
    """A convex hull seen along ``axis``: footprint and top/bottom over any point."""

    def __init__(self, hull: HullMesh, axis: np.ndarray):
        self.axis = axis / np.linalg.norm(axis)
        self.basis = plane_basis(self.axis)
        V = hull.vertices
        self.origin = V.mean(axis=0)
        rel = V - self.origin
        self.uv = rel @ self.basis.T
        self.t = rel @ self.axis
        F = hull.faces
        from scipy.spatial import ConvexHull

        # the facets' planes as qhull fits them: a sliver triangle's own cross product can
        # tilt its plane enough to cut the hull (10 um on a 0.1 m Tekla part)
        planes = np.unique(ConvexHull(rel).equations, axis=0)
        n, self.off = planes[:, :3], -planes[:, 3]
        self.nuv = n @ self.basis.T
        self.nt = n @ self.axis
        edges = mesh_edges(F)
        self.e0 = self.uv[edges[:, 0]]
        self.e1 = self.uv[edges[:, 1]]

        self.footprint = self.uv[ConvexHull(self.uv).vertices]  # CCW
        scale = float(np.abs(rel).max()) or 1.0
        self.eps = 1e-12 * scale

    def pieces(self, centres: np.ndarray, R: float) -> list[Cylinder | None]:
        """The cylinder along the axis holding the hull's piece over each hexagon of
        circumradius ``R`` about ``centres: (c, 2)`` (None where the hexagon misses the
        footprint): the piece's footprint (the footprint clipped by the hexagon) in its
        smallest circle, from the lowest to the highest point of the hull over it.  Those
        extremes lie at the piece footprint's corners, at hull vertices over it, or where
        hull edges cross the hexagon's sides: all the cells' candidates are found, and the
        hull's range over them taken, in one pass."""
        m = centres.shape[0]
        if m == 0:
            return []
        h = R * math.sqrt(3) / 2
        N = _HEX_N  # (6, 2)
        O = centres @ N.T + h  # (c, 6): cell c is N[k] . x <= O[c, k]
        foot = [(float(a), float(b)) for a, b in self.footprint]
        Gs = []
        for c in range(m):
            G = foot
            for k in range(6):
                G = _clip_list(G, _HEX_NORMALS[k][0], _HEX_NORMALS[k][1], float(O[c, k]))
                if len(G) < 3:
                    break
            Gs.append(G if len(G) >= 3 else None)
        live = np.array([g is not None for g in Gs])
        if not live.any():
            return [None] * m
        eps = self.eps
        # hull vertices inside each cell
        side = self.uv @ N.T  # (n, 6)
        inside = (side[None, :, :] <= O[:, None, :] + eps).all(axis=2) & live[:, None]  # (c, n)
        ci, vi = np.nonzero(inside)
        pts = [self.uv[vi]]
        cell = [ci]
        # hull edges crossing a cell's side, where they cross, if inside the cell
        s0 = (self.e0 @ N.T)[None, :, :] - O[:, None, :]  # (c, E, 6)
        s1 = (self.e1 @ N.T)[None, :, :] - O[:, None, :]
        cross = ((s0 < 0) != (s1 < 0)) & live[:, None, None]
        cc, ee, kk = np.nonzero(cross)
        if cc.size:
            a, b = s0[cc, ee, kk], s1[cc, ee, kk]
            p = self.e0[ee] + (a / (a - b))[:, None] * (self.e1[ee] - self.e0[ee])
            ok = (p @ N.T <= O[cc] + eps).all(axis=1)
            pts.append(p[ok])
            cell.append(cc[ok])
        for c, G in enumerate(Gs):
            if G is not None:
                pts.append(np.array(G))
                cell.append(np.full(len(G), c))
        P, cell = np.concatenate(pts), np.concatenate(cell)
        rhs = self.off[None, :] - P @ self.nuv.T  # nt * t <= rhs
        up = self.nt > 1e-12
        dn = self.nt < -1e-12
        top = (rhs[:, up] / self.nt[up]).min(axis=1)
        bottom = (rhs[:, dn] / self.nt[dn]).max(axis=1)
        lo = np.full(m, np.inf)
        hi = np.full(m, -np.inf)
        np.minimum.at(lo, cell, bottom)
        np.maximum.at(hi, cell, top)
        out: list[Cylinder | None] = []
        for c, G in enumerate(Gs):
            if G is None or not hi[c] > lo[c]:
                out.append(None)
                continue
            cx, cy, r = min_circle_floats(G)
            base = self.origin + np.array([cx, cy]) @ self.basis
            out.append(Cylinder(base + lo[c] * self.axis, base + hi[c] * self.axis, float(r)))
        return out


def hex_cover(hull: "HullMesh | _Piecewise", axis: np.ndarray, R: float, limit: int = MAX_CYLINDERS
              ) -> list[Cylinder] | None:
    """Cylinders along ``axis`` over a hexagonal tiling (circumradius ``R``) of the hull's
    footprint; None when more than ``limit`` are needed."""
    pw = hull if isinstance(hull, _Piecewise) else _Piecewise(hull, axis)
    lo = pw.footprint.min(axis=0)
    hi = pw.footprint.max(axis=0)
    centres = _hex_centres(lo, hi, R, limit)
    if centres is None:
        return None
    near = ~((centres < lo - R).any(axis=1) | (centres > hi + R).any(axis=1))
    out = [c for c in pw.pieces(centres[near], R) if c is not None]
    return None if len(out) > limit else out


def _hex_centres(lo: np.ndarray, hi: np.ndarray, R: float, limit: int) -> np.ndarray | None:
    """``(m, 2)``: centres of a hexagonal tiling (circumradius ``R``) over the box ``lo``-``hi``,
    centred on the box so the tiling is symmetric, row by row; None when the lattice would
    be too large for ``limit`` tiles."""
    dx, dy = math.sqrt(3) * R, 1.5 * R
    nx = int(math.ceil((hi[0] - lo[0]) / dx)) + 2
    ny = int(math.ceil((hi[1] - lo[1]) / dy)) + 2
    if nx * ny > 4 * limit + 16:
        return None
    c0 = 0.5 * (lo + hi)
    jj, ii = np.meshgrid(np.arange(-(ny // 2) - 1, ny // 2 + 2), np.arange(-(nx // 2) - 1, nx // 2 + 2), indexing="ij")
    return np.stack([c0[0] + (ii + 0.5 * (jj & 1)) * dx, c0[1] + jj * dy], axis=-1).reshape(-1, 2)


#: strips tried along a section's long axis before hexagonal tilings
MAX_STRIPS = MAX_CYLINDERS
#: volume target of a prism's disc cover (below 1.5 for the rounding of the written map)
PROFILE_TARGET = 1.49


def _discs_over(F: np.ndarray, R: float, limit: int) -> list[tuple[np.ndarray, float]] | None:
    """Discs over the hexagonal tiling (circumradius R) of the convex polygon ``F: (k, 2)``
    (CCW): each tile's part of F in its smallest circle; a tile inside F is its own
    circumcircle, so only tiles across F's boundary are clipped."""
    lo, hi = F.min(axis=0), F.max(axis=0)
    centres = _hex_centres(lo, hi, R, limit)
    if centres is None:
        return None
    # F's edges as half-planes n . x <= o (outward normals of a CCW polygon)
    e = np.roll(F, -1, axis=0) - F
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    o = np.einsum("ij,ij->i", n, F)
    corners = R * np.array([[math.cos(math.radians(30 + 60 * k)), math.sin(math.radians(30 + 60 * k))] for k in range(6)])
    V = centres[:, None, :] + corners[None]  # (c, 6, 2)
    side = V @ n.T - o  # (c, 6, edges)
    inside = (side <= 1e-12 * R).all(axis=(1, 2))
    # a tile whose corners are all beyond one of F's edges misses F
    outside = (side > 0).all(axis=1).any(axis=1)
    out: list[tuple[np.ndarray, float]] = [(c, R) for c in centres[inside]]
    h = R * math.sqrt(3) / 2
    F_list = [(float(a), float(b)) for a, b in F]
    for cx, cy in centres[~inside & ~outside].tolist():
        G = F_list
        for nx_, ny_ in _HEX_NORMALS:
            G = _clip_list(G, nx_, ny_, nx_ * cx + ny_ * cy + h)
            if len(G) < 3:
                break
        if len(G) >= 3:
            cc, r = min_enclosing_circle(np.array(G))
            out.append((cc, r))
        if len(out) > limit:
            return None
    return out


_HEX_NORMALS = [(math.cos(math.radians(60 * k)), math.sin(math.radians(60 * k))) for k in range(6)]
_HEX_N = np.array(_HEX_NORMALS)


def _clip_list(poly: list[tuple[float, float]], nx: float, ny: float, o: float) -> list[tuple[float, float]]:
    """Sutherland-Hodgman: the part of the convex polygon ``poly`` (a list of (x, y); a few
    corners: plain floats beat numpy) where nx x + ny y <= o."""
    out = []
    k = len(poly)
    d = [x * nx + y * ny - o for x, y in poly]
    for i in range(k):
        j = i + 1 if i + 1 < k else 0
        di, dj = d[i], d[j]
        if di <= 0:
            out.append(poly[i])
        if (di < 0 < dj) or (dj < 0 < di):
            s = di / (di - dj)
            (xi, yi), (xj, yj) = poly[i], poly[j]
            out.append((xi + s * (xj - xi), yi + s * (yj - yi)))
    return out


#: tile counts across the longer side tried first, then refined in quarters below the first that fits
_COARSE = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)


def _search(attempt, budget: float, refine: bool = True):
    """The tiling with the fewest tiles within ``budget`` volume (coarse tile counts, then
    quarter steps below the first that fits or needs too many), else the least volume seen;
    ``attempt(k)`` gives ``(volume, result)`` or None when k tiles across need too many."""
    best = None
    prev = 0.0
    for k in _COARSE:
        got = attempt(k)
        if got is not None and (best is None or got[0] < best[0]):
            best = got
        if got is None or got[0] <= budget:
            for kk in np.arange(prev + 0.25, k - 1e-9, 0.25) if refine else ():
                g = attempt(float(kk))
                if g is None:
                    break
                if best is None or g[0] < best[0]:
                    best = g
                if g[0] <= budget:
                    return g
            if got is not None:
                return got
            return best
        prev = k
    return best


def disc_union_area(centres, radii) -> float:
    """Exact area of the union of discs ``centres: (k, 2)``, ``radii: (k,)``: Green's
    theorem over the arcs of each circle that no other disc covers (the union's boundary,
    counter-clockwise).  Parallel cylinders of one extent (a prism's cover) have the union
    volume ``disc_union_area(...) x length``."""
    C = [(float(x), float(y)) for x, y in np.asarray(centres, dtype=float).reshape(-1, 2)]
    R = [float(r) for r in np.asarray(radii, dtype=float).reshape(-1)]
    if not R:
        return 0.0
    # pairs only between discs whose x ranges can meet (a cover's discs overlap a few
    # neighbours), by bisection in x order; the arcs are sorted below, so the order the
    # pairs come in changes nothing
    order = sorted(range(len(C)), key=lambda i: C[i][0])
    xs = [C[i][0] for i in order]
    rmax = max(R)

    def near(x: float, reach: float) -> list[int]:
        reach = reach * (1 + 1e-9) + 1e-300
        return order[bisect.bisect_left(xs, x - reach):bisect.bisect_right(xs, x + reach)]

    keep = []
    for i, ((xi, yi), ri) in enumerate(zip(C, R)):
        if ri <= 0:
            continue
        inside = False
        for j in near(xi, rmax):
            if j == i:
                continue
            (xj, yj), rj = C[j], R[j]
            d = math.hypot(xi - xj, yi - yj)
            # i lies in j (of two equal discs the later one stays)
            if d + ri <= rj and (d + ri < rj or ri < rj or j > i):
                inside = True
                break
        if not inside:
            keep.append(i)
    kept = [False] * len(R)
    for i in keep:
        kept[i] = True
    total = 0.0
    for i in keep:
        (xi, yi), ri = C[i], R[i]
        cover = []
        for j in near(xi, ri + rmax):
            if j == i or not kept[j]:
                continue
            (xj, yj), rj = C[j], R[j]
            d = math.hypot(xj - xi, yj - yi)
            if d >= ri + rj or d + rj <= ri:
                continue  # apart, or j inside i: no arc of i covered
            phi = math.atan2(yj - yi, xj - xi)
            a = math.acos(max(-1.0, min(1.0, (ri * ri + d * d - rj * rj) / (2 * ri * d))))
            lo = (phi - a) % (2 * math.pi)
            hi = lo + 2 * a
            cover.append((lo, hi))
            if hi > 2 * math.pi:
                cover.append((lo - 2 * math.pi, hi - 2 * math.pi))
        cover.sort()
        free = []
        at = 0.0
        for lo, hi in cover:
            if lo > at:
                free.append((at, min(lo, 2 * math.pi)))
            at = max(at, hi)
        if at < 2 * math.pi:
            free.append((at, 2 * math.pi))
        for a, b in free:
            if b <= a:
                continue
            total += 0.5 * (ri * ri * (b - a) + ri * (xi * (math.sin(b) - math.sin(a)) - yi * (math.cos(b) - math.cos(a))))
    return total


def union_volume(p0, p1, radius) -> float:
    """Volume of the union of cylinders ``p0, p1: (k, 3)``, ``radius: (k,)``: exact for
    parallel cylinders of one extent (a prism's cover: the union of their discs x the
    length), else the sum of their volumes (an upper bound)."""
    P0 = np.asarray(p0, dtype=float).reshape(-1, 3)
    P1 = np.asarray(p1, dtype=float).reshape(-1, 3)
    r = np.asarray(radius, dtype=float).reshape(-1)
    if not r.size:
        return 0.0
    lengths = np.linalg.norm(P1 - P0, axis=1)
    total = float(np.sum(np.pi * r * r * lengths))
    length = float(lengths[0])
    if r.size == 1 or length <= 0:
        return total
    axis = (P1[0] - P0[0]) / length
    t0, t1 = P0 @ axis, P1 @ axis
    s0, s1 = P0 - t0[:, None] * axis, P1 - t1[:, None] * axis
    tol = 1e-9 * max(1.0, float(np.abs(P0).max()), float(np.abs(P1).max()))
    if (np.abs(t0 - t0[0]) <= tol).all() and (np.abs(t1 - t1[0]) <= tol).all() and (np.abs(s0 - s1) <= tol).all():
        return disc_union_area((s0 - s0[0]) @ plane_basis(axis).T, r) * length
    return total


def _strips(Q: np.ndarray, k: int) -> tuple[list[tuple[np.ndarray, float]], float]:
    """``k`` discs along x over the convex polygon ``Q: (m, 2)`` (CCW): each the smallest
    circle of Q's part in one of k equal strips across its x extent; and a lower bound of
    their union's area: the strips are disjoint, so the union holds each disc's part in
    its own strip (:func:`_disc_slab_area`)."""
    lo, hi = float(Q[:, 0].min()), float(Q[:, 0].max())
    w = (hi - lo) / k
    Q_list = [(float(a), float(b)) for a, b in Q]
    out = []
    bound = 0.0
    for i in range(k):
        a = lo + i * w if i else -math.inf
        b = lo + (i + 1) * w if i < k - 1 else math.inf
        G = Q_list
        if a != -math.inf:
            G = _clip_list(G, -1.0, 0.0, -a)
        if b != math.inf and len(G) >= 3:
            G = _clip_list(G, 1.0, 0.0, b)
        if len(G) >= 3:
            cx, cy, r = min_circle_floats(G)
            out.append((np.array([cx, cy]), r))
            bound += _disc_slab_area(r, a - cx, b - cx)
    return out, bound


def _disc_slab_area(r: float, a: float, b: float) -> float:
    """Area of the part of a disc of radius ``r`` (centred at 0) with ``a <= x <= b``."""
    def below(t: float) -> float:  # the part with x <= t
        if t <= -r:
            return 0.0
        if t >= r:
            return math.pi * r * r
        return t * math.sqrt(r * r - t * t) + r * r * math.asin(t / r) + 0.5 * math.pi * r * r

    return max(0.0, below(b) - below(a))


def _union(discs: list[tuple[np.ndarray, float]], budget: float = 0.0) -> float:
    """The discs' union area, or their summed area when that is already within ``budget``
    (it bounds the union: the same fits-or-not decision without the exact arcs)."""
    total = math.pi * sum(r * r for _, r in discs)
    if total <= budget:
        return total
    return disc_union_area([c for c, _ in discs], [r for _, r in discs])


_SLACK = 1 + 1e-9  # a lower bound beyond a value by this much is beyond it, rounding aside


def _fewest_strips(Q: np.ndarray, budget: float):
    """``(union area, discs)`` of the fewest strips (:func:`_strips`, 1 to ``MAX_STRIPS``)
    whose union is within ``budget``; else ``(None, bounds)`` with each k's lower bound of
    its union (``bounds[k - 1]``: ``(bound, discs or None, exact)``, ``exact`` when the bound
    is the union itself) for :func:`_least_strips`.

    Two lower bounds spare the exact unions (and the circles) of counts that cannot fit: each
    of the k disjoint strips is w = width / k wide and its disc, holding the section's part
    across it, holds a disc of diameter w inside the strip, so the union is at least
    k pi w^2 / 4 (no circle needed); and :func:`_strips`' own bound from the discs."""
    width = float(Q[:, 0].max() - Q[:, 0].min())
    bounds = []
    for k in range(1, MAX_STRIPS + 1):
        least = math.pi * width * width / (4 * k)
        if least > budget * _SLACK:
            bounds.append((least, None, False))
            continue
        discs, bound = _strips(Q, k)
        bound = max(bound, least)
        if bound > budget * _SLACK:
            bounds.append((bound, discs, False))
            continue
        union = _union(discs, budget)
        if union <= budget:
            return union, discs
        bounds.append((union, discs, True))  # exact: _union sums only below the budget
    return None, bounds


def _least_strips(Q: np.ndarray, bounds: list) -> tuple[float, list]:
    """The strips with the least union of all counts (the fewest of equal ones), from
    :func:`_fewest_strips`' bounds: counts in order of their bound, exact unions until the
    next bound is beyond the least union found."""
    best = None
    for bound, k in sorted((b, k) for k, (b, _, _) in enumerate(bounds, start=1)):
        if best is not None and bound > best[0] * _SLACK:
            break
        _, discs, exact = bounds[k - 1]
        if discs is None:
            discs = _strips(Q, k)[0]
        union = bound if exact else disc_union_area([c for c, _ in discs], [r for _, r in discs])
        if best is None or (union, k) < (best[0], best[2]):
            best = (union, discs, k)
    return best[0], best[1]


def cover_profile(profile: np.ndarray, radius: float | None = None, target: float = PROFILE_TARGET,
                  cache: dict | None = None) -> list[tuple[np.ndarray, float]] | None:
    """Discs ``(centre (2,), r)`` covering the profile ``profile: (k, 2)`` of a right prism
    (its 2D convex hull), the fewest within ``target`` x its area; extruded along the prism
    they cover it with the same volume ratio, whatever its depth.  None when no tiling
    within ``MAX_CYLINDERS`` is found.  The tiling is laid in the profile's principal frame
    (centred on its box there), so any frame of one profile gives the same discs."""
    from .hull import _hull_2d_ccw, circumscribed_polygon

    P = np.asarray(profile, dtype=float)
    if radius is not None:
        P = circumscribed_polygon(P.mean(axis=0), radius)
    P = _hull_2d_ccw(P)
    x, y = P[:, 0], P[:, 1]
    area = 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))
    if area <= 0:
        return None
    mean = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - mean)
    if np.linalg.det(vt) < 0:
        vt[1] = -vt[1]
    Q = (P - mean) @ vt.T  # principal frame, still CCW
    key = None
    if cache is not None:
        # one section at any place and length: its corners in the principal frame
        q = np.round(Q, 9) + 0.0
        start = int(np.lexsort((q[:, 1], q[:, 0]))[0])
        key = ("section", target, np.roll(q, -start, axis=0).tobytes())
        hit = cache.get(key, False)
        if hit is not False:
            return None if hit is None else [(mean + c @ vt, r) for c, r in hit]
    size = float(np.ptp(Q, axis=0).max())
    budget = target * area
    # first k discs along the section's long axis (a mullion: 3 for 3:1), the fewest
    # whose union is within the target; then hexagonal tilings, for sections strips fit badly
    best = _fewest_strips(Q, budget)
    if best[0] is None:
        def attempt(k: float):
            discs = _discs_over(Q, size / (math.sqrt(3) * k), MAX_CYLINDERS)
            return None if discs is None else (_union(discs, budget), discs)

        tiled = _search(attempt, budget)
        if tiled is not None and tiled[0] <= budget:
            best = tiled
        else:  # nothing fits: the least union of all
            best = _least_strips(Q, best[1])
            if tiled is not None and tiled[0] < best[0]:
                best = tiled
    if key is not None:
        cache[key] = None if best is None else best[1]
    if best is None:
        return None
    return [(mean + c @ vt, r) for c, r in best[1]]


def _volume(cyls: list[Cylinder]) -> float:
    """The cylinders' union volume as :func:`union_volume` measures it: exact for parallel
    cylinders of one extent (a shadow's discs: summing them counted their overlaps, 4x a
    triangular bar's union), else their summed volumes."""
    if len(cyls) == 1:
        return cyls[0].volume
    return union_volume([c.p0 for c in cyls], [c.p1 for c in cyls], [c.radius for c in cyls])


def cover_convex(points: np.ndarray, target: float = COMPONENT_TARGET, cache: dict | None = None) -> list[Cylinder]:
    """Cylinders covering the convex hull of ``points: (n, 3)``: the fewest within
    ``target`` x the hull's volume, or else the smallest total volume found."""
    try:
        hull = convex_hull(points)
    except ValueError:
        return [enveloping_cylinder(points)]
    hv = hull.volume
    single = enveloping_cylinder(hull.vertices, refine=False)
    if single.volume <= target * hv:
        return [single]
    rel = hull.vertices - hull.vertices.mean(axis=0)
    _, _, vt = np.linalg.svd(rel, full_matrices=False)
    # first the cheap cover: discs over the hull's shadow along an axis, each spanning the
    # hull's whole extent along it (tight for a near-prism such as a notched beam)
    fit = None  # (count, volume, cylinders)
    for axis in (vt[2], vt[0]):
        cyls = shadow_cover(hull.vertices, axis, target, cache)
        if cyls is None:
            continue
        v = _volume(cyls)
        if v <= target * hv and (fit is None or (len(cyls), v) < fit[:2]):
            fit = (len(cyls), v, cyls)
    if fit is not None:
        return fit[2]
    # else a hexagonal tiling across the flattest direction (a slab's normal)
    axis = vt[2]
    size = float(np.ptp(rel @ plane_basis(axis).T, axis=0).max())
    pw = _Piecewise(hull, axis)

    def attempt(k: float):
        cyls = hex_cover(pw, axis, size / (math.sqrt(3) * k), MESH_LIMIT)
        return None if cyls is None else (_volume(cyls), cyls)

    got = _search(attempt, target * hv, refine=False)
    # within the target, or at least smaller than the one cylinder (which is not)
    return got[1] if got is not None and got[0] < single.volume else [single]


def shadow_cover(points: np.ndarray, axis: np.ndarray, target: float, cache: dict | None = None) -> list[Cylinder] | None:
    """Cylinders along ``axis`` over :func:`cover_profile`'s discs of the points' shadow on
    the plane across it, from the lowest to the highest point along it."""
    axis = axis / np.linalg.norm(axis)
    basis = plane_basis(axis)
    o = points.mean(axis=0)
    rel = points - o
    t = rel @ axis
    discs = cover_profile(rel @ basis.T, target=target, cache=cache)
    if discs is None:
        return None
    lo, hi = float(t.min()), float(t.max())
    out = []
    for q, r in discs:
        base = o + q @ basis
        out.append(Cylinder(base + lo * axis, base + hi * axis, float(r)))
    return out


#: slab counts tried across a component whose hull fits its cover badly (a bent pipe, a
#: cast-in bracket: the covers of its hull cannot go below the hull's volume)
SLAB_COUNTS = (2, 3, 4, 5, 6, 8, 10, 12, 16)
#: a component's hull cover of more cylinders than this is also tried in slabs (fewer may do)
SLAB_ABOVE = 4
#: slab counts stop after two that bring the least volume down by less than 5 %
SLAB_GAIN = 0.95


def slab_pieces(vertices: np.ndarray, faces: np.ndarray, axis: np.ndarray, k: int,
                edges: np.ndarray | None = None) -> list[np.ndarray]:
    """Points ``(p, 3)`` whose convex hull holds each of ``k`` equal slabs' part of the closed
    mesh (slabs across ``axis``, from its lowest to its highest vertex), in order: the
    vertices in the slab and the points where the mesh's edges cross the slab's planes.  A
    plane meets the solid in a region bounded by where it cuts the faces, segments between
    edge crossings, so the part's corners are among these points.  ``edges``: the mesh's
    (:func:`mesh_edges`), when the caller slices it more than once."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    t = vertices @ axis
    lo, hi = float(t.min()), float(t.max())
    cuts = lo + (hi - lo) * np.arange(1, k) / k
    E = mesh_edges(faces) if edges is None else edges
    ta, tb = t[E[:, 0]], t[E[:, 1]]
    tmin, tmax = np.minimum(ta, tb), np.maximum(ta, tb)
    slab = np.searchsorted(cuts, t, side="right")
    parts: list[list[np.ndarray]] = [[vertices[slab == i]] for i in range(k)]
    tol = 1e-12 * max(1.0, abs(lo), abs(hi))
    for j, c in enumerate(cuts):
        cross = (tmin < c) & (tmax > c)
        if cross.any():
            a, b = ta[cross], tb[cross]
            p0, p1 = vertices[E[cross, 0]], vertices[E[cross, 1]]
            pts = p0 + ((c - a) / (b - a))[:, None] * (p1 - p0)
            parts[j].append(pts)
            parts[j + 1].append(pts)
        on = np.abs(t - c) <= tol  # a vertex on the plane is a corner of both
        if on.any():
            parts[j].append(vertices[on])
            parts[j + 1].append(vertices[on])
    out = [np.concatenate(p) for p in parts]
    return [p for p in out if p.shape[0]]


def mesh_edges(faces: np.ndarray) -> np.ndarray:
    """``(e, 2)``: each edge of the triangles ``faces: (m, 3)`` once."""
    F = np.asarray(faces, dtype=np.int64)
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    n = int(E.max()) + 1 if E.size else 1
    key = np.unique(E[:, 0] * n + E[:, 1])  # one integer an edge: a faster unique than rows
    return np.stack([key // n, key % n], axis=1)


def cover_slabs(vertices: np.ndarray, faces: np.ndarray, budget: float, limit: int = MAX_CYLINDERS
                ) -> list[Cylinder] | None:
    """One cylinder per slab's part of the closed mesh (:func:`slab_pieces`; each part's
    smallest along its principal axes): the fewest slabs across one of the mesh's principal axes
    (the least volume of one count) whose total is within ``budget``, at most ``limit``
    cylinders; else the least total volume tried; None when no count is tried."""
    rel = vertices - vertices.mean(axis=0)
    _, _, vt = np.linalg.svd(rel, full_matrices=False)
    edges = mesh_edges(faces)
    least = None
    idle = 0
    for k in SLAB_COUNTS:
        if k > limit:
            break
        fits = None
        before = math.inf if least is None else least[0]
        for axis in vt:
            cyls = [_piece_cylinder(p) for p in slab_pieces(vertices, faces, axis, k, edges)]
            v = _volume(cyls)
            if least is None or v < least[0]:
                least = (v, cyls)
            if v <= budget and (fits is None or v < fits[0]):
                fits = (v, cyls)
        if fits is not None:
            return fits[1]
        # more slabs stopped paying (a plate: every slab's part is as wide as the plate)
        idle = idle + 1 if least[0] > SLAB_GAIN * before else 0
        if idle >= 2:
            break
    return None if least is None else least[1]


def _piece_cylinder(points: np.ndarray) -> Cylinder:
    """The smallest of the cylinders along the principal axes of ``points`` (a slab's part:
    few points, many of them on its two planes; no hull taken, no refinement)."""
    from .cylinder import _candidate_axes, _smallest

    return _smallest(points, _candidate_axes(points, None), refine=False)


def decompose(vertices: np.ndarray, faces: np.ndarray, hull_volume: float | None = None,
              target: float = COMPONENT_TARGET, cache: dict | None = None) -> list[Cylinder]:
    """Cylinders whose union encloses the closed mesh ``vertices: (n, 3)``, ``faces:
    (m, 3)``: each connected component in its own smallest cylinder; while the total is
    above ``target`` x ``hull_volume`` (the whole mesh's hull), the components wasting most
    are covered by :func:`cover_convex` instead, or by :func:`cover_slabs` where that fits
    the component's hull volume with fewer cylinders, or with less volume when neither fits.
    ``cache``: :func:`cover_profile`'s, kept across calls (members of one section at many
    places share their shadows' discs)."""
    index = components(vertices, faces)
    comps = [vertices[c] for c in index]
    if hull_volume is None:
        hull_volume = convex_hull(vertices).volume
    parts: list[list[Cylinder]] = []
    waste: list[float] = []
    hulls: list[float] = []
    for pts in comps:
        single = enveloping_cylinder(pts, refine=False)
        parts.append([single])
        try:
            hulls.append(convex_hull(pts).volume)
        except ValueError:
            hulls.append(0.0)
        waste.append(single.volume - hulls[-1] if hulls[-1] else 0.0)
    volumes = [p[0].volume for p in parts]
    for i in sorted(range(len(comps)), key=lambda i: -waste[i]):
        if sum(volumes) <= target * hull_volume:
            break
        cover = cover_convex(comps[i], target, cache)
        volume = _volume(cover)
        budget = target * hulls[i]
        fits = volume <= budget
        if hulls[i] > 0 and (not fits or len(cover) > SLAB_ABOVE):
            remap = np.full(vertices.shape[0], -1, dtype=np.int64)
            remap[index[i]] = np.arange(index[i].size)
            own = remap[np.asarray(faces, dtype=np.int64)]
            own = own[(own >= 0).all(axis=1)]
            slabs = cover_slabs(comps[i], own, budget, len(cover) - 1 if fits else MAX_CYLINDERS)
            if slabs is not None:
                v = _volume(slabs)
                if v <= budget or (not fits and v < volume):
                    cover, volume = slabs, v
        parts[i], volumes[i] = cover, volume
    return [c for p in parts for c in p]


def contains_any(cylinders: list[Cylinder], points: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Boolean ``(n,)``: which points lie in at least one of ``cylinders``."""
    from .cylinder import contains

    pts = np.asarray(points, dtype=float)
    ok = np.zeros(pts.shape[0], dtype=bool)
    for c in cylinders:
        ok |= contains(c, pts, tol)
    return ok
