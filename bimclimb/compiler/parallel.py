"""``--jobs N``: the per-element stages over a fork-based process pool, merged in input order.

The compiler's costly stages are per element and independent: the kernel's meshes, the
obstacles' cylinders, hulls and decompositions.  (Not the fast path's prisms: reading one
costs tens of microseconds, less than sending it back from a worker.)  :func:`run_chunks` cuts a stage's work
into chunks, runs them in forked worker processes (each inherits the opened IFC file and
the shapes already computed: nothing is sent to a worker but a chunk number) and returns
the chunks' results in input order, so the map is byte for byte the map of one job.

Small inputs stay in-process (the thresholds below: a small model's cold compile stays
well under a second, and a large model of a few shared shapes pays no pool), and so does
everything where ``fork`` is not available (the results are the same, only slower).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from typing import Any

# Below these a stage runs in-process whatever ``jobs`` says: a pool costs ~50-100 ms to
# fork and to send its results back, so it pays only for ~0.5 s of work or more.
#: elements for the kernel to mesh (a few milliseconds each)
MIN_MESHES = 200
#: frames-stage work, in units of one distinct prism profile's analysis (~10 ms with its
#: decomposition; a distinct mesh's counts 8; elements sharing a shape cost nothing more).
#: The 1,680 members of Table I row 5 (6 shapes) stay in-process; Tekla's 2,203 go to the pool.
MIN_FRAME_WORK = 60.0

# the task of the pool being run: set before the workers fork, read by them
_TASK: tuple[Callable[[Any], Any], Sequence[Any]] | None = None
#: how many pools this process has started (tests check small models start none)
pools_started = 0


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity; ``os.cpu_count()`` elsewhere)."""
    if hasattr(os, "process_cpu_count"):  # Python 3.13
        n = os.process_cpu_count()
    elif hasattr(os, "sched_getaffinity"):
        n = len(os.sched_getaffinity(0))
    else:
        n = os.cpu_count()
    return max(1, n or 1)


def resolve_jobs(jobs: int | None) -> int:
    """``jobs`` as a worker count: None or 0 mean every available core."""
    if jobs is None or jobs <= 0:
        return available_cores()
    return int(jobs)


def can_fork() -> bool:
    return "fork" in multiprocessing.get_all_start_methods()


def _run(index: int):
    fn, chunks = _TASK
    return fn(chunks[index])


def run_chunks(fn: Callable[[Any], Any], chunks: Sequence[Any], jobs: int,
               done: Callable[[int], None] | None = None) -> list:
    """``[fn(c) for c in chunks]``, over ``jobs`` forked workers when ``jobs > 1``, there
    are several chunks and fork is available; ``done(i)`` after chunk ``i`` (in order).
    ``fn`` and ``chunks`` reach the workers by fork, so they may hold anything (IFC entities,
    open files); only ``fn``'s results are pickled back."""
    global _TASK
    if jobs <= 1 or len(chunks) <= 1 or not can_fork():
        out = []
        for i, c in enumerate(chunks):
            out.append(fn(c))
            if done is not None:
                done(i)
        return out
    from concurrent.futures import ProcessPoolExecutor

    global pools_started
    _TASK = (fn, chunks)
    pools_started += 1
    try:
        ctx = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=min(jobs, len(chunks)), mp_context=ctx) as pool:
            out = []
            for i, r in enumerate(pool.map(_run, range(len(chunks)))):
                out.append(r)
                if done is not None:
                    done(i)
            return out
    finally:
        _TASK = None


def spread(weights: Sequence[float], parts: int) -> list[list[int]]:
    """Indices ``0..len(weights)-1`` dealt into at most ``parts`` bins of about equal total
    weight (largest first, each to the lightest bin; ties by index: deterministic), each
    bin's indices in increasing order; empty bins dropped."""
    order = sorted(range(len(weights)), key=lambda i: (-weights[i], i))
    bins: list[list[int]] = [[] for _ in range(max(1, parts))]
    load = [0.0] * len(bins)
    for i in order:
        b = min(range(len(bins)), key=lambda k: (load[k], k))
        bins[b].append(i)
        load[b] += weights[i]
    return [sorted(b) for b in bins if b]


def run_groups(fn: Callable[[Any], Any], items: Sequence[Any], groups: list[list[int]], weights: list[float],
               jobs: int, progress: Callable[[int], None] | None = None) -> list:
    """``fn`` over chunks of ``items``: the ``groups`` (lists of indices into ``items``, kept
    whole) dealt into about ``3 x jobs`` chunks of equal ``weights`` (:func:`spread`), each
    chunk in input order, run by :func:`run_chunks`; ``progress`` gets the count of items
    done after each chunk.  The results in chunk order."""
    bins = spread(weights, 3 * jobs)
    chunks = [tuple(items[i] for i in sorted(i for b in bin_ for i in groups[b])) for bin_ in bins]
    finished = [0]

    def tick(i: int) -> None:
        finished[0] += len(chunks[i])
        if progress is not None:
            progress(finished[0])

    return run_chunks(fn, chunks, jobs, tick)


def extract_frames(elements, kind: str, shapes: dict, progress: Callable[[int], None] | None = None,
                   jobs: int = 1) -> tuple[list, list]:
    """:func:`bimclimb.compiler.frames.extract_frames` with the costly part over ``jobs``
    workers: each distinct local shape analysed once (:func:`~.frames.analyse_shapes`), the
    shapes of one profile in one chunk (they share its section's numbers), chunks of about
    equal work; what comes back is one analysis a shape, not one result an element, and
    placing every element in the world stays here (batched), as one job does."""
    from .extrusions import Prism
    from .frames import analyse_shapes, extract_frames as serial, shape_key

    if jobs <= 1 or not can_fork():
        return serial(elements, kind, shapes, progress)
    firsts: dict[str, object] = {}
    for info in elements:
        shape = shapes.get(info.guid)
        if shape is not None:
            firsts.setdefault(shape_key(shape), shape)
    groups: dict[str, list[int]] = {}
    cost: dict[str, float] = {}
    keys = list(firsts)
    for i, key in enumerate(keys):
        shape = firsts[key]
        prism = isinstance(shape, Prism)
        group = ("p" + shape.key.rsplit("/", 1)[0]) if prism else key
        groups.setdefault(group, []).append(i)
        cost[group] = cost.get(group, 0.0) + (1.0 if prism else 8.0)  # a mesh's analysis costs more
    names = list(groups)
    weights = [cost[g] for g in names]
    if sum(weights) < MIN_FRAME_WORK:
        return serial(elements, kind, shapes, progress)
    shapes_in_order = [firsts[k] for k in keys]

    def tick(n_shapes: int) -> None:  # the shapes done, as elements, for the progress line
        if progress is not None:
            progress(min(len(elements), round(n_shapes / len(keys) * len(elements))))

    results = run_groups(analyse_shapes, shapes_in_order, [groups[g] for g in names], weights, jobs, tick)
    analysed = {k: v for r in results for k, v in r.items()}
    return serial(elements, kind, shapes, progress, analysed)


def mesh_elements(model_file, elements, unit_scale: float, progress: Callable[[int], None] | None = None,
                  jobs: int = 1, timeout: float | None = 60.0) -> tuple[dict, list]:
    """:func:`bimclimb.compiler.geometry.mesh_elements` over ``jobs`` workers, each with its
    own kernel iterator over a chunk of the elements; elements whose bodies map one
    representation (Revit families) in one chunk, so it is meshed once; meshes and issues
    in input order; each worker watches its kernel (``timeout``: :mod:`.watch`)."""
    from .geometry import mesh_elements as serial

    if jobs <= 1 or len(elements) < MIN_MESHES or not can_fork():
        return serial(model_file, elements, unit_scale, progress, 1, timeout)
    groups: dict[object, list[int]] = {}
    for i, e in enumerate(elements):
        groups.setdefault(_shared_body(model_file.by_id(e.step_id)), []).append(i)
    results = run_groups(lambda chunk: serial(model_file, chunk, unit_scale, None, 1, timeout), elements,
                         list(groups.values()), [1.0] * len(groups), jobs, progress)
    found = {g: m for r in results for g, m in r[0].items()}
    index = {e.guid: i for i, e in enumerate(elements)}
    meshes = {e.guid: found[e.guid] for e in elements if e.guid in found}
    issues = sorted((x for r in results for x in r[1]), key=lambda x: index.get(x.guid, -1))
    return meshes, issues


def _shared_body(product) -> object:
    """What ``product``'s body shares with others: its mapped representations' ids, or
    the product itself."""
    try:
        shared = tuple(sorted(item.MappingSource.id() for rep in product.Representation.Representations
                              for item in rep.Items if item.is_a("IfcMappedItem")))
    except Exception:  # noqa: BLE001 - an odd body: its own group
        shared = ()
    return shared or product.id()
