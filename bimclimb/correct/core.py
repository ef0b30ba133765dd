"""Eq. 15-18 of seed 000: the corrected foothold of one climbing step.

Given the map, the plan, a step index and the *actual* base pose (eq. 18: from a localised
swinging end and the joint readings, or dead reckoning), :func:`correct_step` returns the
foothold that keeps the ideal attaching orientation (eq. 16, walls are planar) and takes the
point of the ideal foothold's wall nearest the ideal position (eq. 17) such that

* the whole suction cup lies on glass, clear of the wall's edges, its markers and frames
  (:meth:`bimclimb.plan.walls.WallIndex.check_footholds`, the planner's own test);
* inverse kinematics from the actual base exists within joint limits, at the foothold and at
  its pre-suction point (offset along the wall normal, §6.1);
* the robot does not collide there (:func:`bimclimb.robot.collision.check_configuration`:
  trunk capsules against frames, hulls and walls; modules against frames).

A 5-DoF arm cannot tilt its end out of the arm's plane, and an actual base is never exactly
parallel to the wall: the target normal is turned into the arm's plane by the smallest angle
(reported as ``tilt_deg``, bounded by ``max_tilt_deg``) and the suction cup's alignment on
contact (§6.3) takes up the rest.

When no point of the wall within ``search_radius`` passes, the remaining footholds are
re-planned from the actual base (the paper's multi-step correction) and the correction is the
new plan's first foothold (``status == "replanned"``, ``replanned`` the new plan).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import BimclimbError, PlanError
from ..kernels.se3 import invert
from ..robot.kinematics import fk, ik
from ..robot.model import RobotModel, load_robot


class CorrectionError(BimclimbError):
    """A correction that cannot be made: a plan of another map, a step no wall can hold..."""


@dataclass(frozen=True)
class BaseEstimate:
    """Where the controller believes its base (attached) module is.

    ``source``: ``"localized"`` (eq. 18 from a marker fix this step), ``"dead-reckoning"``
    (forward kinematics from an older fix, ``age_steps`` steps ago), or ``"plan"`` (no fix
    at all: the planned base foothold).  ``sigma_position_m``: 1-sigma position uncertainty."""

    T_world_base: np.ndarray
    source: str = "plan"
    fix_step: int | None = None
    age_steps: int = 0
    sigma_position_m: float | None = None


@dataclass(frozen=True)
class Correction:
    step: int
    base_module: str
    swing_module: str
    wall_id: int
    status: str                          # "ideal" | "shifted" | "replanned"
    T_world_foothold_ideal: np.ndarray
    T_world_foothold: np.ndarray
    shift_m: float                       # |corrected - ideal| (m)
    q: np.ndarray                        # joint solution at the corrected foothold (rad, A -> B)
    q_pre: np.ndarray                    # at its observation point (else its pre-suction point)
    T_world_pre: np.ndarray              # the observation (else pre-suction) pose of the swinging module
    base: BaseEstimate
    tilt_deg: float                      # target normal turned into the arm's plane by this
    replanned: object | None = None      # a bimclimb.plan.Plan for the remaining climb
    message: str = ""
    warnings: list = field(default_factory=list)
    ms: float = 0.0

    def to_json(self) -> dict:
        def mat(a):
            return [[float(v) for v in row] for row in np.asarray(a)]

        b = self.base
        out = {
            "step": self.step, "base_module": self.base_module, "swing_module": self.swing_module,
            "wall_id": self.wall_id, "status": self.status,
            "T_world_foothold_ideal": mat(self.T_world_foothold_ideal),
            "T_world_foothold": mat(self.T_world_foothold),
            "shift_mm": round(self.shift_m * 1000, 4),
            "q": [float(v) for v in self.q], "q_pre": [float(v) for v in self.q_pre],
            "T_world_pre": mat(self.T_world_pre),
            "base": {"T_world_base": mat(b.T_world_base), "source": b.source, "fix_step": b.fix_step,
                     "age_steps": b.age_steps,
                     "sigma_position_mm": None if b.sigma_position_m is None else round(b.sigma_position_m * 1000, 4)},
            "tilt_deg": round(self.tilt_deg, 6),
            "replanned": None if self.replanned is None else self.replanned.model_dump(mode="json"),
            "message": self.message, "warnings": list(self.warnings), "ms": round(self.ms, 3),
        }
        return out


# ----------------------------------------------------------------------------------------------
# eq. 18 and the 5-DoF alignment
# ----------------------------------------------------------------------------------------------
def base_from_end(robot: RobotModel, T_world_end, q, base_module: str) -> np.ndarray:
    """Eq. 18: ``T_world_base = T_world_end · T_end_base``, ``T_end_base`` from the joint
    readings ``q`` (forward kinematics, ``fk(q, base) = T_base_end``)."""
    return np.asarray(T_world_end, float) @ invert(fk(robot, q, base=base_module))


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a to unit vector b (Rodrigues)."""
    v = np.cross(a, b)
    s = np.linalg.norm(v)
    c = float(a @ b)
    if s < 1e-15:
        return np.eye(3)
    from ..kernels.se3 import exp_so3

    return exp_so3(v / s * math.atan2(s, c))


def aligned_target(robot: RobotModel, T_world_base, T_world_target, base_module: str) -> tuple[np.ndarray, float]:
    """The target turned, by the smallest angle, so that its normal lies in the arm's plane
    (spanned by the base normal and the base-to-target vector: the condition for a 5-DoF
    I-T-T-T-I arm).  Returns (T_world_target', angle in rad)."""
    T_b = np.asarray(T_world_base, float)
    T_t = np.asarray(T_world_target, float)
    zb = T_b[:3, 2]
    c = T_t[:3, 3] - T_b[:3, 3]
    m = np.cross(zb, c)
    nm = np.linalg.norm(m)
    if nm < 1e-9:
        return T_t, 0.0
    m /= nm
    n = T_t[:3, 2]
    n2 = n - (n @ m) * m
    n2 /= np.linalg.norm(n2)
    R = _rotation_between(n, n2)
    out = T_t.copy()
    out[:3, :3] = R @ T_t[:3, :3]
    return out, math.acos(max(-1.0, min(1.0, float(n @ n2))))


# ----------------------------------------------------------------------------------------------
# plan against map
# ----------------------------------------------------------------------------------------------
def check_plan_matches_map(climbing_map, plan, plan_origin: str = "plan", wall_tolerance: float = 0.05) -> None:
    """Raise :class:`CorrectionError` when ``plan`` was not made on ``climbing_map``: a map
    source hash that differs, a wall id the map does not have, a foothold off its wall."""
    src = climbing_map.source
    ms = plan.map_source
    if ms:
        sha = ms.split("sha256:")[-1].strip() if "sha256:" in ms else None
        if sha and sha != src.sha256:
            raise CorrectionError(f"{plan_origin}: plan was made on another map ({ms}); this map is "
                                  f"{src.file} sha256:{src.sha256}")
    n = len(climbing_map.walls)
    for f in plan.footholds:
        if f.wall_id is None:
            continue
        if not 0 <= f.wall_id < n:
            raise CorrectionError(f"{plan_origin}: foothold {f.id} stands on wall {f.wall_id}; the map has walls 0..{n - 1}")
        w = climbing_map.walls[f.wall_id]
        p = np.asarray(f.T_world_foothold, float)[:3, 3]
        off = abs(float((p - np.asarray(w.polygon[0], float)) @ np.asarray(w.normal, float)))
        if off > wall_tolerance:
            raise CorrectionError(f"{plan_origin}: foothold {f.id} lies {off:.3g} m off its wall {f.wall_id} "
                                  f"({w.guid}): the plan is not of this map")


# ----------------------------------------------------------------------------------------------
# the corrector
# ----------------------------------------------------------------------------------------------
class Corrector:
    """Corrections for one map, plan and robot (the wall index and obstacles built once).

    ``search_radius``: how far (m) from the ideal a corrected foothold may move within one
    step; ``resolution``: the grid of the search (m; the winner is then refined by bisection
    towards the ideal to ``resolution / 64``); ``max_tilt_deg``: the largest turn of the
    target normal into the arm's plane; ``observe_offset``: the observation point's distance
    off the glass (default: the robot's ``pre_suction_offset``); the pre-suction point (at
    ``pre_suction_offset``) must be reachable and collision-free, the observation point is
    returned as ``q_pre`` / ``T_world_pre`` when the arm reaches it (else the pre-suction point)."""

    def __init__(self, climbing_map, plan, robot: RobotModel | None = None, *, search_radius: float = 0.25,
                 resolution: float = 0.005, max_tilt_deg: float = 5.0, observe_offset: float | None = None,
                 replan: bool = True, plan_origin: str = "plan", check: bool = True):
        from ..plan.walls import WallIndex

        self.map = climbing_map
        self.robot = robot if isinstance(robot, RobotModel) else load_robot(robot)
        if check:
            check_plan_matches_map(climbing_map, plan, plan_origin)
        self.plan = plan
        self.index = WallIndex(climbing_map, self.robot)
        self.search_radius = float(search_radius)
        self.resolution = float(resolution)
        self.max_tilt = math.radians(max_tilt_deg)
        self.observe_offset = float(self.robot.planning.pre_suction_offset if observe_offset is None else observe_offset)
        self.replan = replan

    # ---- pieces ----------------------------------------------------------------------
    def step_of(self, k: int):
        steps = self.plan.steps
        if not 0 <= k < len(steps):
            raise CorrectionError(f"step {k}: the plan has steps 0..{len(steps) - 1}")
        return steps[k]

    def obstacles_near(self, T_world_base):
        """Frames (positions in the map) and wall triangles within the robot's reach of the base."""
        from ..robot.collision import wall_triangles

        k = self.robot.kinematics
        c = np.asarray(T_world_base)[:3, 3]
        r = k.d_a + k.l_2 + k.l_3 + k.d_b + 0.2
        fi = self.index.frames_near(c, r)
        wi = self.index.walls_near(c, r)
        return fi, wall_triangles([self.index.walls[int(w)].poly3 for w in wi], wi)

    def solve(self, T_world_base, T_world_target, base_module: str, q_hint=None):
        """(q, aligned target, tilt rad, reason) — IK from the base to the target turned into
        the arm's plane; ``q`` None with the reason when there is no solution in limits."""
        T_al, tilt = aligned_target(self.robot, T_world_base, T_world_target, base_module)
        if tilt > self.max_tilt:
            return None, T_al, tilt, f"the target is {math.degrees(tilt):.3g} deg out of the arm's plane"
        res = ik(self.robot, invert(T_world_base) @ T_al, base=base_module, tol=1e-6)
        if not res.reachable:
            return None, T_al, tilt, res.reason
        sols = res.solutions
        if q_hint is not None:
            q = sols[np.argmin(np.abs(sols - np.asarray(q_hint)).sum(1))]
        else:
            q = sols[np.argmin(np.abs(sols).sum(1))]
        return q, T_al, tilt, None

    def collides(self, T_world_base, Q, base_module: str, obstacles):
        """None when every configuration of ``Q`` (n, 5) keeps the clearance, else a
        description of the first contact (:func:`bimclimb.robot.collision.robot_contact`:
        trunk capsules against frames -- their hull when the map has one -- and walls, the
        swinging module against frames)."""
        from ..robot.collision import robot_contact
        from ..robot.kinematics import link_frames_batch

        fi, walls = obstacles
        F = np.asarray(T_world_base)[None, None] @ link_frames_batch(self.robot, np.atleast_2d(Q), base_module)
        swing = "B" if base_module == "A" else "A"
        _, contact = robot_contact(self.robot, F, self.index.shapes, fi, self.robot.planning.clearance,
                                   modules=(swing,), walls=walls)
        return None if contact is None else f"{contact.link} meets {contact.what}"

    def feasible(self, T_world_base, T_world_target, base_module: str, obstacles, q_hint=None):
        """(q, q_pre, T_pre, tilt) when the target passes IK and collision (at the foothold and
        at its pre-suction point), else (None, reason)."""
        q, T_al, tilt, why = self.solve(T_world_base, T_world_target, base_module, q_hint)
        if q is None:
            return None, why
        T_pre = T_al.copy()
        T_pre[:3, 3] += self.robot.planning.pre_suction_offset * T_al[:3, 2]
        q_pre, _, _, why = self.solve(T_world_base, T_pre, base_module, q)
        if q_pre is None:
            return None, f"pre-suction point: {why}"
        if self.observe_offset != self.robot.planning.pre_suction_offset:
            # the observation point (§6.3) further off: used when the arm reaches it
            T_obs = T_al.copy()
            T_obs[:3, 3] += self.observe_offset * T_al[:3, 2]
            q_obs, _, _, _ = self.solve(T_world_base, T_obs, base_module, q)
            if q_obs is not None:
                T_pre, q_pre = T_obs, q_obs
        hit = self.collides(T_world_base, np.array([q, q_pre]), base_module, obstacles)
        if hit is not None:
            return None, f"{hit} (at the foothold or its pre-suction point)"
        return (q, q_pre, T_pre, tilt), None

    # ---- eq. 17 ------------------------------------------------------------------------
    def nearest_feasible(self, T_world_base, T_ideal, wall_id: int, base_module: str, q_hint=None):
        """The point of ``wall_id`` nearest the ideal foothold that passes every constraint, the
        ideal orientation kept: (T_world_foothold, (q, q_pre, T_pre, tilt), reason)."""
        g = self.index.walls[wall_id]
        T_ideal = np.asarray(T_ideal, float)
        R = T_ideal[:3, :3]
        obstacles = self.obstacles_near(T_world_base)
        c = g.to_uv(T_ideal[:3, 3])

        def pose(uv):
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = g.to_world(np.asarray(uv, float)).reshape(3)
            return T

        def ok(uv):
            slack, why = self.index.check_footholds(wall_id, np.asarray(uv, float)[None])
            if slack[0] <= 0:
                return None, why[0]
            return self.feasible(T_world_base, pose(uv), base_module, obstacles, q_hint)

        got, why0 = ok(c)
        if got is not None:
            return pose(c), got, None
        r = np.arange(-self.search_radius, self.search_radius + self.resolution / 2, self.resolution)
        uv = c + np.stack(np.meshgrid(r, r, indexing="ij"), -1).reshape(-1, 2)
        d = np.linalg.norm(uv - c, axis=1)
        keep = d <= self.search_radius
        uv, d = uv[keep], d[keep]
        slack, _ = self.index.check_footholds(wall_id, uv)
        sel = slack > 0
        uv, d = uv[sel], d[sel]
        # the arm's reach (vectorised prefilter): the wrist of the target and of its
        # pre-suction point within [|l2 - l3|, l2 + l3] of joint 2
        kin = self.robot.kinematics
        d_base, d_tgt = (kin.d_a, kin.d_b) if base_module == "A" else (kin.d_b, kin.d_a)
        Tb = np.asarray(T_world_base, float)
        J2 = Tb[:3, 3] + d_base * Tb[:3, 2]
        n = R[:, 2]
        P = g.to_world(uv).reshape(-1, 3)
        lo, hi = abs(kin.l_2 - kin.l_3) - 1e-9, kin.l_2 + kin.l_3 + 1e-9
        r1 = np.linalg.norm(P + d_tgt * n - J2, axis=1)
        r2 = np.linalg.norm(P + (d_tgt + self.robot.planning.pre_suction_offset) * n - J2, axis=1)
        sel = (r1 <= hi) & (r1 >= lo) & (r2 <= hi) & (r2 >= lo)
        uv, d = uv[sel], d[sel]
        order = np.argsort(d, kind="stable")
        for i in order[:1500]:
            got, _ = ok(uv[i])
            if got is None:
                continue
            # bisect towards the ideal: the boundary of the feasible set on that line
            lo, hi = 0.0, 1.0          # fraction from the winner (1 = winner) ... kept feasible at hi
            best_uv, best = uv[i], got
            for _ in range(8):
                mid = (lo + hi) / 2
                p = c + mid * (uv[i] - c)
                g2, _ = ok(p)
                if g2 is not None:
                    hi, best_uv, best = mid, p, g2
                else:
                    lo = mid
            return pose(best_uv), best, None
        return None, None, why0

    # ---- one step ------------------------------------------------------------------------
    def correct(self, k: int, base: BaseEstimate | None = None, q_hint=None) -> Correction:
        t0 = time.perf_counter()
        st = self.step_of(k)
        target = self.plan.footholds[st.to_foothold]
        if base is None:
            base = BaseEstimate(np.asarray(self.plan.footholds[st.base_foothold].T_world_foothold, float), "plan")
        T_base = np.asarray(base.T_world_base, float)
        T_ideal = np.asarray(target.T_world_foothold, float)
        if target.wall_id is None:
            raise CorrectionError(f"step {k}: foothold {target.id} stands on no wall of the map")
        T_new, got, why = self.nearest_feasible(T_base, T_ideal, target.wall_id, st.base_module, q_hint)
        if T_new is not None:
            q, q_pre, T_pre, tilt = got
            shift = float(np.linalg.norm(T_new[:3, 3] - T_ideal[:3, 3]))
            status = "ideal" if shift < 1e-9 else "shifted"
            msg = "" if status == "ideal" else (f"step {k}: foothold {target.id} moved {shift * 1000:.1f} mm on wall "
                                                f"{target.wall_id} ({why})")
            return Correction(k, st.base_module, st.swing_module, target.wall_id, status, T_ideal, T_new, shift, q,
                              q_pre, T_pre, base, math.degrees(tilt), None, msg, [],
                              (time.perf_counter() - t0) * 1000)
        first = (f"step {k}: no point of wall {target.wall_id} within {self.search_radius:g} m of foothold "
                 f"{target.id} can be held from the actual base ({why})")
        if not self.replan:
            raise CorrectionError(first + "; re-planning is off")
        return self._replanned(k, st, base, T_ideal, first, t0, q_hint)

    def _replanned(self, k, st, base, T_ideal, first, t0, q_hint):
        from ..plan.planner import Endpoint, plan_climb

        T_base = np.asarray(base.T_world_base, float)
        bf = self.plan.footholds[st.base_foothold]
        goal = self.plan.footholds[-1]
        if bf.wall_id is None or goal.wall_id is None:
            raise CorrectionError(first + "; re-plan impossible: the base or the goal stands on no wall")
        gb = self.index.walls[bf.wall_id]
        uv_b = gb.to_uv(T_base[:3, 3]).reshape(2)
        x = T_base[:3, 0]
        head = math.degrees(math.atan2(float(x @ gb.v), float(x @ gb.u)))
        gg = self.index.walls[goal.wall_id]
        uv_g = gg.to_uv(np.asarray(goal.T_world_foothold, float)[:3, 3]).reshape(2)
        start = Endpoint(wall=bf.wall_id, uv=(float(uv_b[0]), float(uv_b[1])), heading_deg=head,
                         text=f"{bf.wall_id}:{uv_b[0]:.3f},{uv_b[1]:.3f} (actual base)")
        end = Endpoint(wall=goal.wall_id, uv=(float(uv_g[0]), float(uv_g[1])), text="plan goal")
        try:
            new = plan_climb(self.map, start, end, self.robot)
        except PlanError as exc:
            raise CorrectionError(f"{first}; the re-plan from the actual base failed: {exc}") from None
        if len(new.footholds) < 2:
            raise CorrectionError(f"{first}; the re-plan from the actual base has no step")
        new = relabel(new, st.base_module)
        f1 = new.footholds[1]
        T1 = np.asarray(f1.T_world_foothold, float)
        T_new, got, why = self.nearest_feasible(T_base, T1, f1.wall_id, st.base_module, q_hint)
        if T_new is None:
            raise CorrectionError(f"{first}; the re-plan's first foothold cannot be held either ({why})")
        q, q_pre, T_pre, tilt = got
        shift = float(np.linalg.norm(T_new[:3, 3] - T_ideal[:3, 3]))
        msg = (f"{first}: re-planned the remaining climb from the actual base, {len(new.steps)} steps "
               f"(was {len(self.plan.steps) - k}); multi-step correction")
        return Correction(k, st.base_module, st.swing_module, f1.wall_id, "replanned", T_ideal, T_new, shift, q, q_pre,
                          T_pre, base, math.degrees(tilt), new, msg, [], (time.perf_counter() - t0) * 1000)


def relabel(plan, base_module: str):
    """A plan whose first base is module A, relabelled so its first base is ``base_module``
    (the two suction modules swapped when it is B; the robot is symmetric about its middle:
    ``fk(q, base="A") == fk(-q[::-1], base="B")``)."""
    if base_module == "A":
        return plan
    sw = {"A": "B", "B": "A"}
    fh = [f.model_copy(update={"module": sw.get(f.module, f.module) if f.module else None}) for f in plan.footholds]
    steps = [s.model_copy(update={"base_module": sw[s.base_module], "swing_module": sw[s.swing_module],
                                  "q": [[-v for v in reversed(q)] for q in s.q]}) for s in plan.steps]
    return plan.model_copy(update={"footholds": fh, "steps": steps})


def correct_step(climbing_map, plan, step: int, *, T_world_base=None, T_world_end=None, q_end=None,
                 base: BaseEstimate | None = None, robot=None, corrector: Corrector | None = None,
                 **options) -> Correction:
    """The corrected foothold of ``plan.steps[step]``.

    The actual base pose is, in order of preference: ``base`` (a :class:`BaseEstimate`);
    ``T_world_base``; ``T_world_end`` of the swinging module (``localize``'s output) with the
    joint readings ``q_end`` at that moment (eq. 18; without ``q_end``: the step's planned
    pre-suction joints); else the planned base foothold.  ``corrector`` reuses a
    :class:`Corrector` across steps (controllers: build one per plan); other ``options`` go
    to its constructor."""
    c = corrector or Corrector(climbing_map, plan, robot, **options)
    st = c.step_of(step)
    if base is None:
        if T_world_base is not None:
            base = BaseEstimate(np.asarray(T_world_base, float), "localized", step, 0, None)
        elif T_world_end is not None:
            q = np.asarray(q_end if q_end is not None else st.q[-2], float)
            base = BaseEstimate(base_from_end(c.robot, T_world_end, q, st.base_module), "localized", step, 0, None)
    return c.correct(step, base)
