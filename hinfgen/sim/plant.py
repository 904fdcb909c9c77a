"""The simulated robot: eq. (6) of the paper, ``M(q) q̈ + V(q, q̇) + G(q) = τ + d_τ`` (+ friction), and RK4.

The plant (:class:`Plant`) is the *true* robot (full physics, whatever model reduction the
controller uses), integrated by classical RK4 (:func:`rk4_step`, :class:`Integrator`) with
``substeps`` steps per sample. Two classes evaluate it here:

* :class:`ReferencePlant` (``'reference'``): ``hinfgen.dynamics.reference`` (CRBA + recursive
  Newton-Euler in NumPy), the project's independent yardstick; exact but about 5 ms per
  evaluation for a 6-DOF arm;
* :class:`CasadiPlant` (``'casadi'``, default): the same equations as CasADi SX graphs (``M`` from
  ``graphs.mass_matrix_function``, ``V + G`` from the Newton-Euler graph of
  ``lawgraph.control_law_function`` with zero gains), solved symbolically, compiled to C (cached)
  and called through CasADi's zero-copy function buffers: about 20 µs per RK4 step of the RM-10.
  The tests check it against the reference.

The third, ``'mujoco'``, is ``plant_mujoco.MujocoPlant`` (optional).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from ..dynamics import reference
from ..robot.model import Robot
from ..util.errors import HinfgenError, shown
from .friction import Friction

#: Largest RK4 sub-step chosen by :func:`default_substeps` (s).
MAX_SUBSTEP = 2.5e-4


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


def rk4_step(accel, q, qd, h):
    """One classical RK4 step of ``q̈ = accel(q, q̇)`` of length ``h``, in the second-order form
    (``q`` advanced with the stages' accelerations). The same arithmetic serves NumPy arrays
    (:class:`ReferencePlant`) and CasADi symbols (:class:`CasadiPlant`'s compiled step)."""
    k1 = accel(q, qd)
    k2 = accel(q + h / 2 * qd, qd + h / 2 * k1)
    k3 = accel(q + h / 2 * qd + h**2 / 4 * k1, qd + h / 2 * k2)
    k4 = accel(q + h * qd + h**2 / 2 * k2, qd + h * k3)
    return q + h * qd + h**2 / 6 * (k1 + k2 + k3), qd + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


class Plant:
    """Forward dynamics of the true robot, eq. (6): ``M q̈ = u − F_v q̇ − (V + G)``, with stuck joints.

    ``u`` is every torque that does not depend on the state inside a step
    (controller torque, ``d_τ``, the Coulomb term of moving joints); ``fv``
    the viscous coefficients; ``mask`` 1 for free and 0 for stuck joints,
    whose acceleration is held at 0 (the rows and columns of stuck joints are
    removed from ``M``: ``q̈_F = M_FF⁻¹ (u − F_v q̇ − V − G)_F``).

    A back end gives :meth:`terms` and :meth:`accel`; the RK4 steps are :func:`rk4_step`'s.
    """

    compiled = False

    def __init__(self, robot: Robot):
        self.robot = reference.full_model(robot)
        self.n = self.robot.ndof

    def terms(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """``(M(q), V(q, q̇) + G(q))`` of the true robot."""
        raise NotImplementedError

    def accel(self, q, qd, u, fv=None, mask=None) -> np.ndarray:
        """Joint accelerations ``q̈`` (stuck joints: 0)."""
        raise NotImplementedError

    def rk4(self, q, qd, u, fv, mask, h) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step of length ``h`` with ``u``, ``fv``, ``mask`` held."""
        return rk4_step(lambda p, v: self.accel(p, v, u, fv, mask), q, qd, h)

    def rk4_steps(self, q, qd, U, fv, mask, h) -> tuple[np.ndarray, np.ndarray]:
        """``len(U)`` RK4 steps with the i-th row of ``U`` held during step i."""
        for row in np.asarray(U, dtype=float):
            q, qd = self.rk4(q, qd, row, fv, mask, h)
        return q, qd

    def integrator(self, friction: Friction | None, dt: float, substeps: int) -> "Integrator":
        return Integrator(self, friction, dt, substeps)


class ReferencePlant(Plant):
    """The plant evaluated by ``hinfgen.dynamics.reference`` (CRBA + recursive Newton-Euler in NumPy)."""

    def terms(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        return (reference.mass_matrix(self.robot, q, full=True), reference.rnea(self.robot, q, qd, np.zeros(self.n)))

    def accel(self, q, qd, u, fv=None, mask=None) -> np.ndarray:
        n = self.n
        fv = np.zeros(n) if fv is None else fv
        mask = np.ones(n) if mask is None else mask
        rhs = np.asarray(u, dtype=float) - fv * qd
        if np.all(mask == 1):
            return reference.forward_dynamics(self.robot, q, qd, rhs)
        M, bias = self.terms(q, qd)
        free = mask == 1
        out = np.zeros(n)
        out[free] = np.linalg.solve(M[np.ix_(free, free)], (rhs - bias)[free])
        return out


class CasadiPlant(Plant):
    """The plant as CasADi SX graphs: ``M`` from ``graphs.mass_matrix_function``, ``V + G`` from the
    Newton-Euler graph of ``lawgraph.control_law_function`` with zero gains, the acceleration solved
    symbolically and one :func:`rk4_step` of it as a graph of its own.

    The three functions are compiled to C with CasADi's code generator and the system C compiler,
    cached under the hash of the source (RM-10: 20 µs per RK4 step against 87 µs in CasADi's virtual
    machine and 19 ms with the reference); ``compiled='auto'`` falls back to the virtual machine when
    that fails, ``False`` never compiles.
    """

    FUNCTIONS = ("plant_accel", "plant_terms", "plant_rk4")

    def __init__(self, robot: Robot, compiled: bool | str = "auto"):
        super().__init__(robot)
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

    def _graphs(self) -> dict:
        import casadi as ca

        from ..codegen import lawgraph
        from ..dynamics import graphs

        n = self.n
        zero = np.zeros((n, 3 * n))
        bias_fn = lawgraph.control_law_function(self.robot, zero, zero, zero)  # V(q, q̇) + G(q)
        mass_fn = graphs.mass_matrix_function(self.robot)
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
        p_next, v_next = rk4_step(lambda p, v: accel(p, v, u, fv, mask), x[:n], x[n:], h)
        step = ca.Function("plant_rk4", [x, u, fv, mask, h], [ca.vertcat(p_next, v_next)])
        return {"plant_accel": accel, "plant_terms": terms, "plant_rk4": step}

    def terms(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        M, bias = self._terms(q, qd)
        return M.reshape(self.n, self.n).copy(), bias.copy()

    def accel(self, q, qd, u, fv=None, mask=None) -> np.ndarray:
        n = self.n
        fv = np.zeros(n) if fv is None else fv
        mask = np.ones(n) if mask is None else mask
        return self._accel(q, qd, u, fv, mask)[0].copy()

    def rk4(self, q, qd, u, fv, mask, h) -> tuple[np.ndarray, np.ndarray]:
        x = self._step(np.concatenate([q, qd]), u, fv, mask, h)[0]
        return x[: self.n].copy(), x[self.n :].copy()


#: The plants ``hinfgen simulate --plant`` can name, besides ``mujoco`` (``plant_mujoco``, optional).
PLANT_CLASSES = {"casadi": CasadiPlant, "reference": ReferencePlant}


def make_plant(robot: Robot, backend: str):
    """The plant ``backend`` names: :class:`CasadiPlant`, :class:`ReferencePlant` or MuJoCo's."""
    if backend == "mujoco":
        from .plant_mujoco import MujocoPlant

        return MujocoPlant(robot)
    if backend not in PLANT_CLASSES:
        raise HinfgenError(f"the plant must be one of {', '.join(PLANT_CLASSES)}, mujoco; got {shown(backend)}")
    return PLANT_CLASSES[backend](robot)


PLANT_CFLAGS = ("-O1", "-shared", "-fPIC")


def _compile_functions(functions: dict) -> dict:
    """CasADi C code of ``functions``, compiled once per source (``util.cache.cached``)."""
    import hashlib
    import os
    import subprocess

    import casadi as ca

    from ..util.cache import cached

    with tempfile.TemporaryDirectory(prefix="hinfgen-plant-") as scratch:
        generator = ca.CodeGenerator("hinfgen_plant.c")
        for name in sorted(functions):
            generator.add(functions[name])
        generator.generate(scratch + os.sep)
        source = Path(scratch) / "hinfgen_plant.c"
        compiler = os.environ.get("CC", "cc")
        key = hashlib.sha256(source.read_bytes() + " ".join((compiler,) + PLANT_CFLAGS).encode()).hexdigest()

        def build(out: Path) -> None:
            command = [compiler, *PLANT_CFLAGS, str(source), "-o", str(out / "hinfgen_plant.so"), "-lm"]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                raise HinfgenError(f"compiling the plant failed:\n{' '.join(command)}\n{result.stderr[:2000]}")

        library = cached("plant", key, build) / "hinfgen_plant.so"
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
