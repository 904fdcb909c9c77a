"""Identification of a robot's dynamic parameters from measured motion (issue 16, notes sections 4-5).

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

from . import baseparams, estimation
from ..util.errors import HinfgenError
from .measurements import Measurement
from ..robot.model import Robot
from .preprocess import Samples, prepare
from .regressor import Regressor, build_regressor, robot_with_parameters, standard_parameters


def rms_error(predicted: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Per joint RMS of the torque error, (n,)."""
    return np.sqrt(np.mean((predicted - measured) ** 2, axis=0))


def relative_rms_error(predicted: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Per joint RMS of the error over the RMS of the measured torque, (n,)."""
    return rms_error(predicted, measured) / np.sqrt(np.mean(measured ** 2, axis=0))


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

    @property
    def residual_rms_ls(self) -> np.ndarray:
        return rms_error(self.predicted_ls, self.measured)

    @property
    def theta_consistent(self) -> np.ndarray:
        return self.base.K @ self.consistent.phi

    def unexcited(self) -> list[str]:
        labels = self.base.labels()
        return [labels[k] for k in np.flatnonzero(~self.least_squares.excited)]


def _rows(reg: Regressor, samples: Samples) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stacked regressor rows, torques and the joint of every row."""
    w = reg.stacked(samples.q, samples.qd, samples.qdd, samples.coulomb)
    return w, samples.tau.reshape(-1), np.tile(np.arange(reg.ndof), samples.count)


def _rows_of(reg: Regressor, samples: Samples) -> np.ndarray:
    return reg.evaluate(samples.q, samples.qd, samples.qdd, samples.coulomb)


def _predict(reg: Regressor, samples: Samples, phi: np.ndarray) -> np.ndarray:
    return _rows_of(reg, samples) @ phi


@threadpool_limits.wrap(limits=1, user_api="blas")  # tall-thin least squares: BLAS threads only cost
def identify(robot: Robot, data: list[Measurement], cutoff: float, validate: list[Measurement] = (),
             progress: Callable[[str], None] = lambda _: None) -> Identification:
    start = time.perf_counter()
    n = robot.ndof
    progress(f"filtering {len(data)} file(s) at {cutoff:g} Hz (zero-phase Butterworth, parallel on tau)")
    samples = Samples.join([prepare(m, cutoff) for m in data])
    checks = [(m, prepare(m, cutoff)) for m in validate]
    progress(f"regressor of {robot.name} ({n} joints, {10 * n} link + {4 * n} drive parameters)")
    reg = build_regressor(robot)
    base = baseparams.numeric(reg)
    w, y, joint = _rows(reg, samples)
    w_b = w[:, base.independent]
    if w_b.shape[0] < 2 * base.rank:
        raise HinfgenError(f"{samples.count} samples give {w_b.shape[0]} regression rows, too few for the "
                           f"{base.rank} base parameters of {robot.name} (at least {2 * base.rank} rows are "
                           "needed; record a longer experiment)")
    progress(f"least squares: {w_b.shape[0]} rows, {base.rank} base parameters")
    ls = estimation.least_squares(w_b, y, joint, n, base.scale)
    weight = ls.joint_weight[joint]
    progress("physically consistent parameters (SDP, Clarabel)")
    prior = standard_parameters(robot)
    sdp = estimation.consistent(w_b * weight[:, None], y * weight, base, n, prior)
    identified = robot_with_parameters(robot, sdp.phi)
    fitted = _predict(reg, samples, sdp.phi)
    residual = fitted - samples.tau
    theta_ls = np.where(ls.excited, ls.theta, base.K @ prior)
    fitted_ls = _rows_of(reg, samples)[:, :, base.independent] @ theta_ls
    validations = []
    for m, s in checks:
        measured = s.tau
        predicted_ls = _rows_of(reg, s)[:, :, base.independent] @ theta_ls
        validations.append(Validation(m.file, m.sha256, measured, _predict(reg, s, sdp.phi), predicted_ls))
    return Identification(identified, robot, base, ls, sdp, [(m.file, m.sha256) for m in data], w_b.shape[0],
                          np.sqrt(np.mean(residual ** 2, axis=0)), samples.tau, fitted, fitted_ls, validations,
                          samples.notes + tuple(n for _, s in checks for n in s.notes),
                          time.perf_counter() - start)
