"""Exports that tessellate everything (IFC4 reference view: IfcPolygonalFaceSet /
IfcTriangulatedFaceSet; IFC2X3: IfcFacetedBrep) compile to the same map as the extrusions
they stand for: the compiler reads geometry, not the exporter's modelling choices."""

from __future__ import annotations

import ifcopenshell
import ifcopenshell.api.geometry
import numpy as np
import pytest

from bimclimb.compiler.classify import classify
from bimclimb.compiler.geometry import mesh_elements
from bimclimb.compiler.load import load_model
from bimclimb.compiler.pipeline import compile_model
from bimclimb.rules import Rules
from conftest import SAMPLES
from test_compile_samples import TOL, same_cycle, truth_of


@pytest.mark.parametrize("name", ["facade_ifc4_mm.ifc", "facade_ifc2x3_m.ifc"])
def test_tessellated_model_matches_truth(name, tmp_path):
    model = load_model(SAMPLES / name)
    f = model.file
    cls = classify(model, Rules())
    elements = cls.panels + tuple(m.info for m in cls.markers) + cls.frames
    meshes, issues = mesh_elements(f, elements, model.unit_scale)
    assert not issues
    body = next(c for c in f.by_type("IfcGeometricRepresentationSubContext") if c.ContextIdentifier == "Body")
    for e in elements:
        mesh = meshes[e.guid]
        product = f.by_id(e.step_id)
        # the kernel's local frame is the object placement: keep the placement, swap the body
        assert np.abs(mesh.matrix - mesh.placement).max() < 1e-9
        rep = ifcopenshell.api.geometry.add_mesh_representation(
            f, context=body, vertices=[mesh.local.tolist()], faces=[mesh.faces.tolist()],
            unit_scale=model.unit_scale, force_faceted_brep=f.schema == "IFC2X3",
        )
        product.Representation = f.createIfcProductDefinitionShape(None, None, [rep])
    path = tmp_path / name
    f.write(str(path))
    kinds = {i.is_a() for p in f.by_type("IfcPlate") for r in p.Representation.Representations for i in r.Items}
    assert kinds <= {"IfcPolygonalFaceSet", "IfcFacetedBrep"} and kinds
    truth = truth_of(name)
    m = compile_model(path).map
    walls = {w.guid: w for w in m.walls}
    for t in truth["walls"]:
        w = walls[t["guid"]]
        assert same_cycle(np.array(w.polygon), np.array(t["polygon"]), TOL), t["guid"]
        assert np.abs(np.array(w.normal) - t["normal"]).max() < TOL and w.side == t["side"]
    markers = {mk.guid: mk for mk in m.markers}
    for t in truth["markers"]:
        mk = markers[t["guid"]]
        assert (mk.id, mk.dictionary) == (t["id"], t["dictionary"])
        assert np.abs(np.array(mk.corners) - t["corners"]).max() < TOL
        assert np.abs(np.array(mk.T_world_marker) - np.array(t["T_world_marker"])).max() < TOL
    frames = {x.guid: x for x in m.frames}
    for t in truth["frames"]:
        x = frames[t["guid"]]
        assert x.exact and abs(x.radius - t["radius"]) < TOL, t["guid"]
        assert np.abs(np.array(sorted([x.p0, x.p1])) - np.array(sorted([t["p0"], t["p1"]]))).max() < TOL
