"""Closed-loop software-in-the-loop simulation: the generated C controller against the robot's true dynamics.

The loop (:func:`run_law`) is the experiment of the paper's section 5 in
simulation: every ``DT`` the generated C ``<p>_step`` (loaded through cffi,
``binding``) reads the measured ``q, q̇`` and the reference of the C trajectory
generator and returns a torque, which a zero-order hold applies to the plant
until the next sample. Nothing of the controller is re-implemented in Python.

The plant (:class:`Plant`) is eq. (6) of the paper with the *true* robot:
``M(q) q̈ + V(q, q̇) + G(q) = τ + d_τ`` (full physics, whatever model reduction
the controller uses), integrated by classical RK4 with ``substeps`` steps per
sample. Two back ends evaluate it:

* ``'reference'``: ``hinfgen.reference`` (CRBA + recursive Newton-Euler in
  NumPy), the project's independent yardstick; exact but about 5 ms per
  evaluation for a 6-DOF arm (RM-10: 7 min per 6-s run at 4 sub-steps);
* ``'casadi'`` (default): the same equations as CasADi SX graphs (``M`` from
  ``lawgraph.mass_matrix_function``, ``V + G`` from the Newton-Euler graph of
  ``lawgraph.control_law_function`` with zero gains), solved symbolically,
  compiled to C (cached) and called through CasADi's zero-copy function
  buffers: about 20 µs per RK4 step of the RM-10. The tests check it
  against the reference;
* ``'mujoco'``: MuJoCo, an independent engine (``plant_mujoco``, optional).

Disturbances and faults (:class:`Scenario`): an end-effector payload and a
link-mass mismatch in the plant only (the controller keeps the nominal
model), joint friction and actuator dead zones (``friction.Friction``: viscous,
asymmetric Coulomb, Karnopp stiction or Stribeck, notes §6), Gaussian measurement noise (seeded), encoder quantisation, a
one-sample computation delay and an extra joint torque ``d_τ(t)``. Torque
saturation and conditional integration are the controller's own (``hinf.c``).

:func:`run_continuous` is the test set-up of notes §5: the generated C law
``<p>_control_law`` evaluated at every RK4 stage (continuous time, no hold),
the integral state and the quadratures inside the RK4, for the
dissipation inequality (:func:`dissipation`, :func:`dissipation_rate`).
"""
from __future__ import annotations

import dataclasses
import math
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from . import __version__, codegen, gains, reference
from .baseline import ComputedTorqueDesign, computed_torque_design
from .errors import HinfgenError
from .compensation import FrictionCompensation
from .friction import Friction, friction_model
from .model import Robot
from .robotfile import combine_bodies
from .spec import ControllerSpec

__all__ = [
    "LAWS",
    "LAW_TITLES",
    "PAPER_TRANSITION",
    "Friction",
    "friction_model",
    "Scenario",
    "Plant",
    "PLANTS",
    "make_plant",
    "Integrator",
    "plant_robot",
    "make_design",
    "build_controller",
    "dt_limit",
    "dt_warnings",
    "default_substeps",
    "LawRun",
    "Simulation",
    "run_law",
    "simulate",
    "quintic",
    "holding_warnings",
    "law_metrics",
    "gravity_disturbance",
    "predicted_steady_state",
    "ContinuousRun",
    "run_continuous",
    "worst_case_disturbance",
    "dissipation",
    "dissipation_rate",
]

LAWS = ("pid", "pd", "ct")
LAW_TITLES = {"pid": "H∞ PID (this paper)", "pd": "H∞ PD (Feng–Postlethwaite)",
              "ct": "computed torque + PID"}
PAPER_TRANSITION = codegen.PAPER_T
#: Largest RK4 sub-step chosen by :func:`default_substeps` (s).
MAX_SUBSTEP = 2.5e-4
#: Plant back ends: :class:`Plant` ('casadi', 'reference') and ``plant_mujoco.MujocoPlant`` ('mujoco').
PLANTS = ("casadi", "reference", "mujoco")
#: |q| or |q̇| above this counts as a diverged simulation.
DIVERGED = 1e4


# =========================================================================== scenario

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
    torque one sample late. ``external(t)`` is an extra joint torque ``d_τ``.
    ``friction`` also carries the actuators' dead zones (applied to the
    controller's torque). ``paper`` marks the paper's section 5 run
    (``hinfgen simulate --paper``): the summary measures its claims (``section5``).
    ``compensation`` is the generated law's feed-forward friction compensation
    (``compensation.FrictionCompensation``, ``--friction-compensation F``).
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
    seed: int = 0
    precision: str = "double"
    external: Callable[[float], np.ndarray] | None = None
    paper: bool = False
    compensation: FrictionCompensation | None = None
    reference: Callable[[float], tuple] | None = None  # (q_r, q̇_r, q̈_r)(t) in place of the C quintic

    def __post_init__(self):
        def positive(name, value, upper=None):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0
                    and (upper is None or value < upper)):
                bound = f" and below {upper:g}" if upper is not None else ""
                raise HinfgenError(f"{name} must be a positive number{bound}, got {value!r}")
        positive("dt", self.dt, 1.0)
        positive("duration", self.duration)
        positive("transition", self.transition)
        if self.substeps is not None and not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise HinfgenError(f"substeps must be a positive integer, got {self.substeps!r}")
        if self.plant not in PLANTS:
            raise HinfgenError(f"plant must be one of {', '.join(PLANTS)}, got {self.plant!r}")
        for name in ("payload", "noise", "velocity_noise"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise HinfgenError(f"{name} must be a number >= 0, got {value!r}")
        if not (math.isfinite(self.mismatch) and self.mismatch > -1):
            raise HinfgenError(f"mismatch must be > -1 (plant masses x (1 + mismatch)), got {self.mismatch!r}")
        if self.precision not in ("double", "float"):
            raise HinfgenError(f"precision must be double or float, got {self.precision!r}")

    @property
    def steps(self) -> int:
        """Number of sample intervals (samples at ``k·dt``, k = 0 … steps)."""
        return int(round(self.duration / self.dt))

    def reference_postures(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        q0 = np.zeros(n) if self.q0 is None else _joint_vector(self.q0, n, "q0")
        if self.qf is None:
            qf = np.array([codegen.PAPER_QF[i] if i < len(codegen.PAPER_QF) else 0.0 for i in range(n)])
        else:
            qf = _joint_vector(self.qf, n, "qf")
        return q0, qf

    def to_dict(self) -> dict:
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("friction", "compensation"):
                value = None if value is None else value.to_dict()
            elif f.name in ("external", "reference"):
                value = None if value is None else getattr(value, "__name__", "callable")
            elif isinstance(value, tuple):
                value = [float(v) for v in value]
            out[f.name] = value
        return out


def _joint_vector(values, n: int, name: str) -> np.ndarray:
    out = np.asarray(values, dtype=float).reshape(-1)
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        raise HinfgenError(f"{name} needs {n} finite values (one per joint), got "
                           f"{[float(v) for v in np.ravel(values)]}")
    return out


def plant_robot(robot: Robot, payload: float = 0.0, payload_offset=(0.0, 0.0, 0.0),
                mismatch: float = 0.0) -> Robot:
    """The true robot: full physics, link masses and inertias x (1 + mismatch), payload at the flange.

    The payload is a point mass at ``tool @ payload_offset`` (the flange frame's
    origin by default), merged into the last link with
    ``robotfile.combine_bodies`` (parallel-axis theorem).
    """
    robot = reference.full_model(robot)
    joints = list(robot.joints)
    if mismatch:
        joints = [dataclasses.replace(j, mass=j.mass * (1 + mismatch), inertia=j.inertia * (1 + mismatch))
                  for j in joints]
    if payload > 0:
        last = joints[-1]
        point = (robot.tool @ np.append(np.asarray(payload_offset, dtype=float), 1.0))[:3]
        mass, com, inertia = combine_bodies(last.mass, np.asarray(last.com), np.asarray(last.inertia),
                                            float(payload), point, np.zeros((3, 3)))
        joints[-1] = dataclasses.replace(last, mass=float(mass), com=np.array(com, float),
                                         inertia=np.array(inertia, float))
    return dataclasses.replace(robot, joints=tuple(joints))


# =========================================================================== the plant

class _Buffered:
    """A CasADi function called through its zero-copy buffer (dense inputs/outputs, float64)."""

    def __init__(self, fn):
        self.fn = fn
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        try:
            self._buffer, self._eval = fn.buffer()
        except AttributeError:  # CasADi < 3.6: plain calls
            self._buffer, self._eval = None, None
        if self._buffer is not None:
            for i, a in enumerate(self.args):
                self._buffer.set_arg(i, memoryview(a))
            for i, r in enumerate(self.res):
                self._buffer.set_res(i, memoryview(r))

    def __call__(self, *inputs) -> list[np.ndarray]:
        for slot, value in zip(self.args, inputs):
            slot[:] = np.ravel(value)
        if self._eval is not None:
            self._eval()
        else:
            out = self.fn(*[a.copy() for a in self.args])
            out = out if isinstance(out, (list, tuple)) else [out]
            for slot, value in zip(self.res, out):
                slot[:] = np.asarray(value, dtype=float).ravel(order="F")
        return self.res


class Plant:
    """Forward dynamics of the true robot, eq. (6): ``M q̈ = u − F_v q̇ − (V + G)``, with stuck joints.

    ``u`` is every torque that does not depend on the state inside a step
    (controller torque, ``d_τ``, the Coulomb term of moving joints); ``fv``
    the viscous coefficients; ``mask`` 1 for free and 0 for stuck joints,
    whose acceleration is held at 0 (the rows and columns of stuck joints are
    removed from ``M``: ``q̈_F = M_FF⁻¹ (u − F_v q̇ − V − G)_F``).

    The ``'casadi'`` back end compiles its three functions (acceleration,
    ``(M, V + G)``, one RK4 step) to C with CasADi's code generator and the
    system C compiler, cached under the hash of the source (RM-10: 20 µs per
    RK4 step against 87 µs in CasADi's virtual machine and 19 ms with the
    reference); ``compiled='auto'`` falls back to the
    virtual machine when that fails, ``False`` never compiles.
    """

    FUNCTIONS = ("plant_accel", "plant_terms", "plant_rk4")

    def __init__(self, robot: Robot, backend: str = "casadi", compiled: bool | str = "auto"):
        if backend not in ("casadi", "reference"):
            raise HinfgenError(f"plant back end must be 'casadi' or 'reference', got {backend!r}")
        self.robot = reference.full_model(robot)
        self.n = self.robot.ndof
        self.backend = backend
        self.compiled = False
        if backend == "casadi":
            self._build_casadi(compiled)

    # -- CasADi graphs ---------------------------------------------------------------------
    def _graphs(self) -> dict:
        import casadi as ca

        from . import lawgraph

        n = self.n
        zero = np.zeros((n, 3 * n))
        bias_fn = lawgraph.control_law_function(self.robot, zero, zero, zero)  # V(q, q̇) + G(q)
        mass_fn = lawgraph.mass_matrix_function(self.robot)
        q, qd, u, fv, mask = (ca.SX.sym(name, n) for name in ("q", "qd", "u", "fv", "mask"))
        h = ca.SX.sym("h")
        z = ca.SX.zeros(n)
        M = ca.reshape(mass_fn(q), n, n).T
        bias = bias_fn(q, qd, z, z, z, z)
        D = ca.diag(mask)
        qdd = mask * ca.solve(D @ M @ D + ca.diag(1 - mask), mask * (u - fv * qd - bias))
        accel = ca.Function("plant_accel", [q, qd, u, fv, mask], [ca.densify(qdd)])
        terms = ca.Function("plant_terms", [q, qd], [ca.densify(M), ca.densify(bias)])
        x = ca.SX.sym("x", 2 * n)
        p, v = x[:n], x[n:]
        k1 = accel(p, v, u, fv, mask)
        k2 = accel(p + h / 2 * v, v + h / 2 * k1, u, fv, mask)
        k3 = accel(p + h / 2 * v + h**2 / 4 * k1, v + h / 2 * k2, u, fv, mask)
        k4 = accel(p + h * v + h**2 / 2 * k2, v + h * k3, u, fv, mask)
        x_next = ca.vertcat(p + h * v + h**2 / 6 * (k1 + k2 + k3), v + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        step = ca.Function("plant_rk4", [x, u, fv, mask, h], [x_next])
        return {"plant_accel": accel, "plant_terms": terms, "plant_rk4": step}

    def _build_casadi(self, compiled) -> None:
        functions = self._graphs()
        if compiled:
            try:
                functions = _compile_functions(functions)
                self.compiled = True
            except (OSError, RuntimeError, HinfgenError):
                if compiled is True:
                    raise
        self._accel = _Buffered(functions["plant_accel"])
        self._terms = _Buffered(functions["plant_terms"])
        self._step = _Buffered(functions["plant_rk4"])

    # -- evaluation ------------------------------------------------------------------------
    def terms(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """``(M(q), V(q, q̇) + G(q))`` of the true robot."""
        if self.backend == "reference":
            return (reference.mass_matrix(self.robot, q, full=True),
                    reference.rnea(self.robot, q, qd, np.zeros(self.n)))
        M, bias = self._terms(q, qd)
        return M.reshape(self.n, self.n).copy(), bias.copy()

    def accel(self, q, qd, u, fv=None, mask=None) -> np.ndarray:
        """Joint accelerations ``q̈`` (stuck joints: 0)."""
        n = self.n
        fv = np.zeros(n) if fv is None else fv
        mask = np.ones(n) if mask is None else mask
        if self.backend == "casadi":
            return self._accel(q, qd, u, fv, mask)[0].copy()
        rhs = np.asarray(u, dtype=float) - fv * qd
        if np.all(mask == 1):
            return reference.forward_dynamics(self.robot, q, qd, rhs)
        M, bias = self.terms(q, qd)
        free = mask == 1
        out = np.zeros(n)
        out[free] = np.linalg.solve(M[np.ix_(free, free)], (rhs - bias)[free])
        return out

    def rk4(self, q, qd, u, fv, mask, h) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step of length ``h`` with ``u``, ``fv``, ``mask`` held."""
        n = self.n
        if self.backend == "casadi":
            x = self._step(np.concatenate([q, qd]), u, fv, mask, h)[0]
            return x[:n].copy(), x[n:].copy()
        k1 = self.accel(q, qd, u, fv, mask)
        k2 = self.accel(q + h / 2 * qd, qd + h / 2 * k1, u, fv, mask)
        k3 = self.accel(q + h / 2 * qd + h**2 / 4 * k1, qd + h / 2 * k2, u, fv, mask)
        k4 = self.accel(q + h * qd + h**2 / 2 * k2, qd + h * k3, u, fv, mask)
        return q + h * qd + h**2 / 6 * (k1 + k2 + k3), qd + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def rk4_steps(self, q, qd, U, fv, mask, h) -> tuple[np.ndarray, np.ndarray]:
        """``len(U)`` RK4 steps with the i-th row of ``U`` held during step i."""
        for row in np.asarray(U, dtype=float):
            q, qd = self.rk4(q, qd, row, fv, mask, h)
        return q, qd

    def integrator(self, friction: Friction | None, dt: float, substeps: int) -> "Integrator":
        return Integrator(self, friction, dt, substeps)


def make_plant(robot: Robot, backend: str):
    """The plant of ``backend``: :class:`Plant`, or MuJoCo's (``plant_mujoco``, optional dependency)."""
    if backend == "mujoco":
        from .plant_mujoco import MujocoPlant

        return MujocoPlant(robot)
    return Plant(robot, backend)


PLANT_CFLAGS = ("-O1", "-shared", "-fPIC")


def _compile_functions(functions: dict) -> dict:
    """CasADi C code of ``functions``, compiled once per source (cache beside ``binding``'s)."""
    import hashlib
    import os
    import shutil
    import subprocess

    import casadi as ca

    from .binding import cache_root

    work = Path(tempfile.mkdtemp(prefix="hinfgen-plant-"))
    try:
        generator = ca.CodeGenerator("hinfgen_plant.c")
        for name in sorted(functions):
            generator.add(functions[name])
        generator.generate(str(work) + os.sep)
        source = (work / "hinfgen_plant.c").read_bytes()
        compiler = os.environ.get("CC", "cc")
        key = hashlib.sha256(source + " ".join((compiler,) + PLANT_CFLAGS).encode()).hexdigest()
        target = cache_root() / "plant" / key
        library = target / "hinfgen_plant.so"
        if not library.is_file():
            built = work / "hinfgen_plant.so"
            command = [compiler, *PLANT_CFLAGS, str(work / "hinfgen_plant.c"), "-o", str(built), "-lm"]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                raise HinfgenError(f"compiling the plant failed:\n{' '.join(command)}\n{result.stderr[:2000]}")
            target.mkdir(parents=True, exist_ok=True)
            staged = target / f"hinfgen_plant.so.{os.getpid()}.part"
            shutil.copy2(built, staged)
            os.replace(staged, library)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {name: ca.external(name, str(library)) for name in functions}


class Integrator:
    """Advances the plant over one control sample: ``substeps`` RK4 steps, Karnopp friction.

    Without dry friction the sub-steps are plain RK4 steps. With it, the
    stick/slip mode (:meth:`modes`) is decided at the start of the sample:
    if every joint is held (and the torque is constant) nothing moves; if
    every joint moves, none reverses or enters the stick band during the
    sample and no joint is slow enough for its Stribeck term to change, the
    fixed-mode result stands; otherwise the sample is redone one sub-step at a
    time, deciding the mode and the Coulomb (Stribeck) torque before each.
    """

    def __init__(self, plant: Plant, friction: Friction | None, dt: float, substeps: int):
        self.plant, self.friction, self.substeps = plant, friction, int(substeps)
        self.h = dt / self.substeps
        n = plant.n
        if friction is not None and friction.n != n:
            raise HinfgenError(f"friction needs {n} values per kind, got {friction.n}")
        self.fv = np.zeros(n) if friction is None else np.array(friction.viscous)
        self.dry = None if friction is None or not friction.dry.any() else friction.dry
        self.signs = np.zeros(n)
        self.refined_samples = 0

    def modes(self, q, qd, drive, signs_prev):
        """Karnopp stick/slip at one instant → ``(mask, signs, qd)``.

        Candidates: dry-friction joints with ``|q̇| ≤ v_stick`` or whose
        velocity changed sign since ``signs_prev``. They are held (``q̈ = 0``)
        and the friction torque needed for that, ``f_S = M_SF q̈_F + (V+G)_S −
        τ_S``, is compared with ``Fs``; the worst violator breaks away in the
        direction of its net torque and the rest are re-solved, until every
        held joint needs at most ``Fs``. ``signs`` is the Coulomb direction
        of each joint (0 = stuck), ``qd`` has the stuck velocities set to 0.
        """
        f = self.friction
        vel_sign = np.sign(qd)
        if self.dry is None:
            return np.ones(len(qd)), vel_sign, qd
        crossed = (signs_prev != 0) & (vel_sign != signs_prev)
        candidates = self.dry & ((np.abs(qd) <= f.v_stick) | crossed)
        if not candidates.any():
            return np.ones(len(qd)), np.where(self.dry, vel_sign, 0.0), qd
        stuck = candidates.copy()
        release = np.zeros(len(qd))
        while stuck.any():
            qd_held = np.where(stuck, 0.0, qd)
            signs = np.where(stuck, 0.0, np.where(candidates, release, vel_sign))
            M, bias = self.plant.terms(q, qd_held)
            u = drive + f.kinetic(signs, qd_held) - self.fv * qd_held
            free = ~stuck
            qdd = np.zeros(len(qd))
            if free.any():
                qdd[free] = np.linalg.solve(M[np.ix_(free, free)], (u - bias)[free])
            need = M[stuck] @ qdd + bias[stuck] - drive[stuck]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(np.abs(need) > 0, np.abs(need) / f.static[stuck], 0.0)
            worst = int(np.argmax(ratio))
            if ratio[worst] <= 1.0:
                break
            joint = np.flatnonzero(stuck)[worst]
            stuck[joint] = False
            release[joint] = -np.sign(need[worst])
        signs = np.where(stuck, 0.0, np.where(candidates, release, vel_sign))
        signs = np.where(self.dry, signs, vel_sign)
        return (~stuck).astype(float), signs, np.where(stuck, 0.0, qd)

    def held(self, q, qd) -> np.ndarray:
        """Joints held by friction at ``(q, q̇)``: Karnopp holds a joint exactly, ``q̇ = 0``."""
        return np.asarray(qd) == 0.0

    def _coulomb(self, signs, qd) -> np.ndarray:
        return self.friction.kinetic(signs, qd) if self.dry is not None else 0.0

    def advance(self, q, qd, drive) -> tuple[np.ndarray, np.ndarray]:
        """State after one sample; ``drive`` is ``(substeps, n)``: the torque held in each sub-step."""
        plant, h = self.plant, self.h
        if self.dry is None:
            return plant.rk4_steps(q, qd, drive, self.fv, np.ones(plant.n), h)
        mask, signs, qd_m = self.modes(q, qd, drive[0], self.signs)
        if not mask.any() and np.all(drive == drive[0]):  # every joint held by a constant torque: at rest
            self.signs = signs
            return q, qd_m
        if mask.all() and not self.friction.stribeck_slow(signs, qd_m):
            q1, qd1 = plant.rk4_steps(q, qd_m, drive + self._coulomb(signs, qd_m), self.fv, mask, h)
            moving = self.dry & (signs != 0)
            if np.all(np.sign(qd1[moving]) == signs[moving]) and np.all(np.abs(qd1[self.dry]) > self.friction.v_stick):
                self.signs = signs
                return q1, qd1
        self.refined_samples += 1
        for row in drive:
            mask, signs, qd = self.modes(q, qd, row, self.signs)
            q, qd = plant.rk4(q, qd, row + self._coulomb(signs, qd), self.fv, mask, h)
            self.signs = signs
        return q, qd


def default_substeps(dt: float, plant: Plant | None = None, friction: Friction | None = None) -> int:
    """RK4 sub-steps per sample: sub-steps of at most ``MAX_SUBSTEP`` (4 per ms), and
    ``h·Fv/λmin(M) ≤ 0.5`` for viscous friction (the only stiff term with the torque held)."""
    k = max(1, math.ceil(dt / MAX_SUBSTEP - 1e-9))
    if plant is not None and friction is not None and np.any(friction.viscous > 0):
        q = np.zeros(plant.n)
        M, _ = plant.terms(q, np.zeros(plant.n))
        rate = float(np.max(friction.viscous / np.diag(M)))
        k = max(k, math.ceil(dt * rate / 0.5))
    return k


# =========================================================================== laws and controllers

def make_design(law: str, n: int, *, w1: float = 0.5, w2: float = 1.0, w3: float = 3.0, wu: float = 0.4,
                gamma: float | None = None, ct_bandwidth: float | None = None):
    """The design of one law from particular-case weights (defaults: the paper's Table 2).

    ``'pid'``: :func:`gains.particular_design`; ``'pd'``: :func:`gains.pd_design`
    (``w3`` unused); ``'ct'``: :func:`baseline.computed_torque_design` with the
    bandwidth of the H∞ filter of the same weights unless ``ct_bandwidth``.
    """
    if law == "pid":
        return gains.particular_design(n, w1, w2, w3, wu, gamma)
    if law == "pd":
        return gains.pd_design(n, w1, w2, wu, gamma)
    if law == "ct":
        return computed_torque_design(n, bandwidth=ct_bandwidth, w1=w1, w3=w3)
    raise HinfgenError(f"law must be one of {', '.join(LAWS)}, got {law!r}")


def build_controller(robot: Robot, design, dt: float, precision: str = "double", compensation=None):
    """Generate the C of ``(robot, design, dt)`` into a temporary directory and load it (cffi);
    ``compensation``: a ``compensation.FrictionCompensation`` for the law (``from_robot``).

    Returns ``(controller, spec digest)``. The compiled module is cached by
    ``binding`` under the hash of the sources, so a second build only renders.
    """
    from .binding import load_controller

    spec = ControllerSpec(robot=robot, design=design, dt=dt, precision=precision, friction_compensation=compensation)
    rendered = codegen.render(spec)
    with tempfile.TemporaryDirectory(prefix="hinfgen-sim-") as tmp:
        out = codegen.write(rendered, Path(tmp) / robot.name)
        controller = load_controller(out)
    return controller, rendered.digest


def dt_limit(robot: Robot, design, delay: bool = False) -> float:
    """Zero-order-hold stability limit of ``design`` on ``robot`` (s).

    H∞ laws: ``sampling.dt_limit`` (notes §6, frozen-model bound of the
    s-loop, ``2/(r λmax(M⁻¹) + a)``), halved with a one-sample delay (for the
    first-order s-loop ``z² − z + kT = 0`` is stable for ``kT < 1`` instead of
    ``kT < 2``); computed torque: the exact bound of its sampled nominal error
    loop (``baseline.zoh_dt_limit``), with the delay in the loop if asked.
    """
    if isinstance(design, ComputedTorqueDesign):
        return design.dt_limit(delay=delay)
    from . import sampling

    limit = sampling.dt_limit(reference.full_model(robot), design)
    return limit / 2 if delay else limit


def dt_warnings(robot: Robot, design, dt: float, delay: bool = False) -> list[str]:
    """Warnings when ``dt`` is above (or above half) the stability limit of :func:`dt_limit`."""
    limit = dt_limit(robot, design, delay)
    name = LAW_TITLES.get(design.law, design.law)
    what = "estimated zero-order-hold stability limit" + (" with the one-sample delay" if delay else "")
    if dt >= limit:
        return [f"{name}: dt = {dt:g} s is above the {what} {limit:.3g} s (notes section 6); "
                f"expect an unstable closed loop"]
    if dt > 0.5 * limit:
        return [f"{name}: dt = {dt:g} s is more than half the {what} {limit:.3g} s"]
    return []


# =========================================================================== the SIL loop

@dataclasses.dataclass(eq=False)
class LawRun:
    """One law's closed-loop run: samples at ``t`` (true state, reference, applied torque)."""

    law: str
    design: object
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qr: np.ndarray
    qdr: np.ndarray
    tau: np.ndarray  # applied during [t_k, t_k + dt)
    tau_cmd: np.ndarray  # returned by <p>_step at t_k
    code: np.ndarray  # <p>_step return code (0 = no fault)
    step_time: np.ndarray  # host wall time of each <p>_step call (s)
    torque_limits: np.ndarray | None
    dt: float
    substeps: int
    wall_time: float
    digest: str
    dt_limit: float
    diverged_at: float | None = None
    refined_samples: int = 0
    held: np.ndarray | None = None  # (samples, n): friction holds the joint (the plant integrator's ``held``)

    @property
    def e(self) -> np.ndarray:
        return self.q - self.qr

    @property
    def ed(self) -> np.ndarray:
        return self.qd - self.qdr

    @property
    def saturated(self) -> np.ndarray:
        """(samples, n) booleans: the commanded torque is at its limit."""
        if self.torque_limits is None:
            return np.zeros(self.tau_cmd.shape, dtype=bool)
        return np.abs(self.tau_cmd) >= self.torque_limits * (1 - 1e-12)


def _measure(rng, scenario: Scenario, resolution, q, qd):
    qm, qdm = q, qd
    if scenario.noise > 0:
        qm = q + rng.normal(0.0, scenario.noise, q.shape)
    if scenario.velocity_noise > 0:
        qdm = qd + rng.normal(0.0, scenario.velocity_noise, qd.shape)
    if resolution is not None:
        qm = np.round(qm / resolution) * resolution
    return qm, qdm


def encoder_resolution(robot: Robot) -> np.ndarray:
    """Joint-side resolution of each joint's encoder at 4x subdivision: ``2π / (4 · lines · gear)``."""
    return np.array([2 * math.pi / (4 * j.drive.encoder_lines * j.drive.gear_ratio) for j in robot.joints])


def run_law(robot: Robot, design, scenario: Scenario, *, law: str | None = None, plant: Plant | None = None,
            controller=None, progress: Callable[[int, int], None] | None = None) -> LawRun:
    """Simulate one law: generated C controller (ZOH at ``dt``) against the true plant.

    ``robot`` is the controller's (nominal) model; the plant is
    :func:`plant_robot` of it with the scenario's payload and mismatch.
    Each sample: reference from the C trajectory generator, measurement
    (noise, quantisation), ``<p>_step``, torque held (or delayed one sample)
    through the drives' dead zone, RK4 sub-steps with friction. Stops early, with ``diverged_at`` set, when
    the state leaves ``|q|, |q̇| < 1e4`` or becomes non-finite.
    """
    start = time.perf_counter()
    n = robot.ndof
    law = law or design.law
    digest = ""
    if controller is None:
        controller, digest = build_controller(robot, design, scenario.dt, scenario.precision, scenario.compensation)
    if plant is None:
        plant = make_plant(plant_robot(robot, scenario.payload, scenario.payload_offset, scenario.mismatch),
                           scenario.plant)
    substeps = scenario.substeps or default_substeps(scenario.dt, plant, scenario.friction)
    integrator = plant.integrator(scenario.friction, scenario.dt, substeps)
    dtype = controller.dtype
    q0, qf = scenario.reference_postures(n)
    traj = scenario.reference or controller.trajectory(q0.astype(dtype), qf.astype(dtype), scenario.transition)
    rng = np.random.default_rng(scenario.seed)
    resolution = encoder_resolution(robot) if scenario.quantize else None
    controller.reset()

    steps = scenario.steps
    rows = steps + 1
    t = np.arange(rows) * scenario.dt
    rec = {name: np.full((rows, n), np.nan) for name in ("q", "qd", "qr", "qdr", "tau", "tau_cmd")}
    held = np.zeros((rows, n), dtype=bool)
    code = np.zeros(rows, dtype=int)
    step_time = np.zeros(rows)
    q = q0 + (np.zeros(n) if scenario.initial_error is None else _joint_vector(scenario.initial_error, n,
                                                                               "initial_error"))
    qd = np.zeros(n)
    previous = None
    diverged_at = None
    h = scenario.dt / substeps
    every = max(1, rows // 200)
    last = rows
    for k in range(rows):
        tk = t[k]
        qr, qdr, qddr = (np.asarray(v, dtype=float) for v in traj(tk))
        qm, qdm = _measure(rng, scenario, resolution, q, qd)
        args = [np.ascontiguousarray(v, dtype=dtype) for v in (qm, qdm, qr, qdr, qddr)]
        t0 = time.perf_counter()
        c, tau = controller.step(*args)
        step_time[k] = time.perf_counter() - t0
        tau = np.asarray(tau, dtype=float)
        applied = previous if (scenario.delay and previous is not None) else tau
        previous = tau
        for name, value in (("q", q), ("qd", qd), ("qr", qr), ("qdr", qdr), ("tau", applied), ("tau_cmd", tau)):
            rec[name][k] = value
        code[k] = c
        held[k] = integrator.held(q, qd)
        if progress is not None and k % every == 0:
            progress(k, rows)
        if k == steps:
            break
        drive = np.tile(applied if scenario.friction is None else scenario.friction.actuator(applied), (substeps, 1))
        if scenario.external is not None:
            drive = drive + np.array([np.asarray(scenario.external(tk + (j + 0.5) * h), dtype=float)
                                      for j in range(substeps)])
        q, qd = integrator.advance(q, qd, drive)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.max(np.abs(q)) < DIVERGED
                and np.max(np.abs(qd)) < DIVERGED):
            diverged_at = float(t[k + 1])
            last = k + 1
            break
    if progress is not None:
        progress(rows, rows)
    cut = slice(0, last)
    return LawRun(law=law, design=design, t=t[cut], q=rec["q"][cut], qd=rec["qd"][cut], qr=rec["qr"][cut],
                  qdr=rec["qdr"][cut], tau=rec["tau"][cut], tau_cmd=rec["tau_cmd"][cut], code=code[cut],
                  step_time=step_time[cut], torque_limits=robot.torque_limits, dt=scenario.dt,
                  substeps=substeps, wall_time=time.perf_counter() - start, digest=digest,
                  dt_limit=dt_limit(plant.robot, design, scenario.delay), diverged_at=diverged_at,
                  refined_samples=integrator.refined_samples, held=held[cut])


# =========================================================================== metrics and predictions

def law_metrics(run: LawRun, end_window: float = 0.0) -> dict:
    """Per-joint figures of one run (lists of n floats unless noted).

    ``max_abs_e``, ``rms_e``, ``final_e`` (signed, at the last sample),
    ``max_abs_ed``, ``rms_ed``, ``peak_tau`` (max |applied τ|),
    ``saturation_time`` (s with the command at its limit, per joint) and
    ``saturation_time_any``; ``faults`` (samples with a non-zero step code),
    ``overruns`` (host ``<p>_step`` calls longer than dt), ``step_time_max``.
    """
    e, ed = run.e, run.ed
    sat = run.saturated
    return {
        "samples": int(len(run.t)),
        "t_end": float(run.t[-1]),
        "max_abs_e": np.max(np.abs(e), axis=0).tolist(),
        "rms_e": np.sqrt(np.mean(e**2, axis=0)).tolist(),
        "final_e": e[-1].tolist(),
        "max_abs_ed": np.max(np.abs(ed), axis=0).tolist(),
        "rms_ed": np.sqrt(np.mean(ed**2, axis=0)).tolist(),
        "peak_tau": np.max(np.abs(run.tau), axis=0).tolist(),
        "saturation_time": (np.sum(sat, axis=0) * run.dt).tolist(),
        "saturation_time_any": float(np.sum(np.any(sat, axis=1)) * run.dt),
        "faults": int(np.count_nonzero(run.code)),
        "first_fault": None if not np.any(run.code) else float(run.t[np.flatnonzero(run.code)[0]]),
        "overruns": int(np.count_nonzero(run.step_time > run.dt)),
        "step_time_max": float(np.max(run.step_time)),
        "step_time_mean": float(np.mean(run.step_time)),
        "diverged_at": run.diverged_at,
        "wall_time": run.wall_time,
        "dt_limit": run.dt_limit,
        "substeps": run.substeps,
        "refined_samples": run.refined_samples,
    }


def gravity_disturbance(nominal: Robot, plant: Robot, q) -> np.ndarray:
    """``d_τ = G_nominal(q) − G_plant(q)``: the constant torque a payload or mass error adds at rest.

    With the plant ``M q̈ + V + G_plant = τ`` and the controller's ``G_nominal``
    this is the ``d_τ`` of eq. (6) at the posture ``q`` (reference dynamics).
    """
    return reference.gravity(reference.full_model(nominal), q) - reference.gravity(plant, q)


def predicted_steady_state(design, d_tau) -> np.ndarray | None:
    """Steady-state error under a constant ``d_τ`` (notes §4, §7).

    H∞ PD (``a3 = 0``): at rest ``τ = G − Ku_P e`` so ``e_ss = Ku_P⁻¹ d_τ =
    w_u² (w1/w2) d_τ``; laws with integral action (H∞ PID, computed torque with
    ``KI > 0``): 0. ``None`` when it does not apply.
    """
    d_tau = np.asarray(d_tau, dtype=float)
    n = len(d_tau)
    if isinstance(design, ComputedTorqueDesign):
        return np.zeros(n) if design.ki > 0 else None  # without KI: M(q)⁻¹ d_τ / KP, posture-dependent
    a3 = np.asarray(design.a3)
    ku = np.asarray(design.ku)
    if np.any(a3) or np.any(ku[:, 2 * n:]):
        return np.zeros(n)
    return np.linalg.solve(ku[:, n:2 * n], d_tau)


@dataclasses.dataclass(eq=False)
class Simulation:
    """All laws of one experiment, and what is needed to report it."""

    robot: Robot
    plant: Robot
    scenario: Scenario
    runs: dict  # law -> LawRun
    warnings: list
    wall_time: float
    version: str = __version__

    def metrics(self) -> dict:
        return {law: law_metrics(run) for law, run in self.runs.items()}

    def predictions(self) -> dict | None:
        """Predicted steady-state errors at the final posture when the plant differs in gravity."""
        scenario = self.scenario
        if not (scenario.payload > 0 or scenario.mismatch):
            return None
        _, qf = scenario.reference_postures(self.robot.ndof)
        d_tau = gravity_disturbance(self.robot, self.plant, qf)
        out = {"d_tau": d_tau.tolist(), "posture": qf.tolist(), "e_ss": {}}
        for law, run in self.runs.items():
            e = predicted_steady_state(run.design, d_tau)
            out["e_ss"][law] = None if e is None else e.tolist()
        return out


def quintic(q0, qf, T: float, t) -> np.ndarray:
    """The reference of ``<p>_traj_eval`` (positions only): ``q0 + (qf − q0)(10s³ − 15s⁴ + 6s⁵)``, s = t/T clipped."""
    s = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)[..., None]
    return q0 + (qf - q0) * s**3 * (10 - s * (15 - 6 * s))


def holding_warnings(robot: Robot, truth: Robot, scenario: Scenario, samples: int = 41) -> list[str]:
    """Joints whose torque limit is below the true gravity torque somewhere on the reference path.

    Such an arm cannot even hold the reference still: the controller saturates
    whatever the law (the robot file's limits or masses are then inconsistent).
    """
    limits = robot.torque_limits
    if limits is None:
        return []
    q0, qf = scenario.reference_postures(robot.ndof)
    path = quintic(q0, qf, scenario.transition, np.linspace(0.0, scenario.transition, samples))
    need = np.max(np.abs([reference.gravity(truth, q) for q in path]), axis=0)
    return [f"joint {i + 1}: the gravity torque on the reference path reaches {need[i]:.4g} N m but its torque "
            f"limit is {limits[i]:.4g} N m: the arm cannot hold itself there and every law saturates "
            f"(the robot file's limits may be assumed; --no-torque-limits simulates unlimited actuators)"
            for i in np.flatnonzero(need > limits)]


def simulate(robot: Robot, designs: dict, scenario: Scenario, *,
             progress: Callable[[str, int, int], None] | None = None,
             warn: Callable[[str], None] | None = None) -> Simulation:
    """Run every law of ``designs`` (law -> design) on the same plant and scenario.

    ``progress(law, k, total)`` is called during each run; ``warn(message)``
    as soon as a warning is known (they are also kept in the result).
    """
    start = time.perf_counter()
    truth = plant_robot(robot, scenario.payload, scenario.payload_offset, scenario.mismatch)
    plant = make_plant(truth, scenario.plant)
    warnings = []

    def note(messages):
        for message in messages:
            warnings.append(message)
            if warn is not None:
                warn(message)
    note(holding_warnings(robot, truth, scenario))
    for law, design in designs.items():
        note(dt_warnings(truth, design, scenario.dt, scenario.delay))
    runs = {}
    for law, design in designs.items():
        callback = None if progress is None else (lambda k, total, law=law: progress(law, k, total))
        runs[law] = run_law(robot, design, scenario, law=law, plant=plant, progress=callback)
        if runs[law].diverged_at is not None:
            note([f"{LAW_TITLES.get(law, law)}: the closed loop diverged at t = {runs[law].diverged_at:.4g} s"])
    return Simulation(robot=robot, plant=truth, scenario=scenario, runs=runs, warnings=warnings,
                      wall_time=time.perf_counter() - start)


# =========================================================================== notes §5: dissipation

@dataclasses.dataclass(eq=False)
class ContinuousRun:
    """A continuous-time run (law at every RK4 stage) with the quadratures of notes §5.

    ``Jxx = ∫ x xᵀ dt`` (3n×3n, x = [ė; e; ∫e]) and ``Jd = ∫ |d_τ|² dt`` are
    integrated inside the RK4; with them ``∫|z|²`` and ``∫|d|²`` follow for any
    ρ (:func:`dissipation`). Samples every ``record_every`` steps are kept for
    the pointwise check.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    ei: np.ndarray
    qdd: np.ndarray
    qr: np.ndarray
    qdr: np.ndarray
    qddr: np.ndarray
    d_tau: np.ndarray
    Jxx: np.ndarray
    Jd: float
    x0: np.ndarray
    xT: np.ndarray
    q0: np.ndarray
    qT: np.ndarray
    wall_time: float


def worst_case_disturbance(design, gamma: float | None = None) -> Callable:
    """``d = γ⁻² T x`` (notes §0), i.e. ``d_τ = d/ρ``: the disturbance that makes the inequality tight."""
    d = design if gamma is None else _at_gamma(design, gamma)
    T = np.hstack([d.T1, d.T2, d.T3])
    g2, rho = d.gamma**2, d.rho

    def worst(t, x):
        return (T @ x) / (rho * g2)
    worst.__name__ = f"worst_case_gamma_{d.gamma:g}"
    return worst


def _at_gamma(design, gamma: float):
    w = design.weights
    if design.case != "particular":
        raise HinfgenError("re-evaluating a design at another γ needs the particular case")
    if design.law == "pd":
        return gains.pd_design(design.n, w["w1"], w["w2"], w["wu"], gamma)
    return gains.particular_design(design.n, w["w1"], w["w2"], w["w3"], w["wu"], gamma)


def run_continuous(robot: Robot, design, controller, *, duration: float, h: float = 1e-3,
                   disturbance: Callable | None = None, initial_error=None, q0=None, qf=None,
                   transition: float = PAPER_TRANSITION, backend: str = "casadi",
                   record_every: int = 10) -> ContinuousRun:
    """Notes §5 set-up: exact model, the generated C law at every RK4 stage, quadratures in the RK4.

    The plant is ``robot`` itself (the controller's model: the test of the
    certificate). ``disturbance(t, x)`` returns ``d_τ`` (x = [ė; e; ∫e]).
    No saturation and no hold: this is the continuous-time law the
    certificate is about (``<p>_control_law``, not ``<p>_step``).
    """
    start = time.perf_counter()
    n = robot.ndof
    plant = Plant(robot, backend)
    qa, qb = Scenario(qf=qf, q0=q0).reference_postures(n)
    traj = controller.trajectory(qa.astype(controller.dtype), qb.astype(controller.dtype), transition)
    disturbance = disturbance or (lambda t, x: np.zeros(n))
    dtype = controller.dtype

    if dtype == np.float64:
        law = controller.control_law
    else:
        def law(*args):
            return controller.control_law(*(np.ascontiguousarray(v, dtype=dtype) for v in args)).astype(float)

    def stage(t, q, qd, ei):
        qr, qdr, qddr = traj(t)
        e, ed = q - qr, qd - qdr
        x = np.concatenate([ed, e, ei])
        d_tau = np.asarray(disturbance(t, x), dtype=float)
        qdd = plant.accel(q, qd, law(q, qd, qr, qdr, qddr, ei) + d_tau)
        return qdd, e, x[:, None] * x, float(d_tau @ d_tau), (qr, qdr, qddr, x, d_tau)

    steps = int(round(duration / h))
    q = qa + (np.zeros(n) if initial_error is None else _joint_vector(initial_error, n, "initial_error"))
    qd, ei = np.zeros(n), np.zeros(n)
    Jxx, Jd = np.zeros((3 * n, 3 * n)), 0.0
    keep = {k: [] for k in ("t", "q", "qd", "ei", "qdd", "qr", "qdr", "qddr", "d_tau")}
    x0 = None
    for k in range(steps + 1):
        t = k * h
        a1, e1, X1, D1, info = stage(t, q, qd, ei)
        if x0 is None:
            x0, q_start = info[3], q.copy()
        if k % record_every == 0 or k == steps:
            for name, value in zip(keep, (t, q, qd, ei, a1, info[0], info[1], info[2], info[4])):
                keep[name].append(np.array(value, dtype=float))
        if k == steps:
            xT = info[3]
            break
        a2, e2, X2, D2, _ = stage(t + h / 2, q + h / 2 * qd, qd + h / 2 * a1, ei + h / 2 * e1)
        a3, e3, X3, D3, _ = stage(t + h / 2, q + h / 2 * (qd + h / 2 * a1), qd + h / 2 * a2, ei + h / 2 * e2)
        a4, e4, X4, D4, _ = stage(t + h, q + h * (qd + h / 2 * a2), qd + h * a3, ei + h * e3)
        q = q + h * qd + h**2 / 6 * (a1 + a2 + a3)
        qd = qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        ei = ei + h / 6 * (e1 + 2 * e2 + 2 * e3 + e4)
        Jxx = Jxx + h / 6 * (X1 + 2 * X2 + 2 * X3 + X4)
        Jd = Jd + h / 6 * (D1 + 2 * D2 + 2 * D3 + D4)
    arrays = {k: np.array(v) for k, v in keep.items()}
    return ContinuousRun(**arrays, Jxx=Jxx, Jd=Jd, x0=x0, xT=xT, q0=q_start, qT=q,
                         wall_time=time.perf_counter() - start)


def _z_matrix(d) -> np.ndarray:
    """``|z|² = xᵀ Z x`` for ``u = u* = −R⁻¹(C̄ᵀ + T)x = −ρ Ku x`` (notes §5).

    ``z = W[x; u]`` with ``WᵀW = [[Q, C̄], [C̄ᵀ, R]]``, so ``|z|² = xᵀQx + 2xᵀC̄u + uᵀRu``
    and ``Z = Q + C̄K + KᵀC̄ᵀ + KᵀRK`` with ``K = −ρ Ku``.
    """
    ku = np.asarray(d.ku)
    Q, R, Cbar = np.asarray(d.Q), np.asarray(d.R), np.asarray(d.Cbar)
    m = Q.shape[0]
    ku = ku[:, :m]
    K = -d.rho * ku  # u = K x
    return Q + Cbar @ K + K.T @ Cbar.T + K.T @ R @ K


def _storage(d, robot: Robot, q, x) -> float:
    Sigma = gains.storage_matrix(d, reference.mass_matrix(robot, q, full=True))
    m = len(x)
    return 0.5 * float(x @ Sigma[:m, :m] @ x)


def dissipation(design, run: ContinuousRun, robot: Robot, gamma: float | None = None) -> dict:
    """The integral check of notes §5 at ``γ`` (default: the design's).

    ``∫|z|² ≤ γ² ∫|d|² + 2V(x0) − 2V(x(T))`` with ``d = ρ d_τ``, ``u = −ρ Ku x``
    and ``V = ½ xᵀ Σ(q) x`` (eq. 14, ``gains.storage_matrix``). The law must
    not depend on γ (particular case: it does not), so one run serves every γ.
    Returns the terms, the ``margin`` (right side minus left side, ≥ 0 when
    the inequality holds) and ``ratio = √(∫|z|²/∫|d|²)``.
    """
    d = design if gamma is None else _at_gamma(design, gamma)
    m = d.Q.shape[0]
    z2 = float(np.sum(_z_matrix(d) * run.Jxx[:m, :m]))
    d2 = d.rho**2 * run.Jd
    V0 = _storage(d, robot, run.q0, run.x0[:m])
    VT = _storage(d, robot, run.qT, run.xT[:m])
    rhs = d.gamma**2 * d2 + 2 * V0 - 2 * VT
    return {"gamma": d.gamma, "rho": d.rho, "z2": z2, "d2": d2, "V0": V0, "VT": VT, "rhs": rhs,
            "margin": rhs - z2, "ratio": math.sqrt(z2 / d2) if d2 > 0 else math.inf}


def dissipation_rate(design, robot: Robot, q, qd, qdd, qr, qdr, qddr, ei, d_tau) -> tuple[float, float]:
    """Pointwise check of notes §5: ``D = dV/dt + ½|z|² − ½γ²|d|²`` and the identity ``−½γ²|d − γ⁻²Tx|²``.

    ``dV/dt = xᵀΣẋ + ½xᵀΣ̇x`` from the simulated plant acceleration (``ẋ = [q̈ −
    q̈_r; ė; e]``, ``Σ̇ = TᵀṀT`` with ``Ṁ`` from ``reference``), not from the
    identity. Returns ``(D, identity)``; they agree for the exact model.
    """
    d = design
    e, ed = q - qr, qd - qdr
    x = np.concatenate([ed, e, ei])
    xdot = np.concatenate([qdd - qddr, ed, e])
    T = np.hstack([d.T1, d.T2, d.T3])
    M = reference.mass_matrix(robot, q, full=True)
    Mdot = reference.mass_matrix_derivative(robot, q, qd, full=True)
    Sigma = gains.storage_matrix(d, M)
    m = d.Q.shape[0]
    x, xdot, Sigma = x[:m], xdot[:m], Sigma[:m, :m]
    Sigma_dot = (T.T @ Mdot @ T)[:m, :m]
    Vdot = float(x @ Sigma @ xdot + 0.5 * x @ Sigma_dot @ x)
    dd = d.rho * np.asarray(d_tau, dtype=float)
    z2 = float(x @ _z_matrix(d) @ x)
    D = Vdot + 0.5 * z2 - 0.5 * d.gamma**2 * float(dd @ dd)
    gap = dd - (T[:, :m] @ x) / d.gamma**2
    return D, -0.5 * d.gamma**2 * float(gap @ gap)
