"""The public API's functions: one per step of the pipeline, each what the command of the same name does
(``gains`` and ``export_robot`` for ``hinfgen gains`` and ``hinfgen export``: ``hinfgen.design`` and
``hinfgen.export`` are the names of stages).

Every function takes a robot as a :class:`~hinfgen.robot.model.Robot` or as what ``load_robot``
reads (a built-in name, a ``.yaml`` or ``.urdf`` path), raises
:class:`~hinfgen.util.errors.HinfgenError` with the command line's message on bad input, and
imports the stage it needs when it is called (``import hinfgen`` stays cheap).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Literal, Union

from ..util.errors import HinfgenError
from .results import Exported, Generated, ModelSummary

if TYPE_CHECKING:
    from ..check.binding import Controller
    from ..check.compare import Report
    from ..design.gains import Design
    from ..design.synthesis import Synthesis
    from ..robot.model import Robot
    from ..robot.motion import Motion

#: What a robot argument may be: a robot, or what :func:`load_robot` reads (a name or a path).
RobotSource = Union["Robot", str, Path]


def load_robot(
    source: RobotSource,
    *,
    base: str | None = None,
    tip: str | None = None,
    reduction: Literal["full", "diagonal"] | None = None,
) -> Robot:
    """A robot from a built-in name (``rm10``, ``puma560``, …), a robot file (``.yaml``) or a URDF.

    ``base``/``tip``: the URDF links the chain runs between; ``reduction='diagonal'`` keeps only
    the diagonals of M and C (the paper's section 5). A :class:`Robot` is returned as it is (with
    ``reduction`` applied). The robot's ``warnings`` say what the file leaves unusual.
    """
    from ..robot.model import Robot
    from ..robot.robotfile import load_robot as _load

    robot = source if isinstance(source, Robot) else _load(source, base=base, tip=tip)
    return robot.with_reduction(reduction) if reduction else robot


def _robot(robot: RobotSource) -> Robot:
    from ..robot.model import Robot

    return robot if isinstance(robot, Robot) else load_robot(robot)


def model(robot: RobotSource, *, backend: str = "casadi") -> ModelSummary:
    """Derive M, G, Ṁ (eq. 9), N (eq. 10) and C = Ṁ/2 + N and summarise them (``hinfgen model``);
    ``backend``: ``'casadi'`` (fast, what code generation reads) or ``'sympy'`` (readable, LaTeX)."""
    from ..dynamics.symbolic import derive

    robot = _robot(robot)
    dyn = derive(robot, backend)
    return ModelSummary(
        name=robot.name,
        dof=robot.ndof,
        joints=tuple(j.kind for j in robot.joints),
        masses_kg=tuple(float(m) for m in robot.masses),
        model_reduction=robot.model_reduction,
        backend=backend,
        derivation_seconds=dyn.seconds,
        op_counts=dyn.op_counts(),
        digest=robot.digest(),
        armature=tuple(float(a) for a in robot.armatures),
        drives=tuple(dataclasses.asdict(j.drive) for j in robot.joints),
        friction=tuple(dataclasses.asdict(j.friction) for j in robot.joints),
        dynamics=dyn,
    )


def synthesise(
    robot: RobotSource,
    *,
    dt: float = 1e-3,
    weights: str | Path | None = None,
    w1: float | None = None,
    w2: float | None = None,
    w3: float | None = None,
    wu: float | None = None,
    gamma: float | None = None,
    law: Literal["pid", "pd"] | None = None,
    inflate: bool = False,
    search: Literal["min-gamma", "min-gamma-rho"] | None = None,
    tol: float = 1e-4,
    gamma_hi: float | None = None,
    allow_unstable: bool = False,
    progress: Callable[[str], None] | None = None,
) -> Synthesis:
    """The design for ``robot`` at sample time ``dt`` with why it was chosen and its sampled-data check
    (``hinfgen gains`` prints it; docs/theory.md §9): a frozen
    :class:`~hinfgen.design.synthesis.Synthesis` (``design``, ``sampled``, ``choice``, ``notes``,
    ``warnings``). The options are those of :func:`gains`; a design unstable at ``dt`` is refused
    unless ``allow_unstable``."""
    from ..design.synthesis import synthesise as _synthesise
    from ..design.weights import weights_from_options

    robot = _robot(robot)
    chosen = weights_from_options(robot.ndof, weights, w1, w2, w3, wu, law=law)
    return _synthesise(
        robot,
        dt,
        chosen,
        law=law,
        gamma=gamma,
        search=search,
        tol=tol,
        gamma_hi=gamma_hi,
        inflate=inflate,
        allow_unstable=allow_unstable,
        progress=progress,
    )


def gains(
    robot: RobotSource,
    *,
    weights: str | Path | None = None,
    w1: float | None = None,
    w2: float | None = None,
    w3: float | None = None,
    wu: float | None = None,
    gamma: float | None = None,
    law: Literal["pid", "pd"] | None = None,
    inflate: bool = False,
    search: Literal["min-gamma", "min-gamma-rho"] | None = None,
    tol: float = 1e-4,
    gamma_hi: float | None = None,
    dt: float | None = 1e-3,
    allow_unstable: bool = False,
    progress: Callable[[str], None] | None = None,
) -> Design:
    """Synthesise and certify the gains (``hinfgen gains``); a design that fails a check is refused.

    With no weights: the default for the robot at ``dt`` (the paper's Table 2 where its sampled loop
    is stable with margin, docs/theory.md §9). ``w1, w2, w3, wu``: the particular case (§1; the rest
    from Table 2; ``law='pd'``, §7, has no ``w3``). ``weights``: a weights file, particular or general
    (full Q, R, C̄: §2; it needs ``gamma``, in the file or here, unless ``search``). ``inflate``: at a
    fixed γ, raise Q1 by the inflation rule (§2(c)). ``search='min-gamma'``: the smallest certified γ;
    ``'min-gamma-rho'``: the γ minimising γ·ρ (§2(d)), to ``tol`` on γ, below ``gamma_hi``. ``dt``:
    the sample time the design is checked at (zero-order hold, §9): explicit weights unstable there
    are refused unless ``allow_unstable``; ``dt=None`` skips the check (Table 2 by default). Returns
    the frozen :class:`~hinfgen.design.gains.Design` (gains, storage, ``certificate``);
    :func:`synthesise` returns it with its sampled-data check and why it was chosen.
    """
    if dt is not None:
        return synthesise(
            robot,
            dt=dt,
            weights=weights,
            w1=w1,
            w2=w2,
            w3=w3,
            wu=wu,
            gamma=gamma,
            law=law,
            inflate=inflate,
            search=search,
            tol=tol,
            gamma_hi=gamma_hi,
            allow_unstable=allow_unstable,
            progress=progress,
        ).design
    from ..design.synthesis import SEARCHES, design_of_weights
    from ..design.weights import GeneralWeights, table2, weights_from_options

    robot = _robot(robot)
    if search not in SEARCHES:
        raise HinfgenError(f"search must be 'min-gamma' or 'min-gamma-rho', got {search!r}")
    chosen = weights_from_options(robot.ndof, weights, w1, w2, w3, wu, law=law) or table2(law or "pid")
    if inflate and not isinstance(chosen, GeneralWeights):
        raise HinfgenError(
            "--inflate applies to a general weights file (Q, R, Cbar); the particular case "
            "satisfies the (1,1) block exactly for every gamma > wu"
        )
    return design_of_weights(robot.ndof, chosen, gamma, search, tol, gamma_hi, inflate, progress)


def generate(
    robot: RobotSource,
    design: Design | Synthesis | None = None,
    out: str | Path | None = None,
    *,
    dt: float = 1e-3,
    precision: Literal["double", "float"] = "double",
    target: Literal["host", "ds1103", "cortex-m7", "cortex-m4f"] = "host",
    friction_compensation: float = 0.0,
    friction_velocity: float | None = None,
    reference: str | Path | None = None,
    motion: str | Path | Motion | None = None,
    misra: bool = True,
    on_compile: Callable[[str], None] | None = None,
    **design_options: Any,
) -> Generated:
    """Render the C controller and write it to ``out`` (default ``generated/<name>``; ``hinfgen generate``).

    ``design``: a :func:`synthesise` result (its choice and sampled-data check go into the header), a
    :func:`gains` result (written as it is), or ``None``: :func:`synthesise` at ``dt`` with
    ``design_options`` (its keyword arguments: ``w1``, ``weights``, ``gamma``, ``allow_unstable``, …),
    as the command does. ``dt``: the sample time (s). ``target='ds1103'`` adds the DS1103 main and
    measures the PowerPC 750 object size (``on_compile`` is told when that compiler runs);
    ``'cortex-m7'``/``'cortex-m4f'`` a bare-metal example. ``friction_compensation``: the fraction F of the
    robot file's friction fed forward (docs/theory.md §6). ``reference``: an excitation file the
    real-time program follows; ``motion``: a waypoints file (or an excitation file, or a
    :class:`~hinfgen.robot.motion.Motion`) it runs instead of the default motion. ``misra``: check every
    file with cppcheck's MISRA C:2012 addon and write ``MISRA.md``. The inputs and ``out`` are checked
    before the design is made; the directory is replaced as a whole, never half-written.
    """
    from ..codegen import render as codegen
    from ..codegen.spec import ControllerSpec
    from ..design.synthesis import Synthesis
    from ..ident.excitation import read_excitation
    from ..robot.motion import default_motion, paper_motion
    from .inputs import compensation, motion_of

    robot = _robot(robot)
    if not (dt > 0 and dt < 1.0):
        raise HinfgenError(f"--dt must be a sample time in seconds in (0, 1), got {dt}")
    if design is not None and design_options:
        raise HinfgenError(f"give a design or the options to make one ({', '.join(sorted(design_options))}), not both")
    if reference is not None and motion is not None:
        raise HinfgenError("give either --motion or --reference, not both")
    fourier = None if reference is None else read_excitation(Path(reference), robot.ndof, robot.name)
    plan, excitation = motion_of(robot, motion)
    fourier = fourier or excitation
    if fourier is not None:
        motion_text = "the excitation (ramped in from the starting posture)"
    else:
        plan = default_motion(robot) if plan is None else plan
        motion_text = plan.description
        if plan.same_as(paper_motion(robot.ndof)):
            plan = None  # the paper's experiment: its files are unchanged
    destination = Path(out) if out is not None else Path("generated") / robot.name
    codegen.check_destination(destination)  # before the design, the rendering and the PowerPC compile
    warnings: list[str] = []
    feed_forward = compensation(robot, friction_compensation, friction_velocity, warnings.append)
    if design is None:
        synthesis: Synthesis | None = synthesise(robot, dt=dt, **design_options)  # seconds: after the checks
    else:
        synthesis = design if isinstance(design, Synthesis) else None
    spec = ControllerSpec(
        robot=robot,
        design=synthesis.design if synthesis is not None else design,
        dt=dt,
        precision=precision,
        target=target,
        friction_compensation=feed_forward,
        reference=fourier,
        motion=plan,
        synthesis=synthesis,
    )
    rendered = codegen.render(spec, on_compile=on_compile)
    analysis = None
    if misra:
        from ..targets import misra as misra_check

        analysis = misra_check.analyse(rendered.files)
        rendered = codegen.with_file(rendered, "MISRA.md", misra_check.markdown(spec.prefix, spec.target, analysis))
    directory = codegen.write(rendered, destination)
    return Generated(
        directory=Path(directory),
        prefix=spec.prefix,
        files=tuple(sorted(n for n in rendered.files if not n.startswith("."))),
        digest=rendered.digest,
        operations=dict(sorted(rendered.ops.items())),
        ppc750=rendered.ppc750,
        warnings=tuple(warnings + codegen.warnings(spec)),
        notes=() if synthesis is None else tuple(synthesis.notes),
        synthesis=synthesis,
        motion=motion_text,
        misra=analysis,
    )


def verify(
    robot: RobotSource,
    design: Design | None = None,
    *,
    states: int = 1000,
    steps: int = 1000,
    precision: Literal["double", "float"] = "double",
    target: Literal["host", "ppc750", "cortex-m7", "cortex-m4f"] = "host",
    seed: int = 0,
    dt: float = 1e-3,
    out: str | Path | None = None,
    jobs: int = 1,
    sizes: bool = False,
    friction_compensation: float = 0.0,
    friction_velocity: float | None = None,
    tolerance: float | None = None,
    progress: Callable[[str], None] | None = None,
    warn: Callable[[str], None] | None = None,
) -> Report:
    """Generate, compile and compare the C with the independent NumPy reference (``hinfgen verify``).

    ``states`` random states for M, C, G and the law, ``steps`` consecutive step calls, from
    ``seed``. Returns the :class:`~hinfgen.check.compare.Report` (``passed``, ``table()``,
    ``worst(quantity)``); a mismatch is reported there, not raised. ``warn`` is told when a friction
    compensation has no friction to compensate.
    """
    from ..check.verify import verify_controller
    from .inputs import compensation

    for option, count in (("--states", states), ("--steps", steps), ("--jobs", jobs)):
        if count < 1:
            raise HinfgenError(f"{option} must be a count >= 1 (nothing would be compared), got {count}")
    if not (0 < dt < 1.0):
        raise HinfgenError(f"--dt must be a sample time in seconds in (0, 1), got {dt}")
    robot = _robot(robot)
    design = gains(robot, dt=None) if design is None else design  # the C against the maths, stable or not
    return verify_controller(
        robot,
        design,
        states=states,
        steps=steps,
        precision=precision,
        target=target,
        seed=seed,
        dt=dt,
        out=out,
        jobs=jobs,
        sizes=sizes,
        progress=progress if progress is not None else silent,
        compensation=compensation(robot, friction_compensation, friction_velocity, warn),
        tolerance=tolerance,
    )


def silent(message: str) -> None:
    """A progress (or note) callback that says nothing."""


def export_robot(
    robot: RobotSource, *, mjcf: str | Path | None = None, urdf: str | Path | None = None
) -> tuple[Exported, ...]:
    """Write the robot model as MJCF (MuJoCo) and/or URDF (ROS, Pinocchio, Drake; ``hinfgen export``).

    Both documents are made before either is written (an MJCF is compiled by MuJoCo first), so a
    refusal leaves nothing behind. Each :class:`Exported` has the ``notes`` on what its format
    could not hold (e.g. asymmetric Coulomb friction), in the order MJCF, URDF.
    """
    from ..util.outdir import check_writable, write_file

    if mjcf is None and urdf is None:
        raise HinfgenError("give --mjcf FILE and/or --urdf FILE")
    for path in (mjcf, urdf):
        if path is not None:
            check_writable(path)  # before the model is built
    robot = _robot(robot)
    documents = []
    if mjcf is not None:
        from ..export.mjcf import write_mjcf

        model = write_mjcf(robot)
        documents.append((Path(mjcf), "mjcf", model.text, model.notes))
    if urdf is not None:
        from ..export.urdf import write_urdf

        documents.append((Path(urdf), "urdf", *write_urdf(robot)))
    for path, _, _, _ in documents:
        if path.is_dir():
            raise HinfgenError(f"{path} is a directory; give a file name")
    for path, _, text, _ in documents:
        write_file(path, text)
    return tuple(Exported(path=path, format=kind, notes=tuple(notes)) for path, kind, _, notes in documents)


def load_controller(path: str | Path, **kwargs: Any) -> Controller:
    """Build (cached) and load a generated controller directory with cffi: a
    :class:`~hinfgen.check.binding.Controller` (``step``, ``control_law``, ``mass_matrix``,
    ``trajectory``, …, NumPy arrays in and out). ``path`` may be relative to the working directory."""
    from ..check.binding import load_controller as _load

    return _load(Path(path).resolve(), **kwargs)  # absolute: cffi compiles in a directory of its own
