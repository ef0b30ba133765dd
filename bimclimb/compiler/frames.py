"""Stage 5, frames and envelopes (EXTRACTFRAME, CYLINDRICALENVELOPE).

Every frame (mullion, transom, beam, column, non-plate curtain-wall part) and every other
selected obstacle becomes a cylinder {p0, p1, radius} containing all its vertices: exact for
straight prismatic members (axis along the member, radius the section's circumradius, ends
at the member's ends), the smallest-volume cylinder found otherwise.

Every element also gets its convex hull (the obstacle shape a planner collides against) and,
when its cylinder holds more than :data:`DECOMPOSE_ABOVE` times the hull's volume (a railing,
a slab-like beam, an L-shaped member), a decomposition into several cylinders whose union
encloses it (:mod:`bimclimb.kernels.decompose`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from dataclasses import dataclass

import numpy as np

from ..kernels.cylinder import Cylinder, cylinder_along, enveloping_cylinder, min_enclosing_circle, prism_or_smaller
from ..kernels.decompose import COMPONENT_TARGET, PROFILE_TARGET, shadow_cover, cover_profile, decompose, disc_union_area, union_volume
from ..kernels.polygon import convex_hull_2d, plane_basis
from ..kernels.hull import (
    HullMesh,
    canonical_batch,
    convex_hull,
    cylinder_hulls_batch,
    is_round_section,
    prism_hull,
    prism_volume,
    transform_batch,
)
from ..kernels.polygon import planar_faces
from .classify import ElementInfo, Issue
from .extrusions import Prism
from .geometry import Mesh, Shape


@dataclass(frozen=True)
class FrameOut:
    info: ElementInfo
    kind: str  # "frame" | "envelope"
    cylinder: Cylinder  # world coordinates
    hull: HullMesh | None = None  # world coordinates
    cylinders: "Parts | None" = None  # world coordinates; None: the cylinder suffices


@dataclass(frozen=True)
class Parts:
    """A decomposition: ``p0, p1: (k, 3)`` ends (lower first) and ``radius: (k,)``, the
    cylinders in lexicographic order of their ends."""

    p0: np.ndarray
    p1: np.ndarray
    radius: np.ndarray

    def __len__(self) -> int:
        return self.radius.shape[0]

    def as_cylinders(self) -> list[Cylinder]:
        return [Cylinder(a, b, float(r)) for a, b, r in zip(self.p0, self.p1, self.radius)]


#: a decomposition is given when the single cylinder's volume exceeds this many hull volumes
DECOMPOSE_ABOVE = 2.0


@dataclass(frozen=True)
class _Local:
    """Per-shape analysis in the shape's own frame (cached on its key)."""

    cylinder: Cylinder
    hull: HullMesh | None
    cylinders: tuple[Cylinder, ...] | None
    #: a round prism (circle profile, or its tessellation by the kernel): the hull is the
    #: cylinder's circumscribed prism, made in world coordinates so both paths agree
    round: bool = False
    #: a prism along +Z decomposed by its profile's discs: ``(base (k, 3) at z = 0,
    #: radius (k,))``, shared by every depth of the profile, and the depth
    discs: tuple[np.ndarray, np.ndarray] | None = None
    depth: float = 0.0

    def local_parts(self) -> list[Cylinder] | None:
        """The decomposition in the shape's frame, as cylinders."""
        if self.discs is not None:
            base, r = self.discs
            top = base + np.array([0.0, 0.0, self.depth])
            return [Cylinder(a, b, float(x)) for a, b, x in zip(base, top, r)]
        return None if self.cylinders is None else list(self.cylinders)


def _profile_discs(points: np.ndarray, c: Cylinder) -> tuple[np.ndarray, np.ndarray] | None:
    """Discs ``(base (k, 3), radius (k,))`` over the section of the prism along +Z with
    vertices ``points`` and exact cylinder ``c`` (bases at c.p0's height), when they meet the
    target; None otherwise (the caller tries harder)."""
    basis = plane_basis(c.axis)
    discs = cover_profile((points - c.p0) @ basis.T)
    if discs is None:
        return None
    area = _area(_section(points, basis))
    r = np.array([d[1] for d in discs])
    if disc_union_area([d[0] for d in discs], r) > PROFILE_TARGET * area:
        return None
    base = c.p0 + np.array([d[0] for d in discs]) @ basis
    base.setflags(write=False)
    return base, r


def _section_cover(points: np.ndarray, c: Cylinder, profiles: dict, key: str | None) -> list[Cylinder] | None:
    """Cylinders covering the right prism with vertices ``points`` whose exact cylinder is
    ``c``: discs over its section (:func:`cover_profile`, frame-independent) extruded from
    end to end; ``key`` caches the discs (a profile's, relative to ``c.p0``).  A box whose
    section no disc tiling fits within the target (a thin plate) is also tried across its
    two other edges, and the fewest cylinders within the target (else the least volume) win."""
    basis = plane_basis(c.axis)
    if key is None or key not in profiles:
        discs = cover_profile((points - c.p0) @ basis.T, cache=profiles)
        if key is not None:
            profiles[key] = discs
    else:
        discs = profiles[key]
    best = _extrude(discs, c, basis)
    hull_vol = _area(_section(points, basis)) * c.length
    if best is None or _total(best) <= PROFILE_TARGET * hull_vol:
        return best
    section = _section(points, basis)
    if section.shape[0] != 4 or not _is_rectangle(section):
        return best
    for edge in (section[1] - section[0], section[2] - section[1]):
        axis = edge @ basis
        axis /= np.linalg.norm(axis)
        cyl = cylinder_along(points, axis)
        b = plane_basis(axis)
        other = _extrude(cover_profile((points - cyl.p0) @ b.T, cache=profiles), cyl, b)
        if other is None:
            continue
        if _rank(other, hull_vol) < _rank(best, hull_vol):
            best = other
    return best


def _section(points: np.ndarray, basis: np.ndarray) -> np.ndarray:
    return convex_hull_2d(points @ basis.T)


def _area(P: np.ndarray) -> float:
    x, y = P[:, 0], P[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def _total(cyls: list[Cylinder]) -> float:
    """Volume of the union of ``cyls`` (:func:`~bimclimb.kernels.decompose.union_volume`)."""
    return union_volume([c.p0 for c in cyls], [c.p1 for c in cyls], [c.radius for c in cyls])


def _rank(cyls: list[Cylinder], hull_vol: float) -> tuple:
    ok = _total(cyls) <= PROFILE_TARGET * hull_vol
    return (not ok, len(cyls) if ok else 0, round(_total(cyls) / hull_vol, 9))


def _extrude(discs, c: Cylinder, basis: np.ndarray) -> list[Cylinder] | None:
    if discs is None:
        return None
    d = c.p1 - c.p0
    out = []
    for q, r in discs:
        base = c.p0 + q @ basis
        out.append(Cylinder(base, base + d, float(r)))
    return out


def _analyse(shape: Shape, profiles: dict[str, list | None]) -> _Local:
    if isinstance(shape, Prism):
        pkey = shape.key.rsplit("/", 1)[0]
        # one profile at many lengths (exporters' members): its section's numbers once
        section = profiles.get("section/" + pkey)
        if section is None:
            section = profiles["section/" + pkey] = _section_numbers(shape.profile, shape.radius)
        c = _prism_cylinder(shape, section)
        if shape.radius is not None:
            return _Local(c, None, None, True)
        hit = profiles.get("hull2d/" + pkey)
        if hit is None:
            flat = prism_hull(shape.profile, 1.0)
            hit = profiles["hull2d/" + pkey] = (flat, prism_volume(flat))
        flat, area = hit
        hull = flat.with_depth(shape.depth)
        vol = area * shape.depth
        # a profile wider than deep (a plate, or a member drawn as its side outline pushed
        # through its thickness): a smaller cylinder than the disc along the extrusion, as
        # the mesh path takes (a 3.2 m Revit mullion drawn so was a 1.6 m disc, 84x its hull)
        single = prism_or_smaller(hull.vertices, c)
        parts = None
        d = single.p1 - single.p0
        length = math.sqrt(d.dot(d))  # single.volume: the kernel property's arithmetic, once
        if float(np.pi * single.radius**2 * length) > DECOMPOSE_ABOVE * vol:
            if abs(c.axis[2]) > 1 - 1e-12:
                # discs over the profile: one cover serves every depth of the profile
                dkey = "discs/" + pkey
                if dkey not in profiles:
                    profiles[dkey] = _profile_discs(hull.vertices, c)
                discs = profiles[dkey]
                if discs is not None:
                    return _Local(single, hull, None, False, discs, float(c.p1[2] - c.p0[2]))
            parts = _section_cover(hull.vertices, c, profiles, None)
            if single is not c:  # and over the shadow along the smaller cylinder
                other = shadow_cover(hull.vertices, single.axis, COMPONENT_TARGET, profiles)
                if other is not None and (parts is None or _rank(other, vol) < _rank(parts, vol)):
                    parts = other
        c = single
    else:
        c = _mesh_cylinder(shape)
        try:
            hull = convex_hull(shape.local)
        except ValueError:
            return _Local(c, None, None)  # flat: no volume to compare with
        if c.exact and is_round_section(hull.vertices, c.p0, c.p1, c.radius):
            return _Local(c, hull, None, True)
        vol = hull.volume
        parts = None
        if c.volume > DECOMPOSE_ABOVE * vol:
            parts = _section_cover(hull.vertices, c, profiles, None) if c.exact else decompose(shape.local, shape.faces, vol, cache=profiles)
        elif (pieces := _apart(shape, vol)) is not None and c.volume > DECOMPOSE_ABOVE * pieces:
            # pieces apart (studs written as one member spread over a wall): their joint hull
            # is mostly air, so the cylinder is measured against the pieces' own hulls
            parts = decompose(shape.local, shape.faces, pieces, cache=profiles)
    if parts is not None and _total(parts) >= c.volume:
        parts = None  # no better than the one cylinder
    return _Local(c, hull, None if parts is None else tuple(parts))


#: pieces whose hulls fill less than this share of their joint hull are apart
APART = 0.5


def _apart(mesh: Mesh, whole: float) -> float | None:
    """The summed hull volumes of ``mesh``'s connected components when there are several
    and they fill less than :data:`APART` of their joint hull (``whole``), else None."""
    from ..kernels.decompose import components

    index = components(mesh.local, mesh.faces)
    if len(index) < 2:
        return None
    total = 0.0
    for c in index:
        try:
            total += convex_hull(mesh.local[c]).volume
        except ValueError:  # a flat piece
            pass
    return total if 0 < total < APART * whole else None


def _moved(c: Cylinder, R: np.ndarray, t: np.ndarray) -> Cylinder:
    return Cylinder(R @ c.p0 + t, R @ c.p1 + t, c.radius, c.exact)


def _mesh_cylinder(mesh: Mesh) -> Cylinder:
    faces = planar_faces(mesh.local, mesh.faces)
    # candidate axes: the normals of the largest faces, and of the faces made of the most
    # triangles (a meshed round column's caps are small but many-sided)
    by_triangles = sorted(faces, key=lambda f: -f.triangles.size)[:4]
    axes = [f.normal for f in faces[:24]] + [f.normal for f in by_triangles]
    return enveloping_cylinder(mesh.local, np.array(axes) if axes else None)


def _is_rectangle(P: np.ndarray) -> bool:
    if P.shape[0] != 4:
        return False
    e = np.roll(P, -1, axis=0) - P
    dots = np.abs((e * np.roll(e, -1, axis=0)).sum(axis=1))
    return bool((dots <= 1e-9 * (e**2).sum(axis=1)).all())


def _section_numbers(P: np.ndarray, radius: float | None) -> tuple:
    """What :func:`_prism_cylinder` needs of a profile, whatever the depth:
    (is a rectangle, its two edge lengths, the section's smallest circle's centre x, y and radius)."""
    rect = _is_rectangle(P)
    e0 = float(np.hypot(*(P[1] - P[0]))) if rect else 0.0
    e1 = float(np.hypot(*(P[2] - P[1]))) if rect else 0.0
    if radius is not None:
        # a circle: its centre is the profile's centroid (the polygon is regular)
        c, r = P.mean(axis=0), radius
    else:
        c, r = min_enclosing_circle(P)
    return rect, e0, e1, float(c[0]), float(c[1]), float(r)


def _prism_cylinder(prism: Prism, section: tuple | None = None) -> Cylinder:
    """Exact cylinder of a right prism, in its solid frame: the section's minimal enclosing
    circle, along the extrusion — or, for a box longer across than deep, along its longest
    edge, as the mesh path chooses the longest prism direction (a flatter one:
    :func:`~bimclimb.kernels.cylinder.prism_or_smaller`).  ``section``: the profile's
    :func:`_section_numbers` (computed when not given)."""
    P = prism.profile
    d = prism.depth
    rect, e0, e1, cx, cy, r = section if section is not None else _section_numbers(P, prism.radius)
    if rect:
        if max(e0, e1) > d:
            local = np.zeros((8, 3))
            local[:4, :2] = P
            local[4:, :2] = P
            local[4:, 2] = d
            edge = P[1] - P[0] if e0 >= e1 else P[2] - P[1]
            axis = np.array([edge[0], edge[1], 0.0])
            return enveloping_cylinder(local, np.array([axis / np.linalg.norm(axis)]))
    return Cylinder(np.array([cx, cy, 0.0]), np.array([cx, cy, d]), r, True)


def _canonical_parts(P0: np.ndarray, P1: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, ...]:
    """Ends ``(E, k, 3)`` swapped so the lower (z, y, x at 1e-9 m) comes first, and each
    element's cylinders sorted by their ends: one order whichever frame they came from."""
    a, b = np.round(P0, 9), np.round(P1, 9)
    swap = (b[..., 2] < a[..., 2]) | ((b[..., 2] == a[..., 2]) & (
        (b[..., 1] < a[..., 1]) | ((b[..., 1] == a[..., 1]) & (b[..., 0] < a[..., 0]))))
    P0, P1 = np.where(swap[..., None], P1, P0), np.where(swap[..., None], P0, P1)
    q0, q1 = np.round(P0, 9), np.round(P1, 9)
    order = np.lexsort((np.round(r, 9), q1[..., 0], q1[..., 1], q1[..., 2], q0[..., 0], q0[..., 1], q0[..., 2]), axis=-1)
    rows = np.arange(order.shape[0])[:, None]  # (take_along_axis's fancy indexing, spelt out)
    return P0[rows, order], P1[rows, order], np.asarray(r)[rows, order]


def _stacked(arrays: list[np.ndarray]) -> np.ndarray:
    """``np.stack(arrays)`` of equal-shape float arrays: the same array, without its per-array
    checks (most of its cost on a few dozen small ones)."""
    return np.array(arrays, dtype=float)


def _world_parts(rows) -> list[Parts | None]:
    """Every row's decomposition in world coordinates; the disc covers of one profile in
    one batch."""
    parts: list[Parts | None] = [None] * len(rows)
    batches: dict[int, list[int]] = {}
    for i, (_, _, local, M) in enumerate(rows):
        if local.discs is not None:
            batches.setdefault(id(local.discs[0]), []).append(i)
        elif local.cylinders is not None:
            R, t = M[:3, :3], M[:3, 3]
            P0 = np.array([c.p0 for c in local.cylinders]) @ R.T + t
            P1 = np.array([c.p1 for c in local.cylinders]) @ R.T + t
            parts[i] = Parts(*_canonical_parts(P0[None], P1[None], np.array([[c.radius for c in local.cylinders]])))
            parts[i] = Parts(parts[i].p0[0], parts[i].p1[0], parts[i].radius[0])
    for idx in batches.values():
        base, r = rows[idx[0]][2].discs
        M = _stacked([rows[i][3] for i in idx])
        depth = np.array([rows[i][2].depth for i in idx])
        P0 = np.einsum("kj,eij->eki", base, M[:, :3, :3]) + M[:, None, :3, 3]
        P1 = P0 + depth[:, None, None] * M[:, None, :3, 2]
        A, B, Rr = _canonical_parts(P0, P1, np.broadcast_to(r, (len(idx), r.size)))
        for j, i in enumerate(idx):
            parts[i] = Parts(A[j], B[j], Rr[j])
    return parts


def _world_hulls(rows) -> list[HullMesh | None]:
    """The canonical world hull of every row, computed in batches of one facet structure
    (thousands of members: per-element numpy calls would cost more than the rest)."""
    hulls: list[HullMesh | None] = [None] * len(rows)
    batches: dict[tuple, list[int]] = {}
    hulled = [i for i, row in enumerate(rows) if not row[2].round and row[2].hull is not None]
    # every placement's handedness in one call (np.linalg.det per 3 x 3 costs more than the rest)
    mirrored = (np.linalg.det(_stacked([rows[i][3][:3, :3] for i in hulled])) < 0).tolist() if hulled else []
    flips = dict(zip(hulled, mirrored))
    for i, (_, _, local, M) in enumerate(rows):
        if local.round:
            batches.setdefault(("round",), []).append(i)
        elif local.hull is not None:
            batches.setdefault((id(local.hull.facets), local.hull.vertices.shape[0], flips[i]), []).append(i)
    for key, idx in batches.items():
        if key[0] == "round":
            cyls = [rows[i][1] for i in idx]
            V, F = cylinder_hulls_batch(np.array([c.p0 for c in cyls]), np.array([c.p1 for c in cyls]),
                                        np.array([c.radius for c in cyls]))
        else:
            first = rows[idx[0]][2].hull
            groups = first.facets if not key[2] else tuple(g[:, ::-1] for g in first.facets)
            local = _stacked([rows[i][2].hull.vertices for i in idx])
            V, F = canonical_batch(transform_batch(local, _stacked([rows[i][3] for i in idx])), groups)
        for j, i in enumerate(idx):
            hulls[i] = HullMesh(V[j], F[j])
    return hulls


def shape_key(shape: Shape) -> str:
    """The key of a shape's analysis (:func:`analyse_shapes`): equal keys, equal analyses."""
    return ("p" if isinstance(shape, Prism) else "m") + shape.key


def analyse_shapes(shapes: list[Shape]) -> dict[str, "_Local | str"]:
    """Each distinct local shape's cylinder, hull and decomposition (in its own frame), by
    :func:`shape_key`; the reason instead where it fails.  One cache of sections serves
    them all (run the shapes of one profile together)."""
    profiles: dict[str, list | None] = {}
    out: dict[str, _Local | str] = {}
    for shape in shapes:
        key = shape_key(shape)
        if key not in out:
            out[key] = _analysis(shape, profiles)
    return out


def _analysis(shape: Shape, profiles: dict[str, list | None]) -> "_Local | str":
    """:func:`_analyse`, or the reason it fails."""
    try:
        return _analyse(shape, profiles)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return str(exc)


def extract_frames(
    elements: tuple[ElementInfo, ...], kind: str, shapes: dict[str, Shape],
    progress: Callable[[int], None] | None = None, analysed: dict[str, "_Local | str"] | None = None,
) -> tuple[list[FrameOut], list[Issue]]:
    """The enveloping cylinder, hull and decomposition of each element; ``progress(done)``
    after each element whose shape was analysed (the costly part).  ``analysed``: shapes
    analysed already (:func:`analyse_shapes`, by worker processes)."""
    out: list[FrameOut] = []
    issues: list[Issue] = []
    cache: dict[str, _Local | str] = dict(analysed or {})
    profiles: dict[str, list | None] = {}
    rows: list[tuple[ElementInfo, Cylinder, _Local, np.ndarray]] = []
    for done, info in enumerate(elements, 1):
        shape = shapes.get(info.guid)
        if shape is None:
            continue
        key = shape_key(shape)
        if key not in cache:
            if progress is not None:
                progress(done - 1)
            cache[key] = _analysis(shape, profiles)
        local = cache[key]
        if isinstance(local, str):
            issues.append(Issue(info.guid, info.ifc_class, f"{kind} skipped: {local}", "cylinder-failed"))
            continue
        rows.append((info, _moved(local.cylinder, shape.matrix[:3, :3], shape.matrix[:3, 3]), local, shape.matrix))
    if progress is not None:
        progress(len(elements))
    hulls = _world_hulls(rows)
    parts = _world_parts(rows)
    for (info, cyl, _, _), hull, p in zip(rows, hulls, parts):
        out.append(FrameOut(info, kind, cyl, hull, p))
    return out, issues
