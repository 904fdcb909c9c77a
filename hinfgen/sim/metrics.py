"""Figures of one run and what the theory predicts: errors, torques, saturation, faults; eq. (6)'s ``d_τ`` at rest and the steady state (docs/theory.md §4, §7)."""

from __future__ import annotations

import numpy as np

from ..design.baseline import ComputedTorqueDesign
from ..dynamics import reference
from ..robot.model import Robot
from .loop import LawRun


def law_metrics(run: LawRun, end_window: float = 0.0) -> dict:
    """Per-joint figures of one run (lists of n floats unless noted).

    ``max_abs_e``, ``rms_e``, ``final_e`` (signed, at the last sample),
    ``max_abs_ed``, ``rms_ed``, ``peak_tau`` (max |applied τ|),
    ``saturation_time`` (s with the command at its limit, per joint) and
    ``saturation_time_any``; ``faults`` (samples with a non-zero step code),
    ``overruns`` (host ``<p>_step`` calls longer than dt), ``step_time_max``; ``diverged_at`` and
    ``failure`` (reason, joint, time, value, bound, message; None when the run passed) of
    ``verdict.judge``.
    """
    e, ed = run.e, run.ed
    sat = run.saturated
    return {
        "samples": int(len(run.t)),
        "t_end": float(run.t[-1]),
        "max_abs_e": np.max(np.abs(e), axis=0).tolist(),
        "rms_e": np.sqrt(np.mean(e**2, axis=0)).tolist(),
        "final_e": e[-1].tolist(),
        "max_abs_ed": np.max(np.abs(ed), axis=0).tolist(),
        "rms_ed": np.sqrt(np.mean(ed**2, axis=0)).tolist(),
        "peak_tau": np.max(np.abs(run.tau), axis=0).tolist(),
        "saturation_time": (np.sum(sat, axis=0) * run.dt).tolist(),
        "saturation_time_any": float(np.sum(np.any(sat, axis=1)) * run.dt),
        "faults": int(np.count_nonzero(run.code)),
        "first_fault": None if not np.any(run.code) else float(run.t[np.flatnonzero(run.code)[0]]),
        "overruns": int(np.count_nonzero(run.step_time > run.dt)),
        "step_time_max": float(np.max(run.step_time)),
        "step_time_mean": float(np.mean(run.step_time)),
        "diverged_at": run.verdict.diverged_at if run.verdict is not None else run.diverged_at,
        "failure": None if run.verdict is None or run.verdict.failure is None else run.verdict.failure.to_dict(),
        "wall_time": run.wall_time,
        "dt_limit": run.dt_limit,
        "substeps": run.substeps,
        "refined_samples": run.refined_samples,
    }


def gravity_disturbance(nominal: Robot, plant: Robot, q) -> np.ndarray:
    """``d_τ = G_nominal(q) − G_plant(q)``: the constant torque a payload or mass error adds at rest.

    With the plant ``M q̈ + V + G_plant = τ`` and the controller's ``G_nominal``
    this is the ``d_τ`` of eq. (6) at the posture ``q`` (reference dynamics).
    """
    return reference.gravity(reference.full_model(nominal), q) - reference.gravity(plant, q)


def predicted_steady_state(design, d_tau) -> np.ndarray | None:
    """Steady-state error under a constant ``d_τ`` (docs/theory.md §4, §7).

    H∞ PD (``a3 = 0``): at rest ``τ = G − Ku_P e`` so ``e_ss = Ku_P⁻¹ d_τ =
    w_u² (w1/w2) d_τ``; laws with integral action (H∞ PID, computed torque with
    ``KI > 0``): 0. ``None`` when it does not apply.
    """
    d_tau = np.asarray(d_tau, dtype=float)
    n = len(d_tau)
    if isinstance(design, ComputedTorqueDesign):
        return np.zeros(n) if design.ki > 0 else None  # without KI: M(q)⁻¹ d_τ / KP, posture-dependent
    a3 = np.asarray(design.a3)
    ku = np.asarray(design.ku)
    if np.any(a3) or np.any(ku[:, 2 * n :]):
        return np.zeros(n)
    return np.linalg.solve(ku[:, n : 2 * n], d_tau)
