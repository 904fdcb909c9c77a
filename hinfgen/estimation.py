"""Least-squares and physically consistent estimates of the dynamic parameters (notes, section 5).

* ``least_squares``: the base parameters theta_b from the stacked base regressor W_b and the
  torques y, by ordinary least squares, then weighted (Gautier 1997: each joint's rows scaled
  by 1 / sigma_i, sigma_i from that joint's OLS residual). The covariance is
  ``sigma^2 (W^T W)^-1`` (in the weighted rows, sigma = 1), the relative standard deviation
  ``100 sigma_theta / |theta|``. Base parameters the data do not excite (rank of W_b below
  the model's) are found by a pivoted QR of W_b, named, and left out of the fit -- never
  filled in silently.
* ``consistent``: standard parameters phi that a physical body realises -- per link the
  pseudo-inertia ``[[tr(J_O)/2 I - J_O, h], [h^T, m]] >= 0`` (Wensing, Kim & Slotine 2017;
  it implies m >= 0, J_O >= 0 and the triangle inequality), armature, viscous friction and
  Tc+ >= 0 >= Tc- -- that minimise the weighted residual ``|W (K phi) - y|^2`` plus a small
  pull towards the prior (the input file's values) *only* in the directions the data do not
  determine. An SDP, solved by Clarabel through cvxpy.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from .baseparams import RANK_TOLERANCE, BaseParameters

REGULARISATION = 1e-6  # weight of the prior in the unexcited directions, relative to the data's largest
NULL_TOLERANCE = 1e-9  # singular values below this times the largest span the unexcited directions


@dataclasses.dataclass(frozen=True, eq=False)
class LeastSquares:
    theta: np.ndarray  # (r,) base parameters (nan where not excited)
    std: np.ndarray  # (r,) standard deviations (nan where not excited)
    sigma: np.ndarray  # (n,) per-joint residual RMS of the OLS fit
    excited: np.ndarray  # (r,) bool
    condition_number: float  # of the excited columns of W_b, scaled to unit norm
    method: str

    @property
    def relative_std(self) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return 100.0 * self.std / np.abs(self.theta)


def excited_columns(w_b: np.ndarray) -> np.ndarray:
    """Which base columns the data excite: a pivoted QR of the unit-norm columns."""
    norms = np.linalg.norm(w_b, axis=0)
    scaled = w_b / np.where(norms > 0, norms, 1.0)
    _, r, pivot = scipy.linalg.qr(scaled, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(r))
    rank = int(np.sum(diagonal > 1e3 * RANK_TOLERANCE * max(diagonal[0], 1e-300))) if diagonal.size else 0
    out = np.zeros(w_b.shape[1], bool)
    out[pivot[:rank]] = True
    out &= norms > 0
    return out


def _solve(w: np.ndarray, y: np.ndarray):
    theta, *_ = np.linalg.lstsq(w, y, rcond=None)
    return theta, y - w @ theta


def least_squares(w_b: np.ndarray, y: np.ndarray, joint_of_row: np.ndarray, ndof: int,
                  weighted: bool = True) -> LeastSquares:
    """OLS, then (``weighted``) WLS of ``y = W_b theta``; rows belong to joints ``joint_of_row``."""
    excited = excited_columns(w_b)
    w = w_b[:, excited]
    rows, cols = w.shape
    theta, residual = _solve(w, y)
    sigma = np.array([np.sqrt(np.mean(residual[joint_of_row == i] ** 2)) if np.any(joint_of_row == i)
                      else 0.0 for i in range(ndof)])
    if weighted:
        floor = 1e-12 * max(float(np.sqrt(np.mean(y ** 2))), 1e-300)
        weight = 1.0 / np.maximum(sigma, floor)[joint_of_row]
        w, y = w * weight[:, None], y * weight
        theta, residual = _solve(w, y)
    variance = float(residual @ residual) / max(rows - cols, 1)
    _, r = np.linalg.qr(w)
    r_inv = scipy.linalg.solve_triangular(r, np.eye(cols))
    std = np.sqrt(variance * np.sum(r_inv ** 2, axis=1))
    full_theta = np.full(w_b.shape[1], np.nan)
    full_std = np.full(w_b.shape[1], np.nan)
    full_theta[excited], full_std[excited] = theta, std
    norms = np.linalg.norm(w_b[:, excited], axis=0)
    condition = float(np.linalg.cond(w_b[:, excited] / norms)) if cols else float("inf")
    return LeastSquares(full_theta, full_std, sigma, excited, condition, "WLS" if weighted else "OLS")


@dataclasses.dataclass(frozen=True, eq=False)
class Consistent:
    phi: np.ndarray  # (p,) standard parameters, physically consistent
    from_prior: list[int]  # standard parameters (indices) the data leave (partly) undetermined
    status: str


def _pseudo_inertia(cp, phi, j: int):
    """The 4x4 pseudo-inertia of link j as an affine cvxpy expression of phi."""
    m, hx, hy, hz, jxx, jyy, jzz, jxy, jxz, jyz = (phi[10 * j + k] for k in range(10))
    half = (jxx + jyy + jzz) / 2
    return cp.bmat([[half - jxx, -jxy, -jxz, hx], [-jxy, half - jyy, -jyz, hy],
                    [-jxz, -jyz, half - jzz, hz], [hx, hy, hz, m]])


def consistent(w_weighted: np.ndarray, y_weighted: np.ndarray, base: BaseParameters, ndof: int,
               prior: np.ndarray) -> Consistent:
    """The SDP above for the weighted base regressor (rows x r) and torques (rows)."""
    import cvxpy as cp

    q, r = np.linalg.qr(w_weighted)
    a = r @ base.K  # |W_b K phi - y|^2 = |a phi - q^T y|^2 + const
    target = q.T @ y_weighted
    _, singular, vt = np.linalg.svd(a)
    scale = float(singular[0]) if singular.size else 1.0
    keep = np.zeros(vt.shape[0], bool)
    keep[:singular.size] = singular > NULL_TOLERANCE * scale
    null = vt[~keep]  # rows: the directions of phi the data do not see
    from_prior = [k for k in range(len(prior)) if np.linalg.norm(null[:, k]) > 1e-6] if null.size else []
    phi = cp.Variable(len(prior))
    objective = cp.norm(a @ phi - target) / scale
    if null.size:
        objective = objective + REGULARISATION * cp.norm(null @ (phi - prior))
    constraints = [_pseudo_inertia(cp, phi, j) >> 0 for j in range(ndof)]
    drive = 10 * ndof + 4 * np.arange(ndof)
    constraints += [phi[drive] >= 0, phi[drive + 1] >= 0, phi[drive + 2] >= 0, phi[drive + 3] <= 0]
    problem = cp.Problem(cp.Minimize(objective), constraints)
    problem.solve(solver=cp.CLARABEL)
    if phi.value is None:
        raise RuntimeError(f"the consistency SDP failed: {problem.status}")
    return Consistent(np.array(phi.value, dtype=float), from_prior, str(problem.status))
