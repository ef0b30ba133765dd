"""Tests of the sample-model generator itself (not of the compiler)."""

from __future__ import annotations

from pathlib import Path
import json

import numpy as np
import pytest

import ifcopenshell
import ifcopenshell.geom
import ifcopenshell.util.element
import ifcopenshell.util.placement
import ifcopenshell.util.unit

from bimclimb.samplegen import (
    SCHEMAS,
    TABLE1,
    UNITS,
    build_facade,
    build_facade_model,
    build_table1_model,
    check_truth,
    model_names,
    write_all,
)

FACADES = [f"facade_{s.lower()}_{u}" for s in SCHEMAS for u in UNITS]
NAMES = model_names()


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("samples")
    paths = write_all(d)
    localization = ["camera.yaml", "camera_info.yaml", "camchain.yaml", "hand_eye.yaml", "poses.json", "plan.json"]
    assert sorted(p.name for p in paths) == sorted([f"{n}.ifc" for n in NAMES] + [f"{n}.truth.json" for n in NAMES]
                                                   + localization)
    return d


@pytest.fixture(scope="module")
def opened(out_dir):
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = (
                ifcopenshell.open(str(out_dir / f"{name}.ifc")),
                json.loads((out_dir / f"{name}.truth.json").read_text()),
            )
        return cache[name]

    return get


def marker_carriers(f):
    out = {}
    for e in f.by_type("IfcProduct"):
        for pset, props in ifcopenshell.util.element.get_psets(e).items():
            if "MarkerId" in props:
                out[e.GlobalId] = (e, pset, props)
    return out


def test_determinism(out_dir, tmp_path):
    again = write_all(tmp_path)
    for p in again:
        assert p.read_bytes() == (out_dir / p.name).read_bytes(), p.name


def test_all_guids_unique_and_header_fixed(opened):
    for name in NAMES:
        f, _ = opened(name)
        guids = [e.GlobalId for e in f.by_type("IfcRoot")]
        assert len(guids) == len(set(guids)), name
        assert f.header.file_name.time_stamp == "2026-01-01T00:00:00"
        for oh in f.by_type("IfcOwnerHistory"):
            assert oh.CreationDate == 1767225600


@pytest.mark.parametrize("name", NAMES)
def test_counts_match_truth(opened, name):
    f, t = opened(name)
    assert t["model"] == name
    assert f.schema == t["schema"]
    assert ifcopenshell.util.unit.calculate_unit_scale(f) == pytest.approx(t["unit_scale"])
    for k in ("walls", "markers", "frames", "envelopes"):
        assert t["counts"][k] == len(t[k])
    plates = f.by_type("IfcPlate")
    assert {e.GlobalId for e in plates} == {w["guid"] for w in t["walls"]}
    carriers = marker_carriers(f)
    assert set(carriers) == {m["guid"] for m in t["markers"]}
    frames = f.by_type("IfcMember") + f.by_type("IfcColumn")
    assert {e.GlobalId for e in frames} == {fr["guid"] for fr in t["frames"]}
    for fr in t["frames"]:
        assert f.by_guid(fr["guid"]).is_a() == fr["class"]
    for key in ("envelopes", "ignored"):
        for x in t[key]:
            assert f.by_guid(x["guid"]).is_a() == x["class"]
    # panels are parts of their curtain wall, not contained in the storey
    for w in t["walls"]:
        e = f.by_guid(w["guid"])
        assert e.Decomposes[0].RelatingObject.GlobalId == w["curtain_wall"]
        assert f.by_guid(w["curtain_wall"]).is_a("IfcCurtainWall")
        assert not e.ContainedInStructure
    if name.startswith("table1_"):
        row = int(name[-2:])
        assert (len(f.by_type("IfcMember")), len(t["markers"]), len(plates)) == TABLE1[row]
    else:
        assert 6 <= len(t["markers"]) <= 12
        assert {x["class"] for x in t["ignored"]} >= {"IfcSlab", "IfcSpace", "IfcWall", "IfcOpeningElement"}
        assert len(f.by_type("IfcCurtainWall")) >= 3
        assert any(e.is_a("IfcBuildingElementProxy") and e.GlobalId not in carriers for e in f.by_type("IfcProduct"))
        if t["schema"] == "IFC4X3":
            assert any(carriers[m["guid"]][0].is_a("IfcSign") for m in t["markers"])


@pytest.mark.parametrize("name", NAMES)
def test_marker_truth(opened, name):
    f, t = opened(name)
    check_truth(t)
    carriers = marker_carriers(f)
    scale = t["unit_scale"]
    psets = set()
    rel_to = set()
    for m in t["markers"]:
        s = m["size"]
        T = np.array(m["T_world_marker"])
        c = np.array(m["corners"])
        local = np.array([[-s / 2, s / 2, 0, 1], [s / 2, s / 2, 0, 1], [s / 2, -s / 2, 0, 1], [-s / 2, -s / 2, 0, 1]])
        assert np.abs((T @ local.T).T[:, :3] - c).max() < 1e-9
        sides = [np.linalg.norm(c[(i + 1) % 4] - c[i]) for i in range(4)]
        assert np.allclose(sides, s, atol=1e-9, rtol=0)
        assert np.linalg.norm(c[0] - c[2]) == pytest.approx(s * np.sqrt(2), abs=1e-9)
        assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9)
        # the file agrees: pset values and the resolved placement chain
        e, pset, props = carriers[m["guid"]]
        assert pset == m["pset"] and props["MarkerId"] == m["id"] and props["Dictionary"] == m["dictionary"]
        if pset == "BIMClimb_Marker":
            assert props["Size"] * scale == pytest.approx(s, abs=1e-12)
        else:
            assert "Size" not in props
        psets.add(pset)
        P = np.array(ifcopenshell.util.placement.get_local_placement(e.ObjectPlacement), float)
        P[:3, 3] *= scale
        expected = T.copy()
        expected[:3, 3] -= 0.0005 * T[:3, 2]  # placement origin lies on the panel face
        assert np.abs(P - expected).max() < 1e-9
        rel_to.add(e.ObjectPlacement.PlacementRelTo.PlacesObject[0].is_a())
    if t["markers"]:
        assert psets - {"BIMClimb_Marker"}  # at least one marker with MarkerId in another pset
    if len(t["markers"]) > 1:
        assert rel_to == {"IfcBuildingStorey", "IfcPlate"}


def _meshes(f):
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", True)
    it = ifcopenshell.geom.iterator(s, f, geometry_library="hybrid-cgal-simple-opencascade")
    out = {}
    assert it.initialize()
    while True:
        sh = it.get()
        out[sh.guid] = np.array(sh.geometry.verts, float).reshape(-1, 3)
        if not it.next():
            break
    return out


@pytest.mark.parametrize("name", FACADES + ["table1_08"])
def test_truth_against_ifcopenshell_geometry(opened, name):
    f, t = opened(name)
    meshes = _meshes(f)
    dist = lambda p, V: float(np.min(np.linalg.norm(V - np.asarray(p), axis=1)))  # noqa: E731
    for w in t["walls"]:
        V = meshes[w["guid"]]
        for c in w["polygon"]:
            assert dist(c, V) < 1e-6, (name, w["guid"])
        # the climbable face is the panel's extreme face along its normal
        n = np.array(w["normal"])
        assert (V @ n).max() == pytest.approx(np.dot(w["polygon"][0], n), abs=1e-6)
    for m in t["markers"]:
        V = meshes[m["guid"]]
        for c in m["corners"]:
            assert dist(c, V) < 1e-6, (name, m["guid"])
    for fr in t["frames"] + [e for e in t["envelopes"] if e["p0"] is not None]:
        V = meshes[fr["guid"]]
        p0, p1 = np.array(fr["p0"]), np.array(fr["p1"])
        L = np.linalg.norm(p1 - p0)
        d = (p1 - p0) / L
        s = (V - p0) @ d
        r = np.linalg.norm((V - p0) - np.outer(s, d), axis=1)
        assert r.max() <= fr["radius"] + 1e-6, (name, fr["guid"])
        assert r.max() >= fr["radius"] - 1e-6  # and the cylinder is tight
        assert s.min() >= -1e-6 and s.max() <= L + 1e-6
    if not name.startswith("table1"):
        # building interior (columns, slab, space) lies behind every exterior face
        inner = np.vstack([meshes[x["guid"]] for x in t["frames"] if x["class"] == "IfcColumn"]
                          + [meshes[x["guid"]] for x in t["ignored"] if x["class"] in ("IfcSlab", "IfcSpace")])
        for w in t["walls"]:
            if w["side"] == "exterior":
                n = np.array(w["normal"])
                assert ((inner - w["polygon"][0]) @ n).max() < 0


def test_table1_in_memory_matches_counts():
    f, t = build_table1_model(11)
    assert len(f.by_type("IfcMember")) == 0 and len(f.by_type("IfcPlate")) == 100 and t["counts"]["markers"] == 100
    assert len({(m["dictionary"], m["id"]) for m in t["markers"]}) == 100


def test_facade_model_api():
    f, t = build_facade_model("IFC4X3", "m")
    assert f.schema == "IFC4X3" and t["unit"] == "m" and t["unit_scale"] == 1.0


@pytest.mark.parametrize("n", [60, 1500])
def test_build_facade_scales(n):
    f = build_facade(n)
    count = len(f.by_type("IfcElement"))
    assert abs(count - n) <= 0.05 * n
    plates = len(f.by_type("IfcPlate"))
    markers = len(marker_carriers(f))
    assert 0.25 * plates <= markers <= plates


def test_committed_samples_are_current(out_dir):
    """samples/ holds exactly what the generator writes (`make samples` rewrites it)."""
    root = Path(__file__).resolve().parents[1] / "samples"
    generated = {p.name for p in out_dir.iterdir() if p.suffix in (".ifc", ".json", ".yaml")}
    hand_written = {"sim.yaml"}  # commented settings files (samples/README.md), checked by their own tests
    committed = {p.name for p in root.iterdir() if p.suffix in (".ifc", ".json", ".yaml")} - hand_written
    assert generated == committed
    for name in sorted(generated):
        assert (out_dir / name).read_bytes() == (root / name).read_bytes(), f"samples/{name} is stale: run `make samples`"


def test_localization_samples_read_back_as_generated():
    """samples/camera.yaml, camera_info.yaml, camchain.yaml, hand_eye.yaml, poses.json and plan.json are what
    the generator meant, through the readers the CLI uses; every pose sees its marker from the
    front at the stated distance, and every foothold lies on its wall's plane."""
    import numpy as np

    from bimclimb.camera import read_camera, read_hand_eye
    from bimclimb.plan import read_plan
    from bimclimb.render import read_poses
    from bimclimb.samplegen import load_truth
    from bimclimb.samplegen.localization import CAMERA, VIEWS, hand_eye

    root = Path(__file__).resolve().parents[1] / "samples"
    for name in ("camera.yaml", "camera_info.yaml", "camchain.yaml"):
        cam = read_camera(root / name)
        assert (cam.width, cam.height) == (CAMERA.width, CAMERA.height)
        n = cam.dist.size  # Kalibr's radtan holds k1 k2 p1 p2: the sample's k3 is 0
        assert np.allclose(cam.K, CAMERA.K, atol=1e-9) and np.allclose(cam.dist[:5], CAMERA.dist[:n], atol=1e-12)
        assert not np.any(CAMERA.dist[n:])
    assert np.allclose(read_hand_eye(root / "hand_eye.yaml"), hand_eye(), atol=1e-12)
    truth = load_truth(root / "facade_ifc4_m.truth.json")
    by_id = {m["id"]: np.array(m["T_world_marker"]) for m in truth["markers"]}
    poses = read_poses(root / "poses.json")
    assert len(poses) == len(VIEWS)
    for pose, (marker_id, distance, off_axis, *_rest) in zip(poses, VIEWS):
        T_marker_camera = np.linalg.inv(by_id[marker_id]) @ pose["T_world_camera"]
        eye = T_marker_camera[:3, 3]
        assert abs(np.linalg.norm(eye) - distance) < 1e-9 and eye[2] > 0  # in front of the marker
        angle = np.degrees(np.arccos(eye[2] / np.linalg.norm(eye)))
        assert abs(angle - off_axis) < 1e-6
    plan = read_plan(root / "plan.json")
    walls = {w["guid"]: w for w in truth["walls"]}
    assert len(plan.footholds) >= 4
    for f in plan.footholds:
        T = np.array(f.T_world_foothold)
        near = min(abs(float(np.dot(T[:3, 3] - np.array(w["polygon"][0]), w["normal"]))) +
                   (0.0 if np.allclose(T[:3, 2], w["normal"], atol=1e-6) else 1.0) for w in walls.values())
        assert near < 1e-6, f.id
