"""Classification rules: a TOML file and flags override the defaults by class, predefined
type or property value; names never decide."""

from __future__ import annotations

import json

import ifcopenshell
import ifcopenshell.util.element
import ifcopenshell.util.selector as sel
from click.testing import CliRunner

from bimclimb.cli import main
from bimclimb.compiler.pipeline import compile_model
from bimclimb.rules import Rule, Rules, load_rules
from conftest import SAMPLES

FACADE = SAMPLES / "facade_ifc4_mm.ifc"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def guids(query: str) -> set[str]:
    return {e.GlobalId for e in sel.filter_elements(ifcopenshell.open(str(FACADE)), query)}


def test_defaults_follow_conventions():
    r = Rules()
    assert r.panel_containers == ["IfcCurtainWall"]
    assert set(r.frame_classes) == {"IfcMember", "IfcBeam", "IfcColumn"}
    assert r.marker_property == "MarkerId"


def test_rules_file_by_predefined_type_class_and_property(tmp_path):
    rules = tmp_path / "rules.toml"
    rules.write_text(
        "\n".join(
            [
                'envelope_classes = ["IfcRailing"]',  # proxies without MarkerId no longer enveloped
                "[[rule]]",
                'select = "IfcMember, PredefinedType=MULLION"',
                'role = "ignore"',
                "[[rule]]",
                'select = "IfcSlab"',
                'role = "envelope"',
            ]
        )
    )
    out = tmp_path / "m.json"
    res = run("compile", FACADE, "-o", out, "--rules", rules, "-q")
    assert res.exit_code == 0, res.output
    m = json.loads(out.read_text())
    in_map = {f["guid"]: f for f in m["frames"]}
    mullions = guids("IfcMember, PredefinedType=MULLION")
    assert mullions and not mullions & set(in_map)
    (slab,) = guids("IfcSlab")
    assert in_map[slab]["kind"] == "envelope"
    proxies = guids("IfcBuildingElementProxy") - {mk["guid"] for mk in m["markers"]}
    assert proxies and not proxies & set(in_map)
    assert guids("IfcMember") - mullions <= set(in_map)  # transoms stay


def test_flags_do_the_same(tmp_path):
    out = tmp_path / "m.json"
    res = run("compile", FACADE, "-o", out, "-q", "--ignore", "IfcColumn", "--envelopes", "IfcSlab")
    assert res.exit_code == 0, res.output
    m = json.loads(out.read_text())
    in_map = {f["guid"] for f in m["frames"]}
    assert not guids("IfcColumn") & in_map
    assert guids("IfcSlab") <= in_map


def test_names_do_not_classify(tmp_path):
    f = ifcopenshell.open(str(FACADE))
    for e in f.by_type("IfcPlate"):
        e.Name = "Mullion"
    for e in f.by_type("IfcMember"):
        e.Name = "Glazed panel"
    path = tmp_path / "renamed.ifc"
    f.write(str(path))
    a = compile_model(FACADE).map
    b = compile_model(path).map
    assert [w.guid for w in a.walls] == [w.guid for w in b.walls]
    assert [x.guid for x in a.frames] == [x.guid for x in b.frames]


def test_load_rules_precedence(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text('default_dictionary = "DICT_5X5_100"\n[[rule]]\nselect = "IfcWall"\nrole = "wall"\n')
    r = load_rules(p, extra=[Rule(select="IfcSlab", role="ignore")])
    assert r.default_dictionary == "DICT_5X5_100"
    assert [x.select for x in r.rule] == ["IfcWall", "IfcSlab"]


def test_nested_curtain_walls_and_plates_under_assemblies(tmp_path):
    """A curtain wall inside a curtain wall keeps its own parts; plates reached only
    through an intermediate aggregate (an IfcElementAssembly) are panels too."""
    import ifcopenshell.api

    f = ifcopenshell.open(str(FACADE))
    # (both picked before "outer" exists: its random GlobalId must not make it "other")
    inner, other = sorted(f.by_type("IfcCurtainWall"), key=lambda e: e.GlobalId)[:2]
    outer = ifcopenshell.api.root.create_entity(f, ifc_class="IfcCurtainWall", name="outer")
    ifcopenshell.api.aggregate.assign_object(f, products=[inner], relating_object=outer)
    # move two plates of another curtain wall under an assembly inside it
    plates = [p for p in ifcopenshell.util.element.get_decomposition(other) if p.is_a("IfcPlate")][:2]
    assembly = ifcopenshell.api.root.create_entity(f, ifc_class="IfcElementAssembly")
    ifcopenshell.api.aggregate.assign_object(f, products=plates, relating_object=assembly)
    ifcopenshell.api.aggregate.assign_object(f, products=[assembly], relating_object=other)
    path = tmp_path / "nested.ifc"
    f.write(str(path))
    before = compile_model(FACADE).map
    after = compile_model(path).map
    assert {w.guid for w in after.walls} == {w.guid for w in before.walls}
    by_guid = {w.guid: w for w in after.walls}
    inner_parts = {w.guid for w in before.walls if w.curtain_wall == inner.GlobalId}
    assert inner_parts and all(by_guid[g].curtain_wall == inner.GlobalId for g in inner_parts)
    assert {p.GlobalId for p in plates} <= set(by_guid)
    frames = {x.guid for x in after.frames}
    assert inner.GlobalId not in frames and outer.GlobalId not in frames
    assert assembly.GlobalId not in frames  # a grouping aggregate without a body is no frame
    report = compile_model(path).report
    assert not [w for w in report.warnings if w.guid in (assembly.GlobalId, outer.GlobalId, inner.GlobalId)]


def test_building_centre_rule_decides_the_exterior_side(tmp_path):
    """A point given as inside the building flips which face of an unmarked panel is exterior."""
    import numpy as np

    base = compile_model(FACADE).map
    w = next(x for x in base.walls if x.side == "exterior")
    c = np.array(w.polygon).mean(axis=0)
    outside = (c + 5.0 * np.array(w.normal)).tolist()  # a "building" on the exterior side
    flipped = compile_model(FACADE, Rules(building_centre=outside)).map
    (v,) = [x for x in flipped.walls if x.guid == w.guid]
    assert np.allclose(v.normal, -np.array(w.normal), atol=1e-9)
    rules = tmp_path / "r.toml"
    rules.write_text(f"building_centre = {outside}\n")
    out = tmp_path / "m.json"
    res = run("compile", FACADE, "-o", out, "--rules", rules, "-q")
    assert res.exit_code == 0, res.output
    assert next(x for x in json.loads(out.read_text())["walls"] if x["guid"] == w.guid)["normal"] == v.normal


def test_building_centre_far_outside_the_model_warns():
    """A centre 5 m off the façade is a plausible building interior (no warning); one given in
    millimetres by mistake lies kilometres away: a warning says so, and the map still compiles."""
    import numpy as np

    base = compile_model(FACADE).map
    w = next(x for x in base.walls if x.side == "exterior")
    near = (np.array(w.polygon).mean(axis=0) - 5.0 * np.array(w.normal)).tolist()
    report = compile_model(FACADE, Rules(building_centre=near)).report
    assert not [x for x in report.warnings if x.code == "building-centre-outside"]
    in_mm = (np.array(near) * 1000.0).tolist()
    res = compile_model(FACADE, Rules(building_centre=in_mm))
    (warn,) = [x for x in res.report.warnings if x.code == "building-centre-outside"]
    assert "outside the model" in warn.message and "units" in warn.message
    assert len(res.map.walls) == len(base.walls)


def test_predefined_types_as_ifcopenshell_reads_them():
    """The classifier's batch reading of predefined types agrees with
    ifcopenshell.util.element.get_predefined_type on every element of every sample."""
    _check_predefined_types(sorted(SAMPLES.glob("facade_*.ifc")))


def test_predefined_types_of_real_exports(real_dir):
    _check_predefined_types(sorted(real_dir.glob("*.ifc")))


def _check_predefined_types(paths):
    import ifcopenshell.util.element as uel

    from bimclimb.compiler.classify import _PredefinedTypes

    for path in paths:
        f = ifcopenshell.open(str(path))
        read = _PredefinedTypes(f)
        for el in f.by_type("IfcElement"):
            assert read(el) == uel.get_predefined_type(el), (path.name, el.GlobalId)
