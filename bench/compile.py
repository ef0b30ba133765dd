"""Compile time of seed 000's Table I models beside the paper's Revit plug-in.

Each row: the sample model with the same counts of frames, markers and glass
(samples/table1_NN.ifc), compiled in-process from opening the file to writing the map
(best of REPEAT runs after one warm-up: small models take milliseconds, so many runs
filter out the noise of a shared machine), beside the paper's milliseconds and the ratio
paper / ours.  Goal: faster than the paper on every row, at least 20x on rows 6-11.
Also shown: the same compile with the fast path off (every element meshed by the kernel).

    python bench/compile.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bimclimb.compiler.pipeline import compile_model  # noqa: E402
from bimclimb.io import write_map  # noqa: E402

# Table I of seed 000: (frames, markers, glasses, milliseconds)
PAPER = {
    1: (18, 0, 0, 7.09),
    2: (28, 0, 0, 8.46),
    3: (252, 0, 0, 33.43),
    4: (28, 1, 1, 47.94),
    5: (1680, 0, 0, 159.01),
    6: (28, 6, 6, 188.40),
    7: (28, 8, 5, 239.80),
    8: (28, 17, 6, 427.31),
    9: (84, 18, 18, 628.29),
    10: (70, 90, 10, 2200.46),
    11: (0, 100, 100, 4275.05),
}


def timed(path: Path, out: Path, fast: bool, repeat: int) -> tuple[float, object]:
    best = float("inf")
    result = None
    compile_model(path, allow_empty=True, fast_path=fast)  # warm-up (imports, caches)
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = compile_model(path, allow_empty=True, fast_path=fast, start_time=t0)
        write_map(out, result.map)
        best = min(best, time.perf_counter() - t0)
    return best * 1000.0, result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=25)
    args = ap.parse_args()
    print("Table I (seed 000): in-process compile, best of", args.repeat)
    print(f"{'row':>3} {'frames':>6} {'markers':>7} {'glass':>5} | {'paper ms':>9} {'ours ms':>8} {'ratio':>7} "
          f"{'goal':>5} | {'kernel-only ms':>14} {'ratio':>7} | counts ok")
    all_ok = True
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "m.json"
        for row, (frames, markers, glass, paper_ms) in PAPER.items():
            path = ROOT / "samples" / f"table1_{row:02d}.ifc"
            ours, res = timed(path, out, True, args.repeat)
            kern, _ = timed(path, out, False, max(1, args.repeat // 3))
            m = res.map
            counts_ok = (
                sum(f.kind == "frame" for f in m.frames) == frames
                and len(m.markers) == markers
                and len({w.guid for w in m.walls}) == glass
            )
            goal = 20.0 if row >= 6 else 1.0
            ratio = paper_ms / ours
            ok = ratio >= goal
            all_ok &= ok and counts_ok
            print(f"{row:>3} {frames:>6} {markers:>7} {glass:>5} | {paper_ms:>9.2f} {ours:>8.2f} {ratio:>6.1f}x "
                  f"{'met' if ok else 'MISS':>5} | {kern:>14.2f} {paper_ms / kern:>6.1f}x | {'yes' if counts_ok else 'NO'}")
    print("all goals met" if all_ok else "some goals missed")


if __name__ == "__main__":
    main()
