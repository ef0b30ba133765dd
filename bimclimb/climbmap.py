"""The climbing map format: pydantic models, versioned (``schema_version``).

``schemas/climbing-map.schema.json`` is generated from :class:`ClimbingMap` (``make schema``;
a test fails when it is stale).  Every length is in metres, every transform a 4x4 row-major
nested list with ``T_a_b`` mapping frame b to frame a (see ``../shared/docs/conventions.md``).

Compatibility: a reader accepts any map of the same major version; a newer minor version may
carry fields this version does not know, which are dropped with a warning.  A newer major
version is refused.
"""

from __future__ import annotations

import json
import re
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field

from . import versioning
from .errors import MapFormatError
from .formats import FormatModel, Matrix4, Vec3

SCHEMA_VERSION = "1.1.0"
#: largest |coordinate| (m) a map may hold: a building is never 100,000 km from its
#: project origin, and squares of larger numbers head for overflow in float64
MAX_COORDINATE = 1e8


def _compact(value: Any) -> str:
    return json.dumps(value, separators=(", ", ": "), ensure_ascii=False)


# orjson writes what _compact writes but for its separators (",", ":") and floats below 1e-4
# (0.00001 for 1e-05, 1.5e-7 for 1.5e-07), which the patterns below give back Python's repr
# of; a string those fixes could touch goes in as a placeholder (control characters, which no
# placeholder-free text then holds) and comes out as the stdlib's text of it
_UNSAFE_TEXT = re.compile(r'[\x00-\x1f",:\\]|e-|0\.0000')
_PLACEHOLDER_TEXT = re.compile(r'"\\u0001(\d+)\\u0001"')
_JSON_ESCAPED = re.compile(r'[\x00-\x1f"\\]')  # what json.dumps(ensure_ascii=False) escapes
_ORJSON_SMALL = re.compile(rb"0\.0000\d+")  # (a literal start: the regex engine skips ahead)
_ORJSON_EXPONENT = re.compile(rb"e-(\d)(?!\d)")


def _python_float(m: "re.Match[bytes]") -> bytes:
    before = m.string[m.start() - 1:m.start()]
    if before.isdigit() or before == b".":  # the tail of a longer number (10.00001)
        return m.group()
    return repr(float(m.group())).encode()  # a sign before it stays


def _compact_many(entries: list[dict[str, Any]]) -> list[str]:
    """``[_compact(e) for e in entries]``, the same text, through orjson (several times
    faster).  Only top-level strings are checked: the nested hull and cylinder models hold
    numbers only (a test keeps that true).  Every entry is encoded into one text and fixed
    there; a string the fixes could touch (e.g. Revit's ``Family:Type`` names) goes in as a
    placeholder and comes back, line by line, as the stdlib's text of it."""
    try:
        import orjson
    except ImportError:  # a declared dependency; the stdlib encoder gives the same text
        return [_compact(e) for e in entries]
    out: list[str | None] = [None] * len(entries)
    fast: list[int] = []
    blobs: list[bytes] = []
    aside: dict[int, list[str]] = {}  # entry -> the stdlib's text of each placeholder's string
    unsafe = _UNSAFE_TEXT.search
    escaped = _JSON_ESCAPED.search
    # the entries holding a string to set aside: one search over each key's strings first
    # (joined by spaces: no pattern matches across one)
    marked: set[int] = set()
    for key in {k for k, v in entries[0].items() if type(v) is str or v is None} if entries else ():
        column = [e.get(key) for e in entries]
        if unsafe(" ".join(v for v in column if type(v) is str)):
            marked.update(i for i, v in enumerate(column) if type(v) is str and unsafe(v))
    keys = entries[0].keys() if entries else None
    dumps = orjson.dumps
    for i, e in enumerate(entries):
        if i in marked or (i and e.keys() != keys):
            e = dict(e)
            texts = []
            for k, v in e.items():
                if type(v) is str and unsafe(v):
                    # control characters, which no placeholder-free text then holds
                    e[k] = f"\x01{len(texts)}\x01"
                    # the stdlib's text of a string it escapes nothing of: the string quoted
                    texts.append(json.dumps(v, ensure_ascii=False) if escaped(v) else f'"{v}"')
            if texts:
                aside[i] = texts
        try:
            blobs.append(dumps(e))
            fast.append(i)
        except TypeError:  # e.g. an integer beyond 64 bits
            aside.pop(i, None)
            out[i] = _compact(entries[i])
    if blobs:
        text = b"\n".join(blobs)
        small, exponent = b"0.0000" in text, b"e-" in text  # (on the shorter text: the same answer)
        text = text.replace(b",", b", ").replace(b":", b": ")
        if small:
            text = _ORJSON_SMALL.sub(_python_float, text)
        if exponent:
            text = _ORJSON_EXPONENT.sub(rb"e-0\1", text)
        for i, line in zip(fast, text.decode("utf-8").split("\n")):
            texts = aside.get(i)
            # one pass over the line (a string put back is not searched again)
            out[i] = _PLACEHOLDER_TEXT.sub(lambda m: texts[int(m.group(1))], line) if texts else line
    return out  # type: ignore[return-value]

_Model = FormatModel  # a map holds finite numbers only (NaN / Infinity are refused)


class MapConversion(_Model):
    """``IfcMapConversion`` of the model, recorded as it is and never applied."""

    eastings: float
    northings: float
    orthogonal_height: float
    x_axis_abscissa: float | None = None
    x_axis_ordinate: float | None = None
    scale: float | None = None
    target_crs: str | None = Field(None, description="name of the IfcProjectedCRS")


class Source(_Model):
    """Where the map came from."""

    file: str = Field(description="the IFC file's name (no directories, so maps compare across machines)")
    sha256: str
    schema_: str = Field(alias="schema", description="IFC schema identifier, e.g. IFC4")
    application: str | None = Field(None, description="authoring application from the file header / IfcApplication")
    length_unit_scale: float = Field(description="file length unit x scale = metres")
    map_conversion: MapConversion | None = None
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True, allow_inf_nan=False)


class Wall(_Model):
    """A climbable wall ω (eq. 4): a convex polygon and the normal of its climbable side."""

    id: int = Field(description="index in `walls`")
    guid: str = Field(description="GlobalId of the panel (or curtain wall) it comes from")
    part: int = Field(0, description="convex part of the panel's face (a concave face is split)")
    name: str | None = None
    ifc_class: str
    curtain_wall: str | None = Field(None, description="GlobalId of the curtain wall (or window) the panel belongs to")
    storey: str | None = Field(None, description="name of the building storey")
    polygon: list[Vec3] = Field(min_length=3, description="vertices, counter-clockwise about `normal`")
    normal: Vec3 = Field(description="unit normal of the climbable side")
    area: float = Field(description="m^2")
    thickness: float | None = Field(None, description="distance between the panel's two large faces (m)")
    side: Literal["marker", "exterior"] = Field(description="why this face: it carries a marker, or it faces away from the building")
    marker_ids: list[int] = Field(default_factory=list, description="ids of the markers on this wall")


class Marker(_Model):
    """An ArUco marker α (eq. 5)."""

    id: int = Field(ge=0, description="ArUco id, unique within its dictionary")
    dictionary: str = Field(description="OpenCV predefined dictionary name, e.g. DICT_4X4_50")
    size: float = Field(gt=0, description="side of the black square (m)")
    wall_id: int = Field(description="id of the host wall")
    guid: str
    name: str | None = None
    ifc_class: str
    storey: str | None = None
    corners: list[Vec3] = Field(min_length=4, max_length=4, description="TL, TR, BR, BL of the visible face, world (m)")
    T_world_marker: Matrix4
    fit_residual: float = Field(description="RMS distance (m) of the corners from the fitted square (eq. 8-13)")


class Hull(_Model):
    """The convex hull of an element: a closed triangle mesh, world coordinates (m)."""

    vertices: list[Vec3] = Field(min_length=4)
    faces: list[Annotated[list[int], Field(min_length=3, max_length=3)]] = Field(
        min_length=4, description="triangles (indices into vertices), counter-clockwise seen from outside: "
        "the right-hand rule gives the outward normal")


class Cylinder(_Model):
    """A cylinder {p0, p1, radius} of a decomposition."""

    p0: Vec3
    p1: Vec3
    radius: float = Field(ge=0)


class Frame(_Model):
    """A frame or enveloped obstacle ς (eq. 6): the cylinder {p0, p1, radius}, with the
    element's convex hull and, where one cylinder fits it badly, several cylinders whose
    union encloses it (added in 1.1.0)."""

    id: int
    guid: str
    name: str | None = None
    ifc_class: str
    kind: Literal["frame", "envelope"]
    storey: str | None = None
    p0: Vec3
    p1: Vec3
    radius: float = Field(ge=0)
    exact: bool = Field(description="the element is a straight prism and the cylinder is its exact minimum")
    hull: Hull | None = Field(None, description="convex hull of the element (1.1.0; None in 1.0 maps)")
    cylinders: list[Cylinder] | None = Field(
        None, description="cylinders whose union encloses the element, given when the single cylinder's volume is "
        "more than twice the hull's (None when the single cylinder is good enough)")


class ClimbingMap(_Model):
    """The environment map M = {ω, α, ς} (seed 000, eq. 3)."""

    schema_version: str = Field(SCHEMA_VERSION, pattern=r"^\d+\.\d+\.\d+$")
    units: Literal["m"] = "m"
    frame: Literal["world"] = Field("world", description="every coordinate is in the IFC project frame, Z up")
    source: Source
    walls: list[Wall]
    markers: list[Marker]
    frames: list[Frame]

    def to_json(self) -> str:
        """Deterministic JSON text (same map, same bytes): one wall, marker or frame per line,
        so two maps of one building diff line by line."""
        head = self.model_dump(mode="json", by_alias=True, exclude={"walls", "markers", "frames"})
        lines = ["{"]
        lines.extend(f" {json.dumps(key)}: {_compact(value)}," for key, value in head.items())
        groups = [("walls", self.walls), ("markers", self.markers), ("frames", self.frames)]
        for k, (key, entries) in enumerate(groups):
            comma = "," if k < len(groups) - 1 else ""
            if not entries:
                lines.append(f" {json.dumps(key)}: []{comma}")
                continue
            # walls, markers and frames hold JSON types (no aliases) and, in frames, the
            # nested hull / cylinder models: their field dicts serialise in field order
            text = _compact_many([e.__dict__ if key != "frames" else _frame_dict(e) for e in entries])
            lines.append(f" {json.dumps(key)}: [")
            lines.extend(f"  {t}," for t in text[:-1])
            lines.append(f"  {text[-1]}")
            lines.append(f" ]{comma}")
        lines.append("}")
        return "\n".join(lines) + "\n"


def _frame_dict(f: "Frame") -> dict[str, Any]:
    d = dict(f.__dict__)
    hull = d.get("hull")
    if hull is not None:
        d["hull"] = hull.__dict__
    cyls = d.get("cylinders")
    if cyls is not None:
        d["cylinders"] = [c.__dict__ for c in cyls]
    return d


def json_schema() -> dict[str, Any]:
    return versioning.json_schema(ClimbingMap, "climbing-map")


def json_schema_text() -> str:
    return versioning.json_schema_text(ClimbingMap, "climbing-map")


def load_map_data(data: Any, origin: str = "<map>", check: bool = True) -> ClimbingMap:
    """Validate parsed JSON as a map; errors name ``origin`` and the field path at fault
    (schema versions: :mod:`bimclimb.versioning`).

    With ``check`` (the default) the map must also pass the geometric and cross-reference
    checks of ``bimclimb validate`` (:func:`bimclimb.validate.check_map`): the first error
    found is the :class:`MapFormatError`."""
    model = versioning.load_versioned(data, ClimbingMap, origin, kind="climbing map", older_hint="recompile the map")
    if check:
        from .validate import check_map  # validate builds on this module

        result = check_map(model)
        if result.errors:
            more = f" (and {len(result.errors) - 1} more: bimclimb validate lists them)" if len(result.errors) > 1 else ""
            raise MapFormatError(f"{origin}: {result.errors[0]}{more}")
    return model
