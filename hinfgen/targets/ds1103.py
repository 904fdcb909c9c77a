"""The dSPACE DS1103 board (the paper's section 5 set-up): its encoder channels and counters, and
the checks a robot must pass before a controller is generated for it (``--target ds1103``)."""

from __future__ import annotations

from ..robot.model import Robot
from ..util.errors import HinfgenError

#: Digital incremental-encoder channels of the DS1103 (1-6; channel 7 is the analogue sin/cos interface).
ENCODERS = 6
#: Counter range in encoder lines (4 counts a line): channels 1-5 count 24 bits, channel 6 32 bits
#: (the board adapter selects its 32-bit mode).
COUNTER_LINES = {ch: (2**23 if ch <= 5 else 2**31) / 4 for ch in range(1, ENCODERS + 1)}


def counter_span(channel: int, lines_per_unit: float) -> float:
    """The joint motion (rad or m, either way from zero) the counter of ``channel`` covers."""
    return COUNTER_LINES[min(channel, ENCODERS)] / lines_per_unit


def check(robot: Robot, lines_per_unit: list[float]) -> None:
    """Refuse a robot the board cannot run: more joints than encoder channels, or position limits
    beyond what a joint's counter covers (``lines_per_unit``: encoder lines per rad or m, per joint)."""
    if robot.ndof > ENCODERS:
        raise HinfgenError(
            f"{robot.name} has {robot.ndof} joints; the DS1103 has {ENCODERS} digital "
            "incremental-encoder channels (1-6; channel 7 is the analogue sin/cos interface)"
        )
    for i, (joint, lines) in enumerate(zip(robot.joints, lines_per_unit)):
        span = counter_span(i + 1, lines)
        limits = joint.limits.position
        if limits is not None and max(map(abs, limits)) >= span:
            unit = "rad" if joint.kind == "revolute" else "m"
            raise HinfgenError(
                f"joint {i + 1} ({joint.name}): the DS1103 counter of channel {i + 1} covers "
                f"+-{span:.4g} {unit} of joint motion, less than the position limits"
            )
