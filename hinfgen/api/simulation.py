"""The public API's closed-loop run: what ``hinfgen simulate`` does, as one function.

The H∞ laws are designed by ``design.synthesis.synthesise`` at the run's ``dt`` (the sampled-data check
of docs/theory.md §9), computed torque from the weights; the reference is the paper's quintic, a motion
file or an excitation (every target checked against the robot's limits); the verdict of each run is
``sim.verdict.judge``'s.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Literal, Sequence

from ..util.errors import HinfgenError
from . import inputs
from .results import SimulationResult

if TYPE_CHECKING:
    from ..design.synthesis import Synthesis
    from ..robot.model import Robot
    from ..sim.experiment import Simulation
    from ..sim.l2gain import PiecewiseDisturbance
    from ..sim.scenario import Scenario
    from .functions import RobotSource

#: Simulated time of ``paper=True`` (s): the 4.3-s reference, then long enough to see the dead zones.
PAPER_TIME = 10.0
#: Simulated time otherwise (s).
DEFAULT_TIME = 6.0


def _without_torque_limits(robot: Robot) -> Robot:
    joints = tuple(dataclasses.replace(j, limits=dataclasses.replace(j.limits, torque=None)) for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


def law_design(
    robot: Robot,
    law: str,
    dt: float,
    weights: dict[str, float],
    gamma: float | None,
    allow_unstable: bool,
    ct_bandwidth: float | None,
) -> tuple[Any, Synthesis | None]:
    """One law's design and, for the H∞ laws, its synthesis (``synthesise`` at ``dt``, checked sampled);
    computed torque from ``weights`` over Table 2 (its bandwidth that of the H∞ filter)."""
    from ..design.gains import TABLE2
    from ..design.synthesis import synthesise
    from ..design.weights import ParticularWeights, table2
    from ..sim.loop import make_design

    if law == "ct":
        ct = {**TABLE2, **weights}
        return make_design("ct", robot.ndof, w1=ct["w1"], w3=ct["w3"], ct_bandwidth=ct_bandwidth), None
    chosen: ParticularWeights | None = None
    if weights or gamma is not None:
        base = table2(law)
        chosen = ParticularWeights(
            weights.get("w1", base.w1),
            weights.get("w2", base.w2),
            weights.get("w3", base.w3) if law == "pid" else None,
            weights.get("wu", base.wu),
            law=law,
            source="command line" if weights else base.source,
        )
    synthesis = synthesise(robot, dt, chosen, law=law, gamma=gamma, allow_unstable=allow_unstable)
    return synthesis.design, synthesis


def with_motion(
    robot: Robot,
    scenario: Scenario,
    *,
    motion: str | Path | Any | None,
    reference: str | Path | None,
    qf: Sequence[float] | None,
    transition: float,
    duration_given: bool,
) -> Scenario:
    """The scenario's reference: ``reference``/``motion``, ``qf``/``transition``, or the robot's default
    motion (``robot.motion.default_motion``); every target checked against the limits (exit 2)."""
    from ..ident.excitation import read_excitation
    from ..robot.motion import Motion, check_motion, default_motion, paper_motion
    from ..sim.scenario import PAPER_TRANSITION, joint_vector

    if reference is not None and motion is not None:
        raise HinfgenError("give either --motion or --reference, not both")
    if motion is not None and (qf is not None or transition != PAPER_TRANSITION):
        raise HinfgenError("--qf and --transition make a move of their own: give them or --motion, not both")
    plan, fourier = inputs.motion_of(robot, motion)
    if reference is not None:
        fourier = read_excitation(Path(reference), robot.ndof)
    if fourier is not None:
        source = reference if reference is not None else motion
        return dataclasses.replace(
            scenario, reference=fourier.at, q0=tuple(fourier.at(0.0)[0]), motion_text=f"the excitation of {source}"
        )
    if qf is not None or transition != PAPER_TRANSITION:
        move = paper_motion(robot.ndof)
        final = joint_vector(qf, robot.ndof, "--qf") if qf is not None else move.points[1]
        check_motion(
            robot,
            Motion((0.0, transition), (move.points[0], tuple(float(v) for v in final))),
            "the move of --qf/--transition",
        )
        return scenario
    plan = default_motion(robot) if plan is None else plan
    if plan.same_as(paper_motion(robot.ndof)):  # the C quintic of the paper's experiment
        return dataclasses.replace(scenario, motion_text=f"{plan.description}, then held")
    duration = scenario.duration if duration_given else plan.run_time(scenario.duration)
    return dataclasses.replace(
        scenario, reference=plan.at, q0=tuple(plan.start), duration=duration, motion_text=plan.description
    )


def disturbance_ratios(sim: Simulation, disturbance: PiecewiseDisturbance) -> dict[str, dict[str, float]]:
    """``‖z‖₂/‖d_τ‖₂`` of each H∞ law's run (``l2gain.sampled_ratio``) beside the bound γ·ρ (docs/theory.md §10)."""
    from ..design.gains import Design
    from ..sim.dissipation import _z_matrix
    from ..sim.l2gain import sampled_ratio

    ratios = {}
    for law, run in sim.runs.items():
        design = run.design
        if not isinstance(design, Design):
            continue  # computed torque has no H-inf bound
        d2 = disturbance.l2_squared(float(run.t[-1]))
        ratios[law] = {
            "ratio": sampled_ratio(run.dt, run.e, run.ed, _z_matrix(design), d2),
            "bound": float(design.gamma * design.rho),
        }
    return ratios


def simulate(
    robot: RobotSource,
    *,
    laws: Sequence[Literal["pid", "pd", "ct"]] = ("pid",),
    w1: float | None = None,
    w2: float | None = None,
    w3: float | None = None,
    wu: float | None = None,
    gamma: float | None = None,
    allow_unstable: bool = False,
    ct_bandwidth: float | None = None,
    paper: bool = False,
    reduction: Literal["full", "diagonal"] | None = None,
    dt: float = 1e-3,
    duration: float | None = None,
    transition: float | None = None,
    qf: Sequence[float] | None = None,
    motion: str | Path | Any | None = None,
    reference: str | Path | None = None,
    initial_error: Sequence[float] | None = None,
    substeps: int | None = None,
    plant: Literal["casadi", "reference", "mujoco"] = "casadi",
    precision: Literal["double", "float"] = "double",
    payload: float = 0.0,
    payload_offset: Sequence[float] = (0.0, 0.0, 0.0),
    mismatch: float = 0.0,
    friction: Literal["none", "viscous", "coulomb", "robot"] | None = None,
    friction_scale: float = 1.0,
    friction_compensation: float = 0.0,
    friction_velocity: float | None = None,
    noise: float = 0.0,
    velocity_noise: float = 0.0,
    encoder: bool = False,
    delay: bool = False,
    measurement_delay: int = 0,
    plant_robot: RobotSource | None = None,
    seed: int = 0,
    disturbance: str | Path | None = None,
    torque_limits: bool = True,
    out: str | Path | None = None,
    plots: bool = True,
    log: str | Path | None = None,
    keep_failed_log: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
    warn: Callable[[str], None] | None = None,
    note: Callable[[str], None] | None = None,
) -> SimulationResult:
    """The generated C controller in closed loop with the robot's dynamics (``hinfgen simulate``).

    ``laws``: any of ``pid`` (this paper's), ``pd`` (Feng–Postlethwaite), ``ct`` (computed torque). The
    H∞ laws are designed at ``dt`` as ``gains`` does (``w1, w2, w3, wu, gamma`` over Table 2, or the
    robot's default weights; unstable sampled is refused unless ``allow_unstable``). ``paper=True``: the
    paper's section 5 as run (the diagonal model's controller unless ``reduction='full'``, the robot
    file's friction and dead zones, 10 s; the summary measures its claims). The reference: the paper's
    quintic to ``qf`` in ``transition`` s, a ``motion`` (waypoints file, excitation file or
    :class:`~hinfgen.robot.motion.Motion`), an excitation ``reference``, or the robot's default motion.
    The plant: ``plant``, its ``friction`` (``none``, ``viscous``, ``coulomb``, ``robot``) ×
    ``friction_scale``, ``payload`` (kg) at ``payload_offset``, ``mismatch``, ``noise``,
    ``velocity_noise``, ``encoder`` quantisation, ``delay`` (torque one sample late),
    ``measurement_delay`` (samples), ``plant_robot`` (the plant's own robot), a ``disturbance`` CSV
    (``‖z‖/‖d_τ‖`` per H∞ law in ``disturbance_ratios``). ``out``: also write the figures,
    ``summary.md``, ``summary.json`` and ``data.csv`` there (checked writable first); ``log``: the first
    law's run as a measurement file (not for a failed run unless ``keep_failed_log``). ``note`` and
    ``warn`` are told what the user should know as it is found (the weights chosen, the plant's notes,
    the run's warnings); ``progress(law, k, total)`` as the runs go.
    """
    from ..sim.experiment import simulate as run_experiment
    from ..sim.friction import friction_model
    from ..sim.scenario import LAW_TITLES, PAPER_TRANSITION, Scenario
    from ..util.outdir import check_writable
    from .functions import load_robot, silent

    say = note or silent
    robot = load_robot(robot, reduction=reduction or ("diagonal" if paper else None))
    if not torque_limits:
        robot = _without_torque_limits(robot)
    plant_model = None if plant_robot is None else load_robot(plant_robot)
    transition = PAPER_TRANSITION if transition is None else transition
    scenario = Scenario(
        duration=duration if duration is not None else (PAPER_TIME if paper else DEFAULT_TIME),
        dt=dt,
        paper=paper,
        compensation=inputs.compensation(robot, friction_compensation, friction_velocity, warn),
        substeps=substeps,
        plant=plant,
        qf=None if qf is None else tuple(qf),
        transition=transition,
        initial_error=None if initial_error is None else tuple(initial_error),
        payload=payload,
        payload_offset=tuple(payload_offset),
        mismatch=mismatch,
        friction=friction_model(plant_model or robot, friction or ("robot" if paper else "none"), friction_scale),
        noise=noise,
        velocity_noise=velocity_noise,
        quantize=encoder,
        delay=delay,
        measurement_delay=measurement_delay,
        seed=seed,
        precision=precision,
        plant_model=plant_model,
    )
    scenario = with_motion(
        robot, scenario, motion=motion, reference=reference, qf=qf, transition=transition,
        duration_given=duration is not None,
    )  # fmt: skip
    wrench = None
    if disturbance is not None:
        from ..sim.l2gain import read_disturbance

        wrench = read_disturbance(Path(disturbance), robot.ndof)
        scenario = dataclasses.replace(scenario, external=wrench)
    if out is not None:
        from ..sim.results import check_destination

        check_destination(out)  # fail before the designs and the run, not after them
    if log is not None:
        check_writable(log)
    weights = {k: v for k, v in (("w1", w1), ("w2", w2), ("w3", w3), ("wu", wu)) if v is not None}
    designs: dict[str, Any] = {}
    choices: dict[str, str] = {}
    for law in dict.fromkeys(laws):
        designs[law], synthesis = law_design(robot, law, dt, weights, gamma, allow_unstable, ct_bandwidth)
        if synthesis is not None:
            choices[law] = synthesis.choice
            say(f"{LAW_TITLES[law]}: weights {synthesis.choice}")
            for text in synthesis.notes:  # its warnings on dt come with the run's own (experiment.simulate)
                say(text)
    from ..sim.results import plant_friction_notes, write_results

    for text in plant_friction_notes(scenario):  # what the plant leaves out of the friction (also in the summary)
        say(text)
    sim = run_experiment(robot, designs, scenario, progress=progress, warn=warn)
    directory = None if out is None else Path(write_results(sim, out, plots=plots))
    ratios = None
    if wrench is not None:
        ratios = disturbance_ratios(sim, wrench)
        if directory is not None:
            from ..util.outdir import write_file

            write_file(directory / "disturbance_ratio.json", json.dumps(ratios, indent=2) + "\n")
    written = None
    first = sim.runs[next(iter(designs))]
    if log is not None and (keep_failed_log or not first.failed):
        from ..ident.measurements import held_torque_at_samples, write_measurement

        write_measurement(Path(log), first.t, first.q, held_torque_at_samples(first.tau), qd=first.qd)
        written = Path(log)
    return SimulationResult(
        metrics=sim.metrics(),
        simulation=sim,
        directory=directory,
        warnings=tuple(sim.warnings),
        choices=choices,
        failures={law: run.verdict.failure.message for law, run in sim.runs.items() if run.failed},
        motion=scenario.motion_text or _quintic_text(scenario, robot.ndof),
        duration=scenario.duration,
        disturbance_ratios=ratios,
        log=written,
    )


def _quintic_text(scenario: Scenario, n: int) -> str:
    q0, qf = scenario.reference_postures(n)
    return f"quintic from {q0.tolist()} to {qf.tolist()} in {scenario.transition:g} s"
