"""Optimised excitation (Swevers et al. 1997; identification notes, section 3).

The Fourier coefficients (``excitation.Fourier``: q0, a, b) minimise log cond(W_b), W_b the
base regressor (``regressor``, ``baseparams``: link, armature and friction columns) stacked at
``POINTS`` instants of one period, by SLSQP from several seeds. The trajectory starts at rest
(q̇(0) = sum_l a_il = 0, q̈(0) = w_f sum_l l b_il = 0, linear equalities) and keeps, at the same
instants, within ``1 - MARGIN`` of the position, velocity, acceleration and torque limits
(torques of the nominal model: Y phi). q, q̇, q̈ are linear in the coefficients; the gradient
of log cond is ``u_1 v_1^T / s_1 - u_r v_r^T / s_r`` pulled back through the regressor by
CasADi's reverse mode, and the torque constraints' Jacobian is CasADi's too.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Callable

import casadi as ca
import numpy as np
import scipy.optimize
from threadpoolctl import threadpool_limits

from . import baseparams
from ..util.errors import HinfgenError
from .excitation import Fourier
from ..robot.model import Robot
from .regressor import build_regressor, drive_columns, standard_parameters

POINTS = 100  # instants per period where W_b and the limits are evaluated
MARGIN = 0.03  # the limits are kept with this relative margin between the instants
SHRINK, SHRINK_STEPS = 0.98, 40  # a final iterate outside the limits is scaled down about q0 by these
CHECK_POINTS = 2000  # instants per period where the final margins are measured


@dataclasses.dataclass(frozen=True)
class ExcitationLimits:
    position: np.ndarray  # (n, 2)
    velocity: np.ndarray  # (n,)
    acceleration: np.ndarray  # (n,)
    torque: np.ndarray | None  # (n,) or None when the robot gives none


def limits_of(robot: Robot, max_velocity: float | None = None, max_acceleration: float | None = None,
              default_acceleration_factor: float = 2.0) -> ExcitationLimits:
    """The limits from the robot file, velocity and acceleration overridable; refuse what is missing."""
    missing = [j.name for j in robot.joints if j.limits.position is None]
    if missing:
        raise HinfgenError(f"{robot.name}: joints {', '.join(missing)} have no position limits "
                           "(limits.position in the robot file); an excitation must stay inside them")
    velocity = []
    for joint in robot.joints:
        v = max_velocity if max_velocity is not None else joint.limits.velocity
        if v is None:
            raise HinfgenError(f"{robot.name}: joint {joint.name} has no velocity limit (limits.velocity in "
                               "the robot file); give --max-velocity")
        velocity.append(v)
    velocity = np.array(velocity, float)
    acceleration = (np.full(robot.ndof, max_acceleration) if max_acceleration is not None
                    else default_acceleration_factor * velocity)
    return ExcitationLimits(np.array([j.limits.position for j in robot.joints], float), velocity, acceleration,
                            robot.torque_limits)


@dataclasses.dataclass(frozen=True, eq=False)
class Excitation:
    fourier: Fourier
    condition_number: float
    margins: dict
    seeds: list  # (seed, condition number, iterations)
    seconds: float


def _linear_maps(omega: float, harmonics: int, n: int, t: np.ndarray):
    """Matrices B (len(t) n x nx) with q = Bq x etc., x = (q0, a row-major, b row-major)."""
    wl = omega * np.arange(1, harmonics + 1)
    s, c = np.sin(np.outer(t, wl)), np.cos(np.outer(t, wl))
    eye = np.eye(n)

    def block(coef_a, coef_b, offset):
        # rows (k, i): state k, joint i
        out = np.zeros((t.size, n, n * (1 + 2 * harmonics)))
        out[:, :, :n] = offset * eye
        out[:, :, n:n + n * harmonics] = np.einsum("ij,kl->kijl", eye, coef_a).reshape(t.size, n, -1)
        out[:, :, n + n * harmonics:] = np.einsum("ij,kl->kijl", eye, coef_b).reshape(t.size, n, -1)
        return out.reshape(t.size * n, -1)

    return block(s / wl, -c / wl, 1.0), block(c, s, 0.0), block(-s * wl, c * wl, 0.0)


def _unpack(x: np.ndarray, n: int, harmonics: int, omega: float) -> Fourier:
    return Fourier(omega, x[:n].copy(), x[n:n + n * harmonics].reshape(n, harmonics).copy(),
                   x[n + n * harmonics:].reshape(n, harmonics).copy())


def margins_of(robot: Robot, fourier: Fourier, limits: ExcitationLimits, regressor=None) -> dict:
    """Smallest distance to every limit over one period, per joint (finely sampled)."""
    reg = regressor or build_regressor(robot)
    t = np.linspace(0, fourier.period, CHECK_POINTS, endpoint=False)
    q, qd, qdd = fourier.evaluate(t)
    out = {
        "position": np.minimum(q.min(0) - limits.position[:, 0], limits.position[:, 1] - q.max(0)).tolist(),
        "velocity": (limits.velocity - np.abs(qd).max(0)).tolist(),
        "acceleration": (limits.acceleration - np.abs(qdd).max(0)).tolist(),
    }
    if limits.torque is not None:
        tau = reg.evaluate(q, qd, qdd) @ standard_parameters(robot)
        out["torque"] = (limits.torque - np.abs(tau).max(0)).tolist()
    return out


@threadpool_limits.wrap(limits=1, user_api="blas")  # small SVDs: BLAS threads only cost (15x on 2 loaded cores)
def optimise(robot: Robot, limits: ExcitationLimits, period: float = 10.0, harmonics: int = 5,
             seeds: int = 3, max_iterations: int = 50, progress: Callable[[str], None] = lambda _: None) -> Excitation:
    start = time.perf_counter()
    n = robot.ndof
    omega = 2 * np.pi / period
    reg = build_regressor(robot)
    base = baseparams.numeric(reg)
    t = np.arange(POINTS) * period / POINTS
    bq, bqd, bqdd = _linear_maps(omega, harmonics, n, t)
    nx = bq.shape[1]
    x_sym = ca.MX.sym("x", nx)

    def states(matrix):
        return ca.reshape(ca.mtimes(ca.DM(matrix), x_sym), n, POINTS)

    mapped = reg.function.map(POINTS, "serial")
    links_of = ca.Function("links", [x_sym], [mapped(states(bq), states(bqd), states(bqdd))])  # n x 10n POINTS
    links_reverse = links_of.reverse(1)
    phi = standard_parameters(robot)
    q_s, qd_s, qdd_s = (ca.SX.sym(k, n) for k in ("q", "qd", "qdd"))
    tau_s = ca.mtimes(reg.function(q_s, qd_s, qdd_s), ca.DM(phi[:10 * n]))
    torque_map = ca.Function("torque", [q_s, qd_s, qdd_s], [tau_s, ca.jacobian(tau_s, ca.vertcat(q_s, qd_s, qdd_s))]
                             ).map(POINTS, "serial")
    maps = np.stack([m.reshape(POINTS, n, nx) for m in (bq, bqd, bqdd)], axis=2)  # (POINTS, n, 3, nx)

    def torque_links(x):
        tau, jac = torque_map(*((b @ x).reshape(POINTS, n).T for b in (bq, bqd, bqdd)))
        jac = np.asarray(jac).reshape(n, POINTS, 3, n).transpose(1, 0, 2, 3)  # (k, i, kind, j)
        return np.asarray(tau).T.reshape(-1), np.einsum("kiaj,kjax->kix", jac, maps).reshape(POINTS * n, nx)

    drive_phi = phi[10 * n:].reshape(n, 4)
    independent = base.independent

    def rows(x):
        block = np.asarray(links_of(x)).reshape(n, POINTS, 10 * n).transpose(1, 0, 2)
        qd, qdd = (bqd @ x).reshape(POINTS, n), (bqdd @ x).reshape(POINTS, n)
        return np.concatenate([block, drive_columns(qd, qdd)], axis=2)

    def objective(x):
        w = rows(x)[:, :, independent].reshape(POINTS * n, -1)
        u, s, vt = np.linalg.svd(w, full_matrices=False)
        if s[-1] <= 0:
            return 1e3, np.zeros(nx)
        g = np.outer(u[:, 0], vt[0]) / s[0] - np.outer(u[:, -1], vt[-1]) / s[-1]
        full = np.zeros((POINTS, n, 14 * n))
        full[:, :, independent] = g.reshape(POINTS, n, -1)
        adj = full[:, :, :10 * n].transpose(1, 0, 2).reshape(n, POINTS * 10 * n)
        grad = np.asarray(links_reverse(x, 0, adj)).reshape(-1)
        drive = full[:, :, 10 * n:].reshape(POINTS, n, n, 4)
        grad += bqdd.T @ np.einsum("kii->ki", drive[..., 0]).reshape(-1)
        grad += bqd.T @ np.einsum("kii->ki", drive[..., 1]).reshape(-1)
        return float(np.log(s[0] / s[-1])), grad

    keep = 1.0 - MARGIN
    lo, hi = limits.position[:, 0], limits.position[:, 1]
    span = keep * (hi - lo) / 2
    centre = (hi + lo) / 2
    velocity, acceleration = np.tile(keep * limits.velocity, POINTS), np.tile(keep * limits.acceleration, POINTS)
    lin_a = np.vstack([bq, -bq, bqd, -bqd, bqdd, -bqdd])
    lin_b = np.concatenate([-(np.tile(centre - span, POINTS)), np.tile(centre + span, POINTS),
                            velocity, velocity, acceleration, acceleration])
    constraints = [{"type": "ineq", "fun": lambda x: lin_a @ x + lin_b, "jac": lambda x: lin_a}]
    if limits.torque is not None:
        t_max = np.tile(keep * limits.torque, POINTS)
        drive_rows = (bqdd * np.tile(drive_phi[:, 0], POINTS)[:, None]
                      + bqd * np.tile(drive_phi[:, 1], POINTS)[:, None])  # armature and viscous torques
        coulomb = np.tile(np.maximum(drive_phi[:, 2], -drive_phi[:, 3]), POINTS)

        cache = {}

        def torque(x):
            key = x.tobytes()
            if key not in cache:
                tau, jac = torque_links(x)
                cache.clear()
                cache[key] = (tau + drive_rows @ x, jac + drive_rows)
            return cache[key]

        constraints.append({"type": "ineq", "fun": lambda x: np.concatenate([t_max - coulomb - torque(x)[0],
                                                                              t_max - coulomb + torque(x)[0]]),
                            "jac": lambda x: np.vstack([-torque(x)[1], torque(x)[1]])})
    rest = np.zeros((2 * n, nx))
    for i in range(n):
        rest[i, n + i * harmonics:n + (i + 1) * harmonics] = 1.0
        first_b = n + n * harmonics + i * harmonics
        rest[n + i, first_b:first_b + harmonics] = np.arange(1, harmonics + 1)
    constraints.append({"type": "eq", "fun": lambda x: rest @ x, "jac": lambda x: rest})

    def feasible(x):
        return all(np.all(c["fun"](x) >= 0) for c in constraints if c["type"] == "ineq")

    best, tried = None, []
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        x0 = np.concatenate([centre, 0.2 * rng.normal(size=2 * n * harmonics) * np.repeat(
            np.tile(limits.velocity, 2), harmonics) / harmonics])
        x0 -= np.linalg.pinv(rest) @ (rest @ x0)  # at rest at t = 0
        shrink = max(1.0, float(np.max(np.abs(bqd @ x0) / velocity)),
                     float(np.max(np.abs(bq @ x0 - np.tile(centre, POINTS)) / np.tile(span, POINTS))))
        x0[n:] /= 1.5 * shrink
        result = scipy.optimize.minimize(objective, x0, jac=True, method="SLSQP", constraints=constraints,
                                         options={"maxiter": max_iterations, "ftol": 1e-6})
        x, shrunk = result.x.copy(), 0
        while not feasible(x) and shrunk < SHRINK_STEPS:  # scale the motion about q0 into the limits
            x[n:] *= SHRINK
            shrunk += 1
        cond = float(np.exp(objective(x)[0]))
        ok = feasible(x)
        tried.append((seed, cond, int(result.nit), ok))
        note = f", amplitude x {SHRINK ** shrunk:.3g} to stay within the limits" if shrunk and ok else ""
        progress(f"seed {seed}: cond(W_b) = {cond:.4g} after {result.nit} SLSQP iterations "
                 f"({result.message.rstrip('.')}){note}"
                 f"{'' if ok else ' (outside the limits, discarded)'} ({time.perf_counter() - start:.1f} s)")
        if ok and (best is None or cond < best[1]):
            best = (x, cond)
    if best is None:
        raise HinfgenError("no seed found an excitation within the limits; widen the limits or change "
                           "--period / --harmonics")
    fourier = _unpack(best[0], n, harmonics, omega)
    return Excitation(fourier, best[1], margins_of(robot, fourier, limits, reg), tried, time.perf_counter() - start)
