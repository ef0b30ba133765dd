"""Sub-pixel corners of ArUco markers from the four edges of the black square.

OpenCV's detector gives corners from a polygon fitted to a thresholded contour, half a pixel to
a few pixels off.  Its refinements trade speed for accuracy: ``CORNER_REFINE_SUBPIX``
(``cornerSubPix`` on a fixed window) is fast but sees only the few pixels round each corner,
which blur rounds off; ``CORNER_REFINE_APRILTAG`` is accurate but runs the AprilTag quad
detector again (~300 ms a 720p frame).

:func:`refine_edges` uses the whole length of each edge instead.  Along every edge of the
detected quad it casts short intensity profiles across the edge (straight in the ideal,
undistorted image and mapped through the lens model; bilinear samples), finds where each
profile crosses the edge with an area (first-moment) estimator -- unbiased under any symmetric
blur, defocus or motion -- fits a straight line to the crossings in ideal coordinates (where
the edge *is* straight) with robust trimming, and intersects neighbouring lines.  The first
pass, on the detector's corners, measures the edges' blur width; the second re-centres short
profiles (as long as that blur needs) on the first pass's lines.  Profiles that are not a
clean dark-to-bright step (occluders, glare) are dropped.  All four edges are processed at
once in numpy: a few thousand samples, ~0.3 ms a marker.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..camera import Camera


@dataclass
class EdgeFit:
    """The result of :func:`refine_edges` for one marker."""

    ideal: np.ndarray        # (4, 2) corners in ideal pixel coordinates (camera K, no distortion)
    pixels: np.ndarray       # (4, 2) the same corners in the observed (distorted) image
    ok: bool                 # all four edges were measured
    rms: float               # RMS distance (px) of the accepted edge points from their lines
    inlier_fraction: float   # accepted profiles / profiles cast
    contrast: float          # median edge contrast (grey levels)
    blur: float              # median edge width (px, standard deviation of the edge's gradient)


def bilinear(gray: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``gray`` at float positions (pixel centres at integers), float32;
    positions outside the image are clamped to its border.  (``cv2.remap`` quantises the
    sub-pixel weights to 1/32 px; this does not.)"""
    h, w = gray.shape
    x = np.clip(np.asarray(x, dtype=np.float32), 0.0, w - 1.001)
    y = np.clip(np.asarray(y, dtype=np.float32), 0.0, h - 1.001)
    x0 = x.astype(np.int32)
    y0 = y.astype(np.int32)
    fx = x - x0
    fy = y - y0
    flat = gray.ravel()
    i = y0 * w + x0
    a = flat.take(i).astype(np.float32)
    b = flat.take(i + 1).astype(np.float32)
    c = flat.take(i + w).astype(np.float32)
    d = flat.take(i + (w + 1)).astype(np.float32)
    top = a + (b - a) * fx
    bot = c + (d - c) * fx
    return top + (bot - top) * fy


def _profiles(gray, camera, ideal, orient, r, n_prof, n_s):
    """Sample ``n_prof`` profiles of ``n_s`` samples across each edge; returns
    (base (4, n_prof, 2) ideal points on the current edges, normals (4, 2), s (4, n_s) offsets
    in ideal px, profiles (4, n_prof, n_s), valid-edge mask (4,))."""
    P = ideal
    Q = np.roll(ideal, -1, axis=0)
    L = np.linalg.norm(Q - P, axis=1)
    e = (Q - P) / L[:, None]
    nrm = orient * np.column_stack([e[:, 1], -e[:, 0]])
    skip = r + 1.0
    usable = L - 2 * skip
    edge_ok = usable >= 4.0
    usable = np.maximum(usable, 1.0)
    ts = skip[:, None] + (np.arange(n_prof) + 0.5)[None, :] * (usable / n_prof)[:, None]
    base = P[:, None, :] + ts[:, :, None] * e[:, None, :]
    s = np.linspace(-1.0, 1.0, n_s)[None, :] * r[:, None]
    # x and y kept apart: numpy broadcasting over a trailing axis of 2 is slow
    if camera is not None and camera.has_distortion:
        flat = base.reshape(-1, 2)
        b_img = camera.distort_ideal(flat)
        v = camera.distort_ideal(flat + np.repeat(nrm, n_prof, axis=0)) - b_img  # image step of 1 ideal px
        s_rep = np.repeat(s, n_prof, axis=0)
        px = b_img[:, 0:1] + s_rep * v[:, 0:1]
        py = b_img[:, 1:2] + s_rep * v[:, 1:2]
    else:
        px = (base[:, :, 0:1] + s[:, None, :] * nrm[:, None, 0:1]).reshape(-1)
        py = (base[:, :, 1:2] + s[:, None, :] * nrm[:, None, 1:2]).reshape(-1)
    prof = bilinear(gray, px.reshape(-1), py.reshape(-1)).reshape(4, n_prof, n_s)
    return base, nrm, s, prof, edge_ok


def _crossings(prof, s, r):
    """Edge crossing (ideal px along the normal), contrast, width and validity of each profile."""
    n_s = prof.shape[2]
    k = max(1, n_s // 6)
    lo = prof[:, :, :k].mean(axis=2)
    hi = prof[:, :, -k:].mean(axis=2)
    delta = hi - lo
    safe = np.where(np.abs(delta) > 1e-6, delta, 1.0)
    frac = (prof - lo[:, :, None]) / safe[:, :, None]
    step = (s[:, 1] - s[:, 0])[:, None]
    integral = (frac[:, :, 1:] + frac[:, :, :-1]).sum(axis=2) * (step / 2)
    s_star = s[:, -1:] - integral
    # width: second moment of the gradient about the crossing
    g = np.diff(frac, axis=2)
    mid = (s[:, 1:] + s[:, :-1]) / 2
    gsum = np.where(np.abs(g.sum(axis=2)) > 1e-6, g.sum(axis=2), 1.0)
    var = (g * (mid[:, None, :] - s_star[:, :, None]) ** 2).sum(axis=2) / gsum
    width = np.sqrt(np.clip(var, 0, None))
    med = np.median(delta, axis=1, keepdims=True)
    good = (delta > np.maximum(8.0, 0.4 * med)) & (np.abs(s_star) < r[:, None] - 0.5)
    good &= (frac.min(axis=2) > -0.35) & (frac.max(axis=2) < 1.35)
    return s_star, delta, width, good


def _fit_lines(pts, w, rounds=3):
    """Weighted total-least-squares lines through ``pts (4, n, 2)`` with weights ``w (4, n)``
    (0 = unused), trimming points beyond 3 robust sigmas; returns centre (4, 2), direction
    (4, 2), normal (4, 2), rms (4,), inlier mask (4, n)."""
    keep = w > 0
    for _ in range(rounds):
        ww = np.where(keep, w, 0.0)
        wsum = np.maximum(ww.sum(axis=1), 1e-12)
        c = (pts * ww[:, :, None]).sum(axis=1) / wsum[:, None]
        d = pts - c[:, None, :]
        sxx = (ww * d[:, :, 0] ** 2).sum(axis=1)
        syy = (ww * d[:, :, 1] ** 2).sum(axis=1)
        sxy = (ww * d[:, :, 0] * d[:, :, 1]).sum(axis=1)
        ang = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # direction of the largest spread
        direction = np.column_stack([np.cos(ang), np.sin(ang)])
        normal = np.column_stack([-direction[:, 1], direction[:, 0]])
        res = (d * normal[:, None, :]).sum(axis=2)
        absr = np.abs(res)
        # robust scale of the kept residuals
        cnt = keep.sum(axis=1)
        srt = np.sort(np.where(keep, absr, np.inf), axis=1)
        mad = srt[np.arange(len(srt)), np.maximum(cnt - 1, 0) // 2] * 1.4826
        thr = np.maximum(3.0 * np.where(np.isfinite(mad), mad, 1.0), 0.08)
        new_keep = (w > 0) & (absr < thr[:, None])
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    ww = np.where(keep, w, 0.0)
    rms = np.sqrt((ww * res**2).sum(axis=1) / np.maximum(ww.sum(axis=1), 1e-12))
    return c, direction, normal, rms, keep


def _intersect(c, direction):
    """Corner i = edge (i-1) x edge i; None for parallel edges."""
    out = np.empty((4, 2))
    for i in range(4):
        p, d = c[i - 1], direction[i - 1]
        q, e = c[i], direction[i]
        det = -d[0] * e[1] + e[0] * d[1]
        if abs(det) < 1e-9:
            return None
        rhs = q - p
        t = (-rhs[0] * e[1] + e[0] * rhs[1]) / det
        out[i] = p + t * d
    return out


def refine_edges(gray: np.ndarray, corners: np.ndarray, camera: Camera | None, n_modules: int,
                 max_profiles: int = 64, max_samples: int = 25, max_shift: float | None = None) -> EdgeFit:
    """Refine the four corners (TL, TR, BR, BL; observed pixels) of a marker whose black square
    is ``n_modules`` modules wide (its bits + 2 border modules).  ``gray`` is uint8 (H, W).

    ``camera`` (None: an ideal pinhole image) maps between observed and ideal pixels.  Falls
    back to the input corners with ``ok=False`` when an edge cannot be measured or a corner
    would move more than ``max_shift`` pixels (default: a third of a module, at least 2 px).
    """
    corners = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    distorted = camera is not None and camera.has_distortion
    ideal0 = camera.undistort_pixels(corners) if distorted else corners.copy()
    side = np.linalg.norm(np.roll(ideal0, -1, axis=0) - ideal0, axis=1)
    nan = float("nan")
    if side.min() < 6.0 or not np.all(np.isfinite(ideal0)):
        return EdgeFit(ideal0, corners, False, nan, 0.0, nan, nan)
    area = 0.5 * np.sum(ideal0[:, 0] * np.roll(ideal0[:, 1], -1) - np.roll(ideal0[:, 0], -1) * ideal0[:, 1])
    orient = 1.0 if area > 0 else -1.0
    # module size near each edge: the smallest of the edge and its two neighbours, / modules
    mod = np.minimum(side, np.minimum(np.roll(side, 1), np.roll(side, -1))) / n_modules
    if max_shift is None:
        max_shift = max(2.0, 0.35 * float(mod.min()))

    # pass 1: wide profiles from the detector's corners
    r1 = np.clip(0.45 * mod, 1.5, 14.0)
    n1 = int(np.clip((side - 2 * (r1 + 1)).min() / 3.0, 6, 32))
    base, nrm, s, prof, edge_ok = _profiles(gray, camera, ideal0, orient, r1, n1, 21)
    s_star, delta, width, good = _crossings(prof, s, r1)
    good &= edge_ok[:, None]
    fit1 = _lines_from(base, nrm, s_star, delta, good)
    if fit1 is None:
        return EdgeFit(ideal0, corners, False, nan, 0.0, nan, nan)
    ideal1 = fit1[0]
    blur = np.array([np.median(width[i][good[i]]) if good[i].any() else 3.0 for i in range(4)])

    # pass 2: profiles as long as the edges' blur needs, on the first pass's lines
    r2 = np.minimum(np.clip(3.5 * blur + 1.0, 2.5, 14.0), np.clip(0.42 * mod, 1.5, 14.0))
    side1 = np.linalg.norm(np.roll(ideal1, -1, axis=0) - ideal1, axis=1)
    n2 = int(np.clip((side1 - 2 * (r2 + 1)).min() / 1.0, 6, max_profiles))
    n_s = int(np.clip(np.ceil(2 * r2.max() / 0.5) + 1, 9, max_samples))
    base, nrm, s, prof, edge_ok = _profiles(gray, camera, ideal1, orient, r2, n2, n_s)
    s_star, delta, width, good = _crossings(prof, s, r2)
    good &= edge_ok[:, None]
    fit2 = _lines_from(base, nrm, s_star, delta, good)
    if fit2 is None:
        ideal, rms, keep = fit1[0], fit1[1], fit1[2]
        ok = False
    else:
        ideal, rms, keep = fit2
        ok = True
    if np.max(np.linalg.norm(ideal - ideal0, axis=1)) > max_shift:
        return EdgeFit(ideal0, corners, False, nan, 0.0, nan, float(np.median(blur)))
    pixels = camera.distort_ideal(ideal) if distorted else ideal.copy()
    contrast = float(np.median(delta[good])) if good.any() else nan
    return EdgeFit(ideal, pixels, ok, float(np.sqrt(np.mean(rms**2))), float(keep.mean()), contrast,
                   float(np.median(blur)))


def _lines_from(base, nrm, s_star, delta, good):
    n = good.shape[1]
    if np.any(good.sum(axis=1) < max(4, 0.3 * n)):
        return None
    pts = base + s_star[:, :, None] * nrm[:, None, :]
    w = np.where(good, np.clip(delta, 0, None), 0.0)
    c, direction, _, rms, keep = _fit_lines(pts, w)
    if np.any(keep.sum(axis=1) < max(4, 0.25 * n)):
        return None
    ideal = _intersect(c, direction)
    if ideal is None:
        return None
    return ideal, rms, keep
