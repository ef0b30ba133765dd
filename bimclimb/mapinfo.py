"""A summary of a climbing map: counts, extents, areas, markers per wall (``bimclimb info``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .climbmap import ClimbingMap
from .report import plural

#: key of walls without a storey in ``area.by_storey``
NO_STOREY = "(no storey)"


def _r(x: float, nd: int = 6) -> float:
    return round(float(x), nd) + 0.0  # + 0.0: no -0.0


def map_info(climbing_map: ClimbingMap) -> dict[str, Any]:
    """Plain-JSON summary of a map.

    Keys: ``schema_version``, ``source`` (file, schema, sha256, application), ``counts``
    (walls, panels = distinct wall guids, markers, markers_by_dictionary, frames, envelopes),
    ``extents`` (min, max, size of the box holding every wall vertex, marker corner and
    cylinder - its exact box, the end discs' - or None for an empty map), ``area`` (total and
    by_storey, m^2, from the walls' ``area``) and ``markers_per_wall`` (the walls that host
    markers: wall_id, guid, part, storey, markers [{id, dictionary}])."""
    m = climbing_map
    by_dict: dict[str, int] = {}
    for mk in m.markers:
        by_dict[mk.dictionary] = by_dict.get(mk.dictionary, 0) + 1
    frames = sum(1 for f in m.frames if f.kind == "frame")
    counts = {
        "walls": len(m.walls),
        "panels": len({w.guid for w in m.walls}),
        "markers": len(m.markers),
        "markers_by_dictionary": dict(sorted(by_dict.items())),
        "frames": frames,
        "envelopes": len(m.frames) - frames,
    }

    lo: list[np.ndarray] = []
    hi: list[np.ndarray] = []
    for w in m.walls:
        p = np.asarray(w.polygon, dtype=float)
        lo.append(p.min(axis=0))
        hi.append(p.max(axis=0))
    for mk in m.markers:
        p = np.asarray(mk.corners, dtype=float)
        lo.append(p.min(axis=0))
        hi.append(p.max(axis=0))
    for f in m.frames:
        p = np.asarray([f.p0, f.p1], dtype=float)
        d = p[1] - p[0]
        n = float(np.linalg.norm(d))
        # the end discs' extent along each world axis: r sqrt(1 - a_i^2) (a = the unit axis)
        reach = f.radius * np.sqrt(np.clip(1.0 - (d / n) ** 2, 0.0, 1.0)) if n > 0 else np.full(3, f.radius)
        lo.append(p.min(axis=0) - reach)
        hi.append(p.max(axis=0) + reach)
    if lo:
        bmin = np.min(lo, axis=0)
        bmax = np.max(hi, axis=0)
        extents = {"min": [_r(x) for x in bmin], "max": [_r(x) for x in bmax], "size": [_r(x) for x in bmax - bmin]}
    else:
        extents = None

    by_storey: dict[str, float] = {}
    for w in m.walls:
        key = w.storey if w.storey is not None else NO_STOREY
        by_storey[key] = by_storey.get(key, 0.0) + w.area
    area = {
        "total": _r(sum(w.area for w in m.walls)),
        "by_storey": {k: _r(v) for k, v in sorted(by_storey.items())},
    }

    hosted: dict[int, list[dict[str, Any]]] = {}
    for mk in m.markers:
        hosted.setdefault(mk.wall_id, []).append({"id": mk.id, "dictionary": mk.dictionary})
    walls_by_id = {w.id: w for w in m.walls}
    per_wall = []
    for wall_id in sorted(hosted):
        w = walls_by_id.get(wall_id)
        per_wall.append({
            "wall_id": wall_id,
            "guid": w.guid if w else None,
            "part": w.part if w else None,
            "storey": w.storey if w else None,
            "markers": sorted(hosted[wall_id], key=lambda x: (x["dictionary"], x["id"])),
        })

    src = m.source
    return {
        "obstacles": obstacle_ratios(m),
        "schema_version": m.schema_version,
        "source": {"file": src.file, "schema": src.schema_, "sha256": src.sha256, "application": src.application},
        "counts": counts,
        "extents": extents,
        "area": area,
        "markers_per_wall": per_wall,
    }


def obstacle_ratios(m: ClimbingMap) -> dict[str, Any] | None:
    """Envelope volume / hull volume over the frames and envelopes that carry a hull:
    ``cylinder`` (the one cylinder of eq. 6) and ``best`` (the union of the decomposition where
    there is one, else the cylinder), each ``{mean, worst, worst_guid}``; ``decomposed`` counts the
    elements with a decomposition; ``needed`` those whose one cylinder is over twice their hull
    (a decomposition is owed), ``within`` those of them whose best is within 1.5x their hull,
    and ``missed`` up to 20 GlobalIds of the others, worst first.  None when no entry has a
    hull (a 1.0 map)."""
    from .kernels.decompose import union_volume
    from .kernels.hull import mesh_volume

    rows = []
    for f in m.frames:
        if f.hull is None:
            continue
        hv = mesh_volume(np.asarray(f.hull.vertices, dtype=float), np.asarray(f.hull.faces, dtype=np.int64))
        if hv <= 0:
            continue
        one = np.pi * f.radius**2 * float(np.linalg.norm(np.subtract(f.p1, f.p0)))
        best = one if f.cylinders is None else union_volume(
            [c.p0 for c in f.cylinders], [c.p1 for c in f.cylinders], [c.radius for c in f.cylinders])
        rows.append((f.guid, one / hv, best / hv, f.cylinders is not None))
    if not rows:
        return None

    def stats(k: int) -> dict[str, Any]:
        worst = max(rows, key=lambda r: r[k])
        return {"mean": _r(np.mean([r[k] for r in rows]), 4), "worst": _r(worst[k], 4), "worst_guid": worst[0]}

    owed = [r for r in rows if r[1] > 2.0]
    missed = sorted((r for r in owed if r[2] > 1.5), key=lambda r: -r[2])
    return {"with_hull": len(rows), "decomposed": sum(r[3] for r in rows), "cylinder": stats(1), "best": stats(2),
            "needed": len(owed), "within": len(owed) - len(missed), "missed": [r[0] for r in missed[:20]]}


def info_lines(info: dict[str, Any]) -> list[str]:
    """The text form of :func:`map_info`'s result, one item per line."""
    c = info["counts"]
    src = info["source"]
    lines = [
        f"source: {src['file']} ({src['schema']}), sha256 {src['sha256'][:12]}",
        f"schema_version: {info['schema_version']}",
        f"walls: {c['walls']} ({plural(c['panels'], 'panel')})",
        "markers: " + str(c["markers"]) + (
            " (" + ", ".join(f"{k}: {v}" for k, v in c["markers_by_dictionary"].items()) + ")"
            if c["markers_by_dictionary"] else ""
        ),
        f"frames: {c['frames']}, envelopes: {c['envelopes']}",
    ]
    e = info["extents"]
    if e is None:
        lines.append("extents: (empty map)")
    else:
        fmt = lambda v: "(" + ", ".join(f"{x:.3f}" for x in v) + ")"  # noqa: E731
        lines.append(f"extents: min {fmt(e['min'])} max {fmt(e['max'])} size {fmt(e['size'])} m")
    ob = info.get("obstacles")
    if ob is not None:
        cy, be = ob["cylinder"], ob["best"]
        lines.append(
            f"envelope / hull volume: cylinder mean {cy['mean']:.2f} worst {cy['worst']:.2f} ({cy['worst_guid']}); "
            f"with {ob['decomposed']} decompositions mean {be['mean']:.2f} worst {be['worst']:.2f} ({be['worst_guid']})")
        lines.append(f"over 2x in one cylinder: {ob['needed']}, of them within 1.5x decomposed: {ob['within']}")
    lines.append(f"wall area: {info['area']['total']:.3f} m^2")
    for storey, a in info["area"]["by_storey"].items():
        lines.append(f"  {storey}: {a:.3f} m^2")
    n = len(info["markers_per_wall"])
    lines.append(f"markers per wall: {plural(n, 'wall')} {'hosts' if n == 1 else 'host'} markers")
    for row in info["markers_per_wall"]:
        ids = ", ".join(f"{x['id']} ({x['dictionary']})" for x in row["markers"])
        part = f" part {row['part']}" if row["part"] else ""
        lines.append(f"  wall {row['wall_id']} {row['guid']}{part}: {ids}")
    return lines
