"""The robot description file (``robots/w-climbot.yaml``): pydantic models, versioned.

Lengths in metres, joint limits in degrees in the file (radians through :attr:`RobotModel.lower`
/ :attr:`RobotModel.upper`).  Frames: see ``docs/formats-robot.md``.  A missing key or an
impossible dimension is one line naming the key (:class:`bimclimb.errors.RobotError`).
"""

from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from ..errors import RobotError
from ..formats import FormatModel, Matrix4, Vec3
from ..versioning import load_versioned

ROBOT_SCHEMA_VERSION = "1.1.0"
DEFAULT_ROBOT = Path(__file__).parent / "data" / "w-climbot.yaml"

Positive = Annotated[float, Field(gt=0)]
_Model = FormatModel


class Kinematics(_Model):
    d_a: Positive = Field(description="module A cup centre to the joint-2 axis, along A's normal (m)")
    l_2: Positive = Field(description="joint-2 axis to joint-3 axis (m)")
    l_3: Positive = Field(description="joint-3 axis to joint-4 axis (m)")
    d_b: Positive = Field(description="joint-4 axis to module B cup centre (m)")


class Joint(_Model):
    name: str
    type: Literal["I", "T"] = Field(description="I: about a module normal; T: pitch")
    lower: float = Field(ge=-360, le=360, description="degrees")
    upper: float = Field(ge=-360, le=360, description="degrees")

    @model_validator(mode="after")
    def _order(self):
        if not self.lower < self.upper:
            raise ValueError(f"lower ({self.lower}) must be below upper ({self.upper})")
        return self


class SuctionModule(_Model):
    cup_radius: Positive = Field(description="radius of the suction cup's sealing lip (m)")
    footprint_radius: Positive = Field(description="radius of the module's outline on the glass (m)")
    height: Positive = Field(description="module body height above the glass (m)")
    T_camera_end: Matrix4 = Field(description="hand-eye: end (module) frame to its camera frame")

    @model_validator(mode="after")
    def _sizes(self):
        if self.footprint_radius < self.cup_radius:
            raise ValueError("footprint_radius must be at least cup_radius")
        T = np.asarray(self.T_camera_end, float)
        R = T[:3, :3]
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or abs(np.linalg.det(R) - 1) > 1e-6 or np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-9:
            raise ValueError("T_camera_end is not a rigid transform")
        return self


class Modules(_Model):
    A: SuctionModule
    B: SuctionModule


class Capsule(_Model):
    link: int = Field(ge=1, le=4, description="trunk link 1..4 whose frame p0, p1 are in")
    p0: Vec3
    p1: Vec3
    radius: Positive


class Planning(_Model):
    pre_suction_offset: Positive = Field(description="§6.1 safe distance of the pre-suction point off the wall (m)")
    clearance: float = Field(ge=0, description="distance kept from frames, obstacles and walls (m)")
    edge_margin: float = Field(ge=0, description="cup lip kept this far inside the glass edge (m)")
    reach_margin: float = Field(0.03, ge=0, description=(
        "kept from the arm's full stretch when the planner chooses a step (m, 1.1): a foothold corrected "
        "from a base that is a few centimetres off (eq. 17) is still within reach"))


class RobotModel(_Model):
    """A biped climber I-T-T-T-I between suction modules A and B."""

    schema_version: str = Field(ROBOT_SCHEMA_VERSION, pattern=r"^1\.\d+\.\d+$")
    name: str
    chain: Literal["I-T-T-T-I"]
    kinematics: Kinematics
    joints: list[Joint] = Field(min_length=5, max_length=5)
    modules: Modules
    capsules: list[Capsule] = Field(min_length=1)
    planning: Planning

    model_config = ConfigDict(extra="forbid", frozen=True, ignored_types=(cached_property,))

    @model_validator(mode="after")
    def _consistent(self):
        types = "-".join(j.type for j in self.joints)
        if types != self.chain:
            raise ValueError(f"joint types {types} do not match chain {self.chain}")
        for k, m in (("A", self.modules.A), ("B", self.modules.B)):
            d = self.kinematics.d_a if k == "A" else self.kinematics.d_b
            if m.height >= d:
                raise ValueError(f"modules.{k}.height ({m.height}) must be below the joint axis ({d})")
        return self

    @cached_property
    def lower(self) -> np.ndarray:
        return np.radians([j.lower for j in self.joints])

    @cached_property
    def upper(self) -> np.ndarray:
        return np.radians([j.upper for j in self.joints])

    @property
    def max_stride(self) -> float:
        """Longest cup-to-cup distance on one plane (arm fully stretched, ignoring limits)."""
        k = self.kinematics
        reach = k.l_2 + k.l_3
        return math.sqrt(max(reach**2 - (k.d_b - k.d_a) ** 2, 0.0))


def robot_from_data(data, origin: str = "<robot>") -> RobotModel:
    """Validate parsed YAML as a robot description (versions: :mod:`bimclimb.versioning`)."""
    return load_versioned(data, RobotModel, origin, kind="robot description", error=RobotError)


def load_robot(path: str | Path | None = None) -> RobotModel:
    """Read and validate a robot YAML (default: the bundled W-Climbot)."""
    path = Path(path) if path is not None else DEFAULT_ROBOT
    from ..io import read_yaml

    return robot_from_data(read_yaml(path, error=RobotError), str(path))
