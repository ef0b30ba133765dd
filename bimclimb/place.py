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
"""

from __future__ import annotations

import contextlib
import math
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
        return replace(self, dictionary=dictionary, walls=tuple(w.strip() for w in self.walls if w.strip()))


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


def _sites_on_face(pf, face, side: str, opts: PlaceOptions, frames, existing, notes: Callable[[str], None]):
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
    centres = erode_by_square(free, half)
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
        origin = p[0] * right + p[1] * up + face.offset * n
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = right, up, n, origin
        sites.append(_Site(pf, face, T, side))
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

    ``notes`` receives one line per panel (or marker) skipped for lack of room.  Raises
    :class:`PlaceError` when the model has no climbable panel, ``walls`` names none, no
    marker fits, or the dictionary has too few free ids; :class:`InputError` for bad
    options (an unknown dictionary lists the valid ones)."""
    from .compiler.classify import classify
    from .compiler.frames import extract_frames
    from .compiler.geometry import element_shapes, placement_origins
    from .compiler.markers import extract_markers
    from .compiler.pipeline import building_centre
    from .compiler.walls import LargeFaceFinder, choose_walls, extract_panel_faces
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
    shapes, _ = element_shapes(f, cls.selected, model.unit_scale)
    finder = LargeFaceFinder()
    panel_faces, _ = extract_panel_faces(cls.panels + cls.body_walls, shapes, finder)
    existing, _ = extract_markers(cls.markers, shapes, panel_faces, finder)
    frame_out, _ = extract_frames(cls.frames, "frame", shapes)
    frames = [fo.cylinder for fo in frame_out]
    centre = building_centre(shapes, placement_origins(f, cls.context, model.unit_scale))
    faces_with_markers: dict[int, set[int]] = {}
    for m in existing:
        faces_with_markers.setdefault(m.panel_index, set()).add(m.face_index)
    walls, _ = choose_walls(panel_faces, faces_with_markers, centre)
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
    placed = _write(f, model.unit_scale, sites, free_ids, opts, cls)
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
    return placed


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
