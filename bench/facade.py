"""Compile time on large façades against a bare geometry pass over the same file.

For each size, a façade from ``bimclimb.samplegen.build_facade(n)`` (panels, mullions,
transoms, a marker on every second panel) is written to a temporary file, then, in the same
run and alternating:

- bare pass: ``ifcopenshell.open`` + ``ifcopenshell.geom.iterator`` over every element
  (one thread, the fastest kernel ``hybrid-cgal-simple-opencascade``, local coordinates);
- compile: ``compile_model`` + writing the map (what ``bimclimb compile`` does).

Prints the ratio compile / bare (goal at 5,000 elements: <= 1.3) and the compile time per
element (goal: flat from 500 to 20,000 elements).

    python bench/facade.py [--sizes 500,2000,5000,10000,20000] [--repeat 3]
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


def bare_pass(path: Path) -> tuple[float, int]:
    t0 = time.perf_counter()
    f = ifcopenshell.open(str(path))
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", False)
    it = ifcopenshell.geom.iterator(s, f, 1, include=f.by_type("IfcElement"), geometry_library=KERNEL)
    n = 0
    if it.initialize():
        while True:
            it.get()
            n += 1
            if not it.next():
                break
    return time.perf_counter() - t0, n


def compiled(path: Path, out: Path) -> tuple[float, object]:
    t0 = time.perf_counter()
    r = compile_model(path, start_time=t0)
    write_map(out, r.map)
    return time.perf_counter() - t0, r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="500,2000,5000,10000,20000")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    print(f"{'elements':>8} {'shapes':>7} | {'bare s':>7} {'compile s':>9} {'ratio':>6} | {'us/element':>10} | map")
    per_element = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"facade_{n}.ifc"
            build_facade(n).write(str(path))
            out = Path(tmp) / "m.json"
            bare = comp = float("inf")
            shapes, res = 0, None
            for _ in range(args.repeat):
                b, shapes = bare_pass(path)
                c, res = compiled(path, out)
                bare, comp = min(bare, b), min(comp, c)
            m = res.map
            us = comp / n * 1e6
            per_element.append(us)
            goal = " (goal <= 1.3)" if n == 5000 else ""
            print(f"{n:>8} {shapes:>7} | {bare:>7.3f} {comp:>9.3f} {comp / bare:>5.2f}x | {us:>10.1f} | "
                  f"{len(m.walls)} walls, {len(m.markers)} markers, {len(m.frames)} frames{goal}")
    if len(per_element) > 1:
        print(f"time per element, largest / smallest size: {per_element[-1] / per_element[0]:.2f} (flat = 1.0)")


if __name__ == "__main__":
    main()
