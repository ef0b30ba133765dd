"""The simulated climb (seed 000 §7.3, Fig. 16-17): the plan climbed twice with the same
random errors — open loop (the planned joints, no localisation) and closed loop (localise the
swinging end, correct, localise again at the observation point, correct the last short move).

Truth and belief are kept apart:

* the *true* robot stands on the as-built world (:func:`bimclimb.simulate.world.as_built`);
  its joints move by the commanded angles plus zero offsets, backlash and servo noise; an
  attaching module lands on the as-built glass (projected onto its plane, the cup aligned)
  with a compliance slip, and then stands tilted by the cup's compliance;
* the *controller* reads only the BIM map, its joint commands (= encoder readings) and
  images: each observation renders the swinging-end camera's view at the true camera pose
  (:func:`bimclimb.render.render_view` on the as-built map) and runs the real
  :class:`bimclimb.localize.Localizer` on the pixels.  The true pose is used for nothing but
  drawing the image and scoring.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..correct.core import CorrectionError, Corrector
from ..correct.reckon import PoseTracker, snap_to_wall
from ..kernels.se3 import invert
from ..robot.kinematics import fk
from .model import SimSettings
from ..kernels.se3 import rotation_about
from .world import as_built

SLOTS = 3  # moves a step: observation 1 (or pre-suction), observation 2, foothold


@dataclass
class Draws:
    """Every random number of one seed, drawn up front so both runs see the same errors."""

    seed: int
    initial: np.ndarray          # (3,): du, dv (m), yaw (rad)
    joint_offset: np.ndarray     # (5,) rad
    noise: np.ndarray            # (steps, SLOTS, 5) rad
    tilt_axis: np.ndarray        # (steps,) angle of the in-plane tilt axis (rad)
    tilt: np.ndarray             # (steps,) rad
    slip: np.ndarray             # (steps, 2) m

    @staticmethod
    def make(seed: int, errors, steps: int) -> Draws:
        rng = np.random.default_rng([seed, 11])
        mm, deg = 1e-3, math.pi / 180
        initial = np.concatenate([rng.normal(0, errors.initial_position_mm * mm, 2), [rng.normal(0, errors.initial_yaw_deg * deg)]])
        off = (np.asarray(errors.joint_offset_bias_deg) + rng.normal(0, errors.joint_offset_deg, 5)) * deg
        noise = rng.normal(0, errors.joint_noise_deg * deg, (steps, SLOTS, 5))
        axis = rng.uniform(0, 2 * math.pi, steps)
        tilt = np.abs(rng.normal(0, errors.compliance_tilt_deg * deg, steps))
        slip = rng.normal(0, errors.compliance_slip_mm * mm, (steps, 2))
        return Draws(seed, initial, off, noise, axis, tilt, slip)


@dataclass
class Observation:
    step: int
    which: int                    # 1, 2, ...: the step's observations in order
    image: np.ndarray | None
    ok: bool
    reason: str | None
    marker_ids: list
    error_mm: float | None        # |localised - true| of the end (scoring only)
    ms: float
    T_world_camera_true: np.ndarray
    T_world_end: np.ndarray | None
    record: dict | None = None    # the localiser's JSON line, with step, module and the joint readings q
    kind: str = ""                # approach | look again | above corrected | above corrected, further off


@dataclass
class Run:
    name: str                     # "uncorrected" | "corrected"
    rows: list = field(default_factory=list)          # one dict per foothold
    observations: list = field(default_factory=list)
    timeline: list = field(default_factory=list)      # (t, T_world_A, T_world_B, label)
    messages: list = field(default_factory=list)
    correction_ms: list = field(default_factory=list)  # localise + correct of the last short move

    def deviations_mm(self) -> np.ndarray:
        return np.array([r["deviation_mm"] for r in self.rows])


class _Robot:
    """The true robot: base pose, joint errors, backlash state."""

    def __init__(self, robot, draws: Draws, errors, T_world_base, base_module):
        self.robot = robot
        self.d = draws
        self.half_backlash = math.radians(errors.backlash_deg) / 2
        self.T_base = T_world_base
        self.base = base_module
        self.q_cmd = None
        self.lag = np.zeros(5)
        self.q_act = None

    def move(self, q_cmd, step: int, slot: int) -> np.ndarray:
        q_cmd = np.asarray(q_cmd, float)
        if self.q_cmd is not None:
            dq = q_cmd - self.q_cmd
            moving = np.abs(dq) > 1e-9
            self.lag = np.where(moving, -self.half_backlash * np.sign(dq), self.lag)
        s = min(step, len(self.d.noise) - 1)
        self.q_act = q_cmd + self.d.joint_offset + self.lag + self.d.noise[s, slot]
        self.q_cmd = q_cmd
        return self.T_base @ fk(self.robot, self.q_act, base=self.base)   # true T_world_swing

    def attach(self, T_world_swing, wall, step: int) -> np.ndarray:
        """The swinging module lands on the as-built ``wall``; it becomes the base (tilted)."""
        s = min(step, len(self.d.tilt) - 1)
        T = snap_to_wall(T_world_swing, wall)
        T[:3, 3] += self.d.slip[s, 0] * T[:3, 0] + self.d.slip[s, 1] * T[:3, 1]
        a = self.d.tilt_axis[s]
        axis = math.cos(a) * T[:3, 0] + math.sin(a) * T[:3, 1]
        T_base = T.copy()
        T_base[:3, :3] = rotation_about(axis, self.d.tilt[s]) @ T[:3, :3]
        self.T_base = T_base
        self.base = "B" if self.base == "A" else "A"
        return T


class _Views:
    """The observations of one step: move the swinging camera, render, localise."""

    def __init__(self, sim, run, true, corrector, st, g, k, t):
        self.sim, self.run, self.true, self.corrector, self.st, self.g, self.k, self.t = \
            sim, run, true, corrector, st, g, k, t
        self.n = 0

    def first(self, est, q, kind):
        """Look from joints ``q``: (observation, q) when it is a fix, else (None, None)."""
        slot = 0 if self.n == 0 else 1
        T = self.true.move(q, self.g, slot)
        self.n += 1
        self.run.timeline.append((self.t + 0.1 * min(self.n, 9), *_modules(self.true.T_base, T, self.true.base),
                                  f"step {self.k} {kind}"))
        pred = est.T_world_base @ fk(self.sim.robot, q, base=self.st.base_module)
        ob = self.sim.observe(T, self.st.swing_module, self.g, self.n, pred, q, kind)
        self.run.observations.append(ob)
        return (ob, q) if ob.ok else (None, None)

    def any(self, est, poses, q_hint, kind, tries: int = 4):
        """Look from each reachable pose in turn (at most ``tries``) until a fix."""
        done = 0
        for T_look in poses:
            q, _, _, _ = self.corrector.solve(est.T_world_base, T_look, self.st.base_module, q_hint)
            if q is None:
                continue
            ob, q = self.first(est, q, kind)
            if ob is not None:
                return ob, q
            done += 1
            if done >= tries:
                break
        return None, None


def _initial_pose(T_plan: np.ndarray, initial: np.ndarray) -> np.ndarray:
    T = T_plan.copy()
    T[:3, 3] += initial[0] * T[:3, 0] + initial[1] * T[:3, 1]
    T[:3, :3] = rotation_about(T[:3, 2], initial[2]) @ T[:3, :3]
    return T


def _modules(T_base, T_swing, base):
    return (T_base, T_swing) if base == "A" else (T_swing, T_base)


class Simulation:
    """One seed's world and draws; :meth:`run` climbs it open or closed loop."""

    def __init__(self, climbing_map, plan, robot, settings: SimSettings, seed: int = 0):
        from ..camera import Camera
        from ..render import RenderOptions

        self.map = climbing_map
        self.plan = plan
        self.robot = robot
        self.settings = settings
        self.seed = seed
        rng = np.random.default_rng([seed, 7])
        self.world, self.panel_moves = as_built(climbing_map, settings.errors, rng)
        self.draws = Draws.make(seed, settings.errors, len(plan.steps) + 40)
        c = settings.camera
        self.camera = Camera(np.array([[c.fx, 0, (c.width - 1) / 2], [0, c.fy, (c.height - 1) / 2], [0, 0, 1.0]]),
                             np.zeros(5), c.width, c.height)
        r = settings.render
        self.render_options = RenderOptions(supersample=r.supersample, noise_sigma=r.noise_sigma,
                                            blur_sigma=r.blur_sigma, seed=seed)
        self._localizers: dict = {}

    def localizer(self, module: str):
        from ..localize import Localizer

        if module not in self._localizers:
            T_ce = np.asarray(getattr(self.robot.modules, module).T_camera_end, float)
            self._localizers[module] = Localizer(self.map, self.camera, T_camera_end=T_ce,
                                                 max_reprojection_px=self.settings.max_reprojection_px)
        return self._localizers[module]

    # ---- observation ---------------------------------------------------------------
    def above(self, T_world_foothold, offset: float) -> np.ndarray:
        """The swinging module's pose ``offset`` straight off the glass above a foothold."""
        T = np.asarray(T_world_foothold, float).copy()
        T[:3, 3] += offset * T[:3, 2]
        return T

    def turned(self, T_world_foothold, angles_deg=(90.0, -90.0, 180.0)) -> list[np.ndarray]:
        """The module at the observation point above the foothold, turned about its normal
        (the I joint): the camera, off the cup's axis, looks at another patch of glass while
        the cup stays over the foothold, so the last move stays short."""
        T = self.above(T_world_foothold, self.settings.observe_offset)
        out = []
        for a in angles_deg:
            R = np.eye(4)
            R[:3, :3] = rotation_about([0.0, 0.0, 1.0], np.radians(a))
            out.append(T @ R)
        return out

    def look_poses(self, T_world_foothold, nearest: int = 3):
        """Poses of the swinging module that put its camera over one of the ``nearest`` map
        markers of the foothold's plane, at each of the ``retry_offsets`` off the glass (the
        controller knows the map's markers; nearest marker first)."""
        T_f = np.asarray(T_world_foothold, float)
        n = T_f[:3, 2]
        p = T_f[:3, 3]
        T_ce = np.asarray(self.robot.modules.A.T_camera_end, float)
        c_E = invert(T_ce)[:3, 3]
        cands = []
        for mk in self.map.markers:
            Tm = np.asarray(mk.T_world_marker, float)
            if Tm[:3, 2] @ n < 0.99 or abs((Tm[:3, 3] - p) @ n) > 0.05:
                continue
            cands.append((float(np.linalg.norm(Tm[:3, 3] - p)), Tm[:3, 3]))
        cands.sort(key=lambda c: c[0])
        out = []
        for _, m in cands[:nearest]:
            for off in self.settings.retry_offsets:
                T = T_f.copy()
                T[:3, 3] = m - T_f[:3, :3] @ np.array([c_E[0], c_E[1], 0.0]) + off * n
                out.append(T)
        return out

    def observe(self, T_world_end_true, module: str, step: int, which: int, prior_T_world_end, q=None,
                kind: str = "") -> Observation:
        from ..render import render_view

        T_ce = np.asarray(getattr(self.robot.modules, module).T_camera_end, float)
        T_wc = T_world_end_true @ invert(T_ce)
        from dataclasses import replace

        opts = replace(self.render_options, seed=int(self.seed * 1000 + step * 10 + which))
        img, _truth = render_view(self.world, self.camera, T_wc, opts)
        loc = self.localizer(module)
        prior = None if prior_T_world_end is None else prior_T_world_end @ invert(T_ce)
        rec = loc.locate(img, f"step{step:02d}_obs{which}", prior_T_world_camera=prior)
        err = None
        if rec.ok:
            err = float(np.linalg.norm(rec.T_world_end[:3, 3] - T_world_end_true[:3, 3]) * 1000)
        line = rec.to_json()
        line.update({"step": int(step), "module": module, "q": None if q is None else [float(v) for v in q]})
        return Observation(step, which, img if self.settings.save_images else None, rec.ok, rec.reason,
                           list(rec.marker_ids), err, float(rec.ms or 0.0), T_wc,
                           None if not rec.ok else np.asarray(rec.T_world_end), line, kind)

    # ---- the climbs ---------------------------------------------------------------
    def run(self, corrected: bool) -> Run:
        run = Run("corrected" if corrected else "uncorrected")
        plan = self.plan
        f0 = plan.footholds[plan.steps[0].base_foothold] if plan.steps else plan.footholds[0]
        T0_plan = np.asarray(f0.T_world_foothold, float)
        base0 = plan.steps[0].base_module if plan.steps else "A"
        true = _Robot(self.robot, self.draws, self.settings.errors, None, base0)
        T0_true = snap_to_wall(_initial_pose(T0_plan, self.draws.initial), self.world.walls[f0.wall_id])
        true.T_base = T0_true
        run.rows.append(self._row(-1, f0, T0_plan, T0_plan, T0_true, base0, None))
        tracker = PoseTracker(self.robot, T0_plan, sigma_initial=self.settings.errors.initial_position_mm * 1e-3,
                              sigma_step=0.02)
        corrector = Corrector(self.map, plan, self.robot, search_radius=self.settings.search_radius,
                              observe_offset=self.settings.observe_offset, check=False) if corrected else None
        t = 0.0
        k = 0
        g = 0   # global step counter (for the draws)
        while k < len(plan.steps):
            st = plan.steps[k]
            target = plan.footholds[st.to_foothold]
            T_ideal = np.asarray(target.T_world_foothold, float)
            swing = st.swing_module
            if not corrected:
                T1 = true.move(st.q[-2], g, 0)
                run.timeline.append((t + 0.5, *_modules(true.T_base, T1, true.base), f"step {k} pre-suction"))
                T_end = true.move(st.q[-1], g, 2)
                T_target = T_ideal
                info = {"base_source": "plan", "fix_age_steps": None, "sigma_mm": None, "localized": False,
                        "status": "open-loop", "shift_mm": 0.0}
            else:
                est = tracker.estimate()
                corr = corrector.correct(k, est)
                if corr.replanned is not None:
                    run.messages.append(corr.message)
                    plan = corr.replanned
                    corrector = Corrector(self.map, plan, self.robot, search_radius=self.settings.search_radius,
                                          observe_offset=self.settings.observe_offset, check=False)
                    k = 0
                    st = plan.steps[0]
                    target = plan.footholds[st.to_foothold]
                    T_ideal = np.asarray(target.T_world_foothold, float)
                localized = False
                views = _Views(self, run, true, corrector, st, g, k, t)
                # observation 1: on the way, at the observation point the estimate gives; no fix:
                # further off straight above, then over the map markers nearest the foothold
                ob, q_obs = views.first(est, corr.q_pre, "approach")
                if ob is None:
                    above = [self.above(corr.T_world_foothold, off) for off in self.settings.above_offsets]
                    ob, q_obs = views.any(est, above + self.look_poses(corr.T_world_foothold), corr.q_pre, "look again")
                if ob is not None:
                    localized = True
                    est = tracker.fix(g, ob.T_world_end, q_obs, st.base_module, 0.003)
                    corr = corrector.correct(k, est, q_hint=corr.q_pre)
                    # observation 2: above the corrected foothold (further off if no marker is in
                    # view there), then correct the last short move
                    ob2, q2 = views.first(est, corr.q_pre, "above corrected")
                    if ob2 is None:
                        above = [self.above(corr.T_world_foothold, off) for off in self.settings.above_offsets]
                        ob2, q2 = views.any(est, above + self.turned(corr.T_world_foothold), corr.q_pre,
                                            "above corrected, further off", tries=8)
                    if ob2 is not None:
                        t0 = time.perf_counter()
                        est = tracker.fix(g, ob2.T_world_end, q2, st.base_module, 0.003)
                        corr = corrector.correct(k, est, q_hint=q2)
                        run.correction_ms.append(ob2.ms + (time.perf_counter() - t0) * 1000)
                else:
                    why = run.observations[-1].reason if run.observations else "no observation"
                    run.messages.append(f"step {k}: no fix ({why}): dead reckoning, fix age {est.age_steps} "
                                        f"step(s), sigma {1000 * (est.sigma_position_m or 0):.0f} mm")
                T_end = true.move(corr.q, g, 2)
                T_target = corr.T_world_foothold
                info = {"base_source": est.source, "fix_age_steps": est.age_steps,
                        "sigma_mm": None if est.sigma_position_m is None else round(est.sigma_position_m * 1000, 3),
                        "localized": localized, "status": corr.status, "shift_mm": round(corr.shift_m * 1000, 3)}
            T_att = true.attach(T_end, self.world.walls[target.wall_id], g)
            if corrected:
                tracker.attach(corr.q, st.base_module, self.map.walls[target.wall_id])
            t += 1.0
            run.timeline.append((t, *_modules(true.T_base, T_att, "B" if true.base == "A" else "A"), f"step {k} attached"))
            row = self._row(k, target, T_ideal, T_target, T_att, swing, info)
            row["on_glass"] = self._on_glass(T_att, target.wall_id)
            run.rows.append(row)
            k += 1
            g += 1
        return run

    def _on_glass(self, T_att, wall_id) -> bool:
        from shapely.geometry import Point, Polygon

        from ..plan.walls import wall_axes

        w = self.world.walls[wall_id]
        n = np.asarray(w.normal, float)
        u, v = wall_axes(n)
        P = np.asarray(w.polygon, float)
        poly = Polygon(np.stack([P @ u, P @ v], 1))
        p = T_att[:3, 3]
        cup = Point(float(p @ u), float(p @ v)).buffer(self.robot.modules.A.cup_radius, 64)
        return bool(poly.contains(cup))

    def _row(self, k, foothold, T_plan, T_target, T_actual, module, info) -> dict:
        p, c, a = (np.asarray(T)[:3, 3] for T in (T_plan, T_target, T_actual))
        row = {"step": k, "foothold": foothold.id, "wall_id": foothold.wall_id, "module": module,
               "planned": p.round(6).tolist(), "corrected": c.round(6).tolist(), "actual": a.round(6).tolist(),
               "deviation_mm": round(float(np.linalg.norm(a - p)) * 1000, 3),
               "corrected_shift_mm": round(float(np.linalg.norm(c - p)) * 1000, 3)}
        row.update(info or {"base_source": "placed by hand", "fix_age_steps": None, "sigma_mm": None,
                            "localized": False, "status": "initial", "shift_mm": 0.0})
        return row


def final_six(run: Run) -> tuple[float, float]:
    d = run.deviations_mm()[1:][-6:]
    return float(d.mean()), float(d.max())


def summary(open_run: Run, closed_run: Run) -> dict:
    mo, xo = final_six(open_run)
    mc, xc = final_six(closed_run)
    dc = closed_run.deviations_mm()[1:]
    obs = closed_run.observations
    return {
        "footholds": len(open_run.rows),
        "uncorrected": {"final_six_mean_mm": round(mo, 3), "final_six_max_mm": round(xo, 3),
                        "third_foothold_mm": open_run.rows[3]["deviation_mm"] if len(open_run.rows) > 3 else None,
                        "last_foothold_mm": open_run.rows[-1]["deviation_mm"]},
        "corrected": {"final_six_mean_mm": round(mc, 3), "final_six_max_mm": round(xc, 3),
                      "max_corrected_foothold_mm": round(float(dc.max()), 3) if len(dc) else None,
                      "last_foothold_mm": closed_run.rows[-1]["deviation_mm"],
                      "observations": len(obs), "fixes": sum(o.ok for o in obs),
                      "localisation_error_mm_max": round(max([o.error_mm for o in obs if o.ok] or [0.0]), 3),
                      "correction_step_ms_median": round(float(np.median(closed_run.correction_ms)), 3) if closed_run.correction_ms else None,
                      "correction_step_ms_max": round(float(np.max(closed_run.correction_ms)), 3) if closed_run.correction_ms else None},
        "reduction": {"final_six_mean_pct": round(100 * (1 - mc / mo), 2) if mo > 0 else None,
                      "final_six_max_pct": round(100 * (1 - xc / xo), 2) if xo > 0 else None},
        "messages": closed_run.messages,
    }


def simulate(climbing_map, plan, robot=None, settings: SimSettings | None = None, seed: int = 0):
    """Both climbs of one seed: (uncorrected Run, corrected Run, summary dict, Simulation)."""
    from ..correct.core import check_plan_matches_map
    from ..robot.model import RobotModel, load_robot

    robot = robot if isinstance(robot, RobotModel) else load_robot(robot)
    settings = settings or SimSettings()
    check_plan_matches_map(climbing_map, plan)
    if not plan.steps:
        raise CorrectionError("the plan has no steps to climb")
    sim = Simulation(climbing_map, plan, robot, settings, seed)
    a = sim.run(corrected=False)
    b = sim.run(corrected=True)
    return a, b, summary(a, b), sim
