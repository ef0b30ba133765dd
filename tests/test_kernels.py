"""Kernels on plain arrays: SE(3) fit, minimal circles and cylinders, planar faces, polygons."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from bimclimb.kernels.cylinder import (
    contains,
    cylinder_along,
    enveloping_cylinder,
    is_prism_along,
    min_enclosing_circle,
)
from bimclimb.kernels.polygon import (
    convex_parts,
    face_polygons,
    is_convex,
    planar_faces,
    plane_basis,
    polygon_area,
    polygon_normal,
)
from bimclimb.kernels.se3 import apply, fit_rigid, invert, rigid_error

seeds = st.integers(min_value=0, max_value=2**31 - 1)


def random_rigid(rng) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = rng.uniform(-200, 200, 3)
    return T


def box_mesh(dims, T=None):
    """Triangles of an axis-aligned box centred at the origin, outward winding."""
    import trimesh

    m = trimesh.creation.box(extents=dims)
    v = np.asarray(m.vertices, dtype=float)
    if T is not None:
        v = apply(T, v)
    return v, np.asarray(m.faces, dtype=np.int64)


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_fit_rigid_recovers_transform_of_marker_corners(seed):
    rng = np.random.default_rng(seed)
    T = random_rigid(rng)
    s = rng.uniform(0.01, 0.2)
    A = np.array([[-s / 2, s / 2, 0], [s / 2, s / 2, 0], [s / 2, -s / 2, 0], [-s / 2, -s / 2, 0]])
    W = apply(T, A)
    T_fit, rms = fit_rigid(A, W)
    assert rms < 1e-9
    assert rigid_error(T_fit) < 1e-12
    angle = Rotation.from_matrix(T_fit[:3, :3].T @ T[:3, :3]).magnitude()
    assert angle < 1e-9
    assert np.abs(T_fit[:3, 3] - T[:3, 3]).max() < 1e-9


def test_fit_rigid_never_returns_a_reflection():
    # a mirrored tetrahedron: the unguarded SVD solution (R = U V^T) has det R = -1
    A = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    W = A * np.array([-1, 1, 1])
    U, _, Vt = np.linalg.svd((W - W.mean(0)).T @ (A - A.mean(0)))
    assert np.linalg.det(U @ Vt) < 0  # the case the guard exists for
    T, rms = fit_rigid(A, W)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    assert rms > 0.1  # a mirror cannot be fitted by a rotation: the residual says so


def test_invert_and_rigid_error():
    rng = np.random.default_rng(3)
    T = random_rigid(rng)
    assert np.allclose(invert(T) @ T, np.eye(4), atol=1e-12)
    bad = T.copy()
    bad[:3, :3] *= 1.01
    assert rigid_error(bad) > 1e-3
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        rigid_error(np.eye(3))


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(min_value=1, max_value=60))
def test_min_enclosing_circle_is_minimal_and_encloses(seed, n):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n, 2)) * rng.uniform(0.01, 10)
    c, r = min_enclosing_circle(pts)
    assert (np.linalg.norm(pts - c, axis=1) <= r * (1 + 1e-12) + 1e-15).all()
    # minimal: some 2 or 3 points define it (brute force over pairs and triples for small n)
    if n <= 12:
        best = np.inf
        for i, j in itertools.combinations(range(n), 2):
            cc = 0.5 * (pts[i] + pts[j])
            rr = 0.5 * np.linalg.norm(pts[i] - pts[j])
            if (np.linalg.norm(pts - cc, axis=1) <= rr + 1e-12).all():
                best = min(best, rr)
        for i, j, k in itertools.combinations(range(n), 3):
            a, b, cpt = pts[i], pts[j], pts[k]
            d = 2 * (a[0] * (b[1] - cpt[1]) + b[0] * (cpt[1] - a[1]) + cpt[0] * (a[1] - b[1]))
            if abs(d) < 1e-14:
                continue
            ux = ((a @ a) * (b[1] - cpt[1]) + (b @ b) * (cpt[1] - a[1]) + (cpt @ cpt) * (a[1] - b[1])) / d
            uy = ((a @ a) * (cpt[0] - b[0]) + (b @ b) * (a[0] - cpt[0]) + (cpt @ cpt) * (b[0] - a[0])) / d
            cc = np.array([ux, uy])
            rr = np.linalg.norm(a - cc)
            if (np.linalg.norm(pts - cc, axis=1) <= rr + 1e-12).all():
                best = min(best, rr)
        if n == 1:
            best = 0.0
        assert r == pytest.approx(best, rel=1e-9, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(seeds)
def test_exact_cylinder_of_rotated_rectangular_member(seed):
    rng = np.random.default_rng(seed)
    w, d, L = rng.uniform(0.02, 0.3), rng.uniform(0.02, 0.3), rng.uniform(0.5, 8)
    T = random_rigid(rng)
    v, f = box_mesh([L, w, d], T)
    axes = np.array([fc.normal for fc in planar_faces(v, f)])
    cyl = enveloping_cylinder(v, axes)
    assert cyl.exact
    assert abs(cyl.radius - np.hypot(w, d) / 2) < 1e-9
    assert abs(cyl.length - L) < 1e-9
    ends = sorted([apply(T, np.array([[-L / 2, 0, 0]]))[0], apply(T, np.array([[L / 2, 0, 0]]))[0]], key=tuple)
    got = sorted([cyl.p0, cyl.p1], key=tuple)
    assert np.abs(np.array(got) - np.array(ends)).max() < 1e-9
    assert contains(cyl, v, 1e-9).all()


def test_exact_cylinder_of_polygonal_tube_and_l_section():
    # a 32-gon prism (a round column meshed): radius = circumradius of the polygon
    k, r, L = 32, 0.15, 3.0
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    ring = np.c_[r * np.cos(ang), r * np.sin(ang)]
    v = np.vstack([np.c_[ring, np.zeros(k)], np.c_[ring, np.full(k, L)]])
    assert is_prism_along(v, [0, 0, 1])
    cyl = enveloping_cylinder(v, np.array([[0, 0, 1.0]]))
    assert cyl.exact and abs(cyl.radius - r) < 1e-12 and abs(cyl.length - L) < 1e-12
    # an L-angle: the minimal circle is not centred on the profile's origin
    prof = np.array([[0, 0], [0.1, 0], [0.1, 0.01], [0.01, 0.01], [0.01, 0.1], [0, 0.1]])
    v = np.vstack([np.c_[prof, np.zeros(6)], np.c_[prof, np.full(6, 2.0)]])
    cyl = enveloping_cylinder(v, np.array([[0, 0, 1.0]]))
    c2, r2 = min_enclosing_circle(prof)
    assert cyl.exact and abs(cyl.radius - r2) < 1e-12
    assert r2 < np.hypot(0.1, 0.1)  # tighter than a circle about the profile origin


def test_envelope_of_irregular_shape_contains_every_vertex_and_is_tight():
    rng = np.random.default_rng(7)
    pts = rng.normal(size=(300, 3)) * np.array([2.0, 0.2, 0.1])
    pts = apply(random_rigid(rng), pts)
    cyl = enveloping_cylinder(pts)
    assert not cyl.exact
    assert contains(cyl, pts, 1e-9).all()
    # no worse than the principal-axis cylinder
    centred = pts - pts.mean(axis=0)
    axis = np.linalg.svd(centred)[2][0]
    assert cyl.volume <= cylinder_along(pts, axis).volume + 1e-12


def test_planar_faces_and_polygons_of_a_box():
    T = random_rigid(np.random.default_rng(11))
    v, f = box_mesh([1.2, 1.5, 0.01], T)
    faces = planar_faces(v, f)
    assert len(faces) == 6
    big = faces[:2]
    assert big[0].area == pytest.approx(1.8) and big[1].area == pytest.approx(1.8)
    assert big[0].normal @ big[1].normal == pytest.approx(-1.0)
    for face in big:
        polys = face_polygons(v, f, face)
        assert len(polys) == 1
        outer, holes = polys[0]
        assert outer.shape == (4, 3) and not holes
        assert np.allclose(polygon_normal(outer), face.normal, atol=1e-12)  # CCW about the normal
        # vertices are exactly mesh vertices
        assert all(np.min(np.linalg.norm(v - p, axis=1)) < 1e-12 for p in outer)


def test_concave_polygon_splits_into_convex_parts_covering_it():
    import shapely

    n = np.array([0.0, 0.0, 1.0])
    L = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], float)
    assert not is_convex(L, n)
    parts = convex_parts(L, [], n)
    assert 2 <= len(parts) <= 3  # Hertel-Mehlhorn: within 4x of the optimum (2)
    assert sum(polygon_area(p) for p in parts) == pytest.approx(polygon_area(L))
    for p in parts:
        assert is_convex(p, n)
        assert np.allclose(polygon_normal(p), n)
    union = shapely.union_all([shapely.Polygon(p[:, :2]) for p in parts])
    assert union.symmetric_difference(shapely.Polygon(L[:, :2])).area < 1e-12


def test_convex_parts_around_a_hole():
    n = np.array([0.0, 0.0, 1.0])
    outer = np.array([[0, 0, 0], [3, 0, 0], [3, 3, 0], [0, 3, 0]], float)
    hole = np.array([[1, 1, 0], [1, 2, 0], [2, 2, 0], [2, 1, 0]], float)  # clockwise
    parts = convex_parts(outer, [hole], n)
    assert sum(polygon_area(p) for p in parts) == pytest.approx(8.0)
    assert all(is_convex(p, n) for p in parts)


def test_plane_basis_is_right_handed():
    for n in ([0, 0, 1], [1, 0, 0], [0.3, -0.4, 0.5], [-1, 0, 0]):
        n = np.asarray(n, float) / np.linalg.norm(n)
        b = plane_basis(n)
        assert np.allclose(b @ b.T, np.eye(2), atol=1e-15)
        assert np.allclose(np.cross(b[0], b[1]), n, atol=1e-15)


def test_fit_rigid_batch_equals_single_fits():
    from bimclimb.kernels.se3 import fit_rigid_batch

    rng = np.random.default_rng(5)
    src = rng.normal(size=(6, 4, 3))
    tgt = np.array([apply(random_rigid(rng), s) + rng.normal(scale=1e-3, size=s.shape) for s in src])
    T, rms = fit_rigid_batch(src, tgt)
    for i in range(6):
        Ti, ri = fit_rigid(src[i], tgt[i])
        assert np.abs(T[i] - Ti).max() < 1e-12 and abs(rms[i] - ri) < 1e-12


@pytest.mark.parametrize("seed", range(40))
def test_convex_hull_2d_is_qhulls_hull_counter_clockwise_from_its_lowest_corner(seed):
    """GEOS's hull (shapely) against scipy's qhull: the same corners, counter-clockwise,
    starting at the lowest (then leftmost) one; profiles with collinear and repeated points."""
    from scipy.spatial import ConvexHull

    from bimclimb.kernels.polygon import convex_hull_2d

    rng = np.random.default_rng(seed)
    P = rng.normal(size=(int(rng.integers(3, 60)), 2)) * rng.uniform(1e-3, 1e3)
    if seed % 3 == 0:  # a rectangle with points on its sides and repeated corners
        P = np.array([[0, 0], [2, 0], [1, 0], [2, 1], [2, 0.5], [0, 1], [0, 0], [1, 1]], dtype=float) * (seed + 1)
    H = convex_hull_2d(P)
    Q = P[ConvexHull(P).vertices]
    assert sorted(map(tuple, H)) == sorted(map(tuple, Q))
    x, y = H[:, 0], H[:, 1]
    assert float(x @ np.roll(y, -1) - y @ np.roll(x, -1)) > 0
    assert tuple(H[0]) == min(map(tuple, H), key=lambda p: (p[1], p[0]))


def test_convex_hull_2d_of_points_spanning_no_area_is_a_value_error():
    from bimclimb.kernels.polygon import convex_hull_2d

    for P in (np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), np.zeros((4, 2)), np.array([[1.0, 2.0]]),
              np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [np.nan, 0.5]]),
              np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [np.inf, 0.5]])):
        with pytest.raises(ValueError):
            convex_hull_2d(P)
