"""Feed-forward friction compensation from the reference velocity (docs/theory.md §6).

With ``--friction-compensation F`` (0 <= F <= 1) the generated law adds, per joint,

    tau_c = F (B qd_r + Tc(sat(qd_r / v_s))),   Tc(s) = Tc+ s for s >= 0, -Tc- s for s < 0,

with the joint's link-side friction of the robot file (``model.Joint.friction``: viscous B, Coulomb
(Tc+, Tc-), Tc+ >= 0 >= Tc-) and the smooth saturation ``sat(x) = y (3 - y^2) / 2``, ``y`` = x
clamped to [-1, 1]: odd, continuously differentiable, exactly ±1 once |qd_r| >= v_s.

Why the reference velocity: tau_c is then a known function of time, a feed-forward that takes a
known part out of the disturbance d_tau of eq. (1) (the plant's friction); the closed loop
M sdot + (C + r I) s = d_tau - tau_c keeps its form, so the H-infinity certificate and the gains
are unchanged. The same term on the measured qd is a feedback through the steep Coulomb step,
which encoder noise and every reversal near standstill switch in full. Notes §6 measured naive
full compensation (Fc tanh on qd_r or on the measured qd) worse than none: 1e-2 rad and
stick-slip hunting with 10 to 11 break-aways. Hence F: partial (under-)compensation, the option
docs/theory.md §6 leaves open, since the plant's friction is never known exactly.

v_s is the joint's ``stribeck_velocity`` where the robot file gives one, else ``--friction-velocity``,
else :data:`DEFAULT_VELOCITY`. The NumPy formula here (:meth:`FrictionCompensation.torque`) is the
reference; ``lawgraph`` builds the same law as a graph for the C.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..robot.model import Robot
from ..util.errors import HinfgenError

#: v_s (rad/s or m/s) of a joint whose robot file gives no stribeck_velocity.
DEFAULT_VELOCITY = 0.01


def smooth_sign(x) -> np.ndarray:
    """``sat(x) = y (3 - y^2) / 2`` with ``y = clip(x, -1, 1)``."""
    y = np.clip(np.asarray(x, dtype=float), -1.0, 1.0)
    return y * (3.0 - y * y) / 2.0


@dataclasses.dataclass(frozen=True)
class FrictionCompensation:
    """The per-joint constants of tau_c (module docstring): ``fraction`` F and, link side, the viscous
    coefficient, (Tc+, Tc-) and v_s of each joint."""

    fraction: float
    viscous: tuple[float, ...]
    coulomb: tuple[tuple[float, float], ...]
    velocity: tuple[float, ...]

    @classmethod
    def from_robot(cls, robot: Robot, fraction: float, velocity: float | None = None) -> "FrictionCompensation | None":
        """The compensation of ``robot``'s friction, or ``None`` when there is nothing to add
        (F = 0, or no joint with viscous or Coulomb friction). ``velocity`` is v_s for the joints
        whose robot file gives no stribeck_velocity (default :data:`DEFAULT_VELOCITY`)."""
        if not (isinstance(fraction, (int, float)) and math.isfinite(fraction) and 0.0 <= fraction <= 1.0):
            raise HinfgenError(f"--friction-compensation must be a fraction F with 0 <= F <= 1, got {fraction!r}")
        if velocity is not None and not (math.isfinite(velocity) and velocity > 0):
            raise HinfgenError(f"--friction-velocity must be a positive velocity (rad/s or m/s), got {velocity!r}")
        default = DEFAULT_VELOCITY if velocity is None else float(velocity)
        frictions = [j.friction for j in robot.joints]
        if fraction == 0.0 or all(f.viscous == 0.0 and f.coulomb == (0.0, 0.0) for f in frictions):
            return None
        return cls(
            float(fraction),
            tuple(float(f.viscous) for f in frictions),
            tuple((float(f.coulomb[0]), float(f.coulomb[1])) for f in frictions),
            tuple(float(f.stribeck_velocity) if f.stribeck_velocity else default for f in frictions),
        )

    def torque(self, qdr) -> np.ndarray:
        """tau_c at the reference velocity ``qdr``."""
        qdr = np.asarray(qdr, dtype=float)
        s = smooth_sign(qdr / np.array(self.velocity))
        plus, minus = (np.array(c) for c in zip(*self.coulomb))
        return self.fraction * (np.array(self.viscous) * qdr + np.where(s >= 0, plus * s, -minus * s))

    def to_dict(self) -> dict:
        return {
            "fraction": self.fraction,
            "viscous": list(self.viscous),
            "coulomb": [list(c) for c in self.coulomb],
            "velocity": list(self.velocity),
        }
