"""The whole compiler: ``compile_model(path) -> CompileResult`` (map + report), no disk
writes (see :mod:`bimclimb.io` for those)."""

from __future__ import annotations

import contextlib
import gc
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..climbmap import ClimbingMap
from ..errors import ModelError
from ..report import CompileReport, Warning_, plural
from ..rules import Rules
from .assemble import assemble
from .classify import Issue, classify
from .parallel import extract_frames
from .geometry import KERNEL_TIMEOUT, element_shapes, placement_origins
from .load import load_model
from .markers import extract_markers
from .walls import LargeFaceFinder, choose_walls, extract_panel_faces


@dataclass
class _Clock:
    stages: dict[str, float] = field(default_factory=dict)
    last: float = field(default_factory=time.perf_counter)

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.stages[name] = self.stages.get(name, 0.0) + now - self.last
        self.last = now


@dataclass(frozen=True)
class CompileResult:
    map: ClimbingMap
    report: CompileReport


def compile_model(
    path: str | Path,
    rules: Rules | None = None,
    allow_empty: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
    start_time: float | None = None,
    fast_path: bool = True,
    output: str | Path | None = None,
    jobs: int | None = 1,
    kernel_timeout: float | None = KERNEL_TIMEOUT,
) -> CompileResult:
    """Compile the IFC file at ``path`` into a climbing map; with ``output``, also write the
    map there (atomically, as ``bimclimb compile -o`` does).

    Raises :class:`~bimclimb.errors.BimclimbError` subclasses on bad input; elements whose
    geometry fails are skipped and listed in ``report.warnings``.  ``fast_path=False``
    meshes every element with the geometry kernel (slower; the same map).
    
    ``progress(stage, done, total)`` is called as the long stages (geometry, frames) go,
    element by element (:class:`bimclimb.progress.StageProgress` draws it on a terminal).

    ``jobs``: worker processes (and kernel threads) for the per-element stages; None or 0:
    every available core.  Any number gives the same map, byte for byte
    (:mod:`.parallel`); models of a few hundred elements stay in-process.

    ``kernel_timeout``: the seconds the geometry kernel may spend on one element before it
    is skipped with a warning (it runs in a watched child, :mod:`.watch`); None: unwatched.
    """
    from .parallel import resolve_jobs

    with _gc_paused():
        result = _compile(path, rules or Rules(), allow_empty, progress, start_time, fast_path,
                          resolve_jobs(jobs), kernel_timeout)
    if output is not None:
        from ..io import write_map

        write_map(output, result.map)
    return result


@contextlib.contextmanager
def _gc_paused():
    """Pause Python's cyclic garbage collector while compiling: the stages allocate
    hundreds of thousands of small acyclic objects, and the collector's repeated scans of
    them grow faster than the model (time per element would not stay flat)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            # the objects made meanwhile go to the oldest generation without a scan: enabling
            # alone would scan them all at the next allocation (0.1 s per 1,000,000)
            gc.freeze()
            gc.unfreeze()
            gc.enable()


def _compile(path, rules: Rules, allow_empty: bool, progress, start_time, fast_path: bool,
             jobs: int = 1, kernel_timeout: float | None = KERNEL_TIMEOUT) -> CompileResult:
    t0 = start_time if start_time is not None else time.perf_counter()
    clock = _Clock(last=t0)
    model = load_model(path)
    clock.lap("load")
    cls = classify(model, rules)
    clock.lap("classify")
    issues: list[Issue] = [Issue(model.project_guid, "IfcProject", w, code) for code, w in model.warnings]
    issues += cls.issues
    if not cls.panels and not cls.body_walls and not allow_empty:
        raise ModelError(
            f"{Path(path)}: no climbable panel (no IfcPlate in an IfcCurtainWall, no CURTAIN_PANEL plate; "
            "--rules or --panels-under/--walls select others); pass --allow-empty to write a map without walls"
        )
    total = len(cls.selected)
    ex = extract(model, cls, rules, fast_path, progress, clock, jobs, kernel_timeout)
    issues += ex.issues
    walls, markers = ex.walls, ex.markers
    if not walls and not allow_empty:
        why = "no climbable panel"
        skipped = [i for i in issues if i.code in ("not-thin-solid", "geometry-failed")]
        if skipped:
            why += f" ({plural(len(skipped), 'panel')} skipped, e.g. {skipped[0].guid}: {skipped[0].message})"
        raise ModelError(f"{Path(path)}: {why}; pass --allow-empty to write a map without walls")
    walls, markers, cylinders, finite_issues = drop_non_finite(walls, markers, ex.frames + ex.envelopes)
    issues += finite_issues
    climbing_map = assemble(model.source, walls, markers, cylinders)
    clock.lap("assemble")
    counts = {
        "walls": len(climbing_map.walls),
        "panels": len({w.guid for w in climbing_map.walls}),
        "markers": len(climbing_map.markers),
        "frames": sum(1 for f in climbing_map.frames if f.kind == "frame"),
        "envelopes": sum(1 for f in climbing_map.frames if f.kind == "envelope"),
        "selected": total,
        "skipped": len({i.guid for i in issues if i.code in ("geometry-failed", "not-thin-solid", "no-geometry", "cylinder-failed")}),
        "ignored": sum(cls.ignored.values()),
    }
    report = CompileReport(
        file=str(path),
        counts=counts,
        ignored_by_class=cls.ignored,
        warnings=[Warning_(guid=_text(i.guid), ifc_class=_text(i.ifc_class), code=i.code, message=i.message)
                  for i in issues],
        stages={k: round(v, 6) for k, v in clock.stages.items()},
        total_seconds=0.0,
    )
    return CompileResult(climbing_map, report)


@dataclass(frozen=True)
class Extraction:
    """The stages' outputs between classification and assembly (for tools that build on
    the compiler, such as marker placement)."""

    shapes: dict
    panel_faces: list
    markers: list
    frames: list
    envelopes: list
    walls: list
    issues: list


def extract(
    model, cls, rules: Rules, fast_path: bool = True, progress: Callable[[str, int, int], None] | None = None,
    clock: _Clock | None = None, jobs: int = 1, kernel_timeout: float | None = KERNEL_TIMEOUT,
) -> Extraction:
    """Geometry, walls, markers, frames and the climbable faces of a classified model."""
    clock = clock or _Clock()
    issues: list[Issue] = []
    def stage(name: str, total: int) -> Callable[[int], None] | None:
        if progress is None:
            return None
        progress(name, 0, total)
        return lambda done: progress(name, done, total)

    faces = {e.guid for e in cls.panels + cls.body_walls} | {m.info.guid for m in cls.markers}
    obstacles = {e.guid for e in cls.frames + cls.envelopes} - faces  # any enclosing shape will do
    shapes, geo_issues = element_shapes(model.file, cls.selected, model.unit_scale,
                                        stage("geometry", len(cls.selected)), fast_path=fast_path,
                                        enclosing=obstacles, jobs=jobs, timeout=kernel_timeout)
    issues += geo_issues
    clock.lap("geometry")
    panel_faces, wall_issues = extract_panel_faces(cls.panels + cls.body_walls, shapes, LargeFaceFinder())
    issues += wall_issues
    clock.lap("walls")
    markers, marker_issues = extract_markers(cls.markers, shapes, panel_faces, LargeFaceFinder(convex=False))
    issues += marker_issues
    clock.lap("markers")
    tick = stage("frames", len(cls.frames) + len(cls.envelopes))
    frames, frame_issues = extract_frames(cls.frames, "frame", shapes, tick, jobs)
    envelopes, env_issues = extract_frames(cls.envelopes, "envelope", shapes,
                                           None if tick is None else (lambda n: tick(len(cls.frames) + n)), jobs)
    issues += frame_issues + env_issues
    clock.lap("frames")
    if rules.building_centre is not None:
        centre = np.array(rules.building_centre, dtype=float)
        outside = centre_outside(centre, shapes, placement_origins(model.file, cls.context, model.unit_scale))
        if outside:
            issues.append(Issue(None, None, outside, "building-centre-outside"))
    else:
        centre = building_centre(shapes, placement_origins(model.file, cls.context, model.unit_scale))
    faces_with_markers: dict[int, set[int]] = {}
    for m in markers:
        faces_with_markers.setdefault(m.panel_index, set()).add(m.face_index)
    walls, choose_issues = choose_walls(panel_faces, faces_with_markers, centre, rules.building_centre is not None)
    issues += choose_issues
    clock.lap("walls")
    return Extraction(shapes, panel_faces, markers, frames, envelopes, walls, issues)


def centre_outside(centre: np.ndarray, shapes, context: np.ndarray) -> str | None:
    """Why a rules file's ``building_centre`` looks wrong, or None: it should lie near the model,
    within the box of every selected element's centroid and the other building elements'
    placements grown by half its largest side on every side (a flat façade's box is thin, so
    the centre may lie well in front of or behind it, but not kilometres away; a typical
    mistake is a centre given in millimetres)."""
    pts = _reference_points(shapes, context)
    if not len(pts):
        return None
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    grow = 0.5 * float((hi - lo).max()) + 1.0
    if np.all(centre >= lo - grow) and np.all(centre <= hi + grow):
        return None
    fmt = lambda v: "[" + ", ".join(f"{x:.3g}" for x in v) + "]"  # noqa: E731
    return (f"rules building_centre {fmt(centre)} m lies outside the model (elements span {fmt(lo)} to {fmt(hi)} m); "
            "unmarked panels face away from it, so check its units (metres, project coordinates)")


def _text(value) -> str | None:
    """A GlobalId or class name as text (a damaged file may hold another type there)."""
    return value if value is None or isinstance(value, str) else str(value)


def drop_non_finite(walls: list, markers: list, frames: list) -> tuple[list, list, list, list[Issue]]:
    """The stage outputs without any wall, marker or cylinder holding a non-finite number
    (degenerate geometry the earlier stages let through), each dropped with an issue naming
    its element: every number the compiler writes is finite."""
    issues: list[Issue] = []

    def finite(*values) -> bool:
        return all(np.isfinite(np.asarray(v, dtype=float)).all() for v in values)

    def keep(entries, get, role: str) -> list:
        out = []
        for e in entries:
            info, values = get(e)
            if finite(*values):
                out.append(e)
            else:
                issues.append(Issue(info.guid, info.ifc_class, f"{role} dropped: its geometry gives a non-finite number",
                                    "geometry-failed"))
        return out

    def all_finite(*arrays) -> bool:  # one numpy pass per field over every entry, first
        return all(np.isfinite(np.asarray(a, dtype=float)).all() for a in arrays)

    if walls and all_finite(np.concatenate([w.polygon for w in walls]), [w.normal for w in walls],
                            [w.area for w in walls], [w.thickness for w in walls]) \
            and (not markers or all_finite(np.concatenate([m.corners for m in markers]),
                                           [m.T_world_marker for m in markers], [m.size for m in markers],
                                           [m.residual for m in markers])):
        good = True
    else:
        good = not walls and not markers
    n_walls = len(walls)
    if not good:
        walls = keep(walls, lambda w: (w.info, (w.polygon, w.normal, w.area, w.thickness)), "wall")
    if len(walls) < n_walls:  # a marker whose wall went goes too
        faces = {(w.panel_index, w.face_index) for w in walls}
        for m in markers:
            if (m.panel_index, m.face_index) not in faces:
                issues.append(Issue(m.spec.info.guid, m.spec.info.ifc_class, "marker dropped: its wall was dropped",
                                    "geometry-failed"))
        markers = [m for m in markers if (m.panel_index, m.face_index) in faces]
    if not good:
        markers = keep(markers, lambda m: (m.spec.info, (m.corners, m.T_world_marker, m.size, m.residual)), "marker")
    if frames:
        cyl = [f.cylinder for f in frames]
        ends = np.array([c.p0 for c in cyl] + [c.p1 for c in cyl], dtype=float)
        radii = np.array([c.radius for c in cyl], dtype=float)
        if not (np.isfinite(ends).all() and np.isfinite(radii).all()):
            frames = keep(frames, lambda f: (f.info, (f.cylinder.p0, f.cylinder.p1, f.cylinder.radius)), "cylinder")
    return walls, markers, frames, issues


def building_centre(shapes, context: np.ndarray) -> np.ndarray:
    """Mean of the vertex centroids of every selected element and of the placement origins
    of a sample of the other building elements (walls, slabs, spaces): the side of a panel
    facing away from it is its exterior."""
    pts = _reference_points(shapes, context)
    return pts.mean(axis=0) if len(pts) else np.zeros(3)


def _reference_points(shapes, context: np.ndarray) -> np.ndarray:
    """``(n, 3)``: every selected element's vertex centroid and the placement origins of the
    other building elements (what the building's centre is taken from)."""
    from .extrusions import Prism

    found = list(shapes.values())
    points = np.empty((len(found), 3))
    prisms = [i for i, s in enumerate(found) if isinstance(s, Prism) and s.centre is not None]
    if prisms:  # Prism.centroid for all of them at once (elementwise: the same numbers)
        M = np.array([found[i].matrix for i in prisms], dtype=float)
        C = np.array([found[i].centre for i in prisms], dtype=float)
        Z = 0.5 * np.array([found[i].depth for i in prisms], dtype=float)
        points[prisms] = M[:, :3, 0] * C[:, :1] + M[:, :3, 1] * C[:, 1:] + M[:, :3, 2] * Z[:, None] + M[:, :3, 3]
    done = set(prisms)
    for i, shape in enumerate(found):
        if i not in done:
            points[i] = shape.centroid
    return np.concatenate([points, np.asarray(context, dtype=float).reshape(-1, 3)])
