"""Compile a façade model and read what a robot needs from the map.

    python examples/01_compile_and_inspect.py [MODEL.ifc]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from bimclimb import compile_model

ROOT = Path(__file__).resolve().parents[1]


def main(model: str | Path = ROOT / "samples" / "facade_ifc4_mm.ifc") -> dict:
    result = compile_model(model)
    m = result.map
    print(f"{m.source.file} ({m.source.schema_}): {len(m.walls)} walls, {len(m.markers)} markers, {len(m.frames)} frames")
    wall = max(m.walls, key=lambda w: w.area)
    print(f"largest wall {wall.guid}: {wall.area:.2f} m^2, normal {np.round(wall.normal, 3).tolist()}, markers {wall.marker_ids}")
    marker = m.markers[0]
    T_world_marker = np.array(marker.T_world_marker)
    print(f"marker {marker.dictionary}/{marker.id} on wall {marker.wall_id}: origin {np.round(T_world_marker[:3, 3], 4).tolist()}")
    thickest = max(m.frames, key=lambda f: f.radius)
    print(f"widest obstacle {thickest.ifc_class} {thickest.guid}: radius {thickest.radius * 1000:.1f} mm")
    print("stages (s):", result.report.stages)
    return {"walls": len(m.walls), "markers": len(m.markers), "frames": len(m.frames)}


if __name__ == "__main__":
    main(*sys.argv[1:])
