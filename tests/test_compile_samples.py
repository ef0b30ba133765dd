"""The compiler against the sample generator's analytic ground truth (samples/*.truth.json):
wall vertices and marker corners within 1e-6 m, normals within 1e-6, T_world_marker
rotation within 1e-6 rad, exact cylinder radii within 1e-6 m, every element accounted for —
on both geometry paths (IFC extrusion parameters, and the meshing kernel)."""

from __future__ import annotations

import json

import ifcopenshell
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bimclimb.compiler.pipeline import compile_model
from bimclimb.kernels.se3 import rigid_error
from conftest import SAMPLES

TOL = 1e-6
FACADES = sorted(p.name for p in SAMPLES.glob("facade_*.ifc"))
TABLE1 = sorted(p.name for p in SAMPLES.glob("table1_*.ifc"))


def truth_of(name: str) -> dict:
    return json.loads((SAMPLES / name.replace(".ifc", ".truth.json")).read_text())


def same_cycle(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Equal as cyclic vertex sequences with the same orientation."""
    if a.shape != b.shape:
        return False
    return any(np.abs(np.roll(a, -k, axis=0) - b).max() <= tol for k in range(a.shape[0]))


_cache: dict = {}


def compiled(name: str, fast: bool):
    key = (name, fast)
    if key not in _cache:
        _cache[key] = compile_model(SAMPLES / name, allow_empty=True, fast_path=fast)
    return _cache[key]


def test_samples_exist():
    assert len(FACADES) == 6 and len(TABLE1) == 11


@pytest.mark.parametrize("fast", [True, False], ids=["params", "kernel"])
@pytest.mark.parametrize("name", FACADES)
def test_facade_matches_truth(name, fast):
    truth = truth_of(name)
    result = compiled(name, fast)
    m = result.map
    # walls
    walls = {}
    for w in m.walls:
        walls.setdefault(w.guid, []).append(w)
    assert set(walls) == {t["guid"] for t in truth["walls"]}
    for t in truth["walls"]:
        (w,) = walls[t["guid"]]
        assert same_cycle(np.array(w.polygon), np.array(t["polygon"]), TOL), t["guid"]
        assert np.abs(np.array(w.normal) - t["normal"]).max() < TOL
        assert w.side == t["side"], t["guid"]
        assert w.curtain_wall == t["curtain_wall"]
    # markers
    by_guid = {mk.guid: mk for mk in m.markers}
    assert set(by_guid) == {t["guid"] for t in truth["markers"]}
    for t in truth["markers"]:
        mk = by_guid[t["guid"]]
        assert (mk.id, mk.dictionary) == (t["id"], t["dictionary"])
        assert abs(mk.size - t["size"]) < TOL
        assert np.abs(np.array(mk.corners) - t["corners"]).max() < TOL, t["guid"]
        T, Tt = np.array(mk.T_world_marker), np.array(t["T_world_marker"])
        assert rigid_error(T) < 1e-9
        assert Rotation.from_matrix(T[:3, :3].T @ Tt[:3, :3]).magnitude() < TOL
        assert np.abs(T[:3, 3] - Tt[:3, 3]).max() < TOL
        assert mk.fit_residual < 1e-9
        assert m.walls[mk.wall_id].guid == t["wall_guid"]
        assert mk.id in m.walls[mk.wall_id].marker_ids
    # frames and envelopes
    frames = {f.guid: f for f in m.frames}
    for t in truth["frames"] + truth["envelopes"]:
        f = frames[t["guid"]]
        assert f.kind == t["kind"]
        if t.get("radius") is not None:
            assert abs(f.radius - t["radius"]) < TOL, t["guid"]
            ends = np.array(sorted([t["p0"], t["p1"]]))
            got = np.array(sorted([f.p0, f.p1]))
            assert np.abs(ends - got).max() < TOL, t["guid"]
            assert f.exact
    assert set(frames) == {t["guid"] for t in truth["frames"] + truth["envelopes"]}
    # every element accounted for: in the map, or ignored on purpose
    ignored = {t["guid"] for t in truth["ignored"]}
    in_map = set(walls) | set(by_guid) | set(frames)
    assert not ignored & in_map
    f = ifcopenshell.open(str(SAMPLES / name))
    cw = {e.GlobalId for e in f.by_type("IfcCurtainWall")}
    everything = {e.GlobalId for e in f.by_type("IfcElement") + f.by_type("IfcSpace")}
    assert everything == in_map | ignored | cw
    assert not result.report.warnings


@pytest.mark.parametrize("name", FACADES)
def test_both_geometry_paths_write_the_same_map(name):
    assert compiled(name, True).map.to_json() == compiled(name, False).map.to_json()


def test_non_prismatic_envelope_contains_its_mesh():
    from bimclimb.compiler.classify import classify
    from bimclimb.compiler.geometry import mesh_elements
    from bimclimb.compiler.load import load_model
    from bimclimb.kernels.cylinder import Cylinder, contains
    from bimclimb.rules import Rules

    name = "facade_ifc4_mm.ifc"
    truth = truth_of(name)
    railing = next(t for t in truth["envelopes"] if not t["prismatic"])
    model = load_model(SAMPLES / name)
    cls = classify(model, Rules())
    info = next(e for e in cls.envelopes if e.guid == railing["guid"])
    meshes, _ = mesh_elements(model.file, [info], model.unit_scale)
    f = next(f for f in compiled(name, True).map.frames if f.guid == railing["guid"])
    cyl = Cylinder(np.array(f.p0), np.array(f.p1), f.radius)
    v = meshes[info.guid].vertices
    assert contains(cyl, v, 1e-9).all()
    assert not f.exact
    # tight: some vertex on the surface, and both end planes touched
    axis = cyl.axis
    t = (v - cyl.p0) @ axis
    assert t.min() == pytest.approx(0, abs=1e-9) and t.max() == pytest.approx(cyl.length, abs=1e-9)


@pytest.mark.parametrize("name", TABLE1)
def test_table1_counts(name):
    truth = truth_of(name)
    m = compiled(name, True).map
    c = truth["counts"]
    assert sum(f.kind == "frame" for f in m.frames) == c["frames"]
    assert len(m.markers) == c["markers"]
    assert len({w.guid for w in m.walls}) == c["walls"]
    for t in truth["markers"]:
        mk = next(x for x in m.markers if x.guid == t["guid"])
        assert np.abs(np.array(mk.corners) - t["corners"]).max() < TOL
    radius = {t["guid"]: t["radius"] for t in truth["frames"]}
    assert all(abs(f.radius - radius[f.guid]) < TOL for f in m.frames)


def test_compiling_twice_gives_identical_bytes(tmp_path):
    from click.testing import CliRunner

    from bimclimb.cli import main

    outs = []
    for i in range(2):
        out = tmp_path / f"m{i}.json"
        res = CliRunner().invoke(main, ["compile", str(SAMPLES / "facade_ifc2x3_mm.ifc"), "-o", str(out), "-q"])
        assert res.exit_code == 0, res.output
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]


def test_units_do_not_change_the_map():
    a = compiled("facade_ifc4_mm.ifc", True).map
    b = compiled("facade_ifc4_m.ifc", True).map
    assert len(a.walls) == len(b.walls)  # GlobalIds differ between the files: compare geometry
    pa = sorted(np.round(w.polygon, 8).tolist() for w in a.walls)
    pb = sorted(np.round(w.polygon, 8).tolist() for w in b.walls)
    assert np.abs(np.array(pa) - np.array(pb)).max() < 1e-8
    ca = sorted((mk.dictionary, mk.id, np.round(mk.corners, 8).tolist()) for mk in a.markers)
    cb = sorted((mk.dictionary, mk.id, np.round(mk.corners, 8).tolist()) for mk in b.markers)
    assert [c[:2] for c in ca] == [c[:2] for c in cb]
    assert np.abs(np.array([c[2] for c in ca]) - np.array([c[2] for c in cb])).max() < 1e-8


def test_moving_the_site_moves_the_map(tmp_path):
    """A rigid move of the whole model (its IfcSite placement) moves every wall, marker and
    cylinder by the same transform, and changes nothing else."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from bimclimb.kernels.se3 import apply

    base = compiled("facade_ifc4_m.ifc", True).map

    @settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(st.floats(-180, 180), st.floats(-50, 50), st.floats(-50, 50), st.floats(-5, 5))
    def check(yaw, dx, dy, dz):
        f = ifcopenshell.open(str(SAMPLES / "facade_ifc4_m.ifc"))
        site = f.by_type("IfcSite")[0]
        rel = site.ObjectPlacement.RelativePlacement
        a = np.radians(yaw)
        M = np.eye(4)
        M[:3, :3] = Rotation.from_euler("z", a).as_matrix()
        M[:3, 3] = [dx, dy, dz]
        # compose the move in front of the site's own placement
        import ifcopenshell.util.placement as upl

        S = M @ upl.get_axis2placement(rel)
        rel.Location = f.createIfcCartesianPoint([float(x) for x in S[:3, 3]])
        rel.Axis = f.createIfcDirection([float(x) for x in S[:3, 2]])
        rel.RefDirection = f.createIfcDirection([float(x) for x in S[:3, 0]])
        path = tmp_path / "moved.ifc"
        f.write(str(path))
        moved = compile_model(path).map
        walls = {(w.guid, w.part): w for w in moved.walls}
        for w in base.walls:
            got = walls[(w.guid, w.part)]
            assert same_cycle(np.array(got.polygon), apply(M, np.array(w.polygon)), 1e-8)
            assert np.abs(np.array(got.normal) - M[:3, :3] @ w.normal).max() < 1e-9
            assert got.side == w.side
        markers = {mk.guid: mk for mk in moved.markers}
        for mk in base.markers:
            assert np.abs(np.array(markers[mk.guid].T_world_marker) - M @ np.array(mk.T_world_marker)).max() < 1e-8
        frames = {x.guid: x for x in moved.frames}
        for x in base.frames:
            ends = np.array(sorted(apply(M, np.array([x.p0, x.p1])).tolist()))
            got = np.array(sorted([frames[x.guid].p0, frames[x.guid].p1]))
            assert np.abs(ends - got).max() < 1e-8 and abs(frames[x.guid].radius - x.radius) < 1e-9

    check()


def _facade_only(tmp_path, behind: str):
    """A curtain wall of 3 x 2 glass panels (its exterior faces -Y) and behind it nothing
    (``alone``: a façade contractor's model), one spandrel wall 0.3 m behind the glass
    (``spandrel``), or the building's walls, 8 m deep (``building``); its file and truth."""
    from bimclimb.samplegen.common import Model, translation

    m = Model("facade-only", "IFC4", "mm")
    storey = m.skeleton(np.eye(4), np.eye(4), np.eye(4))
    m.wall_truth(m.curtain_wall("cw", translation(2.0, 1.0, 0.0), 3, 2))
    walls = {"alone": [], "spandrel": [(5.0, 1.3, 6.0, 0.2)],
             "building": [(5.0, 9.0, 6.0, 0.3), (2.2, 5.0, 0.3, 8.0), (7.8, 5.0, 0.3, 8.0),
                          (5.0, 5.0, 3.0, 0.2), (3.5, 7.0, 0.2, 3.0), (6.5, 7.0, 0.2, 3.0)]}[behind]
    for i, (x, y, w, d) in enumerate(walls):
        wall = m.root("IfcWall", f"wall/{i}", name="Wall")
        m.contain(storey, [wall])
        m.place(wall, translation(x, y, 0.0), storey)
        m.body(wall, [m.extrude(m.rect_profile(w, d), 3.0)])
    f, truth = m.finish()
    path = tmp_path / f"facade_{behind}.ifc"
    f.write(str(path))
    return path, truth


@pytest.mark.parametrize("behind", ["alone", "spandrel", "building"])
def test_exterior_side_of_a_facade_alone_is_flagged_uncertain(tmp_path, behind):
    """A model of the façade alone puts the computed building centre in the glass plane, or
    (a spandrel wall behind it) centimetres from it: which side is exterior then rests on an
    exporter's placement origin, so every unmarked panel is an ambiguous-side warning (the
    exterior face still taken away from the centre); with the building behind, none is.  The
    normals are the truth's wherever the centre is off the plane."""
    path, truth = _facade_only(tmp_path, behind)
    r = compile_model(path, allow_empty=True)
    flagged = {w.guid: w.message for w in r.report.warnings if w.code == "ambiguous-side"}
    panels = {w.guid for w in r.map.walls}
    assert len(panels) == 6
    assert set(flagged) == (set() if behind == "building" else panels)
    if behind == "spandrel":
        assert all("uncertain (the building centre lies 0.0" in m for m in flagged.values()), flagged
    if behind != "alone":
        expect = {w["guid"]: np.array(w["normal"]) for w in truth["walls"]}
        for w in r.map.walls:
            assert np.allclose(w.normal, expect[w.guid], atol=1e-9)


def test_a_window_without_plates_says_why_it_is_no_panel(tmp_path):
    """A window whose body is its frame and glass as separate solids and which has no
    IfcPlate part (as Revit's IFC2X3 windows are), taken with --panels-under IfcWindow: the
    warning says the body is several solids, not only that its faces differ."""
    from bimclimb.rules import Rules
    from bimclimb.samplegen.common import Model, translation

    m = Model("window", "IFC4", "mm")
    storey = m.skeleton(np.eye(4), np.eye(4), np.eye(4))
    win = m.root("IfcWindow", "window", name="Window")
    m.contain(storey, [win])
    m.place(win, translation(1.0, 0.0, 1.0), storey)
    frame = [m.extrude(m.rect_profile(0.06, 0.08), 1.2, translation(x, 0.0, 0.0)) for x in (-0.57, 0.57)]
    # the glass flush with the frame's outer face: that face is glass and frame together
    glass = m.extrude(m.rect_profile(1.08, 0.01), 1.2, translation(0.0, 0.035, 0.0))
    m.body(win, frame + [glass])
    f, _ = m.finish()
    path = tmp_path / "window.ifc"
    f.write(str(path))
    r = compile_model(path, Rules(panel_containers=["IfcWindow"]), allow_empty=True)
    (w,) = [w for w in r.report.warnings if w.guid == win.GlobalId]
    assert w.code == "not-thin-solid" and "its body is 3 separate solids" in w.message, w.message
