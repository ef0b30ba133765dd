"""`bimclimb plan` on the bundled façade, checked against independent truth: every cup inside
its glass (shapely), clear of markers and frames, each step's last configuration re-solved
by FK onto its foothold within limits, every swing re-checked by dense sampling with its own
point-to-segment / point-to-polygon distances; plus the format, schema and errors."""

from __future__ import annotations

import json
import math
import re

import jsonschema
import numpy as np
import pytest
from click.testing import CliRunner
from shapely.geometry import Point, Polygon

import bimclimb
from bimclimb.cli import main
from bimclimb.errors import PlanError
from bimclimb.plan import Plan, read_plan
from bimclimb.plan.format import json_schema, json_schema_text
from bimclimb.robot import load_robot
from bimclimb.robot.kinematics import link_frames_batch

from conftest import ROOT, SAMPLES

ROBOT = load_robot()
START, GOAL = "11:0.3,0.4", "2:0.6,0.75"   # cw0 bottom-left pane -> cw1 (an outer 30 degree corner)


@pytest.fixture(scope="module")
def facade_map():
    from bimclimb.compiler.pipeline import compile_model

    return compile_model(SAMPLES / "facade_ifc4_m.ifc").map


@pytest.fixture(scope="module")
def map_file(facade_map, tmp_path_factory):
    path = tmp_path_factory.mktemp("plan") / "facade.map.json"
    path.write_text(facade_map.to_json(), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def planned(map_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "PLAN.json"
    r = CliRunner().invoke(main, ["plan", str(map_file), "--start", START, "--goal", GOAL, "-o", str(out)])
    assert r.exit_code == 0, r.output
    return read_plan(out), json.loads(out.read_text())


def _basis(normal):
    # an independent in-plane basis (not the planner's u, v)
    n = np.asarray(normal, float)
    a = np.linalg.svd(n[None])[2][1:]
    return a[0], a[1], n


def _wall2d(wall):
    e1, e2, _ = _basis(wall.normal)
    P = np.asarray(wall.polygon)
    return Polygon(np.stack([P @ e1, P @ e2], 1)), e1, e2


def test_plan_reaches_goal_with_a_transition(planned, facade_map):
    plan, _ = planned
    r = plan.report
    assert r.status == "complete" and r.steps == len(plan.steps) == len(plan.footholds) - 1
    assert r.transitions >= 1 and any(s.kind == "transition" for s in plan.steps)
    assert any(s.kind == "across-gap" for s in plan.steps)          # across mullions
    assert r.walls[0] == 11 and r.walls[-1] == 2
    # fewest steps: within 1.15x (+1 for rounding on a short climb) of the lower bound
    assert r.lower_bound_steps <= r.steps <= 1.15 * r.lower_bound_steps + 1
    # start and goal are where they were asked: u, v from the wall's lower-left corner
    for f, (wid, uv) in ((plan.footholds[0], (11, (0.3, 0.4))), (plan.footholds[-1], (2, (0.6, 0.75)))):
        w = facade_map.walls[wid]
        P = np.asarray(w.polygon)
        z = np.array([0, 0, 1.0])
        n = np.asarray(w.normal)
        v = z - (z @ n) * n
        v /= np.linalg.norm(v)
        u = np.cross(v, n)
        o = np.array(f.T_world_foothold)[:3, 3]
        assert f.wall_id == wid
        assert o @ u - (P @ u).min() == pytest.approx(uv[0], abs=1e-9)
        assert o @ v - (P @ v).min() == pytest.approx(uv[1], abs=1e-9)


def test_every_foothold_is_a_valid_cup_on_glass(planned, facade_map):
    plan, _ = planned
    mod = ROBOT.modules.A
    modules = [f.module for f in plan.footholds]
    assert modules == ["A", "B"] * (len(modules) // 2) + ["A"] * (len(modules) % 2)
    for f in plan.footholds:
        w = facade_map.walls[f.wall_id]
        T = np.array(f.T_world_foothold)
        assert np.allclose(T[:3, 2], w.normal, atol=1e-9)
        assert abs((T[:3, 3] - w.polygon[0]) @ np.asarray(w.normal)) < 1e-9       # on the glass plane
        poly, e1, e2 = _wall2d(w)
        c = Point(T[:3, 3] @ e1, T[:3, 3] @ e2)
        assert poly.contains(c.buffer(mod.cup_radius + ROBOT.planning.edge_margin - 1e-9, 64))
        for mk in facade_map.markers:
            if mk.wall_id == f.wall_id:
                M = np.asarray(mk.corners)
                assert Polygon(np.stack([M @ e1, M @ e2], 1)).distance(c) >= mod.footprint_radius - 1e-9
    # the module body (a cylinder of the footprint radius standing the module height on its cup)
    # clears every frame by the clearance: against dense samples of each frame's hull surface
    # (or of its cylinder where it has no hull)
    for f in plan.footholds:
        body = _cylinder_surface(np.array(f.T_world_foothold), mod.footprint_radius, mod.height)
        _assert_clear(body, facade_map, ROBOT.planning.clearance, f"foothold {f.id} module")


def _cylinder_surface(T, radius, height, spacing=0.004):
    """Points on the surface of a cylinder standing on frame T's xy plane (axis T's z)."""
    k = int(2 * np.pi * radius / spacing) + 1
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], 1)
    hs = np.linspace(0, height, int(height / spacing) + 2)
    side = [(radius * ring[:, 0, None] * T[:3, 0] + radius * ring[:, 1, None] * T[:3, 1]) + h * T[:3, 2] for h in hs]
    caps = []
    for r in np.linspace(0, radius, int(radius / spacing) + 1)[:-1]:
        for h in (0.0, height):
            caps.append(r * ring[:, 0, None] * T[:3, 0] + r * ring[:, 1, None] * T[:3, 1] + h * T[:3, 2])
    return T[:3, 3] + np.vstack(side + caps)


def _hull_samples(vertices, faces, lo, hi, spacing=0.004):
    """Dense points on a hull's triangles within the box lo..hi: each triangle halved across
    its longest edge until every edge is under ``spacing``, parts outside the box dropped on
    the way."""
    V = np.asarray(vertices, float)
    T = V[np.asarray(faces, int)]                       # (k, 3, 3)
    out = []
    while len(T):
        keep = np.all(T.min(axis=1) <= hi, axis=1) & np.all(T.max(axis=1) >= lo, axis=1)
        T = T[keep]
        L = np.linalg.norm(T - np.roll(T, -1, axis=1), axis=2)   # edge i: vertex i -> i + 1
        small = L.max(axis=1) <= spacing
        out.append(T[small].reshape(-1, 3))
        T, L = T[~small], L[~small]
        i = L.argmax(axis=1)
        r = np.arange(len(T))
        a, b, c = T[r, i], T[r, (i + 1) % 3], T[r, (i + 2) % 3]
        m = (a + b) / 2
        T = np.concatenate([np.stack([a, m, c], 1), np.stack([m, b, c], 1)])
    return np.vstack(out) if out else np.zeros((0, 3))


def _assert_clear(points, climbing_map, clear, what, spacing=0.004):
    """Every point keeps ``clear`` (less the sampling error, the samples' ``spacing``) from every
    frame: from its hull's dense surface samples and outside it (scipy's half-spaces), or from
    its cylinder."""
    from scipy.spatial import ConvexHull, cKDTree

    lo, hi = points.min(0) - clear - 0.02, points.max(0) + clear + 0.02
    worst = math.inf
    for fr in climbing_map.frames:
        a, b = np.array(fr.p0), np.array(fr.p1)
        if np.any(np.minimum(a, b) - fr.radius > hi) or np.any(np.maximum(a, b) + fr.radius < lo):
            continue
        if fr.hull is None:
            d = _point_seg(points, a, b).min() - fr.radius
        else:
            V = np.asarray(fr.hull.vertices)
            eq = ConvexHull(V).equations
            inside = (points @ eq[:, :3].T + eq[:, 3] <= 0).all(axis=1)
            assert not inside.any(), (what, fr.id, "inside the hull")
            S = _hull_samples(V, fr.hull.faces, lo, hi, spacing)
            if not len(S):
                continue
            d = cKDTree(S).query(points, distance_upper_bound=clear + 0.05)[0].min()
        worst = min(worst, d)
        assert d >= clear - spacing, (what, fr.id, d)
    return worst


def _seg_seg_brute(a0, a1, b0, b1, n=200):
    A = a0 + np.linspace(0, 1, n)[:, None] * (a1 - a0)
    return _point_seg(A, b0, b1).min()


def _point_seg(P, a, b):
    ab = b - a
    L = ab @ ab
    t = np.clip((P - a) @ ab / L, 0, 1) if L > 0 else np.zeros(len(P))
    return np.linalg.norm(P - (a + t[:, None] * ab), axis=1)


def test_each_step_lands_by_forward_kinematics_within_limits(planned):
    plan, _ = planned
    h = ROBOT.planning.pre_suction_offset
    for s in plan.steps:
        base = np.array(plan.footholds[s.base_foothold].T_world_foothold)
        target = np.array(plan.footholds[s.to_foothold].T_world_foothold)
        Q = np.array(s.q)
        assert np.all(Q >= ROBOT.lower - 1e-12) and np.all(Q <= ROBOT.upper + 1e-12)
        F = base[None, None] @ link_frames_batch(ROBOT, Q, s.base_module)
        swing = F[:, 5] if s.swing_module == "B" else F[:, 0]
        assert np.abs(swing[-1] - target).max() < 1e-9                       # lands exactly on the foothold
        assert np.allclose(swing[:, :3, 3], s.swing_waypoints, atol=1e-9)
        pre = target[:3, 3] + h * target[:3, 2]
        assert np.allclose(s.pre_suction, pre, atol=1e-12)
        assert np.allclose(swing[-2, :3, 3], pre, atol=1e-9)                  # through the pre-suction point
        if s.from_foothold is not None:
            src = np.array(plan.footholds[s.from_foothold].T_world_foothold)
            assert np.abs(swing[0] - src).max() < 1e-9                        # leaves where it stood
            lift = src[:3, 3] + h * src[:3, 2]
            assert np.allclose(swing[1, :3, 3], lift, atol=1e-9)


def test_every_swing_is_collision_free_by_dense_sampling(planned, facade_map):
    plan, _ = planned
    clear = ROBOT.planning.clearance
    walls = [(_wall2d(w), np.asarray(w.normal), np.asarray(w.polygon[0]), w.id) for w in facade_map.walls]
    worst = math.inf
    for s in plan.steps:
        base = np.array(plan.footholds[s.base_foothold].T_world_foothold)
        Q = np.array(s.q)
        dense = np.vstack([a + np.linspace(0, 1, 60)[:, None] * (b - a) for a, b in zip(Q[:-1], Q[1:])])
        F = base[None, None] @ link_frames_batch(ROBOT, dense, s.base_module)
        for cap in ROBOT.capsules:
            T = F[:, cap.link]
            p0 = T[:, :3, :3] @ np.array(cap.p0) + T[:, :3, 3]
            p1 = T[:, :3, :3] @ np.array(cap.p1) + T[:, :3, 3]
            pts = p0[:, None] + np.linspace(0, 1, 25)[None, :, None] * (p1 - p0)[:, None]     # (configs, 25, 3)
            # the capsule's axis keeps its radius plus the clearance from every frame
            for chunk in np.array_split(pts, max(1, len(pts) // 30)):
                worst = min(worst, _assert_clear(chunk.reshape(-1, 3), facade_map, clear + cap.radius,
                                                 f"step {s.index} link {cap.link}", spacing=0.008))
            pts = pts.reshape(-1, 3)
            for (poly, e1, e2), n, o, wid in walls:
                # distance to the glass polygon: in-plane distance (shapely) and height
                hgt = (pts - o) @ n
                near = np.abs(hgt) < cap.radius + 0.05
                for p, hh in zip(pts[near], hgt[near]):
                    dd = math.hypot(poly.distance(Point(p @ e1, p @ e2)), hh) - cap.radius
                    assert dd >= clear - 2e-3, (s.index, cap.link, wid, dd)
        # the swinging module's body (a cylinder on its cup) clears every frame all along
        mod = getattr(ROBOT.modules, s.swing_module)
        Tm = F[:, 5] if s.swing_module == "B" else F[:, 0]
        for T in Tm[::4]:
            _assert_clear(_cylinder_surface(T, mod.footprint_radius, mod.height, spacing=0.008), facade_map, clear,
                          f"step {s.index} module {s.swing_module}", spacing=0.008)
    assert worst > 0


def test_plan_file_validates_against_schema_and_schema_is_current(planned):
    _, data = planned
    jsonschema.validate(data, json_schema())
    assert data["schema_version"] == "2.0.0" and data["robot"] == "W-Climbot"
    assert (ROOT / "schemas" / "plan.schema.json").read_text() == json_schema_text(), "run `make schema`"


def test_library_entry_point_matches_cli(planned, facade_map):
    plan, _ = planned
    again = bimclimb.plan(facade_map, START, GOAL, ROBOT)
    assert isinstance(again, Plan)
    assert [f.T_world_foothold for f in again.footholds] == [f.T_world_foothold for f in plan.footholds]


def test_old_plan_files_still_read(tmp_path):
    old = {"schema_version": "1.0.0", "footholds": [{"id": 0, "wall_id": 3, "T_world_foothold": np.eye(4).tolist()}]}
    p = tmp_path / "old.json"
    p.write_text(json.dumps(old))
    plan = read_plan(p)
    assert plan.footholds[0].wall_id == 3 and plan.footholds[0].module is None and plan.steps == []


def test_plan_versions_newer_major_refused_newer_minor_read(tmp_path):
    import warnings

    from bimclimb.errors import MapFormatError

    base = {"footholds": [{"id": 0, "wall_id": 3, "T_world_foothold": np.eye(4).tolist()}]}
    p = tmp_path / "p.json"
    p.write_text(json.dumps({"schema_version": "3.0.0", **base}))
    with pytest.raises(MapFormatError, match=r"p.json: .*3\.0\.0"):
        read_plan(p)
    p.write_text(json.dumps({"schema_version": "2.7.0", "future_field": 1, **base}))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = read_plan(p)
    assert plan.footholds[0].wall_id == 3 and any("2.7.0" in str(w.message) for w in caught)


def test_world_point_start_snaps_to_nearest_wall(facade_map, planned):
    plan, _ = planned
    f = plan.footholds[0]
    T = np.array(f.T_world_foothold)
    p = T[:3, 3] + 0.02 * T[:3, 2]   # 2 cm in front of the glass
    again = bimclimb.plan(facade_map, ",".join(f"{x:.9f}" for x in p), "11:0.9,0.6", ROBOT)
    assert again.footholds[0].wall_id == 11
    assert np.allclose(np.array(again.footholds[0].T_world_foothold)[:3, 3], T[:3, 3], atol=1e-8)


@pytest.mark.parametrize("goal, pattern", [
    ("12:0.4,3.1", r"^goal 12:0\.4,3\.1 is on no wall: \(0\.4, 3\.1\) lies outside wall 12 "),
    ("12:0.1,0.75", r"^goal 12:0\.1,0\.75 lies under frame (\d+)$"),
    ("3:0.3,0.95", r"^goal 3:0\.3,0\.95 covers marker 1$"),
    ("12:0.6,0.02", r"^goal 12:0\.6,0\.02 is too close to the wall's edge"),
    ("1,2,3", r"^goal 1,2,3 is on no wall: the nearest, wall \d+, is [\d.]+ m away$"),
    ("99:0.5,0.5", r"^goal 99:0\.5,0\.5 names wall 99; the map has walls 0\.\.24$"),
    ("nonsense", r"^goal 'nonsense' is neither"),
])
def test_bad_goals_are_named(map_file, facade_map, tmp_path, goal, pattern):
    out = tmp_path / "p.json"
    r = CliRunner().invoke(main, ["plan", str(map_file), "--start", START, "--goal", goal, "-o", str(out)])
    assert r.exit_code == 1 and not out.exists()
    line = r.output.strip().splitlines()[-1]
    assert line.startswith("bimclimb: error: ") and "Traceback" not in r.output
    m = re.match(pattern, line[len("bimclimb: error: "):])
    assert m, line
    if "frame" in pattern:  # the named frame really comes within the clearance of the module's body
        from bimclimb.plan.walls import WallIndex

        fr = facade_map.frames[int(m.group(1))]
        T = WallIndex(facade_map, ROBOT).walls[12].foothold(np.array([0.1, 0.75]))
        mod = ROBOT.modules.A
        body = _cylinder_surface(T, mod.footprint_radius, mod.height)
        from scipy.spatial import cKDTree

        S = _hull_samples(fr.hull.vertices, fr.hull.faces, body.min(0) - 0.05, body.max(0) + 0.05)
        assert cKDTree(S).query(body)[0].min() < ROBOT.planning.clearance


def test_no_path_names_the_walls_and_partial_plans_to_the_frontier(map_file, tmp_path):
    # cw3 (wall 4) is round the 90 degree outer corner this robot cannot turn
    out = tmp_path / "p.json"
    r = CliRunner().invoke(main, ["plan", str(map_file), "--start", START, "--goal", "4:0.6,0.75", "-o", str(out)])
    assert r.exit_code == 1 and not out.exists()
    assert re.search(r"no path: wall 4 \(goal\) cannot be reached from wall 11 \(start\): .* at wall (\d+); "
                     r"no collision-free step within joint limits joins wall", r.output), r.output
    r = CliRunner().invoke(main, ["plan", str(map_file), "--start", START, "--goal", "4:0.6,0.75", "-o", str(out),
                                  "--partial"])
    assert r.exit_code == 0, r.output
    plan = read_plan(out)
    assert plan.report.status == "partial" and "wall 4 (goal) cannot be reached" in plan.report.message
    frontier = int(re.search(r"at wall (\d+)", plan.report.message).group(1))
    assert plan.footholds[-1].wall_id == frontier


def test_planner_error_is_a_plan_error(facade_map):
    with pytest.raises(PlanError):
        bimclimb.plan(facade_map, START, "12:0.1,0.75")


def test_view_shows_footholds_swings_and_robot(planned, facade_map):
    import viser

    from bimclimb.preview import build_scene

    plan, _ = planned
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        h = build_scene(srv, facade_map, plan=plan)
        assert len(h.footholds) == len(plan.footholds) and len(h.swings) == len(h.robots) == len(plan.steps)
        for s, line, parts in zip(plan.steps, h.swings, h.robots):
            target = np.asarray(plan.footholds[s.to_foothold].T_world_foothold)
            np.testing.assert_allclose(line.points[-1, 1], target[:3, 3], atol=1e-5)      # swing ends on it
            assert len(parts) == len(ROBOT.capsules) + 2
            # the swinging module's body stands on the target foothold, half its height up
            module = parts[-1] if s.swing_module == "B" else parts[-2]
            np.testing.assert_allclose(module.position, target[:3, 3] + target[:3, 2] * ROBOT.modules.A.height / 2,
                                       atol=1e-6)
        h.checkboxes["plan"].value = False
        assert not any(n.visible for n in h.nodes["plan"])
    finally:
        srv.stop()


def test_export_plan_into_mcap(planned, map_file, tmp_path):
    from mcap.reader import make_reader

    out = tmp_path / "m.mcap"
    plan_path = tmp_path / "p.json"
    plan_path.write_text(planned[0].to_json())
    r = CliRunner().invoke(main, ["export", str(map_file), str(out), "--plan", str(plan_path), "-q"])
    assert r.exit_code == 0, r.output
    topics = {}
    with out.open("rb") as f:
        for _, ch, msg in make_reader(f).iter_messages():
            topics[ch.topic] = msg.data
    assert json.loads(topics["/bimclimb/plan"]) == json.loads(plan_path.read_text())
    assert "/bimclimb/plan/scene" in topics and "/bimclimb/scene" in topics


def test_nearest_feasible_foothold_to_a_point(facade_map):
    """Eq. 17's query: the valid foothold on a wall nearest a point (here: one under a frame)."""
    from bimclimb.plan.walls import WallIndex

    index = WallIndex(facade_map, ROBOT)
    g = index.walls[12]
    p = g.to_world(np.array([0.1, 0.75]))            # under the mullion at the wall's left edge
    assert index.check_footholds(12, np.array([[0.1, 0.75]]))[0][0] <= 0
    uv, slack = index.nearest_feasible(12, p, spacing=0.005)
    assert slack > 0 and index.check_footholds(12, uv[None])[0][0] > 0
    # brute force: no valid cup position on a fine random sample is closer by more than the grid
    rng = np.random.default_rng(5)
    samples = np.array([0.1, 0.75]) + rng.uniform(-0.4, 0.4, (4000, 2))
    ok = index.check_footholds(12, samples)[0] > 0
    best = np.linalg.norm(samples[ok] - [0.1, 0.75], axis=1).min()
    assert np.linalg.norm(uv - [0.1, 0.75]) <= best + 0.005
    # and its module body keeps the clearance from every frame: dense samples of their hulls
    mod = ROBOT.modules.A
    worst = _assert_clear(_cylinder_surface(g.foothold(uv), mod.footprint_radius, mod.height), facade_map,
                          ROBOT.planning.clearance, "nearest foothold")
    assert worst < ROBOT.planning.clearance + 0.01     # and it is the nearest: right against the frame


def test_hulls_let_the_cup_stand_where_the_cylinder_would_not(facade_map):
    # 0.13 m right of the mullion at wall 12's left edge: the mullion's enveloping cylinder
    # (radius 79 mm about its axis) reaches under the module, its hull (25 mm either side) does
    # not; a map without hulls (1.0) falls back to the cylinder and refuses the same point
    from bimclimb.plan.walls import WallIndex

    uv = np.array([[0.13, 0.75]])
    with_hulls = WallIndex(facade_map, ROBOT).check_footholds(12, uv)[0][0]
    bare = facade_map.model_copy(update={"frames": [f.model_copy(update={"hull": None}) for f in facade_map.frames]})
    without = WallIndex(bare, ROBOT).check_footholds(12, uv)
    assert with_hulls > 0
    assert without[0][0] <= 0 and without[1][0].startswith("lies under frame")


def test_long_strides_on_open_glass():
    # one 5 x 2 m pane with nothing on it: a 3.8 m walk takes ceil(3.8 / longest) = 5 steps
    # through the farthest-foothold rays (the longest step whose pre-suction point is within
    # the arm's stretch less the robot's reach margin); the 7.5 cm grid alone tops out at
    # 0.75 m, 6 steps
    from bimclimb.climbmap import ClimbingMap

    glass = {"id": 0, "guid": "pane", "ifc_class": "IfcPlate", "polygon": [[0, 0, 0], [5, 0, 0], [5, 0, 2], [0, 0, 2]],
             "normal": [0, -1, 0], "area": 10.0, "side": "exterior"}
    m = ClimbingMap.model_validate({"source": {"file": "pane.ifc", "sha256": "0" * 64, "schema": "IFC4",
                                               "length_unit_scale": 1.0}, "walls": [glass], "markers": [], "frames": []})
    k = ROBOT.kinematics
    stretch = k.l_2 + k.l_3 - max(ROBOT.planning.reach_margin, 0.005)
    longest = math.sqrt(stretch**2 - (k.d_b + ROBOT.planning.pre_suction_offset - k.d_a) ** 2)
    assert 0.76 < longest < 0.8
    plan = bimclimb.plan(m, "0:0.3,1.0", "0:4.1,1.0", ROBOT)
    X = np.array([np.array(f.T_world_foothold)[:3, 3] for f in plan.footholds])
    steps = np.linalg.norm(np.diff(X, axis=0), axis=1)
    assert plan.report.steps == math.ceil(3.8 / longest) == 5
    assert steps.max() <= longest + 1e-6 and steps[:-1].min() >= longest - 0.02


def test_inner_corner_transition():
    # two 2 x 2 m panes meeting at a 90 degree inner corner (both climbable sides face the same
    # room corner): the robot steps from one plane onto the other, as W-Climbot does, and the
    # transition step's feet are perpendicular
    from bimclimb.climbmap import ClimbingMap

    def pane(i, poly, n):
        P = np.asarray(poly, float)
        if np.cross(P[1] - P[0], P[2] - P[0]) @ np.asarray(n, float) < 0:
            P = P[::-1]
        return {"id": i, "guid": f"p{i}", "ifc_class": "IfcPlate", "polygon": P.tolist(), "normal": n, "area": 4.0,
                "side": "exterior"}

    m = ClimbingMap.model_validate({
        "source": {"file": "corner.ifc", "sha256": "0" * 64, "schema": "IFC4", "length_unit_scale": 1.0},
        "walls": [pane(0, [[0, 0, 0], [0, 0, 2], [2, 0, 2], [2, 0, 0]], [0, -1, 0]),
                  pane(1, [[2, 0, 0], [2, 0, 2], [2, -2, 2], [2, -2, 0]], [-1, 0, 0])],
        "markers": [], "frames": []})
    plan = bimclimb.plan(m, "0:0.5,1.0", "1:1.5,1.0", ROBOT)
    kinds = [s.kind for s in plan.steps]
    assert plan.report.status == "complete" and kinds.count("transition") == 1
    t = kinds.index("transition")
    a = np.array(plan.footholds[plan.steps[t].base_foothold].T_world_foothold)
    b = np.array(plan.footholds[plan.steps[t].to_foothold].T_world_foothold)
    assert abs(a[:3, 2] @ b[:3, 2]) < 1e-9                      # onto the perpendicular pane
    assert plan.footholds[-1].wall_id == 1
