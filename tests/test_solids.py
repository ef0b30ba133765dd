"""Obstacles without booleans (compiler.solids): a DIFFERENCE's first operand encloses the
element the kernel meshes; any extruded profile read by its outline is the kernel's hull."""

from __future__ import annotations

import numpy as np
import pytest

from bimclimb.compiler.classify import classify
from bimclimb.compiler.extrusions import Prism
from bimclimb.compiler.frames import extract_frames
from bimclimb.compiler.geometry import Mesh, element_shapes, mesh_elements
from bimclimb.compiler.load import load_model
from bimclimb.compiler.solids import CONSERVATIVE, first_operand, obstacle_shapes
from bimclimb.kernels.cylinder import Cylinder, contains
from bimclimb.kernels.hull import convex_hull
from bimclimb.rules import Rules

TEKLA = "tekla2019_Mini_Project.ifc"


@pytest.fixture(scope="module")
def tekla(real_dir):
    model = load_model(real_dir / TEKLA)
    return model, classify(model, Rules())


def _body(model, e):
    p = model.file.by_id(e.step_id)
    items = [i for r in p.Representation.Representations if r.RepresentationIdentifier == "Body" for i in r.Items]
    return items[0] if len(items) == 1 else None


def _inside_hull(hull_vertices: np.ndarray, points: np.ndarray, tol: float) -> np.ndarray:
    from scipy.spatial import ConvexHull

    eq = ConvexHull(hull_vertices).equations  # n.x + d <= 0 inside
    return (points @ eq[:, :3].T + eq[:, 3] <= tol).all(axis=1)


def test_first_operand_of_a_chain(tekla):
    model, _ = tekla
    chains = [b for b in model.file.by_type("IfcBooleanResult") if b.FirstOperand.is_a("IfcBooleanResult")]
    assert chains
    base, cuts = first_operand(chains[0])
    assert cuts >= 2 and not base.is_a("IfcBooleanResult")
    assert first_operand(base) == (base, 0)


def test_difference_envelope_encloses_the_kernels_result(tekla):
    """Tekla's cut members (boolean chains, 1-9 cuts): their obstacles are read from the
    uncut first operand; the cylinder, the hull and the decomposition built from that
    enclose every vertex of the kernel's mesh of the real (cut) element (the hull to the
    kernel's tessellation of curves), and the report names each element as conservative."""
    model, cls = tekla
    cut = [e for e in cls.frames if (b := _body(model, e)) is not None and first_operand(b)[1] > 0]
    assert len(cut) >= 90
    sample = cut[::6]  # ~17 elements: the kernel's booleans are the slow part
    shapes, issues = obstacle_shapes(model.file, sample, model.unit_scale)
    assert set(shapes) == {e.guid for e in sample}
    assert {i.guid for i in issues if i.code == CONSERVATIVE} == set(shapes)
    assert any(isinstance(s, Prism) for s in shapes.values())
    real, _ = mesh_elements(model.file, sample, model.unit_scale)
    frames, _ = extract_frames(tuple(sample), "frame", shapes)
    assert len(frames) == len(sample)
    removed = 0.0
    for f in frames:
        v = real[f.info.guid].vertices
        assert contains(f.cylinder, v, 1e-6).all(), f.info.guid
        # the hull: to the kernel's tessellation of fillets (the cut body's arcs are finer
        # than the uncut operand's: 0.14 mm measured on a filleted hollow section)
        assert _inside_hull(f.hull.vertices, v, 5e-4).all(), f.info.guid
        if f.cylinders is not None:
            parts = f.cylinders.as_cylinders()
            inside = np.zeros(len(v), bool)
            for c in parts:
                inside |= contains(Cylinder(c.p0, c.p1, c.radius), v, 1e-6)
            assert inside.all(), f.info.guid
        removed += 1 - convex_hull(real[f.info.guid].local).volume / max(f.hull.volume, 1e-300)
    assert removed >= 0  # the cut member's hull is never larger


def test_outline_prisms_equal_the_kernel(tekla):
    """Hollow rectangles (with fillets), hollow circles and L angles are read as prisms of
    the kernel's own cap tessellation: cylinders equal to the kernel mesh's to 1e-9 m, the
    hull the kernel's (a circle's: the circumscribed prism, enclosing the kernel's)."""
    model, cls = tekla
    kinds: dict[str, list] = {}
    for e in cls.frames:
        b = _body(model, e)
        if b is not None and b.is_a("IfcExtrudedAreaSolid"):
            kinds.setdefault(b.SweptArea.is_a(), []).append(e)
    picked = [e for k in ("IfcRectangleHollowProfileDef", "IfcCircleHollowProfileDef", "IfcLShapeProfileDef")
              for e in kinds[k][::25]]
    assert len(picked) >= 15
    fast, _ = element_shapes(model.file, picked, model.unit_scale, enclosing={e.guid for e in picked})
    assert all(isinstance(fast[e.guid], Prism) for e in picked)
    kernel, _ = mesh_elements(model.file, picked, model.unit_scale)
    assert all(isinstance(kernel[e.guid], Mesh) for e in picked)
    a, _ = extract_frames(tuple(picked), "frame", fast)
    b, _ = extract_frames(tuple(picked), "frame", kernel)
    for f, g in zip(a, b):
        same = np.allclose([f.cylinder.p0, f.cylinder.p1], [g.cylinder.p0, g.cylinder.p1], atol=1e-9) or \
            np.allclose([f.cylinder.p0, f.cylinder.p1], [g.cylinder.p1, g.cylinder.p0], atol=1e-9)
        assert same and abs(f.cylinder.radius - g.cylinder.radius) < 1e-9, f.info.guid
        if fast[f.info.guid].radius is None:
            assert abs(f.hull.volume - g.hull.volume) <= 1e-9 * max(1.0, g.hull.volume), f.info.guid
        else:  # a circle: the circumscribed prism, as the fast path gives every circle
            assert _inside_hull(f.hull.vertices, kernel[f.info.guid].vertices, 1e-9).all(), f.info.guid


def test_an_operand_the_kernel_stalls_on_is_left_to_the_true_body(tekla, monkeypatch):
    """Reading the uncut operands runs in a watched child (compiler.watch): an element it
    stalls on is left out (the kernel meshes its true body, watched too), the others are read
    as before, and the compile's shapes hold every element."""
    import time

    from bimclimb.compiler import solids

    model, cls = tekla
    cut = [e for e in cls.frames if (b := _body(model, e)) is not None and first_operand(b)[1] > 0]
    sample = cut[::12]
    victim = sample[len(sample) // 2]
    read = solids._OperandReader.__call__

    def stalling(self, product):
        if product.id() == victim.step_id:
            while True:
                time.sleep(0.05)
        return read(self, product)

    monkeypatch.setattr(solids._OperandReader, "__call__", stalling)
    shapes, issues = obstacle_shapes(model.file, sample, model.unit_scale, timeout=1.0)
    assert set(shapes) == {e.guid for e in sample} - {victim.guid}
    assert {i.guid for i in issues} == set(shapes)
    everything, warnings = element_shapes(model.file, sample, model.unit_scale, enclosing={e.guid for e in sample},
                                          timeout=1.0)
    assert set(everything) == {e.guid for e in sample}
    assert isinstance(everything[victim.guid], Mesh)  # its true (cut) body, from the kernel
    assert victim.guid not in {w.guid for w in warnings}
