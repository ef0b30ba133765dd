"""Every real export in ../shared/data/ifc compiles to a map, or fails with a clear one-line
error; never a traceback.  Every IfcPlate of a curtain wall becomes a wall and every member a
cylinder (the paper's 100 % extraction rate)."""

from __future__ import annotations

import json

import ifcopenshell
import ifcopenshell.util.element as uel
import numpy as np
import pytest
from click.testing import CliRunner

from bimclimb.cli import main
from bimclimb.compiler.pipeline import compile_model
from bimclimb.errors import ModelError
from bimclimb.kernels.cylinder import Cylinder, contains
from bimclimb.kernels.polygon import is_convex, polygon_normal
from bimclimb.rules import Rules

# file -> (extra CLI args, expected walls-from-panels count or None, needs --allow-empty)
CASES = {
    "revit2021_tested_sample_project.ifc": ([], False),
    "revit2015_SampleHouse4_ifc4.ifc": ([], False),
    "acad2010_objects.ifc": ([], False),
    "ifcopenshell05_IfcOpenHouse_ifc4.ifc": (["--panels-under", "IfcWindow"], False),
    "gherkin_grf005_ifc4_27cw.ifc": ([], True),
    "revit2026_wall_door_column_ifc4x3.ifc": ([], True),
    "tekla2019_Mini_Project.ifc": ([], True),  # 2,203 members, boolean chains: ~10 s
}


def _expected(f: ifcopenshell.file, containers=("IfcCurtainWall",)):
    plates, members = set(), set()
    for cls in containers:
        for host in f.by_type(cls):
            for part in uel.get_decomposition(host):
                (plates if part.is_a("IfcPlate") else members).add(part.GlobalId)
    for cls in ("IfcMember", "IfcBeam", "IfcColumn"):
        members |= {e.GlobalId for e in f.by_type(cls)}
    return plates, members


def _check_map(m, f, containers):
    plates, members = _expected(f, containers)
    wall_guids = {w.guid for w in m.walls}
    frame_guids = {fr.guid for fr in m.frames if fr.kind == "frame"}
    assert plates <= wall_guids, f"panels not extracted: {sorted(plates - wall_guids)[:5]}"
    assert members <= frame_guids, f"members not extracted: {sorted(members - frame_guids)[:5]}"
    for w in m.walls:
        poly = np.array(w.polygon)
        n = np.array(w.normal)
        assert abs(np.linalg.norm(n) - 1) < 1e-9
        assert np.allclose(polygon_normal(poly), n, atol=1e-6), w.guid
        assert is_convex(poly, n), w.guid
    return plates, members


@pytest.mark.parametrize("name", sorted(CASES))
def test_real_file_compiles_or_fails_clearly(real_dir, name, tmp_path):
    args, needs_empty = CASES[name]
    path = real_dir / name
    out = tmp_path / "m.json"
    runner = CliRunner()
    res = runner.invoke(main, ["compile", str(path), "-o", str(out), "-q"] + args)
    if needs_empty:
        assert res.exit_code == 1, res.output
        assert res.exception is None or isinstance(res.exception, SystemExit)
        lines = [ln for ln in res.output.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("bimclimb: error: ") and name in lines[0]
        assert "no climbable panel" in lines[0]
        assert not out.exists()
        args = args + ["--allow-empty"]
        res = runner.invoke(main, ["compile", str(path), "-o", str(out), "-q", "--report", str(tmp_path / "r.json")] + args)
    assert res.exit_code == 0, res.output
    from bimclimb.io import read_map

    m = read_map(out)
    f = ifcopenshell.open(str(path))
    containers = ("IfcCurtainWall", "IfcWindow") if "IfcWindow" in args else ("IfcCurtainWall",)
    plates, members = _check_map(m, f, containers)
    assert len(m.walls) + len(m.frames) > 0
    if needs_empty:
        report = json.loads((tmp_path / "r.json").read_text())
        assert set(report) >= {"counts", "warnings", "stages", "total_seconds"}


def test_real_frames_contain_their_vertices(real_dir):
    """Every cylinder contains every vertex of its element's mesh (1e-6 m)."""
    from bimclimb.compiler.classify import classify
    from bimclimb.compiler.geometry import mesh_elements
    from bimclimb.compiler.load import load_model

    path = real_dir / "revit2015_SampleHouse4_ifc4.ifc"
    result = compile_model(path)
    model = load_model(path)
    cls = classify(model, Rules())
    meshes, _ = mesh_elements(model.file, cls.frames)
    for fr in result.map.frames:
        cyl = Cylinder(np.array(fr.p0), np.array(fr.p1), fr.radius)
        assert contains(cyl, meshes[fr.guid].vertices, 1e-6).all(), fr.guid
    assert sum(fr.exact for fr in result.map.frames) >= 15  # Revit mullions are straight prisms
    # but one is drawn as its 3.2 m side outline pushed 3 cm: not a 1.6 m disc, a member's
    # cylinder along its length (eq. 6: the smallest)
    odd = next(fr for fr in result.map.frames if fr.guid == "09J5N7xMHBfQZeQGAEMom1")
    assert not odd.exact and odd.radius < 0.05 and np.linalg.norm(np.subtract(odd.p1, odd.p0)) > 3.0


def test_revit_panels_extruded_either_way_give_their_glass_face(real_dir):
    """SampleHouse4 has one curtain wall whose panels extrude through the glass and one whose
    panels extrude along their height: both must give the glass face (metres across, not
    the 25 mm edge)."""
    m = compile_model(real_dir / "revit2015_SampleHouse4_ifc4.ifc").map
    assert len({w.curtain_wall for w in m.walls}) == 2
    for w in m.walls:
        p = np.array(w.polygon)
        z = p[:, 2]
        assert z.max() - z.min() > 2.7  # full panel height
        assert np.ptp(p @ np.array(w.normal)) < 1e-9  # flat in its own plane
        assert w.area > 4.0
        assert abs(w.normal[2]) < 1e-9  # vertical glass
        assert w.thickness == pytest.approx(0.025, abs=1e-6)


def test_body_only_curtain_wall_gives_walls(real_dir):
    m = compile_model(real_dir / "acad2010_objects.ifc").map
    assert m.walls and all(w.ifc_class == "IfcCurtainWall" for w in m.walls)
    assert sum(w.area for w in m.walls) == pytest.approx(200.02, rel=1e-3)


def test_window_plates_are_one_rule_away(real_dir):
    path = real_dir / "ifcopenshell05_IfcOpenHouse_ifc4.ifc"
    with pytest.raises(ModelError, match="no climbable panel"):
        compile_model(path)
    m = compile_model(path, Rules(panel_containers=["IfcCurtainWall", "IfcWindow"])).map
    assert len({w.guid for w in m.walls}) == 5
    assert sum(1 for f in m.frames if f.kind == "frame") == 20


def test_map_conversion_is_recorded_not_applied(real_dir):
    m = compile_model(real_dir / "gherkin_grf005_ifc4_27cw.ifc", allow_empty=True).map
    mc = m.source.map_conversion
    assert mc is not None and mc.target_crs == "EPSG:28992"
    assert mc.eastings == pytest.approx(149626315.910581)
    # coordinates stay in project space (far from the eastings)
    assert max(abs(c) for f in m.frames for c in f.p0) < 1e5


def test_every_real_file_is_covered(real_dir):
    assert {p.name for p in real_dir.glob('*.ifc')} == set(CASES)


@pytest.mark.parametrize("name", ["revit2021_tested_sample_project.ifc", "revit2015_SampleHouse4_ifc4.ifc"])
def test_exterior_faces_face_away_from_the_building(real_dir, name):
    """Without markers, the climbable face is the exterior one: it faces away from the
    building's slabs, walls and spaces (meshed here independently of the compiler)."""
    import ifcopenshell.geom

    path = real_dir / name
    m = compile_model(path).map
    f = ifcopenshell.open(str(path))
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", True)
    els = f.by_type("IfcSlab") + f.by_type("IfcWall") + f.by_type("IfcSpace")
    it = ifcopenshell.geom.iterator(s, f, 1, include=els, geometry_library="hybrid-cgal-simple-opencascade")
    verts = []
    assert it.initialize()
    while True:
        verts.append(np.array(it.get().geometry.verts).reshape(-1, 3))
        if not it.next():
            break
    v = np.vstack(verts)
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    assert m.walls
    for w in m.walls:
        assert w.side == "exterior"
        assert np.array(w.normal) @ (np.array(w.polygon).mean(axis=0) - centre) > 0.5, w.guid


def _same_map(a, b, tol=1e-6):
    """Two maps of one model agree: the same walls, markers and frames (by GlobalId and part)
    with coordinates within ``tol`` metres."""
    def close(x, y):
        return np.allclose(np.array(x, dtype=float), np.array(y, dtype=float), atol=tol)

    wa = {(w.guid, w.part): w for w in a.walls}
    wb = {(w.guid, w.part): w for w in b.walls}
    assert set(wa) == set(wb)
    for k, w in wa.items():
        v = wb[k]
        assert len(w.polygon) == len(v.polygon) and close(w.polygon, v.polygon) and close(w.normal, v.normal), k
    assert [(m.dictionary, m.id) for m in a.markers] == [(m.dictionary, m.id) for m in b.markers]
    for m, n in zip(a.markers, b.markers):
        assert close(m.corners, n.corners) and close(m.T_world_marker, n.T_world_marker), m.guid
    fa, fb = {f.guid: f for f in a.frames}, {f.guid: f for f in b.frames}
    assert set(fa) == set(fb)
    for g, f in fa.items():
        h = fb[g]
        ends = close([f.p0, f.p1], [h.p0, h.p1]) or close([f.p0, f.p1], [h.p1, h.p0])
        assert ends and abs(f.radius - h.radius) < tol and f.kind == h.kind, g


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n.startswith("tekla") else n
                                  for n in sorted(CASES)])  # Tekla: 2,203 members meshed twice, ~1-2 min
def test_extrusion_fast_path_equals_the_kernel_on_real_files(real_dir, name):
    """Right extrusions read from their IFC parameters give the map the geometry kernel gives
    when it meshes every element (fast_path=False), on every real export."""
    args, _ = CASES[name]
    rules = Rules(panel_containers=["IfcCurtainWall", "IfcWindow"]) if "IfcWindow" in args else Rules()
    fast = compile_model(real_dir / name, rules, allow_empty=True).map
    kernel = compile_model(real_dir / name, rules, allow_empty=True, fast_path=False).map
    _same_map(fast, kernel)
