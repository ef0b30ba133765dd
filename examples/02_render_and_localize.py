"""Render what the suction-module camera sees in front of a marker, then localise the
swinging end from that image (seed 000, eq. 14) and compare with the truth.

    python examples/02_render_and_localize.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bimclimb import compile_model
from bimclimb.camera import Camera
from bimclimb.localize import Localizer
from bimclimb.render import RenderOptions, render_view

ROOT = Path(__file__).resolve().parents[1]


def main() -> float:
    m = compile_model(ROOT / "samples" / "facade_ifc4_mm.ifc").map
    camera = Camera(K=np.array([[900.0, 0, 640], [0, 900.0, 360], [0, 0, 1]]), dist=np.zeros(5), width=1280, height=720)
    T_camera_end = np.eye(4)
    T_camera_end[2, 3] = 0.1  # the swinging end is 10 cm in front of the camera
    marker = m.markers[0]
    # the camera 0.18 m in front of the marker, looking at it (camera z into the glass)
    T_marker_camera = np.diag([1.0, -1.0, -1.0, 1.0])
    T_marker_camera[:3, 3] = [0.01, -0.005, 0.18]
    T_world_camera = np.array(marker.T_world_marker) @ T_marker_camera
    image, _ = render_view(m, camera, T_world_camera, RenderOptions(seed=1, noise_sigma=2.0, blur_sigma=0.6))
    record = Localizer(m, camera, T_camera_end).locate(image, "view")
    T_world_end = np.array(record.T_world_end)
    # eq. 14: T_world_end = T_world_marker . T_marker_camera . T_camera_end
    error_mm = float(np.linalg.norm(T_world_end[:3, 3] - (T_world_camera @ T_camera_end)[:3, 3]) * 1000)
    print(f"ok={record.ok} markers={record.marker_ids} position error {error_mm:.3f} mm")
    return error_mm


if __name__ == "__main__":
    main()
