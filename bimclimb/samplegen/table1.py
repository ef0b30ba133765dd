"""Models reproducing the element counts of the paper's Table I (IFC4, mm).

Rows without glass are space frames (a 3D grid of straight IfcMember bars
plus face diagonals); rows with glass are curtain walls whose IfcMember parts
are mullions/transoms and whose IfcPlate parts are the glasses (cells of the
grid that are not glazed stay open)."""

from __future__ import annotations

import math
import random

import numpy as np

import ifcopenshell

from .common import MODULE, MarkerIds, Model, apply, axis_frame, polyline_walls, rot_z, translation
from .facade import SLOTS

#: row -> (frames, markers, glasses)
TABLE1 = {
    1: (18, 0, 0),
    2: (28, 0, 0),
    3: (252, 0, 0),
    4: (28, 1, 1),
    5: (1680, 0, 0),
    6: (28, 6, 6),
    7: (28, 8, 5),
    8: (28, 17, 6),
    9: (84, 18, 18),
    10: (70, 90, 10),
    11: (0, 100, 100),
}

_W28 = [(4, 2), (2, 3)]  # 17 + 11 = 28 members, 14 cells
#: row -> curtain-wall grids (cols, rows) for the rows with glass
TABLE1_WALLS = {
    4: _W28,
    6: _W28,
    7: _W28,
    8: _W28,
    9: _W28 * 3,  # 84 members, 42 cells
    10: [(4, 3), (4, 3), (4, 2), (2, 3)],  # 21 + 21 + 17 + 11 = 70 members, 38 cells
    11: [(5, 5)] * 4,  # 100 panels, no members
}

SPACING = (2.0, 1.5, 1.25)  # space-frame node spacing x, y, z (m)
CHORD = (0.08, 0.06)  # rectangular section of axis-parallel bars (m)
BRACE_R = 0.025  # round section of diagonals (m)


def members_of_grid(cols: int, rows: int) -> int:
    return (cols + 1) + cols * (rows + 1)


def _grid_counts(nx: int, ny: int, nz: int) -> tuple[int, int]:
    edges = (nx - 1) * ny * nz + nx * (ny - 1) * nz + nx * ny * (nz - 1)
    diags = (nx - 1) * (nz - 1) * ny + (ny - 1) * (nz - 1) * nx + (nx - 1) * (ny - 1) * nz
    return edges, diags


def space_frame_plan(n: int) -> tuple[int, int, int]:
    """Smallest grid (nx >= ny >= nz >= 2 nodes) whose edges <= n <= edges + diagonals."""
    best = None
    for nx in range(2, 40):
        for ny in range(2, nx + 1):
            for nz in range(2, ny + 1):
                e, d = _grid_counts(nx, ny, nz)
                if e <= n <= e + d:
                    key = (nx * ny * nz, nx - nz, nx, ny, nz)
                    if best is None or key < best:
                        best = key
    if best is None:
        raise ValueError(f"no space frame with {n} bars")
    return best[2], best[3], best[4]


def space_frame_bars(n: int) -> list[tuple[tuple, tuple, str]]:
    """n bars as (node_a, node_b, kind) with kind 'chord' or 'brace'."""
    nx, ny, nz = space_frame_plan(n)
    bars = []
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                for di, dj, dk in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
                    if i + di < nx and j + dj < ny and k + dk < nz:
                        bars.append(((i, j, k), (i + di, j + dj, k + dk), "chord"))
    diags = []
    for k in range(nz - 1):  # vertical faces, alternating direction
        for j in range(ny):
            for i in range(nx - 1):
                a, b = ((i, j, k), (i + 1, j, k + 1)) if (i + j + k) % 2 == 0 else ((i + 1, j, k), (i, j, k + 1))
                diags.append((a, b, "brace"))
        for i in range(nx):
            for j in range(ny - 1):
                a, b = ((i, j, k), (i, j + 1, k + 1)) if (i + j + k) % 2 == 0 else ((i, j + 1, k), (i, j, k + 1))
                diags.append((a, b, "brace"))
    for k in range(nz):  # horizontal faces
        for j in range(ny - 1):
            for i in range(nx - 1):
                a, b = ((i, j, k), (i + 1, j + 1, k)) if (i + j) % 2 == 0 else ((i + 1, j, k), (i, j + 1, k))
                diags.append((a, b, "brace"))
    bars += diags[: n - len(bars)]
    assert len(bars) == n
    return bars


def _space_frame(m: Model, n: int) -> None:
    st = m.storey
    sx, sy, sz = SPACING
    names = ("Truss bar", "HSS80x60", "Diagonal", "Barra")
    bars = space_frame_bars(n)
    ents = []
    for idx, (a, b, kind) in enumerate(bars):
        p0 = np.array([a[0] * sx, a[1] * sy, a[2] * sz])
        p1 = np.array([b[0] * sx, b[1] * sy, b[2] * sz])
        length = float(np.linalg.norm(p1 - p0))
        e = m.root("IfcMember", f"frame/{idx}", name=m.rng.choice(names),
                   predefined_type="CHORD" if kind == "chord" else "BRACE")
        ents.append(e)
        w = m.place(e, axis_frame(p0, p1), st)
        if kind == "chord":
            m.body(e, [m.extrude(m.rect_profile(*CHORD), length)])
            r = math.hypot(*CHORD) / 2
        else:
            m.body(e, [m.extrude(m.circle_profile(BRACE_R), length)])
            r = BRACE_R
        m._frame_truth(e, "IfcMember", apply(w, (0, 0, 0)), apply(w, (0, 0, length)), r)
    m.contain(st, ents)


def build_table1_model(row: int) -> tuple[ifcopenshell.file, dict]:
    """Model for Table I row (1..11): exact counts of IfcMember (frames),
    marker proxies and IfcPlate glasses. Returns (file, truth)."""
    if row not in TABLE1:
        raise ValueError(f"Table I has rows 1..11, not {row}")
    n_frames, n_markers, n_glass = TABLE1[row]
    m = Model(f"table1_{row:02d}", "IFC4", "mm")
    try:
        m.skeleton(rot_z(5.0, (20.0, 10.0, 0.0)), translation(0.0, 0.0, 0.0), rot_z(-12.0, (1.0, 2.0, 0.5)))
        if n_glass == 0:
            _space_frame(m, n_frames)
        else:
            grids = TABLE1_WALLS[row]
            with_members = n_frames > 0
            assert sum(members_of_grid(c, r) for c, r in grids) * with_members == n_frames
            cells = [(w, c, r) for w, (nc, nr) in enumerate(grids) for c in range(nc) for r in range(nr)]
            random.Random(f"table1/{row}").shuffle(cells)
            chosen = cells[:n_glass]
            k = len(grids)
            turn = 360.0 / max(k, 4)
            L0 = grids[0][0] * MODULE[0]
            inradius = (L0 + 0.25) / (2 * math.tan(math.radians(turn / 2)))
            frames = polyline_walls((-L0 / 2, -inradius), 0.0, [(0.0 if i == 0 else turn, c) for i, (c, _) in enumerate(grids)])
            cws = []
            for w, (nc, nr) in enumerate(grids):
                glazed = {(c, r) for ww, c, r in chosen if ww == w}
                cws.append(m.curtain_wall(f"cw{w}", frames[w], nc, nr, glazed=glazed, with_members=with_members, variant=w))
            panels = [cws[w].panels[(c, r)] for w, c, r in chosen]
            ids = MarkerIds()
            for j in range(n_markers):
                p = panels[j % len(panels)]
                side = p.side or ("exterior" if (j % len(panels)) % 2 == 0 else "interior")
                du, dv = SLOTS[p.n_markers]
                dic, mid = ids.take("DICT_5X5_100" if j % 3 == 2 else "DICT_4X4_50")
                m.marker(
                    f"marker/{j}", p, side, mid, du=du, dv=dv, theta=(53.0 * j) % 360.0,
                    size=0.060 if j % 4 == 3 else 0.040,
                    dictionary=dic,
                    # at least one marker per file carries MarkerId in another pset, without Size
                    pset="Identity Data" if j % 6 == 5 or (n_markers < 6 and j == n_markers - 1) else "BIMClimb_Marker",
                    rel_to_panel=bool(j % 2),
                )
            for cw in cws:
                m.wall_truth(cw)
        f, t = m.finish()
    finally:
        m.close()
    assert (len(f.by_type("IfcMember")), len(t["markers"]), len(f.by_type("IfcPlate"))) == TABLE1[row]
    return f, t
