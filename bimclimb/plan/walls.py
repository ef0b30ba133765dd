"""Walls as the planner sees them: in-plane coordinates, foothold validity, candidates.

In-plane coordinates ``u, v`` of a wall (metres), as seen from its climbing side:

* ``v`` points up the wall: the world Z axis projected onto the wall's plane (on a
  horizontal wall, whose normal is +-Z, ``v`` is the world Y axis instead);
* ``u = v x n`` points to the right of a viewer facing the glass (``u, v, n`` right-handed);
* the origin is the lower-left corner of the polygon's bounding box in (u, v), so every
  point of the wall has ``u, v >= 0`` and ``WALL:0.6,0.75`` is 0.6 m right of the wall's
  left-most vertex and 0.75 m above its lowest one.

A foothold is valid when the whole cup is on the glass at least ``edge_margin`` inside the
wall's edges, the module's footprint covers no marker, and the module's body (a cylinder of
the footprint radius standing the module height on the cup) keeps ``clearance`` from every
frame: from its convex hull where the map has one (map 1.1), else from its enveloping
cylinder (:class:`bimclimb.robot.collision.FrameShapes`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import PlanError
from ..robot.collision import FrameShapes, hull_slab_outline, segment_segment


@dataclass
class WallGeom:
    id: int
    guid: str
    n: np.ndarray          # outward normal
    u: np.ndarray
    v: np.ndarray
    origin: np.ndarray     # world point of (u, v) = (0, 0)
    poly3: np.ndarray      # (k, 3)
    poly2: np.ndarray      # (k, 2), counter-clockwise
    centre: np.ndarray
    radius: float          # circumradius about centre
    markers2: list = field(default_factory=list)  # list of (4, 2) polygons
    marker_ids: list = field(default_factory=list)

    def to_world(self, uv) -> np.ndarray:
        uv = np.asarray(uv, dtype=float)
        return self.origin + uv[..., :1] * self.u + uv[..., 1:2] * self.v

    def to_uv(self, p) -> np.ndarray:
        d = np.asarray(p, dtype=float) - self.origin
        return np.stack([d @ self.u, d @ self.v], axis=-1)

    def edge_distance(self, uv) -> np.ndarray:
        """Signed distance to the polygon's boundary, > 0 inside (convex polygon)."""
        uv = np.atleast_2d(uv)
        a = self.poly2
        b = np.roll(a, -1, axis=0)
        e = b - a
        L = np.linalg.norm(e, axis=1)
        inward = np.stack([-e[:, 1], e[:, 0]], axis=1) / L[:, None]
        return ((uv[:, None, :] - a[None]) * inward[None]).sum(-1).min(axis=1)

    def foothold(self, uv, heading=None) -> np.ndarray:
        """``T_world_foothold`` at ``uv``: z = normal, x = ``heading`` projected on the wall
        (default: the wall's u axis)."""
        x = self.u if heading is None else np.asarray(heading, float) - (np.asarray(heading, float) @ self.n) * self.n
        nx = np.linalg.norm(x)
        x = self.u if nx < 1e-9 else x / nx
        T = np.eye(4)
        T[:3, 0] = x
        T[:3, 1] = np.cross(self.n, x)
        T[:3, 2] = self.n
        T[:3, 3] = self.to_world(uv)
        return T


def wall_axes(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.asarray(n, dtype=float)
    up = np.array([0.0, 0.0, 1.0])
    v = up - (up @ n) * n
    if np.linalg.norm(v) < 1e-6:
        v = np.array([0.0, 1.0, 0.0]) - n[1] * n
    v /= np.linalg.norm(v)
    u = np.cross(v, n)
    return u, v


def _point_polygon2(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance from points (m, 2) to a convex polygon (k, 2), either orientation, or to a
    segment (k = 2) or a point (k = 1); 0 inside."""
    if len(poly) == 1:
        return np.linalg.norm(p - poly[0], axis=1)
    a = poly
    b = np.roll(poly, -1, axis=0)
    e = b - a
    L2 = (e * e).sum(1)
    d = p[:, None, :] - a[None]
    t = np.clip((d * e[None]).sum(-1) / L2[None], 0, 1)
    seg = np.linalg.norm(d - t[..., None] * e[None], axis=-1).min(axis=1)
    cross = e[None, :, 0] * d[..., 1] - e[None, :, 1] * d[..., 0]
    inside = (cross >= 0).all(axis=1) | (cross <= 0).all(axis=1)
    return np.where(inside, 0.0, seg)


class WallIndex:
    """Every wall's in-plane frame, the frames and markers near it, and foothold checks."""

    #: slack (m) beyond the clearance that the planner's candidate footholds keep: a module
    #: lifts off and sets down along the normal by a joint-linear move, which strays about a
    #: millimetre sideways (measured: 1.1 mm at most for W-Climbot), so a foothold right at the
    #: clearance would fail its own lift
    LIFT_SLACK = 0.002

    def __init__(self, climbing_map, robot):
        from scipy.spatial import cKDTree

        self.map = climbing_map
        self.robot = robot
        self.walls: list[WallGeom] = []
        for w in climbing_map.walls:
            n = np.asarray(w.normal, float)
            n /= np.linalg.norm(n)
            u, v = wall_axes(n)
            P = np.asarray(w.polygon, float)
            uv = np.stack([P @ u, P @ v], axis=1)
            lo = uv.min(axis=0)
            origin = lo[0] * u + lo[1] * v + (P[0] @ n) * n
            c = P.mean(axis=0)
            g = WallGeom(w.id, w.guid, n, u, v, origin, P, uv - lo, c, float(np.linalg.norm(P - c, axis=1).max()))
            self.walls.append(g)
        for mk in climbing_map.markers:
            g = self.walls[mk.wall_id]
            g.markers2.append(g.to_uv(np.asarray(mk.corners, float)))
            g.marker_ids.append(mk.id)
        F = climbing_map.frames
        # the frames as collision shapes: a check their enveloping cylinders fail is decided by
        # their convex hulls where the map has them (map 1.1) -- far tighter for a flat section:
        # a 50 x 150 mm mullion's cylinder reaches 79 mm from its axis, its hull 25 mm across
        # the glass -- and the module's body is a cylinder standing on its cup
        self.shapes = FrameShapes.from_frames(F)
        self.wall_centres = np.array([g.centre for g in self.walls]).reshape(-1, 3)
        self.wall_radii = np.array([g.radius for g in self.walls])
        self.wall_normals = np.array([g.n for g in self.walls]).reshape(-1, 3)
        self.wall_tree = cKDTree(self.wall_centres) if self.walls else None
        S = self.shapes
        mid = (S.p0 + S.p1) / 2
        self.frame_reach = np.linalg.norm(S.p1 - S.p0, axis=1) / 2 + S.r
        self.frame_tree = cKDTree(mid) if len(F) else None
        self.max_frame_reach = float(self.frame_reach.max()) if len(F) else 0.0
        self.max_wall_radius = float(self.wall_radii.max()) if self.walls else 0.0
        self._frames_near_wall: dict[int, np.ndarray] = {}
        self._candidates: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._outlines: dict[int, dict[int, np.ndarray]] = {}
        self._plane_outlines: dict[tuple, np.ndarray | None] = {}

    # ---- neighbourhoods ------------------------------------------------------------
    def frames_near(self, centre, radius: float) -> np.ndarray:
        """Indices of frames whose capsule may come within ``radius`` of ``centre``."""
        if self.frame_tree is None:
            return np.zeros(0, dtype=int)
        idx = np.array(self.frame_tree.query_ball_point(centre, radius + self.max_frame_reach), dtype=int)
        if len(idx) == 0:
            return idx
        S = self.shapes
        d = segment_segment(np.asarray(centre)[None], np.asarray(centre)[None], S.p0[idx], S.p1[idx]) - S.r[idx]
        return idx[d < radius]

    def walls_near(self, centre, radius: float) -> np.ndarray:
        if self.wall_tree is None:
            return np.zeros(0, dtype=int)
        idx = np.array(self.wall_tree.query_ball_point(centre, radius + self.max_wall_radius), dtype=int)
        if len(idx) == 0:
            return idx
        d = np.linalg.norm(self.wall_centres[idx] - centre, axis=1) - self.wall_radii[idx]
        return np.sort(idx[d < radius])

    def frames_near_wall(self, wid: int) -> np.ndarray:
        got = self._frames_near_wall.get(wid)
        if got is None:
            g = self.walls[wid]
            m = self.robot.modules.A
            got = self.frames_near(g.centre, g.radius + max(m.footprint_radius, m.height) + self.robot.planning.clearance)
            self._frames_near_wall[wid] = got
        return got

    # ---- foothold validity -----------------------------------------------------------
    def check_footholds(self, wid: int, uv) -> tuple[np.ndarray, list]:
        """(clearance (m,), reasons) for cup centres ``uv`` (m, 2) on wall ``wid``: clearance > 0
        means valid (the smallest slack over edge, marker and frame constraints, m)."""
        uv = np.atleast_2d(np.asarray(uv, float))
        g = self.walls[wid]
        mod = self.robot.modules.A
        pl = self.robot.planning
        edge = g.edge_distance(uv) - mod.cup_radius - pl.edge_margin
        slack = edge.copy()
        why = np.where(edge <= 0, 1, 0)
        which = np.full(len(uv), -1)
        for k, poly in enumerate(g.markers2):
            dm = _point_polygon2(uv, poly) - mod.footprint_radius
            worse = (dm <= 0) & (why == 0)
            why = np.where(worse, 2, why)
            which = np.where(worse, g.marker_ids[k], which)
            slack = np.minimum(slack, dm)
        fi = self.frames_near_wall(wid)
        if len(fi):
            d = np.empty((len(uv), len(fi)))
            outlines = self.frame_outlines(wid)
            loose = [jj for jj, j in enumerate(fi) if int(j) not in outlines]
            for jj, j in enumerate(fi):
                if int(j) in outlines:   # the frame's hull within the module's slab, exact
                    d[:, jj] = _point_polygon2(uv, outlines[int(j)]) - mod.footprint_radius - pl.clearance
            if loose:                    # no hull: the module's cylinder against the frame's
                d[:, loose] = self.shapes.module_slack(g.to_world(uv), g.n, mod.footprint_radius, mod.height,
                                                       fi[loose], below=pl.clearance) - pl.clearance
            j = d.argmin(axis=1)
            dmin = d[np.arange(len(uv)), j]
            worse = (dmin <= 0) & (why == 0)
            why = np.where(worse, 3, why)
            which = np.where(worse, self.shapes.ids[fi][j], which)
            slack = np.minimum(slack, dmin)
        reasons = []
        for w_, k in zip(why, which):
            reasons.append(None if w_ == 0 else
                           "is too close to the wall's edge (the cup would leave the glass)" if w_ == 1 else
                           f"covers marker {int(k)}" if w_ == 2 else f"lies under frame {int(k)}")
        return slack, reasons

    def frame_outlines(self, wid: int) -> dict[int, np.ndarray]:
        """Frame position -> the outline, in the wall's (u, v), of the part of its hull a
        module standing on the wall could meet: between the glass and the module's height,
        each grown by the clearance (:func:`bimclimb.robot.collision.hull_slab_outline`).
        A frame without a hull, or with none of it in that slab, has no entry."""
        got = self._outlines.get(wid)
        if got is None:
            g = self.walls[wid]
            mod = self.robot.modules.A
            c = self.robot.planning.clearance
            got = {}
            # walls of one plane share each frame's outline: it is kept about the plane's own
            # origin (the world origin's projection) and shifted to each wall's (u, v)
            offset = float(g.origin @ g.n)
            plane = (*np.round(g.n, 9), round(offset, 9))
            shift = np.array([g.origin @ g.u, g.origin @ g.v])
            for j in self.frames_near_wall(wid):
                hull = self.shapes.hulls.get(int(j))
                if hull is None:
                    continue
                key = (int(j), plane)
                if key not in self._plane_outlines:
                    self._plane_outlines[key] = hull_slab_outline(*hull, offset * g.n, g.n, g.u, g.v, -c,
                                                                  mod.height + c)
                out = self._plane_outlines[key]
                if out is not None:
                    got[int(j)] = out - shift
            self._outlines[wid] = got
        return got

    def candidates(self, wid: int, spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Valid foothold grid on a wall: (uv (m, 2), world (m, 3), clearance (m,))."""
        got = self._candidates.get(wid)
        if got is None:
            g = self.walls[wid]
            hi = g.poly2.max(axis=0)
            us = np.arange(spacing / 2, hi[0], spacing)
            vs = np.arange(spacing / 2, hi[1], spacing)
            uv = np.stack(np.meshgrid(us, vs, indexing="ij"), -1).reshape(-1, 2)
            if len(uv):
                quick = g.edge_distance(uv) > self.robot.modules.A.cup_radius
                uv = uv[quick]
            if len(uv):
                slack, _ = self.check_footholds(wid, uv)
                keep = slack > self.LIFT_SLACK
                uv, slack = uv[keep], slack[keep]
            else:
                slack = np.zeros(0)
            got = (uv, g.to_world(uv).reshape(-1, 3), slack)
            self._candidates[wid] = got
        return got

    def nearest_feasible(self, wid: int, point, spacing: float = 0.01, radius: float = 0.5):
        """The valid foothold on wall ``wid`` nearest to ``point`` (world), searched on a grid of
        ``spacing`` within ``radius`` of its projection: (uv, clearance) or None."""
        g = self.walls[wid]
        c = g.to_uv(point)
        r = np.arange(-radius, radius + spacing / 2, spacing)
        uv = c + np.stack(np.meshgrid(r, r, indexing="ij"), -1).reshape(-1, 2)
        uv = uv[np.linalg.norm(uv - c, axis=1) <= radius]
        slack, _ = self.check_footholds(wid, uv)
        ok = slack > 0
        if not ok.any():
            return None
        d = np.linalg.norm(uv[ok] - c, axis=1)
        k = int(np.argmin(d))
        return uv[ok][k], float(slack[ok][k])

    # ---- endpoints -------------------------------------------------------------------
    def wall_of(self, token: str, what: str) -> int:
        token = token.strip()
        if token.lstrip("-").isdigit():
            wid = int(token)
            if not 0 <= wid < len(self.walls):
                raise PlanError(f"{what} names wall {wid}; the map has walls 0..{len(self.walls) - 1}")
            return wid
        hits = [g.id for g in self.walls if g.guid == token]
        if not hits:
            raise PlanError(f"{what}: no wall or panel GlobalId {token!r} in the map")
        return hits[0]

    def snap(self, point) -> tuple[int, np.ndarray]:
        """The wall nearest to a world point (distance to its polygon) and the point's uv on it."""
        p = np.asarray(point, float)
        best, best_d = None, math.inf
        for g in self.walls:
            uv = g.to_uv(p)
            inside = g.edge_distance(uv)[0]
            h = abs((p - g.origin) @ g.n)
            d = math.hypot(h, max(0.0, -inside))
            if d < best_d - 1e-12:
                best, best_d = g.id, d
        if best is None:
            raise PlanError("the map has no walls to climb")
        return best, self.walls[best].to_uv(p)
