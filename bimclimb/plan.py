"""A climbing plan: the ordered footholds a path planner chose on the map's walls.

A minimal, versioned format (``schema_version`` 1.x), read by the viewer's ``--plan`` overlay::

    {"schema_version": "1.0.0",
     "footholds": [{"id": 0, "wall_id": 3, "T_world_foothold": [[...] x4]}, ...]}

``T_world_foothold`` is a 4x4 row-major transform (``T_a_b`` maps frame b to frame a, see
``../shared/docs/conventions.md``); by convention its z axis is the wall's climbable normal.
Footholds are stepped on in list order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .errors import MapFormatError, validation_message

PLAN_SCHEMA_VERSION = "1.0.0"

Matrix4 = Annotated[
    list[Annotated[list[float], Field(min_length=4, max_length=4)]],
    Field(min_length=4, max_length=4, description="4x4 homogeneous transform, row-major"),
]


class Foothold(BaseModel):
    """One foothold: where a suction foot is placed, on which wall."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: int
    wall_id: int | None = Field(None, description="id of the map wall it stands on (None: not on a wall)")
    T_world_foothold: Matrix4


class Plan(BaseModel):
    """An ordered list of footholds."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    schema_version: Literal["1.0.0"] = PLAN_SCHEMA_VERSION
    footholds: list[Foothold]


def read_plan(path: str | Path) -> Plan:
    """Read and validate a plan file; errors are one line naming the file and the field."""
    from .io import read_json

    path = Path(path)
    data = read_json(path)
    if not isinstance(data, dict):
        raise MapFormatError(f"{path}: not a plan (top level is not an object)")
    version = data.get("schema_version")
    if not isinstance(version, str):
        raise MapFormatError(f"{path}: schema_version missing")
    if version.split(".")[0] != PLAN_SCHEMA_VERSION.split(".")[0]:
        raise MapFormatError(f"{path}: plan schema_version {version} is not readable (reads 1.x)")
    data = {**data, "schema_version": PLAN_SCHEMA_VERSION}
    try:
        return Plan.model_validate(data)
    except ValidationError as exc:
        raise MapFormatError(f"{path}: {validation_message(exc)}") from None
