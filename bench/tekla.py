"""The Tekla mini project (../shared/data/ifc/tekla2019_Mini_Project.ifc) against the bare
kernel pass over the whole file, in the same run, alternating, the same repeats each.

- bare kernel pass: ``ifcopenshell.open`` + ``ifcopenshell.geom.iterator`` over every
  IfcElement (one thread, the fastest kernel, local coordinates);
- compile: ``compile_model(jobs=1)`` + writing the map (in-process, after one warm-up).

Goals (MET / MISSED; exit status 1 on a miss): compile <= 0.5x the bare kernel pass, both on
one core; every member whose one cylinder is over twice its hull's volume decomposed within
1.5x (issue 9's obstacles).  Also printed: the per-shape cache hit rate, the stages, the envelope/hull volume
ratios, the conservative (uncut boolean) obstacles, and the scaling with ``--jobs``: compile
with N workers against the kernel pass with N threads, and whether the map bytes equal one
job's.

    python bench/tekla.py [--repeat 2] [--jobs 1,2]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from compile import hit_rate  # noqa: E402
from facade import bare_pass  # noqa: E402

from bimclimb.compiler.parallel import available_cores  # noqa: E402
from bimclimb.compiler.pipeline import compile_model  # noqa: E402
from bimclimb.io import write_map  # noqa: E402
from bimclimb.mapinfo import map_info  # noqa: E402

TEKLA = ROOT.parent / "shared" / "data" / "ifc" / "tekla2019_Mini_Project.ifc"
GOAL = 0.5


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--path", type=Path, default=TEKLA)
    ap.add_argument("--jobs", default=f"1,{max(2, available_cores())}",
                    help="worker counts to time, comma-separated; the goal is judged on 1")
    args = ap.parse_args()
    if not args.path.is_file():
        print(f"bench/tekla.py: {args.path} not found (the shared/ folder beside the checkout): MISSED")
        return 1
    jobs = sorted({int(j) for j in args.jobs.split(",")} | {1})
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "m.json"
        compile_model(args.path, allow_empty=True)  # warm-up
        bare = {j: float("inf") for j in jobs}
        comp = {j: float("inf") for j in jobs}
        text: dict[int, str] = {}
        res = None
        n = 0
        for _ in range(args.repeat):
            for j in jobs:
                b, n = bare_pass(args.path, j)
                bare[j] = min(bare[j], b)
                t0 = time.perf_counter()
                r = compile_model(args.path, allow_empty=True, start_time=t0, jobs=j)
                write_map(out, r.map)
                comp[j] = min(comp[j], time.perf_counter() - t0)
                text[j] = out.read_text()
                if j == 1:
                    res = r
    ratio = comp[1] / bare[1]
    ok = ratio <= GOAL
    print(f"Tekla mini project: {n} elements, per-shape cache hits {hit_rate(args.path):.0%}; best of {args.repeat}, "
          f"alternating; {available_cores()} cores available; shared machine: figures are noisy")
    print(f"bare kernel pass {bare[1]:.2f} s, compile {comp[1]:.2f} s (one job): {ratio:.2f}x (goal <= {GOAL:g}x) "
          f"{'MET' if ok else 'MISSED'}")
    print("stages (last one-job run): " + ", ".join(f"{k} {v:.2f} s" for k, v in res.report.stages.items()))
    for j in jobs:
        same = "same map bytes as 1 job" if text[j] == text[1] else "MAP DIFFERS from 1 job"
        print(f"--jobs {j}: compile {comp[j]:.2f} s ({comp[1] / comp[j]:.2f}x one job's speed), bare pass with {j} "
              f"kernel thread{'s' if j > 1 else ''} {bare[j]:.2f} s: {comp[j] / bare[j]:.2f}x; {same}")
        ok = ok and text[j] == text[1]
    conservative = sum(1 for w in res.report.warnings if w.code == "envelope-conservative")
    print(f"obstacles of uncut boolean members (envelope-conservative): {conservative}")
    ob = map_info(res.map)["obstacles"]
    if ob:
        print(f"envelope / hull volume: one cylinder mean {ob['cylinder']['mean']:.2f} worst {ob['cylinder']['worst']:.2f}; "
              f"with {ob['decomposed']} decompositions mean {ob['best']['mean']:.2f} worst {ob['best']['worst']:.2f}")
        covered = ob["within"] == ob["needed"]
        print(f"decompositions owed (one cylinder over 2x the hull): {ob['needed']}, within 1.5x: {ob['within']} "
              f"(goal: all) {'MET' if covered else 'MISSED'}" + ("" if covered else f"; worst: {', '.join(ob['missed'][:5])}"))
        ok = ok and covered
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
