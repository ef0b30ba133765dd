"""Obstacle shapes of map 1.1.0: every frame/envelope's convex hull (against the geometry
kernel's own mesh of the element and scipy's hull), and the cylinder decompositions of
elements one cylinder fits badly (sample railing and mullions, an L-shaped and slab-like
solid), which must enclose the element within 1.5x its hull's volume."""

from __future__ import annotations

import json
import math

import ifcopenshell
import ifcopenshell.geom
import numpy as np
import pytest
import shapely.geometry
import trimesh
from scipy.spatial import ConvexHull

from bimclimb.climbmap import load_map_data
from bimclimb.compiler.pipeline import compile_model
from bimclimb.kernels.cylinder import Cylinder
from bimclimb.kernels.decompose import components, contains_any
from bimclimb.kernels.hull import HullMesh, convex_hull, cylinder_hull, inside, mesh_volume
from bimclimb.mapinfo import map_info
from conftest import SAMPLES

SAMPLE = SAMPLES / "facade_ifc4_m.ifc"  # metres: kernel coordinates are map coordinates
_cache: dict = {}


def compiled():
    if "map" not in _cache:
        _cache["map"] = compile_model(SAMPLE, allow_empty=True).map
    return _cache["map"]


def kernel_meshes() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World vertices and faces of every frame/envelope, meshed by IfcOpenShell's default
    kernel (OpenCASCADE), independently of the compiler's paths."""
    if "meshes" not in _cache:
        f = ifcopenshell.open(str(SAMPLE))
        s = ifcopenshell.geom.settings()
        s.set("use-world-coords", True)
        out = {}
        for fr in compiled().frames:
            shape = ifcopenshell.geom.create_shape(s, f.by_guid(fr.guid))
            v = np.array(shape.geometry.verts, dtype=float).reshape(-1, 3)
            fc = np.array(shape.geometry.faces, dtype=np.int64).reshape(-1, 3)
            out[fr.guid] = (v, fc)
        _cache["meshes"] = out
    return _cache["meshes"]


def volume(c) -> float:
    return math.pi * c.radius**2 * float(np.linalg.norm(np.subtract(c.p1, c.p0)))


def union_volume(cyls) -> float:
    """Volume of the union of cylinders: for parallel cylinders of one extent (every prism
    cover), shapely's union of their discs (fine polygons) x the length; else the sum of
    their volumes (an upper bound)."""
    P0 = np.array([np.asarray(c.p0, dtype=float) for c in cyls])
    P1 = np.array([np.asarray(c.p1, dtype=float) for c in cyls])
    d = P1[0] - P0[0]
    length = float(np.linalg.norm(d))
    axis = d / length
    if not (np.allclose(P1 - P0, d, atol=1e-9) and np.allclose(P0 @ axis, P0[0] @ axis, atol=1e-9)):
        return sum(volume(c) for c in cyls)
    u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    discs = [shapely.geometry.Point(float(p @ u), float(p @ w)).buffer(c.radius, quad_segs=1024) for p, c in zip(P0, cyls)]
    return shapely.union_all(discs).area * length


def kernel_cyl(c) -> Cylinder:
    return Cylinder(np.array(c.p0), np.array(c.p1), c.radius)


def inner_points(v: np.ndarray, faces: np.ndarray, n: int, rng) -> np.ndarray:
    """Points inside the solid: random convex combinations of each connected component's
    vertices (the sample's components are convex boxes and prisms)."""
    pts = [v]
    for comp in components(v, faces):
        w = rng.dirichlet(np.ones(comp.size) * 0.3, size=n)
        pts.append(w @ v[comp])
    return np.concatenate(pts)


def test_every_entry_has_an_outward_closed_hull_holding_the_kernel_mesh():
    m = compiled()
    meshes = kernel_meshes()
    assert m.frames and all(f.hull is not None for f in m.frames)
    for f in m.frames:
        V = np.array(f.hull.vertices)
        F = np.array(f.hull.faces)
        tm = trimesh.Trimesh(V, F, process=False)
        assert tm.is_watertight and tm.is_winding_consistent, f.guid
        assert tm.volume > 0, f.guid  # outward by the right-hand rule
        v, _ = meshes[f.guid]
        assert inside(HullMesh(V, F), v).max() <= 1e-9, f.guid
        ref = ConvexHull(v).volume
        if f.ifc_class == "IfcColumn" and len(V) > 8:
            # a round column: the circumscribed 16-gon holds the kernel's inscribed polygon
            assert ref <= tm.volume <= ref * 1.02, f.guid
        else:
            assert abs(tm.volume - ref) <= 1e-9 * max(ref, 1.0), f.guid


def test_sample_railing_is_covered_by_its_parts():
    m = compiled()
    (rail,) = [f for f in m.frames if f.ifc_class == "IfcRailing"]
    # the one smallest cylinder is a disc across the railing; the decomposition is rail + 2 posts
    assert rail.cylinders is not None and len(rail.cylinders) == 3
    v, fc = kernel_meshes()[rail.guid]
    pts = inner_points(v, fc, 4000, np.random.default_rng(1))
    assert contains_any([kernel_cyl(c) for c in rail.cylinders], pts, 1e-9).all()
    hv = ConvexHull(v).volume
    total = sum(volume(c) for c in rail.cylinders)
    assert volume(rail) > 2 * hv and total <= 1.5 * hv
    # tight: the generator's rail 2 x 0.05 x 0.05 and posts 0.975 x 0.04 x 0.04 in their
    # circumscribed cylinders
    truth = math.pi * (2 * 0.05**2 / 2 * 2.0 + 2 * 2 * 0.04**2 / 2 * 0.975) / 2
    assert total == pytest.approx(truth, rel=1e-6)


def test_mullion_decompositions_enclose_and_meet_the_bound():
    m = compiled()
    meshes = kernel_meshes()
    decomposed = [f for f in m.frames if f.cylinders is not None and f.ifc_class == "IfcMember"]
    assert decomposed
    rng = np.random.default_rng(2)
    for f in decomposed[:6]:
        v, fc = meshes[f.guid]
        hv = ConvexHull(v).volume
        assert volume(f) > 2 * hv
        # a 50 x 150 mm mullion: 3 cylinders along its section's long axis suffice
        assert len(f.cylinders) <= 4, f.guid
        assert union_volume(f.cylinders) <= 1.5 * hv, f.guid
        assert contains_any([kernel_cyl(c) for c in f.cylinders], inner_points(v, fc, 3000, rng), 1e-9).all()


def _box_points(lo, hi, n, rng):
    return rng.uniform(lo, hi, (n, 3))


@pytest.mark.parametrize("case", ["L", "slab", "plate"])
def test_decomposition_of_l_shaped_and_slab_solids(case):
    rng = np.random.default_rng(3)
    if case == "L":  # 1 m x 1 m L of 0.2 m arms, 3 m long: hull section 1 - 0.8^2 / 2
        poly = shapely.geometry.Polygon([(0, 0), (1, 0), (1, 0.2), (0.2, 0.2), (0.2, 1), (0, 1)])
        mesh = trimesh.creation.extrude_polygon(poly, 3.0)
        boxes = [([0, 0, 0], [1, 0.2, 3]), ([0, 0, 0], [0.2, 1, 3])]
        hv = (1 - 0.8**2 / 2) * 3.0
    elif case == "slab":  # a Tekla-like slab "beam", 6 m x 3 m x 0.2 m
        mesh = trimesh.creation.box(bounds=[[0, 0, 0], [6, 3, 0.2]])
        boxes = [([0, 0, 0], [6, 3, 0.2])]
        hv = 3.6
    else:  # a thin plate, tilted
        mesh = trimesh.creation.box(bounds=[[0, 0, 0], [1.2, 0.8, 0.02]])
        boxes = [([0, 0, 0], [1.2, 0.8, 0.02])]
        hv = 1.2 * 0.8 * 0.02
    v, fc = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    assert convex_hull(v).volume == pytest.approx(hv, rel=1e-9)
    # through the compiler's mesh path (the L is found to be a prism: its section is tiled)
    from bimclimb.compiler.frames import _analyse
    from bimclimb.compiler.geometry import Mesh

    local = _analyse(Mesh(f"test-{case}", v, fc, np.eye(4), np.eye(4)), {})
    cyls = local.local_parts()
    assert cyls is not None and local.cylinder.volume > 2 * hv
    pts = np.concatenate([v] + [_box_points(lo, hi, 20000, rng) for lo, hi in boxes])
    assert contains_any(cyls, pts, 1e-9).all()
    assert union_volume(cyls) <= 1.5 * hv


def test_cylinder_hull_holds_the_cylinder():
    p0, p1, r = np.array([1.0, 2.0, 3.0]), np.array([1.5, 1.0, 7.0]), 0.3
    h = cylinder_hull(p0, p1, r)
    a = (p1 - p0) / np.linalg.norm(p1 - p0)
    u = np.cross(a, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(a, u)
    t = np.linspace(0, 2 * np.pi, 721)
    ring = r * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * w)
    pts = np.concatenate([p0 + ring, p1 + ring])
    assert inside(h, pts).max() <= 1e-12
    assert mesh_volume(h.vertices, h.faces) == pytest.approx(
        16 * math.tan(math.pi / 16) * r**2 * np.linalg.norm(p1 - p0), rel=1e-9)


def test_map_bytes_round_trip_one_entry_per_line():
    m = compiled()
    text = m.to_json()
    again = load_map_data(json.loads(text)).to_json()
    assert again == text
    lines = text.splitlines()
    assert sum(1 for ln in lines if '"hull": {' in ln) == len(m.frames)


def test_a_1_0_map_still_reads():
    data = json.loads(compiled().to_json())
    data["schema_version"] = "1.0.0"
    for f in data["frames"]:
        del f["hull"], f["cylinders"]
    old = load_map_data(data)
    assert all(f.hull is None and f.cylinders is None for f in old.frames)
    assert map_info(old)["obstacles"] is None


def test_info_reports_envelope_to_hull_ratios():
    m = compiled()
    ob = map_info(m)["obstacles"]
    meshes = kernel_meshes()
    ratios = {f.guid: volume(f) / ConvexHull(meshes[f.guid][0]).volume for f in m.frames}
    worst = max(ratios, key=ratios.get)
    assert ob["with_hull"] == len(m.frames)
    assert ob["cylinder"]["worst"] == pytest.approx(ratios[worst], rel=2e-2)
    assert ratios[ob["cylinder"]["worst_guid"]] == pytest.approx(ratios[worst], rel=2e-2)  # mullions tie
    assert ob["cylinder"]["mean"] == pytest.approx(np.mean(list(ratios.values())), rel=2e-2)
    assert ob["best"]["worst"] < 2.0 < ob["cylinder"]["worst"]
    # the decompositions owed (one cylinder over twice the kernel mesh's hull), all made
    assert ob["needed"] == sum(r > 2.0 for r in ratios.values()) > 0
    assert ob["within"] == ob["needed"] and ob["missed"] == []


@pytest.mark.parametrize("seed", range(6))
def test_profile_cover_encloses_random_convex_sections(seed):
    from bimclimb.kernels.decompose import cover_profile

    rng = np.random.default_rng(seed)
    # an elongated random convex polygon (a deep mullion or a flat plate section)
    pts = rng.normal(size=(12, 2)) * [rng.uniform(2, 6), 1.0] * 0.05
    hull = ConvexHull(pts)
    P = pts[hull.vertices]
    discs = cover_profile(P)
    assert discs is not None
    inside_pts = rng.dirichlet(np.ones(len(P)) * 0.2, size=20000) @ P
    inside_pts = np.concatenate([inside_pts, P])
    d = np.stack([np.linalg.norm(inside_pts - c, axis=1) - r for c, r in discs], axis=1)
    assert (d.min(axis=1) <= 1e-12).all()
    # never worse than the section's one smallest circle
    from bimclimb.kernels.cylinder import min_enclosing_circle

    _, r0 = min_enclosing_circle(P)
    union = shapely.union_all([shapely.geometry.Point(*c).buffer(r, quad_segs=1024) for c, r in discs]).area
    assert union <= math.pi * r0**2 * (1 + 1e-9)
    # and the cover's own measure of its union is shapely's (to the polygons' error)
    from bimclimb.kernels.decompose import disc_union_area

    assert disc_union_area([c for c, _ in discs], [r for _, r in discs]) == pytest.approx(union, rel=3e-5)


@pytest.mark.parametrize("aspect", [2.0, 3.0, 4.0, 6.0, 12.0, 40.0])
def test_thin_boxes_meet_the_bound(aspect, tmp_path):
    """Rectangular members and plates through the compiler's prism path: enclosing the
    box, their union within 1.5x the hull for sections up to 40:1 (strips of discs along the
    section's long axis; a plate covered across its thickness)."""
    from bimclimb.compiler.frames import _analyse
    from bimclimb.compiler.extrusions import Prism

    t = 0.02
    P = np.array([[0, 0], [aspect * t, 0], [aspect * t, t], [0, t]]) - [aspect * t / 2, t / 2]
    for depth in (3.0, 0.3):
        prism = Prism(key=f"test{aspect}/{depth}", placement=np.eye(4), matrix=np.eye(4), profile=P, depth=depth)
        local = _analyse(prism, {})
        hv = aspect * t * t * depth
        cyls = local.local_parts()
        if cyls is None:
            assert local.cylinder.volume <= 2 * hv
            continue
        bound = 1.5
        assert union_volume(cyls) <= bound * hv, (aspect, depth)
        rng = np.random.default_rng(0)
        pts = rng.uniform([-aspect * t / 2, -t / 2, 0], [aspect * t / 2, t / 2, depth], (20000, 3))
        assert contains_any(cyls, pts, 1e-9).all()


@pytest.mark.parametrize("seed", range(4))
def test_disc_union_area_against_shapely(seed):
    from bimclimb.kernels.decompose import disc_union_area

    rng = np.random.default_rng(seed)
    k = 9
    C = rng.normal(size=(k, 2))
    R = rng.uniform(0.1, 1.0, k)
    C[1], R[1] = C[0], R[0]  # a repeated disc
    C[2], R[2] = C[3] + 0.05, 0.2  # a disc inside another
    R[3] = 0.6
    C[4] = C[5] + [0.3, 0.0]  # two touching and one far apart
    C[8] = [40.0, 40.0]
    truth = shapely.union_all([shapely.geometry.Point(*c).buffer(r, quad_segs=2048) for c, r in zip(C, R)]).area
    assert disc_union_area(C, R) == pytest.approx(truth, rel=1e-5)
    assert disc_union_area(C[:1], R[:1]) == pytest.approx(math.pi * R[0] ** 2, rel=1e-12)


def test_disc_union_area_of_many_discs_against_shapely():
    """A cover's discs in a row (each overlapping a few neighbours: the pairs are found by
    x order) and a scattered cloud, against shapely's union."""
    from bimclimb.kernels.decompose import disc_union_area

    rng = np.random.default_rng(11)
    x = np.linspace(0.0, 4.0, 40)
    row = (np.c_[x, rng.normal(scale=0.01, size=40)], rng.uniform(0.08, 0.15, 40))
    cloud = (rng.normal(size=(30, 2)), rng.uniform(0.05, 0.8, 30))
    for C, R in (row, cloud):
        truth = shapely.union_all([shapely.geometry.Point(*c).buffer(r, quad_segs=1024) for c, r in zip(C, R)]).area
        assert disc_union_area(C, R) == pytest.approx(truth, rel=2e-5)


def _random_section(rng, aspect):
    pts = rng.normal(size=(int(rng.integers(4, 20)), 2)) * [aspect, 1.0] * 0.05
    P = pts[ConvexHull(pts).vertices]
    from bimclimb.kernels.hull import _hull_2d_ccw

    P = _hull_2d_ccw(P)
    mean = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - mean)
    if np.linalg.det(vt) < 0:
        vt[1] = -vt[1]
    return (P - mean) @ vt.T


@pytest.mark.parametrize("aspect", [1.0, 1.5, 3.0, 12.0, 60.0, 4000.0])
def test_strip_search_bounds_change_no_decision(aspect):
    """The strips' lower bounds only spare work: the fewest strips whose union fits, and the
    least union when none does, are those of trying every count with its exact union."""
    from bimclimb.kernels import decompose as D

    rng = np.random.default_rng(int(aspect * 10))
    for _ in range(4):
        Q = _random_section(rng, aspect)
        x, y = Q[:, 0], Q[:, 1]
        area = 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))
        budget = D.PROFILE_TARGET * area
        exact = []
        for k in range(1, D.MAX_STRIPS + 1):
            discs, bound = D._strips(Q, k)
            union = D.disc_union_area([c for c, _ in discs], [r for _, r in discs])
            width = float(np.ptp(Q[:, 0]))
            assert bound <= union * (1 + 1e-9)  # both bounds hold
            assert math.pi * width**2 / (4 * k) <= union * (1 + 1e-9)
            exact.append((union, k, discs))
        first = next(((u, k) for u, k, _ in exact if u <= budget), None)
        union, got = D._fewest_strips(Q, budget)
        if first is not None:
            assert union is not None and len(got) == first[1]
            assert union == pytest.approx(first[0], rel=1e-12)
        else:
            assert union is None
            least = min(exact, key=lambda e: (e[0], e[1]))
            u, discs = D._least_strips(Q, got)
            assert len(discs) == least[1] and u == pytest.approx(least[0], rel=1e-12)


def _boxes(parts, seed):
    """A closed mesh: the union of boxes ``(extents, centre)`` (manifold3d), moved rigidly."""
    from scipy.spatial.transform import Rotation

    boxes = []
    for ext, at in parts:
        b = trimesh.creation.box(extents=ext)
        b.apply_translation(at)
        boxes.append(b)
    m = trimesh.boolean.union(boxes, engine="manifold")
    R = Rotation.random(random_state=seed).as_matrix()
    t = np.array([3.0, -2.0, 1.5])
    m.apply_transform(np.r_[np.c_[R, t], [[0, 0, 0, 1]]])
    rng = np.random.default_rng(seed)
    inside = np.concatenate([rng.uniform(-0.5, 0.5, (4000, 3)) * ext + at for ext, at in parts]) @ R.T + t
    return np.asarray(m.vertices), np.asarray(m.faces), inside


_L = [([1.0, 0.1, 0.1], [0.5, 0, 0]), ([0.1, 0.1, 1.0], [1.0, 0, 0.5])]
_Z = [([0.8, 0.1, 0.1], [0.4, 0, 0]), ([0.1, 0.1, 1.2], [0.8, 0, 0.6]), ([0.8, 0.1, 0.1], [1.2, 0, 1.2])]


@pytest.mark.parametrize("k", [2, 3, 5])
def test_slab_pieces_hold_each_slab_of_the_solid(k):
    """Each slab's points hold (in their convex hull) the solid's part in that slab: points
    drawn in the boxes the solid is made of, sorted into slabs by their own height."""
    from scipy.spatial import Delaunay

    from bimclimb.kernels.decompose import slab_pieces

    V, F, inside = _boxes(_Z, 5)
    axis = np.array([0.3, -0.5, 0.8])
    axis /= np.linalg.norm(axis)
    pieces = slab_pieces(V, F, axis, k)
    assert len(pieces) == k
    t, tv = inside @ axis, V @ axis
    edges = np.linspace(tv.min(), tv.max(), k + 1)
    for i, P in enumerate(pieces):
        own = inside[(t >= edges[i]) & (t <= edges[i + 1])]
        assert (Delaunay(P).find_simplex(own, tol=1e-9) >= 0).all(), i
        assert (P @ axis >= edges[i] - 1e-9).all() and (P @ axis <= edges[i + 1] + 1e-9).all()


@pytest.mark.parametrize("shape, at_most", [(_L, 3), (_Z, 5)])
def test_bent_members_decompose_in_a_few_slabs_within_the_bound(shape, at_most):
    """An L and a Z bar (a bent pipe, a bracket): one cylinder is over twice their hull;
    covering their hull cannot help (it was 30 and 17 cylinders at 1.59 and 1.71x);
    slabs across them give a few cylinders within 1.5x the hull, holding the solid."""
    from bimclimb.kernels.cylinder import enveloping_cylinder
    from bimclimb.kernels.decompose import decompose

    V, F, inside = _boxes(shape, 2)
    hv = ConvexHull(V).volume
    assert enveloping_cylinder(V).volume > 2 * hv
    cyls = decompose(V, F, hv)
    assert len(cyls) <= at_most
    assert sum(c.volume for c in cyls) <= 1.5 * hv
    assert contains_any(cyls, np.concatenate([inside, V]), 1e-9).all()


def test_hull_covers_hold_every_point_of_near_coplanar_clouds():
    """Boxes with near-duplicate corners and points jittered off their faces (as slab parts
    of real meshes are): qhull triangulates them into slivers, whose own cross products tilt
    their planes; the hexagonal pieces' tops came out low (4 of these 40 lost a point, by
    up to 20 um).  Every point is inside the cover."""
    from scipy.spatial.transform import Rotation

    from bimclimb.kernels.decompose import cover_convex

    rng = np.random.default_rng(0)
    for trial in range(40):
        size = rng.uniform(0.02, 0.2, 3)
        corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)]) * size
        face = rng.uniform(0, 1, (30, 3))
        axis = rng.integers(3, size=30)
        face[np.arange(30), axis] = rng.integers(2, size=30)
        P = np.vstack([corners, corners + rng.normal(scale=1e-9, size=corners.shape),
                       face * size + rng.normal(scale=1e-7, size=(30, 3))])
        P = P @ Rotation.random(random_state=trial).as_matrix().T
        assert contains_any(cover_convex(P), P, 1e-9).all(), trial


def test_a_flat_outline_prism_gets_the_member_cylinder_and_a_plate_its_disc():
    """A 3.2 m member drawn as its side outline pushed 3 cm through: the smallest cylinder
    runs along the member (its disc along the extrusion is 1.6 m wide); a square plate keeps
    its disc, the smaller."""
    from bimclimb.kernels.cylinder import Cylinder, contains, prism_or_smaller

    outline = np.array([[0, 0], [3.2, 0], [3.2, 0.025], [3.195, 0.03], [0.005, 0.03], [0, 0.025]])
    for depth, expect_member in ((0.03, True), (None, False)):
        P = outline if depth else np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
        d = depth or 0.02
        pts = np.concatenate([np.c_[P, np.zeros(len(P))], np.c_[P, np.full(len(P), d)]])
        from bimclimb.kernels.cylinder import min_enclosing_circle

        c, r = min_enclosing_circle(P)
        disc = Cylinder(np.array([*c, 0.0]), np.array([*c, d]), r, True)
        got = prism_or_smaller(pts, disc)
        assert contains(got, pts, 1e-9).all()
        if expect_member:
            assert not got.exact and got.length == pytest.approx(3.2, abs=0.01)
            assert got.radius < 0.03  # the 3 x 3 cm section's half diagonal is 0.021
        else:
            assert got is disc


def test_equal_meshes_share_one_key():
    from bimclimb.compiler.geometry import mesh_key

    V = np.random.default_rng(1).normal(size=(12, 3))
    F = np.array([[0, 1, 2], [2, 3, 4]])
    assert mesh_key(V, F) == mesh_key(V.copy(), F.astype(np.int32))
    assert mesh_key(V, F) != mesh_key(V + 1e-12, F)


def _bad_planes(V, F):
    """How far any hull vertex lies outside any hull triangle's own plane, and the least
    triangle area relative to its longest edge squared."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(b - a, c - a)
    nn = np.linalg.norm(n, axis=1)
    longest = np.max([np.einsum("ij,ij->i", x, x) for x in (b - a, c - b, a - c)], axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = n / nn[:, None]
        out = np.nan_to_num((V @ u.T - np.einsum("ij,ij->i", u, a)).max(), nan=np.inf)
    return out, float((nn / longest).min())


def test_hulls_have_no_triangle_without_area():
    """A corner on a straight side (a Tekla purlin's profile; a vault's facet as qhull keeps
    it) is dropped: no triangle is fanned over it, whose normal would be rounding (that
    purlin's hull had a plane cutting 17 m through the member)."""
    from bimclimb.kernels.hull import _hull_2d_ccw, convex_hull, prism_hull

    # a profile 0.2 m wide with a corner 1e-13 m off its straight bottom side
    P = np.array([[0.0, 0.0], [0.164, -1e-13], [0.2, 0.0], [0.2, 0.07], [0.0, 0.07]])
    assert len(_hull_2d_ccw(P)) == 4
    h = prism_hull(P, 17.38)
    out, least = _bad_planes(h.vertices, h.faces)
    assert out < 1e-9 and least > 1e-3
    assert h.volume == pytest.approx(0.2 * 0.07 * 17.38, rel=1e-9)
    # boxes with a point 1e-14 off an edge, moved and scaled: qhull merges its facets with
    # that point as a corner on a straight side (14 of these 50)
    from scipy.spatial.transform import Rotation

    from bimclimb.kernels.hull import inside

    rng = np.random.default_rng(0)
    box = np.array([[x, y, z] for x in (0, 1.0) for y in (0, 0.5) for z in (0, 0.2)])
    for t in range(50):
        pts = np.vstack([box, [[rng.uniform(0.1, 0.9), -1e-14 * rng.uniform(), -1e-14 * rng.uniform()]]])
        pts = pts @ Rotation.random(random_state=t).as_matrix().T * rng.uniform(1, 30)
        h = convex_hull(pts).canonical()  # as the map writes it: facets fanned
        out, least = _bad_planes(h.vertices, h.faces)
        assert out < 1e-9 and least > 1e-6, t
        assert (inside(h, pts) <= 1e-9).all()


def test_segments_inside_a_hull_with_a_triangle_without_area_touch_it():
    """A map written by another tool may fan a facet over a straight corner: that
    triangle's plane is left out, so a segment wholly inside still touches (distance 0)."""
    from bimclimb.robot.collision import segments_hull

    h = convex_hull(np.array([[x, y, z] for x in (0, 2.0) for y in (0, 1.0) for z in (0, 1.0)]))
    V = np.vstack([h.vertices, [[1.0, 0.0, 0.0]]])  # a point on the edge (0,0,0)-(2,0,0)
    i0 = int(np.flatnonzero((np.abs(V[:8] - [0, 0, 0]).sum(axis=1) == 0))[0])
    i2 = int(np.flatnonzero((np.abs(V[:8] - [2, 0, 0]).sum(axis=1) == 0))[0])
    F = np.vstack([h.faces, [[i0, 8, i2]], [[i2, 8, i0]]])  # degenerate, either winding
    d = segments_hull(np.array([[0.5, 0.5, 0.5]]), np.array([[1.5, 0.5, 0.5]]), V, F)
    assert d[0] == 0.0
    d = segments_hull(np.array([[0.5, 2.0, 0.5]]), np.array([[1.5, 2.0, 0.5]]), V, F)
    assert d[0] == pytest.approx(1.0, abs=1e-12)


def test_a_member_of_pieces_apart_gets_a_cylinder_a_piece():
    """A member written as studs spread over a wall (one body of many mapped items, as in
    buildingSMART's elemented-wall example): one cylinder was a 2.5 m disc across the wall
    holding 15x the studs, under twice their joint hull, so nothing was decomposed.  Pieces
    that fill less than half their joint hull are measured against their own hulls."""
    import trimesh

    from bimclimb.compiler.frames import _analyse
    from bimclimb.compiler.geometry import Mesh

    rng = np.random.default_rng(5)
    boxes = [([0.6 * i, 0.0, 0.0], [0.6 * i + 0.05, 0.1, 2.4 + 0.1 * (i % 2)]) for i in range(7)]
    parts = [trimesh.creation.box(bounds=[lo, hi]) for lo, hi in boxes]
    mesh = trimesh.util.concatenate(parts)
    v, fc = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    solid = sum(float(np.prod(np.subtract(hi, lo))) for lo, hi in boxes)
    assert convex_hull(v).volume > 10 * solid  # the joint hull is mostly air
    local = _analyse(Mesh("test-studs", v, fc, np.eye(4), np.eye(4)), {})
    cyls = local.local_parts()
    assert cyls is not None and len(cyls) >= len(boxes)
    assert local.cylinder.volume > 10 * solid
    pts = np.concatenate([v] + [_box_points(lo, hi, 5000, rng) for lo, hi in boxes])
    assert contains_any(cyls, pts, 1e-9).all()
    # a box's section in discs of one row holds at best pi/2 of it (1.571x): the studs
    # get that, against 19x in the one cylinder
    assert union_volume(cyls) <= 1.6 * solid
    assert union_volume(cyls) <= 0.1 * local.cylinder.volume
