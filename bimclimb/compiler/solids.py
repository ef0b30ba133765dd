"""Conservative shapes of boolean DIFFERENCE bodies, without the boolean.

Tekla (and other steel exporters) write cut members as long ``IfcBooleanResult`` /
``IfcBooleanClippingResult`` chains: an extruded member, minus copes, notches, bolt holes
and end clippings.  Evaluating those booleans is most of the geometry kernel's time on such
a file (89 chains take 6.5 s of a 7 s kernel pass on the Tekla mini project), yet a
DIFFERENCE never adds material: ``A - B`` lies inside ``A``.  So for the obstacles of the map
(frames and envelopes: a cylinder, a hull, a decomposition, each required to *enclose* the
element) the first operand at the bottom of the chain is a valid, slightly conservative
stand-in:

- read exactly from its IFC parameters when it is a right extrusion the fast path reads
  (:class:`~.extrusions.PrismReader`), else
- meshed alone by the kernel (``ifcopenshell.geom.create_shape`` on the item: no boolean).

Each element treated so gets an ``envelope-conservative`` warning naming it, so a reader of
the report knows its obstacle is the uncut member.  Only frames and envelopes take this path:
panels and markers need their true faces.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import ifcopenshell
import numpy as np

from .classify import ElementInfo, Issue
from .extrusions import PrismReader, Prism

#: the warning code of an element whose obstacle is its uncut first operand
CONSERVATIVE = "envelope-conservative"

# what PrismReader._profile returns after (points, radius, key): a Prism with a ``centre``
# field (the profile's vertex mean, None = computed from the points) takes one more item
_PROFILE_EXTRA = (None,) if "centre" in {f.name for f in dataclasses.fields(Prism)} else ()


def first_operand(item) -> tuple[object, int]:
    """``(base, cuts)``: the first operand at the bottom of a chain of boolean DIFFERENCEs
    starting at ``item`` and the number of differences walked (0: not a difference)."""
    cuts = 0
    while item is not None and item.is_a("IfcBooleanResult") and item.Operator == "DIFFERENCE":
        item = item.FirstOperand
        cuts += 1
    return item, cuts


class _OperandReader(PrismReader):
    """A :class:`PrismReader` that reads the body's first operand (below every DIFFERENCE),
    and any profile the fast path does not read (hollow, L, I with fillets, profiles with
    voids...) as the convex hull of the kernel's own tessellation of that profile, meshed
    once per profile: an obstacle's cylinder, hull and decomposition depend on its convex
    hull only, which is then the kernel's to rounding."""

    def __init__(self, model_file, unit_scale, settings, kernel: str):
        super().__init__(model_file, unit_scale)
        self.settings = settings
        self.kernel = kernel
        self.outlines: dict[int, tuple | Exception] = {}
        self.item = None

    def _profile(self, profile):
        try:
            return PrismReader._profile(self, profile)
        except Exception:  # noqa: BLE001 - not one of the fast path's profiles
            pass
        key = profile.id()
        hit = self.outlines.get(key)
        if hit is None:
            try:
                hit = _outline(profile, self.item, self.scale, self.settings, self.kernel)
            except Exception as exc:  # noqa: BLE001 - the element goes to the kernel
                hit = exc
            self.outlines[key] = hit
        if isinstance(hit, Exception):
            raise hit
        return hit + _PROFILE_EXTRA

    def body(self, product) -> tuple[object, np.ndarray | None, int]:
        """``(base item, T_element_mapped or None, cuts)`` of ``product``'s one Body item."""
        item, mapped = PrismReader._body_item(self, product)
        base, cuts = first_operand(item)
        return base, mapped, cuts

    def _body_item(self, product):
        base, mapped, _ = self.body(product)
        self.item = base  # the extrusion whose profile :meth:`_profile` reads next
        return base, mapped


def obstacle_shapes(
    model_file: ifcopenshell.file,
    elements: Sequence[ElementInfo],
    unit_scale: float,
    fast_path: bool = True,
    settings=None,
    kernel: str | None = None,
    timeout: float | None = None,
) -> tuple[dict[str, object], list[Issue]]:
    """Shapes of the obstacles ``elements`` that the fast path left to the kernel, keyed by
    GlobalId: a :class:`~.extrusions.Prism` of any right extrusion (every profile, by its
    outline), and for a body that is a boolean DIFFERENCE chain its first operand's shape
    (a prism or the operand's mesh) with one ``envelope-conservative`` issue each.
    ``fast_path=False`` meshes every first operand with the kernel (the reference the
    prisms are tested against).  Elements this cannot treat are left out (the kernel meshes
    their true body), and so are those the kernel stalls or crashes on here (``timeout``:
    :mod:`.watch`, which runs this in a watched child)."""
    from .watch import watched

    def work(chunk, fallback: bool):
        if not fallback:  # else left out: mesh_elements tries the element's true body
            yield from _obstacle_shapes(model_file, chunk, unit_scale, fast_path, settings, kernel)

    records, _, _ = watched(work, elements, lambda e: e.guid, timeout)
    out: dict[str, object] = {}
    issues: list[Issue] = []
    for guid, (shape, issue) in records:
        out[guid] = shape
        if issue is not None:
            issues.append(issue)
    return out, issues


def _obstacle_shapes(model_file, elements, unit_scale, fast_path, settings, kernel):
    """:func:`obstacle_shapes`'s ``(GlobalId, (shape, issue or None))``, element by element."""
    from .geometry import KERNEL, Mesh, _has_area, mesh_key, settings as kernel_settings

    s = settings or kernel_settings()
    reader = _OperandReader(model_file, unit_scale, s, kernel or KERNEL)
    meshed: dict[int, tuple[np.ndarray, np.ndarray] | None] = {}
    for e in elements:
        product = model_file.by_id(e.step_id)
        try:
            if product.id() in reader.with_features:
                continue  # openings: the kernel's business
            base, mapped, cuts = reader.body(product)
        except Exception:  # noqa: BLE001 - anything odd goes to the kernel as before
            continue
        if base is None or not base.is_a("IfcRepresentationItem"):
            continue
        shape = None
        if fast_path:
            try:
                shape = reader(product)
            except Exception:  # noqa: BLE001 - not a right extrusion: mesh the operand
                shape = None
        if shape is None and cuts == 0:
            continue  # the kernel meshes the element itself
        if shape is None:
            key = base.id()
            if key not in meshed:
                meshed[key] = _mesh_item(base, s, kernel or KERNEL)
            hit = meshed[key]
            if hit is None:
                continue
            v, fc = hit
            if not (v.shape[0] and fc.shape[0] and _has_area(v, fc)):
                continue
            try:
                placement = reader.placements(product.ObjectPlacement)
            except Exception:  # noqa: BLE001
                continue
            matrix = placement if mapped is None else placement @ mapped
            shape = Mesh(mesh_key(v, fc), v, fc, matrix, placement)
        issue = None
        if cuts:
            issue = Issue(e.guid, e.ifc_class,
                          f"obstacle of the uncut member: {cuts} boolean difference{'s' if cuts > 1 else ''} "
                          "not subtracted (the envelope encloses the element, conservatively)", CONSERVATIVE)
        yield e.guid, (shape, issue)


def _outline(profile, solid, scale: float, s, kernel: str) -> tuple[np.ndarray, float | None, str]:
    """``(points (k, 2) CCW, circle radius or None, key)`` of the profile of the extrusion
    ``solid``: a circle's (hollow or not) 64-gon and radius, as the fast path gives a circle;
    any other profile the convex hull of one end cap of the kernel's mesh of ``solid``
    (the kernel tessellates the profile's curves the same way whatever the depth, so every
    extrusion of the profile has that hull)."""
    import hashlib

    from scipy.spatial import ConvexHull

    from .extrusions import axis2placement

    if profile.is_a("IfcCircleProfileDef"):
        r = float(profile.Radius) * scale
        if not r > 0:
            raise ValueError("empty circle")
        a = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
        pts = np.c_[r * np.cos(a), r * np.sin(a)]
        pos = profile.Position
        if pos is not None:
            P = axis2placement(pos, scale)
            pts = pts @ P[:2, :2].T + P[:2, 3]
        radius: float | None = r
    else:
        hit = _mesh_item(solid, s, kernel)
        if hit is None:
            raise ValueError("extrusion not meshed")
        T = axis2placement(solid.Position, scale) if solid.Position is not None else np.eye(4)
        v = (hit[0] - T[:3, 3]) @ T[:3, :3]  # in the profile's frame (z along the extrusion)
        depth = float(solid.Depth) * scale
        cap = np.abs(v[:, 2]) <= 1e-9 * max(1.0, depth)
        if cap.sum() < 3 or not (np.abs(v[~cap, 2] - depth) <= 1e-9 * max(1.0, depth)).all():
            raise ValueError("not a right extrusion of its profile")
        uv = v[cap, :2]
        pts = uv[ConvexHull(uv).vertices]  # counter-clockwise
        radius = None
    key = hashlib.blake2b(np.round(pts, 12).tobytes() + repr(radius).encode(), digest_size=12).hexdigest()
    return pts, radius, key


def _mesh_item(item, s, kernel: str) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (metres, in the item's representation frame) and faces of one item, or None."""
    import ifcopenshell.geom

    try:
        g = ifcopenshell.geom.create_shape(s, item, geometry_library=kernel)
    except Exception:  # noqa: BLE001 - the kernel's failure: the element's true body goes to the iterator
        return None
    v = np.asarray(g.verts, dtype=np.float64).reshape(-1, 3).copy()
    fc = np.asarray(g.faces, dtype=np.int64).reshape(-1, 3)
    return v, fc


__all__ = ["CONSERVATIVE", "Prism", "obstacle_shapes", "first_operand"]
