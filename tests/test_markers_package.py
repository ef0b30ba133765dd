"""The bimclimb.markers package: same bytes as before the split, one row order for the PDF and
the CSV, counts in words ("1 marker", "3 pages")."""

from __future__ import annotations

import csv
import hashlib
import importlib.metadata
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from bimclimb.cli import main
from bimclimb.report import plural
from conftest import SAMPLES

FACADE = SAMPLES / "facade_ifc4_mm.ifc"

# sha256 of the outputs of `make`-free CLI runs on the facade sample.  The map and the placed
# IFC were recorded with the code before bimclimb/place.py and sheets.py were split into
# bimclimb/markers/ (commit 2230c14); the PDF and the CSV after the CSV took the PDF's row
# order; the map again when map 1.1.0 added hulls and cylinder decompositions, and when prism
# covers became strips of discs measured by their union.  The bytes depend on the writers' versions, recorded here with them.
GOLDEN_VERSIONS = {"fpdf2": "2.9.0", "ifcopenshell": "0.9.0.post1"}
GOLDEN = {
    "map": "4c299f8de701f427c2ada5f6f9dc03c4a746f6a96f424dd84f84bb960ab07675",  # map 1.1.0, prism covers by strips of discs
    "pdf": "a3c763622bad0ee0ed1cd49745937d915232574ef28eee7b046de9c96e1b3b67",
    "csv": "fb2a5742d27e8350ac58a6a9960ac7dea0d73bff079f78562fa0319955a7d86a",
    "ifc": "1d97b7e9edda4aa4aecab428908f5a1be69aa16a3aea6605a5e358bb4d9c4f24",
}


def _run(*args, env=None):
    res = CliRunner().invoke(main, [str(a) for a in args], env=env)
    assert res.exit_code == 0, res.output
    return res


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("golden")
    out = {"map": d / "f.map.json", "pdf": d / "f.pdf", "csv": d / "f.csv", "ifc": d / "f.markers.ifc"}
    _run("compile", FACADE, "-o", out["map"], "-q")
    out["print_log"] = _run("markers", out["map"], "--print", "-o", out["pdf"], "--csv", out["csv"]).output
    _run("markers", "place", FACADE, "-o", out["ifc"], "--dictionary", "DICT_4X4_100", "--per-panel", "2", "-q",
         env={"SOURCE_DATE_EPOCH": "1000000000"})
    return out


def test_outputs_are_the_bytes_recorded(outputs):
    versions = {p: importlib.metadata.version(p) for p in GOLDEN_VERSIONS}
    if versions != GOLDEN_VERSIONS:
        pytest.skip(f"golden bytes were recorded with {GOLDEN_VERSIONS}, not {versions}")
    got = {k: hashlib.sha256(outputs[k].read_bytes()).hexdigest() for k in GOLDEN}
    assert got == GOLDEN


def test_csv_rows_come_in_the_pdfs_order(outputs):
    exe = shutil.which("pdftotext")
    if exe is None:
        pytest.fail("pdftotext not found: `make test` installs it (scripts/system-deps.sh, poppler-utils)")
    text = subprocess.run([exe, "-raw", str(outputs["pdf"]), "-"], check=True, capture_output=True, text=True).stdout
    printed = re.findall(r"^id (\d+) +\u00b7 +(DICT_\w+) +\u00b7 +[\d.]+ mm$", text, flags=re.M)
    with outputs["csv"].open(newline="") as fh:
        rows = [(r["id"], r["dictionary"]) for r in csv.DictReader(fh)]
    assert len(rows) == 11  # the facade sample's markers
    assert printed == rows


def test_summaries_count_in_words(outputs, tmp_path):
    assert "11 markers on 4 A4 pages" in outputs["print_log"]
    assert "(s)" not in outputs["print_log"]
    res = _run("markers", outputs["map"], "--print", "-o", tmp_path / "one.pdf", "--ids", "3")
    assert ": 1 marker on 1 A4 page\n" in res.output
    res = _run("compile", FACADE, "-o", tmp_path / "m.json")
    assert "25 walls (25 panels), 11 markers, 53 frames, 2 envelopes; 0 skipped, 7 elements ignored" in res.output
    res = _run("compile", SAMPLES / "table1_04.ifc", "-o", tmp_path / "t.json")  # Table I row 4: 1 glass, 1 marker
    assert "1 wall (1 panel), 1 marker, 28 frames, " in res.output


def test_plural():
    assert [plural(n, "marker") for n in (0, 1, 2)] == ["0 markers", "1 marker", "2 markers"]
    assert plural(1, "A4 page") == "1 A4 page" and plural(3, "A4 page") == "3 A4 pages"
    assert plural(2, "frame/envelope", "frames/envelopes") == "2 frames/envelopes"


ROOT = Path(__file__).resolve().parents[1]


def _sources():
    for folder in ("bimclimb", "tests", "examples", "bench"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            yield path, path.read_text(encoding="utf-8")


def test_one_home_for_the_aruco_conventions():
    """Only bimclimb/aruco.py asks OpenCV for dictionaries and marker images; nothing
    imports the pre-split modules; the layout does not come from the PDF module."""
    offenders = []
    for path, text in _sources():
        rel = path.relative_to(ROOT).as_posix()
        if rel.startswith("bimclimb/") and rel != "bimclimb/aruco.py":
            for call in ("generateImageMarker", "getPredefinedDictionary", "bytesList"):
                if call in text.replace(f"``cv2.aruco.{call}``", ""):
                    offenders.append(f"{rel}: {call}")
        if re.search(r"(from|import) (bimclimb|\.+)\.?(sheets|place|markers_dict)\b(?!_)", text):
            offenders.append(f"{rel}: imports a pre-split module")
        if rel.startswith("bimclimb/markers/") and rel != "bimclimb/markers/sheets_pdf.py" and "sheets_pdf" in text \
                and rel != "bimclimb/markers/__init__.py":
            offenders.append(f"{rel}: imports the PDF module")
    assert offenders == []


def test_the_layout_does_not_load_the_pdf_writer():
    code = ("import sys, bimclimb.markers.layout, bimclimb.markers.csv_table; "
            "print(sorted(m for m in sys.modules if m.startswith(('fpdf', 'bimclimb.markers.sheets_pdf'))))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert out.strip() == "[]"
