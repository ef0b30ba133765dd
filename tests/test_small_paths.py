"""The compiler's plain-float paths for small inputs give what the general ones give, bit for
bit (the map's bytes depend on it), and the shortcuts never answer what the exact test would
not (convexity proven without shapely, marker hosts skipped before the exact test)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from bimclimb.compiler.assemble import _canonical_polygon_rows, _polygon_rows, canonical_polygon
from bimclimb.compiler.extrusions import _convex_ring
from bimclimb.compiler.markers import _argmax, _far_from, _inside
from bimclimb.compiler.walls import FaceCandidate
from bimclimb.kernels.polygon import _drop_collinear_arrays, _drop_collinear_small
from bimclimb.kernels.tolerances import TOL


def _ring(rng: np.random.Generator, k: int) -> np.ndarray:
    a = np.sort(rng.uniform(0, 2 * np.pi, k))
    return np.c_[np.cos(a), np.sin(a)] * rng.uniform(0.01, 5) + rng.normal(size=2)


def test_short_rings_drop_the_vertices_numpy_drops():
    rng = np.random.default_rng(0)
    dropped = 0
    for t in range(3000):
        P = _ring(rng, int(rng.integers(4, 12)))
        if t % 2:
            P = np.round(P * 4) / 4  # on a grid: collinear and repeated vertices
        if t % 3 == 0:  # a midpoint
            i = int(rng.integers(0, len(P)))
            P = np.insert(P, i, (P[i] + P[i - 1]) / 2, axis=0)
        want = _drop_collinear_arrays(P.copy(), TOL.collinear)
        got = _drop_collinear_small(P.copy(), TOL.collinear)
        assert got.shape == want.shape and got.tobytes() == want.tobytes()
        dropped += want.shape[0] < P.shape[0]
    assert dropped > 500  # the test saw vertices dropped, not only clean rings


def test_convex_rings_are_what_shapely_calls_valid():
    rng = np.random.default_rng(1)
    convex = stars = 0
    for t in range(3000):
        if t % 3 == 0:  # pentagrams and heptagrams: every turn left, but they cross themselves
            n, step = int(rng.integers(5, 9)), int(rng.integers(2, 4))
            a = (np.arange(n) * step % n) * 2 * np.pi / n
            P = np.c_[np.cos(a), np.sin(a)]
        elif t % 3 == 1:
            P = _ring(rng, int(rng.integers(3, 10)))
        else:
            P = rng.normal(size=(int(rng.integers(3, 8)), 2))
        x, y = P[:, 0], P[:, 1]
        if (x * np.roll(y, -1) - np.roll(x, -1) * y).sum() < 0:
            P = P[::-1].copy()
        if _convex_ring(P):
            convex += 1
            assert shapely.Polygon(P).is_valid
        elif t % 3 == 0 and not shapely.Polygon(P).is_valid:
            stars += 1
    assert convex > 1000 and stars > 500


def test_canonical_polygon_rows_are_the_per_polygon_ones():
    rng = np.random.default_rng(2)
    polys = []
    for t in range(1000):
        p = rng.normal(size=(int(rng.integers(3, 9)), 3)) * rng.choice([1e-3, 1, 100])
        if t % 4 == 0:
            p[:, 2] = 1.0  # ties in z, then y
        if t % 8 == 0:
            p[:, 1] = p[0, 1]
        polys.append(p)
    want = _polygon_rows([canonical_polygon(p) for p in polys])
    got = _canonical_polygon_rows(polys)
    assert repr(got) == repr(want)


def test_argmax_is_numpys():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        v = rng.choice([0.0, 1.0, -1.0, 2.5, np.nan], size=4) if rng.random() < 0.5 else rng.normal(size=4)
        assert _argmax(v.tolist()) == int(np.argmax(v))


@pytest.mark.parametrize("seed", range(3))
def test_far_from_never_skips_a_host(seed):
    """A marker centre the exact test puts on a face is never skipped by the disc test."""
    rng = np.random.default_rng(seed)
    inside = 0
    for _ in range(400):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        R = q if np.linalg.det(q) > 0 else -q
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = R, rng.normal(size=3) * 10
        k = int(rng.integers(3, 8))
        a = np.sort(rng.uniform(0, 2 * np.pi, k))
        outer = np.c_[np.cos(a), np.sin(a), np.zeros(k)] * rng.uniform(0.2, 2)
        c_local = outer.mean(axis=0)
        radius = float(np.sqrt(((outer - c_local) ** 2).sum(axis=1).max()))
        face = FaceCandidate(normal=R[:, 2].copy(), offset=float(R[:, 2] @ M[:3, 3]), local_polygons=[(outer, [])],
                             area=1.0, centroid=R @ c_local + M[:3, 3], matrix=M, radius=radius)
        for _ in range(20):
            p_local = np.r_[rng.uniform(-2.5, 2.5, 2), rng.uniform(-0.01, 0.01)]
            p = R @ p_local + M[:3, 3]
            if _inside(face, p, TOL.marker_margin):
                inside += 1
                assert not _far_from(face, p, TOL.marker_margin)
    assert inside > 500


@pytest.mark.parametrize("seed", range(3))
def test_face_index_scan_finds_what_the_tree_finds(seed):
    """The numpy scan of a small model's faces and the cKDTree of a large one's return the
    same faces, in the same order: those within the largest face's reach (brute force)."""
    from types import SimpleNamespace

    from bimclimb.compiler.markers import _FaceIndex

    rng = np.random.default_rng(seed)
    panels = [SimpleNamespace(faces=[SimpleNamespace(centroid=rng.uniform(-8, 8, 3), radius=float(rng.uniform(0.2, 1.5)))
                                     for _ in range(int(rng.integers(1, 7)))]) for _ in range(300)]
    scan = _FaceIndex(panels)
    saved = _FaceIndex.SCAN
    _FaceIndex.SCAN = 0
    try:
        tree = _FaceIndex(panels)
    finally:
        _FaceIndex.SCAN = saved
    assert scan.tree is None and tree.tree is not None
    C = np.array([f.centroid for p in panels for f in p.faces])
    found = 0
    for _ in range(200):
        q = rng.uniform(-8, 8, 3)
        a, b = scan.near(q), tree.near(q)
        assert [(pi, fi) for pi, fi, _ in a] == [(pi, fi) for pi, fi, _ in b]
        truth = np.flatnonzero(np.linalg.norm(C - q, axis=1) <= scan.radius)
        assert len(a) == truth.size
        found += len(a)
    assert found > 100


def test_cold_compile_of_a_small_model_with_markers_leaves_scipy_spatial_unloaded(tmp_path):
    """A cold ``bimclimb compile`` of a model of prisms, glass and markers needs no qhull
    and no k-d tree: scipy.spatial's import alone is a quarter of its one-second budget."""
    import subprocess
    import sys
    from pathlib import Path

    sample = Path(__file__).resolve().parents[1] / "samples" / "table1_10.ifc"
    code = ("import sys; from bimclimb.cli import main\n"
            f"sys.argv = ['bimclimb', 'compile', {str(sample)!r}, '-o', {str(tmp_path / 'm.json')!r}, '-q']\n"
            "try:\n    main()\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
            "print(sorted(m for m in sys.modules if m.startswith('scipy.spatial')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
    assert (tmp_path / "m.json").stat().st_size > 1000
