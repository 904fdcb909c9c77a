"""Identification of a robot's dynamic parameters from measured motion (docs/theory.md §8).

measurements -> ``preprocess`` (resample, zero-phase filter, differentiate, parallel-filter tau)
-> regressor rows (``regressor``) -> base columns (``baseparams``: Gautier's QR of the model)
-> OLS and WLS with standard deviations, unexcited base parameters named (``estimation``)
-> the physically consistent standard parameters (SDP) -> validation on other files.
The Coulomb columns are filtered in parallel with tau (``preprocess``), so no sample near
q̇ = 0 has to be dropped.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np
from threadpoolctl import threadpool_limits

from ..robot.model import Robot
from ..util.errors import HinfgenError
from . import baseparams, estimation
from .measurements import Measurement
from .preprocess import Samples, prepare
from .regressor import Regressor, build_regressor, robot_with_parameters, standard_parameters


def rms_error(predicted: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Per joint RMS of the torque error, (n,)."""
    return np.sqrt(np.mean((predicted - measured) ** 2, axis=0))


def relative_rms_error(predicted: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Per joint RMS of the error over the RMS of the measured torque, (n,)."""
    return rms_error(predicted, measured) / np.sqrt(np.mean(measured**2, axis=0))


def total_relative_error(predicted: np.ndarray, measured: np.ndarray) -> float:
    """|tau_hat - tau| / |tau| over every joint and sample."""
    return float(np.linalg.norm(predicted - measured) / np.linalg.norm(measured))


@dataclasses.dataclass(frozen=True, eq=False)
class Validation:
    """The torques of other data predicted by the consistent model and by the unconstrained
    (weighted least-squares) base parameters: what consistency costs, measured."""

    file: str
    sha256: str
    measured: np.ndarray  # (N, n) filtered torques
    predicted: np.ndarray  # (N, n) of the consistent model
    predicted_ls: np.ndarray  # (N, n) of the least-squares base parameters

    @property
    def rms(self) -> np.ndarray:
        return rms_error(self.predicted, self.measured)

    @property
    def relative_rms(self) -> np.ndarray:
        return relative_rms_error(self.predicted, self.measured)

    @property
    def total_relative(self) -> float:
        return total_relative_error(self.predicted, self.measured)

    @property
    def rms_ls(self) -> np.ndarray:
        return rms_error(self.predicted_ls, self.measured)

    @property
    def relative_rms_ls(self) -> np.ndarray:
        return relative_rms_error(self.predicted_ls, self.measured)

    @property
    def total_relative_ls(self) -> float:
        return total_relative_error(self.predicted_ls, self.measured)

    @property
    def cost_of_consistency(self) -> float:
        """Consistent over unconstrained total relative error (1: consistency costs nothing)."""
        return self.total_relative / self.total_relative_ls


@dataclasses.dataclass(frozen=True, eq=False)
class Identification:
    robot: Robot  # the identified, physically consistent robot
    prior: Robot
    base: baseparams.BaseParameters
    least_squares: estimation.LeastSquares
    consistent: estimation.Consistent
    data: list  # (file, sha256)
    rows: int
    residual_rms: np.ndarray  # (n,) of the consistent model on the identification data
    measured: np.ndarray  # (N, n) filtered torques of the identification data
    predicted: np.ndarray  # (N, n) the consistent model's torques there
    predicted_ls: np.ndarray  # (N, n) the least-squares base parameters' torques there
    validations: list
    notes: tuple
    seconds: float
    inseparable: dict  # drive (and offset) parameter index -> the base parameters it is only seen in
    kept_prior: bool  # the inseparable ones left at the input file's values (else regrouped: 0)

    @property
    def torque_offset(self) -> np.ndarray | None:
        """(n,) the identified torque offsets, or None when they were not identified."""
        n = self.robot.ndof
        return self.consistent.phi[14 * n :] if self.consistent.phi.size > 14 * n else None

    def inseparable_report(self) -> list[str]:
        """One line per inseparable drive parameter: which, why, and what was done."""
        names = self.base.names
        prior = standard_parameters(self.prior)
        out = []
        for k, groups in self.inseparable.items():
            kind = {
                "Ia": "armature",
                "Fv": "viscous friction",
                "Fc+": "Coulomb friction Tc+",
                "Fc-": "Coulomb friction Tc-",
                "offset": "torque offset",
            }[names[k].rsplit("_", 1)[0]]
            joint = names[k].rsplit("_", 1)[1]
            seen = "; ".join(groups) if groups else "nothing (it never acts)"
            kept = self.kept_prior and k < prior.size
            done = (
                f"left at the input file's value {prior[k]:.4g} (--keep-prior)"
                if kept
                else "regrouped: set to 0, the combination is carried by the parameters it is grouped with"
            )
            out.append(
                f"joint {joint}: the {kind} ({names[k]}) cannot be separated by any data: it acts only "
                f"through {seen}; {done}"
            )
        return out

    @property
    def residual_rms_ls(self) -> np.ndarray:
        return rms_error(self.predicted_ls, self.measured)

    @property
    def theta_consistent(self) -> np.ndarray:
        return self.base.K @ self.consistent.phi

    def unexcited(self) -> list[str]:
        labels = self.base.labels()
        return [labels[k] for k in np.flatnonzero(~self.least_squares.excited)]


def _rows_of(reg: Regressor, samples: Samples, offsets: bool) -> np.ndarray:
    """(N, n, p) regressor rows, with a unit column per joint's torque offset when ``offsets``."""
    rows = reg.evaluate(samples.q, samples.qd, samples.qdd, samples.coulomb)
    if offsets:
        rows = np.concatenate([rows, np.broadcast_to(np.eye(reg.ndof), (samples.count, reg.ndof, reg.ndof))], axis=2)
    return rows


def _rows(reg: Regressor, samples: Samples, offsets: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stacked regressor rows, torques and the joint of every row."""
    w = _rows_of(reg, samples, offsets)
    return w.reshape(-1, w.shape[2]), samples.tau.reshape(-1), np.tile(np.arange(reg.ndof), samples.count)


def _regrouped(prior: np.ndarray, base: baseparams.BaseParameters, indices: list[int]) -> np.ndarray:
    """The prior with the parameters ``indices`` at 0 and what they contributed moved onto the others
    of their base parameters (K phi unchanged): phi - phi_k d, d in the null space of K with d_k = 1."""
    out = prior.copy()
    others = [j for j in range(prior.size) if j not in indices]
    for k in indices:
        out[others] += out[k] * (np.linalg.pinv(base.K[:, others]) @ base.K[:, k])
        out[k] = 0.0
    return out


@threadpool_limits.wrap(limits=1, user_api="blas")  # tall-thin least squares: BLAS threads only cost
def identify(
    robot: Robot,
    data: list[Measurement],
    cutoff: float,
    validate: list[Measurement] = (),
    progress: Callable[[str], None] = lambda _: None,
    torque_offset: bool = False,
    keep_prior: bool = False,
) -> Identification:
    """``torque_offset``: the measured torques carry a constant offset per joint (motor currents
    times the drive gains usually do), identified with the other parameters (``offset_i``, last in
    phi, unconstrained); it is not part of the identified robot. Without it an offset can only
    hide in the asymmetric Coulomb friction, where consistency (Tc+ >= 0 >= Tc-) refuses it.
    Drive parameters that no data can separate from the link parameters (``baseparams.inseparable``:
    a first joint's armature and the link's Jzz, ...) are regrouped (their prior set to 0, so the
    consistent estimate puts the combination on the link) unless ``keep_prior``."""
    start = time.perf_counter()
    n = robot.ndof
    progress(f"filtering {len(data)} file(s) at {cutoff:g} Hz (zero-phase Butterworth, parallel on tau)")
    samples = Samples.join([prepare(m, cutoff) for m in data])
    checks = [(m, prepare(m, cutoff)) for m in validate]
    progress(f"regressor of {robot.name} ({n} joints, {10 * n} link + {4 * n} drive parameters)")
    reg = build_regressor(robot)
    base = baseparams.numeric(reg, offsets=torque_offset)
    w, y, joint = _rows(reg, samples, torque_offset)
    w_b = w[:, base.independent]
    if w_b.shape[0] < 2 * base.rank:
        raise HinfgenError(
            f"{samples.count} samples give {w_b.shape[0]} regression rows, too few for the "
            f"{base.rank} base parameters of {robot.name} (at least {2 * base.rank} rows are "
            "needed; record a longer experiment)"
        )
    progress(f"least squares: {w_b.shape[0]} rows, {base.rank} base parameters")
    ls = estimation.least_squares(w_b, y, joint, n, base.scale)
    weight = ls.joint_weight[joint]
    progress("physically consistent parameters (SDP, Clarabel)")
    prior = np.concatenate([standard_parameters(robot), np.zeros(n if torque_offset else 0)])
    inseparable = baseparams.inseparable(base, range(10 * n, len(base.names)))
    if not keep_prior:
        prior = _regrouped(prior, base, list(inseparable))
    sdp = estimation.consistent(w_b * weight[:, None], y * weight, base, n, prior)
    identified = robot_with_parameters(robot, sdp.phi[: 14 * n])
    fitted = _rows_of(reg, samples, torque_offset) @ sdp.phi
    residual = fitted - samples.tau
    theta_ls = np.where(ls.excited, ls.theta, base.K @ prior)
    fitted_ls = _rows_of(reg, samples, torque_offset)[:, :, base.independent] @ theta_ls
    validations = []
    for m, s in checks:
        rows = _rows_of(reg, s, torque_offset)
        validations.append(Validation(m.file, m.sha256, s.tau, rows @ sdp.phi, rows[:, :, base.independent] @ theta_ls))
    return Identification(
        identified,
        robot,
        base,
        ls,
        sdp,
        [(m.file, m.sha256) for m in data],
        w_b.shape[0],
        np.sqrt(np.mean(residual**2, axis=0)),
        samples.tau,
        fitted,
        fitted_ls,
        validations,
        samples.notes + tuple(n for _, s in checks for n in s.notes),
        time.perf_counter() - start,
        inseparable,
        keep_prior,
    )
