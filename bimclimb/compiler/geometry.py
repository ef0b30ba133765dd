"""Stage 3, geometry: the shapes of the selected elements only, in world coordinates.

The paths give the same shapes (obstacles from boolean bodies: shapes enclosing them):

- :mod:`.extrusions`: right extrusions of simple profiles read from their IFC parameters
  (:class:`~.extrusions.Prism`, exact, no meshing);
- obstacles (frames, envelopes) extruded from any other profile, or whose body is a
  boolean DIFFERENCE (then conservatively: its first operand), see :mod:`.solids`;
- everything else through one ``ifcopenshell.geom.iterator`` over exactly those elements
  (one thread; ``--jobs`` runs processes over chunks of them), the fastest kernel
  (``hybrid-cgal-simple-opencascade``: same vertices as OpenCASCADE to 1e-13 m on
  extrusions, about 9x faster here).  Shapes are meshed in local
  coordinates (``use-world-coords`` False) so parts sharing a representation (Revit maps
  every panel of a type onto one) are meshed once; each keeps its placement matrix, and the
  later stages cache their per-shape analysis on ``key``.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import ifcopenshell
import ifcopenshell.geom
import numpy as np

from .classify import ElementInfo, Issue
from .extrusions import PlacementResolver, Prism, read_prisms

KERNEL = "hybrid-cgal-simple-opencascade"
#: the kernel an element is tried again with after ``KERNEL`` stalled or crashed on it
FALLBACK_KERNEL = "opencascade"
#: seconds the kernel may spend on one element (``bimclimb compile --kernel-timeout``)
KERNEL_TIMEOUT = 60.0


@dataclass(frozen=True)
class Mesh:
    """``local: (n, 3)`` vertices (m) in the frame ``matrix: (4, 4)`` (T_world_local),
    ``faces: (m, 3)`` int; ``placement`` is the element's object placement (T_world_element);
    ``key`` identifies the local geometry (equal keys, equal local meshes)."""

    key: str
    local: np.ndarray
    faces: np.ndarray
    matrix: np.ndarray
    placement: np.ndarray

    @property
    def vertices(self) -> np.ndarray:
        """World vertices ``(n, 3)``."""
        return self.local @ self.matrix[:3, :3].T + self.matrix[:3, 3]

    @property
    def centroid(self) -> np.ndarray:
        """Mean of the vertices, world ``(3,)``."""
        return self.matrix[:3, :3] @ self.local.mean(axis=0) + self.matrix[:3, 3]


Shape = Mesh | Prism


def mesh_key(vertices: np.ndarray, faces: np.ndarray) -> str:
    """A key of a local mesh's content: equal for equal meshes, whatever representation
    they came from (Tekla writes each member's body anew: 127 meshed obstacles of its mini
    project are 46 distinct meshes)."""
    h = hashlib.blake2b(digest_size=16)
    h.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    return "mesh#" + h.hexdigest()


def settings() -> ifcopenshell.geom.settings:
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", False)
    s.set("weld-vertices", True)
    s.set("no-normals", True)
    return s


def element_shapes(
    model_file: ifcopenshell.file,
    elements: Sequence[ElementInfo],
    unit_scale: float,
    progress: Callable[[int], None] | None = None,
    fast_path: bool = True,
    enclosing: frozenset[str] | set[str] = frozenset(),
    jobs: int = 1,
    timeout: float | None = KERNEL_TIMEOUT,
) -> tuple[dict[str, Shape], list[Issue]]:
    """Shapes of ``elements`` keyed by GlobalId, and an issue for each one that has none.

    Elements whose GlobalId is in ``enclosing`` (obstacles: only their convex hull counts)
    are also read as prisms when any profile is extruded, and when their body is a boolean
    DIFFERENCE get their first operand's shape, with an ``envelope-conservative`` issue
    (:mod:`.solids`): no boolean is evaluated.  ``jobs``: worker processes for the
    kernel (:mod:`.parallel`; the same shapes as one job); ``timeout``: seconds the kernel
    may spend on one element (:mod:`.watch`)."""
    # the fast path stays in-process whatever ``jobs`` says: sending 12,000 prisms back
    # from two workers cost more than reading them (4.2-4.8 s against 2.1-2.6 s measured)
    shapes: dict[str, Shape] = dict(read_prisms(model_file, elements, unit_scale)) if fast_path else {}
    issues: list[Issue] = []
    if enclosing:
        from .solids import obstacle_shapes

        cut = [e for e in elements if e.guid in enclosing and e.guid not in shapes]
        if cut:
            found, issues = obstacle_shapes(model_file, _typed(model_file, cut), unit_scale, fast_path, timeout=timeout)
            shapes.update(found)
    if progress is not None and shapes:
        progress(len(shapes))
    rest = [e for e in elements if e.guid not in shapes]
    offset = len(shapes)
    meshes, mesh_issues = mesh_elements(
        model_file, rest, unit_scale, None if progress is None else (lambda n: progress(offset + n)), jobs, timeout
    )
    issues += mesh_issues
    shapes.update(meshes)
    issues += refuse_out_of_range(shapes, elements)
    return shapes, issues


def _typed(model_file: ifcopenshell.file, elements: Sequence[ElementInfo]) -> list[ElementInfo]:
    """The elements the geometry kernel may see (see :class:`_TypeGuard`); the others are
    left to :func:`mesh_elements`, which reports them."""
    guard = _TypeGuard()
    return [e for e in elements if guard(model_file.by_id(e.step_id)) is None]


def refuse_out_of_range(shapes: dict[str, Shape], elements: Sequence[ElementInfo]) -> list[Issue]:
    """Drop from ``shapes`` every shape with a non-finite number or a world coordinate
    beyond ``MAX_COORDINATE`` (a NaN or 1e308 in the IFC file), with an issue naming the
    element: no later stage sees them, so every number of the map is finite.  Shared local
    geometry is checked once; the matrices of all shapes in one numpy pass."""
    from ..climbmap import MAX_COORDINATE

    if not shapes:
        return []
    guids = list(shapes)
    local_max: dict[str, float] = {}
    array_max: dict[int, float] = {}  # by the local array: prisms of one profile share it
    extents = []
    for g in guids:
        s = shapes[g]
        ext = local_max.get(s.key)
        if ext is None:
            local = s.local if isinstance(s, Mesh) else s.profile
            ext = array_max.get(id(local))
            if ext is None:
                ext = array_max[id(local)] = float(np.abs(local).max(initial=0.0))
            if not isinstance(s, Mesh):
                ext = max(ext, abs(float(s.depth)), abs(float(s.radius or 0.0)))
            local_max[s.key] = ext
        extents.append(ext)
    with np.errstate(all="ignore"):
        M = np.array([shapes[g].matrix for g in guids], dtype=float).reshape(-1, 4, 4)
        P = np.array([shapes[g].placement for g in guids], dtype=float).reshape(-1, 4, 4)
        bound = 3.0 * np.abs(M[:, :3, :3]).max(axis=(1, 2)) * np.array(extents) + np.abs(M[:, :3, 3]).max(axis=1)
        ok = (bound <= MAX_COORDINATE) & np.isfinite(M).all(axis=(1, 2)) & np.isfinite(P).all(axis=(1, 2)) \
            & (np.abs(P[:, :3, 3]).max(axis=1) <= MAX_COORDINATE)
    if ok.all():
        return []
    info = {e.guid: e for e in elements}
    issues = []
    for g, good in zip(guids, ok.tolist()):
        if not good:
            del shapes[g]
            e = info.get(g)
            issues.append(Issue(g, e.ifc_class if e else "", "geometry failed: a coordinate is not finite or beyond "
                                f"{MAX_COORDINATE:g} m (NaN or a huge number in the file)", "geometry-failed"))
    return issues


def mesh_elements(
    model_file: ifcopenshell.file,
    elements: Sequence[ElementInfo],
    unit_scale: float = 1.0,
    progress: Callable[[int], None] | None = None,
    jobs: int = 1,
    timeout: float | None = KERNEL_TIMEOUT,
) -> tuple[dict[str, Mesh], list[Issue]]:
    """Kernel meshes of ``elements`` keyed by GlobalId (in the kernel's order), and an issue
    for each that has none; ``jobs`` worker processes (:mod:`.parallel`); ``timeout``: the
    seconds the kernel may spend on one element (:mod:`.watch`; None: unwatched)."""
    meshes: dict[str, Mesh] = {}
    issues: list[Issue] = []
    if not elements:
        return meshes, issues
    typed = _TypeGuard()
    kept = []
    for e in elements:
        why = typed(model_file.by_id(e.step_id))
        if why is None:
            kept.append(e)
        else:
            issues.append(Issue(e.guid, e.ifc_class, f"geometry failed: invalid IFC ({why})", "geometry-failed"))
    if len(kept) < len(elements):
        found, more = mesh_elements(model_file, kept, unit_scale, progress, jobs, timeout)
        return found, issues + more
    products = [model_file.by_id(e.step_id) for e in elements]
    by_guid = {p.GlobalId: p for p in products}
    placements = PlacementResolver(unit_scale)
    cache: dict[str, tuple[np.ndarray, np.ndarray, str]] = {}  # geometry key: (vertices, faces, mesh_key)
    if jobs > 1:
        from .parallel import mesh_elements as mesh_parallel

        return mesh_parallel(model_file, elements, unit_scale, progress, jobs, timeout)
    # one kernel thread: ifcopenshell 0.9's multi-threaded iterator spends twice the CPU
    # on the Tekla mini project (2 threads: 14 s of CPU, 15-20 s wall, against 6.5 s for
    # one), so --jobs runs processes over chunks of elements instead; the kernel runs in a
    # child the compiler watches (:mod:`.watch`: no element stalls the compile)
    from .watch import watched

    def work(chunk, fallback: bool):
        return _kernel_shapes(model_file, chunk, FALLBACK_KERNEL if fallback else KERNEL)

    log_of = ifcopenshell.get_log if hasattr(ifcopenshell, "get_log") else None
    records, log, given_up = watched(work, products, lambda p: p.GlobalId, timeout, log_of)
    for done, (guid, (key, v, fc, m)) in enumerate(records, 1):
        if v is not None and key not in cache:
            cache[key] = (v, fc, mesh_key(v, fc))
        v, fc, content = cache[key]
        if v.shape[0] and fc.shape[0] and _has_area(v, fc):
            try:
                placement = placements(by_guid[guid].ObjectPlacement)
            except Exception:
                placement = m
            meshes[guid] = Mesh(content, v, fc, m, placement)
        if progress is not None:
            progress(done)
    for e in elements:
        if e.guid not in meshes:
            reason = _log_reason(log, e, _body_ids(model_file.by_id(e.step_id))) \
                or "the geometry kernel produced no solid (empty or degenerate shape)"
            if e.guid in given_up:  # the first kernel stalled or crashed on it
                first, then = given_up[e.guid]
                reason = f"{first}; {FALLBACK_KERNEL} then: {then or reason}"
            issues.append(Issue(e.guid, e.ifc_class, f"geometry failed: {reason}", "geometry-failed"))
    return meshes, issues


class _TypeGuard:
    """Why the geometry kernel must not see a product, or None: an attribute of its placement
    chain or of its representations that references an entity of the wrong type (a damaged
    file; the kernel crashes the process on some of them).  Checked placements are cached."""

    def __init__(self):
        self.good_placements: set[int] = set()

    def __call__(self, product) -> str | None:
        chain = []
        p = product.ObjectPlacement
        while p is not None and p.id() not in self.good_placements:
            if not p.is_a("IfcObjectPlacement"):
                return f"placement #{p.id()} is an {p.is_a()}, not an IfcObjectPlacement"
            chain.append(p.id())
            if len(chain) > 1000:
                return f"placement #{p.id()} is in a cycle"
            if not p.is_a("IfcLocalPlacement"):
                break
            rel = p.RelativePlacement
            if rel is None or not rel.is_a("IfcPlacement"):
                return f"placement #{p.id()}: its RelativePlacement is not an IfcPlacement"
            p = p.PlacementRelTo
        self.good_placements.update(chain)
        shape = product.Representation
        if shape is None:
            return None
        if not shape.is_a("IfcProductRepresentation"):
            return f"representation #{shape.id()} is an {shape.is_a()}, not an IfcProductRepresentation"
        for rep in shape.Representations or ():
            if not rep.is_a("IfcRepresentation"):
                return f"representation #{rep.id()} is an {rep.is_a()}, not an IfcRepresentation"
            for item in rep.Items or ():
                if not item.is_a("IfcRepresentationItem"):
                    return f"representation item #{item.id()} is an {item.is_a()}, not an IfcRepresentationItem"
        return None


def _kernel_shapes(model_file: ifcopenshell.file, products: Sequence, library: str):
    """``(GlobalId, (geometry key, vertices, faces, T_world_solid))`` of each shape the kernel
    ``library`` makes of ``products``, in its order; vertices and faces None for a key it gave
    before (a shared representation)."""
    it = ifcopenshell.geom.iterator(settings(), model_file, 1, include=list(products), geometry_library=library)
    seen: set[str] = set()
    if not it.initialize():
        return
    while True:
        shape = it.get()
        geom = shape.geometry
        key = str(geom.id)
        m = np.array(shape.transformation.matrix, dtype=np.float64).reshape(4, 4).T
        if key in seen:
            yield shape.guid, (key, None, None, m)
        else:
            seen.add(key)
            v = np.frombuffer(geom.verts_buffer, dtype=np.float64).reshape(-1, 3).copy()
            fc = np.frombuffer(geom.faces_buffer, dtype=np.int32).reshape(-1, 3).astype(np.int64)
            yield shape.guid, (key, v, fc, m)
        if not it.next():
            break


def _has_area(v: np.ndarray, fc: np.ndarray) -> bool:
    """False for a mesh whose triangles are all degenerate (a kernel's answer to a profile
    it cannot sweep)."""
    tri = v[fc]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return bool((np.einsum("ij,ij->i", cross, cross) > 1e-24).any())


#: the kernel's log levels, the most severe first (notices are progress, never a reason)
_LEVELS = ("error", "warning")
_ENTRY = re.compile(r"\[(\w+)\]\s*\[(\w+)\]\s*\[[^\]]*\]\s*(?:\{[^}]*\}\s*)?(.*)")


def _log_reason(log: str, e: ElementInfo, ids: set[int] | frozenset[int] = frozenset()) -> str | None:
    """Why the kernel made nothing of ``e``, from its ``log``: the first entry of the most
    severe level that names the element (its GlobalId or ``#step id``) or one of ``ids`` (its
    representations' entities: the kernel names the item it failed on, such as an
    ``IfcRightCircularCone``, on the line after "Failed to convert:"), as "message (CODE)"."""
    entries: list[list[str]] = []
    for line in log.splitlines():
        if line.startswith("[") or not entries:
            entries.append([line])
        else:
            entries[-1].append(line)  # a continuation: the entity the entry is about
    own = re.compile(rf"#{e.step_id}\b")
    named = re.compile(r"#(\d+)\s*=")
    for level in _LEVELS:
        for lines in entries:
            text = " ".join(x.strip() for x in lines)
            m = _ENTRY.match(text)
            if m is None or m.group(1) != level:
                continue
            if e.guid in text or own.search(text) or any(int(i) in ids for i in named.findall(text)):
                return f"{m.group(3).strip()} ({m.group(2)})"[:200]
    return None


def _body_ids(product) -> set[int]:
    """Step ids of the entities under ``product``'s representations (what the kernel names
    when it fails on one of them); empty when they cannot be walked."""
    try:
        shape = product.Representation
        if shape is None:
            return set()
        return {x.id() for x in product.file.traverse(shape, max_levels=12)}
    except Exception:  # noqa: BLE001 - a damaged body: the GlobalId alone names it
        return set()


def placement_origins(model_file: ifcopenshell.file, step_ids: Sequence[int], unit_scale: float) -> np.ndarray:
    """World origins ``(k, 3)`` (m) of the object placements of ``step_ids``."""
    placements = PlacementResolver(unit_scale)
    out = []
    for sid in step_ids:
        try:
            out.append(placements(model_file.by_id(sid).ObjectPlacement)[:3, 3])
        except Exception:
            continue
    return np.array(out).reshape(-1, 3)
