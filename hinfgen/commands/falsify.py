"""``hinfgen falsify``: search the torque disturbance that comes closest to breaking the certified L2 bound γ·ρ."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..util.errors import HinfgenError
from ..util.outdir import check_destination, write_file
from . import common

if TYPE_CHECKING:  # imported where used: the CLI starts without the campaign stage
    from ..campaign.falsify import Evaluates

MARKER = "summary.json"
EPILOG = """\
examples:
  hinfgen falsify rm10 --budget 500 --out build/falsify     # CMA-ES vs random search, continuous and at dt
  hinfgen falsify rm10 --budget 200 --posture 0.6 -0.3 -0.3 0.6 0.6 0.6 --amplitude 1e-4 --out build/lin

writes DIR/summary.md, summary.json (best_ratio, bound, simulations, random_search_ratio, ...),
falsify.png and the worst disturbances as CSV (worst_disturbance.csv: continuous time;
worst_disturbance_dt.csv: at the controller's dt), which 'hinfgen simulate ROBOT --disturbance FILE
--time T' replays (it prints the ratio).
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "falsify",
        help="search d_tau(t) for the largest ||z||/||d_tau|| against the bound gamma*rho (CMA-ES, Dask)",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common.add_robot_argument(parser)
    parser.add_argument(
        "--budget",
        type=int,
        default=200,
        metavar="N",
        help="simulations per search (CMA-ES continuous, random continuous, CMA-ES at dt; default 200)",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    parser.add_argument(
        "--amplitude",
        type=float,
        default=0.1,
        metavar="F",
        help="|d_tau| per joint at most F x its torque limit (default 0.1)",
    )
    parser.add_argument("--horizon", type=float, default=4.0, metavar="S", help="disturbance horizon, s (default 4)")
    parser.add_argument(
        "--tail", type=float, default=2.0, metavar="S", help="simulated time after the disturbance, s (default 2)"
    )
    parser.add_argument("--pieces", type=int, default=8, help="piecewise-constant intervals per joint (default 8)")
    parser.add_argument(
        "--step",
        type=float,
        default=2.5e-4,
        metavar="H",
        help="fine RK4 step of the continuous-time runs, s (default 2.5e-4)",
    )
    parser.add_argument("--dt", type=float, default=1e-3, help="the controller's sample time, s (default 1e-3)")
    parser.add_argument(
        "--posture",
        type=float,
        nargs="+",
        default=None,
        metavar="Q",
        help="hold this posture instead of following the paper's reference; also reports the H-inf "
        "norm of the closed loop linearised there",
    )
    parser.add_argument(
        "--plant-mass-scale",
        type=float,
        default=1.0,
        metavar="K",
        help="plant link masses and inertias x K (a deliberately wrong model: the bound no longer applies)",
    )
    parser.add_argument("--seed", type=int, default=0, help="search seed (default 0)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing Dask scheduler")
    parser.add_argument("--workers", type=int, default=None, metavar="K", help="local Dask workers (default: cores)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.set_defaults(func=run_command)


def _scaled(robot, k: float):
    import dataclasses

    return dataclasses.replace(
        robot, joints=tuple(dataclasses.replace(j, mass=j.mass * k, inertia=j.inertia * k) for j in robot.joints)
    )


def _plot(out: Path, falsifier, history: dict, thetas: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 3.8))
    for label, values in history.items():
        ax.plot(np.arange(1, len(values) + 1), np.maximum.accumulate(values), label=label)
    ax.axhline(falsifier.bound, color="k", linestyle="--", label="certified bound γ·ρ")
    ax.set_xlabel("simulations")
    ax.set_ylabel("best ‖z‖₂ / ‖d_τ‖₂")
    ax.legend(fontsize=8)
    d = falsifier.piecewise(thetas["continuous"])
    for i in range(falsifier.robot.ndof):
        bx.step(d.times, d.values[:, i], where="post", label=f"joint {i + 1}")
    bx.set_xlabel("t (s)")
    bx.set_ylabel("worst d_τ (N m), continuous time")
    bx.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "falsify.png", dpi=110)
    plt.close(fig)


def run_command(args: argparse.Namespace) -> int:
    from ..campaign import falsify as fz
    from ..campaign.engine import client_for

    if args.budget < 2:
        raise HinfgenError(f"--budget must be at least 2, got {args.budget}")
    if not (args.plant_mass_scale > 0 and math.isfinite(args.plant_mass_scale)):
        raise HinfgenError(f"--plant-mass-scale must be a positive number, got {args.plant_mass_scale}")
    check_destination(args.out, MARKER, "hinfgen falsify")
    robot = common.robot_from_args(args, show_warnings=not args.quiet)
    if args.posture is not None and len(args.posture) != robot.ndof:
        raise HinfgenError(f"--posture needs {robot.ndof} values, got {len(args.posture)}")
    plant = _scaled(robot, args.plant_mass_scale) if args.plant_mass_scale != 1.0 else None
    start = time.perf_counter()

    def prepare_at(dt: float):
        return fz.prepare(
            robot,
            plant=plant,
            posture=args.posture,
            amplitude=args.amplitude,
            horizon=args.horizon,
            tail=args.tail,
            pieces=args.pieces,
            h=args.step,
            dt=dt,
        )

    falsifier = prepare_at(args.dt)
    falsifier.loop.library_path()
    client = client_for(args.scheduler, args.workers)
    history: dict = {}

    def progress(label, used, budget, best):
        if not args.quiet:
            print(
                f"  {label:>18}: {used}/{budget} simulations, best ratio {best:.5g} (bound {falsifier.bound:.5g})",
                file=sys.stderr,
                flush=True,
            )

    try:
        workers = max(1, len(client.scheduler_info()["workers"]))
        evaluate = fz.Evaluator(falsifier, client, chunks=workers)
        recorder = _Recorder(evaluate, history)
        best_c, theta_c = fz.cma_search(recorder, "continuous", args.budget, args.seed, progress)
        recorder.label = "random, continuous"
        random_c, _ = fz.random_search(recorder, "continuous", args.budget, args.seed, progress)
        recorder.label = None
        best_s, theta_s = fz.cma_search(recorder, "sampled", args.budget, args.seed, progress)
        simulations = evaluate.count
    finally:
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None and args.scheduler is None:
            cluster.close()
    sweep = {}
    if best_s > falsifier.bound:  # where the violation at dt starts: the worst disturbance at other dts
        for dt in sorted({args.dt / 4, args.dt / 2, args.dt * 2, args.dt * 4}):
            try:
                other = prepare_at(dt)
            except HinfgenError:
                continue  # the pieces are not whole multiples of this dt
            sweep[dt] = other.ratio_sampled(theta_s)
            simulations += 1
        sweep[args.dt] = best_s
    linear = fz.hinf_norm_of_linearisation(falsifier) if args.posture is not None else None
    wall = time.perf_counter() - start
    violated_continuous = best_c > falsifier.bound * (1 + 1e-9)
    starts = min((dt for dt, r in sweep.items() if r > falsifier.bound), default=None)
    summary = {
        "robot": robot.name,
        "best_ratio": best_c,
        "bound": falsifier.bound,
        "quotient": best_c / falsifier.bound,
        "simulations": simulations,
        "random_search_ratio": random_c,
        "sampled_best_ratio": best_s,
        "dt": args.dt,
        "fine_step": args.step,
        "continuous_bound_holds": not violated_continuous,
        "sampled_bound_holds": best_s <= falsifier.bound,
        "violation_dt_sweep": {repr(k): v for k, v in sweep.items()},
        "violation_starts_at_dt": starts,
        "plant_mass_scale": args.plant_mass_scale,
        "linearisation_hinf_norm": None if linear is None else linear[0],
        "linearisation_peak_frequency": None if linear is None else linear[1],
        "amplitude": args.amplitude,
        "horizon": args.horizon,
        "tail": args.tail,
        "pieces": args.pieces,
        "optimiser": "CMA-ES (cma)",
        "seed": args.seed,
        "wall_time": wall,
        "replay": None
        if args.posture is not None
        else (
            f"hinfgen simulate {args.robot} --disturbance {args.out / 'worst_disturbance_dt.csv'} "
            f"--time {args.horizon + args.tail:g} --dt {args.dt:g}"
            + (f" --reduction {args.reduction}" if args.reduction else "")
            + (f" --mismatch {args.plant_mass_scale - 1!r}" if args.plant_mass_scale != 1 else "")
        ),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_file(args.out / "worst_disturbance.csv", falsifier.disturbance_csv(theta_c))
    write_file(args.out / "worst_disturbance_dt.csv", falsifier.disturbance_csv(theta_s))
    _plot(args.out, falsifier, history, {"continuous": theta_c})
    write_file(args.out / "summary.md", _markdown(summary))
    write_file(args.out / MARKER, json.dumps(summary, indent=2) + "\n")
    if violated_continuous and args.plant_mass_scale == 1.0:
        print(
            f"hinfgen falsify: BUG: the continuous-time ratio {best_c:.6g} is ABOVE the certified bound "
            f"{falsifier.bound:.6g} on the exact model: the certificate or the code is wrong",
            file=sys.stderr,
        )
    print(
        f"wrote {args.out}/: best ratio {best_c:.5g} (continuous) vs bound γ·ρ = {falsifier.bound:.5g} "
        f"({best_c / falsifier.bound:.3f} of it), random search {random_c:.5g}, at dt = {args.dt:g}: {best_s:.5g}; "
        f"{simulations} simulations in {wall:.0f} s"
    )
    return 0


class _Recorder:
    """Keeps every ratio per search for the convergence plot."""

    def __init__(self, evaluate: Evaluates, history: dict):
        self.evaluate, self.history = evaluate, history
        self.label: str | None = None  # None: the CMA-ES search of the mode
        self.falsifier = evaluate.falsifier

    def __call__(self, thetas: list, mode: str) -> list[float]:
        ratios = self.evaluate(thetas, mode)
        label = self.label or f"CMA-ES, {'continuous' if mode == 'continuous' else 'at dt'}"
        self.history.setdefault(label, []).extend(r if math.isfinite(r) else 0.0 for r in ratios)
        return ratios


def _markdown(s: dict) -> str:
    lines = [
        f"# Falsifying the L2 bound: {s['robot']}",
        "",
        f"Searched d_τ(t): {s['pieces']} piecewise-constant intervals per joint over {s['horizon']:g} s (then "
        f"{s['tail']:g} s without), |d_τ| ≤ {s['amplitude']:g} × the torque limits; {s['optimiser']}, "
        f"{s['simulations']} simulations in {s['wall_time']:.0f} s.",
        "",
        "| | ‖z‖₂/‖d_τ‖₂ | of γ·ρ |",
        "|---|---:|---:|",
        f"| certified bound γ·ρ | {s['bound']:.6g} | 1 |",
        f"| CMA-ES, continuous time (RK4 step {s['fine_step']:g} s) | {s['best_ratio']:.6g} | "
        f"{s['best_ratio'] / s['bound']:.4f} |",
        f"| random search, same budget | {s['random_search_ratio']:.6g} | {s['random_search_ratio'] / s['bound']:.4f} |",
        f"| CMA-ES at the controller's dt = {s['dt']:g} s | {s['sampled_best_ratio']:.6g} | "
        f"{s['sampled_best_ratio'] / s['bound']:.4f} |",
    ]
    if s["linearisation_hinf_norm"] is not None:
        lines.append(
            f"| ‖G‖∞ of the loop linearised at the posture (peak at {s['linearisation_peak_frequency']:.3g} "
            f"rad/s) | {s['linearisation_hinf_norm']:.6g} | {s['linearisation_hinf_norm'] / s['bound']:.4f} |"
        )
    lines.append("")
    if not s["continuous_bound_holds"]:
        lines.append(
            "**THE BOUND IS VIOLATED IN CONTINUOUS TIME**"
            + (
                f" (expected: the plant is deliberately wrong, masses × {s['plant_mass_scale']:g})"
                if s["plant_mass_scale"] != 1
                else " on the exact model: that is a bug in the certificate or the code."
            )
        )
    else:
        lines.append("The bound holds in continuous time for every disturbance tried.")
    if s["sampled_bound_holds"]:
        lines.append(f"At dt = {s['dt']:g} s it holds as well for every disturbance tried.")
    else:
        sweep = ", ".join(
            f"dt = {float(k):g}: {v:.5g}"
            for k, v in sorted(s["violation_dt_sweep"].items(), key=lambda kv: float(kv[0]))
        )
        start = (
            "it is violated in continuous time as well"
            if not s["continuous_bound_holds"]
            else f"the smallest dt tried with a violation: {s['violation_starts_at_dt']}"
        )
        lines.append(
            f"At dt = {s['dt']:g} s the sampled loop exceeds the bound; the worst disturbance at other "
            f"sample times: {sweep}; {start}."
        )
    if s["replay"]:
        lines += ["", "Replay the worst disturbance at dt (prints the ratio):", "", "```", s["replay"], "```"]
    lines += ["", "Plot: falsify.png.", ""]
    return "\n".join(lines)
