"""Small dense linear algebra of the syntheses: symmetric and skew parts, PSD square roots, skew exponentials and bases."""

from __future__ import annotations

import numpy as np


def _block_diag(*blocks: np.ndarray) -> np.ndarray:
    size = sum(b.shape[0] for b in blocks)
    out = np.zeros((size, size))
    k = 0
    for b in blocks:
        out[k : k + b.shape[0], k : k + b.shape[0]] = b
        k += b.shape[0]
    return out


def _sym(X: np.ndarray) -> np.ndarray:
    return (X + X.T) / 2


def _skew(X: np.ndarray) -> np.ndarray:
    return (X - X.T) / 2


def _sqrtm_psd(X: np.ndarray) -> np.ndarray:
    """Symmetric square root of a symmetric PSD matrix (eigh; negatives clipped)."""
    w, V = np.linalg.eigh(_sym(X))
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def _inv_sqrtm_pd(X: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(_sym(X))
    return (V / np.sqrt(w)) @ V.T


def _expm_skew(K: np.ndarray) -> np.ndarray:
    """``expm(K)`` of a real skew matrix via the Hermitian eigendecomposition of iK."""
    w, V = np.linalg.eigh(1j * K)
    return ((V * np.exp(-1j * w)) @ V.conj().T).real


def _sqrt_divided_differences(w: np.ndarray) -> np.ndarray:
    """Daleckii-Krein matrix of f(w) = √max(w, 0): d f(D) = V (F ∘ VᵀdDV) Vᵀ."""
    f = np.sqrt(np.clip(w, 0.0, None))
    wi, wj = w[:, None], w[None, :]
    both = (wi > 0) & (wj > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        F = np.where(both, 1.0 / (f[:, None] + f[None, :]), (f[:, None] - f[None, :]) / (wi - wj))
    F[~np.isfinite(F)] = 0.0
    return F


def _skew_stack(X: np.ndarray) -> np.ndarray:
    return (X - np.swapaxes(X, -1, -2)) / 2


def _skew_basis(n: int) -> np.ndarray:
    """The (p, n, n) stack ``e_i e_jᵀ − e_j e_iᵀ``, i < j (row-major), p = n(n−1)/2."""
    iu = np.triu_indices(n, 1)
    B = np.zeros((len(iu[0]), n, n))
    for k, (i, j) in enumerate(zip(*iu)):
        B[k, i, j], B[k, j, i] = 1.0, -1.0
    return B


def _skew_from_params(theta: np.ndarray, n: int) -> np.ndarray:
    K = np.zeros((n, n))
    K[np.triu_indices(n, 1)] = theta
    return K - K.T


def _amax(X) -> float:
    X = np.asarray(X)
    return float(np.max(np.abs(X))) if X.size else 0.0


def _frozen(X) -> np.ndarray | None:
    if X is None:
        return None
    X = np.array(X, dtype=float)
    X.setflags(write=False)
    return X


def _fmt(v: float) -> str:
    return f"{v:.6g}"
