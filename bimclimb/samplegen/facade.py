"""The small hand-designed façade building (same building in every schema/unit)
and the scalable benchmark façade :func:`build_facade`."""

from __future__ import annotations

import math

import numpy as np

import ifcopenshell
import ifcopenshell.api.feature
import ifcopenshell.api.geometry
import ifcopenshell.api.pset

from .common import (
    MODULE,
    MarkerIds,
    Model,
    apply,
    frame,
    polyline_walls,
    rot_z,
    translation,
)

# building placement chain: site (absolute) -> building -> storey
SITE_WORLD = rot_z(15.0, (100.0, 50.0, 0.0))
BUILDING_REL = translation(4.0, -2.0, 0.0)
STOREY_REL = rot_z(10.0, (1.5, 2.0, 3.5))

#: (left turn in degrees, columns, rows) per curtain wall, walked counter-clockwise
FACADE_WALLS = ((0.0, 4, 2), (30.0, 2, 2), (90.0, 3, 3), (60.0, 2, 2))
FACADE_START = (-3.0, -2.5)

#: (wall, col, row, side, id, du, dv, theta, size, dictionary, pset, rel_to_panel, class)
FACADE_MARKERS = (
    (0, 0, 0, "exterior", 0, 0.0, 0.0, 0.0, 0.040, "DICT_4X4_50", "BIMClimb_Marker", False, "IfcBuildingElementProxy"),
    (0, 1, 0, "exterior", 1, -0.30, 0.20, 30.0, 0.040, "DICT_4X4_50", "BIMClimb_Marker", True, "IfcBuildingElementProxy"),
    (0, 1, 0, "exterior", 2, 0.30, -0.20, 90.0, 0.040, "DICT_4X4_50", "BIMClimb_Marker", False, "IfcSign"),
    (0, 2, 1, "interior", 3, 0.10, 0.0, 180.0, 0.060, "DICT_5X5_100", "BIMClimb_Marker", True, "IfcBuildingElementProxy"),
    (1, 0, 0, "exterior", 10, 0.0, 0.30, 0.0, 0.060, "DICT_5X5_100", "BIMClimb_Marker", False, "IfcBuildingElementProxy"),
    (1, 1, 1, "interior", 11, -0.20, 0.0, -45.0, 0.040, "DICT_4X4_50", "Identity Data", True, "IfcSign"),
    (2, 1, 1, "exterior", 20, 0.0, 0.0, 90.0, 0.040, "DICT_4X4_50", "BIMClimb_Marker", False, "IfcBuildingElementProxy"),
    (2, 1, 1, "exterior", 21, 0.25, 0.0, 270.0, 0.040, "DICT_4X4_50", "Other", True, "IfcSign"),
    (2, 1, 1, "exterior", 22, -0.30, 0.40, 0.0, 0.060, "DICT_5X5_100", "BIMClimb_Marker", False, "IfcBuildingElementProxy"),
    (2, 2, 2, "interior", 23, 0.0, -0.30, 30.0, 0.040, "DICT_4X4_50", "BIMClimb_Marker", False, "IfcBuildingElementProxy"),
    (3, 0, 1, "exterior", 30, 0.15, 0.10, 180.0, 0.060, "DICT_5X5_100", "BIMClimb_Marker", True, "IfcBuildingElementProxy"),
)


def _left_of_all(points, wall_frames, margin: float) -> None:
    """Assert every storey-local xy point lies on the interior (+Y) side of
    every curtain-wall line, at least margin away."""
    for wf in wall_frames:
        o, y = wf[:3, 3], wf[:3, 1]
        for p in points:
            d = float(np.dot(np.array([p[0], p[1], 0.0]) - o, y))
            assert d > margin, (p, d)


def _rect_pts(m: np.ndarray, x0: float, y0: float, x1: float, y1: float):
    return [apply(m, (x, y, 0.0))[:2] for x in (x0, x1) for y in (y0, y1)]


def _interior(m: Model, wall_frames) -> None:
    """Columns, railing, proxy obstacle and the ignored slab/space/wall."""
    st = m.storey
    pts = []

    # rectangular column (frame)
    col = m.root("IfcColumn", "column/rect", name="Concrete-Rectangular-Column:400 x 250mm", predefined_type="COLUMN")
    rel = rot_z(20.0, (-1.5, -0.8, 0.0))
    m.contain(st, [col])
    w = m.place(col, rel, st)
    m.body(col, [m.extrude(m.rect_profile(0.40, 0.25), 3.2)])
    m._frame_truth(col, "IfcColumn", apply(w, (0, 0, 0)), apply(w, (0, 0, 3.2)), math.hypot(0.40, 0.25) / 2)
    pts += _rect_pts(rel, -0.2, -0.125, 0.2, 0.125)

    # round column (frame)
    col = m.root("IfcColumn", "column/round", name="Round Column 300", predefined_type="COLUMN")
    rel = translation(1.2, 0.6, 0.0)
    m.contain(st, [col])
    w = m.place(col, rel, st)
    m.body(col, [m.extrude(m.circle_profile(0.15), 3.2)])
    m._frame_truth(col, "IfcColumn", apply(w, (0, 0, 0)), apply(w, (0, 0, 3.2)), 0.15)
    pts += _rect_pts(rel, -0.15, -0.15, 0.15, 0.15)

    # railing: a body with several items (top rail + two posts) -> not prismatic
    rail = m.root("IfcRailing", "railing", name="Guardrail - Pipe", predefined_type="GUARDRAIL")
    rel = rot_z(25.0, (-1.5, -1.9, 0.0))
    m.contain(st, [rail])
    m.place(rail, rel, st)
    m.body(
        rail,
        [
            m.extrude(m.rect_profile(0.05, 0.05), 2.0, frame((0.0, 0.0, 1.0), (0, 0, 1), (1, 0, 0))),
            m.extrude(m.rect_profile(0.04, 0.04), 0.975, translation(0.1, 0.0, 0.0)),
            m.extrude(m.rect_profile(0.04, 0.04), 0.975, translation(1.9, 0.0, 0.0)),
        ],
    )
    m.envelope_truth(rail, "IfcRailing", prismatic=False)
    pts += _rect_pts(rel, 0.0, -0.03, 2.0, 0.03)

    # proxy obstacle without MarkerId (a box; prismatic along its extrusion)
    box = m.root("IfcBuildingElementProxy", "obstacle", name="Generic box", predefined_type="ELEMENT")
    rel = rot_z(45.0, (0.3, -0.3, 0.0))
    m.contain(st, [box])
    w = m.place(box, rel, st)
    m.body(box, [m.extrude(m.rect_profile(0.6, 0.4), 0.8)])
    ps = ifcopenshell.api.pset.add_pset(m.f, product=box, name="Other")
    ifcopenshell.api.pset.edit_pset(m.f, pset=ps, properties={"Comment": "maintenance cabinet", "Mark": "17"})
    m.envelope_truth(box, "IfcBuildingElementProxy", apply(w, (0, 0, 0)), apply(w, (0, 0, 0.8)),
                     math.hypot(0.6, 0.4) / 2, prismatic=True)
    pts += _rect_pts(rel, -0.3, -0.2, 0.3, 0.2)

    # ---- ignored ----
    slab = m.root("IfcSlab", "slab", name="Floor:Generic 200mm", predefined_type="FLOOR")
    rel = translation(-2.5, -2.0, 0.0)
    m.contain(st, [slab])
    m.place(slab, rel, st)
    m.body(slab, [m.extrude(m.rect_profile(4.3, 3.6), 0.2, translation(2.15, 1.8, -0.2))])
    m.ignored_truth(slab)
    pts += _rect_pts(rel, 0.0, 0.0, 4.3, 3.6)

    space = m.root("IfcSpace", "space", name="101", predefined_type="SPACE")
    if m.schema == "IFC2X3":
        space.InteriorOrExteriorSpace = "INTERNAL"
    rel = translation(-2.0, -1.8, 0.0)
    m.aggregate(st, [space])
    m.place(space, rel, st)
    m.body(space, [m.extrude(m.rect_profile(3.5, 3.2), 3.0, translation(1.75, 1.6, 0.0))])
    m.ignored_truth(space)
    pts += _rect_pts(rel, 0.0, 0.0, 3.5, 3.2)

    wall = m.root("IfcWall", "wall", name="Basic Wall:Interior 200", predefined_type="PARTITIONING")
    rel = translation(-2.0, 1.2, 0.0)
    m.contain(st, [wall])
    m.place(wall, rel, st)
    rep = ifcopenshell.api.geometry.add_wall_representation(m.f, context=m.body_ctx, length=2.5, height=2.8, thickness=0.2)
    ifcopenshell.api.geometry.assign_representation(m.f, product=wall, representation=rep)
    opening = m.root("IfcOpeningElement", "wall/opening", name="Opening", predefined_type="OPENING")
    ifcopenshell.api.feature.add_feature(m.f, feature=opening, element=wall)  # before its placement
    m.place(opening, translation(0.8, -0.1, 0.0), wall)
    rep = ifcopenshell.api.geometry.add_wall_representation(m.f, context=m.body_ctx, length=0.9, height=2.1, thickness=0.4)
    ifcopenshell.api.geometry.assign_representation(m.f, product=opening, representation=rep)
    m.ignored_truth(wall)
    m.ignored_truth(opening)
    pts += _rect_pts(rel, 0.0, 0.0, 2.5, 0.2)

    _left_of_all(pts, wall_frames, margin=0.3)


def build_facade_model(schema: str = "IFC4", unit: str = "mm") -> tuple[ifcopenshell.file, dict]:
    """The façade building: 4 curtain walls (0°, 30°, 90°, 60° turns), 25 panels,
    51 mullions/transoms, 11 markers, 2 columns, 1 railing, 1 proxy obstacle and
    an ignored slab, space and wall with opening. Returns (file, truth)."""
    m = Model(f"facade_{schema.lower()}_{unit}", schema, unit)
    try:
        m.skeleton(SITE_WORLD, BUILDING_REL, STOREY_REL)
        frames = polyline_walls(FACADE_START, 0.0, [(t, c) for t, c, _ in FACADE_WALLS])
        cws = [
            m.curtain_wall(f"cw{k}", frames[k], c, r, variant=k) for k, (_, c, r) in enumerate(FACADE_WALLS)
        ]
        for k, (wi, c, r, side, mid, du, dv, th, s, dic, ps, rp, cls) in enumerate(FACADE_MARKERS):
            m.marker(f"marker/{mid}", cws[wi].panels[(c, r)], side, mid, du=du, dv=dv, theta=th, size=s,
                     dictionary=dic, pset=ps, rel_to_panel=rp, ifc_class=cls)
        for cw in cws:
            m.wall_truth(cw)
        _interior(m, frames)
        return m.finish()
    finally:
        m.close()


# --------------------------------------------------------------------------
# scalable benchmark façade
# --------------------------------------------------------------------------
_GRID = [(du, dv) for dv in (-0.45, 0.0, 0.45) for du in (-0.35, 0.0, 0.35)]
#: up to 9 marker positions on a pane (offsets from its centre), centre first
SLOTS = [_GRID[i] for i in (4, 0, 8, 2, 6, 1, 7, 3, 5)]


def _facade_plan(n_elements: int, columns: int | None = None) -> tuple[int, int, int, int]:
    """(walls, cols, rows, markers) so that IfcElement count == n_elements
    (curtain walls + panels + members + markers) whenever n_elements >= 12.
    ``columns`` fixes the panels per curtain wall (default: up to 20)."""
    rows = 4
    per_wall = lambda a: 1 + a * rows + (a + 1) + a * (rows + 1)  # noqa: E731
    width = 20 if columns is None else max(1, int(columns))
    target_per_wall = per_wall(width) + 2 * width  # ~1 marker per 2 panels
    k = max(1, math.ceil(n_elements / target_per_wall))
    a = width if columns is not None else max(1, min(20, round((n_elements / k - 2) / 12)))
    fixed = k * per_wall(a)
    markers = max(0, min(9 * k * a * rows, n_elements - fixed))
    return k, a, rows, markers


def build_facade_with_truth(n_elements: int, schema: str = "IFC4", unit: str = "mm",
                            columns: int | None = None,
                            interior_markers: bool = True) -> tuple[ifcopenshell.file, dict]:
    """Like :func:`build_facade` but also returns the analytic truth."""
    k, a, rows, n_markers = _facade_plan(int(n_elements), columns)
    m = Model(f"bench_{n_elements}_{schema.lower()}_{unit}", schema, unit)
    try:
        m.skeleton(rot_z(7.0, (250.0, -80.0, 0.0)), translation(0.0, 0.0, 0.0), rot_z(-5.0, (2.0, 1.0, 0.0)))
        turn = 360.0 / max(k, 4)
        length = a * MODULE[0]
        # start so that the (regular) polygon is roughly centred on the storey origin
        inradius = (length + 0.25) / (2 * math.tan(math.radians(turn / 2)))
        start = (-length / 2, -inradius)
        frames = polyline_walls(start, 0.0, [(0.0 if i == 0 else turn, a) for i in range(k)])
        cws = [m.curtain_wall(f"cw{i}", frames[i], a, rows, variant=i) for i in range(k)]
        panels = [p for cw in cws for p in cw.panels.values()]
        P = len(panels)
        ids = MarkerIds()
        for j in range(n_markers):
            p = panels[(j * P) // n_markers] if n_markers <= P else panels[j % P]
            side = p.side or ("interior" if interior_markers and (p.col + p.row) % 3 == 0 else "exterior")
            du, dv = SLOTS[p.n_markers]
            dic, mid = ids.take("DICT_5X5_100" if j % 5 == 4 else "DICT_4X4_50")
            m.marker(
                f"marker/{j}", p, side, mid, du=du, dv=dv, theta=(37.0 * j) % 360.0,
                size=0.060 if j % 7 == 3 else 0.040,
                dictionary=dic,
                pset="Identity Data" if j % 11 == 5 else "BIMClimb_Marker",
                rel_to_panel=bool(j % 2),
                ifc_class="IfcSign" if j % 3 == 1 else "IfcBuildingElementProxy",
            )
        for cw in cws:
            m.wall_truth(cw)
        return m.finish()
    finally:
        m.close()


def build_facade(n_elements: int, schema: str = "IFC4", unit: str = "mm", columns: int | None = None,
                 interior_markers: bool = True) -> ifcopenshell.file:
    """A façade of n_elements IfcElement instances (curtain walls, panels,
    mullions/transoms, ~1 marker per 2 panels); exact for n_elements >= 12.
    ``columns``: panels per curtain wall (default up to 20; fewer gives more corners).
    ``interior_markers``: a marker on every third marked panel goes on its interior face (the
    compiler must then climb that face: a test of face choice); False puts every marker on the
    exterior, as on a façade a robot climbs from outside."""
    return build_facade_with_truth(n_elements, schema, unit, columns, interior_markers)[0]
