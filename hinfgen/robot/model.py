"""The validated, frozen robot model that every later stage reads.

A serial chain is a sequence of joints. Joint ``i`` has a fixed homogeneous
transform ``origin`` from the frame of link ``i-1`` (the base for ``i = 0``)
to the joint frame at ``q_i = 0``, and a unit ``axis`` in that joint frame:
a revolute joint rotates about it, a prismatic one translates along it. The
frame of link ``i`` is the joint frame after the motion, so

    T_i(q) = T_{i-1}(q) @ origin_i @ motion(axis_i, q_i).

This is the URDF convention; DH tables are one front end that produces it
(``robotfile.py``), so nothing downstream knows about DH. Link mass, centre of
mass and inertia about the centre of mass are given in the link frame. The
rigid-body equations of motion are those of the paper's eq. (6):
``M(q) qdd + V(q, qd) + G(q) = tau``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Literal

import numpy as np

JointKind = Literal["revolute", "prismatic"]
ModelReduction = Literal["full", "diagonal"]


def _frozen(values, shape) -> np.ndarray:
    array = np.array(values, dtype=float).reshape(shape)
    array.setflags(write=False)
    return array


@dataclasses.dataclass(frozen=True, eq=False)
class Limits:
    """Joint limits; ``None`` where the robot file gives none."""

    position: tuple[float, float] | None = None
    velocity: float | None = None
    torque: float | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class Drive:
    """How a joint is wired to the real-time board (used by the DS1103 target).

    ``encoder_lines``: encoder lines per motor revolution (counted at 4x
    subdivision by the board), ``gear_ratio``: motor revolutions per joint
    revolution (or per metre for a prismatic joint, times 2 pi),
    ``torque_full_scale``: joint torque (N m or N) at the DAC's full scale.
    """

    encoder_lines: float = 4096.0
    gear_ratio: float = 1.0
    torque_full_scale: float = 100.0
    rotor_inertia: float | None = None  # motor side, kg m^2; armature = rotor_inertia * gear_ratio^2


@dataclasses.dataclass(frozen=True, eq=False)
class Friction:
    """Joint friction and actuator dead zone, link side (N m, or N for a prismatic joint).

    Friction is the plant's: it is part of the paper's disturbance d_tau and never
    enters M, C or G. ``coulomb`` is (Tc+, Tc-), the friction torque while the joint
    moves in the positive / negative direction, with Tc+ >= 0 >= Tc- (Corke's
    convention). ``static`` is the break-away magnitude (>= |Tc+|, |Tc-|) and
    ``stribeck_velocity`` the velocity scale of the Stribeck decay; ``None``
    where the file gives none. ``dead_zone`` is the width of the actuator's
    input dead zone: commands of smaller magnitude produce no torque.
    """

    viscous: float = 0.0  # N m s/rad (N s/m)
    coulomb: tuple[float, float] = (0.0, 0.0)
    static: float | None = None
    stribeck_velocity: float | None = None
    dead_zone: float = 0.0

    @property
    def is_zero(self) -> bool:
        return self.viscous == 0.0 and self.coulomb == (0.0, 0.0) and not self.static and self.dead_zone == 0.0


@dataclasses.dataclass(frozen=True, eq=False)
class Joint:
    """One joint and the link it moves (inertial data in the link frame)."""

    name: str
    kind: JointKind
    origin: np.ndarray  # 4x4, parent link frame -> joint frame at q = 0
    axis: np.ndarray  # 3, unit vector in the joint frame
    mass: float
    com: np.ndarray  # 3, centre of mass in the link frame
    inertia: np.ndarray  # 3x3, about the centre of mass, link-frame axes
    limits: Limits = dataclasses.field(default_factory=Limits)
    drive: Drive = dataclasses.field(default_factory=Drive)
    armature: float = 0.0  # link-side drive inertia (kg m^2 or kg), added to M_ii
    friction: Friction = dataclasses.field(default_factory=Friction)

    def __post_init__(self):
        object.__setattr__(self, "origin", _frozen(self.origin, (4, 4)))
        object.__setattr__(self, "axis", _frozen(self.axis, (3,)))
        object.__setattr__(self, "com", _frozen(self.com, (3,)))
        object.__setattr__(self, "inertia", _frozen(self.inertia, (3, 3)))


@dataclasses.dataclass(frozen=True, eq=False)
class Robot:
    """A validated serial manipulator. Build it with ``robotfile.load_robot``."""

    name: str
    joints: tuple[Joint, ...]
    gravity: np.ndarray  # 3, acceleration of gravity in the base frame
    tool: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))
    description: str = ""
    source: str = ""
    model_reduction: ModelReduction = "full"
    warnings: tuple = ()  # Problems the validator found that are not errors

    def __post_init__(self):
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "gravity", _frozen(self.gravity, (3,)))
        object.__setattr__(self, "tool", _frozen(self.tool, (4, 4)))

    @property
    def ndof(self) -> int:
        return len(self.joints)

    def joint_label(self, i: int) -> str:
        """Joint ``i`` (0-based) as users read it: its number 1..n and its name (``joint 3 (wrist_1_joint)``)."""
        return f"joint {i + 1} ({self.joints[i].name})"

    @property
    def masses(self) -> tuple[float, ...]:
        return tuple(j.mass for j in self.joints)

    @property
    def armatures(self) -> tuple[float, ...]:
        return tuple(j.armature for j in self.joints)

    @property
    def torque_limits(self) -> np.ndarray | None:
        """Per-joint torque limits, or None unless every joint gives one."""
        limits = [j.limits.torque for j in self.joints]
        if any(t is None for t in limits):
            return None
        return np.array(limits, dtype=float)

    def with_reduction(self, reduction: ModelReduction) -> "Robot":
        return dataclasses.replace(self, model_reduction=reduction)

    def to_dict(self) -> dict:
        """Plain, JSON-serialisable content of the model (sorted, exact floats)."""

        def joint_dict(j: Joint) -> dict:
            return {
                "name": j.name,
                "kind": j.kind,
                "origin": j.origin.tolist(),
                "axis": j.axis.tolist(),
                "mass": j.mass,
                "com": j.com.tolist(),
                "inertia": j.inertia.tolist(),
                "limits": dataclasses.asdict(j.limits),
                "drive": dataclasses.asdict(j.drive),
                "armature": j.armature,
                "friction": dataclasses.asdict(j.friction),
            }

        return {
            "name": self.name,
            "gravity": self.gravity.tolist(),
            "tool": self.tool.tolist(),
            "model_reduction": self.model_reduction,
            "joints": [joint_dict(j) for j in self.joints],
        }

    def digest(self) -> str:
        """SHA-256 of the model content; the same robot always hashes the same."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()
