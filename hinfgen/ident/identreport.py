"""The identification's table (text) and figure (``<out>_report.png`` beside the identified file).

The figure: measured against predicted torque per joint on the validation data (or, without
``--validate``, on the identification data), and the histogram of the residuals. Matplotlib's
object API with the Agg canvas, like ``plots.py``.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from .identify import Identification

POORLY_EXCITED = 10.0  # a relative standard deviation this many times the median is flagged


def table(result: Identification) -> str:
    ls = result.least_squares
    rel = ls.relative_std
    typical = np.nanmedian(rel) if np.any(np.isfinite(rel)) else np.nan
    lines = [f"{'base parameter':<58} {ls.method:>12} {'sigma %':>9} {'consistent':>12}"]
    for label, theta, r, c in zip(result.base.labels(), ls.theta, rel, result.theta_consistent):
        flag = "  not excited" if np.isnan(theta) else ("  poorly excited" if r > POORLY_EXCITED * typical else "")
        short = label if len(label) <= 58 else label[:55] + "..."
        lines.append(f"{short:<58} {theta:>12.5g} {r:>9.3g} {c:>12.5g}{flag}")
    lines.append(f"cond(W_b) = {ls.condition_number:.4g} with unit-norm columns, on {result.rows} rows")
    lines.append(
        f"residual RMS per joint: consistent {_joints(result.residual_rms, '.3g')}; "
        f"{ls.method} {_joints(result.residual_rms_ls, '.3g')}"
    )
    for v in result.validations:
        lines.append(
            f"validation {v.file}, relative RMS per joint: consistent {_percent(v.relative_rms)}; "
            f"{ls.method} {_percent(v.relative_rms_ls)}"
        )
        lines.append(
            f"  all joints: consistent {100 * v.total_relative:.3f} %, {ls.method} (unconstrained) "
            f"{100 * v.total_relative_ls:.3f} %: consistency costs x {v.cost_of_consistency:.4f}"
        )
    return "\n".join(lines)


def _joints(values, spec: str) -> str:
    return ", ".join(f"{v:{spec}}" for v in values)


def _percent(values) -> str:
    return ", ".join(f"{100 * v:.2f} %" for v in values)


def figure_path(out: Path) -> Path:
    """The figure's file beside the identified robot file ``out``: ``<stem>_report.png``."""
    return out.with_name(f"{out.stem}_report.png")


def figure(result: Identification, measured: np.ndarray, predicted: np.ndarray, title: str) -> bytes:
    """The PNG (bytes) of measured and predicted torques and the residual histogram."""
    n = measured.shape[1]
    cols = min(3, n)
    rows = math.ceil(n / cols) + 1
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # here: matplotlib takes a second to import
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2 * cols, 2.6 * rows))
    FigureCanvasAgg(fig)
    for i in range(n):
        ax = fig.add_subplot(rows, cols, i + 1)
        ax.plot(measured[:, i], color="#1f5fa8", lw=1.0, label="measured")
        ax.plot(predicted[:, i], color="#d2691e", lw=0.8, ls="--", label="predicted")
        ax.set_title(f"joint {i + 1}", fontsize=9)
        ax.set_ylabel("torque (N m or N)", fontsize=8)
        ax.set_xlabel("sample (filtered, decimated)", fontsize=8)
        ax.tick_params(labelsize=7)
        if i == 0:
            ax.legend(fontsize=7)
    ax = fig.add_subplot(rows, 1, rows)
    residual = (predicted - measured) / np.maximum(np.sqrt(np.mean(measured**2, axis=0)), 1e-300)
    ax.hist(residual.reshape(-1), bins=60, color="#2e8b57")
    ax.set_xlabel("residual / RMS torque of its joint", fontsize=8)
    ax.set_ylabel("samples", fontsize=8)
    fig.suptitle(f"{result.robot.name}: {title}", fontsize=10)
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=110)
    return png.getvalue()
