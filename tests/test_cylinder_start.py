"""The smallest-volume cylinder's hull-based start and compass search (kernels.cylinder._refine)
against the former Nelder-Mead refinement and analytic optima."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import bimclimb.kernels.cylinder as cy
from bimclimb.kernels.cylinder import contains, enveloping_cylinder


def _rotated(points: np.ndarray, seed: int) -> np.ndarray:
    R = Rotation.random(random_state=seed).as_matrix()
    return points @ R.T + np.array([3.0, -1.0, 2.0])


def _box(a: float, b: float, length: float) -> np.ndarray:
    return np.array([[x, y, z] for x in (-a / 2, a / 2) for y in (-b / 2, b / 2) for z in (0.0, length)])


@pytest.mark.parametrize("seed", range(4))
def test_box_gets_its_analytic_minimal_cylinder(seed):
    """A 0.2 x 0.3 x 2 m box (no candidate axes, so the search must find the long axis):
    radius the section's half-diagonal, length 2 m."""
    pts = _rotated(_box(0.2, 0.3, 2.0), seed)
    c = enveloping_cylinder(pts)
    best = np.pi * (0.1**2 + 0.15**2) * 2.0
    assert c.volume <= best * (1 + 1e-6)
    assert contains(c, pts, 1e-9).all()


@pytest.mark.parametrize("seed", range(4))
def test_cylinder_mesh_gets_itself(seed):
    """A tessellated round bar (radius 0.1 m, 1.5 m): its own cylinder, found from a start
    tilted off the axis."""
    a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    ring = np.c_[0.1 * np.cos(a), 0.1 * np.sin(a)]
    pts = _rotated(np.vstack([np.c_[ring, np.zeros(48)], np.c_[ring, np.full(48, 1.5)]]), seed)
    c = enveloping_cylinder(pts)
    assert c.volume <= np.pi * 0.1**2 * 1.5 * (1 + 1e-6)
    assert contains(c, pts, 1e-9).all()


def _counted(fn, pts, start):
    """``fn(pts, start)`` and the cylinders along an axis it evaluated (every evaluation,
    through cylinder_along or a search's own point set, is one ``_Along`` call)."""
    calls = [0]
    orig = cy._Along.__call__

    def counting(self, a):
        calls[0] += 1
        return orig(self, a)

    cy._Along.__call__ = counting
    try:
        return fn(pts, start), calls[0]
    finally:
        cy._Along.__call__ = orig


def _cut_member(rng: np.random.Generator) -> np.ndarray:
    """The hull vertices of a member as steel exporters cut them: a box or L section,
    tapered, its ends clipped by random oblique planes and a cope off one corner."""
    from scipy.spatial import HalfspaceIntersection

    a, b, length = rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4), rng.uniform(0.6, 6.0)
    taper = rng.uniform(0.7, 1.0)
    planes = [[1, 0, 0, -a / 2], [-1, 0, 0, -a / 2], [0, 1, 0, -b / 2], [0, -1, 0, -b / 2]]
    planes[0][0] += (1 - taper) * a / length  # the +x face leans in along the member
    for end in (0.0, length):  # oblique end clippings
        n = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), 1.0 if end else -1.0])
        n /= np.linalg.norm(n)
        planes.append([*n, -abs(n[2]) * (end if end else 0.0) * (1 if end else -1)])
    cope = np.array([1.0, 1.0, rng.uniform(0.5, 2.0)])
    cope /= np.linalg.norm(cope)
    planes.append([*cope, -(cope @ np.array([a / 2, b / 2, length]) - 0.3 * min(a, b))])
    H = np.array(planes, dtype=float)
    inside = np.array([0.0, 0.0, length / 2])
    return HalfspaceIntersection(H, inside).intersections


def test_no_worse_than_nelder_mead_with_fewer_evaluations():
    """Cut, tapered, coped members: the compass search from the hull's edges finds the
    volume Nelder-Mead (the former refinement) finds, within 0.1 % (mean 1e-4; measured on
    the Tekla mini project's 75 non-prismatic members: worst +3e-4, mean +6e-6), with fewer
    volume evaluations, and every vertex stays inside."""
    rng = np.random.default_rng(7)
    ratios, new_calls, old_calls = [], 0, 0
    for k in range(30):
        pts = _rotated(_cut_member(rng), k)
        start = min((cy.cylinder_along(pts, a) for a in cy._candidate_axes(pts, None)), key=lambda c: c.volume)
        new, n_new = _counted(cy._refine, pts, start)
        old, n_old = _counted(cy._refine_nelder_mead, pts, start)
        assert contains(new, pts, 1e-9).all()
        ratios.append(new.volume / old.volume)
        new_calls += n_new
        old_calls += n_old
    assert max(ratios) <= 1.001, max(ratios)
    assert np.mean(ratios) <= 1 + 1e-4, np.mean(ratios)
    assert new_calls < old_calls, (new_calls, old_calls)


@pytest.mark.parametrize("seed", range(3))
def test_searching_axes_keeps_each_circle_the_smallest(seed):
    """Along many near axes (a search's steps), the circle taken from the last one's
    support is the smallest circle of the projected points: against Welzl's circle of the
    same projection, computed afresh, and holding every point."""
    from bimclimb.kernels.cylinder import _Along, min_enclosing_circle
    from bimclimb.kernels.polygon import plane_basis

    rng = np.random.default_rng(seed)
    pts = _rotated(_cut_member(rng), seed)
    along = _Along(pts)
    axis0 = cy.enveloping_cylinder(pts, refine=False).axis
    basis = plane_basis(axis0)
    warm = 0
    for step in rng.normal(scale=0.02, size=(60, 2)):
        a = axis0 + step[0] * basis[0] + step[1] * basis[1]
        a /= np.linalg.norm(a)
        warm += len(along.support) >= 2
        c = along(a)
        b = plane_basis(a)
        _, r = min_enclosing_circle((pts - pts.mean(axis=0)) @ b.T)
        assert c.radius == pytest.approx(r, rel=1e-9, abs=1e-12)
        assert contains(c, pts, 1e-9).all()
    assert warm >= 30  # the support was there to try on most steps
