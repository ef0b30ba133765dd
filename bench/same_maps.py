"""Byte-identical maps against another checkout: the check a speed change must pass.

Compiles every model below with this checkout's code and with a reference checkout's (its own
``.venv``), one job each, and compares the map JSON text and the report's warnings byte for
byte (errors: their one-line text):

- ``samples/*.ifc`` and every ``../shared/data/ifc/*.ifc`` (the real exports);
- the Table I rows 1-11 and a 2,000-element façade as exporters write them
  (:func:`bimclimb.samplegen.exporter.exporter_like`, as ``bench/compile.py`` and
  ``bench/facade.py`` do), plus the façade as generated; written once, by this checkout,
  so both sides read the same files.

Exit status 1 when any output differs or is missing on one side.

    python bench/same_maps.py --reference ../main [--keep DIR] [--skip tekla]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# run by both interpreters: compile every model named on stdin into the folder argv[1]
_COMPILE = r'''
import json, sys
from pathlib import Path
from bimclimb.compiler.pipeline import compile_model
from bimclimb.errors import BimclimbError
out = Path(sys.argv[1])
for line in sys.stdin:
    name, path = line.rstrip("\n").split("\t")
    try:
        r = compile_model(path, allow_empty=True, jobs=1)
        (out / (name + ".map.json")).write_text(r.map.to_json(), encoding="utf-8")
        warnings = [[w.guid, w.ifc_class, w.code, w.message] for w in r.report.warnings]
        (out / (name + ".warnings.json")).write_text(json.dumps(warnings, indent=0), encoding="utf-8")
    except BimclimbError as exc:
        (out / (name + ".error.txt")).write_text(str(exc), encoding="utf-8")
    print(name, flush=True)
'''


def write_models(folder: Path) -> list[Path]:
    """The exporter-form Table I rows and the 2,000-element façades, written into ``folder``."""
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "bench"))
    from compile import PAPER, model_path

    from bimclimb.samplegen import build_facade
    from bimclimb.samplegen.exporter import exporter_like

    paths = [model_path("exporter", row, folder) for row in PAPER]
    for kind in ("exporter", "samples"):
        f = build_facade(2000)
        if kind == "exporter":
            exporter_like(f, seed=2000)
        paths.append(folder / f"facade_{kind}_2000.ifc")
        f.write(str(paths[-1]))
    return paths


def compile_all(python: str, cwd: Path, models: list[tuple[str, Path]], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    stdin = "".join(f"{name}\t{path}\n" for name, path in models)
    subprocess.run([python, "-c", _COMPILE, str(out)], input=stdin, text=True, cwd=cwd, check=True,
                   stdout=subprocess.DEVNULL)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", type=Path, required=True, help="the other checkout (with its .venv)")
    ap.add_argument("--reference-python", help="its interpreter (default: REFERENCE/.venv/bin/python)")
    ap.add_argument("--keep", type=Path, help="write models and maps here (default: a temporary folder)")
    ap.add_argument("--skip", default="", help="comma-separated substrings of model names to leave out")
    args = ap.parse_args()
    ref = args.reference.resolve()
    ref_python = args.reference_python or str(ref / ".venv" / "bin" / "python")
    skip = [s for s in args.skip.split(",") if s]
    with tempfile.TemporaryDirectory() as tmp_name:
        work = args.keep.resolve() if args.keep else Path(tmp_name)
        (work / "models").mkdir(parents=True, exist_ok=True)
        inputs = sorted((ROOT / "samples").glob("*.ifc")) + sorted((ROOT.parent / "shared" / "data" / "ifc").glob("*.ifc"))
        inputs += write_models(work / "models")
        models = [(f"{p.parent.name}__{p.stem}", p.resolve()) for p in inputs]
        models = [(n, p) for n, p in models if not any(s in n for s in skip)]
        compile_all(ref_python, ref, models, work / "reference")
        compile_all(sys.executable, ROOT, models, work / "ours")
        names = sorted({p.name for side in ("reference", "ours") for p in (work / side).iterdir()})
        bad = 0
        for name in names:
            a, b = work / "reference" / name, work / "ours" / name
            if not a.exists() or not b.exists():
                print(f"MISSING {name} ({'ours' if a.exists() else 'reference'} lacks it)")
                bad += 1
            elif a.read_bytes() != b.read_bytes():
                print(f"DIFFERS {name}")
                bad += 1
        maps = sum(1 for n in names if n.endswith(".map.json"))
        print(json.dumps({"models": len(models), "maps": maps, "files": len(names), "differ": bad}))
        print("all byte-identical" if not bad else f"{bad} outputs differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
