"""From measured q and tau to the samples of the regression (docs/theory.md §8).

q is low-pass filtered with a zero-phase Butterworth filter (``scipy.signal.filtfilt``, order
``ORDER``, cut-off ``cutoff`` Hz) and differentiated by fourth-order central differences
(error (w h)^4 / 30: nothing at the excitation's frequencies); tau goes through the *same*
filter (Gautier's parallel filtering, so that the regression stays unbiased) -- and so do the
regressor's Coulomb columns [q̇ > 0], [q̇ < 0], the only ones with steps that the filter changes
(it leaves the smooth, band-limited columns alone), so no sample near q̇ = 0 has to be dropped:
the filtered torque step and the filtered columns match. Measured q̇ and
q̈ columns are filtered and used instead of differences. The filter's start and end
transients are cut off and the result decimated to about ``SAMPLES_PER_CUTOFF`` samples per
cut-off period: the filter has removed everything above the cut-off anyway. The smooth
regressor columns are computed from the filtered states, not filtered themselves: the torque's
harmonics (a nonlinear arm's reach several times the excitation's highest frequency) must lie
well below the cut-off, or the filter's gain there (1 - (f/fc)^8 for this filter) biases the fit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.signal

from ..util.errors import HinfgenError
from .measurements import Measurement, uniform
from .regressor import coulomb_columns

ORDER = 4
SAMPLES_PER_CUTOFF = 2  # after decimation: samples per period of the cut-off frequency (Nyquist = cut-off,
#                        so the filtered noise of successive samples is nearly uncorrelated: honest sigmas)
TRIM_PERIODS = 10.0  # cut-off periods dropped at each end (the filter's transients decay below 1e-10)


@dataclasses.dataclass(frozen=True, eq=False)
class Samples:
    """Filtered, differentiated and decimated states and torques of one or more experiments."""

    q: np.ndarray  # (N, n)
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    coulomb: np.ndarray  # (N, n, 2) filtered Coulomb columns
    notes: tuple = ()

    @property
    def count(self) -> int:
        return self.q.shape[0]

    @staticmethod
    def join(parts: list["Samples"]) -> "Samples":
        return Samples(
            *(np.concatenate([getattr(p, f) for p in parts]) for f in ("q", "qd", "qdd", "tau", "coulomb")),
            notes=tuple(n for p in parts for n in p.notes),
        )


def _derivative(values: np.ndarray, step: float) -> np.ndarray:
    """Fourth-order central differences inside, second-order one-sided ones at the ends."""
    out = np.gradient(values, step, axis=0, edge_order=2)
    out[2:-2] = (values[:-4] - 8 * values[1:-3] + 8 * values[3:-1] - values[4:]) / (12 * step)
    return out


def prepare(measurement: Measurement, cutoff: float) -> Samples:
    """The regression samples of one measurement (resampled first when its time jitters)."""
    m = uniform(measurement)
    step = float(m.time[1] - m.time[0])
    nyquist = 0.5 / step
    if not 0 < cutoff < nyquist:
        raise HinfgenError(
            f"{m.file}: the filter cut-off {cutoff:g} Hz must be below the Nyquist frequency "
            f"{nyquist:.4g} Hz of its {1e3 * step:.4g} ms sampling; choose a lower --cutoff"
        )
    b, a = scipy.signal.butter(ORDER, cutoff / nyquist)
    trim = int(np.ceil(TRIM_PERIODS / (cutoff * step)))
    if m.samples <= 2 * trim + 4:
        raise HinfgenError(
            f"{m.file}: {m.samples} samples over {m.time[-1] - m.time[0]:.4g} s is too short "
            f"for a {cutoff:g} Hz filter (it needs more than {2 * trim + 4})"
        )

    def smooth(values):
        return scipy.signal.filtfilt(b, a, values, axis=0, padlen=min(m.samples - 1, 2 * trim))

    q = smooth(m.q)
    qd = smooth(m.qd) if m.qd is not None else _derivative(q, step)
    qdd = smooth(m.qdd) if m.qdd is not None else _derivative(qd, step)
    tau = smooth(m.tau)
    coulomb = smooth(coulomb_columns(qd))
    keep = slice(trim, m.samples - trim, max(1, int(nyquist / (SAMPLES_PER_CUTOFF * cutoff / 2))))
    notes = (f"{m.file}: {m.note}",) if m.note else ()
    return Samples(q[keep], qd[keep], qdd[keep], tau[keep], coulomb[keep], notes)
