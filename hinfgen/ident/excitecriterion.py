"""The excitation's criterion: the condition number of the base regressor with unit-norm columns
(docs/theory.md §8).

W_b stacks the base regressor (``regressor``, ``baseparams``: link, armature and friction
columns) at the instants of one period. Its plain condition number depends on the parameters'
units (kg against kg m², N m s against N m): rescaling a column changes it, not what the data
tell. ``cond(W_b D)``, D = diag(1 / |w_j|), does not, and it bounds the relative sensitivity of
every base parameter to the torque noise -- the figure of merit of the estimate. (D-optimality of
the normalised information matrix, -log det(D W_bᵀ W_b D), is unit-free too, but it averages
over directions: it lets one base parameter stay poorly excited if the others gain; the
condition number does not.) So the optimiser minimises log cond(W_b D).

Gradient: with S = W D, s_k its singular values and u_k, v_k its singular vectors,
d log s_k / d w_j = (v_kj / (s_k |w_j|)) (u_k - s_k v_kj S_j), pulled back through the
regressor by CasADi's reverse mode (link columns) and the linear maps (drive columns).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .baseparams import BaseParameters
from .excitemaps import StateMaps
from .regressor import Regressor, drive_columns


def column_scaled(w: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(w, axis=0)
    return w / np.where(norms > 0, norms, 1.0)


def condition_numbers(w: np.ndarray) -> tuple[float, float]:
    """cond(W) and cond(W D) (unit-norm columns)."""
    return float(np.linalg.cond(w)), float(np.linalg.cond(column_scaled(w)))


class Criterion:
    """log cond(W_b D) of the coefficients x and its gradient, W_b at the instants of ``maps``."""

    def __init__(self, reg: Regressor, base: BaseParameters, maps: StateMaps):
        n, points = reg.ndof, maps.points
        self.n, self.points, self.maps, self.independent = n, points, maps, base.independent
        x_sym = ca.MX.sym("x", maps.q.shape[1])

        def states(matrix):
            return ca.reshape(ca.mtimes(ca.DM(matrix), x_sym), n, points)

        mapped = reg.function.map(points, "serial")
        self._links = ca.Function("links", [x_sym], [mapped(states(maps.q), states(maps.qd), states(maps.qdd))])
        self._links_reverse = self._links.reverse(1)

    def regressor(self, x: np.ndarray) -> np.ndarray:
        """W_b (points n x r)."""
        n, points = self.n, self.points
        block = np.asarray(self._links(x)).reshape(n, points, 10 * n).transpose(1, 0, 2)
        qd, qdd = (self.maps.qd @ x).reshape(points, n), (self.maps.qdd @ x).reshape(points, n)
        full = np.concatenate([block, drive_columns(qd, qdd)], axis=2)
        return full[:, :, self.independent].reshape(points * n, -1)

    def condition_numbers(self, x: np.ndarray) -> tuple[float, float]:
        return condition_numbers(self.regressor(x))

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        w = self.regressor(x)
        norms = np.linalg.norm(w, axis=0)
        if np.any(norms <= 0):
            return 1e3, np.zeros_like(x)
        scaled = w / norms
        u, s, vt = np.linalg.svd(scaled, full_matrices=False)
        if s[-1] <= 0:
            return 1e3, np.zeros_like(x)
        return float(np.log(s[0] / s[-1])), self._pull_back(
            self._d_log_singular(scaled, norms, u, s, vt, 0) - self._d_log_singular(scaled, norms, u, s, vt, -1), x
        )

    @staticmethod
    def _d_log_singular(scaled, norms, u, s, vt, k) -> np.ndarray:
        """d log s_k / d W (rows x r)."""
        v = vt[k]
        return (np.outer(u[:, k], v) - s[k] * scaled * v**2) / (s[k] * norms)

    def _pull_back(self, g: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The gradient in x of <g, W_b(x)>."""
        n, points = self.n, self.points
        full = np.zeros((points, n, 14 * n))
        full[:, :, self.independent] = g.reshape(points, n, -1)
        adjoint = full[:, :, : 10 * n].transpose(1, 0, 2).reshape(n, points * 10 * n)
        grad = np.asarray(self._links_reverse(x, 0, adjoint)).reshape(-1)
        drive = full[:, :, 10 * n :].reshape(points, n, n, 4)
        grad += self.maps.qdd.T @ np.einsum("kii->ki", drive[..., 0]).reshape(-1)
        grad += self.maps.qd.T @ np.einsum("kii->ki", drive[..., 1]).reshape(-1)
        return grad
