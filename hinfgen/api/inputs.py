"""What the commands read besides the robot and its weights: motion files, checked against the robot's limits."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from ..util.errors import HinfgenError

if TYPE_CHECKING:
    from ..design.compensation import FrictionCompensation
    from ..ident.excitation import Fourier
    from ..robot.model import Robot
    from ..robot.motion import Motion


def read_motion_file(path: str | Path, robot: Robot) -> tuple[Motion | None, Fourier | None]:
    """A motion file: ``(Motion, None)`` for waypoints, ``(None, Fourier)`` for an excitation file
    (``omega_f``, what ``reference`` takes); either checked against the robot's limits (exit 2)."""
    import numpy as np

    from ..ident.excitation import read_excitation
    from ..robot.motion import check_motion, is_motion_file, read_motion, sampled_problems

    path = Path(path)
    if not path.is_file():
        raise HinfgenError(f"{path}: no such motion file (waypoints, or an excitation file of hinfgen excite)")
    if is_motion_file(path):
        motion = read_motion(path, robot.ndof)
        check_motion(robot, motion, f"{path}")
        return motion, None
    fourier = read_excitation(path, robot.ndof, robot.name)
    times = np.linspace(0.0, fourier.period, 2001)
    q, qd, _ = fourier.evaluate(times)
    problems = sampled_problems(robot, times, q, qd)
    if problems:
        raise HinfgenError(f"the excitation of {path} leaves {robot.name}'s limits:\n  " + "\n  ".join(problems))
    return None, fourier


def motion_of(robot: Robot, motion: str | Path | Motion | None) -> tuple[Motion | None, Fourier | None]:
    """``motion`` as given (a file, or a :class:`~hinfgen.robot.motion.Motion`, checked against the limits),
    or ``(None, None)``."""
    from ..robot.motion import Motion, check_motion

    if motion is None:
        return None, None
    if isinstance(motion, Motion):
        check_motion(robot, motion, "the motion")
        return motion, None
    return read_motion_file(motion, robot)


def compensation(
    robot: Robot, fraction: float, velocity: float | None, warn: Callable[[str], Any] | None = None
) -> FrictionCompensation | None:
    """The feed-forward compensation of ``fraction`` of the robot file's friction (docs/theory.md §6);
    ``warn`` is told when the robot has no friction to compensate."""
    from ..design.compensation import FrictionCompensation

    found = FrictionCompensation.from_robot(robot, fraction, velocity)
    if found is None and fraction > 0 and warn is not None:
        warn(f"{robot.name} has no viscous or Coulomb friction in its robot file: --friction-compensation adds nothing")
    return found
