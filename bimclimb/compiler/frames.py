"""Stage 5, frames and envelopes (EXTRACTFRAME, CYLINDRICALENVELOPE).

Every frame (mullion, transom, beam, column, non-plate curtain-wall part) and every other
selected obstacle becomes a cylinder {p0, p1, radius} containing all its vertices: exact for
straight prismatic members (axis along the member, radius the section's circumradius, ends
at the member's ends), the smallest-volume cylinder found otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.cylinder import Cylinder, enveloping_cylinder, min_enclosing_circle
from ..kernels.polygon import planar_faces
from .classify import ElementInfo, Issue
from .extrusions import Prism
from .geometry import Mesh, Shape


@dataclass(frozen=True)
class FrameOut:
    info: ElementInfo
    kind: str  # "frame" | "envelope"
    cylinder: Cylinder  # world coordinates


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


def _prism_cylinder(prism: Prism) -> Cylinder:
    """Exact cylinder of a right prism, in its solid frame: the section's minimal enclosing
    circle, along the extrusion — or, for a box longer across than deep, along its longest
    edge, as the mesh path chooses the longest prism direction."""
    P = prism.profile
    d = prism.depth
    if _is_rectangle(P):
        e0 = float(np.hypot(*(P[1] - P[0])))
        e1 = float(np.hypot(*(P[2] - P[1])))
        if max(e0, e1) > d:
            local = np.zeros((8, 3))
            local[:4, :2] = P
            local[4:, :2] = P
            local[4:, 2] = d
            edge = P[1] - P[0] if e0 >= e1 else P[2] - P[1]
            axis = np.array([edge[0], edge[1], 0.0])
            return enveloping_cylinder(local, np.array([axis / np.linalg.norm(axis)]))
    if prism.radius is not None:
        # a circle: its centre is the profile's centroid (the polygon is regular)
        c, r = P.mean(axis=0), prism.radius
    else:
        c, r = min_enclosing_circle(P)
    return Cylinder(np.array([c[0], c[1], 0.0]), np.array([c[0], c[1], d]), float(r), True)


def extract_frames(
    elements: tuple[ElementInfo, ...], kind: str, shapes: dict[str, Shape]
) -> tuple[list[FrameOut], list[Issue]]:
    out: list[FrameOut] = []
    issues: list[Issue] = []
    cache: dict[str, Cylinder] = {}
    for info in elements:
        shape = shapes.get(info.guid)
        if shape is None:
            continue
        key = ("p" if isinstance(shape, Prism) else "m") + shape.key
        if key not in cache:
            try:
                cache[key] = _prism_cylinder(shape) if isinstance(shape, Prism) else _mesh_cylinder(shape)
            except (ValueError, np.linalg.LinAlgError) as exc:
                issues.append(Issue(info.guid, info.ifc_class, f"{kind} skipped: {exc}", "cylinder-failed"))
                continue
        c = cache[key]
        R = shape.matrix[:3, :3]
        t = shape.matrix[:3, 3]
        out.append(FrameOut(info, kind, Cylinder(R @ c.p0 + t, R @ c.p1 + t, c.radius, c.exact)))
    return out, issues
