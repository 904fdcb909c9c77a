"""Using a design: the section-4 gains K_D, K_P, K_I, the factored law τ (the code-generation contract), the storage Σ(q) of eq. (14), and (Ka, Kv, Ku) of any law."""

from __future__ import annotations

import numpy as np

from .gains import Design


def gain_matrices(design: Design, M, C):
    """``(K_D, K_P, K_I)`` of paper section 4 at one state (M = M(q), C = C(q, q̇)).

    ``K_D = (1/ρ)(M T2 + C T1 + R⁻¹(C̄1ᵀ + T1)) = M a2 + C + ku_D``,
    ``K_P = M a3 + C a2 + ku_P``, ``K_I = C a3 + ku_I``, with the columns of
    ``ku = [ku_D, ku_P, ku_I]``.
    """
    M, C = np.asarray(M, dtype=float), np.asarray(C, dtype=float)
    n = design.n
    ku = design.ku
    KD = M @ design.a2 + C + ku[:, :n]
    KP = M @ design.a3 + C @ design.a2 + ku[:, n : 2 * n]
    KI = C @ design.a3 + ku[:, 2 * n :]
    return KD, KP, KI


def control_torque(design: Design, M, C, G, q, qd, qr, qdr, qddr, ei):
    """The factored control law (the code-generation contract).

    ``tau = M (q̈_r − a2 ė − a3 e) + C (q̇_r − a2 e − a3 ∫e) + G − ku x``,
    ``x = [ė; e; ∫e]``, ``e = q − q_r``, ``ė = q̇ − q̇_r``, ``ei = ∫e``.
    """
    q, qd, qr, qdr, qddr, ei, G = (np.asarray(v, dtype=float) for v in (q, qd, qr, qdr, qddr, ei, G))
    M, C = np.asarray(M, dtype=float), np.asarray(C, dtype=float)
    e, ed = q - qr, qd - qdr
    x = np.concatenate([ed, e, ei])
    a2, a3 = design.a2, design.a3
    return M @ (qddr - a2 @ ed - a3 @ e) + C @ (qdr - a2 @ e - a3 @ ei) + G - design.ku @ x


def storage_matrix(design: Design, M) -> np.ndarray:
    """The matrix Σ(q) of ``V = ½ xᵀ Σ x`` (eq. (14), docs/theory.md §0), x = [ė; e; ∫e].

    ``Σ = TᵀMT + diag(0, P22)`` (3n×3n); for the PD law the ∫e rows/columns
    are zero.
    """
    M = np.asarray(M, dtype=float)
    n = design.n
    T = np.hstack([design.T1, design.T2, design.T3])
    Sigma = T.T @ M @ T
    k = design.P22.shape[0]
    Sigma[n : n + k, n : n + k] += design.P22
    return Sigma


def law_matrices(design) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Ka, Kv, Ku) of a design: those of the H-infinity factored form (a :class:`Design`), or its own
    (``baseline.ComputedTorqueDesign``)."""
    if not isinstance(design, Design):
        return np.asarray(design.ka, float), np.asarray(design.kv, float), np.asarray(design.ku, float)
    a2, a3 = np.asarray(design.a2, float), np.asarray(design.a3, float)
    n = a2.shape[0]
    zero, eye = np.zeros((n, n)), np.eye(n)
    return np.hstack([a2, a3, zero]), np.hstack([eye, a2, a3]), np.asarray(design.ku, float)
