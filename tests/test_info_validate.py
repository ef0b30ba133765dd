"""``bimclimb info`` and ``bimclimb validate``: the summary matches the map, a compiled map
validates clean, each kind of corruption is reported at its path, and bad map files give a
one-line error through every command that reads maps."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from click.testing import CliRunner

from bimclimb.cli import main
from bimclimb.climbmap import SCHEMA_VERSION
from bimclimb.io import write_map
from bimclimb.mapinfo import map_info
from bimclimb.validate import validate_map
from conftest import SAMPLES


@pytest.fixture(scope="module")
def cmap():
    from bimclimb.compiler.pipeline import compile_model

    return compile_model(SAMPLES / "facade_ifc4_mm.ifc").map


@pytest.fixture(scope="module")
def data(cmap):
    return json.loads(cmap.to_json())


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def dump(tmp_path, data, name="m.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


# --- info ------------------------------------------------------------------------------


def test_map_info_matches_map(cmap):
    info = map_info(cmap)
    c = info["counts"]
    assert (c["walls"], c["markers"], c["frames"], c["envelopes"]) == (25, 11, 53, 2)
    assert c["panels"] == len({w.guid for w in cmap.walls})
    assert sum(c["markers_by_dictionary"].values()) == len(cmap.markers)
    assert c["markers_by_dictionary"] == {
        d: sum(m.dictionary == d for m in cmap.markers) for d in {m.dictionary for m in cmap.markers}
    }
    assert info["area"]["total"] == pytest.approx(sum(w.area for w in cmap.walls), abs=1e-6)
    assert sum(info["area"]["by_storey"].values()) == pytest.approx(info["area"]["total"], abs=1e-5)
    pts = np.array([p for w in cmap.walls for p in w.polygon] + [p for m in cmap.markers for p in m.corners])
    lo, hi = np.array(info["extents"]["min"]), np.array(info["extents"]["max"])
    assert (pts.min(axis=0) >= lo - 1e-6).all() and (pts.max(axis=0) <= hi + 1e-6).all()
    hosted = {(r["wall_id"], r["guid"]): {(x["dictionary"], x["id"]) for x in r["markers"]} for r in info["markers_per_wall"]}
    expected: dict = {}
    for m in cmap.markers:
        expected.setdefault((m.wall_id, cmap.walls[m.wall_id].guid), set()).add((m.dictionary, m.id))
    assert hosted == expected
    assert info["source"]["file"] == "facade_ifc4_mm.ifc" and info["source"]["schema"] == "IFC4"
    assert info["schema_version"] == SCHEMA_VERSION


def test_info_command(cmap, tmp_path):
    path = tmp_path / "m.json"
    write_map(path, cmap)
    res = run("info", path)
    assert res.exit_code == 0, res.output
    assert "walls: 25" in res.output and "envelopes: 2" in res.output and "facade_ifc4_mm.ifc" in res.output
    res = run("info", path, "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout) == json.loads(json.dumps(map_info(cmap)))


# --- validate --------------------------------------------------------------------------


def test_compiled_map_is_clean(cmap, data, tmp_path):
    for subject in (cmap, data):
        result = validate_map(subject)
        assert result.errors == [] and result.warnings == [], result
    path = tmp_path / "m.json"
    write_map(path, cmap)
    for args in ((), ("--strict",)):
        res = run("validate", path, *args)
        assert res.exit_code == 0, res.output
        assert res.output.strip().splitlines() == [f"{path}: ok (0 errors, 0 warnings)"]


def _wall_without_markers(d):
    return next(i for i, w in enumerate(d["walls"]) if not w["marker_ids"] and len(w["polygon"]) >= 4)


def _marker_shift(d, j, offset):
    m = d["markers"][j]
    m["corners"] = [list(np.add(c, offset)) for c in m["corners"]]
    for r in range(3):
        m["T_world_marker"][r][3] += offset[r]


def _nonunit_normal(d):
    i = _wall_without_markers(d)
    d["walls"][i]["normal"] = [1.1 * x for x in d["walls"][i]["normal"]]
    return f"walls[{i}].normal", "unit"


def _clockwise(d):
    i = _wall_without_markers(d)
    d["walls"][i]["polygon"] = d["walls"][i]["polygon"][::-1]
    return f"walls[{i}].polygon", "clockwise"


def _concave(d):
    i = _wall_without_markers(d)
    p = np.array(d["walls"][i]["polygon"])
    dent = (p[1] + p[2]) / 2 + 0.25 * (p.mean(axis=0) - (p[1] + p[2]) / 2)  # pushed inwards
    d["walls"][i]["polygon"] = [list(p[0]), list(p[1]), list(dent)] + [list(x) for x in p[2:]]
    return f"walls[{i}].polygon", "not convex"


def _nonplanar(d):
    i = _wall_without_markers(d)
    n = np.array(d["walls"][i]["normal"])
    d["walls"][i]["polygon"][0] = list(np.add(d["walls"][i]["polygon"][0], 0.002 * n))
    return f"walls[{i}].polygon", "not planar"


def _marker_off_plane(d):
    wall = d["walls"][d["markers"][0]["wall_id"]]
    _marker_shift(d, 0, 0.05 * np.array(wall["normal"]))
    return "markers[0].corners", "from the plane"


def _marker_outside(d):
    wall = d["walls"][d["markers"][0]["wall_id"]]
    poly = np.array(wall["polygon"])
    _marker_shift(d, 0, 3.0 * (poly[1] - poly[0]))  # in the plane, three wall widths away
    return "markers[0].corners", "outside its wall"


def _duplicate_id(d):
    a = d["markers"][0]
    j = next(j for j, m in enumerate(d["markers"]) if j and m["wall_id"] != a["wall_id"])
    d["markers"][j]["id"], d["markers"][j]["dictionary"] = a["id"], a["dictionary"]
    return f"markers[{j}].id", "duplicate"


def _non_rigid(d):
    T = d["markers"][2]["T_world_marker"]
    for r in range(3):
        T[r][0] *= 1.01  # a stretched x axis
    return "markers[2].T_world_marker", "not a rigid transform"


def _tilted_marker(d):
    m = d["markers"][1]
    T = np.array(m["T_world_marker"])
    a = np.radians(5.0)
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    T[:3, :3] = T[:3, :3] @ Rx
    s = m["size"]
    square = np.array([[-s / 2, s / 2, 0], [s / 2, s / 2, 0], [s / 2, -s / 2, 0], [-s / 2, -s / 2, 0]])
    m["T_world_marker"] = T.tolist()
    m["corners"] = (square @ T[:3, :3].T + T[:3, 3]).tolist()
    return "markers[1].T_world_marker", "degrees from the normal"


def _corners_disagree(d):
    d["markers"][3]["corners"][0] = list(np.add(d["markers"][3]["corners"][0], [0.0, 0.0, 0.003]))
    return "markers[3].T_world_marker", "does not match the corners"


def _missing_wall(d):
    d["markers"][0]["wall_id"] = 999
    return "markers[0].wall_id", "no wall with id 999"


def _marker_ids_stale(d):
    i = next(i for i, w in enumerate(d["walls"]) if w["marker_ids"])
    d["walls"][i]["marker_ids"] = d["walls"][i]["marker_ids"][1:] + [49]
    return f"walls[{i}].marker_ids", "marker"


def _wall_id_not_index(d):
    i = _wall_without_markers(d)
    d["walls"][i]["id"] = 1000
    return f"walls[{i}].id", "expected its index"


def _id_outside_dictionary(d):
    assert d["markers"][0]["dictionary"] == "DICT_4X4_50"
    d["markers"][0]["id"] = 77  # DICT_4X4_50 has ids 0..49
    return "markers[0].id", "not in"


CORRUPTIONS = [
    _nonunit_normal, _clockwise, _concave, _nonplanar, _marker_off_plane, _marker_outside, _duplicate_id,
    _non_rigid, _tilted_marker, _corners_disagree, _missing_wall, _marker_ids_stale, _wall_id_not_index,
    _id_outside_dictionary,
]


@pytest.mark.parametrize("corrupt", CORRUPTIONS, ids=lambda f: f.__name__.strip("_"))
def test_corruption_is_an_error(data, corrupt, tmp_path):
    bad = copy.deepcopy(data)
    path_at_fault, words = corrupt(bad)
    result = validate_map(bad)
    hits = [f for f in result.errors if f.path == path_at_fault]
    assert hits, result.errors
    assert any(words in f.message for f in hits), hits
    file = dump(tmp_path, bad)
    res = run("validate", file)
    assert res.exit_code == 1, res.output
    lines = res.output.strip().splitlines()
    assert any(ln.startswith(f"error: {path_at_fault}: ") for ln in lines), lines
    assert lines[-1].startswith("bimclimb: error: ") and str(file) in lines[-1]


def test_schema_errors_are_findings(data):
    bad = copy.deepcopy(data)
    bad["walls"][1]["normal"] = [0.0, 1.0]
    bad["frames"][2]["radius"] = -1.0
    result = validate_map(bad)
    paths = {f.path for f in result.errors}
    assert {"walls[1].normal", "frames[2].radius"} <= paths, result.errors


@pytest.mark.parametrize("change", ["radius", "length"])
def test_warning_only_map(data, tmp_path, change):
    warned = copy.deepcopy(data)
    f = next(k for k, fr in enumerate(warned["frames"]) if fr["kind"] == "frame")
    if change == "radius":
        warned["frames"][f]["radius"] = 0.0
        at = f"frames[{f}].radius"
    else:
        warned["frames"][f]["p1"] = list(warned["frames"][f]["p0"])
        at = f"frames[{f}].p1"
    result = validate_map(warned)
    assert result.errors == [] and [w.path for w in result.warnings] == [at]
    path = dump(tmp_path, warned)
    res = run("validate", path)
    assert res.exit_code == 0, res.output
    lines = res.output.strip().splitlines()
    assert lines[0].startswith(f"warning: {at}: ") and lines[-1] == f"{path}: ok (0 errors, 1 warning)"
    res = run("validate", path, "--strict")
    assert res.exit_code == 1, res.output
    assert res.output.strip().splitlines()[-1].startswith("bimclimb: error: ")


def test_newer_minor_version_loads_with_a_warning(data, tmp_path):
    major, minor, _ = SCHEMA_VERSION.split(".")
    newer = copy.deepcopy(data)
    newer["schema_version"] = f"{major}.{int(minor) + 1}.0"
    newer["walls"][0]["colour"] = "blue"  # a field from the future
    path = dump(tmp_path, newer)
    res = run("info", path)
    assert res.exit_code == 0, res.output
    assert "bimclimb: warning: " in res.output and "walls: 25" in res.output
    res = run("validate", path)
    assert res.exit_code == 0, res.output
    assert "warning: schema_version: " in res.output
    assert run("validate", path, "--strict").exit_code == 1
    out = tmp_path / "m.mcap"
    assert run("export", path, out).exit_code == 0 and out.exists()


# --- bad map files through every command -----------------------------------------------


def _not_json(d):
    return '{"schema_version": "1.0.0", "walls": [', "not JSON"


def _schema_failure(d):
    d = copy.deepcopy(d)
    d["walls"][4]["normal"] = [0.0, 1.0]
    return json.dumps(d), "walls.4.normal"


def _newer_major(d):
    d = copy.deepcopy(d)
    d["schema_version"] = f"{int(SCHEMA_VERSION.split('.')[0]) + 1}.0.0"
    return json.dumps(d), "upgrade bimclimb"


def _older_major(d):
    d = copy.deepcopy(d)
    d["schema_version"] = "0.9.0"
    return json.dumps(d), "recompile the map"


def _not_a_map(d):
    return "[1, 2, 3]", "not a climbing map"


@pytest.mark.parametrize("bad", [_not_json, _schema_failure, _newer_major, _older_major, _not_a_map],
                         ids=lambda f: f.__name__.strip("_"))
@pytest.mark.parametrize("command", ["info", "validate", "export"])
def test_bad_map_file_is_one_line(data, tmp_path, bad, command):
    text, words = bad(data)
    path = tmp_path / "broken.map.json"
    path.write_text(text)
    out = tmp_path / "out.mcap"
    res = run(command, path, *([out] if command == "export" else []))
    assert res.exit_code == 1, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1, res.output
    assert lines[0].startswith("bimclimb: error: ") and str(path) in lines[0] and words in lines[0], lines[0]
    assert not out.exists()


@pytest.mark.parametrize("command", ["info", "validate", "export"])
def test_missing_map_file(tmp_path, command):
    path = tmp_path / "none.json"
    res = run(command, path, *([tmp_path / "o.mcap"] if command == "export" else []))
    assert res.exit_code == 1
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("bimclimb: error: ") and "none.json" in lines[0]


def test_extents_are_the_exact_box_of_what_the_map_holds(cmap):
    """The box of the walls, markers and cylinders themselves (their end circles sampled
    finely): a cylinder's ends reach r sqrt(1 - a_i^2) along axis i, not r along every axis
    (a vertical column seemed to reach below the floor by its radius)."""
    from bimclimb.kernels.polygon import plane_basis

    pts = [p for w in cmap.walls for p in w.polygon] + [p for m in cmap.markers for p in m.corners]
    t = np.linspace(0.0, 2 * np.pi, 2000, endpoint=False)
    for f in cmap.frames:
        p0, p1 = np.asarray(f.p0), np.asarray(f.p1)
        u, v = plane_basis((p1 - p0) / np.linalg.norm(p1 - p0))
        ring = f.radius * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
        pts += list(p0 + ring) + list(p1 + ring)
    pts = np.array(pts)
    info = map_info(cmap)
    lo, hi = np.array(info["extents"]["min"]), np.array(info["extents"]["max"])
    assert np.allclose(lo, pts.min(axis=0), atol=1e-5) and np.allclose(hi, pts.max(axis=0), atol=1e-5)
