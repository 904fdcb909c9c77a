"""The paper's experiment (section 5): every law on one scenario, with the predictions beside the figures."""

from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np

from .. import __version__
from ..dynamics import reference
from ..robot.model import Robot
from .loop import dt_warnings, run_law
from .metrics import gravity_disturbance, law_metrics, predicted_steady_state
from .plant import make_plant
from .scenario import LAW_TITLES, Scenario, plant_robot


@dataclasses.dataclass(eq=False)
class Simulation:
    """All laws of one experiment, and what is needed to report it."""

    robot: Robot
    plant: Robot
    scenario: Scenario
    runs: dict  # law -> LawRun
    warnings: list
    wall_time: float
    version: str = __version__

    @property
    def failed(self) -> bool:
        """True when some law's run failed (``verdict.judge``)."""
        return any(run.failed for run in self.runs.values())

    def metrics(self) -> dict:
        return {law: law_metrics(run) for law, run in self.runs.items()}

    def predictions(self) -> dict | None:
        """Predicted steady-state errors at the final posture when the plant differs in gravity."""
        scenario = self.scenario
        if not (scenario.payload > 0 or scenario.mismatch):
            return None
        qf = scenario.reference_path(self.robot.ndof)[-1]
        d_tau = gravity_disturbance(self.robot, self.plant, qf)
        out = {"d_tau": d_tau.tolist(), "posture": qf.tolist(), "e_ss": {}}
        for law, run in self.runs.items():
            e = predicted_steady_state(run.design, d_tau)
            out["e_ss"][law] = None if e is None else e.tolist()
        return out


def holding_warnings(robot: Robot, truth: Robot, scenario: Scenario, samples: int = 41) -> list[str]:
    """Joints whose torque limit is below the true gravity torque somewhere on the reference path.

    Such an arm cannot even hold the reference still: the controller saturates
    whatever the law (the robot file's limits or masses are then inconsistent).
    """
    limits = robot.torque_limits
    if limits is None:
        return []
    path = scenario.reference_path(robot.ndof, samples)
    need = np.max(np.abs([reference.gravity(truth, q) for q in path]), axis=0)
    return [
        f"joint {i + 1}: the gravity torque on the reference path reaches {need[i]:.4g} N m but its torque "
        f"limit is {limits[i]:.4g} N m: the arm cannot hold itself there and every law saturates "
        f"(the robot file's limits may be assumed; --no-torque-limits simulates unlimited actuators)"
        for i in np.flatnonzero(need > limits)
    ]


def simulate(
    robot: Robot,
    designs: dict,
    scenario: Scenario,
    *,
    progress: Callable[[str, int, int], None] | None = None,
    warn: Callable[[str], None] | None = None,
) -> Simulation:
    """Run every law of ``designs`` (law -> design) on the same plant and scenario.

    ``progress(law, k, total)`` is called during each run; ``warn(message)``
    as soon as a warning is known (they are also kept in the result).
    """
    start = time.perf_counter()
    truth = plant_robot(scenario.plant_base(robot), scenario.payload, scenario.payload_offset, scenario.mismatch)
    plant = make_plant(truth, scenario.plant)
    warnings = []

    def note(messages):
        for message in messages:
            warnings.append(message)
            if warn is not None:
                warn(message)

    note(holding_warnings(robot, truth, scenario))
    for design in designs.values():
        note(dt_warnings(truth, design, scenario.dt, scenario.delay))
    runs = {}
    for law, design in designs.items():
        callback = None if progress is None else (lambda k, total, law=law: progress(law, k, total))
        run = runs[law] = run_law(robot, design, scenario, law=law, plant=plant, progress=callback)
        failure = None if run.verdict is None else run.verdict.failure  # not None: the run failed
        if failure is not None:
            note([f"{LAW_TITLES.get(law, law)}: the run FAILED: {failure.message}"])
    return Simulation(
        robot=robot, plant=truth, scenario=scenario, runs=runs, warnings=warnings, wall_time=time.perf_counter() - start
    )
