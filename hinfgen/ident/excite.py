"""Optimised excitation (Swevers et al. 1997; docs/theory.md §8).

The Fourier coefficients (``excitation.Fourier``: q0, a, b) minimise the column-scaled
condition number of the base regressor along ``POINTS`` instants of one period
(``excitecriterion``: unit-free, unlike cond(W_b), which is reported beside it), by SLSQP from
several seeds. The trajectory starts at rest and keeps, at the same instants and along the
ramp-in from the starting posture (``excitation.ramp_in``), within ``1 - MARGIN`` of the
position, velocity, acceleration and torque limits (``exciteconstraints``); a final iterate
outside them is scaled down about q0. ``random_excitation`` is the baseline: a random
trajectory of the same form, scaled to the largest amplitude within the same limits.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np
import scipy.optimize
from threadpoolctl import threadpool_limits

from ..robot.model import Robot
from ..util.errors import HinfgenError
from . import baseparams
from .excitation import Fourier, ramp_in
from .exciteconstraints import feasible, limit_constraint, rest_constraint, torque_constraint
from .excitecriterion import Criterion
from .excitemaps import fourier_maps, ramp_maps, rest_matrix, unpack
from .regressor import Regressor, build_regressor, standard_parameters

POINTS = 100  # instants per period where W_b and the limits are evaluated
RAMP_POINTS = 60  # instants of the ramp-in where its velocity and acceleration limits are evaluated
MARGIN = 0.03  # the limits are kept with this relative margin between the instants
SHRINK, SHRINK_STEPS = 0.98, 40  # a final iterate outside the limits is scaled down about q0 by these
CHECK_POINTS = 2000  # instants per period (and per ramp-in) where the final margins are measured


@dataclasses.dataclass(frozen=True)
class ExcitationLimits:
    position: np.ndarray  # (n, 2)
    velocity: np.ndarray  # (n,)
    acceleration: np.ndarray  # (n,)
    torque: np.ndarray | None  # (n,) or None when the robot gives none


def limits_of(
    robot: Robot,
    max_velocity: float | None = None,
    max_acceleration: float | None = None,
    default_acceleration_factor: float = 2.0,
) -> ExcitationLimits:
    """The limits from the robot file, velocity and acceleration overridable; refuse what is missing."""
    missing = [j.name for j in robot.joints if j.limits.position is None]
    if missing:
        raise HinfgenError(
            f"{robot.name}: joints {', '.join(missing)} have no position limits "
            "(limits.position in the robot file); an excitation must stay inside them"
        )
    velocity = []
    for joint in robot.joints:
        v = max_velocity if max_velocity is not None else joint.limits.velocity
        if v is None:
            raise HinfgenError(
                f"{robot.name}: joint {joint.name} has no velocity limit (limits.velocity in "
                "the robot file); give --max-velocity"
            )
        velocity.append(v)
    velocity = np.array(velocity, float)
    acceleration = (
        np.full(robot.ndof, max_acceleration)
        if max_acceleration is not None
        else default_acceleration_factor * velocity
    )
    return ExcitationLimits(
        np.array([j.limits.position for j in robot.joints], float), velocity, acceleration, robot.torque_limits
    )


@dataclasses.dataclass(frozen=True, eq=False)
class Excitation:
    fourier: Fourier
    condition_number: float  # cond(W_b)
    scaled_condition_number: float  # cond(W_b D), unit-norm columns: what is minimised
    margins: dict
    seeds: list  # (seed, scaled condition number, iterations, within the limits)
    seconds: float


def margins_of(robot: Robot, fourier: Fourier, limits: ExcitationLimits, regressor=None, start=None) -> dict:
    """Smallest distance to every limit over one period, per joint (finely sampled), and over the
    ramp-in from ``start`` (default: the excitation's own q(0)) for the velocity and acceleration."""
    reg = regressor or build_regressor(robot)
    t = np.linspace(0, fourier.period, CHECK_POINTS, endpoint=False)
    q, qd, qdd = fourier.evaluate(t)
    start = q[0] if start is None else np.asarray(start, float)
    _, ramp_qd, ramp_qdd = ramp_in(fourier, start, np.linspace(0, fourier.period, CHECK_POINTS))
    out = {
        "position": np.minimum(q.min(0) - limits.position[:, 0], limits.position[:, 1] - q.max(0)).tolist(),
        "velocity": (limits.velocity - np.abs(qd).max(0)).tolist(),
        "acceleration": (limits.acceleration - np.abs(qdd).max(0)).tolist(),
        "ramp_in_velocity": (limits.velocity - np.abs(ramp_qd).max(0)).tolist(),
        "ramp_in_acceleration": (limits.acceleration - np.abs(ramp_qdd).max(0)).tolist(),
    }
    if limits.torque is not None:
        tau = reg.evaluate(q, qd, qdd) @ standard_parameters(robot)
        out["torque"] = (limits.torque - np.abs(tau).max(0)).tolist()
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """What every seed shares: the criterion, the constraints, the centre of the position limits."""

    n: int
    harmonics: int
    omega: float
    regressor: Regressor
    criterion: Criterion
    constraints: list
    centre: np.ndarray

    def feasible(self, x: np.ndarray) -> bool:
        return feasible(self.constraints, x)

    def fourier(self, x: np.ndarray) -> Fourier:
        return unpack(x, self.n, self.harmonics, self.omega)


def _check_start(robot: Robot, limits: ExcitationLimits, start) -> np.ndarray | None:
    if start is None:
        return None
    start = np.asarray(start, float)
    if start.shape != (robot.ndof,) or not np.all(np.isfinite(start)):
        raise HinfgenError(f"the starting posture must be {robot.ndof} finite numbers, got {start.tolist()}")
    outside = [
        robot.joints[i].name
        for i in range(robot.ndof)
        if not limits.position[i, 0] <= start[i] <= limits.position[i, 1]
    ]
    if outside:
        raise HinfgenError(f"the starting posture is outside the position limits of {', '.join(outside)}")
    return start


def problem_of(robot: Robot, limits: ExcitationLimits, period: float, harmonics: int, start=None) -> Problem:
    n, omega = robot.ndof, 2 * np.pi / period
    reg = build_regressor(robot)
    # half a step off the period boundary, where the excitation is at rest and the Coulomb columns jump
    maps = fourier_maps(omega, harmonics, n, (np.arange(POINTS) + 0.5) * period / POINTS)
    ramp = ramp_maps(omega, harmonics, n, period, RAMP_POINTS, _check_start(robot, limits, start))
    keep = 1.0 - MARGIN
    constraints = [limit_constraint(maps, ramp, limits, keep)]
    if limits.torque is not None:
        constraints.append(torque_constraint(reg, robot, maps, limits.torque, keep))
    constraints.append(rest_constraint(n, harmonics))
    return Problem(
        n,
        harmonics,
        omega,
        reg,
        Criterion(reg, baseparams.numeric(reg), maps),
        constraints,
        limits.position.mean(axis=1),
    )


def _random_coefficients(problem: Problem, limits: ExcitationLimits, seed: int) -> np.ndarray:
    """q0 uniform in the middle half of the position limits (drawn again while the robot could not
    hold it still within the torque limits), a_il and b_il normal with standard deviation 1 / l
    (the harmonics' velocities decay like 1/l), at rest at t = 0 (projected onto the rest
    conditions), then each joint's motion scaled to its own position, velocity and acceleration
    limits (along one period)."""
    n, harmonics = problem.n, problem.harmonics
    rng = np.random.default_rng(seed)
    quarter = (limits.position[:, 1] - limits.position[:, 0]) / 4
    for _ in range(100):
        q0 = problem.centre + rng.uniform(-quarter, quarter)
        if problem.feasible(np.concatenate([q0, np.zeros(2 * n * harmonics)])):
            break
    decay = np.tile(np.tile(1.0 / np.arange(1, harmonics + 1), n), 2)
    x = np.concatenate([q0, decay * rng.normal(size=2 * n * harmonics)])
    rest = rest_matrix(n, harmonics)
    x -= np.linalg.pinv(rest) @ (rest @ x)
    fourier = problem.fourier(x)
    q, qd, qdd = fourier.evaluate(np.linspace(0, fourier.period, CHECK_POINTS, endpoint=False))
    room = np.minimum(limits.position[:, 1] - q0, q0 - limits.position[:, 0])
    joint = np.min(
        [room / np.abs(q - q0).max(0), limits.velocity / np.abs(qd).max(0), limits.acceleration / np.abs(qdd).max(0)],
        axis=0,
    )
    return np.concatenate([x[:n], (x[n:].reshape(2, n, harmonics) * joint[:, None]).reshape(-1)])


def _largest_within_limits(problem: Problem, x: np.ndarray, steps: int = 20) -> np.ndarray:
    """x with its motion about q0 scaled by the largest factor that keeps it within the limits: the
    affine limits' factor exactly, then bisection below it for the torques."""
    n = problem.n

    def scaled(factor):
        return np.concatenate([x[:n], factor * x[n:]])

    linear = problem.constraints[0]["fun"]
    at_rest, slope = linear(scaled(0.0)), linear(scaled(1.0)) - linear(scaled(0.0))
    shrinking = slope < 0
    high = float(np.min(at_rest[shrinking] / -slope[shrinking])) if np.any(shrinking) else 1e6
    if problem.feasible(scaled(high)):
        return scaled(high)
    low = 0.0
    for _ in range(steps):
        middle = (low + high) / 2
        low, high = (middle, high) if problem.feasible(scaled(middle)) else (low, middle)
    return scaled(low)


def _shrunk_into_limits(problem: Problem, x: np.ndarray) -> tuple[np.ndarray, int]:
    """SLSQP's last iterate, scaled down about q0 until it is within the limits (at most SHRINK_STEPS)."""
    x, shrunk = x.copy(), 0
    while not problem.feasible(x) and shrunk < SHRINK_STEPS:
        x[problem.n :] *= SHRINK
        shrunk += 1
    return x, shrunk


def random_excitation(
    robot: Robot,
    limits: ExcitationLimits,
    period: float,
    harmonics: int,
    seed: int,
    start=None,
    problem: Problem | None = None,
) -> Excitation:
    """The baseline: random coefficients of the same form (at rest at t = 0, 1/l decay of the
    harmonics), scaled to the largest amplitude within the same limits."""
    begin = time.perf_counter()
    problem = problem or problem_of(robot, limits, period, harmonics, start)
    x = _largest_within_limits(problem, _random_coefficients(problem, limits, 1000 + seed))
    plain, scaled = problem.criterion.condition_numbers(x)
    fourier = problem.fourier(x)
    return Excitation(
        fourier,
        plain,
        scaled,
        margins_of(robot, fourier, limits, problem.regressor, start),
        [(seed, scaled, 0, True)],
        time.perf_counter() - begin,
    )


def _one_seed(problem: Problem, limits: ExcitationLimits, seed: int, max_iterations: int):
    x0 = _largest_within_limits(problem, _random_coefficients(problem, limits, seed))
    x0[problem.n :] /= 1.5  # start inside the limits, not on them
    result = scipy.optimize.minimize(
        problem.criterion,
        x0,
        jac=True,
        method="SLSQP",
        constraints=problem.constraints,
        options={"maxiter": max_iterations, "ftol": 1e-6},
    )
    x, shrunk = _shrunk_into_limits(problem, result.x)
    return x, shrunk, result


@threadpool_limits.wrap(limits=1, user_api="blas")  # small SVDs: BLAS threads only cost (15x on 2 loaded cores)
def optimise(
    robot: Robot,
    limits: ExcitationLimits,
    period: float = 10.0,
    harmonics: int = 5,
    seeds: int = 3,
    max_iterations: int = 50,
    progress: Callable[[str], None] = lambda _: None,
    start=None,
) -> Excitation:
    """The best of ``seeds`` SLSQP runs (``start``: the posture the ramp-in begins at, default the
    excitation's own q(0))."""
    begin = time.perf_counter()
    problem = problem_of(robot, limits, period, harmonics, start)
    best, tried = None, []
    for seed in range(seeds):
        x, shrunk, result = _one_seed(problem, limits, seed, max_iterations)
        plain, scaled = problem.criterion.condition_numbers(x)
        ok = problem.feasible(x)
        tried.append((seed, scaled, int(result.nit), ok))
        note = f", amplitude x {SHRINK**shrunk:.3g} to stay within the limits" if shrunk and ok else ""
        progress(
            f"seed {seed}: scaled cond(W_b D) = {scaled:.4g} (plain cond(W_b) = {plain:.4g}) after "
            f"{result.nit} SLSQP iterations ({result.message.rstrip('.')}){note}"
            f"{'' if ok else ' (outside the limits, discarded)'} ({time.perf_counter() - begin:.1f} s)"
        )
        if ok and (best is None or scaled < best[2]):
            best = (x, plain, scaled)
    if best is None:
        raise HinfgenError(
            "no seed found an excitation within the limits; widen the limits or change --period / --harmonics"
        )
    fourier = problem.fourier(best[0])
    return Excitation(
        fourier,
        best[1],
        best[2],
        margins_of(robot, fourier, limits, problem.regressor, start),
        tried,
        time.perf_counter() - begin,
    )
