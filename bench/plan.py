"""Planner benchmark: a 20 m climb across a façade of 5,000 elements with two wall transitions.

The façade is :func:`bimclimb.samplegen.build_facade` with 8 panels (10 m) per curtain wall,
so a 20 m traverse from the middle of one curtain wall crosses the next one whole and ends in
the middle of the third: two outer-corner transitions.  Every marker is on the exterior, the
side the robot climbs (``interior_markers=False``).  The compiler's test façade also puts a
marker on the interior face of every sixth panel or so, whose climbable face is then indoors:
the exterior route has a hole there.  That ``mixed`` form is planned too, with no goal
(``--mixed``).  For each façade size it compiles the
map (not timed), then times ``Planner(map, robot)`` + ``plan(start, goal)`` (best of
``--repeat``) and prints steps against the lower bound (straight-line distance / longest
stride + one step per transition).

Goals (printed MET / MISSED; exit 1 on a miss):
* plan time at 5,000 elements < 1 s;
* per-step time flat as the façade grows: per-step time at the largest size <= 1.5 x the
  per-step time at the smallest (the baseline, measured in the same run);
* steps <= 1.15 x lower bound, per case.
The machine may be shared: times are noisy.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bimclimb.compiler.pipeline import compile_model  # noqa: E402
from bimclimb.plan.planner import Endpoint, Planner  # noqa: E402
from bimclimb.plan.walls import WallIndex  # noqa: E402
from bimclimb.robot import load_robot  # noqa: E402
from bimclimb.samplegen import build_facade  # noqa: E402

COLUMNS = 8


def endpoints(m, climb: float = 20.0):
    """Start in the middle of one curtain wall (second row of panels), goal ``climb`` metres
    further along the façade, two curtain walls on: world points on the glass."""
    by_cw: dict[str, list] = {}
    for w in m.walls:
        by_cw.setdefault(w.curtain_wall, []).append(w)
    # curtain walls in the order they are walked: sort by angle about the façade centre
    centre = np.mean([np.mean(w.polygon, axis=0) for w in m.walls], axis=0)

    def angle(ws):
        c = np.mean([np.mean(w.polygon, axis=0) for w in ws], axis=0) - centre
        return np.arctan2(c[1], c[0])

    cws = sorted(by_cw.values(), key=angle)
    a, c = cws[0], cws[2]

    def row_point(ws, frac):
        # a point on the glass at 'frac' along the curtain wall, 2.0 m above its bottom
        P = np.vstack([w.polygon for w in ws])
        n = np.asarray(ws[0].normal)
        z = np.array([0, 0, 1.0])
        u = np.cross(z, n)
        lo, hi = (P @ u).min(), (P @ u).max()
        s = lo + frac * (hi - lo)
        zz = P[:, 2].min() + 2.3
        base = P[np.argmin(np.abs(P @ u - s))]
        p = base + (s - base @ u) * u
        p[2] = zz
        return p + 0.01 * n

    # the façade is walked counter-clockwise seen from above: u = z x n points along it
    return row_point(a, 0.5), row_point(c, 0.5)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1250,2500,5000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--mixed", action="store_true", help="also plan on the façade with interior markers (no goal)")
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    robot = load_robot()
    ok = True
    rows = []
    print(f"{'elements':>8} {'walls':>6} {'frames':>6} | {'dist m':>6} {'steps':>5} {'bound':>5} {'ratio':>5} "
          f"{'trans':>5} | {'plan s':>7} {'ms/step':>7} {'expanded':>8}  façade")
    with tempfile.TemporaryDirectory() as tmp:
        for form in ("exterior", "mixed") if args.mixed else ("exterior",):
            for n in sizes:
                path = Path(tmp) / f"facade_{form}_{n}.ifc"
                build_facade(n, columns=COLUMNS, interior_markers=form == "mixed").write(str(path))
                m = compile_model(path).map
                index = WallIndex(m, robot)
                eps = []
                for p in endpoints(m):
                    wid, _ = index.snap(p)
                    uv, _ = index.nearest_feasible(wid, p)      # a valid cup position near the point
                    eps.append(Endpoint(wall=wid, uv=(float(uv[0]), float(uv[1])), text=f"{wid}:{uv[0]:.3f},{uv[1]:.3f}"))
                start, goal = eps
                best, plan = float("inf"), None
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    plan = Planner(m, robot).plan(start, goal)
                    best = min(best, time.perf_counter() - t0)
                r = plan.report
                ratio = r.steps / r.lower_bound_steps
                if form == "exterior":
                    rows.append((n, best, r.steps, ratio, r.transitions))
                print(f"{n:>8} {len(m.walls):>6} {len(m.frames):>6} | {r.distance:>6.2f} {r.steps:>5} "
                      f"{r.lower_bound_steps:>5} {ratio:>5.2f} {r.transitions:>5} | {best:>7.3f} "
                      f"{best / max(r.steps, 1) * 1000:>7.1f} {r.expanded:>8}  {form}")
    print()
    for n, t, steps, ratio, trans in rows:
        good = ratio <= 1.15
        ok &= good
        print(f"{'MET' if good else 'MISSED'}: steps <= 1.15 x lower bound at {n} elements "
              f"({ratio:.2f} x, {trans} transitions)")
    at5k = [t for n, t, *_ in rows if n == 5000]
    if at5k:
        good = at5k[0] < 1.0
        ok &= good
        print(f"{'MET' if good else 'MISSED'}: plan at 5,000 elements in < 1 s ({at5k[0]:.3f} s)")
    base = rows[0][1] / rows[0][2]
    last = rows[-1][1] / rows[-1][2]
    good = last <= 1.5 * base
    ok &= good
    print(f"{'MET' if good else 'MISSED'}: per-step time flat ({rows[-1][0]} elements: {last * 1000:.1f} ms/step = "
          f"{last / base:.2f} x the {rows[0][0]}-element baseline {base * 1000:.1f} ms/step; goal <= 1.5 x)")
    print("(the machine is shared with other jobs: times are noisy)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
