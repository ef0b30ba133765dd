"""Exact distance kernels against brute force (dense sampling, scipy ConvexHull / optimize),
and the robot's configuration check against hand-built obstacles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial import ConvexHull, cKDTree
from scipy.spatial.distance import cdist

from bimclimb.robot import load_robot
from bimclimb.robot.collision import (
    FrameShapes,
    Obstacles,
    capsule_capsule,
    capsule_hull,
    capsule_polygon,
    check_configuration,
    hull_slab_outline,
    point_triangle,
    segment_segment,
    segments_hull,
)
from bimclimb.robot.kinematics import link_frames

ROBOT = load_robot()


def _seg(a, b, n=1001):
    return a + np.linspace(0, 1, n)[:, None] * (b - a)


def test_segment_segment_against_dense_sampling():
    rng = np.random.default_rng(0)
    cases = [rng.normal(size=(4, 3)) for _ in range(200)]
    # degenerate: parallel, collinear overlapping, point segments, crossing
    cases += [np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]),
              np.array([[0, 0, 0], [2, 0, 0], [1, 0, 0], [3, 0, 0.0]]),
              np.array([[0, 0, 0], [0, 0, 0], [1, 1, 1], [1, 1, 1.0]]),
              np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0.0]]),
              np.array([[0, 0, 0], [1, 0, 0], [2, 0.5, 0], [3, 0.5, 0.0]])]
    expected = [None] * 200 + [1.0, 0.0, np.sqrt(3), 0.0, np.hypot(1.0, 0.5)]
    for c, e in zip(cases, expected):
        d = float(segment_segment(*c))
        brute = cKDTree(_seg(c[2], c[3])).query(_seg(c[0], c[1]))[0].min()
        assert d <= brute + 1e-12
        assert brute - d < 2e-3  # sampling resolution
        if e is not None:
            assert d == pytest.approx(e, abs=1e-12)


def test_point_triangle_against_optimiser():
    rng = np.random.default_rng(1)
    for _ in range(100):
        a, b, c, p = rng.normal(size=(4, 3))
        d = float(point_triangle(p, a, b, c))
        # minimise over barycentric (s, t) with s, t >= 0, s + t <= 1
        f = lambda x: np.linalg.norm(a + x[0] * (b - a) + x[1] * (c - a) - p)  # noqa: E731
        r = minimize(f, [1 / 3, 1 / 3], method="SLSQP", bounds=[(0, 1), (0, 1)],
                     constraints=[{"type": "ineq", "fun": lambda x: 1 - x[0] - x[1]}], options={"ftol": 1e-14})
        assert d <= r.fun + 1e-7 and r.fun - d < 1e-5


def _sample_polygon(P, n=120):
    # dense points on a convex polygon by fan triangles
    out = []
    g = np.linspace(0, 1, n)
    s, t = np.meshgrid(g, g)
    keep = s + t <= 1
    s, t = s[keep], t[keep]
    for i in range(1, len(P) - 1):
        out.append(P[0] + s[:, None] * (P[i] - P[0]) + t[:, None] * (P[i + 1] - P[0]))
    return np.vstack(out)


def test_capsule_polygon_against_dense_sampling():
    rng = np.random.default_rng(2)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 7))
    poly2 = np.stack([np.cos(ang), 0.6 * np.sin(ang)], 1)
    P = np.column_stack([poly2, np.zeros(7)]) @ np.array([[1, 0, 0], [0, 0.8, 0.6], [0, -0.6, 0.8]])
    pts = _sample_polygon(P, 100)
    for _ in range(25):
        a, b = rng.normal(scale=1.2, size=(2, 3))
        d = capsule_polygon(a, b, 0.05, P)
        brute = cdist(_seg(a, b, 401), pts).min() - 0.05
        assert d <= brute + 1e-9 and brute - d < 2e-2  # grid of ~0.02 m
    # a segment piercing the polygon
    n = np.cross(P[1] - P[0], P[2] - P[0])
    n /= np.linalg.norm(n)
    c = P.mean(0)
    assert capsule_polygon(c - n, c + n, 0.0, P) == 0.0


def test_capsule_hull_against_dense_sampling_and_inside():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(30, 3)) * [0.4, 0.2, 0.3]
    hull = ConvexHull(pts)
    V = pts
    F = []
    centre = pts[hull.vertices].mean(0)
    for simplex in hull.simplices:  # orient outward counter-clockwise
        a, b, c = V[simplex]
        F.append(simplex if np.dot(np.cross(b - a, c - a), a - centre) > 0 else simplex[[0, 2, 1]])
    F = np.array(F)
    surface = cKDTree(np.vstack([_sample_polygon(V[f], 80) for f in F]))
    for _ in range(30):
        a, b = rng.normal(scale=1.0, size=(2, 3))
        inside_pt = np.all(hull.equations[:, :3] @ _seg(a, b, 801).T + hull.equations[:, 3:] <= 0, axis=0).any()
        d = capsule_hull(a, b, 0.02, V, F)
        if inside_pt:
            assert d == pytest.approx(-0.02)
            continue
        brute = surface.query(_seg(a, b, 801))[0].min() - 0.02
        assert d <= brute + 1e-9 and brute - d < 1e-2
    # a segment wholly inside
    assert capsule_hull(centre, centre + 0.01, 0.0, V, F) == 0.0


def test_segments_hull_batch_matches_sampling_and_inside_test():
    # many segments against one hull at once (the planner's foothold and swing checks): each
    # distance agrees with dense sampling of the hull's surface, and segments with a sample
    # inside (scipy's half-space equations) give 0
    rng = np.random.default_rng(11)
    pts = rng.normal(size=(25, 3)) * [0.3, 0.1, 0.5]
    hull = ConvexHull(pts)
    centre = pts[hull.vertices].mean(0)
    F = np.array([s if np.dot(np.cross(pts[s[1]] - pts[s[0]], pts[s[2]] - pts[s[0]]), pts[s[0]] - centre) > 0
                  else s[[0, 2, 1]] for s in hull.simplices])
    surface = cKDTree(np.vstack([_sample_polygon(pts[f], 60) for f in F]))
    A = rng.normal(scale=0.8, size=(60, 3))
    B = A + rng.normal(scale=0.4, size=(60, 3))
    d = segments_hull(A, B, pts, F)
    assert d.shape == (60,)
    n_inside = 0
    for a, b, di in zip(A, B, d):
        S = _seg(a, b, 601)
        if np.all(hull.equations[:, :3] @ S.T + hull.equations[:, 3:] <= 0, axis=0).any():
            assert di == 0.0
            n_inside += 1
            continue
        brute = surface.query(S)[0].min()
        assert di <= brute + 1e-9 and brute - di < 1e-2
    assert 0 < n_inside < 60   # both cases exercised


def test_capsule_capsule_is_axis_distance_minus_radii():
    d = capsule_capsule([0, 0, 0], [1, 0, 0], 0.1, [0.5, 0.5, 0], [0.5, 1.5, 0], 0.2)
    assert d == pytest.approx(0.2, abs=1e-12)


class _F:
    def __init__(self, i, p0, p1, r, hull=None):
        self.id, self.p0, self.p1, self.radius = i, p0, p1, r
        if hull is not None:
            self.hull = hull


class _W:
    def __init__(self, i, poly):
        self.id, self.polygon = i, poly


class _Map:
    def __init__(self, frames, walls):
        self.frames, self.walls = frames, walls


def test_configuration_check_sees_frames_walls_and_hulls():
    q = [0, np.pi / 2, 0, np.pi / 2, 0]        # stretched along x at the joint height
    F = link_frames(ROBOT, q)
    k = ROBOT.kinematics
    glass = [[-1, -1, 0], [2, -1, 0], [2, 1, 0], [-1, 1, 0]]
    free = Obstacles.from_map(_Map([], [_W(0, glass)]))
    assert check_configuration(ROBOT, F, free, clearance=0.01) is None
    # a bar across the trunk at x = 0.4, at the trunk's height
    bar = _F(5, [0.4, -1, k.d_a], [0.4, 1, k.d_a], 0.02)
    hit = check_configuration(ROBOT, F, Obstacles.from_map(_Map([bar], [_W(0, glass)])))
    assert hit is not None and hit.what == "frame 5" and hit.link in ("link 2", "link 3")
    # the same bar but far above: clear
    bar_hi = _F(5, [0.4, -1, 1.0], [0.4, 1, 1.0], 0.02)
    assert check_configuration(ROBOT, F, Obstacles.from_map(_Map([bar_hi], [_W(0, glass)]))) is None
    # a glass pane the trunk passes through (vertical, at x = 0.6)
    pane = [[0.6, -1, 0], [0.6, 1, 0], [0.6, 1, 1], [0.6, -1, 1]]
    hit = check_configuration(ROBOT, F, Obstacles.from_map(_Map([], [_W(3, pane)])))
    assert hit is not None and hit.what == "wall 3"
    # a big cylinder whose tight hull (a small box far from the trunk) clears it
    box = np.array([[x, y, z] for x in (0.3, 0.5) for y in (0.3, 0.5) for z in (0.0, 0.1)])
    h = ConvexHull(box)

    class _H:
        vertices = box.tolist()
        faces = h.simplices.tolist()

    big = _F(6, [0.4, 0.4, 0.0], [0.4, 0.4, 0.1], 0.45, hull=_H())
    obst = Obstacles.from_map(_Map([big], [_W(0, glass)]))
    hit = check_configuration(ROBOT, F, obst, skip_modules_frames=("A", "B"))
    assert hit is None  # the cylinder alone would touch the trunk: 0.4 from the axis < 0.45 + 0.045


# --------------------------------------------------------------------------------------
# the suction module's body (a cylinder standing on its cup) against frames
# --------------------------------------------------------------------------------------
def _box_hull(half, centre=(0.0, 0.0, 0.0)):
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * half + centre
    h = ConvexHull(V)
    c = V.mean(0)
    F = np.array([s if np.dot(np.cross(V[s[1]] - V[s[0]], V[s[2]] - V[s[0]]), V[s[0]] - c) > 0 else s[[0, 2, 1]]
                  for s in h.simplices])
    return V, F


def _point_box(P, half, centre):
    # analytic distance from points to an axis-aligned box (0 inside)
    return np.linalg.norm(np.maximum(np.abs(P - centre) - half, 0.0), axis=1)


def _cylinder_points(C, z, radius, height, k=180, levels=17, rings=12):
    z = np.asarray(z, float) / np.linalg.norm(z)
    x = np.cross([0.3, 0.5, 0.7], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    out = []
    for r in np.linspace(0, radius, rings):
        for h in np.linspace(0, height, levels) if r == radius else (0.0, height):
            out.append(C + r * np.cos(a)[:, None] * x + r * np.sin(a)[:, None] * y + h * z)
    return np.vstack(out)


def test_module_body_against_a_box_hull_is_exact():
    # a 50 x 2000 x 150 mm mullion box; the module (r 0.11, h 0.08) beside, above and tilted
    half, centre = np.array([0.025, 1.0, 0.075]), np.array([0.0, 0.0, -0.005])
    V, F = _box_hull(half, centre)
    shapes = FrameShapes([7], [[0, -1, 0]], [[0, 1, 0]], [0.0791], {0: (V, F)})
    r, h = 0.11, 0.08
    # standing on the glass beside it: the exact gap is across the box's side face
    xs = np.array([0.14, 0.15, 0.2, 0.3])
    C = np.stack([xs, np.zeros(4), np.zeros(4)], 1)
    d = shapes.module_slack(C, [0, 0, 1.0], r, h, [0], below=1.0)[:, 0]
    assert np.allclose(d, xs - r - 0.025, atol=1e-6)
    # hovering over it: the gap is the height of its base above the box's top
    d = shapes.module_slack([[0.0, 0.2, 0.12]], [0, 0, 1.0], r, h, [0], below=1.0)[0, 0]
    assert d == pytest.approx(0.12 - 0.07, abs=1e-6)
    # tilted poses: against dense samples of the cylinder and the analytic point-box distance
    rng = np.random.default_rng(5)
    for _ in range(20):
        C = np.array([rng.uniform(0.1, 0.3), rng.uniform(-0.5, 0.5), rng.uniform(-0.05, 0.2)])
        z = rng.normal(size=3)
        z /= np.linalg.norm(z)
        d = shapes.module_slack(C[None], z, r, h, [0], below=1.0)[0, 0]
        brute = _point_box(_cylinder_points(C, z, r, h), half, centre).min()
        if brute > 0:
            assert -1e-6 <= brute - d < 2e-3, (d, brute)
        else:
            assert d <= 1e-6
    # the quick bound alone: far away, no exact call is needed and the bound is returned
    far = shapes.module_slack([[2.0, 0, 0]], [0, 0, 1.0], r, h, [0], below=0.01)[0, 0]
    assert far == pytest.approx(segment_segment([2.0, 0, 0], [2.0, 0, h], [0, -1, 0], [0, 1, 0]) - r - 0.0791)


def test_module_body_against_a_frame_without_hull_is_its_cylinder():
    # no hull: the frame is its enveloping cylinder (radius 0.05 about the y axis)
    shapes = FrameShapes([3], [[0, -1, 0]], [[0, 1, 0]], [0.05])
    for x in (0.17, 0.2, 0.35):
        d = shapes.module_slack([[x, 0, 0]], [0, 0, 1.0], 0.11, 0.08, [0], below=1.0)[0, 0]
        assert d == pytest.approx(x - 0.11 - 0.05, abs=1e-6)
    # above the bar: the base disc over the cylinder's top
    d = shapes.module_slack([[0, 0.3, 0.2]], [0, 0, 1.0], 0.11, 0.08, [0], below=1.0)[0, 0]
    assert d == pytest.approx(0.2 - 0.05, abs=1e-6)


def test_hull_slab_outline_matches_the_sampled_section():
    # a random convex hull cut by two parallel planes and projected: the outline contains the
    # projection of every sampled inside point of the slab and its area is theirs
    from shapely.geometry import MultiPoint, Polygon

    rng = np.random.default_rng(8)
    pts = rng.normal(size=(40, 3)) * [0.3, 0.2, 0.25]
    hull = ConvexHull(pts)
    n = np.array([0.2, -0.3, 0.93])
    n /= np.linalg.norm(n)
    u = np.cross(n, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    o = np.array([0.01, 0.02, -0.03])
    lo, hi = -0.05, 0.08
    outline = hull_slab_outline(pts, hull.simplices, o, n, u, v, lo, hi)
    X = rng.uniform(pts.min(0), pts.max(0), size=(400_000, 3))
    X = X[(X @ hull.equations[:, :3].T + hull.equations[:, 3] <= 0).all(1)]
    h = (X - o) @ n
    X = X[(h >= lo) & (h <= hi)]
    proj = np.stack([(X - o) @ u, (X - o) @ v], 1)
    poly = Polygon(outline)
    assert poly.is_valid and poly.buffer(1e-9).contains(MultiPoint(proj[:2000]))
    sampled = MultiPoint(proj).convex_hull
    assert 0.97 < sampled.area / poly.area <= 1.0 + 1e-9
    # a slab beside the hull: nothing
    far = (pts - o) @ n
    assert hull_slab_outline(pts, hull.simplices, o, n, u, v, far.max() + 0.1, far.max() + 0.2) is None
