"""Plain-float fast paths of small kernels give the answers of an independent library."""

from __future__ import annotations

import numpy as np
import pytest
import shapely.geometry

from bimclimb.kernels.polygon import point_in_ring_2d


@pytest.mark.parametrize("seed", range(3))
def test_point_in_small_rings_against_shapely(seed):
    rng = np.random.default_rng(seed)
    checked = 0
    for _ in range(400):
        k = int(rng.integers(3, 14))
        # a star-shaped (simple, often concave) ring around the origin
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        ring = np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(0.3, 1.0, (k, 1))
        poly = shapely.geometry.Polygon(ring)
        if not poly.is_valid:
            continue
        for _ in range(10):
            p = rng.uniform(-1.1, 1.1, 2)
            margin = float(rng.choice([0.0, 0.05, 0.2]))
            d = poly.exterior.distance(shapely.geometry.Point(p))
            if abs(d - margin) < 1e-9 or d < 1e-9:
                continue  # on a boundary: either answer
            truth = poly.contains(shapely.geometry.Point(p)) or d <= margin
            assert point_in_ring_2d(p, ring, margin) == truth
            checked += 1
    assert checked > 2000
