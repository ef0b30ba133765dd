"""Compile time of seed 000's Table I models beside the paper's Revit plug-in.

Two sets of models with the paper's counts of frames, markers and glass:

- ``samples``: the bundled samples (samples/table1_NN.ifc), kind to the per-shape caches
  (a few profiles and shapes shared by every member);
- ``exporter``: the same models rewritten as exporters write them
  (:func:`bimclimb.samplegen.exporter.exporter_like`: one placement and one profile per
  element, polylines, varied lengths, types through IfcMappedItem), generated here.

Per row: the per-shape cache hit rate (``hits``: 1 - distinct shapes / elements) and the
profile cache's (``prof``: profile entities whose numbers an earlier one had); warm time (in-process
``compile_model`` + writing the map, best of ``--repeat`` after one warm-up) beside the
paper's milliseconds; the same with the fast path off (every element meshed by the kernel,
the same number of repeats); and the cold time (a fresh ``bimclimb compile`` process, wall
clock, imports included, best of ``--cold`` runs).  The paper's figures are single numbers
from its Table I.

Also per row: the read pass (``bench/facade.read_pass``: open the file and read every
element's placement and body, each entity once, every attribute: what any compiler through
ifcopenshell must do), best of ``--repeat``, and compile / read pass; a goal whose time is
below the read pass is marked so.

Goals (each printed MET or MISSED; the exit status is 1 when one is missed):
- samples: warm faster than the paper on every row, >= 20x on rows 6-11 (where they were);
- exporter: warm >= 2x faster than the paper on every row, >= 30x on rows 6-11;
- cold compile of every row (each a small model: at most 1,700 elements) under 1 s.

    python bench/compile.py [--repeat 7] [--cold 3] [--sets samples,exporter]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bimclimb.compiler.pipeline import compile_model  # noqa: E402
from bimclimb.io import write_map  # noqa: E402

sys.path.insert(0, str(ROOT / "bench"))
from facade import read_pass  # noqa: E402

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
GOALS = {"samples": (1.0, 20.0), "exporter": (2.0, 30.0)}  # (every row, rows 6-11)
COLD_GOAL_S = 1.0
BIMCLIMB = Path(sys.executable).with_name("bimclimb")


def warm(path: Path, out: Path, fast: bool, repeat: int) -> tuple[float, object]:
    best = float("inf")
    result = None
    compile_model(path, allow_empty=True, fast_path=fast)  # warm-up (imports, caches)
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = compile_model(path, allow_empty=True, fast_path=fast, start_time=t0)
        write_map(out, result.map)
        best = min(best, time.perf_counter() - t0)
    return best * 1000.0, result


def cold(path: Path, out: Path, repeat: int) -> float:
    """Best wall clock of a fresh ``bimclimb compile`` process (ms)."""
    best = float("inf")
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([str(BIMCLIMB), "compile", str(path), "-o", str(out), "--allow-empty", "-q"],
                       check=True, env=env, stdout=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best * 1000.0


def hit_rate(path: Path) -> float:
    """Share of selected elements whose shape (profile, depth or mesh) an earlier element
    already had: what the per-shape caches can save."""
    from bimclimb.compiler.classify import classify
    from bimclimb.compiler.geometry import element_shapes
    from bimclimb.compiler.load import load_model
    from bimclimb.rules import Rules

    model = load_model(path)
    cls = classify(model, Rules())
    shapes, _ = element_shapes(model.file, cls.selected, model.unit_scale)
    keys = [s.key for s in shapes.values()]
    return 1.0 - len(set(keys)) / len(keys) if keys else 0.0


def profile_hit_rate(path: Path) -> float:
    """Share of the prisms' profile entities whose numbers an earlier profile already had
    (the fast path's profile cache keyed on content, not entity)."""
    from bimclimb.compiler.classify import classify
    from bimclimb.compiler.extrusions import PrismReader
    from bimclimb.compiler.load import load_model
    from bimclimb.rules import Rules

    model = load_model(path)
    reader = PrismReader(model.file, model.unit_scale)
    for e in classify(model, Rules()).selected:
        try:
            reader(model.file.by_id(e.step_id))
        except Exception:
            continue
    return reader.content_hits / len(reader.profiles) if reader.profiles else 0.0


def model_path(kind: str, row: int, tmp: Path) -> Path:
    if kind == "samples":
        return ROOT / "samples" / f"table1_{row:02d}.ifc"
    from bimclimb.samplegen import build_table1_model
    from bimclimb.samplegen.exporter import exporter_like

    f, _ = build_table1_model(row)
    exporter_like(f, seed=row)
    path = tmp / f"table1_{row:02d}_exporter.ifc"
    f.write(str(path))
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--cold", type=int, default=3)
    ap.add_argument("--sets", default="samples,exporter")
    ap.add_argument("--rows", default=",".join(str(r) for r in PAPER))
    args = ap.parse_args()
    rows = [int(r) for r in args.rows.split(",")]
    misses: list[str] = []
    print(f"Table I (seed 000): warm = in-process best of {args.repeat} (kernel-only: the same), "
          f"cold = fresh `bimclimb compile` process, best of {args.cold}; shared machine: figures are noisy")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        out = tmp / "m.json"
        for kind in args.sets.split(","):
            every, high = GOALS[kind]
            print(f"\n[{kind}] goals: >= {every:g}x the paper on every row, >= {high:g}x on rows 6-11")
            print(f"{'row':>3} {'frames':>6} {'mark':>4} {'glass':>5} {'hits':>5} {'prof':>5} | {'paper ms':>8} {'warm ms':>8} "
                  f"{'ratio':>7} {'goal':>6} | {'read ms':>8} {'/read':>6} | {'kernel ms':>9} {'ratio':>6} | {'cold ms':>8} | counts")
            colds: list[float] = []
            for row in rows:
                frames, markers, glass, paper_ms = PAPER[row]
                path = model_path(kind, row, tmp)
                ours, res = warm(path, out, True, args.repeat)
                kern, _ = warm(path, out, False, args.repeat)
                read_ms = 1000.0 * min(read_pass(path) for _ in range(args.repeat))
                cold_ms = cold(path, out, args.cold)
                m = res.map
                counts_ok = (
                    sum(f.kind == "frame" for f in m.frames) == frames
                    and len(m.markers) == markers
                    and len({w.guid for w in m.walls}) == glass
                )
                goal = high if row >= 6 else every
                ratio = paper_ms / ours
                ok = ratio >= goal and counts_ok
                # a goal below the read pass (open the file, read every element's placement and
                # body) cannot be met through ifcopenshell's Python access on this machine
                floor = paper_ms / goal < read_ms
                if not ok:
                    why = f"{ratio:.1f}x < {goal:g}x" + (f" (goal {paper_ms / goal:.1f} ms < read pass {read_ms:.1f} ms)" if floor else "")
                    misses.append(f"{kind} row {row}: {why}" if counts_ok else f"{kind} row {row}: counts")
                print(f"{row:>3} {frames:>6} {markers:>4} {glass:>5} {hit_rate(path):>5.0%} {profile_hit_rate(path):>5.0%} | "
                      f"{paper_ms:>8.2f} {ours:>8.2f} "
                      f"{ratio:>6.1f}x {'MET' if ok else 'MISSED':>6} | {read_ms:>8.2f} {ours / read_ms:>5.1f}x | "
                      f"{kern:>9.2f} {paper_ms / kern:>5.1f}x | {cold_ms:>8.1f} | {'ok' if counts_ok else 'WRONG'}"
                      + ("  (goal below the read pass)" if floor else ""))
                if cold_ms / 1000.0 >= COLD_GOAL_S:
                    misses.append(f"{kind} row {row}: cold {cold_ms / 1000:.2f} s >= {COLD_GOAL_S:g} s")
                colds.append(cold_ms)
            worst = max(colds)
            print(f"cold compile of every row (each a small model): worst {worst / 1000:.2f} s, goal < {COLD_GOAL_S:g} s: "
                  f"{'MET' if worst / 1000.0 < COLD_GOAL_S else 'MISSED'}")
    print("\nall goals MET" if not misses else "\nMISSED: " + "; ".join(misses))
    return 1 if misses else 0


if __name__ == "__main__":
    sys.exit(main())
