"""The excitation's states as linear maps of its coefficients (docs/theory.md §8; Swevers et al. 1997).

With ``x = (q0, a row-major, b row-major)`` (``excitation.Fourier``), q, q̇ and q̈ at fixed
instants are ``B x``; the ramp-in from a starting posture q_s (``excitation.ramp_in``:
q_r = q_s + s (q - q_s), s the quintic blend over one ramp time) is affine in x too, and so
are the start-at-rest conditions q̇(0) = sum_l a_il = 0, q̈(0) = w_f sum_l l b_il = 0.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .excitation import Fourier, blend


@dataclasses.dataclass(frozen=True, eq=False)
class StateMaps:
    """q, q̇, q̈ (rows (instant, joint)) = ``q @ x`` etc. at ``t``; constants for the ramp-in."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    offset_qd: np.ndarray | None = None  # the ramp's affine part: q̇_r = qd @ x + offset_qd
    offset_qdd: np.ndarray | None = None

    @property
    def points(self) -> int:
        return self.t.size


def fourier_maps(omega: float, harmonics: int, n: int, t: np.ndarray) -> StateMaps:
    """q, q̇, q̈ of the Fourier series at the instants ``t``."""
    wl = omega * np.arange(1, harmonics + 1)
    s, c = np.sin(np.outer(t, wl)), np.cos(np.outer(t, wl))
    eye = np.eye(n)

    def block(coef_a, coef_b, offset):
        out = np.zeros((t.size, n, n * (1 + 2 * harmonics)))
        out[:, :, :n] = offset * eye
        out[:, :, n : n + n * harmonics] = np.einsum("ij,kl->kijl", eye, coef_a).reshape(t.size, n, -1)
        out[:, :, n + n * harmonics :] = np.einsum("ij,kl->kijl", eye, coef_b).reshape(t.size, n, -1)
        return out.reshape(t.size * n, -1)

    return StateMaps(t, block(s / wl, -c / wl, 1.0), block(c, s, 0.0), block(-s * wl, c * wl, 0.0))


def ramp_maps(
    omega: float, harmonics: int, n: int, ramp_time: float, points: int, start: np.ndarray | None
) -> StateMaps:
    """q̇_r, q̈_r of the ramp-in at ``points`` instants of [0, ramp_time] (``start`` None: the
    excitation's own q(0)). q_r is a convex combination of q_s and q, so within the position
    limits whenever both are; only q̇_r and q̈_r need constraints."""
    t = np.linspace(0.0, ramp_time, points)
    series = fourier_maps(omega, harmonics, n, t)
    s, sd, sdd = (np.repeat(v, n)[:, None] for v in blend(t / ramp_time, ramp_time))
    if start is None:
        first = fourier_maps(omega, harmonics, n, np.zeros(1)).q
        start_map, start_value = np.tile(first, (points, 1)), np.zeros(points * n)
    else:
        start_map, start_value = np.zeros_like(series.q), np.tile(np.asarray(start, float), points)
    away = series.q - start_map  # q - q_s = away @ x - start_value
    qd = sd * away + s * series.qd
    qdd = sdd * away + 2 * sd * series.qd + s * series.qdd
    return StateMaps(t, series.q, qd, qdd, -sd[:, 0] * start_value, -sdd[:, 0] * start_value)


def rest_matrix(n: int, harmonics: int) -> np.ndarray:
    """``R x = 0``: q̇(0) = 0 (sum_l a_il) and q̈(0) = 0 (sum_l l b_il) for every joint."""
    nx = n * (1 + 2 * harmonics)
    rest = np.zeros((2 * n, nx))
    for i in range(n):
        rest[i, n + i * harmonics : n + (i + 1) * harmonics] = 1.0
        first_b = n + n * harmonics + i * harmonics
        rest[n + i, first_b : first_b + harmonics] = np.arange(1, harmonics + 1)
    return rest


def unpack(x: np.ndarray, n: int, harmonics: int, omega: float) -> Fourier:
    return Fourier(
        omega,
        x[:n].copy(),
        x[n : n + n * harmonics].reshape(n, harmonics).copy(),
        x[n + n * harmonics :].reshape(n, harmonics).copy(),
    )
