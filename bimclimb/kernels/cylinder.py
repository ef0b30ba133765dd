"""Minimal enveloping cylinders {p0, p1, radius} (seed 000, eq. 6).

A cylinder is its axis segment ``p0, p1: (3,)`` and ``radius``; it contains a point when the
point's distance to the axis line is at most the radius and its projection on the axis lies
between p0 and p1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .polygon import convex_hull_2d, plane_basis
from .tolerances import TOL


@dataclass(frozen=True)
class Cylinder:
    p0: np.ndarray
    p1: np.ndarray
    radius: float
    #: True when the shape is a straight prism along the axis and the radius is exact.
    exact: bool = False

    @property
    def axis(self) -> np.ndarray:
        d = self.p1 - self.p0
        n = np.linalg.norm(d)
        return d / n if n > 0 else np.array([0.0, 0.0, 1.0])

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))

    @property
    def volume(self) -> float:
        return float(np.pi * self.radius**2 * self.length)


def min_enclosing_circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Smallest circle ``(centre: (2,), radius)`` containing ``points: (n, 2)``.

    Welzl's algorithm (iterative, move-to-front) on the convex hull's vertices, so it costs
    O(h) expected with h hull vertices; deterministic (fixed shuffle seed).  The inner loops
    run on Python floats: for the few dozen hull points of a section that is several times
    faster than numpy calls.
    """
    pts = _hull_2d(np.asarray(points, dtype=float))
    if pts.shape[0] == 0:
        raise ValueError("no points")
    cx, cy, r = min_circle_floats(pts.tolist())
    return np.array([cx, cy]), r


def min_circle_floats(points: list) -> tuple[float, float, float]:
    """:func:`min_enclosing_circle` of a list of ``(x, y)`` floats (no hull taken), as
    ``(cx, cy, r)``: for the few corners of a clipped polygon, without numpy."""
    n = len(points)
    P = [points[i] for i in _scrambled(n).tolist()]
    hypot = math.hypot
    cx, cy = P[0]
    r = 0.0
    eps = 1e-12
    for i in range(1, n):
        xi, yi = P[i]
        if hypot(xi - cx, yi - cy) <= r + eps * (1 + r):
            continue
        cx, cy, r = xi, yi, 0.0
        for j in range(i):
            xj, yj = P[j]
            if hypot(xj - cx, yj - cy) <= r + eps * (1 + r):
                continue
            cx, cy = 0.5 * (xi + xj), 0.5 * (yi + yj)
            r = 0.5 * hypot(xi - xj, yi - yj)
            for k in range(j):
                xk, yk = P[k]
                if hypot(xk - cx, yk - cy) <= r + eps * (1 + r):
                    continue
                cx, cy, r = _circumcircle(P[i], P[j], P[k])
    # final radius from the data, so every point is inside to rounding
    r = math.sqrt(max((x - cx) ** 2 + (y - cy) ** 2 for x, y in points))
    return cx, cy, r


_ORDERS: dict[int, np.ndarray] = {}


def _scrambled(n: int) -> np.ndarray:
    """A fixed scrambled order of ``range(n)`` (multiplicative hashing), cached per ``n``:
    Welzl's expected O(n) needs a shuffled input; a seeded RNG costs more than the whole
    circle for small n."""
    order = _ORDERS.get(n)
    if order is None:
        order = np.argsort((np.arange(n, dtype=np.uint64) * np.uint64(2654435761)) % np.uint64(4294967291), kind="stable")
        order.setflags(write=False)
        if len(_ORDERS) < 4096:
            _ORDERS[n] = order
    return order


def _hull_2d(pts: np.ndarray) -> np.ndarray:
    if pts.shape[0] <= 24:  # Welzl on a few points beats building a hull
        return pts
    try:
        return convex_hull_2d(pts)
    except ValueError:
        return pts  # collinear or degenerate: Welzl copes with all points


def _diametral(p, q) -> tuple[float, float, float]:
    """The circle on the segment p-q as its diameter, ``(cx, cy, r)``."""
    return 0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * math.hypot(p[0] - q[0], p[1] - q[1])


def _circumcircle(a, b, c) -> tuple[float, float, float]:
    ax, ay = a
    bx, by = b
    cx, cy = c
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-300:
        # collinear: the circle on the two farthest points
        pairs = [(a, b), (a, c), (b, c)]
        p, q = max(pairs, key=lambda pq: math.hypot(pq[0][0] - pq[1][0], pq[0][1] - pq[1][1]))
        return _diametral(p, q)
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    return ux, uy, math.hypot(ax - ux, ay - uy)


def cylinder_along(points: np.ndarray, axis: np.ndarray) -> Cylinder:
    """The smallest cylinder with direction ``axis: (3,)`` containing ``points: (n, 3)``:
    the minimal enclosing circle of the points projected on the plane normal to the axis,
    ends at the extreme projections on the axis."""
    return _Along(points)(axis)


class _Along:
    """:func:`cylinder_along` for one point set and many axes (a search), the points
    centred once.  Near axes project the points alike, so the circle's support (the two or
    three points on it) usually stays: the circle of the last support is taken when it is
    that support's own smallest circle and holds every point (then it is the smallest
    circle of all: any circle holding all the points holds the support), else Welzl's."""

    def __init__(self, points: np.ndarray):
        pts = np.asarray(points, dtype=float)
        self.origin = pts.mean(axis=0)
        self.rel = pts - self.origin
        self.support: list[int] = []

    def __call__(self, axis: np.ndarray) -> Cylinder:
        axis = np.asarray(axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        basis = plane_basis(axis)
        uv = self.rel @ basis.T
        t = self.rel @ axis
        got = self._warm(uv)
        if got is None:
            centre2, r = min_enclosing_circle(uv)
            d = np.hypot(uv[:, 0] - centre2[0], uv[:, 1] - centre2[1])
            self.support = np.flatnonzero(d >= r * (1 - 1e-9)).tolist()[:3]
        else:
            centre2, r = got
        base = self.origin + centre2 @ basis
        return Cylinder(base + t.min() * axis, base + t.max() * axis, r)

    def _warm(self, uv: np.ndarray) -> tuple[np.ndarray, float] | None:
        S = self.support
        if len(S) < 2:
            return None
        P = [tuple(uv[i].tolist()) for i in S]
        if len(P) == 3:
            # the side opposite an obtuse (or right) corner: that diameter is the circle
            for (p, q), (ox, oy) in (((P[0], P[1]), P[2]), ((P[1], P[2]), P[0]), ((P[0], P[2]), P[1])):
                if (p[0] - ox) * (q[0] - ox) + (p[1] - oy) * (q[1] - oy) <= 0:
                    x, y, r = _diametral(p, q)
                    break
            else:
                x, y, r = _circumcircle(P[0], P[1], P[2])
        else:
            x, y, r = _diametral(P[0], P[1])
        d = np.hypot(uv[:, 0] - x, uv[:, 1] - y)
        far = float(d.max())
        if far > r + 1e-12 * (1 + r):
            return None
        return np.array([x, y]), far


def is_prism_along(points: np.ndarray, axis: np.ndarray, tol: float = TOL.prism) -> bool:
    """True when ``points: (n, 3)`` are the vertices of a right prism along ``axis``: every
    point lies on one of the two end planes, and the two ends project onto the same set."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    pts = np.asarray(points, dtype=float)
    rel = pts - pts.mean(axis=0)
    t = rel @ axis
    length = t.max() - t.min()
    scale = max(float(np.abs(rel).max()), 1.0)
    tol = tol * scale
    if length <= tol:
        return False
    low = np.abs(t - t.min()) <= tol
    high = np.abs(t - t.max()) <= tol
    if not (low | high).all() or not low.any() or not high.any():
        return False
    basis = plane_basis(axis)
    a = _unique_rows(rel[low] @ basis.T, tol)
    b = _unique_rows(rel[high] @ basis.T, tol)
    if a.shape != b.shape:
        return False
    # every end-point of one cap has a partner on the other
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return bool((d.min(axis=1) <= 10 * tol).all() and (d.min(axis=0) <= 10 * tol).all())


def _unique_rows(p: np.ndarray, tol: float) -> np.ndarray:
    q = np.round(p / max(tol * 10, 1e-300))
    _, idx = np.unique(q, axis=0, return_index=True)
    return p[np.sort(idx)]


def _hull_points(points: np.ndarray) -> np.ndarray:
    pts = np.unique(np.asarray(points, dtype=float), axis=0)
    if pts.shape[0] <= 4:
        return pts
    from scipy.spatial import ConvexHull, QhullError  # deferred: a second of imports
    try:
        return pts[ConvexHull(pts).vertices]
    except (QhullError, ValueError):
        return pts


def enveloping_cylinder(
    points: np.ndarray, candidate_axes: np.ndarray | None = None, refine: bool = True
) -> Cylinder:
    """A tight cylinder containing every point of ``points: (n, 3)`` (Algorithm 1's
    CYLINDRICALENVELOPE).

    A straight right prism (an extruded member) gets its exact minimal cylinder: the axis
    along the extrusion — of the directions in ``candidate_axes: (k, 3)`` (e.g. its planar
    faces' normals) along which the points form a prism, the longest — and the section's
    minimal enclosing circle (``exact=True``).  Any other shape gets the smallest-volume
    cylinder over the candidate axes, the principal axes of its points and, with ``refine``,
    the longest edges of its hull, then a local search about the best (:func:`_refine`).
    """
    pts = _hull_points(points)
    if pts.shape[0] == 0:
        raise ValueError("no points")
    if pts.shape[0] == 1:
        return Cylinder(pts[0].copy(), pts[0].copy(), 0.0, True)
    cands = _candidate_axes(pts, candidate_axes)
    given = _candidate_axes(pts, candidate_axes, principal=False) if candidate_axes is not None else []
    # the member axis: of the directions along which the shape is a prism, the longest
    centred = pts - pts.mean(axis=0)
    by_length = sorted(given, key=lambda a: -float(np.ptp(centred @ a)))
    for a in by_length:
        if is_prism_along(pts, a):
            c = cylinder_along(pts, a)
            return prism_or_smaller(pts, Cylinder(c.p0, c.p1, c.radius, True), refine)
    return _smallest(pts, cands, refine)


def prism_or_smaller(points: np.ndarray, exact: Cylinder, refine: bool = True) -> Cylinder:
    """A prism's cylinder: ``exact`` (along the prism), or, when that is a disc wider than
    long (a plate; a member drawn as its side outline pushed through its thickness), the
    smallest cylinder over the principal axes of ``points`` (refined), when it is smaller.
    Both compiler paths (a profile's prism, the kernel's mesh) come here with the same hull
    vertices, so they choose alike."""
    if 2 * exact.radius <= exact.length:
        return exact
    # the search runs in the points' own principal frame (signs and row order fixed by the
    # points), so a prism read in its solid's frame and its mesh in the element's frame
    # take the same steps to the same cylinder
    pts = _hull_points(points)
    o = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - o, full_matrices=False)
    Q = (pts - o) @ vt.T
    far = np.abs(Q).argmax(axis=0)
    flip = np.where(Q[far, np.arange(3)] < 0, -1.0, 1.0)
    vt, Q = vt * flip[:, None], Q * flip
    r = np.round(Q, 9)
    Q = Q[np.lexsort((r[:, 2], r[:, 1], r[:, 0]))]
    c = _smallest(Q, list(np.eye(3)), refine)
    other = Cylinder(o + c.p0 @ vt, o + c.p1 @ vt, c.radius)
    # smaller by more than rounding: a searched cylinder that merely ties with the exact one
    # (a round disc, whatever the search's order of points) leaves the prism exact
    return other if other.volume < exact.volume * (1 - 1e-9) else exact


def _smallest(pts: np.ndarray, cands: list[np.ndarray], refine: bool) -> Cylinder:
    """The smallest-volume cylinder along ``cands`` (then refined) holding ``pts``."""
    along = _Along(pts)
    best = min((along(a) for a in cands), key=lambda c: (c.volume, -c.length))
    if refine:
        best = _refine(pts, best, along)
    return best


def _candidate_axes(pts: np.ndarray, extra: np.ndarray | None, principal: bool = True) -> list[np.ndarray]:
    """Unit directions, one per line (a and -a count once): the principal axes of ``pts``
    (with ``principal``) then ``extra``."""
    cands: list[np.ndarray] = []
    if principal:
        rel = pts - pts.mean(axis=0)
        _, _, vt = np.linalg.svd(rel, full_matrices=False)
        cands = [v for v in vt]
    if extra is not None:
        cands.extend(np.asarray(extra, dtype=float))
    out: list[np.ndarray] = []
    for c in cands:
        n = np.linalg.norm(c)
        if n < 1e-12:
            continue
        c = c / n
        if all(abs(c @ o) < 1 - 1e-9 for o in out):
            out.append(c)
    return out


def _refine(pts: np.ndarray, start: Cylinder, along: "_Along | None" = None) -> Cylinder:
    """The smallest-volume cylinder found near the best of ``start`` and the cylinders along
    the longest edges of the hull of ``pts`` (a long member's axis runs along its edges):
    a compass search over the axis direction (two angles about that axis), axis steps then
    diagonal ones, the last good step first, the step halved when none improves.

    On the non-exact members of the Tekla mini project it finds the volume scipy's
    Nelder-Mead from ``start`` finds (mean +6e-6, worst +3e-4) with about 60% of its volume
    evaluations.  Keeps the start when nothing better is found."""
    along = along or _Along(pts)
    best = start
    for a in _edge_axes(pts):
        c = along(a)
        if c.volume < best.volume:
            best = c
    return compass_search(pts, best, along=along)


def _edge_axes(pts: np.ndarray, k: int = 16) -> list[np.ndarray]:
    """Unit directions of the ``k`` longest edges of the convex hull of ``pts: (n, 3)``."""
    from scipy.spatial import ConvexHull, QhullError  # deferred: a second of imports

    try:
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        return []
    s = hull.simplices
    e = np.unique(np.sort(np.concatenate([s[:, [0, 1]], s[:, [1, 2]], s[:, [2, 0]]]), axis=1), axis=0)
    vec = pts[e[:, 1]] - pts[e[:, 0]]
    length = np.linalg.norm(vec, axis=1)
    order = np.argsort(-length, kind="stable")[:k]
    return [vec[i] / length[i] for i in order if length[i] > 0]


_STEPS = tuple(np.array(s, dtype=float) for s in ((1, 0), (-1, 0), (0, 1), (0, -1)))
_DIAGONALS = tuple(np.array(s, dtype=float) * math.sqrt(0.5) for s in ((1, 1), (-1, -1), (1, -1), (-1, 1)))


def compass_search(pts: np.ndarray, start: Cylinder, step: float = 0.05, min_step: float = 1e-4,
                   budget: int = 100, along: "_Along | None" = None) -> Cylinder:
    """Local search from ``start`` over axis directions ``start.axis + x0 b0 + x1 b1``
    (``b`` a basis of the plane normal to it) for the smallest-volume cylinder containing
    ``pts``, at most ``budget`` volume evaluations; ``start`` when nothing is better."""
    along = along or _Along(pts)
    axis0 = start.axis
    basis = plane_basis(axis0)
    x = np.zeros(2)
    best = start
    h = step
    n = 0
    last = None
    while h >= min_step and n < budget:
        moved = False
        for s in ((last,) if last is not None else ()) + _STEPS + _DIAGONALS:
            y = x + h * s
            d = axis0 + y[0] * basis[0] + y[1] * basis[1]
            c = along(d / np.linalg.norm(d))
            n += 1
            if c.volume < best.volume * (1 - 1e-12):
                best, x, last, moved = c, y, s, True
                break
            if n >= budget:
                break
        if not moved:
            h *= 0.5
            last = None
    return best


def _refine_nelder_mead(pts: np.ndarray, start: Cylinder) -> Cylinder:
    """The former refinement (scipy's Nelder-Mead over the axis direction from ``start``),
    kept as the reference :func:`_refine` is tested against."""
    from scipy.optimize import minimize

    axis0 = start.axis
    basis = plane_basis(axis0)

    def direction(x: np.ndarray) -> np.ndarray:
        d = axis0 + x[0] * basis[0] + x[1] * basis[1]
        n = np.linalg.norm(d)
        return d / n if n > 0 else np.array([0.0, 0.0, 1.0])

    def cost(x: np.ndarray) -> float:
        return cylinder_along(pts, direction(x)).volume

    res = minimize(cost, np.zeros(2), method="Nelder-Mead",
                   options={"xatol": 1e-7, "fatol": 1e-12, "maxiter": 80, "initial_simplex": np.array([[0, 0], [0.05, 0], [0, 0.05]])})
    cyl = cylinder_along(pts, direction(res.x))
    return cyl if cyl.volume < start.volume else start


def contains(cyl: Cylinder, points: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Boolean ``(n,)``: which of ``points: (n, 3)`` lie inside ``cyl`` (with ``tol`` metres)."""
    pts = np.asarray(points, dtype=float)
    d = cyl.p1 - cyl.p0
    L = np.linalg.norm(d)
    if L == 0:
        return np.linalg.norm(pts - cyl.p0, axis=1) <= cyl.radius + tol
    a = d / L
    rel = pts - cyl.p0
    t = rel @ a
    radial = np.linalg.norm(rel - t[:, None] * a, axis=1)
    return (radial <= cyl.radius + tol) & (t >= -tol) & (t <= L + tol)
