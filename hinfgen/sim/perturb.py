"""The perturbation file of a robustness campaign and the perturbed robots it draws (docs/theory.md §10).

```yaml
seed: 1
mass: 0.2              # relative: each link's mass uniform in [1-0.2, 1+0.2]; its inertia scaled with it
com: 0.01              # m: each link's COM moved uniformly within ±0.01 per axis (inertia about the COM kept)
payload: [0.0, 5.0]    # kg, uniform, a point mass at the tool flange (the last link's payload point)
friction: 0.5          # relative: per joint, its viscous level, its dry levels (Coulomb pair and static
                       #   together, so static >= Coulomb holds) and its dead zone each uniform in [0.5, 1.5]
encoder_noise: 1.0e-4  # rad (or m), Gaussian standard deviation on the measured q
delay: [0, 1]          # whole samples of measurement delay, uniform integer
motion: paper          # or a motion file (waypoints); the same for every run
pass: {max_error: 0.1, final_error: 0.01}   # rad: a run passes when both hold and nothing diverged
```

Every entry is optional (no perturbation, the paper's motion, no pass criteria beyond "did not
diverge"). Run k's draws come from ``numpy.random.default_rng([seed, k])`` alone, always in the
same order and all of them whatever the file sets, so a run's robot does not depend on which
worker draws it, on the batch or on the other runs. The encoder noise of run k is drawn, sample by
sample as ``hinfgen simulate --noise`` draws it, from its own integer seed ``noise_seed`` (the first
draw of run k), so ``simulate --seed noise_seed`` replays it. Every perturbed robot is physically
consistent: masses stay positive (``mass < 1``), each inertia about its COM is the nominal one
times the mass factor (positive definite, triangle inequalities kept), and a point payload is
merged by the parallel-axis theorem.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..robot.model import Robot
from ..util.errors import InputFileError, Problem
from ..util.yamlsource import LocatedYaml

KEYS = ("seed", "mass", "com", "payload", "friction", "encoder_noise", "delay", "motion", "pass")
PASS_KEYS = ("max_error", "final_error")


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """A validated perturbation file (see the module docstring for the meaning of each field)."""

    seed: int = 0
    mass: float = 0.0
    com: float = 0.0
    payload: tuple = (0.0, 0.0)
    friction: float = 0.0
    encoder_noise: float = 0.0
    delay: tuple = (0, 0)
    motion: str = "paper"
    max_error: float | None = None
    final_error: float | None = None
    source: str = ""

    def to_dict(self) -> dict:
        return {
            "seed": self.seed,
            "mass": self.mass,
            "com": self.com,
            "payload": list(self.payload),
            "friction": self.friction,
            "encoder_noise": self.encoder_noise,
            "delay": list(self.delay),
            "motion": self.motion,
            "pass": {"max_error": self.max_error, "final_error": self.final_error},
        }


@dataclasses.dataclass(frozen=True)
class Draw:
    """Run k's random draws: per joint mass factor, COM shift (n x 3), friction factors; payload (kg),
    measurement delay (samples) and the integer seed of its encoder noise."""

    index: int
    mass: np.ndarray
    com: np.ndarray
    viscous: np.ndarray
    dry: np.ndarray
    dead_zone: np.ndarray
    payload: float
    delay: int
    noise_seed: int

    def columns(self) -> dict:
        """Flat parameter columns for the results table."""
        out = {"payload": self.payload, "delay": self.delay, "noise_seed": self.noise_seed}
        for i in range(len(self.mass)):
            out[f"mass_{i + 1}"] = float(self.mass[i])
            for a, axis in enumerate("xyz"):
                out[f"com_{axis}_{i + 1}"] = float(self.com[i, a])
            out[f"viscous_{i + 1}"] = float(self.viscous[i])
            out[f"dry_{i + 1}"] = float(self.dry[i])
            out[f"dead_zone_{i + 1}"] = float(self.dead_zone[i])
        return out


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def parse_perturbation(text: str, filename: str) -> Perturbation:
    """Validate a perturbation file; every problem names the file, line, field and what is allowed."""
    doc = LocatedYaml(text, filename)
    data = doc.data if doc.data is not None else {}
    problems: list[Problem] = []
    if not isinstance(data, dict):
        raise InputFileError([doc.problem("", "a perturbation file is a mapping of " + ", ".join(KEYS))])
    for key in data:
        if key not in KEYS:
            problems.append(doc.problem(str(key), f"unknown field '{key}'; allowed: {', '.join(KEYS)}"))
    values: dict = {}

    def number(key, value, low, high=None, what=""):
        ok = _is_number(value) and value >= low and (high is None or value < high)
        if not ok:
            bound = f">= {low:g}" + (f" and < {high:g}" if high is not None else "")
            problems.append(doc.problem(key, f"{key} must be a number {bound}{what}, got {value!r}"))
        return float(value) if ok else None

    def interval(key, value, integer: bool):
        kind = "whole numbers" if integer else "numbers"
        ok = (
            isinstance(value, list)
            and len(value) == 2
            and all(_is_number(v) for v in value)
            and (not integer or all(isinstance(v, int) for v in value))
            and 0 <= value[0] <= value[1]
        )
        if not ok:
            problems.append(
                doc.problem(key, f"{key} must be [low, high], two {kind} with 0 <= low <= high, got {value!r}")
            )
            return None
        return tuple(int(v) if integer else float(v) for v in value)

    if "seed" in data:
        seed = data["seed"]
        if isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0:
            values["seed"] = seed
        else:
            problems.append(doc.problem("seed", f"seed must be a whole number >= 0, got {seed!r}"))
    if "mass" in data:
        values["mass"] = number("mass", data["mass"], 0.0, 1.0, " (relative: masses stay positive)")
    if "com" in data:
        values["com"] = number("com", data["com"], 0.0, None, " (m)")
    if "friction" in data:
        values["friction"] = number("friction", data["friction"], 0.0, 1.0 + 1e-12, " (relative, at most 1)")
    if "encoder_noise" in data:
        values["encoder_noise"] = number("encoder_noise", data["encoder_noise"], 0.0, None, " (rad or m)")
    if "payload" in data:
        values["payload"] = interval("payload", data["payload"], integer=False)
    if "delay" in data:
        values["delay"] = interval("delay", data["delay"], integer=True)
    if "motion" in data:
        motion = data["motion"]
        if isinstance(motion, str) and motion:
            values["motion"] = motion if motion == "paper" else str(Path(filename).parent / motion)
        else:
            problems.append(
                doc.problem("motion", f"motion must be 'paper' or the path of a motion file, got {motion!r}")
            )
    if "pass" in data:
        criteria = data["pass"]
        if not isinstance(criteria, dict):
            problems.append(doc.problem("pass", "pass must be a mapping {max_error: RAD, final_error: RAD}"))
        else:
            for key, value in criteria.items():
                path = f"pass.{key}"
                if key not in PASS_KEYS:
                    problems.append(doc.problem(path, f"unknown field '{key}'; allowed: {', '.join(PASS_KEYS)}"))
                elif _is_number(value) and value > 0:
                    values[key] = float(value)
                else:
                    problems.append(doc.problem(path, f"{path} must be a number > 0 (rad), got {value!r}"))
    if problems:
        raise InputFileError(problems)
    return Perturbation(**values, source=filename)


def read_perturbation(path) -> Perturbation:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise InputFileError(
            [Problem(str(path), None, "", f"cannot read the perturbation file: {err.strerror}")]
        ) from err
    return parse_perturbation(text, str(path))


def draw(perturbation: Perturbation, n: int, k: int) -> Draw:
    """Run ``k``'s draws, from ``default_rng([seed, k])`` alone, in a fixed order."""
    rng = np.random.default_rng([perturbation.seed, k])
    noise_seed = int(rng.integers(0, 2**63 - 1))
    p = perturbation
    mass = rng.uniform(1 - p.mass, 1 + p.mass, n)
    com = rng.uniform(-p.com, p.com, (n, 3))
    viscous, dry, dead = (rng.uniform(1 - p.friction, 1 + p.friction, n) for _ in range(3))
    payload = float(rng.uniform(*p.payload))
    delay = int(rng.integers(p.delay[0], p.delay[1] + 1))
    return Draw(
        index=k,
        mass=mass,
        com=com,
        viscous=viscous,
        dry=dry,
        dead_zone=dead,
        payload=payload,
        delay=delay,
        noise_seed=noise_seed,
    )


def perturbed_robot(nominal: Robot, d: Draw) -> Robot:
    """The plant robot of draw ``d``: the full model of ``nominal`` with each link's mass and inertia
    about its COM times its mass factor, its COM moved, its friction levels scaled, and the payload
    merged into the last link at the tool flange (``scenario.plant_robot``)."""
    from ..dynamics import reference
    from .scenario import plant_robot

    robot = reference.full_model(nominal)
    joints = []
    for i, j in enumerate(robot.joints):
        f = j.friction
        friction = dataclasses.replace(
            f,
            viscous=f.viscous * d.viscous[i],
            coulomb=(f.coulomb[0] * d.dry[i], f.coulomb[1] * d.dry[i]),
            static=None if f.static is None else f.static * d.dry[i],
            dead_zone=f.dead_zone * d.dead_zone[i],
        )
        joints.append(
            dataclasses.replace(
                j,
                mass=j.mass * d.mass[i],
                inertia=np.asarray(j.inertia) * d.mass[i],
                com=np.asarray(j.com) + d.com[i],
                friction=friction,
            )
        )
    return plant_robot(dataclasses.replace(robot, joints=tuple(joints)), d.payload)


def encoder_noise(perturbation: Perturbation, d: Draw, rows: int, n: int) -> np.ndarray | None:
    """The noise added to the measured q at each of ``rows`` samples, as ``loop.run_law`` draws it
    with ``Scenario(noise=encoder_noise, seed=noise_seed)``; None without noise."""
    if perturbation.encoder_noise <= 0:
        return None
    return np.random.default_rng(d.noise_seed).normal(0.0, perturbation.encoder_noise, (rows, n))
