"""Periodic excitation trajectories in Swevers' Fourier form (docs/theory.md §8).

    q_i(t) = q_i0 + sum_{l=1..L} [ a_il / (w_f l) sin(w_f l t) - b_il / (w_f l) cos(w_f l t) ]

so ``qd_i = sum_l a_il cos(w_f l t) + b_il sin(w_f l t)`` and
``qdd_i = sum_l w_f l (b_il cos(w_f l t) - a_il sin(w_f l t))``, analytic; the period is
``2 pi / w_f``. The excitation file (YAML) holds ``robot``, ``period``, ``omega_f``,
``harmonics``, ``q0`` (n), ``a`` and ``b`` (n x L), the achieved ``condition_number``, the
``scaled_condition_number`` (columns of W_b at unit norm) and the ``margins`` to every limit,
the ramp-in's included (``ramp_in``: how the generated program starts it from any posture).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

from ..util.errors import HinfgenError, InputFileError
from ..util.outdir import write_file
from ..util.yamlsource import LocatedYaml


@dataclasses.dataclass(frozen=True, eq=False)
class Fourier:
    """One excitation: n joints, L harmonics of the base frequency ``omega_f``."""

    omega_f: float
    q0: np.ndarray  # (n,)
    a: np.ndarray  # (n, L)
    b: np.ndarray  # (n, L)

    @property
    def period(self) -> float:
        return 2 * math.pi / self.omega_f

    @property
    def harmonics(self) -> int:
        return self.a.shape[1]

    def basis(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, L) sin and cos of w_f l t, and w_f l."""
        wl = self.omega_f * np.arange(1, self.harmonics + 1)
        phase = np.outer(np.asarray(t, float), wl)
        return np.sin(phase), np.cos(phase), wl

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd at one time t, each (n,): a reference for ``scenario.Scenario``."""
        return tuple(v[0] for v in self.evaluate(np.array([t])))

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd at the times t, each (N, n)."""
        s, c, wl = self.basis(t)
        q = self.q0 + (s / wl) @ self.a.T - (c / wl) @ self.b.T
        qd = c @ self.a.T + s @ self.b.T
        qdd = (c * wl) @ self.b.T - (s * wl) @ self.a.T
        return q, qd, qdd


def blend(tau, ramp_time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic blend s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 at tau = t / T (clipped to [0, 1])
    and its time derivatives s', s'' (1/s, 1/s^2): the generated ``<p>_traj`` from 0 to 1 in T."""
    tau = np.clip(np.asarray(tau, float), 0.0, 1.0)
    s = tau**3 * (10 - tau * (15 - 6 * tau))
    sd = tau**2 * (30 - tau * (60 - 30 * tau)) / ramp_time
    sdd = tau * (60 - tau * (180 - 120 * tau)) / ramp_time**2
    return s, sd, sdd


def ramp_in(fourier: Fourier, start, t, ramp_time: float | None = None):
    """q_r, q̇_r, q̈_r (each (N, n)) of the excitation ramped in from the posture ``start``:
    q_r = q_s + s(t/T) (q(t) - q_s) over T = ``ramp_time`` (default one period), then the
    excitation itself -- what the generated ``<p>_excite.c`` follows."""
    ramp_time = fourier.period if ramp_time is None else ramp_time
    q, qd, qdd = fourier.evaluate(t)
    s, sd, sdd = (v[:, None] for v in blend(np.asarray(t, float) / ramp_time, ramp_time))
    away = q - np.asarray(start, float)
    return start + s * away, s * qd + sd * away, s * qdd + 2 * sd * qd + sdd * away


def write_excitation(
    path: Path,
    robot_name: str,
    fourier: Fourier,
    condition_number: float,
    margins: dict,
    scaled_condition_number: float | None = None,
) -> None:
    """The excitation file; ``condition_number`` is cond(W_b), ``scaled_condition_number`` that of
    W_b with unit-norm columns (independent of the parameters' units)."""
    data = {
        "robot": robot_name,
        "period": float(fourier.period),
        "omega_f": float(fourier.omega_f),
        "harmonics": int(fourier.harmonics),
        "q0": [float(v) for v in fourier.q0],
        "a": [[float(v) for v in row] for row in fourier.a],
        "b": [[float(v) for v in row] for row in fourier.b],
        "condition_number": float(condition_number),
        **({} if scaled_condition_number is None else {"scaled_condition_number": float(scaled_condition_number)}),
        "margins": margins,
    }
    text = (
        "# Excitation trajectory (hinfgen excite): Swevers' Fourier form, q_i(t) = q_i0 + sum_l\n"
        "# [a_il/(omega_f l) sin(omega_f l t) - b_il/(omega_f l) cos(omega_f l t)]; starts at rest.\n"
        + yaml.safe_dump(data, sort_keys=False)
    )
    write_file(path, text)


def read_excitation(path: Path, ndof: int, robot_name: str | None = None) -> Fourier:
    """Read and check an excitation file for a robot with ``ndof`` joints (and, given, that name)."""
    if not Path(path).is_file():
        raise HinfgenError(f"{path}: no such excitation file (write one with 'hinfgen excite')")
    doc = LocatedYaml(Path(path).read_text(), str(path))
    data = doc.data
    problems = []

    def bad(field, message):
        problems.append(doc.problem(field, message))

    if not isinstance(data, dict):
        raise InputFileError([doc.problem("", "must be a mapping (robot, period, omega_f, harmonics, q0, a, b)")])
    for key in ("omega_f", "q0", "a", "b"):
        if key not in data:
            bad("", f"missing required field '{key}'")
    if robot_name is not None and data.get("robot") != robot_name:
        bad(
            "robot" if "robot" in data else "", f"the excitation is for robot {data.get('robot')!r}, not {robot_name!r}"
        )
    if problems:
        raise InputFileError(problems)
    omega = data["omega_f"]
    if not isinstance(omega, (int, float)) or isinstance(omega, bool) or not omega > 0:
        bad("omega_f", f"must be a number > 0 (rad/s), got {omega!r}")
    arrays = {}
    for key, shape in (("q0", (ndof,)), ("a", None), ("b", None)):
        try:
            value = np.array(data[key], dtype=float)
        except (TypeError, ValueError):
            bad(key, "must hold numbers")
            continue
        want = shape or (ndof, value.shape[1] if value.ndim == 2 else -1)
        if value.shape != want or not np.all(np.isfinite(value)):
            bad(key, f"must be {'n' if shape else 'n x L'} finite numbers with n = {ndof}, got shape {value.shape}")
        arrays[key] = value
    if not problems and arrays["a"].shape != arrays["b"].shape:
        bad("b", f"must have the shape of a {arrays['a'].shape}, got {arrays['b'].shape}")
    if problems:
        raise InputFileError(problems)
    return Fourier(float(omega), arrays["q0"], arrays["a"], arrays["b"])
