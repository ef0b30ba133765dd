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

from collections.abc import Sequence

import ifcopenshell
import numpy as np

from .classify import ElementInfo, Issue
from .extrusions import PrismReader, Prism

#: the warning code of an element whose obstacle is its uncut first operand
CONSERVATIVE = "envelope-conservative"


def first_operand(item) -> tuple[object, int]:
    """``(base, cuts)``: the first operand at the bottom of a chain of boolean DIFFERENCEs
    starting at ``item`` and the number of differences walked (0: not a difference)."""
    cuts = 0
    while item is not None and item.is_a("IfcBooleanResult") and item.Operator == "DIFFERENCE":
        item = item.FirstOperand
        cuts += 1
    return item, cuts


class _OperandReader(PrismReader):
    """A :class:`PrismReader` that reads the body's first operand (below every DIFFERENCE)."""

    def body(self, product) -> tuple[object, np.ndarray | None, int]:
        """``(base item, T_element_mapped or None, cuts)`` of ``product``'s one Body item."""
        item, mapped = PrismReader._body_item(self, product)
        base, cuts = first_operand(item)
        return base, mapped, cuts

    def _body_item(self, product):
        base, mapped, _ = self.body(product)
        return base, mapped


def difference_shapes(
    model_file: ifcopenshell.file,
    elements: Sequence[ElementInfo],
    unit_scale: float,
    fast_path: bool = True,
    settings=None,
    kernel: str | None = None,
) -> tuple[dict[str, object], list[Issue]]:
    """Conservative shapes (a :class:`~.extrusions.Prism` or a
    :class:`~.geometry.Mesh`) of every element of ``elements`` whose one Body item is a
    boolean DIFFERENCE chain, keyed by GlobalId, and one ``envelope-conservative`` issue for
    each.  ``fast_path=False`` meshes every first operand with the kernel (the reference the
    prisms are tested against).  Elements this cannot treat are left out (the kernel meshes
    their true body)."""
    from .geometry import KERNEL, Mesh, _has_area, settings as kernel_settings

    reader = _OperandReader(model_file, unit_scale)
    out: dict[str, object] = {}
    issues: list[Issue] = []
    meshed: dict[int, tuple[np.ndarray, np.ndarray] | None] = {}
    s = settings or kernel_settings()
    for e in elements:
        product = model_file.by_id(e.step_id)
        try:
            if product.id() in reader.with_features:
                continue  # openings: the kernel's business
            base, mapped, cuts = reader.body(product)
        except Exception:  # noqa: BLE001 - anything odd goes to the kernel as before
            continue
        if cuts == 0 or base is None or not base.is_a("IfcRepresentationItem"):
            continue
        shape = None
        if fast_path:
            try:
                shape = reader(product)
            except Exception:  # noqa: BLE001 - not a right extrusion: mesh the operand
                shape = None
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
            shape = Mesh(f"operand#{key}", v, fc, matrix, placement)
        out[e.guid] = shape
        issues.append(Issue(e.guid, e.ifc_class,
                            f"obstacle of the uncut member: {cuts} boolean difference{'s' if cuts > 1 else ''} "
                            "not subtracted (the envelope encloses the element, conservatively)", CONSERVATIVE))
    return out, issues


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


__all__ = ["CONSERVATIVE", "Prism", "difference_shapes", "first_operand"]
