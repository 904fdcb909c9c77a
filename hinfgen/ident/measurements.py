"""Measurement CSV files: what ``identify`` reads and what a log of the robot writes.

The contract: a header row, then one row per sample with the columns ``time``
(s, strictly increasing), ``q1..qn`` (rad or m), ``tau1..taun`` (N m or N, link side) and
optionally ``qd1..qdn`` and ``qdd1..qddn`` (used instead of differentiating when present);
other columns are ignored. A real controller's log jitters, so ``uniform`` resamples a
file onto the uniform grid of its median step (linear interpolation) and says so.
Every problem names the file, the line and the column.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import math
import re
from pathlib import Path

import numpy as np

from ..util.errors import InputFileError, Problem, shown
from ..util.outdir import write_file

JITTER_TOLERANCE = 1e-6  # relative spread of the time steps below which a log counts as uniform


@dataclasses.dataclass(frozen=True, eq=False)
class Measurement:
    """One experiment: samples of q and tau (and q̇, q̈ when the file has them)."""

    file: str
    sha256: str
    time: np.ndarray  # (N,)
    q: np.ndarray  # (N, n)
    tau: np.ndarray  # (N, n)
    qd: np.ndarray | None = None
    qdd: np.ndarray | None = None
    note: str = ""  # what was done to it (resampling)

    @property
    def samples(self) -> int:
        return self.time.size


def _fail(file: str, line: int | None, column: str, message: str):
    raise InputFileError([Problem(file, line, f"column '{column}'" if column else "", message)])


def _columns(header: list[str], file: str, ndof: int) -> dict[str, int]:
    index = {name.strip(): k for k, name in enumerate(header)}
    joints = {int(m.group(1)) for name in index for m in [re.fullmatch(r"q(\d+)", name)] if m}
    if joints and max(joints) != ndof and "q1" in index:
        _fail(
            file,
            1,
            "",
            f"has q1..q{max(joints)}: a log of a robot with {max(joints)} joints, but this robot has {ndof}",
        )
    needed = ["time"] + [f"q{i}" for i in range(1, ndof + 1)] + [f"tau{i}" for i in range(1, ndof + 1)]
    missing = [name for name in needed if name not in index]
    if missing:
        _fail(
            file,
            1,
            "",
            f"missing column(s) {', '.join(missing)}; a measurement file needs time, "
            f"q1..q{ndof}, tau1..tau{ndof} (optional qd1..qd{ndof}, qdd1..qdd{ndof})",
        )
    for prefix in ("qd", "qdd"):
        present = [f"{prefix}{i}" for i in range(1, ndof + 1) if f"{prefix}{i}" in index]
        if present and len(present) != ndof:
            _fail(file, 1, "", f"has {', '.join(present)} but not all of {prefix}1..{prefix}{ndof}")
        needed += [f"{prefix}{i}" for i in range(1, ndof + 1)] if present else []
    return {name: index[name] for name in needed}


def read_measurement(path: str | Path, ndof: int) -> Measurement:
    """Read and check one measurement file for a robot with ``ndof`` joints."""
    file = str(path)
    path = Path(path)
    if not path.is_file():
        _fail(file, None, "", "no such file")
    raw = path.read_bytes()
    rows = list(csv.reader(raw.decode("utf-8", errors="replace").splitlines()))
    if not rows:
        _fail(file, 1, "", "empty file; the first row must be the header (time, q1.., tau1..)")
    columns = _columns(rows[0], file, ndof)
    data = np.empty((len(rows) - 1, len(columns)))
    for line, row in enumerate(rows[1:], start=2):
        for k, (name, col) in enumerate(columns.items()):
            text = row[col].strip() if col < len(row) else ""
            try:
                value = float(text)
            except ValueError:
                _fail(file, line, name, f"not a number: {text!r}" if text else "missing value")
            if not math.isfinite(value):
                _fail(file, line, name, f"must be finite, got {text!r}")
            data[line - 2, k] = value
    if data.shape[0] < 3:
        _fail(file, None, "", f"has {data.shape[0]} samples; at least 3 are needed")
    time = data[:, 0]
    steps = np.diff(time)
    if np.any(steps <= 0):
        bad = int(np.flatnonzero(steps <= 0)[0])
        _fail(file, bad + 3, "time", f"must be strictly increasing: {shown(time[bad + 1])} after {shown(time[bad])}")
    block = {name: data[:, k] for k, name in enumerate(columns)}

    def joints(prefix):
        names = [f"{prefix}{i}" for i in range(1, ndof + 1)]
        return np.stack([block[n] for n in names], axis=1) if names[0] in block else None

    return Measurement(
        file, hashlib.sha256(raw).hexdigest(), time, joints("q"), joints("tau"), joints("qd"), joints("qdd")
    )


def uniform(measurement: Measurement) -> Measurement:
    """The measurement on a uniform time grid (its median step), by linear interpolation;
    unchanged when its steps are already uniform."""
    steps = np.diff(measurement.time)
    step = float(np.median(steps))
    if np.ptp(steps) <= JITTER_TOLERANCE * step:
        return measurement
    count = int(np.floor((measurement.time[-1] - measurement.time[0]) / step)) + 1
    grid = measurement.time[0] + step * np.arange(count)

    def resample(values):
        if values is None:
            return None
        return np.stack([np.interp(grid, measurement.time, values[:, i]) for i in range(values.shape[1])], axis=1)

    note = (
        f"resampled onto a uniform {1e3 * step:.4g} ms grid (time steps varied from "
        f"{1e3 * steps.min():.4g} to {1e3 * steps.max():.4g} ms)"
    )
    return dataclasses.replace(
        measurement,
        time=grid,
        q=resample(measurement.q),
        tau=resample(measurement.tau),
        qd=resample(measurement.qd),
        qdd=resample(measurement.qdd),
        note=note,
    )


def held_torque_at_samples(tau: np.ndarray) -> np.ndarray:
    """The torque 'at' sample k of a zero-order hold, (N, n): the mean of the values held before
    and after it -- what a central estimate of q̈ at the sample sees; logging the held value instead
    biases an identification by O(dt)."""
    out = np.array(tau, dtype=float)
    out[1:] = 0.5 * (out[1:] + out[:-1])
    return out


def write_measurement(path: str | Path, time, q, tau, qd=None, qdd=None) -> None:
    """Write a measurement file of the contract above (full double precision), atomically."""
    n = np.shape(q)[1]
    blocks = [("q", q), ("tau", tau), ("qd", qd), ("qdd", qdd)]
    header = ["time"] + [f"{p}{i}" for p, v in blocks if v is not None for i in range(1, n + 1)]
    table = np.column_stack([time] + [v for _, v in blocks if v is not None])
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(header)
    writer.writerows([[repr(float(x)) for x in row] for row in table])
    write_file(path, text.getvalue())
