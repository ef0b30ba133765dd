"""Bad input gives one line ``bimclimb: error: ...`` naming the file (or flag, element,
field) at fault and exit 1, never a traceback and never a non-finite number in an output:
one test per cause the fuzz runs found (issue 8), on fixtures from samples/ only."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from bimclimb.camera import Camera, read_camera, read_hand_eye, write_camera
from bimclimb.cli import main
from bimclimb.climbmap import ClimbingMap, load_map_data
from bimclimb.errors import InputError, MapFormatError, RulesError
from bimclimb.io import parse_json, read_map

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
FACADE = SAMPLES / "facade_ifc4_mm.ifc"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=True)


def one_error_line(result, *needles: str) -> str:
    """The run failed cleanly: exit 1, no exception, stderr one 'bimclimb: error:' line
    holding every needle."""
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code == 1, (result.exit_code, result.stderr)
    lines = [line for line in result.stderr.splitlines() if not line.startswith("bimclimb: warning:")]
    assert len(lines) == 1 and lines[0].startswith("bimclimb: error: "), result.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def facade_map(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("map") / "facade.map.json"
    result = run("compile", FACADE, "-o", out, "-q")
    assert result.exit_code == 0, result.stderr
    return out


@pytest.fixture
def map_data(facade_map) -> dict:
    return json.loads(facade_map.read_text())


# ------------------------------------------------------------------------------------------
# calibration files: cv2.FileStorage raised SystemError / cv2.error (15 cases)
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def opencv_yaml(tmp_path_factory) -> str:
    p = tmp_path_factory.mktemp("cam") / "cam.yaml"
    write_camera(p, Camera(K=np.array([[400.0, 0, 320], [0, 400, 240], [0, 0, 1]]), dist=np.zeros(5), width=640,
                           height=480))
    return p.read_text()


def _bad_counts(text: str) -> str:  # 8 numbers where rows x cols says 9
    return re.sub(r"(camera_matrix: !!opencv-matrix.*?data: \[)[^,]*,", r"\1", text, count=1, flags=re.S)


MALFORMED = {
    "binary garbage": lambda t: "\x00\x01\xff%YAML garbage\x02" * 20,
    "empty FileStorage": lambda t: "%YAML:1.0\n",
    "truncated": lambda t: t[: len(t) // 2],
    "wrong element count": _bad_counts,
    "rows missing": lambda t: t.replace("rows: 3\n", "", 1),
    "unknown dt": lambda t: t.replace("dt: d", "dt: x", 1),
    "strings in data": lambda t: re.sub(r"data: \[ *[-\d.e+]+", "data: [ abc", t, count=1),
    "huge matrix": lambda t: t.replace("rows: 3", "rows: 100000", 1).replace("cols: 3", "cols: 100000", 1),
    "tab indent": lambda t: t.replace("camera_matrix", "\tcamera_matrix", 1),
    "deep YAML nesting": lambda t: "camera_matrix: " + "[" * 5000 + "]" * 5000 + "\n",
    "NaN in K": lambda t: re.sub(r"(camera_matrix: !!opencv-matrix.*?data: \[ *)[-\d.e+]+", r"\1.nan", t, count=1,
                                 flags=re.S),
    "width not a number": lambda t: re.sub(r"image_width: \d+", "image_width: abc", t),
    "width negative": lambda t: re.sub(r"image_width: \d+", "image_width: -5", t),
    "top level a list": lambda t: "- 1\n- 2\n",
    "base64 data (OpenCV hung)": lambda t: t.replace("data: [", "data: [ !!binary AAAA,", 1).replace(
        "rows: 1", "rows: -.inf", 1),
    "matrix data a mapping": lambda t: re.sub(r"data: \[[^\]]*\]", "data: { a: 1 }", t, count=1),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_calibration_is_one_input_error(tmp_path, opencv_yaml, case):
    p = tmp_path / "camera.yaml"
    p.write_text(MALFORMED[case](opencv_yaml), encoding="utf-8", errors="surrogatepass")
    with pytest.raises(InputError) as err:
        read_camera(p)
    message = str(err.value)
    assert message.startswith(str(p)) and "\n" not in message


def test_calibration_with_wrong_element_count_says_so(tmp_path, opencv_yaml):
    p = tmp_path / "camera.yaml"
    p.write_text(_bad_counts(opencv_yaml))
    with pytest.raises(InputError, match=r"camera_matrix.*do not hold rows x cols"):
        read_camera(p)


def test_malformed_hand_eye_is_one_input_error(tmp_path):
    p = tmp_path / "hand_eye.yaml"
    p.write_text("%YAML:1.0\n---\nT: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [ 1, 0 ]\n")
    with pytest.raises(InputError, match=str(p)):
        read_hand_eye(p)


# ------------------------------------------------------------------------------------------
# JSON nested too deeply (RecursionError in io.parse_json)
# ------------------------------------------------------------------------------------------
def test_deeply_nested_json_is_a_map_format_error(tmp_path):
    with pytest.raises(MapFormatError, match="nested too deeply"):
        parse_json("[" * 100_000 + "]" * 100_000, "deep.json")
    p = tmp_path / "deep.map.json"
    p.write_text('{"walls": ' + "[" * 100_000 + "]" * 100_000 + "}")
    one_error_line(run("info", p), str(p), "nested too deeply")


def test_deeply_nested_poses_file(tmp_path, facade_map):
    cam = tmp_path / "cam.yaml"
    write_camera(cam, Camera(K=np.array([[400.0, 0, 320], [0, 400, 240], [0, 0, 1]]), dist=np.zeros(5), width=640,
                             height=480))
    poses = tmp_path / "poses.json"
    poses.write_text("[" * 50_000 + "]" * 50_000)
    one_error_line(run("render", facade_map, "--camera", cam, "--poses", poses, "-o", tmp_path / "out"),
                   str(poses), "nested too deeply")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------------------
# IFC files with dangling references, 1e308 / NaN coordinates, unknown units
# ------------------------------------------------------------------------------------------
def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def test_dangling_opening_relation(tmp_path):
    """Deleting the element an IfcRelVoidsElement points to gave AttributeError in
    extrusions.py; the compile now goes on (the relation is ignored)."""
    lines = _lines(SAMPLES / "facade_ifc4_m.ifc")
    rel = next(line for line in lines if "IFCRELVOIDSELEMENT" in line)
    host = re.search(r"IFCRELVOIDSELEMENT\([^#]*#\d+,[^#]*(#\d+)", rel).group(1)
    bad = [line for line in lines if not line.startswith(host + "=")]
    assert len(bad) == len(lines) - 1
    src = tmp_path / "dangling.ifc"
    src.write_text("\n".join(bad) + "\n")
    result = run("compile", src, "-o", tmp_path / "m.map.json", "-q")
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    if result.exit_code == 0:
        read_map(tmp_path / "m.map.json")  # readable, valid
    else:
        one_error_line(result, str(src))


@pytest.mark.parametrize("token", ["1.E308", "-1.E308", "1.E200"])
def test_panel_with_a_huge_coordinate_is_dropped_naming_it(tmp_path, token):
    """A 1e308 coordinate gave ValueError from cKDTree (or a map with Infinity); now the
    panel is left out with a warning naming its GlobalId and the map is finite."""
    import ifcopenshell

    f = ifcopenshell.open(str(FACADE))
    plates = sorted(f.by_type("IfcPlate"), key=lambda p: p.GlobalId)
    victim = plates[-1]
    solid = victim.Representation.Representations[0].Items[0]
    solid.Position = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((123456.789, 0.0, 0.0)), None, None)
    src = tmp_path / "huge.ifc"
    f.write(str(src))
    text = src.read_text()
    assert text.count("123456.789") == 1
    src.write_text(text.replace("123456.789", token))
    out, report = tmp_path / "m.map.json", tmp_path / "r.json"
    result = run("compile", src, "-o", out, "--report", report, "-q")
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code == 0, result.stderr
    json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"map holds {c}"))
    m = read_map(out)
    assert victim.GlobalId not in {w.guid for w in m.walls}
    assert len({w.guid for w in m.walls}) == len(plates) - 1
    warnings = json.loads(report.read_text())["warnings"]
    assert any(w["guid"] == victim.GlobalId and "not finite or beyond" in w["message"] for w in warnings), warnings


def test_unknown_length_unit_is_a_warning(tmp_path):
    text = FACADE.read_text()
    assert "#6=IFCUNITASSIGNMENT((#2,#3,#4,#5));" in text
    src = tmp_path / "nounit.ifc"
    src.write_text(text.replace("#6=IFCUNITASSIGNMENT((#2,#3,#4,#5));", "#6=IFCUNITASSIGNMENT((#3,#4,#5));"))
    report = tmp_path / "r.json"
    result = run("compile", src, "-o", tmp_path / "m.map.json", "--report", report, "-q", "--allow-empty")
    assert result.exit_code == 0, result.stderr
    warnings = json.loads(report.read_text())["warnings"]
    unit = [w for w in warnings if w["code"] == "length-unit"]
    assert len(unit) == 1 and "no length unit" in unit[0]["message"] and "metres" in unit[0]["message"]
    # the same file with its unit: no such warning
    result = run("compile", FACADE, "-o", tmp_path / "m2.map.json", "--report", report, "-q")
    assert not [w for w in json.loads(report.read_text())["warnings"] if w["code"] == "length-unit"]


def test_references_to_missing_entities_are_a_warning_naming_them(tmp_path):
    """A hand-edited or cut file: a profile every brace uses is gone.  The parser says so in
    its log only; the report now says it too (once, naming the entity), beside each brace's
    geometry-failed warning, and the rest compiles."""
    text = (SAMPLES / "table1_01.ifc").read_text()
    line = "#93=IFCCIRCLEPROFILEDEF(.AREA.,$,#18,25.);\n"
    assert text.count(line) == 1 and text.count("IFCEXTRUDEDAREASOLID(#93,") > 0
    src = tmp_path / "cut.ifc"
    src.write_text(text.replace(line, ""))
    report = tmp_path / "r.json"
    result = run("compile", src, "-o", tmp_path / "m.map.json", "--report", report, "-q", "--allow-empty")
    assert result.exit_code == 0, result.stderr
    r = json.loads(report.read_text())
    dangling = [w for w in r["warnings"] if w["code"] == "dangling-reference"]
    assert len(dangling) == 1 and "#93" in dangling[0]["message"] and str(src) in dangling[0]["message"]
    failed = [w for w in r["warnings"] if w["code"] == "geometry-failed"]
    assert failed and r["counts"]["frames"] + len(failed) == 18
    report2 = tmp_path / "r2.json"
    result = run("compile", SAMPLES / "table1_01.ifc", "-o", tmp_path / "m2.map.json", "--report", report2, "-q",
                 "--allow-empty")
    assert result.exit_code == 0, result.stderr
    assert not [w for w in json.loads(report2.read_text())["warnings"] if w["code"] == "dangling-reference"]


# ------------------------------------------------------------------------------------------
# map readers: finite numbers, and validate's checks before returning
# ------------------------------------------------------------------------------------------
def test_models_refuse_non_finite_numbers(map_data):
    for bad in (math.nan, math.inf, -math.inf):
        data = json.loads(json.dumps(map_data))
        data["walls"][0]["polygon"][1][0] = bad
        with pytest.raises(MapFormatError, match=r"walls\.0\.polygon\.1\.0: Input should be a finite number"):
            load_map_data(data, "m.json")


def test_nan_in_a_wall_outline_is_refused_by_every_reader(tmp_path, map_data):
    """info / export / markers --print passed NaN on (GEOSException in sheets.py): every
    reader now refuses the map in one line naming the field, and writes nothing."""
    map_data["walls"][2]["polygon"][0][2] = math.nan
    p = tmp_path / "nan.map.json"
    p.write_text(json.dumps(map_data))
    assert "NaN" in p.read_text()
    for args, outputs in (
        (["info", p], []),
        (["info", p, "--json"], []),
        (["export", p, tmp_path / "m.mcap"], [tmp_path / "m.mcap"]),
        (["markers", p, "--print", "-o", tmp_path / "s.pdf", "--csv", tmp_path / "s.csv"],
         [tmp_path / "s.pdf", tmp_path / "s.csv"]),
    ):
        result = run(*args)
        one_error_line(result, str(p), "walls.2.polygon.0.2", "finite")
        assert result.stdout == ""
        assert not any(o.exists() for o in outputs)


def test_huge_coordinate_in_a_map_is_refused(tmp_path, map_data):
    map_data["frames"][0]["p1"][0] = 1e308
    p = tmp_path / "huge.map.json"
    p.write_text(json.dumps(map_data))
    with pytest.raises(MapFormatError, match=r"frames\[0\]\.p1: beyond 1e\+08 m from the origin"):
        read_map(p)
    one_error_line(run("export", p, tmp_path / "m.mcap"), "frames[0].p1")


def test_reader_runs_validate_checks_and_validate_still_lists_all(tmp_path, map_data):
    # a marker moved 5 cm off its wall's plane, and a wall normal that is not unit
    mk = map_data["markers"][0]
    n = np.array(map_data["walls"][mk["wall_id"]]["normal"])
    mk["corners"] = (np.array(mk["corners"]) + 0.05 * n).tolist()
    map_data["walls"][0]["normal"] = [2.0 * x for x in map_data["walls"][0]["normal"]]
    p = tmp_path / "off.map.json"
    p.write_text(json.dumps(map_data))
    with pytest.raises(MapFormatError) as err:
        read_map(p)
    assert str(err.value).startswith(f"{p}: walls[0].normal: not a unit vector")
    assert "more: bimclimb validate lists them" in str(err.value)
    read_map(p, check=False)  # the schema alone accepts it
    result = run("validate", p)
    assert result.exit_code == 1
    assert "error: walls[0].normal: not a unit vector" in result.stdout
    off = re.search(r"error: markers\[0\]\.corners: ([\d.]+) mm from the plane of its wall", result.stdout)
    assert off and 50.0 <= float(off.group(1)) <= 51.5, result.stdout  # 50 mm moved, printed 0.5 mm in front


def test_compiled_samples_pass_the_reader(tmp_path):
    """Every sample with panels compiles into a map the checking reader accepts."""
    for name in ("facade_ifc2x3_m.ifc", "facade_ifc4x3_mm.ifc", "table1_11.ifc"):
        out = tmp_path / (name + ".map.json")
        assert run("compile", SAMPLES / name, "-o", out, "-q").exit_code == 0
        m = read_map(out)
        assert isinstance(m, ClimbingMap) and m.walls


def test_ifc_given_to_info_suggests_compile():
    one_error_line(run("info", FACADE), str(FACADE), "an IFC model, not a climbing map", "bimclimb compile")


# ------------------------------------------------------------------------------------------
# selectors, class names, poses files
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("flag,value,needle", [
    ("--walls", "IfcWall,", "--walls: invalid selector 'IfcWall,'"),
    ("--frames", "IfcWall | IfcSlab", "--frames: invalid selector 'IfcWall | IfcSlab' (unexpected '|' at column 9)"),
    ("--ignore", "IfcWalll", "--ignore: selector 'IfcWalll': 'IfcWalll' is not an IFC class (did you mean IfcWall?)"),
    ("--panels-under", "IfcWindw", "--panels-under: 'IfcWindw' is not an IFC class (did you mean IfcWindow?)"),
    ("--envelopes", "", "--envelopes: empty selector"),
])
def test_selector_and_class_errors_name_the_flag(tmp_path, flag, value, needle):
    out = tmp_path / "m.map.json"
    one_error_line(run("compile", FACADE, "-o", out, flag, value), needle)
    assert not out.exists()


def test_good_selectors_still_work(tmp_path):
    out = tmp_path / "m.map.json"
    result = run("compile", FACADE, "-o", out, "-q", "--frames", "IfcMember, PredefinedType=MULLION",
                 "--panels-under", "ifcwindow")
    assert result.exit_code == 0, result.stderr


def test_rules_file_errors_name_the_file_and_key(tmp_path):
    from bimclimb.rules import load_rules

    p = tmp_path / "rules.toml"
    p.write_text('frame_classes = ["IfcMember", "IfcBeem"]\n')
    with pytest.raises(RulesError, match=r"rules\.toml: frame_classes\[1\]: 'IfcBeem' is not an IFC class \(did you mean IfcBeam\?\)"):
        load_rules(p)
    p.write_text('[[rule]]\nselect = "IfcWall, Name="\nrole = "wall"\n')
    with pytest.raises(RulesError, match=r"rules\.toml: rule\[0\]\.select: invalid selector") as err:
        load_rules(p)
    assert "\n" not in str(err.value)


def test_a_map_given_as_poses_says_what_was_expected(tmp_path, facade_map, opencv_yaml):
    cam = tmp_path / "cam.yaml"
    cam.write_text(opencv_yaml)
    line = one_error_line(run("render", facade_map, "--camera", cam, "--poses", facade_map, "-o", tmp_path / "out"),
                          str(facade_map), "not a poses file (a climbing map)", "T_world_camera")
    assert "expected a JSON list" in line
    assert not (tmp_path / "out").exists()


def test_non_finite_pose_is_refused(tmp_path, facade_map, opencv_yaml):
    cam = tmp_path / "cam.yaml"
    cam.write_text(opencv_yaml)
    T = np.eye(4).tolist()
    T[0][3] = math.nan
    poses = tmp_path / "poses.json"
    poses.write_text(json.dumps([{"name": "a", "T_world_camera": np.eye(4).tolist()}, {"name": "b", "T_world_camera": T}]))
    one_error_line(run("render", facade_map, "--camera", cam, "--poses", poses, "-o", tmp_path / "out"),
                   "pose 1: key T_world_camera holds a non-finite number")
    assert not (tmp_path / "out").exists()  # nothing half-written, not even pose 0's image


def test_dangling_aggregate_and_containment(tmp_path):
    """Deleting the whole of an IfcRelAggregates (or a contained element) gave TypeError /
    AttributeError in classify.py; the compile now goes on or fails in one line."""
    lines = _lines(FACADE)
    for rel_class in ("IFCRELAGGREGATES", "IFCRELCONTAINEDINSPATIALSTRUCTURE"):
        rel = next(line for line in lines if f"={rel_class}(" in line)
        refs = re.findall(r"#\d+", rel.split("=", 1)[1])
        target = refs[-1]  # RelatingObject / RelatingStructure
        src = tmp_path / f"no_{rel_class.lower()}.ifc"
        src.write_text("\n".join(line for line in lines if not line.startswith(target + "=")) + "\n")
        result = run("compile", src, "-o", tmp_path / "m.map.json", "-q")
        assert result.exception is None or isinstance(result.exception, SystemExit), (rel_class, result.exception)
        if result.exit_code != 0:
            one_error_line(result, str(src))


def test_view_poses_file_that_is_not_one(tmp_path, facade_map):
    from bimclimb.preview import read_poses

    with pytest.raises(MapFormatError, match=r":1: not JSON .*so not a poses file; expected the JSON lines"):
        read_poses(facade_map)  # a multi-line map
    one_line = tmp_path / "m.jsonl"
    one_line.write_text(json.dumps(json.loads(facade_map.read_text())) + "\n")
    with pytest.raises(MapFormatError, match="a climbing map, not a poses file"):
        read_poses(one_line)
    deep = tmp_path / "deep.jsonl"
    deep.write_text("[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(MapFormatError, match="nested too deeply"):
        read_poses(deep)


def test_rules_file_with_nan_building_centre(tmp_path):
    from bimclimb.rules import load_rules

    p = tmp_path / "rules.toml"
    p.write_text("building_centre = [1.0, nan, 2.0]\n")  # TOML has nan and inf literals
    with pytest.raises(RulesError, match=r"rules\.toml: building_centre\.1: Input should be a finite number"):
        load_rules(p)


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace("420.", "1.e300", 1), "camera_matrix holds a number beyond 1e+06 pixels"),
    (lambda t: t.replace("0.01", "1.e300", 1), "distortion_coefficients holds a number beyond 1e+06"),
])
def test_calibration_with_absurd_magnitudes(tmp_path, edit, needle):
    """fx = 1e300 reached render_view as NaN pixels (ValueError); now refused at the reader."""
    p = tmp_path / "cam.yaml"
    write_camera(p, Camera(K=np.array([[420.0, 0, 319.5], [0, 420.0, 239.5], [0, 0, 1]]),
                           dist=np.array([0.01, 0, 0, 0, 0]), width=640, height=480))
    text = p.read_text()
    assert edit(text) != text
    p.write_text(edit(text))
    with pytest.raises(InputError, match=re.escape(needle)):
        read_camera(p)


def test_ros_calibration_with_infinite_rows(tmp_path):
    p = tmp_path / "cam.yaml"
    write_camera(p, Camera(K=np.array([[420.0, 0, 319.5], [0, 420.0, 239.5], [0, 0, 1]]), dist=np.zeros(5),
                           width=640, height=480), dialect="ros")
    p.write_text(p.read_text().replace("rows: 3", "rows: .inf", 1))
    with pytest.raises(InputError, match="camera_matrix.rows/cols are not integers"):
        read_camera(p)


def test_pose_with_huge_rotation_entries_is_not_rigid(tmp_path, facade_map, opencv_yaml):
    import warnings

    from bimclimb.render import read_poses

    T = np.eye(4)
    T[0, 0] = 1e200
    poses = tmp_path / "poses.json"
    poses.write_text(json.dumps([{"name": "a", "T_world_camera": T.tolist()}]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way to the error
        with pytest.raises(InputError, match="pose 0: key T_world_camera is not a rigid transform"):
            read_poses(poses)


@pytest.mark.parametrize("dialect,value", [("ros", ".nan"), ("ros", ".inf"), ("opencv", ".nan"), ("opencv", ".inf")])
def test_non_finite_image_size(tmp_path, dialect, value):
    p = tmp_path / "cam.yaml"
    write_camera(p, Camera(K=np.array([[420.0, 0, 319.5], [0, 420.0, 239.5], [0, 0, 1]]), dist=np.zeros(5),
                           width=640, height=480), dialect=dialect)
    p.write_text(p.read_text().replace("image_height: 480", f"image_height: {value}"))
    with pytest.raises(InputError, match="image_height is not a positive integer"):
        read_camera(p)


def test_dangling_type_relation(tmp_path):
    """An IfcRelDefinesByType whose RelatedObjects list is gone gave TypeError in classify."""
    lines = _lines(SAMPLES / "facade_ifc2x3_m.ifc")
    rels = [line for line in lines if "=IFCRELDEFINESBYTYPE(" in line]
    assert rels
    src = tmp_path / "type.ifc"
    text = "\n".join(lines) + "\n"
    for rel in rels:  # RelatedObjects (a list) replaced by $
        text = text.replace(rel, re.sub(r"\((#\d+(,#\d+)*)\)", "$", rel, count=1))
    src.write_text(text)
    result = run("compile", src, "-o", tmp_path / "m.map.json", "-q")
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code in (0, 1)


def test_wrongly_typed_placement_does_not_crash_the_kernel(tmp_path):
    """Three swapped entity classes (site -> shape representation, space -> member, a local
    placement -> cartesian point) made IfcOpenShell's geometry iterator segfault; the
    products whose placement is not an IfcObjectPlacement are now skipped, named.  Run in a
    subprocess: a regression must fail this test, not end the test session."""
    import subprocess
    import sys

    text = (SAMPLES / "facade_ifc4x3_m.ifc").read_text()
    for old, new in (("#13=IFCSITE(", "#13=IFCSHAPEREPRESENTATION("), ("#653=IFCSPACE(", "#653=IFCMEMBER("),
                     ("#704=IFCLOCALPLACEMENT(", "#704=IFCCARTESIANPOINT(")):
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    src = tmp_path / "swapped.ifc"
    src.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "bimclimb.cli", "compile", str(src), "-o", str(tmp_path / "m.map.json")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])
    assert proc.stderr.startswith("bimclimb: error: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert "placement #704 is an IfcCartesianPoint, not an IfcObjectPlacement" in proc.stderr
