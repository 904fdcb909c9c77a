"""``hinfgen simulate``: the generated C controller in closed loop with the robot's true dynamics."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import api
from ..api.simulation import PAPER_TIME
from ..design.gains import TABLE2
from ..sim.friction import FRICTION_KINDS
from ..sim.scenario import LAW_TITLES, LAWS, PAPER_TRANSITION, PLANTS
from . import common

EPILOG = """\
examples:
  hinfgen simulate rm10                      # the paper's experiment (H-inf PID, Table 2, DT = 1 ms)
  hinfgen simulate rm10 --law pid --law pd --law ct
  hinfgen simulate rm10 --payload 10 --friction coulomb --mismatch 0.2 --noise 1e-4 --law pd --law pid --law ct
  hinfgen simulate planar2 --time 3 --delay --encoder --out results/planar2-delay
  hinfgen simulate rm10 --paper              # section 5 as run: diagonal-model controller, plant with the
                                             #   drives' friction and dead zones; the summary checks its claims
  hinfgen simulate rm10 --paper --friction-compensation 0.8   # the same with 80 % feed-forward compensation

  hinfgen simulate my_arm.yaml --motion move.yaml   # waypoints {time: s, q: [...]}, quintic between them

writes results/<robot>/ (or --out): position_errors.png, speed_errors.png, torques.png (the paper's
figures 2-4), summary.md, summary.json and data.csv. Exit status 0 when every run passed, 1 when one
failed (diverged, left a joint's range, non-finite, saturated most of the run: summary.md says why,
hinfgen/sim/verdict.py), 2 on bad input.
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="closed-loop simulation of the generated C controller (figures 2-4 of the paper)",
        description=__doc__ + " The controller is generated and compiled (cffi), sampled with a zero-order "
        "hold; the plant is integrated with RK4 between samples.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common.add_robot_argument(parser)
    laws = parser.add_argument_group("laws and weights")
    laws.add_argument(
        "--law",
        action="append",
        choices=LAWS,
        default=None,
        help="pid: this paper's H-inf PID; pd: the Feng-Postlethwaite H-inf PD; ct: computed torque "
        "with a constant PID. Repeat to compare (default: pid)",
    )
    for name, helptext in (
        ("w1", "speed-error weight"),
        ("w2", "position-error weight"),
        ("w3", "integral-error weight"),
        ("wu", "control-effort weight"),
    ):
        laws.add_argument(
            f"--{name}",
            type=float,
            default=None,
            metavar="W",
            help=f"{helptext} (default: Table 2, {TABLE2[name]:g}, where it is stable sampled at "
            f"--dt, else the closest weights that are; ct: Table 2)",
        )
    laws.add_argument("--gamma", type=float, default=None, help="attenuation level (default sqrt(2) wu)")
    laws.add_argument(
        "--allow-unstable",
        action="store_true",
        help="go on with weights or a dt that the sampled-data check finds unstable (a study of the "
        "failure; the summary says so)",
    )
    laws.add_argument(
        "--ct-bandwidth",
        type=float,
        default=None,
        metavar="RAD_S",
        help="ct: pole of the critically damped triple (default sqrt(w3/w1), the H-inf filter's)",
    )
    parser.add_argument(
        "--paper",
        action="store_true",
        help="the paper's section 5 as it was run: the controller from the diagonal model "
        "(--reduction diagonal), the plant the full model with the robot file's friction and "
        "actuator dead zones (--friction robot), Table 2, the paper's reference, 1 ms, "
        f"{PAPER_TIME:g} s; summary.md checks the section's three claims",
    )
    common.add_compensation_arguments(laws)
    run = parser.add_argument_group("experiment")
    run.add_argument("--dt", type=float, default=1e-3, help="controller sample time, s (default 1e-3)")
    run.add_argument("--time", type=float, default=None, help=f"simulated time, s (default 6; --paper {PAPER_TIME:g})")
    run.add_argument(
        "--transition",
        type=float,
        default=PAPER_TRANSITION,
        help=f"duration of the quintic reference, s (default {PAPER_TRANSITION:g})",
    )
    run.add_argument(
        "--qf",
        type=float,
        nargs="+",
        default=None,
        metavar="Q",
        help="final posture, one value per joint (default: the paper's 0.6 -0.3 -0.3 0.6 0.6 0.6)",
    )
    run.add_argument(
        "--motion",
        type=Path,
        default=None,
        metavar="FILE.yaml",
        help="the motion: waypoints {time: s, q: [rad or m]} with a quintic between them, or an "
        "excitation file (as --reference); default: the paper's motion where it fits the "
        "robot's limits, else one fitted inside them (printed)",
    )
    run.add_argument(
        "--initial-error", type=float, nargs="+", default=None, metavar="E", help="plant starts at q0 + E (rad)"
    )
    run.add_argument(
        "--substeps",
        type=int,
        default=None,
        help="RK4 sub-steps per sample (default: 0.25 ms sub-steps, more with stiff viscous friction)",
    )
    run.add_argument(
        "--plant",
        choices=PLANTS,
        default="casadi",
        help="plant evaluation: compiled CasADi graphs (default), the NumPy reference (slow) or MuJoCo "
        "(an independent engine, RK4 at the same sub-step; the robot file's friction at its Coulomb levels, "
        "with notes on what it leaves out; pip install 'hinfgen[mujoco]')",
    )
    run.add_argument("--precision", choices=["double", "float"], default="double")
    dist = parser.add_argument_group("disturbances and faults (plant only; the controller keeps the nominal model)")
    dist.add_argument("--payload", type=float, default=0.0, metavar="KG", help="point mass at the tool flange")
    dist.add_argument(
        "--payload-offset",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="payload position in the flange frame, m",
    )
    dist.add_argument(
        "--mismatch", type=float, default=0.0, metavar="M", help="plant link masses and inertias x (1 + M)"
    )
    dist.add_argument(
        "--friction",
        choices=FRICTION_KINDS,
        default=None,
        help="coulomb: Karnopp Coulomb + viscous friction with stiction (2%%/3%%/1%% of the torque "
        "limits); robot: the robot file's per-joint friction and actuator dead zones "
        "(default none; --paper: robot)",
    )
    dist.add_argument("--friction-scale", type=float, default=1.0, help="multiply the friction values")
    dist.add_argument(
        "--noise",
        type=float,
        default=0.0,
        metavar="SIGMA",
        help="Gaussian noise on the measured q, rad (standard deviation)",
    )
    dist.add_argument(
        "--velocity-noise", type=float, default=0.0, metavar="SIGMA", help="Gaussian noise on the measured qd, rad/s"
    )
    dist.add_argument(
        "--encoder",
        action="store_true",
        help="quantise the measured q to each joint's encoder resolution (robot file drive data)",
    )
    dist.add_argument("--delay", action="store_true", help="apply each torque one sample late")
    dist.add_argument(
        "--measurement-delay",
        type=int,
        default=0,
        metavar="K",
        help="the controller reads the measurement of K samples earlier (default 0)",
    )
    dist.add_argument(
        "--plant-robot",
        default=None,
        metavar="ROBOT",
        help="the plant's robot file in place of ROBOT's (same joints; the controller keeps ROBOT's "
        "model; the friction is this file's), e.g. a campaign's worst/robot.yaml",
    )
    dist.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    dist.add_argument(
        "--disturbance",
        type=Path,
        default=None,
        metavar="FILE.csv",
        help="an extra joint torque d_tau(t), piecewise constant (CSV time,tau1..taun, e.g. hinfgen "
        "falsify's worst_disturbance_dt.csv); prints the L2 ratio ||z||/||d_tau|| of each H-inf law",
    )
    dist.add_argument(
        "--no-torque-limits",
        action="store_true",
        help="generate the controller without the robot file's torque limits (no saturation)",
    )
    ident = parser.add_argument_group("identification experiments")
    ident.add_argument(
        "--reference",
        type=Path,
        default=None,
        metavar="EXCITE.yaml",
        help="follow this excitation (hinfgen excite) from its start posture instead of the quintic",
    )
    ident.add_argument(
        "--log",
        type=Path,
        default=None,
        metavar="FILE.csv",
        help="write the first law's run as a measurement file for hinfgen identify "
        "(time, true q, qd; tau: the mean of the link-side torques held before and after "
        "each sample); refused (exit 1, no log) when that run failed",
    )
    ident.add_argument(
        "--keep-failed-log", action="store_true", help="write the --log of a failed run all the same (it still exits 1)"
    )
    out = parser.add_argument_group("output")
    out.add_argument("--out", type=Path, default=None, help="output directory (default results/<robot>)")
    out.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    out.add_argument("--quiet", action="store_true", help="no progress bar and no table on stdout")
    parser.set_defaults(func=run_command)


class Progress:
    """A plain text progress bar on stderr, shown only once a law's run has taken ``delay`` seconds."""

    def __init__(self, stream=None, delay: float = 2.0, width: int = 30):
        self.stream = stream or sys.stderr
        self.delay, self.width = delay, width
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = self.last = 0.0
        self.shown = False

    def __call__(self, law: str, k: int, total: int) -> None:
        now = time.perf_counter()
        if k == 0:
            self.start, self.last, self.shown = now, now, False
            return
        elapsed = now - self.start
        done = k >= total
        if elapsed < self.delay or (not done and now - self.last < (0.25 if self.tty else 5.0)):
            return
        if done and not self.shown:
            return
        self.last, self.shown = now, True
        frac = min(1.0, k / max(total, 1))
        filled = int(round(frac * self.width))
        eta = elapsed / frac - elapsed if frac > 0 else 0.0
        text = f"  {law:>3} [{'#' * filled}{'.' * (self.width - filled)}] {frac * 100:3.0f}%  {elapsed:5.1f} s" + (
            "" if done else f", ~{eta:.0f} s left"
        )
        if self.tty:
            self.stream.write("\r" + text + ("\n" if done else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def run_command(args: argparse.Namespace) -> int:
    if args.paper and args.reduction is None:
        args.reduction = "diagonal"  # section 5: "a very simplified model that only takes into account diagonal terms"
    robot = common.robot_from_args(args, show_warnings=not args.quiet)
    out = args.out or Path("results") / robot.name
    laws = list(dict.fromkeys(args.law or ["pid"]))
    result = api.simulate(
        robot,
        laws=laws,
        w1=args.w1,
        w2=args.w2,
        w3=args.w3,
        wu=args.wu,
        gamma=args.gamma,
        allow_unstable=args.allow_unstable,
        ct_bandwidth=args.ct_bandwidth,
        paper=args.paper,
        reduction=args.reduction,
        dt=args.dt,
        duration=args.time,
        transition=args.transition,
        qf=args.qf,
        motion=args.motion,
        reference=args.reference,
        initial_error=args.initial_error,
        substeps=args.substeps,
        plant=args.plant,
        precision=args.precision,
        payload=args.payload,
        payload_offset=args.payload_offset,
        mismatch=args.mismatch,
        friction=args.friction,
        friction_scale=args.friction_scale,
        friction_compensation=args.friction_compensation,
        friction_velocity=args.friction_velocity,
        noise=args.noise,
        velocity_noise=args.velocity_noise,
        encoder=args.encoder,
        delay=args.delay,
        measurement_delay=args.measurement_delay,
        plant_robot=args.plant_robot,
        seed=args.seed,
        disturbance=args.disturbance,
        torque_limits=not args.no_torque_limits,
        out=out,
        plots=not args.no_plots,
        log=args.log,
        keep_failed_log=args.keep_failed_log,
        progress=None if args.quiet else Progress(),
        warn=lambda message: print(f"warning: {message}", file=sys.stderr, flush=True),
        note=None if args.quiet else lambda message: print(f"note: {message}", file=sys.stderr, flush=True),
    )
    from ..sim.results import section5_lines

    for law, failure in result.failures.items():
        print(f"FAIL: {LAW_TITLES[law]}: {failure} (summary: {out}/summary.md)", file=sys.stderr)
    if args.log is not None and result.log is None:
        print(
            f"error: the run failed; no measurement log written to {args.log} (--keep-failed-log "
            "writes it all the same)",
            file=sys.stderr,
        )
    if not args.quiet:
        for law, ratio in (result.disturbance_ratios or {}).items():
            print(
                f"  {LAW_TITLES[law]}: ||z||/||d_tau|| = {ratio['ratio']:.6g} (bound gamma*rho = {ratio['bound']:.6g})"
            )
        print(
            f"wrote {out}/ ({robot.name}, {', '.join(laws)}; {result.duration:g} s at dt = {args.dt:g} s, "
            f"wall time {result.simulation.wall_time:.1f} s)"
        )
        print(f"  motion: {result.motion}")
        print(
            f"  {'law':28s} {'max|e| rad':>11s} {'RMS e rad':>11s} {'|e(end)| rad':>12s} {'sat s':>7s} "
            f"{'faults':>6s} {'wall s':>7s}"
        )
        for law, m in result.metrics.items():
            print(
                f"  {LAW_TITLES[law]:28s} {max(m['max_abs_e']):11.3g} {max(m['rms_e']):11.3g} "
                f"{max(abs(v) for v in m['final_e']):12.3g} {m['saturation_time_any']:7.3g} {m['faults']:6d} "
                f"{m['wall_time']:7.1f}"
            )
        for line in section5_lines(result.simulation):
            if line.startswith("- ("):  # the three claims, measured
                print(line)
    return 1 if result.failed else 0
