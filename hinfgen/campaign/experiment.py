"""One campaign run: the nominal controller against run k's perturbed robot (docs/theory.md §10).

:func:`prepare` builds what every run shares (the generated C of the nominal design, the compiled
loop of ``sim.fastloop``, the reference samples); :func:`run_one` draws run k's robot and
measurements (``sim.perturb``), runs it in one C call and reduces it to one row of figures;
:func:`verdict` is the one place that decides diverged and passed.

The experiment is the paper's, as ``hinfgen simulate --paper`` runs it: the H∞ PID of Table 2
designed on the robot as given (``--reduction``; the command defaults to the paper's diagonal
model), dt = 1 ms, 10 s, the paper's reference (``motion: paper``), the plant the full model with the
robot file's friction and dead zones. Only the plant and the measurements are perturbed.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from ..check.binding import load_controller
from ..codegen import render as codegen
from ..codegen.spec import ControllerSpec, Precision
from ..dynamics import reference
from ..robot.model import Robot
from ..robot.motion import Motion, check_motion, read_motion
from ..sim.fastloop import FastLoop, FastRun
from ..sim.friction import Friction, from_robot
from ..sim.loop import make_design
from ..sim.perturb import Draw, Perturbation, draw, encoder_noise, perturbed_robot
from ..sim.plant import MAX_SUBSTEP
from ..sim.scenario import PAPER_TRANSITION, Scenario
from ..sim.verdict import Verdict, judge

#: Simulated time of the paper run (s), as ``hinfgen simulate --paper``.
PAPER_TIME = 10.0


#: A tracking error above this (rad, or m) counts as diverged: the arm has fallen or run away, whatever
#: the pass criteria (besides the loop's own stop at |q|, |q̇| >= 1e4 or a non-finite state).
def verdict(judged: Verdict, max_error: float, final_error: float, perturbation: Perturbation) -> tuple[bool, bool]:
    """``(diverged, passed)`` of one run whose samples ``sim.verdict.judge`` judged (the criterion of
    ``hinfgen simulate``: a non-finite state or a stopped loop, |e| beyond half a joint's range,
    |q̇| beyond twice its limit, leaving a range, saturated most of the run). Diverged: ``judged``
    has a divergence time. Passed: ``judged`` found no failure, ``max_error <= pass.max_error`` and
    ``final_error <= pass.final_error`` (each only when the file gives it).
    """
    diverged = judged.diverged_at is not None
    passed = not judged.failed
    if perturbation.max_error is not None:
        passed = passed and max_error <= perturbation.max_error
    if perturbation.final_error is not None:
        passed = passed and final_error <= perturbation.final_error
    return diverged, bool(passed)


@dataclasses.dataclass(eq=False)
class Experiment:
    """Everything the runs of one campaign share; picklable (the loop compiles where it runs)."""

    robot: Robot  # the controller's model (nominal)
    nominal_plant: Robot  # its full model: what each run perturbs
    perturbation: Perturbation
    loop: FastLoop
    reference: np.ndarray  # (steps + 1, 3n) q_r, q̇_r, q̈_r at every sample
    dt: float
    duration: float
    q0: np.ndarray
    qf: np.ndarray
    transition: float
    motion: Motion  # the reference's waypoints (the paper's: q0 to qf in ``transition``)
    friction: bool  # the robot file gives friction: the plant feels it (scaled per run)
    torque_limits: np.ndarray | None
    precision: Precision
    digest: str

    @property
    def steps(self) -> int:
        return self.reference.shape[0] - 1

    def scenario(self, d: Draw, plant: Robot) -> Scenario:
        """The ``loop.run_law`` scenario of run ``d`` (what ``hinfgen simulate`` replays)."""
        return Scenario(
            duration=self.duration,
            dt=self.dt,
            q0=tuple(self.q0),
            qf=tuple(self.qf),
            transition=self.transition,
            reference=None if self.perturbation.motion == "paper" else self.motion.at,
            friction=self.plant_friction(plant),
            noise=self.perturbation.encoder_noise,
            seed=d.noise_seed,
            measurement_delay=d.delay,
            precision=self.precision,
            paper=True,
        )

    def plant_friction(self, plant: Robot) -> Friction | None:
        return from_robot(plant) if self.friction else None


def substeps(plant: Robot, friction: Friction | None, dt: float) -> int:
    """``plant.default_substeps`` of ``plant``: sub-steps of at most 0.25 ms, more for stiff viscous friction."""
    k = max(1, math.ceil(dt / MAX_SUBSTEP - 1e-9))
    if friction is not None and np.any(friction.viscous > 0):
        M = reference.mass_matrix(plant, np.zeros(plant.ndof), full=True)
        k = max(k, math.ceil(dt * float(np.max(friction.viscous / np.diag(M))) / 0.5))
    return k


def prepare(
    robot: Robot,
    perturbation: Perturbation,
    *,
    dt: float = 1e-3,
    duration: float = PAPER_TIME,
    precision: Precision = "double",
) -> Experiment:
    """Generate and compile the nominal controller and the loop; sample the reference once."""
    n = robot.ndof
    design = make_design("pid", n)
    rendered = codegen.render(ControllerSpec(robot=robot, design=design, dt=dt, precision=precision))
    if perturbation.motion == "paper":
        with tempfile.TemporaryDirectory(prefix="hinfgen-campaign-") as tmp:
            controller = load_controller(codegen.write(rendered, Path(tmp) / robot.name))
        q0, qf = Scenario(duration=duration, dt=dt).reference_postures(n)
        transition = PAPER_TRANSITION
        sample: Callable[[float], tuple] = controller.trajectory(
            q0.astype(controller.dtype), qf.astype(controller.dtype), transition
        )
        motion = Motion((0.0, transition), (tuple(map(float, q0)), tuple(map(float, qf))), duration)
    else:  # a motion file: its waypoints, checked against the limits as `hinfgen simulate --motion` does
        motion = read_motion(Path(perturbation.motion), n)
        check_motion(robot, motion, f"the motion of {perturbation.source}")
        duration = motion.run_time(duration)
        q0, qf, transition = motion.start, np.array(motion.points[-1]), float(motion.times[-1])
        sample = motion.at
    steps = Scenario(duration=duration, dt=dt).steps
    samples = np.array([np.concatenate([np.asarray(v, dtype=float) for v in sample(k * dt)]) for k in range(steps + 1)])
    plant = reference.full_model(robot)
    return Experiment(
        robot=robot,
        nominal_plant=plant,
        perturbation=perturbation,
        loop=FastLoop(rendered.files, rendered.prefix, plant),
        reference=samples,
        dt=dt,
        duration=duration,
        q0=q0,
        qf=qf,
        transition=transition,
        motion=motion,
        friction=not all(j.friction.is_zero for j in robot.joints),
        torque_limits=robot.torque_limits,
        precision=precision,
        digest=rendered.digest,
    )


def simulate_draw(experiment: Experiment, d: Draw) -> tuple[Robot, FastRun]:
    """Run draw ``d`` in the compiled loop: ``(plant robot, samples)``."""
    plant = perturbed_robot(experiment.nominal_plant, d)
    friction = experiment.plant_friction(plant)
    rows, n = experiment.steps + 1, plant.ndof
    run = experiment.loop.run(
        plant,
        friction,
        experiment.reference,
        dt=experiment.dt,
        substeps=substeps(plant, friction, experiment.dt),
        q0=experiment.q0,
        noise=encoder_noise(experiment.perturbation, d, rows, n),
        delay=d.delay,
    )
    return plant, run


def figures(experiment: Experiment, run: FastRun) -> dict:
    """The row of one run: max |e|, final |e| (rad, largest joint), max |τ|/limit, saturation time (s),
    the time the loop stopped (or None)."""
    rows = run.q.shape[0]
    e = run.q - experiment.reference[:rows, : experiment.robot.ndof]
    limits = experiment.torque_limits
    out: dict[str, float | None] = {"max_error": float(np.max(np.abs(e))), "final_error": float(np.max(np.abs(e[-1])))}
    if limits is None:
        out["max_torque_ratio"], out["saturation_time"] = math.nan, 0.0
    else:
        out["max_torque_ratio"] = float(np.max(np.abs(run.tau) / limits))
        saturated = np.any(np.abs(run.tau) >= limits * (1 - 1e-12), axis=1)
        out["saturation_time"] = float(np.count_nonzero(saturated) * experiment.dt)
    out["stopped_at"] = float(rows * experiment.dt) if run.diverged else None
    out["worst_joint"] = int(np.argmax(np.max(np.abs(e), axis=0))) + 1
    return out


def run_one(experiment: Experiment, k: int) -> dict:
    """Run ``k`` of the campaign: its index, every drawn parameter, the figures and the verdict."""
    d = draw(experiment.perturbation, experiment.robot.ndof, k)
    plant, run = simulate_draw(experiment, d)
    row = {"index": k, **d.columns(), **figures(experiment, run)}
    row["diverged"], row["passed"] = verdict(
        judged(experiment, plant, run), row["max_error"], row["final_error"], experiment.perturbation
    )
    return row


def judged(experiment: Experiment, plant: Robot, run: FastRun) -> Verdict:
    """``sim.verdict.judge`` on the samples of one run (the plant's limits are the robot's)."""
    rows = run.q.shape[0]
    limits = experiment.torque_limits
    saturated = np.zeros(run.tau.shape, dtype=bool) if limits is None else np.abs(run.tau) >= limits * (1 - 1e-12)
    return judge(
        np.arange(rows) * experiment.dt,
        run.q,
        run.qd,
        experiment.reference[:rows, : plant.ndof],
        saturated,
        plant,
        stopped_at=rows * experiment.dt if run.diverged else None,
    )


def run_batch(experiment: Experiment, indices) -> list[dict]:
    """Rows of the runs ``indices`` (one Dask task)."""
    return [run_one(experiment, int(k)) for k in indices]
