"""Least-squares and physically consistent estimates of the dynamic parameters (docs/theory.md §8).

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
  Tc+ >= 0 >= Tc- -- that minimise the weighted residual ``|W (K phi) - y|``, and among
  those (within ``FIT_SLACK``) the one closest to the prior (the input file's values) in the
  directions the data do not determine: two SDPs (fit first, so the prior never biases what the
  data see), solved by Clarabel through cvxpy.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import scipy.linalg

from ..util.errors import HinfgenError
from .baseparams import BaseParameters

EXCITATION_TOLERANCE = 1e-6  # a base column below this (relative, in typical units) is not excited
NOISE_FLOOR = 1e-6  # relative to a joint's RMS torque: the smallest residual a WLS weight believes
REFINEMENTS = 2  # fits of the consistent estimate, each centred on the previous one
FIT_SLACK = 1e-3  # the second SDP may give up this much (relative) of the best consistent fit
NULL_TOLERANCE = 1e-9  # singular values below this times the largest span the unexcited directions
SOLVER_OPTIONS = {}


@dataclasses.dataclass(frozen=True, eq=False)
class LeastSquares:
    theta: np.ndarray  # (r,) base parameters (nan where not excited)
    std: np.ndarray  # (r,) standard deviations (nan where not excited)
    sigma: np.ndarray  # (n,) per-joint residual RMS of the OLS fit
    joint_weight: np.ndarray  # (n,) the weight of each joint's rows (1 for OLS)
    excited: np.ndarray  # (r,) bool
    condition_number: float  # of the excited columns of W_b, scaled to unit norm
    method: str

    @property
    def relative_std(self) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return 100.0 * self.std / np.abs(self.theta)


def excited_columns(w_b: np.ndarray, typical: np.ndarray) -> np.ndarray:
    """Which base columns the data excite: a pivoted QR of the columns in units of their typical
    RMS size (``BaseParameters.scale``), so that a column the motion leaves at round-off (a joint
    that does not move) counts as zero however it is scaled."""
    scaled = w_b / (typical * np.sqrt(w_b.shape[0]))
    _, r, pivot = scipy.linalg.qr(scaled, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(r))
    rank = int(np.sum(diagonal > EXCITATION_TOLERANCE * max(diagonal[0], 1e-300))) if diagonal.size else 0
    out = np.zeros(w_b.shape[1], bool)
    out[pivot[:rank]] = True
    return out


def _solve(w: np.ndarray, y: np.ndarray):
    theta, *_ = np.linalg.lstsq(w, y, rcond=None)
    return theta, y - w @ theta


def least_squares(
    w_b: np.ndarray, y: np.ndarray, joint_of_row: np.ndarray, ndof: int, typical: np.ndarray, weighted: bool = True
) -> LeastSquares:
    """OLS, then (``weighted``) WLS of ``y = W_b theta``; rows belong to joints ``joint_of_row``,
    ``typical`` the base columns' typical sizes (``excited_columns``)."""
    excited = excited_columns(w_b, typical)
    w = w_b[:, excited]
    rows, cols = w.shape
    theta, residual = _solve(w, y)
    sigma = np.array(
        [np.sqrt(np.mean(residual[joint_of_row == i] ** 2)) if np.any(joint_of_row == i) else 0.0 for i in range(ndof)]
    )
    joint_weight = joint_weights(sigma, y, joint_of_row, ndof) if weighted else np.ones(ndof)
    if weighted:
        weight = joint_weight[joint_of_row]
        w, y = w * weight[:, None], y * weight
        theta, residual = _solve(w, y)
    variance = float(residual @ residual) / max(rows - cols, 1)
    _, r = np.linalg.qr(w)
    r_inv = scipy.linalg.solve_triangular(r, np.eye(cols))
    std = np.sqrt(variance * np.sum(r_inv**2, axis=1))
    full_theta = np.full(w_b.shape[1], np.nan)
    full_std = np.full(w_b.shape[1], np.nan)
    full_theta[excited], full_std[excited] = theta, std
    norms = np.linalg.norm(w_b[:, excited], axis=0)
    condition = float(np.linalg.cond(w_b[:, excited] / norms)) if cols else float("inf")
    return LeastSquares(full_theta, full_std, sigma, joint_weight, excited, condition, "WLS" if weighted else "OLS")


def joint_weights(sigma: np.ndarray, y: np.ndarray, joint_of_row: np.ndarray, ndof: int) -> np.ndarray:
    """1 / sigma_i, with sigma_i at least ``NOISE_FLOOR`` times the RMS torque of joint i (a residual
    below that is round-off, and weighting by it would only make W ill-conditioned)."""
    rms = np.array(
        [np.sqrt(np.mean(y[joint_of_row == i] ** 2)) if np.any(joint_of_row == i) else 1.0 for i in range(ndof)]
    )
    return 1.0 / np.maximum(sigma, NOISE_FLOOR * np.maximum(rms, 1e-300))


@dataclasses.dataclass(frozen=True, eq=False)
class Consistent:
    phi: np.ndarray  # (p,) standard parameters, physically consistent
    from_prior: list[int]  # standard parameters (indices) the data leave (partly) undetermined
    status: str


def pseudo_inertia(phi, j: int, bmat=np.array):
    """The 4x4 pseudo-inertia ``[[tr(J_O)/2 I - J_O, h], [h^T, m]]`` of link j, as a NumPy array
    (``bmat=np.array``) or an affine cvxpy expression (``bmat=cvxpy.bmat``)."""
    m, hx, hy, hz, jxx, jyy, jzz, jxy, jxz, jyz = (phi[10 * j + k] for k in range(10))
    half = (jxx + jyy + jzz) / 2
    return bmat(
        [[half - jxx, -jxy, -jxz, hx], [-jxy, half - jyy, -jyz, hy], [-jxz, -jyz, half - jzz, hz], [hx, hy, hz, m]]
    )


def physical(phi: np.ndarray, ndof: int, tolerance: float = 1e-9) -> bool:
    """Every pseudo-inertia >= 0 and the drive signs hold, to ``tolerance`` (relative)."""
    for j in range(ndof):
        pseudo = pseudo_inertia(phi, j)
        if np.linalg.eigvalsh(pseudo)[0] < -tolerance * max(1.0, float(np.abs(pseudo).max())):
            return False
    drive = phi[10 * ndof : 14 * ndof].reshape(ndof, 4) * [1, 1, 1, -1]  # a torque offset after them is free
    return bool(np.all(drive >= -tolerance * max(1.0, float(np.abs(drive).max()))))


def _solve_sdp(cp, problem) -> None:
    """Clarabel; a numerical failure leaves the variables empty (the callers check them)."""
    try:
        problem.solve(solver=cp.CLARABEL, **SOLVER_OPTIONS)
    except cp.error.SolverError:
        for variable in problem.variables():
            variable.value = None


def _drive_and_body_constraints(cp, phi, ndof: int) -> list:
    constraints = [pseudo_inertia(phi, j, cp.bmat) >> 0 for j in range(ndof)]
    drive = 10 * ndof + 4 * np.arange(ndof)
    return constraints + [phi[drive] >= 0, phi[drive + 1] >= 0, phi[drive + 2] >= 0, phi[drive + 3] <= 0]


def consistent(
    w_weighted: np.ndarray, y_weighted: np.ndarray, base: BaseParameters, ndof: int, prior: np.ndarray
) -> Consistent:
    """The SDPs above for the weighted base regressor (rows x r) and torques (rows).

    With ``a = R K`` (W_b = Q R) and its SVD, ``start`` is the least-squares fit closest to the
    prior. First try to *realise* the least-squares base parameters exactly: phi = start + V_0 nu,
    nu moving only in what the data do not see, closest to the prior (noise-free data from a
    physical robot always can). When no physical body realises them (noise), minimise the misfit
    over consistent phi = start + D delta (D: Jacobi scaling of a's columns), then, within
    ``FIT_SLACK`` of the best misfit, the distance to the prior in what the data do not see.
    """
    import cvxpy as cp

    with warnings.catch_warnings():  # 'may be inaccurate': every result is checked or bounded below
        warnings.simplefilter("ignore", UserWarning)
        return _consistent(cp, w_weighted, y_weighted, base, ndof, prior)


def _consistent(cp, w_weighted, y_weighted, base, ndof, prior) -> Consistent:
    q, r = np.linalg.qr(w_weighted)
    a = r @ base.K  # |W_b K phi - y|^2 = |a phi - q^T y|^2 + const
    target = q.T @ y_weighted
    u, singular, vt = np.linalg.svd(a)
    rank = int(np.sum(singular > NULL_TOLERANCE * singular[0])) if singular.size else 0
    seen, null = vt[:rank], vt[rank:]  # rows: directions of phi the data see / do not see
    from_prior = [k for k in range(len(prior)) if np.linalg.norm(null[:, k]) > 1e-6] if null.size else []
    start = prior + seen.T @ ((u[:, :rank].T @ (target - a @ prior)) / singular[:rank])
    if null.size:
        nu = cp.Variable(len(null))
        phi = start + null.T @ nu
        exact = cp.Problem(
            cp.Minimize(cp.norm(nu + null @ (start - prior))), _drive_and_body_constraints(cp, phi, ndof)
        )
        _solve_sdp(cp, exact)
        # any nu within the constraints fits exactly (phi - start lies in what the data do not see);
        # an 'inaccurate' optimum is checked here rather than trusted
        if nu.value is not None and physical(np.array(phi.value, dtype=float), ndof):
            return Consistent(
                np.array(phi.value, dtype=float), from_prior, "least-squares base parameters realised exactly"
            )
    norms = np.linalg.norm(a, axis=0)
    # a column the data do not see keeps its own units (scaling it like the others would blow its variable up)
    column = np.where(norms > NULL_TOLERANCE * norms.max(), 1.0 / np.where(norms > 0, norms, 1.0), 1.0)

    def misfit_of(value):
        return float(np.linalg.norm(a @ value - target))

    def around(centre, objective_of):
        """phi = centre + D unit (D: Jacobi scaling of a's columns), the problem's solution."""
        unit = cp.Variable(len(prior))
        phi = centre + cp.multiply(column, unit)
        misfit = cp.norm(a @ cp.multiply(column, unit) - (target - a @ centre))  # a D: unit columns
        objective, extra = objective_of(phi, misfit)
        problem = cp.Problem(cp.Minimize(objective), _drive_and_body_constraints(cp, phi, ndof) + extra)
        _solve_sdp(cp, problem)
        if unit.value is None:
            raise HinfgenError(
                f"the consistency SDP failed ({problem.status}); the data may not excite the "
                "robot enough (see the relative standard deviations)"
            )
        return np.array(phi.value, dtype=float), str(problem.status)

    best, solved = around(start, lambda phi, misfit: (misfit, []))
    refined = 1
    for _ in range(REFINEMENTS - 1):  # re-centred: the solver's relative accuracy applies to ever smaller moves
        try:
            closer, solved_closer = around(best, lambda phi, misfit: (misfit, []))
        except HinfgenError:
            break  # a numerical failure of a refinement keeps the consistent fit already found
        if misfit_of(closer) <= misfit_of(best) and physical(closer, ndof):
            best, solved = closer, solved_closer
            refined += 1
    status = f"closest consistent fit ({solved}, {refined} solution{'s' if refined > 1 else ''})"
    if null.size:
        bound = misfit_of(best) * (1 + FIT_SLACK)
        closer, solved = around(best, lambda phi, misfit: (cp.norm(null @ (phi - prior)), [misfit <= bound]))
        if misfit_of(closer) <= bound * (1 + FIT_SLACK) and physical(closer, ndof):
            best = closer
            status += f", then the closest to the prior ({solved})"
    return Consistent(best, from_prior, status)
