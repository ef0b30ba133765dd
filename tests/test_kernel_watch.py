"""The geometry kernel watched from the compiler (bimclimb.compiler.watch): an element it
stalls or crashes on is retried by the fallback kernel or given up with a warning naming
it; the rest of the model compiles, and without a stall the results are those in-process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import ifcopenshell
import ifcopenshell.guid
import pytest

from bimclimb.compiler.classify import ElementInfo
from bimclimb.compiler.geometry import _log_reason
from bimclimb.compiler.watch import watched

ROOT = Path(__file__).resolve().parents[1]

_LOG: list[str] = []  # the fake kernel's log (each child appends to its own copy)


def _work(items, fallback):
    """A fake kernel: "hang" loops for ever (first kernel), "crash" kills its process, "dud"
    makes nothing; the others make ``name*2``; the fallback makes ``name+"!"``."""
    for name in items:
        _LOG.append(f"[error] [T1] [now] {{{name}}} {'fallback' if fallback else 'first'} was here\n")
        if name == "hang" and not fallback:
            while True:
                time.sleep(0.05)
        if name == "crash":
            os._exit(3)
        if name == "dud":
            continue
        yield name, name + "!" if fallback else name * 2


def _log():
    return "".join(_LOG)


def test_without_a_stall_the_records_are_the_in_process_ones_in_order():
    items = ["a", "b", "dud", "c"]
    records, log, given_up = watched(_work, items, str, 5.0, _log)
    assert records == list(_work(items, False)) == [("a", "aa"), ("b", "bb"), ("c", "cc")]
    assert given_up == {}
    assert log.count("first was here") == 4  # the child's log came back
    _LOG.clear()


def test_a_stalled_item_goes_to_the_fallback_and_the_others_are_done():
    t0 = time.perf_counter()
    records, log, given_up = watched(_work, ["a", "hang", "b", "c"], str, 0.5, _log)
    assert time.perf_counter() - t0 < 10
    assert sorted(records) == [("a", "aa"), ("b", "bb"), ("c", "cc"), ("hang", "hang!")]
    assert given_up == {"hang": ("the geometry kernel did not finish it within 0.5 s", None)}
    assert "fallback was here" in log


def test_a_crash_is_given_up_with_its_reason_and_the_rest_survives():
    records, _, given_up = watched(_work, ["a", "crash", "b"], str, 5.0, _log)
    assert sorted(records) == [("a", "aa"), ("b", "bb")]
    assert given_up == {"crash": ("the geometry kernel crashed on it", "the geometry kernel crashed on it")}


def test_no_timeout_runs_in_process():
    _LOG.clear()
    records, log, given_up = watched(_work, ["a", "b"], str, None, _log)
    assert records == [("a", "aa"), ("b", "bb")] and given_up == {}
    assert len(_LOG) == 2 and log == "".join(_LOG)  # this process's log
    _LOG.clear()


def test_log_reason_takes_the_most_severe_entry_naming_the_element_or_its_items():
    e = ElementInfo(step_id=149, guid="0rBru4syGxGOZb$M8kVJuS", ifc_class="IfcBuildingElementProxy", name=None, storey=None)
    log = "\n".join([
        "[notice] [SYS027] [t] Created 1 tasks for 1 products",
        "[warning] [GEO031] [t] {0rBru4syGxGOZb$M8kVJuS} No material and surface styles for:",
        "#149=IfcBuildingElementProxy('0rBru4syGxGOZb$M8kVJuS',$,$,$,$,#1,#2,$,$)",
        "[error] [GEO326] [t] Failed to convert:",
        "#7001=IfcRightCircularCone(#7002,1.,2.)",  # another element's item
        "[error] [GEO326] [t] Failed to convert:",
        "#5001=IfcRightCircularCone(#5002,500.,150.)",
    ])
    assert _log_reason(log, e, {5001, 5002, 5038}) == "Failed to convert: #5001=IfcRightCircularCone(#5002,500.,150.) (GEO326)"
    # without the item ids only the warning names it; a notice is never a reason
    assert _log_reason(log, e) == ("No material and surface styles for: "
                                   "#149=IfcBuildingElementProxy('0rBru4syGxGOZb$M8kVJuS',$,$,$,$,#1,#2,$,$) (GEO031)")
    assert _log_reason("[notice] [SYS027] [t] {0rBru4syGxGOZb$M8kVJuS} done", e) is None


def _sheet_on_a_half_ellipse(src: Path, out: Path) -> str:
    """``src`` plus a proxy whose body is an open half-ellipse extruded into a surface (the
    shape ifcopenshell 0.9's hybrid kernel loops on for ever); its GlobalId."""
    f = ifcopenshell.open(str(src))
    ctx = next(r.ContextOfItems for r in f.by_type("IfcShapeRepresentation") if r.RepresentationIdentifier == "Body")
    storey = f.by_type("IfcBuildingStorey")[0]
    def pt(*c):
        return f.createIfcCartesianPoint(c)

    def d(*c):
        return f.createIfcDirection(c)

    ellipse = f.createIfcEllipse(f.createIfcAxis2Placement2D(pt(0.0, 0.0), d(1.0, 0.0)), 50.0, 25.0)
    curve = f.createIfcTrimmedCurve(ellipse, (f.create_entity("IfcParameterValue", 0.0),),
                                    (f.create_entity("IfcParameterValue", 180.0),), True, "PARAMETER")
    surface = f.createIfcSurfaceOfLinearExtrusion(
        f.createIfcArbitraryOpenProfileDef("CURVE", None, curve),
        f.createIfcAxis2Placement3D(pt(0.0, 0.0, 0.0), d(0.0, 0.0, 1.0), d(1.0, 0.0, 0.0)), d(0.0, 0.0, 1.0), 100.0)
    rep = f.createIfcShapeRepresentation(ctx, "Body", "GeometricSet", (f.createIfcGeometricSet((surface,)),))
    proxy = f.createIfcBuildingElementProxy(
        ifcopenshell.guid.new(), None, "half-ellipse sheet", None, None,
        f.createIfcLocalPlacement(storey.ObjectPlacement, f.createIfcAxis2Placement3D(pt(1000.0, 0.0, 0.0), None, None)),
        f.createIfcProductDefinitionShape(None, None, (rep,)))
    f.createIfcRelContainedInSpatialStructure(ifcopenshell.guid.new(), None, None, None, (proxy,), storey)
    f.write(str(out))
    return proxy.GlobalId


def test_compile_of_a_model_with_an_element_the_kernel_loops_on_finishes(tmp_path):
    """Seen on a public IfcOpenShell test file: the compile never ended.  Now it does, in a
    fresh process as users run it, and the element is meshed or named in a warning."""
    src = tmp_path / "sheet.ifc"
    guid = _sheet_on_a_half_ellipse(ROOT / "samples" / "table1_01.ifc", src)
    out, report = tmp_path / "m.json", tmp_path / "r.json"
    cmd = [str(Path(sys.executable).with_name("bimclimb")), "compile", str(src), "-o", str(out), "--report", str(report),
           "--allow-empty", "--kernel-timeout", "1.5", "-q"]
    t0 = time.perf_counter()
    try:
        subprocess.run(cmd, check=True, timeout=120, capture_output=True, text=True)
    except subprocess.TimeoutExpired:
        pytest.fail("the compile did not finish")
    assert time.perf_counter() - t0 < 60
    r = json.loads(report.read_text())
    m = json.loads(out.read_text())
    assert sum(f["kind"] == "frame" for f in m["frames"]) == 18  # the sample's members all there
    ours = [w for w in r["warnings"] if w["guid"] == guid]
    meshed = any(f["guid"] == guid for f in m["frames"])
    assert meshed or (len(ours) == 1 and ours[0]["code"] == "geometry-failed"
                      and "did not finish it within 1.5 s" in ours[0]["message"]), (ours, meshed)
