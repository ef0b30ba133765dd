"""Compile time on large façades against the passes a compiler cannot beat.

For each size, a façade from ``bimclimb.samplegen.build_facade(n)`` (panels, mullions,
transoms, a marker on every second panel), in two forms: ``samples`` as generated (a few
shared profiles) and ``exporter`` rewritten as exporters write it
(:func:`bimclimb.samplegen.exporter.exporter_like`: one placement and profile per element,
types through IfcMappedItem, varied lengths).  Written to a temporary file, then in the same
run, alternating, the same number of repeats each (best kept):

- read pass (the unavoidable work): ``ifcopenshell.open`` and reading every element's
  placement chain and representation items (every entity they reference, every attribute);
- bare kernel pass: ``ifcopenshell.open`` + ``ifcopenshell.geom.iterator`` over every
  element (one thread, the fastest kernel, local coordinates);
- compile: ``compile_model`` + writing the map (what ``bimclimb compile`` does), in-process
  (warm: the imports are done).

Goals (MET / MISSED; exit status 1 on a miss), on the exporter form: <= 60 us an element
at every size, flat (the largest size's time per element <= 1.25x the smallest's).
A goal below the read pass is marked so.  Printed too: compile / read pass and compile / kernel pass, the per-shape cache hit rate
(``hits``) and the profile cache's (``prof``: profile entities whose numbers an earlier one had).

    python bench/facade.py [--sizes 500,2000,5000,20000] [--repeat 3] [--sets exporter,samples]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import ifcopenshell  # noqa: E402
import ifcopenshell.geom  # noqa: E402

from bimclimb.compiler.geometry import KERNEL  # noqa: E402
from bimclimb.compiler.pipeline import compile_model  # noqa: E402
from bimclimb.io import write_map  # noqa: E402
from bimclimb.samplegen import build_facade  # noqa: E402

GOAL_US = 60.0
FLAT = 1.25


def bare_pass(path: Path, threads: int = 1) -> tuple[float, int]:
    """Seconds to open ``path`` and mesh every IfcElement with ``threads`` kernel threads
    (local coordinates, the fastest kernel), and the count meshed."""
    t0 = time.perf_counter()
    f = ifcopenshell.open(str(path))
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", False)
    it = ifcopenshell.geom.iterator(s, f, threads, include=f.by_type("IfcElement"), geometry_library=KERNEL)
    n = 0
    if it.initialize():
        while True:
            it.get()
            n += 1
            if not it.next():
                break
    return time.perf_counter() - t0, n


def read_pass(path: Path) -> float:
    """Open the file and read every element's placement chain and body: each entity they
    reference once, every attribute of it."""
    t0 = time.perf_counter()
    f = ifcopenshell.open(str(path))
    seen: set[int] = set()
    for e in f.by_type("IfcElement"):
        for root in (e.ObjectPlacement, e.Representation):
            if root is None:
                continue
            stack = [root]
            while stack:
                x = stack.pop()
                if x.id() in seen:
                    continue
                seen.add(x.id())
                for k in range(len(x)):
                    v = x[k]
                    if isinstance(v, ifcopenshell.entity_instance):
                        stack.append(v)
                    elif isinstance(v, tuple):
                        stack.extend(i for i in v if isinstance(i, ifcopenshell.entity_instance))
    return time.perf_counter() - t0


JOBS = 1  # --jobs: worker processes of the compile (bimclimb compile --jobs)


def compiled(path: Path, out: Path) -> tuple[float, object]:
    t0 = time.perf_counter()
    r = compile_model(path, start_time=t0, jobs=JOBS)
    write_map(out, r.map)
    return time.perf_counter() - t0, r


def hit_rate(path: Path) -> float:
    sys.path.insert(0, str(ROOT / "bench"))
    from compile import hit_rate as rate

    return rate(path)


def profile_hit_rate(path: Path) -> float:
    sys.path.insert(0, str(ROOT / "bench"))
    from compile import profile_hit_rate as rate

    return rate(path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="500,2000,5000,20000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sets", default="exporter,samples")
    ap.add_argument("--jobs", type=int, default=1, help="compile with this many worker processes (default 1)")
    args = ap.parse_args()
    global JOBS
    JOBS = args.jobs
    sizes = [int(x) for x in args.sizes.split(",")]
    misses: list[str] = []
    print(f"façade compile (in-process, warm, --jobs {JOBS}) against the read pass and the bare kernel pass; best of "
          f"{args.repeat} each, alternating; shared machine: figures are noisy")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in args.sets.split(","):
            print(f"\n[{kind}]" + (f" goals: <= {GOAL_US:g} us/element, flat (<= {FLAT:g}x)" if kind == "exporter" else ""))
            print(f"{'elements':>8} {'hits':>5} {'prof':>5} | {'read s':>7} {'kernel s':>8} {'compile s':>9} | {'/read':>6} {'/kernel':>7} | "
                  f"{'us/element':>10} {'goal':>6} | map")
            per_element = []
            for n in sizes:
                f = build_facade(n)
                if kind == "exporter":
                    from bimclimb.samplegen.exporter import exporter_like

                    exporter_like(f, seed=n)
                path = Path(tmp) / f"facade_{kind}_{n}.ifc"
                f.write(str(path))
                del f
                out = Path(tmp) / "m.json"
                compiled(path, out)  # warm-up
                read = bare = comp = float("inf")
                res = None
                for _ in range(args.repeat):
                    read = min(read, read_pass(path))
                    b, _ = bare_pass(path)
                    bare = min(bare, b)
                    c, res = compiled(path, out)
                    comp = min(comp, c)
                m = res.map
                us = comp / n * 1e6
                per_element.append(us)
                ok = us <= GOAL_US
                # a goal below the read pass cannot be met through ifcopenshell's Python access
                floor = kind == "exporter" and GOAL_US * n * 1e-6 < read
                if kind == "exporter" and not ok:
                    misses.append(f"{kind} {n}: {us:.0f} us/element" + (
                        f" (goal {GOAL_US:g} < read pass {read / n * 1e6:.0f} us/element)" if floor else ""))
                goal = ("MET" if ok else "MISSED") if kind == "exporter" else "-"
                print(f"{n:>8} {hit_rate(path):>5.0%} {profile_hit_rate(path):>5.0%} | {read:>7.3f} {bare:>8.3f} {comp:>9.3f} | {comp / read:>5.1f}x "
                      f"{comp / bare:>6.2f}x | {us:>10.1f} {goal:>6} | "
                      f"{len(m.walls)} walls, {len(m.markers)} markers, {len(m.frames)} frames"
                      + ("  (goal below the read pass)" if floor else ""))
            if len(per_element) > 1:
                flat = per_element[-1] / per_element[0]
                ok = flat <= FLAT
                tag = ("MET" if ok else "MISSED") if kind == "exporter" else ""
                print(f"time per element, largest / smallest size: {flat:.2f} (flat = 1.0) {tag}")
                if kind == "exporter" and not ok:
                    misses.append(f"{kind}: not flat ({flat:.2f})")
    print("\nall goals MET" if not misses else "\nMISSED: " + "; ".join(misses))
    return 1 if misses else 0


if __name__ == "__main__":
    sys.exit(main())
