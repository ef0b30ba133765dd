"""Exact distance kernels (numpy, free of IFC) and the robot-vs-map collision check.

Kernels (all vectorised; a capsule is a segment p0-p1 swept by a radius):

* :func:`segment_segment` — closest distance of two segments (Ericson, *Real-Time Collision
  Detection* §5.1.9), so capsule-capsule = that minus both radii;
* :func:`segment_triangle` / :func:`segment_polygon` — a segment against a triangle / a planar
  convex polygon (0 when it pierces it);
* :func:`segment_hull` / :func:`segments_hull` — one or many segments against a convex
  polyhedron given by vertices and outward triangle faces (0 when any part of it is inside).

Distances of capsules are ``segment distance - radii``: exact when >= 0; a negative value
means contact (it is not the penetration depth).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kernels.hull import face_planes

EPS = 1e-12


def segment_segment(p0, p1, q0, q1) -> np.ndarray:
    """Distance between segments p0-p1 and q0-q1; arrays (..., 3) broadcast together."""
    p0, p1, q0, q1 = (np.asarray(a, dtype=float) for a in (p0, p1, q0, q1))
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    a, e, f, c, b = np.broadcast_arrays(a, e, f, c, b)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > EPS * np.maximum(a * e, EPS), np.clip((b * f - c * e) / denom, 0, 1), 0.0)
        s = np.where(a <= EPS, 0.0, s)
        t = np.where(e <= EPS, 0.0, (b * s + f) / np.where(e <= EPS, 1.0, e))
        # t outside [0, 1]: clamp and recompute s
        t_lo = t < 0
        t_hi = t > 1
        t = np.clip(t, 0, 1)
        s_re = np.where(a <= EPS, 0.0, np.clip((np.where(t_hi, b, 0.0) - c) / np.where(a <= EPS, 1.0, a), 0, 1))
        s = np.where(t_lo | t_hi, s_re, s)
        s = np.where((a <= EPS), 0.0, s)
    c1 = p0 + d1 * s[..., None]
    c2 = q0 + d2 * t[..., None]
    return np.linalg.norm(c1 - c2, axis=-1)


def point_triangle(p, a, b, c) -> np.ndarray:
    """Distance from points p to triangles abc; arrays (..., 3) broadcast (Ericson §5.1.5)."""
    p, a, b, c = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (p, a, b, c)))
    n = np.cross(b - a, c - a)
    nn = np.linalg.norm(n, axis=-1)
    safe = np.where(nn > EPS, nn, 1.0)
    h = np.einsum("...i,...i", p - a, n) / safe
    proj = p - (h / safe)[..., None] * n
    # inside test by barycentric signs of the projection
    def side(u, v):
        return np.einsum("...i,...i", np.cross(v - u, proj - u), n)

    inside = (side(a, b) >= 0) & (side(b, c) >= 0) & (side(c, a) >= 0) & (nn > EPS)
    edge = np.minimum(np.minimum(_point_segment(p, a, b), _point_segment(p, b, c)), _point_segment(p, c, a))
    return np.where(inside, np.abs(h), edge)


def _point_segment(p, a, b) -> np.ndarray:
    ab = b - a
    L = np.einsum("...i,...i", ab, ab)
    t = np.clip(np.einsum("...i,...i", p - a, ab) / np.where(L > EPS, L, 1.0), 0, 1)
    return np.linalg.norm(p - (a + ab * t[..., None]), axis=-1)


def segment_triangle(p0, p1, a, b, c) -> np.ndarray:
    """Distance between segments p0-p1 and triangles abc (0 when the segment pierces it)."""
    p0, p1, a, b, c = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (p0, p1, a, b, c)))
    d = np.minimum.reduce([
        segment_segment(p0, p1, a, b),
        segment_segment(p0, p1, b, c),
        segment_segment(p0, p1, c, a),
        point_triangle(p0, a, b, c),
        point_triangle(p1, a, b, c),
    ])
    # piercing: endpoints on opposite sides and the crossing point inside
    n = np.cross(b - a, c - a)
    h0 = np.einsum("...i,...i", p0 - a, n)
    h1 = np.einsum("...i,...i", p1 - a, n)
    cross = (h0 * h1 < 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(cross, h0 / np.where(cross, h0 - h1, 1.0), 0.0)
    x = p0 + (p1 - p0) * t[..., None]

    def side(u, v):
        return np.einsum("...i,...i", np.cross(v - u, x - u), n)

    pierce = cross & (side(a, b) >= 0) & (side(b, c) >= 0) & (side(c, a) >= 0)
    return np.where(pierce, 0.0, d)


def fan_triangles(polygon: np.ndarray):
    """A convex polygon ``(n, 3)`` as the fan of triangles from its first vertex: the
    corners ``(a, b, c)``, each ``(n - 2, 3)``."""
    P = np.asarray(polygon, dtype=float)
    return P[0][None, :].repeat(len(P) - 2, 0), P[1:-1], P[2:]


def segment_polygon(p0, p1, polygon) -> float:
    """Distance between the segment p0-p1 and a planar convex polygon (n, 3)."""
    a, b, c = fan_triangles(polygon)
    return float(segment_triangle(np.asarray(p0)[None], np.asarray(p1)[None], a, b, c).min())


def capsule_capsule(p0, p1, r1, q0, q1, r2) -> np.ndarray:
    return segment_segment(p0, p1, q0, q1) - r1 - r2


def capsule_polygon(p0, p1, radius, polygon) -> float:
    return segment_polygon(p0, p1, polygon) - radius


def segment_hull(p0, p1, vertices, faces) -> float:
    """Distance between the segment p0-p1 and the convex hull (vertices (n, 3), faces (m, 3)
    outward counter-clockwise); 0 when any part of the segment is inside."""
    return float(segments_hull(np.asarray(p0, dtype=float)[None], np.asarray(p1, dtype=float)[None],
                               vertices, faces)[0])


def segments_hull(p0, p1, vertices, faces) -> np.ndarray:
    """Distances ``(m,)`` between the segments ``p0[i]-p1[i]`` (each ``(m, 3)``) and one convex
    hull (vertices ``(n, 3)``, outward counter-clockwise triangles ``(k, 3)``); 0 for a segment
    any part of which is inside."""
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=int)
    p0 = np.atleast_2d(np.asarray(p0, dtype=float))
    p1 = np.atleast_2d(np.asarray(p1, dtype=float))
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    # clip each segment against every half-space n.x <= off: inside if what is left is not
    # empty (triangles without area left out: their normals are rounding)
    n, off = face_planes(V, F)
    h0 = p0 @ n.T - off            # (m, k)
    h1 = p1 @ n.T - off
    out0, out1 = h0 > 0, h1 > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(out0 != out1, h0 / np.where(out0 != out1, h0 - h1, 1.0), 0.0)
    s0 = np.where(out0 & ~out1, t, 0.0).max(axis=1)
    s1 = np.where(out1 & ~out0, t, 1.0).min(axis=1)
    inside = ~(out0 & out1).any(axis=1) & (s0 <= s1)
    d = np.zeros(len(p0))
    todo = ~inside
    if todo.any():
        d[todo] = segment_triangle(p0[todo][:, None], p1[todo][:, None], a[None], b[None], c[None]).min(axis=1)
    return d


def capsule_hull(p0, p1, radius, vertices, faces) -> float:
    return segment_hull(p0, p1, vertices, faces) - radius


# --------------------------------------------------------------------------------------
# the robot against the map
# --------------------------------------------------------------------------------------
class FrameShapes:
    """The map's frames as the collision checks see them, by position ``0..F-1`` in the list
    they were built from:

    * each frame's enveloping cylinder as a capsule (axis ``p0-p1``, radius ``r``): a cheap,
      conservative first test in numpy;
    * its convex hull where the map has one (map 1.1; ``hulls``: position -> (vertices,
      outward triangles)): the exact enclosure, which decides every pair the capsule fails;
    * for a suction module's body (a cylinder standing on its cup), the exact distance to the
      hull (or to the frame's cylinder) by FCL's GJK, built on first use.
    """

    def __init__(self, ids, p0, p1, r, hulls: dict | None = None):
        self.ids = np.asarray(ids, dtype=int).reshape(-1)
        self.p0 = np.asarray(p0, dtype=float).reshape(-1, 3)
        self.p1 = np.asarray(p1, dtype=float).reshape(-1, 3)
        self.r = np.asarray(r, dtype=float).reshape(-1)
        self.hulls = dict(hulls or {})
        self._fcl: dict = {}

    @classmethod
    def from_frames(cls, frames) -> "FrameShapes":
        hulls = {}
        for j, f in enumerate(frames):
            hull = getattr(f, "hull", None)
            if hull is not None and len(getattr(hull, "faces", [])) >= 4:
                hulls[j] = (np.asarray(hull.vertices, float), np.asarray(hull.faces, int))
        return cls([f.id for f in frames], [f.p0 for f in frames], [f.p1 for f in frames],
                   [f.radius for f in frames], hulls)

    def __len__(self) -> int:
        return len(self.ids)

    def name(self, col: int) -> str:
        return ("hull of frame " if int(col) in self.hulls else "frame ") + str(int(self.ids[int(col)]))

    def capsule_slack(self, P0, P1, R, cols, below: float = 0.0) -> np.ndarray:
        """``(m, len(cols))``: distance of the capsules ``P0[i]-P1[i]`` (radius ``R``, a number
        or one per capsule) to the frames ``cols``: to the hull where the frame has one and the
        capsule of its cylinder comes within ``below``, else to that capsule."""
        P0 = np.atleast_2d(np.asarray(P0, float))
        P1 = np.atleast_2d(np.asarray(P1, float))
        R = np.broadcast_to(np.asarray(R, float), (len(P0),))
        cols = np.asarray(cols, dtype=int).reshape(-1)
        d = segment_segment(P0[:, None], P1[:, None], self.p0[cols][None], self.p1[cols][None])
        d = d - R[:, None] - self.r[cols][None]
        for jj, j in enumerate(cols):
            hull = self.hulls.get(int(j))
            if hull is None:
                continue
            rows = np.nonzero(d[:, jj] < below)[0]
            if len(rows):
                d[rows, jj] = segments_hull(P0[rows], P1[rows], *hull) - R[rows]
        return d

    def module_slack(self, C, Z, radius: float, height: float, cols, below: float = 0.0) -> np.ndarray:
        """``(m, len(cols))``: distance of suction-module bodies -- cylinders of ``radius`` whose
        base disc is centred on the cup ``C[i]`` and which stand ``height`` along the unit
        normal ``Z[i]`` -- to the frames ``cols``.  The capsule enclosing the body (``C`` to
        ``C + height Z``) against the capsule of each frame's cylinder is the quick bound; a pair
        it puts under ``below`` is measured exactly (FCL: the cylinder against the frame's hull,
        or against its cylinder where the map has no hull)."""
        C = np.atleast_2d(np.asarray(C, float))
        Z = np.broadcast_to(np.asarray(Z, float), C.shape)
        cols = np.asarray(cols, dtype=int).reshape(-1)
        d = segment_segment(C[:, None], (C + Z * height)[:, None], self.p0[cols][None], self.p1[cols][None])
        d = d - radius - self.r[cols][None]
        rows, jjs = np.nonzero(d < below)
        if len(rows):
            import fcl

            body = fcl.CollisionObject(fcl.Cylinder(float(radius), float(height)), fcl.Transform())
            request = fcl.DistanceRequest()
            bases: dict = {}
            for i, jj in zip(rows, jjs):
                z = Z[i]
                key = (z[0], z[1], z[2])
                R = bases.get(key)
                if R is None:
                    R = bases[key] = _basis(z)
                body.setTransform(fcl.Transform(R, C[i] + z * (height / 2)))
                d[i, jj] = fcl.distance(body, self._fcl_object(int(cols[jj])), request, fcl.DistanceResult())
        return d

    def _fcl_object(self, j: int):
        got = self._fcl.get(j)
        if got is None:
            import fcl

            hull = self.hulls.get(j)
            if hull is not None:
                V, F = hull
                faces = np.hstack([np.full((len(F), 1), 3), F]).ravel()
                got = fcl.CollisionObject(fcl.Convex(V, len(F), faces), fcl.Transform())
            else:
                axis = self.p1[j] - self.p0[j]
                L = float(np.linalg.norm(axis))
                if L < 1e-12:
                    got = fcl.CollisionObject(fcl.Sphere(float(self.r[j])), fcl.Transform(self.p0[j]))
                else:
                    got = fcl.CollisionObject(fcl.Cylinder(float(self.r[j]), L),
                                              fcl.Transform(_basis(axis / L), (self.p0[j] + self.p1[j]) / 2))
            self._fcl[j] = got
        return got


def _basis(z) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z``."""
    z0, z1, z2 = (float(c) for c in z)
    a = (1.0, 0.0, 0.0) if abs(z0) < 0.9 else (0.0, 1.0, 0.0)
    x = (a[1] * z2 - a[2] * z1, a[2] * z0 - a[0] * z2, a[0] * z1 - a[1] * z0)
    k = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2)
    x = (x[0] / k, x[1] / k, x[2] / k)
    y = (z1 * x[2] - z2 * x[1], z2 * x[0] - z0 * x[2], z0 * x[1] - z1 * x[0])
    return np.array([[x[0], y[0], z0], [x[1], y[1], z1], [x[2], y[2], z2]])


def hull_edges(faces) -> np.ndarray:
    """The distinct edges ``(e, 2)`` of triangles ``faces`` (k, 3), each once."""
    F = np.asarray(faces, int)
    return np.unique(np.sort(np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0)


def hull_slab_outline(vertices, faces, origin, n, u, v, lo: float, hi: float) -> np.ndarray | None:
    """The part of a convex hull between the planes ``lo <= (x - origin).n <= hi``, projected
    on them: its outline in ``(u, v)`` coordinates about ``origin``, a convex polygon (or a
    segment, or a point) ``(k, 2)``; None when no part of the hull lies there.

    A suction module standing on a wall occupies such a slab (heights 0 to its own height
    above the glass, grown by the clearance): it keeps ``c`` from the hull when its disc keeps
    ``radius + c`` from this outline -- the exact test of a foothold against a frame, for every
    foothold of the wall at once."""
    V = np.asarray(vertices, float)
    F = np.asarray(faces, int)
    h = (V - origin) @ n
    pts = [V[(h >= lo) & (h <= hi)]]
    E = hull_edges(F)
    ha, hb = h[E[:, 0]], h[E[:, 1]]
    for level in (lo, hi):
        cut = (ha - level) * (hb - level) < 0
        if cut.any():
            t = (level - ha[cut]) / (hb[cut] - ha[cut])
            pts.append(V[E[cut, 0]] + t[:, None] * (V[E[cut, 1]] - V[E[cut, 0]]))
    P = np.vstack(pts)
    if not len(P):
        return None
    uv = np.stack([(P - origin) @ u, (P - origin) @ v], axis=1)
    try:
        from scipy.spatial import ConvexHull, QhullError

        return uv[ConvexHull(uv).vertices]
    except (QhullError, ValueError):   # flat: the outline is a segment (its two extreme points) or a point
        c = uv.mean(axis=0)
        dirn = uv - c
        if np.abs(dirn).max() < 1e-12:
            return uv[:1]
        w, vec = np.linalg.eigh(dirn.T @ dirn)
        s = dirn @ vec[:, -1]
        return uv[[int(np.argmin(s)), int(np.argmax(s))]]


@dataclass(frozen=True)
class Obstacles:
    """The map's obstacles near the robot: its frames (:class:`FrameShapes`) and wall
    polygons."""

    frames: FrameShapes
    wall_ids: np.ndarray           # (W,)
    wall_polygons: list            # list of (n, 3)

    @staticmethod
    def from_map(climbing_map, frame_ids=None, wall_ids=None) -> "Obstacles":
        frames = climbing_map.frames if frame_ids is None else [climbing_map.frames[i] for i in frame_ids]
        walls = climbing_map.walls if wall_ids is None else [climbing_map.walls[i] for i in wall_ids]
        return Obstacles(FrameShapes.from_frames(frames), np.array([w.id for w in walls], dtype=int),
                         [np.asarray(w.polygon, dtype=float) for w in walls])

    def wall_triangles(self):
        """The wall polygons as triangles ``(a, b, c, wall id of each)``."""
        return wall_triangles(self.wall_polygons, self.wall_ids)


def wall_triangles(polygons, ids):
    """Convex wall polygons (each ``(n, 3)``) as one set of fan triangles ``(a, b, c, ids)``:
    corners ``(t, 3)`` each and the id of the wall each triangle comes from (``walls`` of
    :func:`robot_contact`)."""
    tris = [fan_triangles(p) for p in polygons]
    if not tris:
        z = np.zeros((0, 3))
        return z, z, z, np.zeros(0, int)
    return (*(np.vstack([t[i] for t in tris]) for i in range(3)),
            np.concatenate([[int(w)] * len(t[0]) for w, t in zip(ids, tris)]))


def trunk_capsules(robot, F) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The trunk's capsules for ``s`` configurations of world link frames ``F`` (s, 6, 4, 4):
    ``(p0, p1, radius)``, each ``(k s, ...)``, capsule-major (capsule ``c`` of configuration
    ``i`` is row ``c s + i``)."""
    F = np.asarray(F, dtype=float)
    P0, P1, R = [], [], []
    for c in robot.capsules:
        T = F[:, c.link]
        P0.append(T[:, :3, :3] @ np.asarray(c.p0, float) + T[:, :3, 3])
        P1.append(T[:, :3, :3] @ np.asarray(c.p1, float) + T[:, :3, 3])
        R.append(np.full(len(F), c.radius))
    return np.vstack(P0), np.vstack(P1), np.concatenate(R)


@dataclass(frozen=True)
class Contact:
    distance: float
    what: str         # "frame 57", "hull of frame 57", "wall 12"
    link: str         # "link 2", "module B"
    kind: str = ""    # "trunk-frame", "module-frame", "trunk-wall"


def robot_contact(robot, F, frames: FrameShapes, cols, clearance: float, modules=("A", "B"),
                  walls=None, plane=None) -> tuple[float, Contact | None]:
    """The robot in ``s`` configurations (world link frames ``F`` (s, 6, 4, 4)) against the map:
    ``(smallest slack, None)`` when every distance keeps ``clearance``, else ``(that distance,
    the first contact)``, checked in this order:

    * trunk capsules against the frames ``cols`` (hull where the map has one);
    * the suction ``modules`` named (module A's frame is link frame 0, B's link frame 5)
      against those frames, as cylinders standing on their cups;
    * trunk capsules against the climbing side of ``plane`` ``(normal, point)`` (every wall of
      the base's plane at once) and against wall triangles ``walls`` ``(a, b, c, wall ids)``.

    The modules are not checked against walls: they stand on the glass."""
    F = np.asarray(F, dtype=float)
    s = len(F)
    P0, P1, R = trunk_capsules(robot, F)
    names = [f"link {c.link}" for c in robot.capsules]
    cols = np.asarray(cols, dtype=int).reshape(-1)
    best = math.inf
    if len(cols):
        d = frames.capsule_slack(P0, P1, R, cols, below=clearance)
        i, jj = np.unravel_index(np.argmin(d), d.shape)
        best = float(d[i, jj])
        if best < clearance:
            return best, Contact(best, frames.name(cols[jj]), names[i // s], "trunk-frame")
        for mod in modules:
            m = getattr(robot.modules, mod)
            T = F[:, 0] if mod == "A" else F[:, 5]
            dm = frames.module_slack(T[:, :3, 3], T[:, :3, 2], m.footprint_radius, m.height, cols, below=clearance)
            i, jj = np.unravel_index(np.argmin(dm), dm.shape)
            best = min(best, float(dm[i, jj]))
            if dm[i, jj] < clearance:
                return float(dm[i, jj]), Contact(float(dm[i, jj]), frames.name(cols[jj]), f"module {mod}", "module-frame")
    if plane is not None:
        n0, o0 = (np.asarray(v, float) for v in plane)
        d = np.minimum((P0 - o0) @ n0, (P1 - o0) @ n0) - R
        i = int(np.argmin(d))
        best = min(best, float(d[i]))
        if d[i] < clearance:
            return float(d[i]), Contact(float(d[i]), "the base's wall plane", names[i // s], "trunk-wall")
    if walls is not None and len(walls[0]):
        a, b, c, ids = walls
        d = segment_triangle(P0[:, None], P1[:, None], a[None], b[None], c[None]) - R[:, None]
        i, jj = np.unravel_index(np.argmin(d), d.shape)
        best = min(best, float(d[i, jj]))
        if d[i, jj] < clearance:
            what = f"wall {int(ids[jj])}" if ids is not None else "a wall"
            return float(d[i, jj]), Contact(float(d[i, jj]), what, names[i // s], "trunk-wall")
    return best, None


def check_configuration(robot, frames_world, obstacles: Obstacles, clearance: float = 0.0,
                        skip_modules_frames: tuple = ()) -> Contact | None:
    """The closest contact closer than ``clearance`` (None: collision-free), by
    :func:`robot_contact`: trunk capsules against frames (their hull when the map has one)
    and every wall polygon (the robot stays on the climbing side: no capsule may reach through
    the glass); the two suction modules (cylinders on their cups) against frames only."""
    modules = tuple(m for m in ("A", "B") if m not in skip_modules_frames)
    _, contact = robot_contact(robot, np.asarray(frames_world)[None], obstacles.frames,
                               np.arange(len(obstacles.frames)), clearance, modules,
                               walls=obstacles.wall_triangles())
    return contact
