"""Write ArUco markers into a BIM model: ``place_markers(model, options)``.

The model's climbable panels are found with the compiler's own stages (load, classify,
geometry, walls, existing markers, frames), so a marker lands on the face that
``compile_model`` will climb.  Each new marker follows ``conventions.md``:

- an ``IfcBuildingElementProxy`` whose body is one ``IfcExtrudedAreaSolid`` of an
  ``IfcRectangleProfileDef`` s x s (centred on the placement), extruded :data:`THICKNESS` along
  local +Z: its back face lies on the panel face, its visible face 0.5 mm in front of it;
- the placement's origin is the centre of the back face, local Z the face's outward normal,
  local X the panel's "right" seen from that side (so the marker's up is world up, or project
  +Y on a horizontal panel: :func:`bimclimb.sheets.wall_axes`); the placement is relative to
  the placement of the spatial container (the panel's storey), in the file's length unit;
- property set ``BIMClimb_Marker``: ``MarkerId`` (IfcInteger), ``Dictionary`` (IfcLabel),
  ``Size`` (IfcLengthMeasure, file unit);
- contained in the panel's container (the storey of its curtain wall), deterministic GlobalIds.

Positions: ``per_panel`` N markers on a centred grid, or a grid of pitch ``spacing``; every
marker keeps at least ``margin`` from the panel's edges, from every frame cylinder
(``IfcMember``/``IfcBeam``/``IfcColumn``, as the map models them) and from existing markers.
Ids start at ``start_id`` and skip the ids of the dictionary already used in the model.

Along a plan (``PlaceOptions(along=AlongOptions(plan, camera, T_camera_end, standoff))``):
markers go only where the suction module's camera would otherwise see none.  For each
foothold, in plan order, the camera's pose at the observation (pre-suction) point is made
from the foothold (conventions in :class:`AlongOptions`); when a marker of the model, or one
placed for an earlier foothold, is in view the foothold is covered; else one marker is placed
on the foothold's wall where the optical axis meets it, moved to the nearest spot that keeps
the margins above and is still in view; else the foothold is reported uncovered.  The
returned :class:`PlacedMarkers` carries the per-foothold report in ``.along``.
"""

from __future__ import annotations

import contextlib
import math
import os
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import ifcopenshell
import numpy as np

from .errors import InputError, ModelError
from .markers_dict import DICTIONARIES, canonical_name

MARKER_PSET = "BIMClimb_Marker"
#: thickness (m) of a marker solid
THICKNESS = 0.0005
SIDES = ("exterior", "interior")
NAMESPACE = uuid.UUID("0b1c1a9e-3c55-4e0e-9d8f-b1c0c11b0002")
APP_ID = "bimclimb"


class PlaceError(ModelError):
    """Markers cannot be placed as asked (no panel, no room, no free id...)."""


def check_dictionary(name: str) -> str:
    """The canonical OpenCV name of ``name``, or :class:`InputError` listing the valid ones."""
    canon = canonical_name(name)
    if canon is None:
        raise InputError(f"unknown dictionary {name!r} (valid: {', '.join(DICTIONARIES)})")
    return canon


@dataclass(frozen=True)
class PlaceOptions:
    """What to place.  Lengths in metres.  Neither ``per_panel`` nor ``spacing``: one
    marker a panel.  ``side``: ``exterior`` = the face ``compile_model`` climbs (the face
    carrying markers, else the one facing away from the building), ``interior`` = the other
    face.  ``walls``: panel or curtain-wall GlobalIds (empty: every panel)."""

    dictionary: str = "DICT_4X4_50"
    size: float = 0.04
    per_panel: int | None = None
    spacing: float | None = None
    margin: float = 0.02
    side: str = "exterior"
    walls: tuple[str, ...] = ()
    start_id: int = 0
    thickness: float = THICKNESS
    rules: object | None = None  # bimclimb.rules.Rules
    #: place markers where the camera will see them along a plan (:class:`AlongOptions`)
    #: instead of a per-panel layout
    along: AlongOptions | None = None

    def validated(self) -> PlaceOptions:
        from dataclasses import replace

        dictionary = check_dictionary(self.dictionary)
        if not (self.size > 0 and math.isfinite(self.size)):
            raise InputError(f"marker size {self.size!r} m must be positive")
        if self.per_panel is not None and self.spacing is not None:
            raise InputError("give either per_panel or spacing, not both")
        if self.per_panel is not None and self.per_panel < 1:
            raise InputError(f"per_panel {self.per_panel} must be at least 1")
        if self.spacing is not None and not self.spacing > self.size:
            raise InputError(f"spacing {self.spacing:g} m must exceed the marker size {self.size:g} m")
        if not self.margin >= 0:
            raise InputError(f"margin {self.margin!r} m must be >= 0")
        if self.side not in SIDES:
            raise InputError(f"side {self.side!r} must be one of {', '.join(SIDES)}")
        if self.start_id < 0:
            raise InputError(f"start id {self.start_id} must be >= 0")
        if not self.thickness > 0:
            raise InputError("marker thickness must be positive")
        along = self.along
        if along is not None:
            if self.per_panel is not None or self.spacing is not None:
                raise InputError("placing along a plan puts one marker where each foothold needs one: "
                                 "give neither per_panel nor spacing")
            if self.side != "exterior":
                raise InputError("placing along a plan puts markers on the faces the footholds stand on: "
                                 "side must be exterior")
            along = along.validated()
        return replace(self, dictionary=dictionary, walls=tuple(w.strip() for w in self.walls if w.strip()),
                       along=along)


@dataclass(frozen=True)
class PlacedMarker:
    """A marker written into the model, as ``compile_model`` will read it back: ``corners``
    ``(4, 3)`` TL, TR, BR, BL of the visible face and ``T_world_marker`` ``(4, 4)``, world
    metres; ``normal`` the host face's outward normal; ``side`` as requested."""

    id: int
    dictionary: str
    size: float
    guid: str
    wall_guid: str
    curtain_wall: str | None
    storey: str | None
    side: str
    normal: np.ndarray
    corners: np.ndarray
    T_world_marker: np.ndarray

    @property
    def centre(self) -> np.ndarray:
        return self.T_world_marker[:3, 3]


# --------------------------------------------------------------------------------------
# placing along a plan
# --------------------------------------------------------------------------------------
#: rotation by pi about x: the foothold frame (z out of the glass) -> the end frame {E}
#: (z the approach direction, into the glass)
FLIP_X = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True, eq=False)
class AlongOptions:
    """Place markers so that the suction module's camera sees one at every foothold of ``plan``.

    Conventions (``conventions.md``; ``T_a_b`` maps frame b to frame a):

    - a foothold ``T_world_foothold`` is the plan's pose of the attached suction module: origin
      on the glass, z along the wall's climbable normal (out of the glass), x and y in the wall;
    - the swinging end {E} at the foothold is that frame turned half a turn about its x axis,
      ``T_world_end = T_world_foothold · diag(1, -1, -1, 1)``: its z is the approach direction,
      into the glass (a camera with identity hand-eye looks at the wall, image up = foothold +y);
    - the observation pose (seed 000 §6.1's pre-suction point) is that pose moved back
      ``standoff`` metres along the foothold wall's outward normal n:
      ``T_world_end_obs = T_world_end`` with origin ``+ standoff · n``;
    - the camera: ``T_world_camera = T_world_end_obs · inv(T_camera_end)`` (``T_camera_end``
      maps end coordinates to camera coordinates, eq. 14; identity when None).

    A marker is *in view* when its four corners lie in front of the camera, project inside the
    image at least ``margin_px`` from its border, it is seen from its front side, every side of
    its image is at least ``min_side_px`` long, and no frame cylinder (or envelope) crosses
    the line of sight to its centre or corners.  ``plan``: a :class:`~bimclimb.plan.Plan` or
    a path; ``camera``: a :class:`~bimclimb.camera.Camera` or a calibration path.
    ``wall_tolerance``: how far (m) a foothold may lie from its wall's face."""

    plan: object
    camera: object
    T_camera_end: np.ndarray | None = None
    standoff: float = 0.15
    margin_px: float = 4.0
    min_side_px: float = 20.0
    wall_tolerance: float = 0.05

    def validated(self) -> AlongOptions:
        from dataclasses import replace

        from .camera import Camera, read_camera
        from .plan import Plan, read_plan

        plan = self.plan if isinstance(self.plan, Plan) else read_plan(self.plan)
        camera = self.camera if isinstance(self.camera, Camera) else read_camera(self.camera)
        T = np.eye(4) if self.T_camera_end is None else np.asarray(self.T_camera_end, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InputError("T_camera_end must be a finite 4x4 transform")
        R = T[:3, :3]
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0 or np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-9:
            raise InputError("T_camera_end is not a rigid transform")
        if not (self.standoff >= 0 and math.isfinite(self.standoff)):
            raise InputError(f"standoff {self.standoff!r} m must be >= 0")
        if not self.margin_px >= 0 or not self.min_side_px > 0:
            raise InputError("margin_px must be >= 0 and min_side_px > 0")
        if not self.wall_tolerance > 0:
            raise InputError("wall_tolerance must be positive")
        return replace(self, plan=plan, camera=camera, T_camera_end=T)


@dataclass(frozen=True, eq=False)
class FootholdCover:
    """What the camera sees at one foothold of the plan.

    ``status``: ``"covered"`` (a marker already in the model, or placed for an earlier
    foothold, is in view), ``"placed"`` (a new marker was placed for it) or ``"uncovered"``
    (``reason`` says why).  ``markers``: the (dictionary, id) of every marker in view
    (for ``"placed"``: the new one).  ``wall_id``: the map wall it stands on (the map compiled
    from the input model; None when on none).  Poses are None when they could not be made."""

    foothold_id: int
    status: str
    markers: tuple[tuple[str, int], ...] = ()
    reason: str | None = None
    wall_id: int | None = None
    wall_guid: str | None = None
    T_world_end_obs: np.ndarray | None = None
    T_world_camera: np.ndarray | None = None

    @property
    def covered(self) -> bool:
        return self.status != "uncovered"

    def describe(self) -> str:
        """``"covered by DICT_4X4_50 0, 1"`` / ``"placed DICT_4X4_50 3"`` / ``"uncovered: why"``."""
        if not self.covered:
            return f"uncovered: {self.reason}"
        by: dict[str, list[int]] = {}
        for d, i in self.markers:
            by.setdefault(d, []).append(i)
        ids = "; ".join(f"{d} {', '.join(str(i) for i in sorted(v))}" for d, v in sorted(by.items()))
        return ("covered by " if self.status == "covered" else "placed ") + ids


class PlacedMarkers(list):
    """The list of :class:`PlacedMarker` that :func:`place_markers` returns; ``along`` is the
    per-foothold report (:class:`FootholdCover`, plan order) when placing along a plan,
    else None."""

    along: list[FootholdCover] | None = None


def format_along_summary(report: list[FootholdCover]) -> str:
    """``"5 footholds: 2 already covered, 2 markers placed, 1 uncovered"``."""
    k = sum(1 for r in report if r.status == "covered")
    p = sum(1 for r in report if r.status == "placed")
    u = sum(1 for r in report if r.status == "uncovered")
    n = len(report)
    return (f"{n} foothold{'s' if n != 1 else ''}: {k} already covered, {p} marker{'s' if p != 1 else ''} placed, "
            f"{u} uncovered")


def end_observation_pose(T_world_foothold, normal, standoff: float) -> np.ndarray:
    """``T_world_end_obs``: the end frame at the foothold (z into the glass), moved back
    ``standoff`` along the wall's outward ``normal`` (see :class:`AlongOptions`)."""
    T = np.asarray(T_world_foothold, dtype=np.float64) @ FLIP_X
    n = np.asarray(normal, dtype=np.float64)
    T[:3, 3] = T[:3, 3] + standoff * n / np.linalg.norm(n)
    return T


def camera_pose(T_world_end_obs, T_camera_end=None) -> np.ndarray:
    """``T_world_camera = T_world_end_obs · inv(T_camera_end)``."""
    from .kernels.se3 import invert

    T = np.asarray(T_world_end_obs, dtype=np.float64)
    return T.copy() if T_camera_end is None else T @ invert(np.asarray(T_camera_end, dtype=np.float64))


def _seg_seg_dist(p1, q1, p2, q2) -> np.ndarray:
    """Distances between segments p1-q1 and p2-q2 (arrays broadcasting to (..., 3))."""
    p1, q1, p2, q2 = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (p1, q1, p2, q2)))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    eps = 1e-18
    a_ = np.where(a > eps, a, 1.0)
    e_ = np.where(e > eps, e, 1.0)
    denom = a * e - b * b
    s = np.where(denom > eps * np.maximum(a * e, eps), np.clip((b * f - c * e) / np.where(denom > 0, denom, 1.0), 0, 1), 0.0)
    s = np.where(a > eps, s, 0.0)
    t = np.where(e > eps, (b * s + f) / e_, 0.0)
    lo, hi = t < 0, t > 1
    t = np.clip(t, 0.0, 1.0)
    s = np.where(lo, np.clip(-c / a_, 0, 1), np.where(hi, np.clip((b - c) / a_, 0, 1), s))
    s = np.where(a > eps, s, 0.0)
    diff = p1 + d1 * s[..., None] - (p2 + d2 * t[..., None])
    return np.linalg.norm(diff, axis=-1)


class _View:
    """One camera pose: which marker squares it sees (see :class:`AlongOptions`)."""

    def __init__(self, camera, T_world_camera: np.ndarray, along: AlongOptions, occluders):
        from .kernels.se3 import invert

        self.camera = camera
        self.T_wc = T_world_camera
        self.T_cw = invert(T_world_camera)
        self.eye = T_world_camera[:3, 3]
        self.margin = float(along.margin_px)
        self.min_side = float(along.min_side_px)
        self.occluders = occluders  # (p0 (k,3), p1 (k,3), radius (k,))
        W, H = camera.width, camera.height
        m = self.margin
        # the field of view in ideal normalized coordinates (guards against a lens model that
        # folds points far outside the image back into it)
        border = self._border(W, H, max(m, 0.0), 8)
        xy = camera.undistort_pixels(border, normalized=True)
        self.fov = np.abs(xy).max(axis=0) * 1.05

    @staticmethod
    def _border(W: int, H: int, m: float, k: int) -> np.ndarray:
        x0, y0, x1, y1 = m - 0.5, m - 0.5, W - 0.5 - m, H - 0.5 - m
        t = np.linspace(0.0, 1.0, k, endpoint=False)
        return np.concatenate([
            np.c_[x0 + (x1 - x0) * t, np.full(k, y0)], np.c_[np.full(k, x1), y0 + (y1 - y0) * t],
            np.c_[x1 - (x1 - x0) * t, np.full(k, y1)], np.c_[np.full(k, x0), y1 - (y1 - y0) * t],
        ])

    def sees(self, corners: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """For marker squares ``corners (m, 4, 3)`` (TL, TR, BR, BL of the visible face) with
        front normals ``(m, 3)``: whether each is in view, and else why."""
        corners = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 3)
        normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        m = len(corners)
        ok = np.ones(m, dtype=bool)
        why = [""] * m
        if m == 0:
            return ok, why
        R, t = self.T_cw[:3, :3], self.T_cw[:3, 3]
        pc = corners @ R.T + t  # (m, 4, 3)
        centre = corners.mean(axis=1)
        front = np.einsum("ij,ij->i", normals, self.eye - centre) > 0
        ahead = np.all(pc[..., 2] > 1e-3, axis=1)
        z = np.where(pc[..., 2] > 1e-3, pc[..., 2], 1.0)
        xy = pc[..., :2] / z[..., None]
        in_fov = np.all(np.abs(xy) <= self.fov, axis=(1, 2))
        px = self.camera.project(pc.reshape(-1, 3)).reshape(m, 4, 2)
        W, H = self.camera.width, self.camera.height
        lo, hi = self.margin - 0.5, np.array([W - 0.5 - self.margin, H - 0.5 - self.margin])
        inside = np.all((px >= lo) & (px <= hi), axis=(1, 2))
        sides = np.linalg.norm(np.roll(px, -1, axis=1) - px, axis=2).min(axis=1)
        big = sides >= self.min_side
        clear = np.ones(m, dtype=bool)
        if self.occluders is not None and len(self.occluders[2]):
            p0, p1, rad = self.occluders
            targets = np.concatenate([corners, centre[:, None]], axis=1)  # (m, 5, 3)
            # stop the line of sight 1 mm short of the marker (a marker may touch a cylinder)
            d = targets - self.eye
            L = np.linalg.norm(d, axis=2, keepdims=True)
            ends = self.eye + d * np.clip(1.0 - 0.001 / np.maximum(L, 1e-9), 0.0, 1.0)
            dist = _seg_seg_dist(self.eye[None, None, None], ends[:, :, None], p0[None, None], p1[None, None])
            clear = ~np.any(dist < rad[None, None], axis=(1, 2))
        for i in range(m):
            if not front[i]:
                ok[i], why[i] = False, "seen from behind"
            elif not (ahead[i] and in_fov[i]):
                ok[i], why[i] = False, "not in front of the camera"
            elif not inside[i]:
                ok[i], why[i] = False, "not inside the image"
            elif not big[i]:
                ok[i], why[i] = False, f"too small ({sides[i]:.0f} px < {self.min_side:g} px a side)"
            elif not clear[i]:
                ok[i], why[i] = False, "hidden behind a frame"
        return ok, why

    def footprint(self, n, offset: float, right, up):
        """The part of the plane ``n · x = offset`` the image shows (within the pixel margin),
        as a shapely polygon in (right, up) coordinates; None when the image's border does not
        all land on the plane in front of the camera."""
        import shapely

        W, H = self.camera.width, self.camera.height
        border = self._border(W, H, self.margin, 24)
        xy = self.camera.undistort_pixels(border, normalized=True)
        rays = np.c_[xy, np.ones(len(xy))] @ self.T_wc[:3, :3].T
        den = rays @ n
        num = offset - float(n @ self.eye)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = num / den
        if not np.all(np.isfinite(lam)) or np.any(lam <= 0) or np.any(lam > 100.0):
            return None
        pts = self.eye + lam[:, None] * rays
        poly = shapely.Polygon(np.c_[pts @ right, pts @ up])
        return poly if poly.is_valid else shapely.make_valid(poly)


def _square_corners(T_back: np.ndarray, size: float, thickness: float) -> np.ndarray:
    """TL, TR, BR, BL of the visible face of a marker whose back-face centre frame is ``T_back``."""
    X, Y, Z = T_back[:3, 0], T_back[:3, 1], T_back[:3, 2]
    c = T_back[:3, 3] + thickness * Z
    h = size / 2
    return np.array([c - h * X + h * Y, c + h * X + h * Y, c + h * X - h * Y, c - h * X - h * Y])


@dataclass
class _Site:
    """A planned marker before it has an id."""

    panel: object  # PanelFaces
    face: object  # FaceCandidate
    T_world_placement: np.ndarray  # back-face centre frame
    side: str


# --------------------------------------------------------------------------------------
# geometry: where markers fit on a face
# --------------------------------------------------------------------------------------
def _face_region(face, right: np.ndarray, up: np.ndarray):
    import shapely

    polys = []
    for outer, holes in face.polygons:
        polys.append(shapely.Polygon(np.c_[outer @ right, outer @ up],
                                     [np.c_[h @ right, h @ up] for h in holes]))
    geom = shapely.union_all(polys) if len(polys) > 1 else polys[0]
    return geom if geom.is_valid else shapely.make_valid(geom)


def _polygons(geom):
    if geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    return [g for part in getattr(geom, "geoms", []) for g in _polygons(part)]


def erode_by_square(geom, half: float):
    """Points of ``geom`` where an axis-aligned square of half-side ``half`` centred there
    lies inside ``geom`` (exact Minkowski erosion: ``geom`` minus its boundary swept by the
    square)."""
    import shapely

    polys = _polygons(geom)
    if not polys or half <= 0:
        return geom
    d = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    hulls = []
    for poly in polys:
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)
            a, b = c[:-1], c[1:]
            pts = np.concatenate([a[:, None, :] + d[None], b[:, None, :] + d[None]], axis=1)  # (k, 8, 2)
            hulls.append(shapely.convex_hull(shapely.multipoints(pts)))
    band = shapely.union_all(np.concatenate(hulls))
    return shapely.make_valid(shapely.MultiPolygon(polys) if len(polys) > 1 else polys[0]).difference(band)


def _frame_zone(p0, p1, radius: float, n: np.ndarray, offset: float, right, up):
    """The points of the face plane within ``radius`` of the segment p0-p1, as a shapely
    polygon in the panel frame (None when the segment is farther than that from the plane)."""
    import shapely

    h0, h1 = float(n @ p0 - offset), float(n @ p1 - offset)
    if min(h0, h1) > radius or max(h0, h1) < -radius:
        return None
    a = np.array([p0 @ right, p0 @ up])
    b = np.array([p1 @ right, p1 @ up])
    if abs(h0 - h1) < 1e-9:
        rad = math.sqrt(max(radius * radius - h0 * h0, 0.0))
        if rad <= 0:
            return None
        geom = shapely.LineString([a, b]).buffer(rad, quad_segs=16) if np.linalg.norm(b - a) > 1e-12 else \
            shapely.Point(a).buffer(rad, quad_segs=16)
        return geom.buffer(0.001)
    t = np.linspace(0.0, 1.0, 129)
    h = h0 + (h1 - h0) * t
    rad2 = radius * radius - h * h
    keep = rad2 > 0
    if not keep.any():
        return None
    centres = a[None] + (b - a)[None] * t[keep, None]
    disks = shapely.buffer(shapely.points(centres), np.sqrt(rad2[keep]), quad_segs=16)
    # the true section is convex and contains every disk: their hull, padded by 1 mm
    return shapely.union_all(disks).convex_hull.buffer(0.001)


def _grid_points(region, per_panel: int | None, spacing: float | None) -> list[np.ndarray]:
    """Target centres in ``region`` (the allowed centres): a centred grid."""
    import shapely
    import shapely.ops

    minx, miny, maxx, maxy = region.bounds
    w, h = maxx - minx, maxy - miny
    cx, cy = (minx + maxx) / 2, (miny + maxy) / 2
    ok = region.buffer(1e-9)
    out: list[np.ndarray] = []
    if spacing is not None:
        nx = int(math.floor(w / spacing + 1e-9)) + 1
        ny = int(math.floor(h / spacing + 1e-9)) + 1
        for j in range(ny - 1, -1, -1):  # top row first
            for i in range(nx):
                p = np.array([cx + (i - (nx - 1) / 2) * spacing, cy + (j - (ny - 1) / 2) * spacing])
                if ok.covers(shapely.Point(p)):
                    out.append(p)
        return out
    n = per_panel or 1
    aspect = w / h if h > 1e-9 else (1e9 if w > 1e-9 else 1.0)
    cols = min(n, max(1, round(math.sqrt(n * aspect))))
    rows = math.ceil(n / cols)
    cols = math.ceil(n / rows)
    k = 0
    for j in range(rows):  # top row first
        in_row = min(cols, n - k)
        y = maxy - (j + 0.5) * h / rows
        for i in range(in_row):
            x = cx + (i - (in_row - 1) / 2) * (w / cols)
            p = np.array([x, y])
            if not ok.covers(shapely.Point(p)):
                cell = shapely.box(x - w / cols / 2, y - h / rows / 2, x + w / cols / 2, y + h / rows / 2)
                inside = region.intersection(cell)
                target = inside if not inside.is_empty else region
                q = shapely.ops.nearest_points(target, shapely.Point(p))[0]
                p = np.array([q.x, q.y])
            out.append(p)
            k += 1
    return out


def _free_centres(face, opts: PlaceOptions, frames, existing):
    """``(centres, n, right, up)``: the allowed centres of a marker of side ``opts.size`` on
    ``face`` (a shapely geometry in the face's (right, up) coordinates, every marker keeping
    ``opts.margin`` from the edges, the frame cylinders and the ``existing`` markers' corners)."""
    import shapely

    from .sheets import wall_axes

    n = np.asarray(face.normal, dtype=float)
    n = n / np.linalg.norm(n)
    right, up, _ = wall_axes(n)
    region = _face_region(face, right, up)
    half = opts.size / 2
    free = region.buffer(-opts.margin, quad_segs=16) if opts.margin > 0 else region
    blocks = []
    for cyl in frames:
        zone = _frame_zone(cyl.p0, cyl.p1, cyl.radius + opts.margin + opts.thickness, n, face.offset, right, up)
        if zone is not None and zone.intersects(region):
            blocks.append(zone)
    for corners in existing:
        blocks.append(shapely.Polygon(np.c_[corners @ right, corners @ up]).buffer(opts.margin, join_style="mitre"))
    if blocks:
        free = free.difference(shapely.union_all(blocks))
    return erode_by_square(free, half), n, right, up


def _site_frame(p, n, right, up, offset: float) -> np.ndarray:
    """The back-face centre frame of a marker centred at ``p`` (face coordinates)."""
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = right, up, n, p[0] * right + p[1] * up + offset * n
    return T


def _sites_on_face(pf, face, side: str, opts: PlaceOptions, frames, existing, notes: Callable[[str], None]):
    centres, n, right, up = _free_centres(face, opts, frames, existing)
    guid = pf.info.guid
    if centres.is_empty:
        notes(f"panel {guid}: no room for a {opts.size * 1000:g} mm marker {opts.margin * 1000:g} mm clear of "
              "its edges, frames and markers; skipped")
        return []
    points = _grid_points(centres, opts.per_panel, opts.spacing)
    placed: list[np.ndarray] = []
    sites = []
    for p in points:
        if any(np.abs(p - q).max() < opts.size + opts.margin - 1e-12 for q in placed):
            notes(f"panel {guid}: no room for marker {len(placed) + 1} of {len(points)} "
                  f"{opts.margin * 1000:g} mm clear of the others; skipped")
            continue
        placed.append(p)
        sites.append(_Site(pf, face, _site_frame(p, n, right, up, face.offset), side))
    return sites


# --------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------
def _loaded(source):
    from .climbmap import Source
    from .compiler.load import LoadedModel, load_model

    if isinstance(source, ifcopenshell.file):
        from ifcopenshell.util.unit import calculate_unit_scale

        try:
            scale = float(calculate_unit_scale(source))
        except Exception:
            scale = 1.0
        src = Source(file="<ifcopenshell.file>", sha256="", schema=source.schema, length_unit_scale=scale)
        return LoadedModel(path=Path("<ifcopenshell.file>"), file=source, source=src, unit_scale=scale)
    return load_model(source)


def _container(f: ifcopenshell.file, element):
    """The spatial structure holding ``element`` (through its aggregates), else the first
    storey / building / site of the model."""
    import ifcopenshell.util.element as uel

    node = element
    for _ in range(16):
        c = uel.get_container(node)
        if c is not None:
            return c
        agg = uel.get_aggregate(node)
        if agg is None or not agg.is_a("IfcElement"):
            break
        node = agg
    for cls in ("IfcBuildingStorey", "IfcBuilding", "IfcSite"):
        found = f.by_type(cls)
        if found:
            return found[0]
    return None


@contextlib.contextmanager
def _owner(f: ifcopenshell.file):
    """Owner histories for new rooted entities: required in IFC2X3, added in files that
    already use them (the user of the file, application ``bimclimb``); none otherwise."""
    import ifcopenshell.api.owner
    import ifcopenshell.api.owner.settings as s

    from . import __version__

    user = app = None
    if f.schema == "IFC2X3" or f.by_type("IfcOwnerHistory"):
        user = next(iter(f.by_type("IfcPersonAndOrganization")), None)
        if user is None:
            person = ifcopenshell.api.owner.add_person(f, identification="bimclimb", family_name="bimclimb")
            org = ifcopenshell.api.owner.add_organisation(f, identification="BIMClimb", name="BIMClimb")
            user = ifcopenshell.api.owner.add_person_and_organisation(f, person=person, organisation=org)
        app = next((a for a in f.by_type("IfcApplication") if a.ApplicationIdentifier == APP_ID), None)
        if app is None:
            app = ifcopenshell.api.owner.add_application(
                f, application_developer=user.TheOrganization, version=__version__,
                application_full_name="bimclimb markers place", application_identifier=APP_ID,
            )
    old = s.get_user, s.get_application
    s.get_user = lambda _f: user
    s.get_application = lambda _f: app
    try:
        yield
    finally:
        s.get_user, s.get_application = old


def _body_context(f: ifcopenshell.file):
    import ifcopenshell.api.context
    import ifcopenshell.util.representation as ur

    ctx = ur.get_context(f, "Model", "Body", "MODEL_VIEW") or ur.get_context(f, "Model", "Body")
    if ctx is not None:
        return ctx
    parent = next((c for c in f.by_type("IfcGeometricRepresentationContext", include_subtypes=False)
                   if c.ContextType == "Model"), None)
    if parent is None:
        parent = ifcopenshell.api.context.add_context(f, context_type="Model")
    return ifcopenshell.api.context.add_context(
        f, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW", parent=parent
    )


def _guid(key: str) -> str:
    import ifcopenshell.guid

    return ifcopenshell.guid.compress(uuid.uuid5(NAMESPACE, key).hex)


def place_markers(
    source: str | Path | ifcopenshell.file,
    options: PlaceOptions | None = None,
    notes: Callable[[str], None] | None = None,
) -> tuple[ifcopenshell.file, list[PlacedMarker]]:
    """Add markers to the model at ``source`` (a path, or an open file, which is changed in
    place) and return the file and the markers as ``compile_model`` will read them.

    ``notes`` receives one line per panel (or marker) skipped for lack of room (along a plan:
    one line per uncovered foothold).  The markers come as a :class:`PlacedMarkers` list
    whose ``along`` holds, along a plan (``options.along``), one :class:`FootholdCover` per
    foothold: ``"covered"`` by markers already in view (ids in ``markers``), ``"placed"``
    (the new marker's id) or ``"uncovered"`` (``reason``); along a plan no marker fitting is
    not an error, the footholds are reported instead.  Raises
    :class:`PlaceError` when the model has no climbable panel, ``walls`` names none, no
    marker fits, or the dictionary has too few free ids; :class:`InputError` for bad
    options (an unknown dictionary lists the valid ones)."""
    from .compiler.classify import classify
    from .compiler.pipeline import extract
    from .rules import Rules

    opts = (options or PlaceOptions()).validated()
    note = notes or (lambda _msg: None)
    model = _loaded(source)
    f = model.file
    where = model.path
    rules = opts.rules if opts.rules is not None else Rules()
    cls = classify(model, rules)
    if not cls.panels and not cls.body_walls:
        raise PlaceError(
            f"{where}: no climbable panel to put markers on (no IfcPlate in an IfcCurtainWall, "
            "no CURTAIN_PANEL plate)"
        )
    # the compiler's own stages, so placement sees the map `compile` will write
    ex = extract(model, cls, rules)
    panel_faces, existing, walls = ex.panel_faces, ex.markers, ex.walls
    frames = [fo.cylinder for fo in ex.frames]
    if not walls:
        raise PlaceError(f"{where}: no climbable panel to put markers on (every panel was skipped)")
    climb: dict[int, int] = {}
    for w in walls:
        climb.setdefault(w.panel_index, w.face_index)

    chosen = sorted(climb, key=lambda pi: panel_faces[pi].info.guid)
    if opts.walls:
        keys = set(opts.walls)
        chosen = [pi for pi in chosen if {panel_faces[pi].info.guid, panel_faces[pi].info.container} & keys]
        known = {panel_faces[pi].info.guid for pi in climb} | {panel_faces[pi].info.container for pi in climb}
        unknown = sorted(keys - known)
        if unknown:
            raise PlaceError(
                f"{where}: no climbable panel or curtain wall with GlobalId {', '.join(unknown)} "
                f"({len(climb)} panels, e.g. {panel_faces[chosen[0] if chosen else next(iter(climb))].info.guid})"
            )

    if opts.along is not None:
        occluders = frames + [e.cylinder for e in ex.envelopes]
        return _place_along(f, model, opts, cls, panel_faces, existing, frames, occluders, walls, chosen, note)

    sites: list[_Site] = []
    for pi in chosen:
        pf = panel_faces[pi]
        fi = climb[pi] if opts.side == "exterior" else 1 - climb[pi]
        on_face = [m.corners for m in existing if m.panel_index == pi and m.face_index == fi]
        sites += _sites_on_face(pf, pf.faces[fi], opts.side, opts, frames, on_face, note)
    if not sites:
        raise PlaceError(f"{where}: no marker fits on the selected panels (size {opts.size * 1000:g} mm, "
                         f"margin {opts.margin * 1000:g} mm from edges and frames)")

    used = {m.marker_id for m in cls.markers if m.dictionary == opts.dictionary}
    n_ids = DICTIONARIES[opts.dictionary]
    free_ids = [i for i in range(opts.start_id, n_ids) if i not in used]
    if len(free_ids) < len(sites):
        raise PlaceError(
            f"{where}: {opts.dictionary} has ids 0..{n_ids - 1}; {len(sites)} markers need ids from "
            f"{opts.start_id} but only {len(free_ids)} are free ({len(used)} already used in the model); "
            "use a larger dictionary, --start-id, fewer markers or fewer walls"
        )
    placed = PlacedMarkers(_write(f, model.unit_scale, sites, free_ids, opts, cls))
    return f, placed


def _spot_in_view(view: _View, centres, n, offset: float, right, up, target, opts: PlaceOptions):
    """The allowed centre nearest ``target`` (face coordinates) whose marker ``view`` sees, or None."""
    import shapely
    import shapely.ops

    h = opts.size / 2
    d = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])  # TL, TR, BR, BL in (right, up)

    def seen(pts: np.ndarray) -> np.ndarray:
        c2 = pts[:, None, :] + d[None]
        corners = c2[..., :1] * right + c2[..., 1:] * up + (offset + opts.thickness) * n
        return view.sees(corners, np.broadcast_to(n, (len(pts), 3)))[0]

    fp = view.footprint(n, offset, right, up)
    region = centres
    if fp is not None:
        region = centres.intersection(fp)
        cand = centres.intersection(erode_by_square(fp, h))
        if not cand.is_empty:
            q = shapely.ops.nearest_points(cand, shapely.Point(target))[0]
            p = np.array([q.x, q.y])
            if seen(p[None])[0]:
                return p
    if region.is_empty:
        return None
    # the exact test on a grid of the allowed centres, nearest first
    minx, miny, maxx, maxy = region.bounds
    step = max(min(opts.size / 10, 0.005), math.sqrt(max((maxx - minx) * (maxy - miny), 0.0) / 40000.0), 1e-4)
    xs = np.arange(minx, maxx + step / 2, step)
    ys = np.arange(miny, maxy + step / 2, step)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.c_[gx.ravel(), gy.ravel()]
    pts = pts[shapely.contains_xy(region, pts[:, 0], pts[:, 1])]
    if not len(pts):
        return None
    pts = pts[np.argsort(np.linalg.norm(pts - target, axis=1), kind="stable")]
    for k in range(0, len(pts), 2048):
        chunk = pts[k:k + 2048]
        ok = seen(chunk)
        if ok.any():
            return chunk[int(np.argmax(ok))]
    return None


def _is_rigid(T: np.ndarray) -> bool:
    R = T[:3, :3]
    return bool(np.all(np.isfinite(T)) and np.abs(R.T @ R - np.eye(3)).max() < 1e-6 and np.linalg.det(R) > 0
                and np.abs(T[3] - [0, 0, 0, 1]).max() < 1e-9)


def _place_along(f, model, opts: PlaceOptions, cls, panel_faces, existing, frames, occluders, walls, chosen, note):
    """:func:`place_markers` along a plan (``opts.along``): see :class:`AlongOptions`."""
    import shapely

    from .sheets import wall_axes

    along: AlongOptions = opts.along
    cam = along.camera
    ordered = sorted(walls, key=lambda w: (w.info.guid, w.part))
    wall_key = {i: (w.panel_index, w.face_index) for i, w in enumerate(ordered)}
    faces: dict[tuple[int, int], dict] = {}
    for i, w in enumerate(ordered):
        key = (w.panel_index, w.face_index)
        if key not in faces:
            face = panel_faces[key[0]].faces[key[1]]
            n = np.asarray(face.normal, dtype=float)
            n = n / np.linalg.norm(n)
            right, up, _ = wall_axes(n)
            faces[key] = {"face": face, "n": n, "right": right, "up": up, "region": _face_region(face, right, up),
                          "walls": []}
        faces[key]["walls"].append((i, w))
    allowed = set(chosen)
    # every marker square the camera could see: (key, corners, normal, face key)
    squares = [((m.spec.dictionary, int(m.spec.marker_id)), np.asarray(m.corners, dtype=float),
                np.asarray(m.T_world_marker, dtype=float)[:3, 2], (m.panel_index, m.face_index)) for m in existing]
    used = {m.marker_id for m in cls.markers if m.dictionary == opts.dictionary}
    free_ids = iter(i for i in range(opts.start_id, DICTIONARIES[opts.dictionary]) if i not in used)
    occl = None
    if occluders:
        occl = (np.array([c.p0 for c in occluders], dtype=float), np.array([c.p1 for c in occluders], dtype=float),
                np.array([c.radius for c in occluders], dtype=float))

    def distance(key, p):
        fc = faces[key]
        d_plane = float(fc["n"] @ p - fc["face"].offset)
        d_in = float(fc["region"].distance(shapely.Point(p @ fc["right"], p @ fc["up"])))
        return math.hypot(d_plane, d_in)

    def wall_id_at(key, p, hint):
        parts = faces[key]["walls"]
        if hint is not None and any(i == hint for i, _ in parts):
            return hint
        fc = faces[key]
        q = shapely.Point(p @ fc["right"], p @ fc["up"])
        return min(parts, key=lambda iw: shapely.Polygon(np.c_[iw[1].polygon @ fc["right"],
                                                               iw[1].polygon @ fc["up"]]).distance(q))[0]

    sites: list[_Site] = []
    ids: list[int] = []
    report: list[FootholdCover] = []
    tol = along.wall_tolerance
    size_txt = f"{opts.size * 1000:g} mm marker {opts.margin * 1000:g} mm clear of"
    for fh in along.plan.footholds:
        T_F = np.asarray(fh.T_world_foothold, dtype=np.float64)
        if not _is_rigid(T_F):
            report.append(FootholdCover(fh.id, "uncovered", reason="T_world_foothold is not a rigid transform",
                                        wall_id=fh.wall_id))
            continue
        p, zf = T_F[:3, 3], T_F[:3, 2]
        key = None
        if fh.wall_id is not None and fh.wall_id in wall_key and distance(wall_key[fh.wall_id], p) <= tol:
            key = wall_key[fh.wall_id]
        if key is None:
            near = sorted((float(faces[k]["n"] @ zf) <= 0.0, distance(k, p), k) for k in faces)
            near = [x for x in near if x[1] <= tol] or near[:1]
            if near and near[0][1] <= tol:
                key = near[0][2]
        n = faces[key]["n"] if key is not None else zf / np.linalg.norm(zf)
        T_eo = end_observation_pose(T_F, n, along.standoff)
        T_wc = camera_pose(T_eo, along.T_camera_end)
        wid = wall_id_at(key, p, fh.wall_id) if key is not None else None
        guid = panel_faces[key[0]].info.guid if key is not None else None
        cover = {"wall_id": wid, "wall_guid": guid, "T_world_end_obs": T_eo, "T_world_camera": T_wc}
        view = _View(cam, T_wc, along, occl)
        if squares:
            ok, _ = view.sees(np.array([s[1] for s in squares]), np.array([s[2] for s in squares]))
            if ok.any():
                seen = tuple(sorted(squares[i][0] for i in np.flatnonzero(ok)))
                report.append(FootholdCover(fh.id, "covered", seen, **cover))
                continue

        def uncovered(reason: str, _fh=fh, _cover=cover):
            report.append(FootholdCover(_fh.id, "uncovered", reason=reason, **_cover))

        if key is None:
            d = min((distance(k, p) for k in faces), default=float("inf"))
            uncovered(f"not on a climbable wall (the nearest face is {d:.3f} m away; tolerance {tol:g} m)")
            continue
        fc = faces[key]
        axis = T_wc[:3, 2]
        if float(axis @ n) > -1e-3:
            uncovered("the camera does not look at its wall (check the hand-eye transform and that the "
                      "foothold's z points out of the glass)")
            continue
        if key[0] not in allowed:
            uncovered(f"no marker in view, and its panel {guid} is not among the selected walls")
            continue
        on_face = [s[1] for s in squares if s[3] == key]
        centres, n, right, up = _free_centres(fc["face"], opts, frames, on_face)
        if centres.is_empty:
            uncovered(f"no marker in view, and no room on panel {guid} for a {size_txt} its edges, frames and "
                      "markers")
            continue
        eye = T_wc[:3, 3]
        lam = (fc["face"].offset - float(n @ eye)) / float(n @ axis)
        hit = eye + lam * axis
        target = np.array([hit @ right, hit @ up])
        spot = _spot_in_view(view, centres, n, fc["face"].offset, right, up, target, opts)
        if spot is None:
            uncovered(f"no marker in view, and no spot in view on panel {guid} for a {size_txt} its edges, "
                      "frames and markers")
            continue
        marker_id = next(free_ids, None)
        if marker_id is None:
            uncovered(f"no free id left in {opts.dictionary} (from {opts.start_id})")
            continue
        T_back = _site_frame(spot, n, right, up, fc["face"].offset)
        sites.append(_Site(panel_faces[key[0]], fc["face"], T_back, "exterior"))
        ids.append(marker_id)
        mk = (opts.dictionary, int(marker_id))
        squares.append((mk, _square_corners(T_back, opts.size, opts.thickness), n, key))
        report.append(FootholdCover(fh.id, "placed", (mk,), **cover))
    for r in report:
        if not r.covered:
            note(f"foothold {r.foothold_id}: {r.describe()}")
    placed = PlacedMarkers(_write(f, model.unit_scale, sites, ids, opts, cls) if sites else [])
    placed.along = report
    return f, placed


def _write(f: ifcopenshell.file, scale: float, sites: list[_Site], ids: list[int], opts: PlaceOptions, cls):
    import ifcopenshell.api.geometry
    import ifcopenshell.api.pset
    import ifcopenshell.api.root
    import ifcopenshell.api.spatial

    from .compiler.extrusions import PlacementResolver

    resolver = PlacementResolver(scale)
    project = next(iter(f.by_type("IfcProject")), None)
    seed = project.GlobalId if project is not None else "project"
    first_new = max((e.id() for e in f), default=0) + 1
    placed: list[PlacedMarker] = []
    by_container: dict[int, tuple[object, list]] = {}
    pending = []
    s, t = opts.size, opts.thickness
    with _owner(f):
        ctx = _body_context(f)
        origin2d = f.createIfcAxis2Placement2D(f.createIfcCartesianPoint((0.0, 0.0)), None)
        profile = f.createIfcRectangleProfileDef("AREA", f"{s * 1000:g} mm marker", origin2d, s / scale, s / scale)
        up_dir = f.createIfcDirection((0.0, 0.0, 1.0))
        keys = []
        for site, marker_id in zip(sites, ids):
            panel_el = f.by_id(site.panel.info.step_id)
            key = f"{seed}/{site.panel.info.guid}/{site.side}/{opts.dictionary}/{marker_id}"
            keys.append(key)
            kwargs = {"ifc_class": "IfcBuildingElementProxy", "name": f"ArUco {opts.dictionary} {marker_id}"}
            if f.schema != "IFC2X3":
                kwargs["predefined_type"] = "USERDEFINED"
            e = ifcopenshell.api.root.create_entity(f, **kwargs)
            e.GlobalId = _guid(key)
            e.ObjectType = "BIMClimb ArUco marker"
            e.Description = f"{s * 1000:g} mm ArUco marker {opts.dictionary} id {marker_id} (bimclimb markers place)"
            solid = f.createIfcExtrudedAreaSolid(
                profile, f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, 0.0)), None, None),
                up_dir, t / scale,
            )
            rep = f.createIfcShapeRepresentation(ctx, "Body", "SweptSolid", [solid])
            ifcopenshell.api.geometry.assign_representation(f, product=e, representation=rep)
            ps = ifcopenshell.api.pset.add_pset(f, product=e, name=MARKER_PSET)
            ifcopenshell.api.pset.edit_pset(f, pset=ps, properties={
                "MarkerId": f.createIfcInteger(int(marker_id)),
                "Dictionary": f.createIfcLabel(opts.dictionary),
                "Size": f.createIfcLengthMeasure(s / scale),
            })
            container = _container(f, panel_el)
            if container is not None:
                by_container.setdefault(container.id(), (container, []))[1].append(e)
            pending.append((e, site, marker_id, container))
        # containment first: the api re-localises placements it finds, so place afterwards
        for container, products in by_container.values():
            before = list(container.ContainsElements[0].RelatedElements) if container.ContainsElements else []
            rel = ifcopenshell.api.spatial.assign_container(f, products=products, relating_structure=container)
            rel.RelatedElements = before + products  # keep the existing order, then ours
        for e, site, marker_id, container in pending:
            rel_to = container.ObjectPlacement if container is not None else None
            try:
                T_wc = resolver(rel_to) if rel_to is not None else np.eye(4)
            except Exception:  # not an IfcLocalPlacement chain: place absolutely
                rel_to, T_wc = None, np.eye(4)
            T_rel = np.linalg.inv(T_wc) @ site.T_world_placement
            loc = tuple(float(v) / scale for v in T_rel[:3, 3])
            axis = tuple(float(v) for v in T_rel[:3, 2])
            ref = tuple(float(v) for v in T_rel[:3, 0])
            e.ObjectPlacement = f.createIfcLocalPlacement(
                rel_to, f.createIfcAxis2Placement3D(f.createIfcCartesianPoint(loc), f.createIfcDirection(axis),
                                                    f.createIfcDirection(ref)))
            Tw = site.T_world_placement
            X, Y, Z = Tw[:3, 0], Tw[:3, 1], Tw[:3, 2]
            c = Tw[:3, 3] + t * Z
            h = s / 2
            corners = np.array([c - h * X + h * Y, c + h * X + h * Y, c + h * X - h * Y, c - h * X - h * Y])
            T = Tw.copy()
            T[:3, 3] = c
            info = site.panel.info
            placed.append(PlacedMarker(
                id=int(marker_id), dictionary=opts.dictionary, size=s, guid=e.GlobalId, wall_guid=info.guid,
                curtain_wall=info.container, storey=info.storey, side=site.side, normal=Z.copy(),
                corners=corners, T_world_marker=T,
            ))
        # deterministic GlobalIds for everything else this run created (psets, relations)
        digest = uuid.uuid5(NAMESPACE, "|".join(keys)).hex
        counter: dict[str, int] = {}
        marker_guids = {p.guid for p in placed}
        for ent in sorted((x for x in f.by_type("IfcRoot") if x.id() >= first_new), key=lambda x: x.id()):
            if ent.GlobalId in marker_guids:
                continue
            k = counter.get(ent.is_a(), 0)
            counter[ent.is_a()] = k + 1
            ent.GlobalId = _guid(f"{digest}/{ent.is_a()}/{k}")
        _stamp_owner_histories(f, first_new)
    return placed


def _stamp_owner_histories(f: ifcopenshell.file, first_new: int) -> None:
    """Owner histories this run created record when the change was made; with
    ``SOURCE_DATE_EPOCH`` set (the reproducible-builds convention) they record that time
    instead, so the same model and options give the same bytes."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if not epoch or not epoch.strip().isdigit():
        return
    for oh in f.by_type("IfcOwnerHistory"):
        if oh.id() >= first_new:
            oh.CreationDate = int(epoch)
            if oh.LastModifiedDate is not None:
                oh.LastModifiedDate = int(epoch)


def format_summary(placed: list[PlacedMarker]) -> str:
    """``"placed 12 markers (DICT_4X4_50 ids 0-11, 40 mm) on 12 panels"``."""
    from .sheets import format_ids

    by_dict: dict[str, list[int]] = {}
    for p in placed:
        by_dict.setdefault(p.dictionary, []).append(p.id)
    sizes = sorted({p.size for p in placed})
    what = "; ".join(f"{d} ids {format_ids(ids)}" for d, ids in sorted(by_dict.items()))
    size = ", ".join(f"{s * 1000:g} mm" for s in sizes)
    panels = len({(p.wall_guid, p.side) for p in placed})
    return f"placed {len(placed)} marker{'s' if len(placed) != 1 else ''} ({what}, {size}) on {panels} panel face(s)"


def write_ifc(f: ifcopenshell.file, path: str | Path) -> None:
    """Write ``f`` to ``path`` atomically."""
    from .io import write_atomic

    write_atomic(path, f.to_string())
