"""Sub-pixel corners of ArUco markers from the four edges of the black square.

OpenCV's detector gives corners from a polygon fitted to a thresholded contour, half a pixel to
a few pixels off.  Its refinements trade speed for accuracy: ``CORNER_REFINE_SUBPIX``
(``cornerSubPix`` on a fixed window) is fast but sees only the few pixels round each corner,
which blur rounds off; ``CORNER_REFINE_APRILTAG`` is accurate but runs the AprilTag quad
detector again (~300 ms a 720p frame).

:func:`refine_edges` uses the whole length of each edge instead.  Along every edge of the
detected quad it casts short intensity profiles across the edge -- straight lines in the
ideal (undistorted) image, mapped through the lens model, sampled by ``cv2.remap`` from a
float copy of the marker's region -- finds where each profile crosses the edge with an area
(first-moment) estimator, which is unbiased under any symmetric blur (defocus, motion), fits a
straight line to the crossings in ideal coordinates (where the edge *is* straight) with
robust trimming, and intersects neighbouring lines.  The profiles reach 0.45 module either
side of the detected edge: inside the black border module and the white quiet zone (at least
half a module is assumed), so both plateaus are in every profile.  Profiles that are not a
clean dark-to-bright step (occluders, glare, the image border) are dropped.  All four edges are
processed together; a marker costs about half a millisecond.

``passes=2`` adds a second pass: the first measures each edge's blur, the second re-centres
profiles only as long as that blur needs on the first pass's lines (less noise gathered; a
little more accurate on blurred, noisy views, ~0.4 ms more).

``cv2.remap`` quantises sub-pixel positions to 1/32 px; each profile is shifted along itself
by a different fraction of that step (and the shift accounted for), so the quantisation
averages out along an edge instead of biasing an axis-aligned one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..camera import Camera

_NXT = np.array([1, 2, 3, 0])
_PRV = np.array([3, 0, 1, 2])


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


class _Roi:
    """A float32 copy of the part of the image round a marker (``cv2.remap`` source)."""

    def __init__(self, gray: np.ndarray, pixels: np.ndarray, margin: float):
        h, w = gray.shape
        x0 = int(max(0, np.floor(pixels[:, 0].min() - margin)))
        y0 = int(max(0, np.floor(pixels[:, 1].min() - margin)))
        x1 = int(min(w, np.ceil(pixels[:, 0].max() + margin) + 1))
        y1 = int(min(h, np.ceil(pixels[:, 1].max() + margin) + 1))
        self.x0, self.y0 = x0, y0
        self.img = gray[y0:y1, x0:x1].astype(np.float32)

    def sample(self, mx: np.ndarray, my: np.ndarray) -> np.ndarray:
        """Bilinear samples at ROI coordinates (float32 maps)."""
        import cv2

        return cv2.remap(self.img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _pass(roi: _Roi, camera: Camera | None, ideal: np.ndarray, orient: float, r: np.ndarray, n_prof: int,
          n_s: int, want_width: bool):
    """One measuring pass over the four edges of the quad ``ideal``.  Returns the fitted
    corners (or None), per-edge rms, inlier mask, good mask, contrasts, widths."""
    P = ideal
    E = ideal[_NXT] - P
    L = np.sqrt((E * E).sum(axis=1))
    e = E / L[:, None]
    nrm = orient * np.column_stack([e[:, 1], -e[:, 0]])
    skip = r + 1.0
    usable = L - 2.0 * skip
    if usable.min() < 4.0:
        return None
    j = np.arange(n_prof)
    ts = skip[:, None] + ((j + 0.5) / n_prof)[None, :] * usable[:, None]          # (4, n)
    bx = P[:, 0:1] + ts * e[:, 0:1]
    by = P[:, 1:2] + ts * e[:, 1:2]                                               # (4, n)
    unit = np.linspace(-1.0, 1.0, n_s)
    dither = ((j * 11) % 16) * (1.0 / 512.0)                                      # < 1/32 px
    # sample k of profile (e, j): base + (unit_k r_e + dither_j) * normal (ideal px), through the lens
    r_rep = np.repeat(r, n_prof)                                                  # (4n,)
    d_rep = np.tile(dither, 4)
    if camera is not None and camera.has_distortion:
        flat = np.column_stack([bx.ravel(), by.ravel()])
        both = camera.distort_ideal(np.vstack([flat, flat + np.repeat(nrm, n_prof, axis=0)]))
        b_img = both[: len(flat)]
        v = both[len(flat):] - b_img                                              # image step of 1 ideal px
        vx, vy = v[:, 0], v[:, 1]
        ox, oy = b_img[:, 0], b_img[:, 1]
    else:
        vx, vy = np.repeat(nrm[:, 0], n_prof), np.repeat(nrm[:, 1], n_prof)
        ox, oy = bx.ravel(), by.ravel()
    ox = (ox + d_rep * vx - roi.x0).astype(np.float32)
    oy = (oy + d_rep * vy - roi.y0).astype(np.float32)
    u32 = unit.astype(np.float32)
    mx = ox[:, None] + (vx * r_rep).astype(np.float32)[:, None] * u32[None, :]
    my = oy[:, None] + (vy * r_rep).astype(np.float32)[:, None] * u32[None, :]
    prof = roi.sample(mx, my)                                                     # (4n, n_s) float32
    k = max(1, n_s // 6)
    lo = prof[:, :k].mean(axis=1)
    hi = prof[:, -k:].mean(axis=1)
    delta = hi - lo
    safe = np.where(np.abs(delta) > 1e-6, delta, 1.0)
    p0, pn = prof[:, 0], prof[:, -1]
    # area estimator, trapezoid rule: integral of (p - lo) / (hi - lo) over the profile
    integral = ((prof.sum(axis=1) - 0.5 * (p0 + pn)) - (n_s - 1) * lo) / safe * ((2.0 / (n_s - 1)) * r_rep)
    s_rel = r_rep - integral                                  # the crossing, from the current edge
    fmin = (prof.min(axis=1) - lo) / safe
    fmax = (prof.max(axis=1) - lo) / safe
    width = None
    if want_width:
        g = np.diff(prof, axis=1)
        um = 0.5 * (unit[1:] + unit[:-1])
        g0 = pn - p0
        g1 = g @ um.astype(np.float32)
        g2 = g @ (um * um).astype(np.float32)
        var = (r_rep * r_rep * g2 - 2 * r_rep * s_rel * g1 + s_rel * s_rel * g0) / np.where(np.abs(g0) > 1e-6, g0, 1.0)
        width = np.sqrt(np.clip(var, 0.0, None)).reshape(4, n_prof)
    delta = delta.reshape(4, n_prof)
    s_rel = s_rel.reshape(4, n_prof)
    s_star = s_rel + dither[None, :]
    med = np.partition(delta, n_prof // 2, axis=1)[:, n_prof // 2]
    good = (delta > np.maximum(8.0, 0.4 * med)[:, None]) & (np.abs(s_rel) < (r - 0.5)[:, None])
    good &= ((fmin > -0.35) & (fmax < 1.35)).reshape(4, n_prof)
    ngood = good.sum(axis=1)
    if ngood.min() < max(4, 0.3 * n_prof):
        return None
    px = bx + s_star * nrm[:, 0:1]
    py = by + s_star * nrm[:, 1:2]
    w = np.where(good, delta, 0.0)
    fit = _fit_lines(px, py, w, rounds=1 if want_width else 2)
    if fit is None:
        return None
    cx, cy, dx, dy, rms, keep = fit
    corners = _intersect(cx, cy, dx, dy)
    if corners is None:
        return None
    return corners, rms, keep, good, delta, width


def _fit_lines(px, py, w, rounds: int = 3):
    """Weighted total-least-squares lines through the points (4, n) with weights w (0 =
    unused); between fits, points beyond 3 robust sigmas of the previous line are dropped."""
    keep = w > 0
    n = w.shape[1]
    ww = np.where(keep, w, 0.0)
    for it in range(rounds):
        wsum = ww.sum(axis=1)
        if wsum.min() <= 0:
            return None
        cx = (ww * px).sum(axis=1) / wsum
        cy = (ww * py).sum(axis=1) / wsum
        ux = px - cx[:, None]
        uy = py - cy[:, None]
        wux = ww * ux
        sxx = (wux * ux).sum(axis=1)
        sxy = (wux * uy).sum(axis=1)
        syy = (ww * uy * uy).sum(axis=1)
        ang = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)   # direction of the largest spread
        dx, dy = np.cos(ang), np.sin(ang)
        res = uy * dx[:, None] - ux * dy[:, None]      # distance from the line
        if it == rounds - 1:
            break
        absr = np.abs(res)
        # robust scale: the median absolute residual of the points in use (unused ones at +inf)
        cnt = keep.sum(axis=1)
        srt = np.partition(np.where(keep, absr, np.inf), n // 2, axis=1)
        med = np.where(cnt > n // 2, srt[:, n // 2], np.median(np.where(keep, absr, 0.0), axis=1))
        thr = np.maximum(3.0 * 1.4826 * med, 0.08)
        new_keep = keep & (absr < thr[:, None])
        if (new_keep.sum(axis=1) < max(4, 0.25 * n)).any() or np.array_equal(new_keep, keep):
            break
        keep = new_keep
        ww = np.where(keep, w, 0.0)
    rms = np.sqrt((ww * res * res).sum(axis=1) / np.maximum(ww.sum(axis=1), 1e-12))
    return cx, cy, dx, dy, rms, keep


def _intersect(cx, cy, dx, dy):
    """Corner i = line of edge i-1 x line of edge i."""
    px, py, ex, ey = cx[_PRV], cy[_PRV], dx[_PRV], dy[_PRV]
    det = -ex * dy + dx * ey
    if np.abs(det).min() < 1e-9:
        return None
    rx, ry = cx - px, cy - py
    t = (-rx * dy + dx * ry) / det
    return np.column_stack([px + t * ex, py + t * ey])


def refine_edges(gray: np.ndarray, corners: np.ndarray, camera: Camera | None, n_modules: int,
                 max_profiles: int | None = None, max_samples: int | None = None, max_shift: float | None = None,
                 passes: int = 1) -> EdgeFit:
    """Refine the four corners (TL, TR, BR, BL; observed pixels) of a marker whose black square
    is ``n_modules`` modules wide (its bits + 2 border modules).  ``gray`` is uint8 (H, W).

    ``camera`` (None: an ideal pinhole image) maps between observed and ideal pixels.  Falls
    back to the input corners with ``ok=False`` when an edge cannot be measured or a corner
    would move more than ``max_shift`` pixels (default: a third of a module, at least 2 px).
    """
    if max_profiles is None:
        max_profiles = 96 if passes == 1 else 64
    if max_samples is None:
        max_samples = 33 if passes == 1 else 25
    corners = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    distorted = camera is not None and camera.has_distortion
    ideal0 = camera.undistort_pixels(corners) if distorted else corners.copy()
    E = ideal0[_NXT] - ideal0
    side = np.sqrt((E * E).sum(axis=1))
    nan = float("nan")
    if side.min() < 6.0 or not np.all(np.isfinite(ideal0)):
        return EdgeFit(ideal0, corners, False, nan, 0.0, nan, nan)
    area = 0.5 * float(np.sum(ideal0[:, 0] * ideal0[_NXT, 1] - ideal0[_NXT, 0] * ideal0[:, 1]))
    orient = 1.0 if area > 0 else -1.0
    # module size near each edge: the smallest of the edge and its two neighbours, / modules
    mod = np.minimum(side, np.minimum(side[_PRV], side[_NXT])) / n_modules
    if max_shift is None:
        max_shift = max(2.0, 0.35 * float(mod.min()))
    r1 = np.clip(0.45 * mod, 1.5, 14.0)
    roi = _Roi(gray, corners, float(r1.max()) + 8.0)

    # pass 1: profiles half a module long, on the detector's corners
    if passes == 1:
        n1 = int(np.clip((side - 2 * (r1 + 1)).min(), 6, max_profiles))
        n_s1 = int(np.clip(np.ceil(2 * r1.max() / 0.6) + 1, 9, max_samples))
    else:
        n1 = int(np.clip((side - 2 * (r1 + 1)).min() / 3.0, 6, 32))
        n_s1 = 21
    p1 = _pass(roi, camera, ideal0, orient, r1, n1, n_s1, passes > 1)
    if p1 is None:
        return EdgeFit(ideal0, corners, False, nan, 0.0, nan, nan)
    ideal1, _, _, good1, _, width = p1
    if passes == 1:
        ideal, rms, keep, good, delta, _ = p1
        if np.max(np.linalg.norm(ideal - ideal0, axis=1)) > max_shift:
            return EdgeFit(ideal0, corners, False, nan, 0.0, nan, nan)
        pixels = camera.distort_ideal(ideal) if distorted else ideal.copy()
        return EdgeFit(ideal, pixels, True, float(np.sqrt(np.mean(rms * rms))), float(keep.mean()),
                       float(np.median(delta[good])), nan)
    cnt = good1.sum(axis=1)
    srt = np.sort(np.where(good1, width, np.inf), axis=1)
    blur = np.where(cnt > 0, srt[np.arange(4), np.maximum(cnt - 1, 0) // 2], 3.0)

    # pass 2: profiles as long as the edges' blur needs, on the first pass's lines
    r2 = np.minimum(np.clip(3.5 * blur + 1.0, 2.5, 14.0), np.clip(0.42 * mod, 1.5, 14.0))
    E1 = ideal1[_NXT] - ideal1
    side1 = np.sqrt((E1 * E1).sum(axis=1))
    n2 = int(np.clip((side1 - 2 * (r2 + 1)).min(), 6, max_profiles))
    n_s = int(np.clip(np.ceil(2 * r2.max() / 0.5) + 1, 9, max_samples))
    p2 = _pass(roi, camera, ideal1, orient, r2, n2, n_s, False)
    ok = p2 is not None
    ideal, rms, keep, good, delta, _ = p2 if ok else p1
    if np.max(np.linalg.norm(ideal - ideal0, axis=1)) > max_shift:
        return EdgeFit(ideal0, corners, False, nan, 0.0, nan, float(np.median(blur)))
    pixels = camera.distort_ideal(ideal) if distorted else ideal.copy()
    contrast = float(np.median(delta[good])) if good.any() else nan
    return EdgeFit(ideal, pixels, ok, float(np.sqrt(np.mean(rms * rms))), float(keep.mean()), contrast,
                   float(np.median(blur)))
