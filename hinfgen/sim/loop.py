"""The sampled loop of the paper's section 5: the generated C ``<p>_step`` against the plant.

:func:`run_law`: every ``DT`` the generated C ``<p>_step`` (loaded through cffi, ``check.binding``)
reads the measured ``q, q̇`` and the reference of the C trajectory generator and returns a torque,
which a zero-order hold applies to the plant until the next sample. Nothing of the controller is
re-implemented in Python; torque saturation and conditional integration are the controller's own.
:func:`make_design` and :func:`build_controller` make the law's design and its C;
:func:`dt_limit` is the zero-order-hold bound of docs/theory.md §9 (``design.sampling``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from ..codegen import render as codegen
from ..codegen.spec import ControllerSpec
from ..design.baseline import ComputedTorqueDesign, computed_torque_design
from ..design.synthesis import design_of_weights
from ..design.weights import ParticularWeights
from ..robot.model import Robot
from ..util.errors import HinfgenError
from .plant import Plant, default_substeps, make_plant
from .scenario import LAW_TITLES, LAWS, Scenario, joint_vector, plant_robot
from .verdict import Verdict, judge

#: |q| or |q̇| above this counts as a diverged simulation.
DIVERGED = 1e4


def make_design(
    law: str,
    n: int,
    *,
    w1: float = 0.5,
    w2: float = 1.0,
    w3: float = 3.0,
    wu: float = 0.4,
    gamma: float | None = None,
    ct_bandwidth: float | None = None,
):
    """The design of one law from particular-case weights (defaults: the paper's Table 2).

    ``'pid'``, ``'pd'`` (``w3`` unused): ``synthesis.design_of_weights``, without the
    sampled-data check (``synthesis.synthesise`` picks weights for a robot and a dt); ``'ct'``: :func:`baseline.computed_torque_design` with the
    bandwidth of the H∞ filter of the same weights unless ``ct_bandwidth``.
    """
    if law in ("pid", "pd"):
        return design_of_weights(n, ParticularWeights(w1, w2, w3 if law == "pid" else None, wu, gamma, law=law))
    if law == "ct":
        return computed_torque_design(n, bandwidth=ct_bandwidth, w1=w1, w3=w3)
    raise HinfgenError(f"law must be one of {', '.join(LAWS)}, got {law!r}")


def build_controller(robot: Robot, design, dt: float, precision: str = "double", compensation=None):
    """Generate the C of ``(robot, design, dt)`` into a temporary directory and load it (cffi);
    ``compensation``: a ``compensation.FrictionCompensation`` for the law (``from_robot``).

    Returns ``(controller, spec digest)``. The compiled module is cached by
    ``binding`` under the hash of the sources, so a second build only renders.
    """
    from ..check.binding import load_controller

    spec = ControllerSpec(robot=robot, design=design, dt=dt, precision=precision, friction_compensation=compensation)
    rendered = codegen.render(spec)
    with tempfile.TemporaryDirectory(prefix="hinfgen-sim-") as tmp:
        out = codegen.write(rendered, Path(tmp) / robot.name)
        controller = load_controller(out)
    return controller, rendered.digest


def dt_limit(robot: Robot, design, delay: bool = False) -> float:
    """Zero-order-hold stability limit of ``design`` on ``robot`` (s).

    H∞ laws: the sampled-data check (``sampling.check``, docs/theory.md §9: the
    worst spectral radius of the sampled loop over postures and velocities
    inside the limits), halved with a one-sample delay (for the first-order
    s-loop ``z² − z + kT = 0`` is stable for ``kT < 1`` instead of ``kT < 2``);
    computed torque: the exact bound of its sampled nominal error loop
    (``baseline.zoh_dt_limit``), with the delay in the loop if asked.
    """
    if isinstance(design, ComputedTorqueDesign):
        return design.dt_limit(delay=delay)
    limit = _sampled_limit(robot, design)
    return limit / 2 if delay else limit


@functools.lru_cache(maxsize=16)
def _sampled_limit(robot: Robot, design) -> float:  # robots and designs hash by identity
    from ..design import sampling

    return sampling.check(robot, design, 1e-3).dt_limit


def dt_warnings(robot: Robot, design, dt: float, delay: bool = False) -> list[str]:
    """Warnings when ``dt`` is above (or above half) the stability limit of :func:`dt_limit`."""
    limit = dt_limit(robot, design, delay)
    name = LAW_TITLES.get(design.law, design.law)
    what = "sampled-data stability limit" + (" with the one-sample delay" if delay else "")
    if dt >= limit:
        return [
            f"{name}: dt = {dt:g} s is above the {what} {limit:.3g} s (docs/theory.md §9): the sampled "
            f"closed loop is unstable; a shorter dt, a larger wu or the drives' armature fixes it"
        ]
    if dt > 0.5 * limit:
        return [f"{name}: dt = {dt:g} s is more than half the {what} {limit:.3g} s"]
    return []


@dataclasses.dataclass(eq=False)
class LawRun:
    """One law's closed-loop run: samples at ``t`` (true state, reference, applied torque)."""

    law: str
    design: object
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qr: np.ndarray
    qdr: np.ndarray
    tau: np.ndarray  # applied during [t_k, t_k + dt)
    tau_cmd: np.ndarray  # returned by <p>_step at t_k
    code: np.ndarray  # <p>_step return code (0 = no fault)
    step_time: np.ndarray  # host wall time of each <p>_step call (s)
    torque_limits: np.ndarray | None
    dt: float
    substeps: int
    wall_time: float
    digest: str
    dt_limit: float
    diverged_at: float | None = None
    refined_samples: int = 0
    held: np.ndarray | None = None  # (samples, n): friction holds the joint (the plant integrator's ``held``)
    verdict: Verdict | None = None  # ``verdict.judge`` of the run: did it fail, and why

    @property
    def failed(self) -> bool:
        return self.verdict is not None and self.verdict.failed

    @property
    def e(self) -> np.ndarray:
        return self.q - self.qr

    @property
    def ed(self) -> np.ndarray:
        return self.qd - self.qdr

    @property
    def saturated(self) -> np.ndarray:
        """(samples, n) booleans: the commanded torque is at its limit."""
        if self.torque_limits is None:
            return np.zeros(self.tau_cmd.shape, dtype=bool)
        return np.abs(self.tau_cmd) >= self.torque_limits * (1 - 1e-12)


def _measure(rng, scenario: Scenario, resolution, q, qd):
    qm, qdm = q, qd
    if scenario.noise > 0:
        qm = q + rng.normal(0.0, scenario.noise, q.shape)
    if scenario.velocity_noise > 0:
        qdm = qd + rng.normal(0.0, scenario.velocity_noise, qd.shape)
    if resolution is not None:
        qm = np.round(qm / resolution) * resolution
    return qm, qdm


def encoder_resolution(robot: Robot) -> np.ndarray:
    """Joint-side resolution of each joint's encoder at 4x subdivision: ``2π / (4 · lines · gear)``."""
    return np.array([2 * math.pi / (4 * j.drive.encoder_lines * j.drive.gear_ratio) for j in robot.joints])


def run_law(robot: Robot, design, scenario: Scenario, **options) -> LawRun:
    """:func:`simulate_law` (``options``: law, plant, controller, progress), with ``run.verdict``:
    ``verdict.judge`` of the samples against ``robot``'s limits (did the run fail, and why)."""
    run = simulate_law(robot, design, scenario, **options)
    run.verdict = judge(run.t, run.q, run.qd, run.qr, run.saturated, robot, stopped_at=run.diverged_at)
    return run


def simulate_law(
    robot: Robot,
    design,
    scenario: Scenario,
    *,
    law: str | None = None,
    plant: Plant | None = None,
    controller=None,
    progress: Callable[[int, int], None] | None = None,
) -> LawRun:
    """Simulate one law: generated C controller (ZOH at ``dt``) against the true plant.

    ``robot`` is the controller's (nominal) model; the plant is
    :func:`plant_robot` of it with the scenario's payload and mismatch.
    Each sample: reference from the C trajectory generator, measurement
    (noise, quantisation; the one ``measurement_delay`` samples earlier), ``<p>_step``, torque held (or delayed one sample)
    through the drives' dead zone, RK4 sub-steps with friction. Stops early, with ``diverged_at`` set, when
    the state leaves ``|q|, |q̇| < 1e4`` or becomes non-finite.
    """
    start = time.perf_counter()
    n = robot.ndof
    law = law or design.law
    digest = ""
    if controller is None:
        controller, digest = build_controller(robot, design, scenario.dt, scenario.precision, scenario.compensation)
    if plant is None:
        plant = make_plant(
            plant_robot(scenario.plant_base(robot), scenario.payload, scenario.payload_offset, scenario.mismatch),
            scenario.plant,
        )
    substeps = scenario.substeps or default_substeps(scenario.dt, plant, scenario.friction)
    integrator = plant.integrator(scenario.friction, scenario.dt, substeps)
    dtype = controller.dtype
    q0, qf = scenario.reference_postures(n)
    traj = scenario.reference or controller.trajectory(q0.astype(dtype), qf.astype(dtype), scenario.transition)
    rng = np.random.default_rng(scenario.seed)
    resolution = encoder_resolution(robot) if scenario.quantize else None
    controller.reset()

    steps = scenario.steps
    rows = steps + 1
    t = np.arange(rows) * scenario.dt
    rec = {name: np.full((rows, n), np.nan) for name in ("q", "qd", "qr", "qdr", "tau", "tau_cmd")}
    held = np.zeros((rows, n), dtype=bool)
    code = np.zeros(rows, dtype=int)
    step_time = np.zeros(rows)
    q = q0 + (
        np.zeros(n) if scenario.initial_error is None else joint_vector(scenario.initial_error, n, "initial_error")
    )
    qd = np.zeros(n)
    previous = None
    measured = []  # every sample's measurement: the controller reads the one measurement_delay samples earlier
    diverged_at = None
    h = scenario.dt / substeps
    every = max(1, rows // 200)
    last = rows
    for k in range(rows):
        tk = t[k]
        qr, qdr, qddr = (np.asarray(v, dtype=float) for v in traj(tk))
        measured.append(_measure(rng, scenario, resolution, q, qd))
        qm, qdm = measured[max(0, k - scenario.measurement_delay)]
        args = [np.ascontiguousarray(v, dtype=dtype) for v in (qm, qdm, qr, qdr, qddr)]
        t0 = time.perf_counter()
        c, tau = controller.step(*args)
        step_time[k] = time.perf_counter() - t0
        tau = np.asarray(tau, dtype=float)
        applied = previous if (scenario.delay and previous is not None) else tau
        previous = tau
        for name, value in (("q", q), ("qd", qd), ("qr", qr), ("qdr", qdr), ("tau", applied), ("tau_cmd", tau)):
            rec[name][k] = value
        code[k] = c
        held[k] = integrator.held(q, qd)
        if progress is not None and k % every == 0:
            progress(k, rows)
        if k == steps:
            break
        drive = np.tile(applied if scenario.friction is None else scenario.friction.actuator(applied), (substeps, 1))
        if scenario.external is not None:
            drive = drive + np.array(
                [np.asarray(scenario.external(tk + (j + 0.5) * h), dtype=float) for j in range(substeps)]
            )
        q, qd = integrator.advance(q, qd, drive)
        if not (
            np.all(np.isfinite(q))
            and np.all(np.isfinite(qd))
            and np.max(np.abs(q)) < DIVERGED
            and np.max(np.abs(qd)) < DIVERGED
        ):
            diverged_at = float(t[k + 1])
            last = k + 1
            break
    if progress is not None:
        progress(rows, rows)
    cut = slice(0, last)
    return LawRun(
        law=law,
        design=design,
        t=t[cut],
        q=rec["q"][cut],
        qd=rec["qd"][cut],
        qr=rec["qr"][cut],
        qdr=rec["qdr"][cut],
        tau=rec["tau"][cut],
        tau_cmd=rec["tau_cmd"][cut],
        code=code[cut],
        step_time=step_time[cut],
        torque_limits=robot.torque_limits,
        dt=scenario.dt,
        substeps=substeps,
        wall_time=time.perf_counter() - start,
        digest=digest,
        dt_limit=dt_limit(plant.robot, design, scenario.delay),
        diverged_at=diverged_at,
        refined_samples=integrator.refined_samples,
        held=held[cut],
    )
