"""The frozen description of one controller to generate: robot, design, sample time, precision."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Literal

from .. import __version__
from ..robot.model import Robot

Precision = Literal["double", "float"]
Target = Literal["host", "ds1103", "cortex-m7", "cortex-m4f"]


DESIGN_FIELDS = ("law", "case", "n", "gamma", "rho", "rho_rule", "weights", "a2", "a3", "ku")


def design_fingerprint(design) -> dict:
    """What of a ``gains.Design`` reaches the C (solver timings and the like do not)."""
    data = design.to_dict()
    return {key: data[key] for key in DESIGN_FIELDS}


@dataclasses.dataclass(frozen=True, eq=False)
class ControllerSpec:
    """Everything that determines the generated files, and nothing else (no dates, no paths)."""

    robot: Robot
    design: object  # gains.Design
    dt: float = 1e-3
    precision: Precision = "double"
    target: Target = "host"
    friction_compensation: object = None  # compensation.FrictionCompensation, or None for none
    reference: object = None  # excitation.Fourier the real-time program follows, or None for the quintic
    # design.synthesis.Synthesis: the weights' choice and the sampled-data check, recorded in the header.
    # Not hashed: a function of the robot, the design and dt, which are.
    synthesis: object = None
    motion: object = None  # robot.motion.Motion the real-time program runs, or None for the paper's motion

    @property
    def prefix(self) -> str:
        return self.robot.name

    def to_dict(self) -> dict:
        data = {
            "hinfgen_version": __version__,
            "robot": self.robot.to_dict(),
            "design": design_fingerprint(self.design),
            "dt": self.dt,
            "precision": self.precision,
            "target": self.target,
        }
        if self.friction_compensation is not None:  # absent, not null: F = 0 keeps every hash
            data["friction_compensation"] = self.friction_compensation.to_dict()
        if self.reference is not None:  # absent, not null: without --reference every hash stays
            ref = self.reference
            data["reference"] = {
                "omega_f": float(ref.omega_f),
                "q0": [float(v) for v in ref.q0],
                "a": [[float(v) for v in row] for row in ref.a],
                "b": [[float(v) for v in row] for row in ref.b],
            }
        if self.motion is not None:  # absent, not null: the paper's motion keeps every hash
            data["motion"] = self.motion.to_dict()
        return data

    def digest(self) -> str:
        """SHA-256 over the sorted JSON of the spec: the same inputs always give the same hash."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()
