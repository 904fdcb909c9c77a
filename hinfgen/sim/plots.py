"""The paper's figures 2-4 from a simulation: position errors, speed errors, control torques.

One subplot per joint, one line per law. Matplotlib's object API with the
Agg canvas only (no pyplot, no global backend switch), so it works headless
and does not disturb a caller's own matplotlib state.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .experiment import Simulation
from .scenario import LAW_TITLES

#: (file name, figure number in the paper, title, unit, quantity)
FIGURES = (
    ("position_errors.png", 2, "Position errors", "rad", "e"),
    ("speed_errors.png", 3, "Speed errors", "rad/s", "ed"),
    ("torques.png", 4, "Control torques", "N m", "tau"),
)
COLORS = {"pid": "#1f5fa8", "pd": "#d2691e", "ct": "#2e8b57"}
STYLES = {"pid": "-", "pd": "--", "ct": "-."}
DPI = 110


def _subtitle(sim: Simulation) -> str:
    s = sim.scenario
    parts = [f"dt = {s.dt * 1e3:g} ms"]
    if sim.robot.model_reduction != "full":
        parts.append(f"{sim.robot.model_reduction}-model controller")
    if s.payload:
        parts.append(f"payload {s.payload:g} kg")
    if s.mismatch:
        parts.append(f"mass mismatch {s.mismatch:+g}")
    if s.friction is not None:
        parts.append("friction" if np.any(s.friction.dry) else "viscous friction")
        if s.friction.has_dead_zone:
            parts.append("actuator dead zones")
    if s.noise or s.velocity_noise:
        parts.append(f"noise σ = {s.noise:g} rad")
    if s.quantize:
        parts.append("encoder quantisation")
    if s.delay:
        parts.append("1-sample delay")
    if len(parts) == 1:
        parts.append("nominal model")
    return ", ".join(parts)


def figure(sim: Simulation, quantity: str) -> Figure:
    """One of the three figures: ``quantity`` is ``'e'``, ``'ed'`` or ``'tau'``."""
    spec = next(f for f in FIGURES if f[4] == quantity)
    _, number, title, unit, _ = spec
    n = sim.robot.ndof
    cols = 1 if n == 1 else 2
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(11, 1.2 + 2.4 * rows), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    limits = sim.robot.torque_limits
    transition = sim.scenario.transition
    for i in range(rows * cols):
        ax = axes[i // cols][i % cols]
        if i >= n:
            ax.set_visible(False)
            continue
        peak = 0.0
        for law, run in sim.runs.items():
            values = getattr(run, quantity)[:, i]
            peak = max(peak, float(np.max(np.abs(values))) if len(values) else 0.0)
            ax.plot(run.t, values, STYLES.get(law, "-"), color=COLORS.get(law), lw=1.2, label=LAW_TITLES.get(law, law))
        if quantity == "tau" and limits is not None and peak > 0.5 * limits[i]:
            for sign in (1, -1):
                ax.axhline(sign * limits[i], color="0.4", lw=0.8, ls=":")
        ax.axvline(transition, color="0.75", lw=0.8, zorder=0)
        ax.axhline(0.0, color="0.85", lw=0.6, zorder=0)
        ax.set_title(f"joint {i + 1}", fontsize=10)
        ax.set_ylabel(unit)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
        ax.grid(True, color="0.92")
        if i // cols == rows - 1 or i + cols >= n:
            ax.set_xlabel("time (s)")
            ax.tick_params(labelbottom=True)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.suptitle(
        f"Fig. {number} — {title} in the {n} axes of the {sim.robot.name} (simulation: {_subtitle(sim)})", fontsize=11
    )
    fig.legend(handles, labels, loc="outside lower center", ncol=max(1, len(labels)), frameon=False)
    return fig


def save_figures(sim: Simulation, directory) -> list[Path]:
    """Write the three PNGs into ``directory``; returns their paths."""
    directory = Path(directory)
    paths = []
    for name, _, _, _, quantity in FIGURES:
        fig = figure(sim, quantity)
        path = directory / name
        fig.savefig(path, dpi=DPI)
        paths.append(path)
    return paths
