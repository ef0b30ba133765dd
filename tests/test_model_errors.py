"""Models that break a convention: one-line errors naming the GlobalId, exit 1, no map;
elements whose geometry fails: a warning, the element skipped and listed, the rest compiled."""

from __future__ import annotations

import json

import ifcopenshell.util.element as uel
import pytest
from click.testing import CliRunner

from bimclimb.cli import main
from bimclimb.samplegen import build_facade_model


@pytest.fixture()
def facade():
    f, truth = build_facade_model("IFC4", "mm")
    return f, truth


def markers_of(f):
    out = []
    for el in f.by_type("IfcElement"):
        for pset, props in uel.get_psets(el).items():
            if "MarkerId" in props:
                out.append((el, pset, props))
    return sorted(out, key=lambda x: x[0].GlobalId)


def set_prop(f, el, name, value_entity):
    for rel in el.IsDefinedBy:
        if rel.is_a("IfcRelDefinesByProperties"):
            for p in getattr(rel.RelatingPropertyDefinition, "HasProperties", []) or []:
                if p.Name == name:
                    p.NominalValue = value_entity
                    return
    raise AssertionError(f"{el.GlobalId} has no {name}")


def compile_file(f, tmp_path, *args):
    model = tmp_path / "model.ifc"
    f.write(str(model))
    out = tmp_path / "model.map.json"
    res = CliRunner().invoke(main, ["compile", str(model), "-o", str(out), *args])
    return res, out


def assert_error(res, out, *needles):
    assert res.exit_code == 1, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("bimclimb: error: "), res.output
    for n in needles:
        assert n in lines[0], lines[0]
    assert not out.exists()


def test_duplicate_marker_ids(facade, tmp_path):
    f, _ = facade
    ms = [m for m in markers_of(f) if m[2].get("Dictionary", "DICT_4X4_50") == "DICT_4X4_50"]
    (a, _, pa), (b, _, _) = ms[0], ms[1]
    set_prop(f, b, "MarkerId", f.createIfcInteger(pa["MarkerId"]))
    res, out = compile_file(f, tmp_path)
    assert_error(res, out, a.GlobalId, b.GlobalId, f"share id {pa['MarkerId']}")


def test_id_outside_dictionary(facade, tmp_path):
    f, _ = facade
    el, _, props = markers_of(f)[0]
    set_prop(f, el, "MarkerId", f.createIfcInteger(5000))
    res, out = compile_file(f, tmp_path)
    assert_error(res, out, el.GlobalId, "id 5000 outside")


def test_unknown_dictionary(facade, tmp_path):
    f, _ = facade
    el = next(e for e, _, p in markers_of(f) if "Dictionary" in p)
    set_prop(f, el, "Dictionary", f.createIfcLabel("DICT_9X9_7"))
    res, out = compile_file(f, tmp_path)
    assert_error(res, out, el.GlobalId, "unknown dictionary", "DICT_4X4_50")


def test_marker_id_not_an_integer(facade, tmp_path):
    f, _ = facade
    el, _, _ = markers_of(f)[0]
    set_prop(f, el, "MarkerId", f.createIfcLabel("seven"))
    res, out = compile_file(f, tmp_path)
    assert_error(res, out, el.GlobalId, "not an integer")


def test_marker_on_no_panel(facade, tmp_path):
    f, _ = facade
    el, _, _ = markers_of(f)[0]
    # lift the marker 0.5 m off its glass along its own normal (local Z)
    rel = el.ObjectPlacement.RelativePlacement
    loc = list(rel.Location.Coordinates)
    z = list(rel.Axis.DirectionRatios) if rel.Axis is not None else [0.0, 0.0, 1.0]
    rel.Location = f.createIfcCartesianPoint([c + 500.0 * d for c, d in zip(loc, z)])
    res, out = compile_file(f, tmp_path)
    assert_error(res, out, el.GlobalId, "lies on no climbable panel")


def test_marker_not_square(facade, tmp_path):
    f, _ = facade
    el, _, _ = markers_of(f)[0]
    solid = el.Representation.Representations[0].Items[0]
    solid.SweptArea = f.createIfcRectangleProfileDef("AREA", None, None, solid.SweptArea.XDim * 1.5, solid.SweptArea.YDim)
    res, out = compile_file(f, tmp_path)
    assert_error(res, out, el.GlobalId, "not a square")


def test_failing_geometry_is_a_warning(facade, tmp_path):
    f, truth = facade
    member = next(e for e in f.by_type("IfcMember"))
    solid = member.Representation.Representations[0].Items[0]
    # an extrusion the kernel cannot sweep: a zero direction
    solid.ExtrudedDirection = f.createIfcDirection([0.0, 0.0, 0.0])
    report = tmp_path / "report.json"
    res, out = compile_file(f, tmp_path, "--report", str(report), "-q")
    assert res.exit_code == 0, res.output
    r = json.loads(report.read_text())
    skipped = [w for w in r["warnings"] if w["guid"] == member.GlobalId]
    assert skipped and skipped[0]["code"] == "geometry-failed"
    assert "Polyhedron not valid" in skipped[0]["message"] and "2026" not in skipped[0]["message"]
    assert r["counts"]["skipped"] == 1
    m = json.loads(out.read_text())
    assert member.GlobalId not in {fr["guid"] for fr in m["frames"]}
    assert len(m["frames"]) == truth["counts"]["frames"] + truth["counts"]["envelopes"] - 1
    assert len(m["walls"]) == truth["counts"]["walls"] and len(m["markers"]) == truth["counts"]["markers"]


def test_panel_that_is_not_thin_is_reported(facade, tmp_path):
    f, truth = facade
    plate = next(e for e in f.by_type("IfcPlate"))
    solid = plate.Representation.Representations[0].Items[0]
    # a cube: no pair of large opposite faces
    solid.SweptArea = f.createIfcRectangleProfileDef("AREA", None, None, 500.0, 500.0)
    solid.Depth = 500.0
    # it may carry markers: drop them so only the panel's own problem remains
    for el, _, _ in markers_of(f):
        if any(plate.GlobalId == t["wall_guid"] for t in truth["markers"] if t["guid"] == el.GlobalId):
            f.remove(el)
    report = tmp_path / "report.json"
    res, out = compile_file(f, tmp_path, "--report", str(report), "-q")
    assert res.exit_code == 0, res.output
    r = json.loads(report.read_text())
    (w,) = [w for w in r["warnings"] if w["guid"] == plate.GlobalId]
    assert w["code"] == "not-thin-solid" and "thin solid" in w["message"]
    assert plate.GlobalId not in {x["guid"] for x in json.loads(out.read_text())["walls"]}
