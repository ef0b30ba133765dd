"""Every tolerance of the kernels and stages, in one documented object (metres, radians)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    #: 1 - cos(angle) under which two normals count as parallel (1e-6: about 0.08 degrees).
    normal_cos: float = 1e-6
    #: distance (m) under which two parallel planes are one plane.
    plane_distance: float = 1e-5
    #: triangles smaller than this (m^2) are ignored when grouping faces.
    min_triangle_area: float = 1e-12
    #: distance (m) under which a 2D polygon vertex is snapped back to its mesh vertex.
    snap: float = 1e-7
    #: relative cross-product size under which three vertices are collinear.
    collinear: float = 1e-9
    #: a panel is a thin solid when thickness <= this fraction of sqrt(face area).
    thin_ratio: float = 0.25
    #: its two largest faces must agree in area within this fraction.
    face_area_ratio: float = 0.05
    #: a marker lies on a panel face when its back face is within this distance (m) of it.
    marker_plane: float = 0.005
    #: and its centre is inside the face polygon with at most this margin (m).
    marker_margin: float = 0.001
    #: a marker's edges must be equal and its corners right angles within this (m).
    marker_square: float = 1e-4
    #: marker size property and geometry must agree within this (m), else a warning.
    marker_size: float = 5e-4
    #: points within this (m) of a cylinder's surface count as on it (prism tests).
    prism: float = 1e-7


TOL = Tolerances()
