"""Did a closed-loop run fail? One criterion for ``hinfgen simulate``, the identification log and campaigns.

:func:`judge` is a pure function of the sampled trajectory (times, true ``q``, ``q̇``, reference
``q_r``, the samples where the command is at its torque limit) and the robot's limits; it returns
a frozen :class:`Verdict`. A run fails, for the first of these in time (joint numbers 1..n):

* ``non-finite``: a non-finite ``q`` or ``q̇`` — or the loop stopped integrating (``stopped_at``,
  the state left ``|q|, |q̇| < 1e4``);
* ``tracking error``: ``|e_i| = |q_i − q_r,i|`` above :data:`ERROR_FRACTION` (half) of the joint's
  position range, at most :data:`ERROR_CAP` (π rad, 1 m prismatic), which is also the bound of a joint
  without a range;
* ``velocity``: ``|q̇_i|`` above :data:`VELOCITY_FACTOR` × the joint's velocity limit (without one:
  :data:`VELOCITY_CAP`, 100 rad/s or 10 m/s);
* ``position range``: ``q_i`` outside the joint's position range by more than
  :data:`RANGE_TOLERANCE` of its width;

and, when none of these happened, ``saturated``: some joint's command at its torque limit in more
than :data:`SATURATION_FRACTION` of the samples (the joint named is the one saturated longest).
``diverged_at`` is the time of the first sample past a divergence bound (the first three), or
``None``: a run can fail (leaving its range, saturating) without diverging.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..robot.model import Robot

#: |e_i| above this fraction of the joint's position range is divergence ...
ERROR_FRACTION = 0.5
#: ... and above this in any case (rad for a revolute joint, m for a prismatic one).
ERROR_CAP = {"revolute": math.pi, "prismatic": 1.0}
#: |q̇_i| above this multiple of the joint's velocity limit is divergence ...
VELOCITY_FACTOR = 2.0
#: ... and above this without a velocity limit (rad/s, m/s).
VELOCITY_CAP = {"revolute": 100.0, "prismatic": 10.0}
#: q_i beyond its position range by more than this fraction of the range's width leaves the range.
RANGE_TOLERANCE = 0.01
#: A run with some joint saturated in more than this fraction of its samples fails.
SATURATION_FRACTION = 0.5

REASONS = ("non-finite", "tracking error", "velocity", "position range", "saturated")


@dataclasses.dataclass(frozen=True)
class Bounds:
    """Per-joint bounds of :func:`judge` for one robot (tuples of n floats; ranges ``±inf`` where none)."""

    error: tuple[float, ...]
    velocity: tuple[float, ...]
    q_min: tuple[float, ...]
    q_max: tuple[float, ...]
    units: tuple[str, ...]  # 'rad' or 'm'
    names: tuple[str, ...]

    @classmethod
    def of(cls, robot: Robot) -> "Bounds":
        error, velocity, lo, hi, units = [], [], [], [], []
        for joint in robot.joints:
            limits = joint.limits
            cap = ERROR_CAP[joint.kind]
            if limits.position is not None:
                low, high = limits.position
                error.append(min(cap, ERROR_FRACTION * (high - low)))
                tol = RANGE_TOLERANCE * (high - low)
                lo.append(low - tol)
                hi.append(high + tol)
            else:
                error.append(cap)
                lo.append(-math.inf)
                hi.append(math.inf)
            velocity.append(
                VELOCITY_FACTOR * limits.velocity if limits.velocity is not None else VELOCITY_CAP[joint.kind]
            )
            units.append("rad" if joint.kind == "revolute" else "m")
        return cls(
            tuple(error), tuple(velocity), tuple(lo), tuple(hi), tuple(units), tuple(j.name for j in robot.joints)
        )


@dataclasses.dataclass(frozen=True)
class Failure:
    """Why a run failed: ``reason`` (one of :data:`REASONS`), the joint (1-based, or None), when, and what."""

    reason: str
    joint: int | None
    joint_name: str | None
    time: float | None
    value: float | None
    bound: float | None
    message: str

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class Verdict:
    """The outcome of :func:`judge`: ``failure`` None when the run passed."""

    failure: Failure | None
    diverged_at: float | None
    saturated_fraction: float

    @property
    def failed(self) -> bool:
        return self.failure is not None

    def to_dict(self) -> dict:
        return {
            "failed": self.failed,
            "diverged_at": self.diverged_at,
            "saturated_fraction": self.saturated_fraction,
            "failure": None if self.failure is None else self.failure.to_dict(),
        }


def _first(mask: np.ndarray):
    """(sample, joint) of the first True of a (samples, n) mask, or None."""
    rows = np.flatnonzero(np.any(mask, axis=1))
    if not len(rows):
        return None
    k = int(rows[0])
    return k, int(np.flatnonzero(mask[k])[0])


def judge(t, q, qd, qr, saturated, robot: Robot, *, stopped_at: float | None = None) -> Verdict:
    """The verdict on one run (see the module docstring for the criterion).

    ``t`` (N,), ``q``, ``qd``, ``qr`` and ``saturated`` (N, n): the samples of the run;
    ``stopped_at``: the time the simulation stopped integrating a diverged state, if it did.
    """
    t = np.asarray(t, dtype=float)
    q, qd, qr = (np.asarray(v, dtype=float) for v in (q, qd, qr))
    saturated = np.asarray(saturated, dtype=bool)
    b = Bounds.of(robot)
    names = b.names

    def failure(reason, k, i, value, bound, text):
        when = None if k is None else float(t[k])
        joint = None if i is None else i + 1
        where = "" if i is None else robot.joint_label(i)
        at = "" if when is None else f" at t = {when:.4g} s"
        return Failure(
            reason,
            joint,
            None if i is None else names[i],
            when,
            None if value is None else float(value),
            None if bound is None else float(bound),
            f"{where}: {text}{at}" if where else f"{text}{at}",
        )

    candidates = []  # (sample, failure, divergence?)
    finite = np.isfinite(q) & np.isfinite(qd)
    hit = _first(~finite)
    if hit is not None:
        k, i = hit
        candidates.append((k, failure("non-finite", k, i, None, None, "non-finite state"), True))
    elif stopped_at is not None:
        k = len(t) - 1
        candidates.append(
            (
                k + 1,
                Failure(
                    "non-finite",
                    None,
                    None,
                    float(stopped_at),
                    None,
                    None,
                    f"the state left |q|, |qd| < 1e4 (or became non-finite) at t = {stopped_at:.4g} s",
                ),
                True,
            )
        )
    with np.errstate(invalid="ignore"):
        e = np.abs(np.where(finite, q - qr, 0.0))
        v = np.abs(np.where(finite, qd, 0.0))
        qq = np.where(finite, q, 0.0)
        checks = (
            (
                "tracking error",
                e > np.array(b.error),
                e,
                b.error,
                "|e| = {value:.4g} {unit} above {bound:.4g} {unit}",
                True,
            ),
            (
                "velocity",
                v > np.array(b.velocity),
                v,
                b.velocity,
                "|qd| = {value:.4g} {unit}/s above {bound:.4g} {unit}/s",
                True,
            ),
            (
                "position range",
                (qq < np.array(b.q_min)) | (qq > np.array(b.q_max)),
                qq,
                None,
                "q = {value:.4g} {unit} outside its range [{low:.4g}, {high:.4g}] {unit}",
                False,
            ),
        )
    for reason, mask, values, bounds, text, divergence in checks:
        hit = _first(mask)
        if hit is None:
            continue
        k, i = hit
        low, high = robot.joints[i].limits.position or (-math.inf, math.inf)
        bound = bounds[i] if bounds is not None else (low if values[k, i] < low else high)
        message = text.format(value=values[k, i], bound=bound, unit=b.units[i], low=low, high=high)
        candidates.append((k, failure(reason, k, i, values[k, i], bound, message), divergence))
    diverging = [k for k, _, divergence in candidates if divergence]
    diverged_at = None
    if diverging:
        k = min(diverging)
        if k < len(t):
            diverged_at = float(t[k])
        elif stopped_at is not None:  # sample len(t): the stop, a candidate only with stopped_at
            diverged_at = float(stopped_at)
    any_saturated = float(np.mean(np.any(saturated, axis=1))) if len(t) else 0.0
    chosen = None
    if candidates:
        chosen = min(candidates, key=lambda c: c[0])[1]
    elif saturated.size:
        per_joint = np.mean(saturated, axis=0)
        i = int(np.argmax(per_joint))
        if per_joint[i] > SATURATION_FRACTION:
            chosen = failure(
                "saturated",
                None,
                i,
                per_joint[i],
                SATURATION_FRACTION,
                f"the command is at its torque limit in {100 * per_joint[i]:.0f} % of the run "
                f"(more than {100 * SATURATION_FRACTION:.0f} %)",
            )
    return Verdict(chosen, diverged_at, any_saturated)
