"""The numbered examples run and give what they print (they are documentation that runs)."""

from __future__ import annotations

import importlib.util

from conftest import ROOT


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_01_compile_and_inspect():
    assert load("01_compile_and_inspect").main() == {"walls": 25, "markers": 11, "frames": 55}


def test_02_render_and_localize():
    assert load("02_render_and_localize").main() < 1.0  # millimetres


def test_03_marker_sheets(tmp_path):
    pdf = load("03_marker_sheets").main(tmp_path)
    assert pdf.read_bytes().startswith(b"%PDF") and (tmp_path / "placement.csv").read_text().count("\n") == 12
