"""The map's JSON text through orjson is the stdlib encoder's text, byte for byte (the
format promises the same bytes for the same map, whichever encoder wrote them)."""

from __future__ import annotations

import json
import random
import typing

import pytest

from bimclimb import climbmap
from bimclimb.compiler.pipeline import compile_model
from conftest import SAMPLES


def stdlib(value) -> str:
    return json.dumps(value, separators=(", ", ": "), ensure_ascii=False)


def _float(rng: random.Random) -> float:
    v = rng.choice([-1, 1]) * rng.random() * 10 ** rng.randint(-11, 17)
    return rng.choice([v, round(v, 10), round(v, 3), float(int(v)), 0.0, -0.0, 1e-05, 1e-10, 1e16, 1e15,
                       10.00001, -0.00001234, 100.0000123, -3.5e-07, 2.0000000001])


TEXTS = ["plain", "Level 1", "Façade — Süd", "a, b", "k: v", 'say "hi"', "back\\slash", "line\nbreak", "tab\t",
         "e-5", "x0.00001", "1e-07", "\u2028", "日本語", "", "2L0ATg5XLJOOoudDcAJx40", "j5-KeDB", "\x7f",
         # what a placeholder looks like, raw and escaped: put back once, never searched again
         "\x010\x01", "\x011\x01", '"\\u00011\\u0001"', "Rectangular Mullion:50 x 150mm", "a:b,c:d"]


@pytest.mark.parametrize("seed", range(5))
def test_random_entries_match_the_stdlib_encoder(seed):
    rng = random.Random(seed)
    entries = []
    for _ in range(300):
        entries.append({
            "id": rng.randint(-10**6, 10**18),
            "guid": rng.choice(TEXTS),
            "name": rng.choice(TEXTS + [None]),
            "exact": rng.choice([True, False]),
            "p0": [_float(rng) for _ in range(3)],
            "hull": {"vertices": [[_float(rng) for _ in range(3)] for _ in range(rng.randint(0, 5))],
                     "faces": [[rng.randint(0, 9) for _ in range(3)]]},
            "cylinders": rng.choice([None, [{"p0": [_float(rng)] * 3, "radius": _float(rng)}]]),
            "big": rng.choice([1] * 9 + [2**70]),  # beyond 64 bits: orjson refuses, the stdlib writes it
        })
    assert climbmap._compact_many(entries) == [stdlib(e) for e in entries]


def test_compiled_maps_match_the_stdlib_encoder():
    for name in ("facade_ifc4_mm.ifc", "table1_10.ifc"):
        m = compile_model(SAMPLES / name, allow_empty=True).map
        text = m.to_json()
        lines = text.splitlines()
        for key, entries in (("walls", m.walls), ("markers", m.markers), ("frames", m.frames)):
            want = [stdlib(e.__dict__ if key != "frames" else climbmap._frame_dict(e)) for e in entries]
            at = lines.index(f' "{key}": [')
            got = [ln.strip().rstrip(",") for ln in lines[at + 1:at + 1 + len(entries)]]
            assert got == want
        assert json.loads(text) == json.loads(m.model_dump_json(by_alias=True))


def test_nested_models_hold_no_text():
    """orjson's text is checked for unsafe strings at the top level of an entry only: the
    nested models must stay numeric."""
    for model in (climbmap.Hull, climbmap.Cylinder):
        for name, field in model.model_fields.items():
            assert "str" not in repr(field.annotation), (model.__name__, name)
    assert typing.get_type_hints(climbmap.Cylinder)["radius"] is float
