"""The L2 ratio ‖z‖₂/‖d_τ‖₂ of a sampled run and the disturbance file that drives it (docs/theory.md §5, §10).

A disturbance file is a CSV ``time, tau1 .. taun`` (header first; times strictly increasing from 0):
``d_τ`` is piecewise constant, each row holding from its time to the next row's, the last row to the
end of the run. ``hinfgen falsify`` writes its worst disturbance so; ``hinfgen simulate --disturbance``
reads it. :func:`sampled_ratio` is the ratio of a run sampled every ``dt``: ``x = [q̇ − q̇_r; q − q_r;
∫e]`` at the samples (∫e by the trapezoid rule), ``|z|² = xᵀ Z x`` (``dissipation._z_matrix``) integrated
by the trapezoid rule, over ``‖d_τ‖²`` of the file up to the run's end.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from ..util.errors import InputFileError, Problem


@dataclasses.dataclass(frozen=True, eq=False)
class PiecewiseDisturbance:
    """``d_τ(t)``: row j of ``values`` from ``times[j]`` until ``times[j+1]`` (the last row to the end)."""

    times: np.ndarray
    values: np.ndarray

    def __call__(self, t: float) -> np.ndarray:
        j = int(np.searchsorted(self.times, t, side="right")) - 1
        return self.values[max(j, 0)]

    def l2_squared(self, end: float) -> float:
        """``∫₀^end |d_τ|² dt``."""
        stops = np.minimum(np.append(self.times[1:], max(end, self.times[-1])), end)
        spans = np.maximum(stops - np.minimum(self.times, end), 0.0)
        return float(np.sum(np.sum(self.values**2, axis=1) * spans))


def read_disturbance(path, n: int) -> PiecewiseDisturbance:
    path = Path(path)
    try:
        rows = list(csv.reader(path.read_text().splitlines()))
    except OSError as err:
        raise InputFileError(
            [Problem(str(path), None, "", f"cannot read the disturbance file: {err.strerror}")]
        ) from err
    expected = ["time"] + [f"tau{i + 1}" for i in range(n)]
    if not rows or [c.strip() for c in rows[0]] != expected:
        raise InputFileError([Problem(str(path), 1, "header", f"the header must be {','.join(expected)}")])
    times: list[float] = []
    values: list[list[float]] = []
    for line, row in enumerate(rows[1:], 2):
        try:
            numbers = [float(c) for c in row]
        except ValueError:
            numbers = []
        if len(numbers) != n + 1 or not all(math.isfinite(v) for v in numbers):
            raise InputFileError(
                [Problem(str(path), line, "row", f"{n + 1} finite numbers (time, {n} torques) are needed, got {row!r}")]
            )
        if (not times and numbers[0] != 0.0) or (times and numbers[0] <= times[-1]):
            raise InputFileError(
                [Problem(str(path), line, "time", f"times must start at 0 and increase strictly, got {numbers[0]!r}")]
            )
        times.append(numbers[0])
        values.append(numbers[1:])
    if not times:
        raise InputFileError([Problem(str(path), 2, "row", "no rows after the header")])
    return PiecewiseDisturbance(np.array(times), np.array(values))


def sampled_ratio(dt: float, e: np.ndarray, ed: np.ndarray, Z: np.ndarray, d2: float) -> float:
    """``‖z‖₂/‖d_τ‖₂`` of samples every ``dt`` (see the module docstring); ``d2 = ∫|d_τ|²``."""
    n = e.shape[1]
    ei = np.concatenate([np.zeros((1, n)), np.cumsum((e[1:] + e[:-1]) * dt / 2, axis=0)])
    x = np.hstack([ed, e, ei])
    z2_samples = np.einsum("ki,ij,kj->k", x, Z, x)
    z2 = float(np.sum((z2_samples[1:] + z2_samples[:-1]) * dt / 2))
    return math.sqrt(z2 / d2) if d2 > 0 else 0.0
