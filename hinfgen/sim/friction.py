"""The plant's joint friction and actuator dead zone (docs/theory.md §6; the paper's section 5).

Friction is never part of the controller's M, C, G: the paper neglects it in the
design and treats it as part of the disturbance d_tau of eq. (6) ("friction terms in
equation (6) have been neglected, and included as model uncertainty"). The plant feels,
per joint (link side, N m or N):

* viscous friction ``-Fv q̇``;
* asymmetric Coulomb friction ``-Tc+`` while moving forwards and ``+|Tc-|`` while
  moving backwards;
* static friction (Karnopp stick-slip): a joint at rest stays stuck as long as the
  torque needed to hold it is at most ``Fs``, and breaks away when it is more. With a
  Stribeck velocity ``vs`` the kinetic friction falls continuously from ``Fs`` at rest
  to the Coulomb level, ``Fc + (Fs - Fc) exp(-(q̇/vs)^2)``; without it, it drops to
  ``Fc`` at once;
* an actuator input dead zone of width ``w``: the drive turns a command ``u`` into
  ``sign(u) max(|u| - w, 0)`` (section 5: "a dead zone because of friction in the
  actuators", whose control signals "increase until their respective actuators leave
  their dead zones").

:class:`Friction` holds the per-joint values; :func:`friction_model` builds it from
the robot file's ``friction:`` data (``'robot'``) or from the assumed presets
(fractions of the torque limits). ``plant.Integrator`` does the stick-slip logic.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..robot.model import Robot
from ..util.errors import HinfgenError, shown

__all__ = ["Friction", "FRICTION_KINDS", "FRICTION_FRACTIONS", "friction_model", "from_robot"]

#: ``--friction`` choices: no friction, the two assumed presets, the robot file's own data.
FRICTION_KINDS = ("none", "viscous", "coulomb", "robot")
#: Preset friction as fractions of each joint's torque limit (Fc, Fs, Fv per rad/s).
FRICTION_FRACTIONS = {"coulomb": 0.02, "static": 0.03, "viscous": 0.01}
#: Fallback limits when the robot file gives no torque limits (N m).
FRICTION_FALLBACK_LIMIT = 50.0
#: Below this many Stribeck velocities the Stribeck term is re-evaluated every sub-step.
STRIBECK_RANGE = 3.0


def _vector(value, name: str, n: int | None = None) -> np.ndarray:
    out = np.array(value, dtype=float).reshape(-1)
    if not np.all(np.isfinite(out)) or np.any(out < 0):
        raise HinfgenError(f"friction {name} must be finite and >= 0, got {out.tolist()}")
    if n is not None and out.shape != (n,):
        raise HinfgenError(
            "friction coulomb, static, viscous, stribeck_velocity and dead_zone need one value per joint"
        )
    out.setflags(write=False)
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class Friction:
    """Per-joint plant friction: ``coulomb`` Tc+ (forwards), ``coulomb_negative`` |Tc-| (backwards,
    default Tc+), ``static`` Fs >= both, ``viscous`` Fv, ``stribeck_velocity`` (0: none) and the
    actuator ``dead_zone`` width; ``v_stick`` is the Karnopp stick band (rad/s or m/s). ``robot_file``:
    the values are a robot file's (a plant that cannot hold all of them may approximate them, saying so)."""

    coulomb: np.ndarray
    static: np.ndarray
    viscous: np.ndarray
    v_stick: float = 1e-4
    coulomb_negative: np.ndarray | None = None
    stribeck_velocity: np.ndarray | None = None
    dead_zone: np.ndarray | None = None
    source: str = "given"  # where the values come from (``friction_model``: the preset or the robot file)
    robot_file: bool = False  # the robot file's data (``from_robot``), not a friction model asked for as such

    def __post_init__(self):
        coulomb = _vector(self.coulomb, "coulomb")
        n = coulomb.shape[0]
        object.__setattr__(self, "coulomb", coulomb)
        for name in ("static", "viscous"):
            object.__setattr__(self, name, _vector(getattr(self, name), name, n))
        defaults = {"coulomb_negative": coulomb, "stribeck_velocity": np.zeros(n), "dead_zone": np.zeros(n)}
        for name, default in defaults.items():
            value = getattr(self, name)
            object.__setattr__(self, name, _vector(default if value is None else value, name, n))
        if np.any(self.static < np.maximum(self.coulomb, self.coulomb_negative)):
            raise HinfgenError(
                f"static friction {self.static.tolist()} must be >= Coulomb friction "
                f"{np.maximum(self.coulomb, self.coulomb_negative).tolist()}"
            )
        if not (self.v_stick > 0 and math.isfinite(self.v_stick)):
            raise HinfgenError(f"friction v_stick must be a positive velocity, got {shown(self.v_stick)}")

    @property
    def n(self) -> int:
        return self.coulomb.shape[0]

    @property
    def dry(self) -> np.ndarray:
        """Joints with Coulomb or static friction (they need the stick/slip logic)."""
        return (self.coulomb > 0) | (self.coulomb_negative > 0) | (self.static > 0)

    @property
    def has_dead_zone(self) -> bool:
        return bool(np.any(self.dead_zone > 0))

    def kinetic(self, signs: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coulomb (+ Stribeck) torque on joints moving in direction ``signs`` (0: stuck, no torque).

        ``-sign (Fc_dir + (Fs - Fc_dir) exp(-(q̇/vs)^2))`` with ``Fc_dir`` = Tc+ or |Tc-|."""
        level = np.where(signs > 0, self.coulomb, self.coulomb_negative)
        stribeck = self.stribeck_velocity > 0
        if stribeck.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                decay = np.where(stribeck, np.exp(-((qd / np.where(stribeck, self.stribeck_velocity, 1.0)) ** 2)), 0.0)
            level = level + (self.static - level) * decay
        return -level * signs

    def stribeck_slow(self, signs: np.ndarray, qd: np.ndarray) -> bool:
        """True when a moving joint is slow enough for its Stribeck term to change within a sample."""
        stribeck = (self.stribeck_velocity > 0) & (signs != 0)
        return bool(np.any(stribeck & (np.abs(qd) < STRIBECK_RANGE * self.stribeck_velocity)))

    def actuator(self, command: np.ndarray) -> np.ndarray:
        """The torque the drives deliver for ``command``: ``sign(u) max(|u| - w, 0)`` (dead zone w)."""
        command = np.asarray(command, dtype=float)
        return np.sign(command) * np.maximum(np.abs(command) - self.dead_zone, 0.0)

    def to_dict(self) -> dict:
        return {
            "coulomb": self.coulomb.tolist(),
            "coulomb_negative": self.coulomb_negative.tolist(),
            "static": self.static.tolist(),
            "viscous": self.viscous.tolist(),
            "stribeck_velocity": self.stribeck_velocity.tolist(),
            "dead_zone": self.dead_zone.tolist(),
            "v_stick": self.v_stick,
            "source": self.source,
        }

    def describe(self) -> str:
        """One line for summaries (link side, N m and rad/s for a revolute joint)."""

        def r(v):
            return np.round(v, 4).tolist()

        text = (
            f"friction ({self.source}) Tc+ = {r(self.coulomb)}, Tc- = {r(-self.coulomb_negative)}, "
            f"Fs = {r(self.static)} N m, Fv = {r(self.viscous)} N m s/rad"
        )
        if np.any(self.stribeck_velocity > 0):
            text += f", Stribeck velocity {r(self.stribeck_velocity)} rad/s"
        else:
            text += f" (Karnopp, band {self.v_stick:g} rad/s)"
        if self.has_dead_zone:
            text += f"; actuator dead zone {r(self.dead_zone)} N m"
        return text


def from_robot(robot: Robot, scale: float = 1.0, v_stick: float = 1e-4) -> Friction:
    """The robot file's per-joint ``friction:`` (``model.Friction``), every value times ``scale``.

    A joint without ``static`` gets Karnopp stiction at its larger Coulomb level."""
    rows = [j.friction for j in robot.joints]
    coulomb = np.array([f.coulomb[0] for f in rows])
    negative = np.array([-f.coulomb[1] for f in rows])
    static = np.array([max(f.coulomb[0], -f.coulomb[1]) if f.static is None else f.static for f in rows])
    stribeck = np.array([f.stribeck_velocity or 0.0 for f in rows])
    return Friction(
        coulomb=scale * coulomb,
        static=scale * static,
        viscous=scale * np.array([f.viscous for f in rows]),
        v_stick=v_stick,
        coulomb_negative=scale * negative,
        stribeck_velocity=stribeck,
        dead_zone=scale * np.array([f.dead_zone for f in rows]),
        source=f"robot file of {robot.name}" + (f", x {scale:g}" if scale != 1 else ""),
        robot_file=True,
    )


def friction_model(robot: Robot, kind: str, scale: float = 1.0, v_stick: float = 1e-4) -> Friction | None:
    """``'none'`` → None, ``'viscous'`` → ``Fv`` only, ``'coulomb'`` → Karnopp ``Fc, Fs, Fv``,
    ``'robot'`` → the robot file's per-joint friction and dead zones (:func:`from_robot`).

    The presets are ``scale`` times 2 % (``Fc``), 3 % (``Fs``) and 1 % per rad/s
    (``Fv``) of each joint's torque limit (planar2: ``Fc = (1.2, 0.6)`` N m,
    close to docs/theory.md §6's ``(0.8, 0.4)``). All of it is assumed: no friction
    was identified for the RM-10.
    """
    if kind in (None, "none"):
        return None
    if kind not in FRICTION_KINDS:
        raise HinfgenError(f"friction must be one of {', '.join(FRICTION_KINDS)}, got {kind!r}")
    if not (scale >= 0 and math.isfinite(scale)):
        raise HinfgenError(f"the friction scale must be >= 0, got {shown(scale)}")
    if kind == "robot":
        if all(j.friction.is_zero for j in robot.joints):
            raise HinfgenError(
                f"--friction robot: the robot file of {robot.name} gives no friction (add "
                "friction: {viscous, coulomb, static, stribeck_velocity, dead_zone} to its links)"
            )
        return from_robot(robot, scale, v_stick)
    limits = robot.torque_limits
    if limits is None:
        limits = np.full(robot.ndof, FRICTION_FALLBACK_LIMIT)
    f = {k: scale * v * limits for k, v in FRICTION_FRACTIONS.items()}
    if kind == "viscous":
        f["coulomb"] = f["static"] = np.zeros(robot.ndof)
    return Friction(
        f["coulomb"],
        f["static"],
        f["viscous"],
        v_stick=v_stick,
        source=f"preset {kind}" + (f", x {scale:g}" if scale != 1 else ""),
    )
