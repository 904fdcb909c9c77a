"""The motion a controller runs: joint-space waypoints, a quintic between them, at rest at each one.

A motion file (YAML; joint positions in rad for a revolute joint, m for a prismatic one, times in
s from the start of the run)::

    waypoints:
      - {time: 0.0, q: [0, 0, 0, 0, 0, 0]}
      - {time: 4.3, q: [0.6, -0.3, -0.3, 0.6, 0.6, 0.6]}
    duration: 8.0   # optional: length of the run, >= the last waypoint's time

Between waypoints k and k+1 the reference is the quintic of the paper's experiment (section 5),
``q_k + (q_{k+1} − q_k)(10 s³ − 15 s⁴ + 6 s⁵)`` with ``s = (t − t_k)/(t_{k+1} − t_k)``: zero
velocity and acceleration at every waypoint; before the first waypoint's time it holds the first,
after the last it holds the last. Its peak velocity is ``15/8 |Δq|/T`` at mid-segment.

:func:`paper_motion` is the paper's move (0 → ``PAPER_QF`` in ``PAPER_T`` s); :func:`default_motion`
is the paper's move where it fits the robot's limits, else a move of the same shape fitted inside
them; :func:`limit_problems` names every joint, waypoint and value outside a limit.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..util.errors import HinfgenError, InputFileError
from ..util.yamlsource import LocatedYaml
from .model import Robot

#: The paper's experiment (section 5): 0 -> these joint angles (rad; zeros beyond the sixth) in PAPER_T s.
PAPER_QF = (0.6, -0.3, -0.3, 0.6, 0.6, 0.6)
PAPER_T = 4.3
#: Peak |q̇| of the quintic over a segment, per unit of |Δq|/T.
PEAK_VELOCITY = 15 / 8
#: The fitted default motion keeps this fraction of each joint's range clear at both ends ...
DEFAULT_MARGIN = 0.1
#: ... and its peak velocity at most this fraction of the joint's velocity limit.
DEFAULT_VELOCITY_FRACTION = 0.5
#: Displacement of a prismatic joint in the fitted default, as a fraction of its range (m without one).
PRISMATIC_FRACTION = 0.25
PRISMATIC_STEP = 0.1

FILE_KEYS = ("waypoints", "duration")
WAYPOINT_KEYS = ("time", "q")


@dataclasses.dataclass(frozen=True, eq=False)
class Motion:
    """K >= 2 waypoints: ``times`` (K,) strictly increasing, ``points`` (K, n); ``duration`` or None
    (the program's default: the last waypoint's time + 1 s); ``description`` says where it came from."""

    times: tuple[float, ...]
    points: tuple[tuple[float, ...], ...]
    duration: float | None = None
    description: str = ""

    @property
    def ndof(self) -> int:
        return len(self.points[0])

    @property
    def start(self) -> np.ndarray:
        return np.array(self.points[0])

    @property
    def end_time(self) -> float:
        return self.times[-1]

    def run_time(self, default: float) -> float:
        """The run's length: ``duration``, else the larger of ``default`` and the last waypoint's time + 1 s."""
        return self.duration if self.duration is not None else max(default, self.end_time + 1.0)

    def same_as(self, other: "Motion") -> bool:
        return self.times == other.times and self.points == other.points and self.duration == other.duration

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_r, q̇_r, q̈_r at time ``t`` (s from the start), each (n,): a ``Scenario.reference``."""
        times, points = self.times, np.array(self.points)
        k = 0
        while k < len(times) - 2 and not t < times[k + 1]:
            k += 1
        T = times[k + 1] - times[k]
        s = min(max((t - times[k]) / T, 0.0), 1.0)
        dq = points[k + 1] - points[k]
        pos = s**3 * (10 - s * (15 - 6 * s))
        vel = s**2 * (30 - s * (60 - 30 * s)) / T
        acc = s * (60 - s * (180 - 120 * s)) / T**2
        return points[k] + dq * pos, dq * vel, dq * acc

    def peak_velocity(self) -> np.ndarray:
        """Per joint, the largest |q̇_r| over the motion (15/8 |Δq|/T of its fastest segment)."""
        points = np.array(self.points)
        return np.max(PEAK_VELOCITY * np.abs(np.diff(points, axis=0)) / np.diff(self.times)[:, None], axis=0)

    def to_dict(self) -> dict:
        data: dict[str, object] = {
            "waypoints": [{"time": float(t), "q": [float(v) for v in q]} for t, q in zip(self.times, self.points)]
        }
        if self.duration is not None:
            data["duration"] = float(self.duration)
        return data


def paper_motion(n: int) -> Motion:
    """The paper's experiment: from rest at 0 to ``PAPER_QF`` (first n entries, zeros beyond) in ``PAPER_T`` s."""
    qf = tuple(PAPER_QF[i] if i < len(PAPER_QF) else 0.0 for i in range(n))
    return Motion((0.0, PAPER_T), ((0.0,) * n, qf), None, f"the paper's motion: 0 -> {list(qf)} in {PAPER_T:g} s")


def _unit(robot: Robot, i: int) -> str:
    return "rad" if robot.joints[i].kind == "revolute" else "m"


def _joint(robot: Robot, i: int) -> str:
    return robot.joint_label(i)


def limit_problems(robot: Robot, motion: Motion) -> list[str]:
    """Every waypoint value outside its joint's position range and every segment faster than its
    velocity limit, one line each naming the joint (1..n and its name), the value and the range."""
    out = []
    for k, (t, q) in enumerate(zip(motion.times, motion.points)):
        for i, value in enumerate(q):
            position = robot.joints[i].limits.position
            if position is not None and not position[0] <= value <= position[1]:
                u = _unit(robot, i)
                out.append(
                    f"waypoint {k + 1} (t = {t:g} s): {_joint(robot, i)}: q = {value:g} {u} is outside its "
                    f"range [{position[0]:g}, {position[1]:g}] {u}"
                )
    points = np.array(motion.points)
    for k in range(len(motion.times) - 1):
        T = motion.times[k + 1] - motion.times[k]
        for i in range(robot.ndof):
            limit = robot.joints[i].limits.velocity
            peak = PEAK_VELOCITY * abs(points[k + 1, i] - points[k, i]) / T
            if limit is not None and peak > limit:
                u = _unit(robot, i)
                out.append(
                    f"waypoints {k + 1}-{k + 2}: {_joint(robot, i)}: the quintic reaches |qd| = {peak:.4g} "
                    f"{u}/s, above its velocity limit {limit:g} {u}/s (give the segment at least "
                    f"{PEAK_VELOCITY * abs(points[k + 1, i] - points[k, i]) / limit:.3g} s)"
                )
    return out


def sampled_problems(robot: Robot, times, q, qd) -> list[str]:
    """The first sample of each joint outside its position range or above its velocity limit, for a
    reference given by samples (``times`` (N,), ``q`` and ``qd`` (N, n)), e.g. an excitation."""
    times, q, qd = np.asarray(times, float), np.asarray(q, float), np.asarray(qd, float)
    out = []
    for i, joint in enumerate(robot.joints):
        u = _unit(robot, i)
        position, velocity = joint.limits.position, joint.limits.velocity
        if position is not None:
            bad = np.flatnonzero((q[:, i] < position[0]) | (q[:, i] > position[1]))
            if len(bad):
                k = bad[0]
                out.append(
                    f"t = {times[k]:.4g} s: {_joint(robot, i)}: q = {q[k, i]:.6g} {u} is outside its range "
                    f"[{position[0]:g}, {position[1]:g}] {u}"
                )
        if velocity is not None:
            bad = np.flatnonzero(np.abs(qd[:, i]) > velocity)
            if len(bad):
                k = bad[0]
                out.append(
                    f"t = {times[k]:.4g} s: {_joint(robot, i)}: |qd| = {abs(qd[k, i]):.4g} {u}/s is above its "
                    f"velocity limit {velocity:g} {u}/s"
                )
    return out


def check_motion(robot: Robot, motion: Motion, what: str = "the motion") -> None:
    """Raise ``HinfgenError`` (exit 2) listing :func:`limit_problems`, if any."""
    if motion.ndof != robot.ndof:
        raise HinfgenError(f"{what} has {motion.ndof} joint values per waypoint; {robot.name} has {robot.ndof} joints")
    problems = limit_problems(robot, motion)
    if problems:
        raise HinfgenError(f"{what} leaves {robot.name}'s limits:\n  " + "\n  ".join(problems))


def default_motion(robot: Robot) -> Motion:
    """The paper's motion where it fits the robot's position and velocity limits (the RM-10's does),
    else the fitted default: each joint starts at 0, or mid-range where 0 is not inside
    [low + m, high − m] (m = ``DEFAULT_MARGIN`` of the range), and moves by the paper's displacement
    (rad; ``PAPER_QF`` repeated beyond six joints; a prismatic joint ``PRISMATIC_FRACTION`` of its range,
    or ``PRISMATIC_STEP`` m) clipped to [low + m, high − m], in the paper's 4.3 s or longer so that the
    peak velocity stays within ``DEFAULT_VELOCITY_FRACTION`` of every velocity limit."""
    n = robot.ndof
    paper = paper_motion(n)
    misfit = limit_problems(robot, paper)
    if not misfit:
        return paper
    start, target = [], []
    for i, joint in enumerate(robot.joints):
        position = joint.limits.position
        low, high = (-math.inf, math.inf) if position is None else position
        margin = 0.0 if position is None else DEFAULT_MARGIN * (high - low)
        lo, hi = low + margin, high - margin
        s = 0.0 if lo <= 0.0 <= hi else 0.5 * (low + high)
        if joint.kind == "revolute":
            step = PAPER_QF[i % len(PAPER_QF)]
        else:
            step = PRISMATIC_FRACTION * (high - low) if position is not None else PRISMATIC_STEP
        f = min(max(s + step, lo), hi)
        if f == s:  # no room above: go the other way
            f = min(max(s - step, lo), hi)
        start.append(float(s))
        target.append(float(f))
    T = PAPER_T
    for i, joint in enumerate(robot.joints):
        if joint.limits.velocity is not None:
            T = max(T, PEAK_VELOCITY * abs(target[i] - start[i]) / (DEFAULT_VELOCITY_FRACTION * joint.limits.velocity))
    T = math.ceil(T * 10) / 10
    why = misfit[0].split(": ", 1)[1]
    return Motion(
        (0.0, T),
        (tuple(start), tuple(target)),
        None,
        f"the default motion for {robot.name}: {[round(v, 4) for v in start]} -> "
        f"{[round(v, 4) for v in target]} in {T:g} s (the paper's move does not fit: {why}; its "
        f"displacements clipped to the middle {100 * (1 - 2 * DEFAULT_MARGIN):.0f} % of each range, peak "
        f"velocity at most {100 * DEFAULT_VELOCITY_FRACTION:.0f} % of each limit)",
    )


def is_motion_file(path: Path) -> bool:
    """True when the YAML file at ``path`` is a motion file (has ``waypoints``), False otherwise
    (an excitation file has ``omega_f``)."""
    doc = LocatedYaml(Path(path).read_text(), str(path))
    return isinstance(doc.data, dict) and "waypoints" in doc.data


def read_motion(path: Path, ndof: int) -> Motion:
    """Read and check a motion file for a robot with ``ndof`` joints; every problem names its field and line."""
    path = Path(path)
    if not path.is_file():
        raise HinfgenError(f"{path}: no such motion file")
    doc = LocatedYaml(path.read_text(), str(path))
    data = doc.data
    problems = []

    def bad(field, message):
        problems.append(doc.problem(field, message))

    if not isinstance(data, dict):
        raise InputFileError(
            [
                doc.problem(
                    "",
                    "must be a mapping with 'waypoints' (a list of {time: s, q: [...]}) and optionally 'duration' (s)",
                )
            ]
        )
    for key in data:
        if key not in FILE_KEYS:
            bad(str(key), f"unknown key; allowed: {', '.join(FILE_KEYS)}")
    waypoints = data.get("waypoints")
    if "waypoints" not in data:
        bad("", "missing required field 'waypoints' (a list of {time: s, q: [...]})")
    elif not isinstance(waypoints, list) or len(waypoints) < 2:
        bad("waypoints", f"must be a list of at least 2 waypoints {{time: s, q: [n values]}}, got {waypoints!r}")
        waypoints = []
    times: list[float | None] = []  # None: a bad time, reported
    points: list[tuple[float, ...] | None] = []  # None: a bad q, reported
    for k, point in enumerate(waypoints or []):
        where = f"waypoints[{k}]"
        if not isinstance(point, dict):
            bad(where, f"must be a mapping {{time: s, q: [{ndof} values]}}, got {point!r}")
            continue
        for key in point:
            if key not in WAYPOINT_KEYS:
                bad(f"{where}.{key}", f"unknown key; allowed: {', '.join(WAYPOINT_KEYS)}")
        for key in WAYPOINT_KEYS:
            if key not in point:
                bad(where, f"missing required field '{key}'")
        t = point.get("time")
        if "time" in point:
            if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
                bad(f"{where}.time", f"must be a number >= 0 (s from the start of the run), got {t!r}")
                t = None
            elif times and times[-1] is not None and not t > times[-1]:
                bad(f"{where}.time", f"must be later than the previous waypoint's time {times[-1]:g} s, got {t!r}")
        times.append(None if t is None else float(t))
        q = point.get("q")
        if "q" in point:
            if (
                not isinstance(q, list)
                or len(q) != ndof
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in q)
            ):
                bad(
                    f"{where}.q",
                    f"must be a list of {ndof} finite numbers, one per joint (rad for a revolute joint, "
                    f"m for a prismatic one), got {q!r}",
                )
                q = None
        points.append(None if q is None else tuple(float(v) for v in q))
    duration = data.get("duration")
    if "duration" in data:
        if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not math.isfinite(duration):
            bad("duration", f"must be a number (s), at least the last waypoint's time, got {duration!r}")
            duration = None
        elif times and times[-1] is not None and duration < times[-1]:
            bad("duration", f"must be at least the last waypoint's time {times[-1]:g} s, got {duration!r}")
    if problems:
        raise InputFileError(problems)
    # no problem: no None left (each None above comes with its problem)
    checked_times = tuple(t for t in times if t is not None)
    checked_points = tuple(q for q in points if q is not None)
    return Motion(checked_times, checked_points, None if duration is None else float(duration), f"the motion of {path}")


def motion_text(motion: Motion) -> str:
    """The motion file of ``motion`` (what :func:`read_motion` reads back to the same values)."""
    lines = ["# joint positions in rad (revolute) or m (prismatic), times in s from the start of the run", "waypoints:"]
    for t, q in zip(motion.times, motion.points):
        lines.append(f"  - {{time: {float(t)!r}, q: [{', '.join(repr(float(v)) for v in q)}]}}")
    if motion.duration is not None:
        lines.append(f"duration: {float(motion.duration)!r}   # length of the run, s")
    return "\n".join(lines) + "\n"
