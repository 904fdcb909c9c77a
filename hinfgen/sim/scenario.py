"""What is simulated: the laws, the paper's experiment (section 5) and its disturbances and faults.

:class:`Scenario`: the reference (the paper's quintic move at ``PAPER_TRANSITION``, or any
``q0 -> qf``), an end-effector payload and a link-mass mismatch in the plant only (the controller
keeps the nominal model, eq. 6's ``d_τ``), joint friction and actuator dead zones
(``friction.Friction``: viscous, asymmetric Coulomb, Karnopp stiction or Stribeck, docs/theory.md §6),
Gaussian measurement noise (seeded), encoder quantisation, a one-sample computation delay and an
extra joint torque ``d_τ(t)``; :func:`plant_robot` is the robot the plant integrates.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from ..codegen import render as codegen
from ..design.compensation import FrictionCompensation
from ..dynamics import reference
from ..robot.bodies import combine_bodies
from ..robot.model import Robot
from ..util.errors import HinfgenError, shown
from .friction import Friction

LAWS = ("pid", "pd", "ct")


LAW_TITLES = {"pid": "H∞ PID (this paper)", "pd": "H∞ PD (Feng–Postlethwaite)", "ct": "computed torque + PID"}


PAPER_TRANSITION = codegen.PAPER_T


#: Plant back ends: :class:`Plant` ('casadi', 'reference') and ``plant_mujoco.MujocoPlant`` ('mujoco').
PLANTS = ("casadi", "reference", "mujoco")


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """Everything about one experiment except the law: reference, timing, plant, disturbances.

    ``qf = None`` is the paper's final posture (``codegen.PAPER_QF``, first n
    entries, zeros beyond), reached by a quintic from ``q0`` (default 0) in
    ``transition`` s and then held until ``duration``. ``initial_error`` is
    added to the plant's starting posture. ``payload`` (kg) is a point mass
    at the tool flange (``payload_offset`` in the flange frame);
    ``mismatch`` scales every plant link's mass and inertia by ``1 + mismatch``.
    ``noise`` / ``velocity_noise`` are standard deviations of Gaussian
    measurement noise on ``q`` (rad) and ``q̇`` (rad/s), drawn from ``seed``
    (the same sequence for every law); ``quantize`` rounds the measured ``q``
    to the encoder resolution ``2π / (4 · lines · gear)``; ``delay`` applies the
    torque one sample late, ``measurement_delay`` gives the controller the measurement of that many
    samples earlier (the first one before that). ``external(t)`` is an extra joint torque ``d_τ``.
    ``friction`` also carries the actuators' dead zones (applied to the
    controller's torque). ``paper`` marks the paper's section 5 run
    (``hinfgen simulate --paper``): the summary measures its claims (``section5``).
    ``compensation`` is the generated law's feed-forward friction compensation
    (``compensation.FrictionCompensation``, ``--friction-compensation F``). ``plant_model`` is the
    plant's robot when it is not the controller's (``hinfgen simulate --plant-robot``).
    """

    duration: float = 6.0
    dt: float = 1e-3
    substeps: int | None = None
    plant: str = "casadi"
    q0: tuple | None = None
    qf: tuple | None = None
    transition: float = PAPER_TRANSITION
    initial_error: tuple | None = None
    payload: float = 0.0
    payload_offset: tuple = (0.0, 0.0, 0.0)
    mismatch: float = 0.0
    friction: Friction | None = None
    noise: float = 0.0
    velocity_noise: float = 0.0
    quantize: bool = False
    delay: bool = False
    measurement_delay: int = 0
    seed: int = 0
    precision: str = "double"
    external: Callable[[float], np.ndarray] | None = None
    paper: bool = False
    compensation: FrictionCompensation | None = None
    reference: Callable[[float], tuple] | None = None  # (q_r, q̇_r, q̈_r)(t) in place of the C quintic
    motion_text: str | None = None  # what ``reference`` is, for the summary
    plant_model: Robot | None = None  # the plant's robot in place of the controller's (same joints)

    def __post_init__(self):
        def positive(name, value, upper=None):
            if not (
                isinstance(value, (int, float))
                and math.isfinite(value)
                and value > 0
                and (upper is None or value < upper)
            ):
                bound = f" and below {upper:g}" if upper is not None else ""
                raise HinfgenError(f"{name} must be a positive number{bound}, got {shown(value)}")

        positive("dt", self.dt, 1.0)
        positive("duration", self.duration)
        positive("transition", self.transition)
        if self.substeps is not None and not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise HinfgenError(f"substeps must be a positive integer, got {shown(self.substeps)}")
        if self.plant not in PLANTS:
            raise HinfgenError(f"plant must be one of {', '.join(PLANTS)}, got {self.plant!r}")
        for name in ("payload", "noise", "velocity_noise"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise HinfgenError(f"{name} must be a number >= 0, got {shown(value)}")
        if not (math.isfinite(self.mismatch) and self.mismatch > -1):
            raise HinfgenError(f"mismatch must be > -1 (plant masses x (1 + mismatch)), got {shown(self.mismatch)}")
        if not (isinstance(self.measurement_delay, int) and self.measurement_delay >= 0):
            raise HinfgenError(
                f"measurement_delay must be a whole number of samples >= 0, got {self.measurement_delay!r}"
            )
        if self.precision not in ("double", "float"):
            raise HinfgenError(f"precision must be double or float, got {self.precision!r}")

    @property
    def steps(self) -> int:
        """Number of sample intervals (samples at ``k·dt``, k = 0 … steps)."""
        return int(round(self.duration / self.dt))

    def plant_base(self, robot: Robot) -> Robot:
        """The robot the plant starts from: ``plant_model`` (a perturbed robot, e.g. a campaign's worst
        run) or the controller's own; payload and mismatch are applied on top (:func:`plant_robot`)."""
        if self.plant_model is None:
            return robot
        if self.plant_model.ndof != robot.ndof:
            raise HinfgenError(
                f"the plant robot {self.plant_model.name} has {self.plant_model.ndof} joints, the "
                f"controller's {robot.name} {robot.ndof}"
            )
        return self.plant_model

    def reference_postures(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        q0 = np.zeros(n) if self.q0 is None else joint_vector(self.q0, n, "q0")
        if self.qf is None:
            qf = np.array([codegen.PAPER_QF[i] if i < len(codegen.PAPER_QF) else 0.0 for i in range(n)])
        else:
            qf = joint_vector(self.qf, n, "qf")
        return q0, qf

    def reference_path(self, n: int, samples: int = 41) -> np.ndarray:
        """(samples, n) reference positions over the run: ``reference`` over [0, duration] when given,
        else the quintic from q0 to qf over its transition."""
        if self.reference is not None:
            return np.array([self.reference(t)[0] for t in np.linspace(0.0, self.duration, samples)])
        q0, qf = self.reference_postures(n)
        s = np.linspace(0.0, 1.0, samples)[:, None]
        return q0 + (qf - q0) * s**3 * (10 - s * (15 - 6 * s))

    def to_dict(self) -> dict:
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("friction", "compensation"):
                value = None if value is None else value.to_dict()
            elif f.name == "plant_model":
                value = None if value is None else value.name
            elif f.name in ("external", "reference"):
                value = None if value is None else getattr(value, "__name__", "callable")
            elif isinstance(value, tuple):
                value = [float(v) for v in value]
            out[f.name] = value
        return out


def joint_vector(values, n: int, name: str) -> np.ndarray:
    out = np.asarray(values, dtype=float).reshape(-1)
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        raise HinfgenError(
            f"{name} needs {n} finite values (one per joint), got {[float(v) for v in np.ravel(values)]}"
        )
    return out


def plant_robot(robot: Robot, payload: float = 0.0, payload_offset=(0.0, 0.0, 0.0), mismatch: float = 0.0) -> Robot:
    """The true robot: full physics, link masses and inertias x (1 + mismatch), payload at the flange.

    The payload is a point mass at ``tool @ payload_offset`` (the flange frame's
    origin by default), merged into the last link with
    ``robotfile.combine_bodies`` (parallel-axis theorem).
    """
    robot = reference.full_model(robot)
    joints = list(robot.joints)
    if mismatch:
        joints = [
            dataclasses.replace(j, mass=j.mass * (1 + mismatch), inertia=j.inertia * (1 + mismatch)) for j in joints
        ]
    if payload > 0:
        last = joints[-1]
        point = (robot.tool @ np.append(np.asarray(payload_offset, dtype=float), 1.0))[:3]
        mass, com, inertia = combine_bodies(
            last.mass, np.asarray(last.com), np.asarray(last.inertia), float(payload), point, np.zeros((3, 3))
        )
        joints[-1] = dataclasses.replace(
            last, mass=float(mass), com=np.array(com, float), inertia=np.array(inertia, float)
        )
    return dataclasses.replace(robot, joints=tuple(joints))
