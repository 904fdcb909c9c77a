"""The falsifier: search d_τ(t) for the largest ‖z‖₂/‖d_τ‖₂, against the certified bound γ·ρ (docs/theory.md §0, §5, §10).

The certificate (eq. 3 with x(0) = 0, docs/theory.md §0): ``∫|z|² ≤ γ² ∫|d|²`` with ``d = ρ d_τ``, so
``‖z‖₂ / ‖d_τ‖₂ ≤ γ·ρ`` for every disturbance when the plant is the model and the law runs in continuous
time. :class:`Falsifier` evaluates that ratio for a disturbance that is piecewise constant over
``pieces`` equal intervals of ``horizon`` seconds (then 0 for ``tail`` seconds, so what the disturbance
leaves in the state counts), bounded per joint by ``amplitude`` (N m), along the paper's reference (or at
a held posture):

* in continuous time: the generated ``<p>_control_law`` at every RK4 stage of a fine step
  (``fastloop.run_continuous``, the set-up of ``sim.dissipation``), ``|z|² = xᵀ Z x`` of
  ``dissipation._z_matrix``, quadratures inside the RK4;
* at the controller's dt: the generated ``<p>_step`` with its zero-order hold (``fastloop.run``),
  ``|z|²`` on the true state at the samples (trapezoid), ``∫e`` by the trapezoid rule.

The optimiser is CMA-ES (``cma``): a derandomised evolution strategy that needs no gradient (the
sampled loop has none), handles box bounds and a few hundred dimensions, and evaluates a whole
population at once — one Dask task per disturbance. scipy's dual_annealing evaluates one point at
a time, which would leave the cluster idle. A random search with the same budget is the yardstick.
:func:`hinf_norm_of_linearisation` is the frequency sweep of the closed loop linearised at the
posture, the number the falsifier must approach when the disturbance is small.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from ..check.binding import load_controller
from ..codegen import render as codegen
from ..codegen.spec import ControllerSpec, Precision
from ..dynamics import reference
from ..robot.model import Robot
from ..sim.dissipation import _z_matrix
from ..sim.fastloop import FastLoop
from ..sim.l2gain import PiecewiseDisturbance, sampled_ratio
from ..sim.loop import make_design
from ..util.errors import HinfgenError


@dataclasses.dataclass(eq=False)
class Falsifier:
    """One falsification set-up; picklable (its loop compiles where it is used)."""

    robot: Robot
    plant: Robot
    design: object
    loop: FastLoop
    Z: np.ndarray
    bound: float
    q_start: np.ndarray  # the reference: a quintic from q_start to q_end in traj_time (a hold when equal)
    q_end: np.ndarray
    traj_time: float
    reference: np.ndarray  # its samples (q_r, q̇_r, q̈_r) every dt, from the generated trajectory
    amplitude: np.ndarray
    horizon: float
    tail: float
    pieces: int
    h: float
    dt: float

    @property
    def dimension(self) -> int:
        return self.pieces * self.robot.ndof

    def disturbance(self, theta) -> np.ndarray:
        """(pieces, n) torques of the search vector ``theta`` in [-1, 1]^(pieces·n), scaled so that its
        largest entry is ±1: every candidate uses the whole amplitude, and the search is over the shape
        of the disturbance (the ratio of a linear loop does not depend on its size)."""
        theta = np.clip(np.asarray(theta, dtype=float), -1.0, 1.0)
        peak = float(np.max(np.abs(theta)))
        return self.amplitude * (theta / peak if peak > 0 else theta).reshape(self.pieces, -1)

    def ratio_continuous(self, theta) -> float:
        per_piece = int(round(self.horizon / self.pieces / self.h))
        steps = int(round((self.horizon + self.tail) / self.h))
        z2, d2, diverged = self.loop.run_continuous(
            self.plant,
            self.Z,
            self.disturbance(theta),
            steps_per_piece=per_piece,
            h=self.h,
            steps=steps,
            q_start=self.q_start,
            q_end=self.q_end,
            traj_time=self.traj_time,
        )
        return math.inf if diverged else math.sqrt(z2 / d2) if d2 > 0 else 0.0

    def ratio_sampled(self, theta, substeps: int = 4) -> float:
        """The ratio with the generated ``<p>_step`` every dt (zero-order hold), as ``hinfgen simulate
        --disturbance`` measures it (``l2gain.sampled_ratio``)."""
        n, dt = self.robot.ndof, self.dt
        per_piece = int(round(self.horizon / self.pieces / dt))
        steps = self.reference.shape[0] - 1
        pieces = self.disturbance(theta)
        per_sample = np.zeros((steps, n))
        per_sample[: per_piece * self.pieces] = np.repeat(pieces, per_piece, axis=0)
        external = np.repeat(per_sample[:, None, :], substeps, axis=1)
        run = self.loop.run(
            self.plant, None, self.reference, dt=dt, substeps=substeps, q0=self.q_start, external=external
        )
        if run.diverged:
            return math.inf
        d2 = self.piecewise(theta).l2_squared(steps * dt)
        return sampled_ratio(dt, run.q - self.reference[:, :n], run.qd - self.reference[:, n : 2 * n], self.Z, d2)

    def piecewise(self, theta) -> PiecewiseDisturbance:
        """The disturbance as ``l2gain.PiecewiseDisturbance`` (what the CSV holds)."""
        step = self.horizon / self.pieces
        times = np.arange(self.pieces + 1) * step
        return PiecewiseDisturbance(times, np.vstack([self.disturbance(theta), np.zeros(self.robot.ndof)]))

    def ratio(self, theta, mode: str) -> float:
        return self.ratio_continuous(theta) if mode == "continuous" else self.ratio_sampled(theta)

    def disturbance_csv(self, theta) -> str:
        """The disturbance as a CSV ``time, tau1..taun`` (``l2gain``: each row holds until the next, the
        last, all zero, to the end), for ``hinfgen simulate --disturbance``."""
        d = self.piecewise(theta)
        lines = ["time," + ",".join(f"tau{i + 1}" for i in range(self.robot.ndof))]
        lines += [f"{float(t)!r}," + ",".join(repr(float(v)) for v in row) for t, row in zip(d.times, d.values)]
        return "\n".join(lines) + "\n"


def prepare(
    robot: Robot,
    *,
    plant: Robot | None = None,
    posture=None,
    amplitude: float = 0.1,
    horizon: float = 4.0,
    tail: float = 2.0,
    pieces: int = 8,
    h: float = 2.5e-4,
    dt: float = 1e-3,
    precision: Precision = "double",
) -> Falsifier:
    """The Table 2 H∞ PID of ``robot`` (its own model reduction) against ``plant`` (default: the full model
    of ``robot`` itself, where the bound must hold). The reference is the paper's (the quintic from 0 to
    the paper's final posture in 4.3 s, as ``hinfgen simulate``), or a hold at ``posture``;
    ``amplitude``: the bound of |d_τ| per joint as a fraction of its torque limit (50 N m per unit
    without limits). The run lasts ``horizon + tail`` s."""
    import tempfile
    from pathlib import Path

    from ..sim.scenario import PAPER_TRANSITION, Scenario

    n = robot.ndof
    design = make_design("pid", n)
    for name, value in (("horizon", horizon), ("tail", tail), ("h", h), ("dt", dt), ("amplitude", amplitude)):
        if not (value > 0 and math.isfinite(value)):
            raise HinfgenError(f"{name} must be a positive number, got {value!r}")
    piece = horizon / pieces
    for step, name in ((h, "the fine step"), (dt, "dt")):
        if abs(piece / step - round(piece / step)) > 1e-9 or abs(tail / step - round(tail / step)) > 1e-9:
            raise HinfgenError(
                f"horizon / pieces ({piece:g} s) and the tail must be whole multiples of {name} ({step:g} s)"
            )
    rendered = codegen.render(ControllerSpec(robot=robot, design=design, dt=dt, precision=precision))
    with tempfile.TemporaryDirectory(prefix="hinfgen-falsify-") as tmp:
        controller = load_controller(codegen.write(rendered, Path(tmp) / robot.name))
    if posture is None:
        q_start, q_end = Scenario().reference_postures(n)
        traj_time = PAPER_TRANSITION
    else:
        q_start = q_end = np.asarray(posture, dtype=float)
        traj_time = 1.0
    traj = controller.trajectory(q_start.astype(controller.dtype), q_end.astype(controller.dtype), traj_time)
    steps = int(round((horizon + tail) / dt))
    samples = np.array([np.concatenate([np.asarray(v, dtype=float) for v in traj(k * dt)]) for k in range(steps + 1)])
    full = reference.full_model(robot)
    limits = robot.torque_limits if robot.torque_limits is not None else np.full(n, 50.0)
    return Falsifier(
        robot=robot,
        plant=reference.full_model(plant) if plant is not None else full,
        design=design,
        loop=FastLoop(rendered.files, rendered.prefix, full),
        Z=_z_matrix(design),
        bound=float(design.gamma * design.rho),
        q_start=q_start,
        q_end=q_end,
        traj_time=traj_time,
        reference=samples,
        amplitude=amplitude * np.asarray(limits),
        horizon=horizon,
        tail=tail,
        pieces=pieces,
        h=h,
        dt=dt,
    )


def _evaluate(falsifier: Falsifier, thetas, mode: str) -> list[float]:
    return [falsifier.ratio(t, mode) for t in thetas]


class Evaluates(Protocol):
    """What the searches call: the ratios of a population of disturbances (``thetas``) in ``mode``
    (:class:`Evaluator`, or a wrapper of one that records them)."""

    falsifier: Falsifier

    def __call__(self, thetas: list, mode: str) -> list[float]: ...


class Evaluator:
    """Evaluates populations of disturbances, on a Dask client (one task per chunk) or here."""

    def __init__(self, falsifier: Falsifier, client=None, chunks: int = 1):
        self.falsifier, self.client, self.chunks = falsifier, client, chunks
        self.count = 0
        self.shared = client.scatter(falsifier, broadcast=True, hash=False) if client is not None else None

    def __call__(self, thetas: list, mode: str) -> list[float]:
        self.count += len(thetas)
        if self.client is None:
            return _evaluate(self.falsifier, thetas, mode)
        parts = [p for p in np.array_split(np.arange(len(thetas)), max(1, self.chunks)) if len(p)]
        futures = [self.client.submit(_evaluate, self.shared, [thetas[i] for i in p], mode, pure=False) for p in parts]
        return [r for f in futures for r in f.result()]


def cma_search(evaluate: Evaluates, mode: str, budget: int, seed: int, progress=None) -> tuple[float, np.ndarray]:
    """CMA-ES maximising the ratio within [-1, 1]^D, at most ``budget`` evaluations: ``(best, theta)``."""
    import cma

    D = evaluate.falsifier.dimension
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1.0, 1.0, D)
    options = {
        "bounds": [-1.0, 1.0],
        "seed": seed + 1,
        "verbose": -9,
        "maxfevals": budget,
        "popsize": max(4, min(4 + int(3 * math.log(D)), budget // 8)),
    }  # at least 8 generations
    es = cma.CMAEvolutionStrategy(x0, 0.6, options)
    best, best_theta, used = -math.inf, x0, 0
    while used < budget:
        thetas = es.ask(number=min(es.popsize, budget - used)) if budget - used < es.popsize else es.ask()
        ratios = evaluate([np.asarray(t) for t in thetas], mode)
        used += len(thetas)
        for t, r in zip(thetas, ratios):
            if math.isfinite(r) and r > best:
                best, best_theta = r, np.asarray(t)
        if len(thetas) == es.popsize:
            es.tell(thetas, [-r if math.isfinite(r) else -1e300 for r in ratios])
        if progress is not None:
            progress(mode, used, budget, best)
    return best, best_theta


def random_search(evaluate: Evaluates, mode: str, budget: int, seed: int, progress=None) -> tuple[float, np.ndarray]:
    """Uniform samples of [-1, 1]^D, the same budget: ``(best, theta)``."""
    rng = np.random.default_rng([seed, 1])
    thetas = [rng.uniform(-1.0, 1.0, evaluate.falsifier.dimension) for _ in range(budget)]
    ratios = evaluate(thetas, mode)
    i = int(np.argmax(ratios))
    if progress is not None:
        progress(f"random {mode}", budget, budget, ratios[i])
    return float(ratios[i]), thetas[i]


def hinf_norm_of_linearisation(falsifier: Falsifier, frequencies=None) -> tuple[float, float]:
    """‖G‖∞ from d_τ to z of the closed loop linearised at its held posture (the plant, the generated law):
    ``A`` by central differences, ``B = [M⁻¹; 0; 0]``, ``z = L x`` with ``LᵀL = Z``; a frequency sweep
    (0 and a log grid, then refined around the peak). Returns ``(norm, frequency of the peak in rad/s)``."""
    import tempfile
    from pathlib import Path

    f = falsifier
    n = f.robot.ndof
    if not np.array_equal(f.q_start, f.q_end):
        raise HinfgenError("the linearisation needs a held posture (prepare(..., posture=q))")
    with tempfile.TemporaryDirectory(prefix="hinfgen-falsify-") as tmp:
        path = Path(tmp) / "ctrl"
        path.mkdir()
        for name, text in f.loop.sources.items():
            if name.startswith(f.loop.prefix):
                (path / name).write_text(text)
        controller = load_controller(path)
    q0 = f.q_end
    zero = np.zeros(n)

    def xdot(x):
        ed, e, ei = x[:n], x[n : 2 * n], x[2 * n :]
        q, qd = q0 + e, ed
        tau = controller.control_law(
            *(np.ascontiguousarray(v, dtype=controller.dtype) for v in (q, qd, q0, zero, zero, ei))
        ).astype(float)
        qdd = reference.forward_dynamics(f.plant, q, qd, tau)
        return np.concatenate([qdd, ed, e])

    step = 1e-6
    A = np.column_stack([(xdot(step * unit) - xdot(-step * unit)) / (2 * step) for unit in np.eye(3 * n)])
    B = np.vstack([np.linalg.inv(reference.mass_matrix(f.plant, q0, full=True)), np.zeros((2 * n, n))])
    values, vectors = np.linalg.eigh((f.Z + f.Z.T) / 2)
    L = np.diag(np.sqrt(np.maximum(values, 0.0))) @ vectors.T

    def gain(w):
        return float(np.linalg.svd(L @ np.linalg.solve(1j * w * np.eye(3 * n) - A, B), compute_uv=False)[0])

    grid = np.concatenate([[0.0], np.logspace(-4, 4, 801)]) if frequencies is None else np.asarray(frequencies)
    gains = np.array([gain(w) for w in grid])
    i = int(np.argmax(gains))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    fine = np.linspace(lo, hi, 201)
    fine_gains = np.array([gain(w) for w in fine])
    j = int(np.argmax(fine_gains))
    return (float(fine_gains[j]), float(fine[j])) if fine_gains[j] >= gains[i] else (float(gains[i]), float(grid[i]))
