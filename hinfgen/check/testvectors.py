"""Reproducible random test vectors of ``hinfgen verify``: independent states, and a step sequence that saturates and faults."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..robot.model import Robot
from ..util.errors import HinfgenError


@dataclasses.dataclass(frozen=True)
class StateSet:
    """Independent random states, each row one sample, shape (count, n)."""

    q: np.ndarray
    qd: np.ndarray
    qr: np.ndarray
    qdr: np.ndarray
    qddr: np.ndarray
    ei: np.ndarray

    def __len__(self) -> int:
        return self.q.shape[0]


@dataclasses.dataclass(frozen=True)
class StepSet:
    """The inputs of consecutive ``<p>_step`` calls, shape (count, n)."""

    q: np.ndarray
    qd: np.ndarray
    qr: np.ndarray
    qdr: np.ndarray
    qddr: np.ndarray

    def __len__(self) -> int:
        return self.q.shape[0]


@dataclasses.dataclass(frozen=True)
class Vectors:
    """Test vectors; every value is representable in float, so one set serves both precisions."""

    states: StateSet
    steps: StepSet
    seed: int
    dt: float

    @property
    def ndof(self) -> int:
        return self.states.q.shape[1]


def _f32(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return np.asarray(x, dtype=np.float64).astype(np.float32).astype(np.float64)


def _ranges(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(low, high) position and speed bound of each joint: its limits, else ±π rad / ±1 m, 2 /s."""
    low, high, speed = [], [], []
    for joint in robot.joints:
        default = math.pi if joint.kind == "revolute" else 1.0
        lo, hi = joint.limits.position if joint.limits.position is not None else (-default, default)
        low.append(lo)
        high.append(hi)
        speed.append(joint.limits.velocity if joint.limits.velocity else 2.0)
    return np.array(low), np.array(high), np.array(speed)


def make_vectors(robot: Robot, states: int = 1000, steps: int = 1000, seed: int = 0, dt: float = 1e-3) -> Vectors:
    """Reproducible test vectors for ``robot`` (module docstring)."""
    if states < 0 or steps < 0:
        raise HinfgenError(f"the numbers of states and steps must be >= 0, got {states} and {steps}")
    rng = np.random.default_rng(seed)
    n = robot.ndof
    low, high, speed = _ranges(robot)
    shape = (states, n)
    q = rng.uniform(low, high, shape)
    state_set = StateSet(
        q=_f32(q),
        qd=_f32(rng.uniform(-speed, speed, shape)),
        qr=_f32(q + rng.uniform(-0.3, 0.3, shape)),
        qdr=_f32(rng.uniform(-speed, speed, shape)),
        qddr=_f32(rng.uniform(-5.0, 5.0, shape)),
        ei=_f32(rng.uniform(-0.5, 0.5, shape)),
    )
    t = (np.arange(steps) * dt)[:, None]
    centre, half = (low + high) / 2, (high - low) / 2
    amp, w, phase = rng.uniform(0.2, 0.6, n) * half, rng.uniform(1.0, 4.0, n), rng.uniform(0, 2 * math.pi, n)
    err, we, pe = rng.uniform(0.02, 0.2, n), rng.uniform(5.0, 20.0, n), rng.uniform(0, 2 * math.pi, n)
    arg, earg = w * t + phase, we * t + pe
    qr = centre + amp * np.sin(arg)
    qdr = amp * w * np.cos(arg)
    qddr = -amp * w**2 * np.sin(arg)
    q = qr + err * np.sin(earg)
    qd = qdr + err * we * np.cos(earg) + rng.normal(0.0, 0.01, (steps, n))
    burst = slice(int(0.4 * steps), int(0.6 * steps))
    qddr[burst] += 200.0 * rng.choice([-1.0, 1.0], n)
    if steps >= 100:
        qd[steps - steps // 100, 0] = np.nan
    step_set = StepSet(q=_f32(q), qd=_f32(qd), qr=_f32(qr), qdr=_f32(qdr), qddr=_f32(qddr))
    return Vectors(state_set, step_set, seed, dt)
