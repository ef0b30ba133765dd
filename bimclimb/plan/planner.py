"""The climbing planner: wall sequence, footholds, single-step motion (seed 000 §2, §6.1; its
ref. [6]'s three levels, here searched together).

* **Wall level** — a graph of walls a single step can join (polygons within the robot's
  reach); a goal outside the start wall's component is refused naming both walls.
* **Foothold level** — lazy weighted A* over footholds: a grid of valid cup positions on each
  wall (:meth:`WallIndex.candidates`) and, onto a wall of another plane, the line of
  positions the 5-DoF arm can face (its end normal must lie in the plane of the base normal
  and the target normal).  Cost: one per step plus a clearance term under 1 per plan
  (fewest steps first, then clearance); heuristic: distance / longest stride.
* **Step level** — an edge is checked when A* pops it: IK within limits at the target, at its
  pre-suction point (offset along the target wall's normal, §6.1) and at the lift-off point
  above the foothold the swinging module leaves; the joint-space path through them (and, if
  that collides on one plane, through a raised mid-swing point) is sampled densely and
  checked against frames, obstacles and walls (:mod:`bimclimb.robot.collision`).
"""

from __future__ import annotations

import collections
import heapq
import math
import re
import time
from dataclasses import dataclass

import numpy as np

from ..errors import PlanError
from ..robot.collision import robot_contact, segment_segment, wall_triangles
from ..robot.kinematics import ik, link_frames, link_frames_batch
from ..robot.model import RobotModel, load_robot
from .format import Foothold, Plan, PlanReport, Step
from .walls import WallIndex

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


@dataclass(frozen=True)
class Endpoint:
    """A start or goal: a wall and in-plane coordinates (see :mod:`bimclimb.plan.walls`), or a
    world point (snapped to the nearest wall); ``heading_deg`` turns the foothold's x axis
    from the wall's u axis towards v (optional)."""

    wall: int | str | None = None
    uv: tuple[float, float] | None = None
    point: tuple[float, float, float] | None = None
    heading_deg: float | None = None
    text: str = ""

    @staticmethod
    def parse(spec: str, what: str = "start") -> "Endpoint":
        if isinstance(spec, Endpoint):
            return spec
        text = str(spec).strip()
        body, heading = text, None
        if "@" in text:
            body, h = text.rsplit("@", 1)
            try:
                heading = float(h)
            except ValueError:
                raise PlanError(f"{what} {text}: heading {h!r} is not a number of degrees") from None
        m = re.fullmatch(rf"\s*({_NUM})\s*,\s*({_NUM})\s*,\s*({_NUM})\s*", body)
        if m:
            return Endpoint(point=tuple(float(x) for x in m.groups()), heading_deg=heading, text=text)
        m = re.fullmatch(rf"\s*([^:\s]+)\s*:\s*({_NUM})\s*,\s*({_NUM})\s*", body)
        if m:
            return Endpoint(wall=m.group(1), uv=(float(m.group(2)), float(m.group(3))), heading_deg=heading, text=text)
        raise PlanError(f"{what} {text!r} is neither WALL:u,v (wall id or panel GlobalId) nor a world point x,y,z")


@dataclass
class _Node:
    wall: int
    uv: np.ndarray
    T: np.ndarray           # T_world_foothold
    clearance: float


class Planner:
    def __init__(self, climbing_map, robot: RobotModel, spacing: float = 0.075, weight: float = 2.5,
                 sample_step: float = 0.04, max_expansions: int = 4000):
        self.map = climbing_map
        self.robot = robot
        self.index = WallIndex(climbing_map, robot)
        self.spacing = spacing
        self.weight = weight
        self.sample_step = sample_step
        self.max_expansions = max_expansions
        k = robot.kinematics
        self.reach = k.d_a + k.l_2 + k.l_3 + k.d_b      # cup-to-cup bound
        self.stride = robot.max_stride
        self.edges_checked = 0
        self._join: dict[tuple[int, int], bool] = {}
        self.fail_why: collections.Counter = collections.Counter()   # why swings were refused

    # ---- endpoints -------------------------------------------------------------------
    def resolve(self, ep: Endpoint, what: str) -> _Node:
        idx = self.index
        if ep.point is not None:
            wid, uv = idx.snap(ep.point)
            g = idx.walls[wid]
            off = abs((np.asarray(ep.point) - g.origin) @ g.n)
            inside = g.edge_distance(uv)[0]
            gap = math.hypot(off, max(0.0, -inside))
            if gap > 0.05:
                raise PlanError(f"{what} {ep.text} is on no wall: the nearest, wall {wid}, is {gap:.3g} m away")
        else:
            wid = idx.wall_of(str(ep.wall), f"{what} {ep.text}")
            uv = np.asarray(ep.uv, float)
            g = idx.walls[wid]
        if g.edge_distance(uv)[0] < 0:
            hi = g.poly2.max(axis=0)
            raise PlanError(f"{what} {ep.text} is on no wall: ({uv[0]:.3g}, {uv[1]:.3g}) lies outside wall {wid} "
                            f"(u in [0, {hi[0]:.3g}], v in [0, {hi[1]:.3g}] m)")
        slack, why = idx.check_footholds(wid, uv[None])
        if slack[0] <= 0:
            raise PlanError(f"{what} {ep.text} {why[0]}")
        heading = None
        if ep.heading_deg is not None:
            a = math.radians(ep.heading_deg)
            heading = math.cos(a) * g.u + math.sin(a) * g.v
        return _Node(wid, uv, g.foothold(uv, heading), float(slack[0]))

    # ---- wall graph ------------------------------------------------------------------
    def wall_component(self, start_wall: int, goal_wall: int | None = None) -> dict[int, int]:
        """Walls reachable from ``start_wall`` by steps: wall -> predecessor.  Best-first
        towards ``goal_wall`` (by centre distance), stopping when it is reached, so only the
        walls between start and goal are examined unless the goal is unreachable."""
        idx = self.index
        seen = {start_wall: -1}
        target = idx.walls[goal_wall].centre if goal_wall is not None else None

        def key(w):
            return 0.0 if target is None else float(np.linalg.norm(idx.walls[w].centre - target))

        heap = [(key(start_wall), start_wall)]
        while heap:
            _, w = heapq.heappop(heap)
            if w == goal_wall:
                break
            g = idx.walls[w]
            for w2 in idx.walls_near(g.centre, g.radius + self.reach):
                w2 = int(w2)
                if w2 in seen:
                    continue
                if len(idx.candidates(w2, self.spacing)[0]) == 0:
                    continue
                if self._joinable_cached(w, w2):
                    seen[w2] = w
                    heapq.heappush(heap, (key(w2), w2))
        return seen

    def joinable(self, a: int, b: int) -> bool:
        """Can one step join walls a and b?  Their polygons are within the robot's reach, the
        angle between their climbable sides' normals is under 135 degrees (no stepping round a
        pane to its back)."""
        ga, gb = self.index.walls[a], self.index.walls[b]
        if float(ga.n @ gb.n) < -0.7:
            return False
        if self._polygon_gap(a, b) > self.reach:
            return False
        if abs(float(ga.n @ gb.n)) > 1 - 1e-6:
            return True  # parallel planes (adjacent panels, across a frame): the search decides
        return self._transition_feasible(a, b) or self._transition_feasible(b, a)

    def _transition_feasible(self, a: int, b: int, tries: int = 12) -> bool:
        """Is there one collision-free step within limits from a foothold on wall a onto wall
        b (another plane)?  Tried from the ``tries`` valid footholds of a nearest to b."""
        idx = self.index
        ga, gb = idx.walls[a], idx.walls[b]
        uv, X, _ = idx.candidates(a, self.spacing)
        if not len(uv):
            return False
        d = segment_segment(X[:, None], X[:, None], gb.poly3[None], np.roll(gb.poly3, -1, 0)[None]).min(axis=1)
        for i in np.argsort(d)[:tries]:
            T = ga.foothold(uv[i])
            luv, LX, _ = self._line_candidates(T[:3, 3], T[:3, 2], b)
            if not len(luv):
                continue
            close = np.linalg.norm(LX - T[:3, 3], axis=1) <= self.reach
            for j in np.nonzero(close)[0][:: max(1, int(close.sum()) // 8)]:
                if self.check_step(T, "A", None, None, self._target_pose(T, gb, luv[j])) is not None:
                    return True
        return False

    def _polygon_gap(self, a: int, b: int) -> float:
        A, B = self.index.walls[a].poly3, self.index.walls[b].poly3
        d = segment_segment(A[:, None], np.roll(A, -1, 0)[:, None], B[None], np.roll(B, -1, 0)[None])
        return float(d.min())

    # ---- neighbours ------------------------------------------------------------------
    def neighbours(self, node: _Node, allowed: set[int], extra: dict[int, list[_Node]], goal=None):
        """Footholds one step from ``node``: per wall within reach, (wall, uv, world, clearance)
        of the grid candidates, the ``extra`` nodes (the goal) and, on the node's own plane, the
        farthest valid foothold along rays fanned about the direction to ``goal`` (a world
        point), so that long strides are not cut short by the grid's spacing."""
        idx = self.index
        k = self.robot.kinematics
        p = node.T[:3, 3]
        n = node.T[:3, 2]
        J2 = p + k.d_a * n
        lo, hi = abs(k.l_2 - k.l_3), self._arm_reach()
        h = self.robot.planning.pre_suction_offset
        out = []
        near = [int(w2) for w2 in idx.walls_near(p, self.reach)
                if (allowed is None or int(w2) in allowed)
                and (int(w2) == node.wall or self._joinable_cached(node.wall, int(w2)))]
        far = self._far_candidates(p, n, [w2 for w2 in near if self._coplanar(w2, p, n)], goal)
        for w2 in near:
            g = idx.walls[w2]
            dot = float(n @ g.n)
            if abs(dot) > 1 - 1e-6:
                uv, X, cl = idx.candidates(w2, self.spacing)
                more = [(e.uv, e.T[:3, 3], e.clearance) for e in extra.get(w2, [])] + far.get(w2, [])
                if more:
                    uv = np.vstack([uv] + [np.asarray(m[0], float)[None] for m in more])
                    X = np.vstack([X] + [np.asarray(m[1], float)[None] for m in more])
                    cl = np.concatenate([cl, [m[2] for m in more]])
            else:
                uv, X, cl = self._line_candidates(p, n, w2)
            if len(uv) == 0:
                continue
            r = np.linalg.norm(X + k.d_b * g.n - J2, axis=1)              # joint 4 at the foothold
            r_pre = np.linalg.norm(X + (k.d_b + h) * g.n - J2, axis=1)     # and at its pre-suction point
            ok = (r_pre <= hi) & (r >= lo) & (np.linalg.norm(X - p, axis=1) > 1e-9)
            sel = np.nonzero(ok)[0]
            if len(sel):
                out.append((w2, uv[sel], X[sel], cl[sel]))
        return out

    def _arm_reach(self) -> float:
        """How far joint 4 may be from joint 2 for a planned step: the arm's full stretch less
        the robot's ``reach_margin`` (at least 5 mm: off the singular stretch)."""
        k = self.robot.kinematics
        return k.l_2 + k.l_3 - max(self.robot.planning.reach_margin, 0.005)

    def _coplanar(self, w2: int, p, n) -> bool:
        g = self.index.walls[w2]
        return float(n @ g.n) > 1 - 1e-6 and abs(float((g.origin - p) @ n)) < 1e-6

    FAN_DEG = (0.0, -8.0, 8.0, -20.0, 20.0, -40.0, 40.0)

    def _far_candidates(self, p, n, walls: list[int], goal) -> dict[int, list]:
        """wall -> [(uv, world, clearance)]: on each ray from ``p`` in the plane, fanned about
        the direction to ``goal``, the farthest valid foothold (1 cm apart, out to the longest
        step whose pre-suction point is within :meth:`_arm_reach`) and the wall it lies on."""
        if goal is None or not walls:
            return {}
        k = self.robot.kinematics
        h = self.robot.planning.pre_suction_offset
        reach = self._arm_reach()
        rmax = math.sqrt(max(reach**2 - (k.d_b + h - k.d_a) ** 2, 0.0))
        to_goal = np.asarray(goal, float) - p
        to_goal -= (to_goal @ n) * n
        dist = float(np.linalg.norm(to_goal))
        if dist < 1e-9 or rmax <= 0:
            return {}
        rmax = min(rmax, dist)
        e1 = to_goal / dist
        e2 = np.cross(n, e1)
        a = np.radians(self.FAN_DEG)
        D = np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2                # (A, 3)
        radii = rmax - 0.01 * np.arange(int(0.4 * rmax / 0.01) + 1)          # farthest first
        pts = p + radii[None, :, None] * D[:, None, :]                       # (A, R, 3)
        flat = pts.reshape(-1, 3)
        best = np.full(len(flat), -1)
        slack_all = np.zeros(len(flat))
        mod = self.robot.modules.A
        idx = self.index
        for w2 in walls:
            g = idx.walls[w2]
            uv = g.to_uv(flat)
            inside = np.nonzero((g.edge_distance(uv) > mod.cup_radius) & (best < 0))[0]
            if not len(inside):
                continue
            slack, _ = idx.check_footholds(w2, uv[inside])
            firm = slack > idx.LIFT_SLACK
            good = inside[firm]
            best[good] = w2
            slack_all[good] = slack[firm]
        out: dict[int, list] = {}
        B = best.reshape(len(a), len(radii))
        for i in range(len(a)):
            j = np.nonzero(B[i] >= 0)[0]
            if len(j):
                f = i * len(radii) + j[0]
                w2 = int(best[f])
                out.setdefault(w2, []).append((idx.walls[w2].to_uv(flat[f]), flat[f], float(slack_all[f])))
        return out

    def _joinable_cached(self, a, b):
        key = (a, b) if a < b else (b, a)
        got = self._join.get(key)
        if got is None:
            got = self._join[key] = self.joinable(a, b)
        return got

    def _line_candidates(self, p, n, w2):
        """Valid footholds on wall w2 (another plane) that the arm standing at p can face."""
        idx = self.index
        g = idx.walls[w2]
        m = np.cross(n, g.n)
        m /= np.linalg.norm(m)
        # points x = origin + u*U + v*V with (x - p).m = 0
        a, b, c = g.u @ m, g.v @ m, (g.origin - p) @ m
        hi = g.poly2.max(axis=0)
        if abs(a) >= abs(b):
            vs = np.arange(self.spacing / 2, hi[1], self.spacing / 2)
            us = -(c + b * vs) / a
        else:
            us = np.arange(self.spacing / 2, hi[0], self.spacing / 2)
            vs = -(c + a * us) / b
        uv = np.stack([us, vs], axis=1)
        uv = uv[g.edge_distance(uv) > self.robot.modules.A.cup_radius] if len(uv) else uv
        if len(uv) == 0:
            return uv, np.zeros((0, 3)), np.zeros(0)
        slack, _ = idx.check_footholds(w2, uv)
        keep = slack > idx.LIFT_SLACK
        uv = uv[keep]
        return uv, g.to_world(uv).reshape(-1, 3), slack[keep]

    @staticmethod
    def _target_pose(T_base, g, uv):
        x = T_base[:3, 0]
        x = x - (x @ g.n) * g.n
        if np.linalg.norm(x) < 1e-6:
            x = T_base[:3, 1] - (T_base[:3, 1] @ g.n) * g.n
        return g.foothold(uv, x)

    # ---- step check ------------------------------------------------------------------
    def check_step(self, T_base, base_module: str, T_from, q_start, T_to):
        """(q waypoints (k, 5), swing points (k, 3), pre-suction point, clearance) or None."""
        self.edges_checked += 1
        h = self.robot.planning.pre_suction_offset
        inv = np.linalg.inv(T_base)

        def solve(T):
            return ik(self.robot, inv @ T, base=base_module).solutions

        T_pre = T_to.copy()
        T_pre[:3, 3] += h * T_to[:3, 2]
        sol_t = solve(T_to)
        if not len(sol_t):
            self.fail_why["unreachable-target"] += 1
            return None
        sol_p = solve(T_pre)
        if not len(sol_p):
            self.fail_why["unreachable-pre-suction"] += 1
            return None
        lift = None
        if T_from is not None:
            T_lift = T_from.copy()
            T_lift[:3, 3] += h * T_from[:3, 2]
            sol_l = solve(T_lift)
            if not len(sol_l):
                self.fail_why["unreachable-lift-off"] += 1
                return None
            lift = sol_l[np.argmin(np.abs(sol_l - q_start).sum(1))]
        same_plane = all(float(T_base[:3, 2] @ T[:3, 2]) > 1 - 1e-9
                         and abs(float((T[:3, 3] - T_base[:3, 3]) @ T_base[:3, 2])) < 1e-6
                         for T in ((T_to,) if T_from is None else (T_to, T_from)))
        obstacles = self._obstacles_near(T_base, same_plane)
        # over a frame (same plane only): lift straight up to a safe height above the frames the
        # straight swing would cross, move over at that height, then down to the pre-suction point
        rise = 0.0
        if lift is not None and abs(float(T_from[:3, 2] @ T_to[:3, 2])) > 1 - 1e-6:
            rise = self._arch_height(T_from, T_to, obstacles[0])
        elbow = link_frames_batch(self.robot, sol_p, base_module)[:, 3, 2, 3]
        for extra in ((0.0, 0.08) if rise > h else (None,)):
            ups = []
            if extra is not None:
                for T0 in (T_from, T_to):
                    T_up = T0.copy()
                    T_up[:3, 3] += (rise + extra) * T0[:3, 2]
                    ups.append(solve(T_up))
                if not len(ups[0]) or not len(ups[1]):
                    self.fail_why["unreachable-arch"] += 1
                    return None
            # branches: pre-suction solutions, elbow farthest from the base wall first, each with
            # its nearest target solution
            for i in np.argsort(-elbow)[:2]:
                qp = sol_p[i]
                qt = sol_t[np.argmin(np.abs(sol_t - qp).sum(1))]
                if ups:
                    u0 = ups[0][np.argmin(np.abs(ups[0] - lift).sum(1))]
                    u1 = ups[1][np.argmin(np.abs(ups[1] - qp).sum(1))]
                    ways = [q_start, lift, u0, u1, qp, qt]
                else:
                    ways = ([q_start, lift] if lift is not None else []) + [qp, qt]
                res = self._path_clear(T_base, base_module, ways, obstacles)
                if res is not None:
                    Q = np.array(ways)
                    swing = np.array([self._swing_point(T_base, base_module, q) for q in Q])
                    return Q, swing, T_pre[:3, 3].copy(), res
        return None

    def _arch_height(self, T_from, T_to, fi) -> float:
        """How high above the target plane the swinging cup must pass so that its module (a
        cylinder standing on the cup) clears the frames the straight swing would cross: the
        highest point of each (of its hull where the map has one) plus the clearance and 2 cm."""
        if not len(fi):
            return 0.0
        shapes = self.index.shapes
        mod = self.robot.modules.A
        n = T_to[:3, 2]
        a, b = T_from[:3, 3], T_to[:3, 3]
        clear = self.robot.planning.clearance
        d = shapes.capsule_slack(a[None], b[None], 0.0, fi, below=mod.footprint_radius + clear)[0]
        crossed = fi[d < mod.footprint_radius + clear]
        if not len(crossed):
            return 0.0
        tops = []
        for j in crossed:
            hull = shapes.hulls.get(int(j))
            tops.append(float(((hull[0] - b) @ n).max()) if hull is not None else
                        max(float((shapes.p0[j] - b) @ n), float((shapes.p1[j] - b) @ n)) + float(shapes.r[j]))
        return max(tops) + clear + 0.02

    def _swing_point(self, T_base, base_module, q):
        F = link_frames(self.robot, q, base_module)
        T = F[5] if base_module == "A" else F[0]
        return (T_base @ T)[:3, 3]

    def _obstacles_near(self, T_base, same_plane: bool = False):
        idx = self.index
        k = self.robot.kinematics
        c = T_base[:3, 3] + k.d_a * T_base[:3, 2]
        r = k.l_2 + k.l_3 + k.d_b + max(cap.radius for cap in self.robot.capsules) + self.robot.modules.A.footprint_radius
        fi = idx.frames_near(c, r)
        wi = idx.walls_near(c, r)
        # on a step within one plane, the walls of that plane are checked at once through the
        # plane (a capsule above it is above every polygon in it); the others by their triangles
        n0, o0 = T_base[:3, 2], T_base[:3, 3]
        coplanar = [w for w in wi if same_plane and float(idx.walls[w].n @ n0) > 1 - 1e-9
                    and abs(float((idx.walls[w].poly3[0] - o0) @ n0)) < 1e-6]
        wi = [w for w in wi if w not in set(coplanar)]
        walls = wall_triangles([idx.walls[w].poly3 for w in wi], wi)
        return fi, walls, ((n0, o0) if coplanar else None)

    def _path_clear(self, T_base, base_module, ways, obstacles) -> float | None:
        """Sample the joint path through ``ways``; its smallest clearance, or None if any
        sample comes closer than the robot's clearance (the reason counted in ``fail_why``)."""
        fi, walls, plane = obstacles
        qs = []
        for qa, qb in zip(ways[:-1], ways[1:]):
            n = max(2, int(math.ceil(np.abs(qb - qa).max() * 0.8 / self.sample_step)) + 1)
            t = np.linspace(0, 1, n)[:-1]
            qs.append(qa + t[:, None] * (qb - qa))
        qs.append(np.asarray(ways[-1])[None])
        F = T_base[None, None] @ link_frames_batch(self.robot, np.vstack(qs), base_module)   # (s, 6, 4, 4)
        swing = "B" if base_module == "A" else "A"
        best, contact = robot_contact(self.robot, F, self.index.shapes, fi, self.robot.planning.clearance,
                                      modules=(swing,), walls=walls, plane=plane)
        if contact is not None:
            self.fail_why[contact.kind] += 1
            return None
        return best

    # ---- search ----------------------------------------------------------------------
    def plan(self, start: Endpoint, goal: Endpoint, partial: bool = False) -> Plan:
        t0 = time.perf_counter()
        self.edges_checked = 0
        s = self.resolve(start, "start")
        g = self.resolve(goal, "goal")
        comp = self.wall_component(s.wall, g.wall)
        if g.wall not in comp:
            blocked = {}
            for w in comp:
                gw = self.index.walls[w]
                for w2 in self.index.walls_near(gw.centre, gw.radius + self.reach):
                    w2 = int(w2)
                    if w2 not in comp and float(gw.n @ self.index.walls[w2].n) >= -0.7 \
                            and self._polygon_gap(w, w2) <= self.reach:
                        blocked.setdefault(w, []).append(w2)
            pool = list(blocked) or list(comp)
            closest = min(pool, key=lambda w: np.linalg.norm(self.index.walls[w].centre - g.T[:3, 3]))
            if blocked:
                tail = (f"; no collision-free step within joint limits joins wall{'s' if len(blocked) > 1 else ''} "
                        f"{', '.join(map(str, sorted(blocked)))} to wall"
                        f"{'s' if len({x for v in blocked.values() for x in v}) > 1 else ''} "
                        f"{', '.join(map(str, sorted({x for v in blocked.values() for x in v})))}")
            else:
                tail = "; no other wall is within a step of them"
            msg = (f"no path: wall {g.wall} (goal) cannot be reached from wall {s.wall} (start): the walls "
                   f"steps can join from the start end at wall {closest}{tail}")
            if not partial:
                raise PlanError(msg)
            found = self.index.nearest_feasible(closest, g.T[:3, 3], spacing=self.spacing / 2,
                                                radius=self.index.walls[closest].radius * 2)
            if found is None:
                raise PlanError(msg)
            gw = self.index.walls[closest]
            proxy = _Node(closest, found[0], gw.foothold(found[0]), found[1])
            result = self._search(s, proxy, set(comp), True, t0)
            return result.model_copy(update={"report": result.report.model_copy(
                update={"status": "partial", "message": msg})})
        return self._search(s, g, None, partial, t0)  # any wall: joinability is checked lazily

    def _h(self, node, goal):  # node.T must be set
        return float(np.linalg.norm(node.T[:3, 3] - goal.T[:3, 3])) / self.stride

    def _step_cost(self, clearance):
        return 1.0 + 0.01 * max(0.0, 0.1 - min(clearance, 0.1)) / 0.1

    def _search(self, s, g, allowed, partial, t0, msg=None):
        nodes = [s]
        key = {(s.wall, round(float(s.uv[0]), 6), round(float(s.uv[1]), 6)): 0}
        parent = {0: None}
        gscore = {0: 0.0}
        qend = {0: None}
        steps = {}
        closed = set()
        extra = {g.wall: [g]}
        goal_key = (g.wall, round(float(g.uv[0]), 6), round(float(g.uv[1]), 6))
        tie = 0
        heap = [(self.weight * self._h(s, g), self._h(s, g), tie, 0, None, 0.0)]
        best_node, best_h = 0, self._h(s, g)
        expanded = 0
        goal_id = None
        while heap:
            f, hh, _, nid, par, gval = heapq.heappop(heap)
            if nid in closed:
                continue
            if par is not None:
                base = nodes[par]
                k_step = self._depth(par, parent)
                base_module = "A" if k_step % 2 == 0 else "B"
                gp = parent[par]
                tgt = nodes[nid]
                if tgt.T is None or tgt is not g:
                    tgt.T = self._target_pose(base.T, self.index.walls[tgt.wall], tgt.uv)
                res = self.check_step(base.T, base_module, nodes[gp].T if gp is not None else None,
                                      qend[par], tgt.T)
                if res is None:
                    continue
                parent[nid] = par
                gscore[nid] = gval
                qend[nid] = res[0][-1]
                steps[nid] = res
            closed.add(nid)
            expanded += 1
            if hh < best_h:
                best_node, best_h = nid, hh
            node = nodes[nid]
            if node.wall == g.wall and np.allclose(node.uv, g.uv, atol=1e-9):
                goal_id = nid
                break
            if expanded > self.max_expansions:
                break
            gpos = g.T[:3, 3]
            for w2, uvs, Xs, cls in self.neighbours(node, allowed, extra, gpos):
                hs = np.linalg.norm(Xs - gpos, axis=1) / self.stride
                costs = 1.0 + 0.01 * np.maximum(0.0, 0.1 - np.minimum(cls, 0.1)) / 0.1
                for i in range(len(uvs)):
                    kk = (w2, round(float(uvs[i, 0]), 6), round(float(uvs[i, 1]), 6))
                    j = key.get(kk)
                    if j is None:
                        j = len(nodes)
                        key[kk] = j
                        nodes.append(g if kk == goal_key else _Node(w2, uvs[i], None, float(cls[i])))
                    elif j in closed:
                        continue
                    gv = gval + float(costs[i])
                    tie += 1
                    heapq.heappush(heap, (gv + self.weight * float(hs[i]), float(hs[i]), tie, j, nid, gv))
        if goal_id is None:
            b = nodes[best_node]
            why = msg or (f"no path: wall {g.wall} (goal) cannot be reached from wall {s.wall} (start) by "
                          f"collision-free steps within joint limits ({expanded} footholds expanded"
                          f"{', search limit reached' if expanded > self.max_expansions else ''}); the closest "
                          f"foothold reached is on wall {b.wall}, {np.linalg.norm(b.T[:3, 3] - g.T[:3, 3]):.3g} m from the goal")
            if not partial:
                raise PlanError(why)
            return self._assemble(best_node, nodes, parent, steps, s, g, t0, expanded, "partial", why)
        return self._assemble(goal_id, nodes, parent, steps, s, g, t0, expanded, "complete", None)

    @staticmethod
    def _depth(nid, parent):
        d = 0
        while parent[nid] is not None:
            nid = parent[nid]
            d += 1
        return d

    def _assemble(self, last, nodes, parent, steps, s, g, t0, expanded, status, message) -> Plan:
        chain = []
        nid = last
        while nid is not None:
            chain.append(nid)
            nid = parent[nid]
        chain.reverse()
        footholds = []
        for k, nid in enumerate(chain):
            n = nodes[nid]
            footholds.append(Foothold(id=k, wall_id=n.wall, T_world_foothold=n.T.tolist(),
                                      module="A" if k % 2 == 0 else "B", uv=[float(n.uv[0]), float(n.uv[1])],
                                      clearance=round(n.clearance, 6)))
        out_steps = []
        transitions = 0
        for k in range(1, len(chain)):
            Q, swing, pre, clearance = steps[chain[k]]
            a, b = nodes[chain[k - 1]], nodes[chain[k]]
            same_plane = abs(float(a.T[:3, 2] @ b.T[:3, 2])) > 1 - 1e-6 and abs(float((b.T[:3, 3] - a.T[:3, 3]) @ a.T[:3, 2])) < 1e-6
            kind = "same-wall" if a.wall == b.wall else ("across-gap" if same_plane else "transition")
            transitions += kind == "transition"
            out_steps.append(Step(
                index=k - 1, base_module="A" if (k - 1) % 2 == 0 else "B", swing_module="B" if (k - 1) % 2 == 0 else "A",
                base_foothold=k - 1, from_foothold=k - 2 if k >= 2 else None, to_foothold=k, kind=kind,
                q=Q.tolist(), swing_waypoints=swing.tolist(), pre_suction=pre.tolist(), clearance=round(clearance, 6)))
        dist = float(np.linalg.norm(g.T[:3, 3] - s.T[:3, 3]))
        walls = []
        for nid in chain:
            if not walls or walls[-1] != nodes[nid].wall:
                walls.append(nodes[nid].wall)
        report = PlanReport(
            status=status, message=message, steps=len(out_steps),
            lower_bound_steps=int(math.ceil(dist / self.stride - 1e-9)) + transitions,
            distance=round(dist, 6), transitions=transitions, walls=walls,
            seconds=round(time.perf_counter() - t0, 6), expanded=expanded, edges_checked=self.edges_checked)
        src = self.map.source
        return Plan(robot=self.robot.name, map_source=f"{src.file} sha256:{src.sha256}", footholds=footholds,
                    steps=out_steps, report=report)


def plan_climb(climbing_map, start, goal, robot=None, partial: bool = False, **options) -> Plan:
    """Plan a climb on ``climbing_map`` from ``start`` to ``goal`` (``Endpoint`` or spec text)."""
    if robot is None or not isinstance(robot, RobotModel):
        robot = load_robot(robot)
    planner = Planner(climbing_map, robot, **options)
    return planner.plan(Endpoint.parse(start, "start"), Endpoint.parse(goal, "goal"), partial=partial)
