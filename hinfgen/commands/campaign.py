"""``hinfgen campaign``: the nominal controller against thousands of perturbed robots, on Dask."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from ..robot.model import ModelReduction
from ..robot.robotfile import load_robot
from ..util.errors import HinfgenError

EPILOG = """\
examples:
  hinfgen campaign rm10 --perturb robust.yaml --runs 2000 --out build/campaign   # local Dask cluster
  hinfgen campaign rm10 --perturb robust.yaml --runs 100000 --scheduler tcp://head:8786 --out build/big
  hinfgen campaign --resume build/campaign        # after Ctrl-C or a kill: run the batches not on disk

writes DIR/runs.parquet (one row per run), summary.md, summary.json, histograms.png, worst_runs.png,
sensitivity.png and DIR/worst/ (the worst run's plant as a robot file, its motion and the simulate
command that replays it). Finished batches are kept in DIR/batches/ as they finish.
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "campaign",
        help="robustness campaign: the controller against perturbed robots (Dask)",
        description=__doc__ + " Each run is the paper's experiment (hinfgen simulate --paper) on one perturbed "
        "plant, in one compiled loop; runs are drawn from (seed, run index) alone.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("robot", nargs="?", default=None, help="robot file (.yaml) or built-in model")
    parser.add_argument(
        "--reduction",
        choices=["full", "diagonal"],
        default=None,
        help="the controller's model reduction (default diagonal: the paper's section 5)",
    )
    parser.add_argument("--perturb", type=Path, default=None, metavar="FILE", help="the perturbation file (YAML)")
    parser.add_argument("--runs", type=int, default=None, metavar="N", help="number of runs")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR", help="output directory")
    parser.add_argument(
        "--time",
        type=float,
        default=None,
        metavar="S",
        help="simulated time of each run, s (default 10, the paper run)",
    )
    parser.add_argument(
        "--precision", choices=["double", "float"], default="double", help="the generated controller's precision"
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="an existing Dask scheduler (default: a local cluster, one worker process per core)",
    )
    parser.add_argument("--workers", type=int, default=None, metavar="K", help="local workers (default: cores)")
    parser.add_argument(
        "--batch",
        type=int,
        default=None,
        metavar="N",
        help="runs per Dask task (default: enough for about 0.25 s of work)",
    )
    parser.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="DIR",
        help="finish the campaign in DIR: run only the batches not on disk",
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_command)


class Progress:
    """Runs done, failures so far and the time left, on stderr (a bar on a terminal, lines otherwise)."""

    def __init__(self, total: int, done: int, failed: int, quiet: bool):
        self.total, self.done, self.failed, self.quiet = total, done, failed, quiet
        self.start_done = done
        self.start = self.last = time.perf_counter()
        self.tty = sys.stderr.isatty()

    def add(self, rows: list[dict]) -> None:
        self.done += len(rows)
        self.failed += sum(not r["passed"] for r in rows)
        now = time.perf_counter()
        if self.quiet or (self.done < self.total and now - self.last < (0.2 if self.tty else 5.0)):
            return
        self.last = now
        rate = (self.done - self.start_done) / max(now - self.start, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        filled = int(round(width * self.done / self.total))
        text = (
            f"  [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs, {self.failed} failed, "
            f"{now - self.start:.0f} s" + ("" if self.done >= self.total else f", ~{left:.0f} s left")
        )
        sys.stderr.write(("\r" + text + ("\n" if self.done >= self.total else "")) if self.tty else text + "\n")
        sys.stderr.flush()


def _default_batch(experiment, runs: int, workers: int) -> int:
    """Runs per task: about 0.25 s of work (Dask's overhead is about 1 ms a task), at least 2 tasks a worker."""
    from ..campaign.experiment import run_one

    start = time.perf_counter()
    run_one(experiment, 0)
    seconds = max(time.perf_counter() - start, 1e-4)
    return max(1, min(math.ceil(0.25 / seconds), math.ceil(runs / (2 * max(workers, 1)))))


def _robot_and_text(spec: str, reduction: ModelReduction | None):
    robot = load_robot(spec)
    if spec.lower().endswith(".urdf"):
        raise HinfgenError(
            f"{spec}: campaigns take a YAML robot file or a built-in (the worst run is written as a YAML robot file)"
        )
    path = Path(spec)
    if path.is_file():
        text, name = path.read_text(), str(path)
    else:
        from importlib import resources

        base = spec if (resources.files("hinfgen.robot.builtin") / f"{spec}.yaml").is_file() else robot.name
        text, name = (resources.files("hinfgen.robot.builtin") / f"{base}.yaml").read_text(), f"<built-in {base}>"
    return robot.with_reduction(reduction or "diagonal"), text, name


def run_command(args: argparse.Namespace) -> int:
    from ..campaign import store
    from ..campaign.engine import client_for, run_batches
    from ..campaign.experiment import prepare
    from ..campaign.results import write_results
    from ..sim.perturb import parse_perturbation

    if args.resume is not None:
        out = args.resume
        record, text = store.load(out)
        perturbation = parse_perturbation(text, str(out / "perturbation.yaml"))
        robot_spec, reduction = record["robot"], record["reduction"]
    else:
        missing = [
            name
            for name, value in (
                ("ROBOT", args.robot),
                ("--perturb", args.perturb),
                ("--runs", args.runs),
                ("--out", args.out),
            )
            if value is None
        ]
        if missing:
            raise HinfgenError(f"a new campaign needs {', '.join(missing)} (or --resume DIR)")
        if args.runs < 1:
            raise HinfgenError(f"--runs must be at least 1, got {args.runs}")
        if args.batch is not None and args.batch < 1:
            raise HinfgenError(f"--batch must be at least 1, got {args.batch}")
        if args.workers is not None and args.workers < 1:
            raise HinfgenError(f"--workers must be at least 1, got {args.workers}")
        if args.time is not None and not (args.time > 0 and math.isfinite(args.time)):
            raise HinfgenError(f"--time must be a positive number of seconds, got {args.time}")
        out = args.out
        store.check_destination(out, store.MARKER, store.WRITER)
        try:
            text = args.perturb.read_text()
        except OSError as err:
            raise HinfgenError(f"{args.perturb}: cannot read the perturbation file: {err.strerror}") from None
        perturbation = parse_perturbation(text, str(args.perturb))
        robot_spec, reduction = args.robot, args.reduction or "diagonal"
        record = None
    robot, source_text, source_name = _robot_and_text(robot_spec, reduction)
    duration = record["duration"] if record else (args.time or 10.0)
    precision = record["precision"] if record else args.precision
    if not args.quiet:
        print(f"campaign: generating and compiling the {robot.name} controller and the run loop ...", file=sys.stderr)
    experiment = prepare(robot, perturbation, duration=duration, precision=precision)
    experiment.loop.library_path()  # compile once here; local workers find it in the cache
    if record is None:
        batch = args.batch or _default_batch(experiment, args.runs, args.workers or 2)
        record = {
            "robot": robot_spec,
            "reduction": reduction,
            "precision": precision,
            "dt": experiment.dt,
            "duration": experiment.duration,
            "runs": args.runs,
            "batch": batch,
            "digest": experiment.digest,
            "loop": experiment.loop.key,
            "perturbation_file": str(args.perturb),
            "perturbation": perturbation.to_dict(),
        }
        store.start(out, record, text)
    elif record["digest"] != experiment.digest:
        raise HinfgenError(
            f"--resume {out}: the controller generated now (spec hash {experiment.digest[:12]}) is not "
            f"the one the campaign started with ({record['digest'][:12]}); start a new campaign"
        )
    elif record.get("loop", experiment.loop.key) != experiment.loop.key:
        raise HinfgenError(
            f"--resume {out}: the compiled run loop differs from the one the campaign started with "
            "(hinfgen changed since); its runs would not be bit-identical: start a new campaign"
        )
    todo = store.pending(out, record["runs"], record["batch"])
    done_rows = [r for rows in store.finished(out).values() for r in rows]
    progress = Progress(record["runs"], len(done_rows), sum(not r["passed"] for r in done_rows), args.quiet)
    start = time.perf_counter()
    compute = [0.0]
    workers = 0
    if todo:
        client = client_for(args.scheduler, args.workers)
        workers = len(client.scheduler_info()["workers"])
        if not args.quiet:
            print(
                f"campaign: {sum(len(v) for v in todo.values())} runs in {len(todo)} batches on {workers} Dask "
                f"workers ({client.dashboard_link or 'no dashboard'})",
                file=sys.stderr,
            )

        def on_batch(number, rows, seconds):
            store.save_batch(out, number, rows)
            compute[0] += seconds
            progress.add(rows)

        try:
            run_batches(client, experiment, todo, on_batch)
        except KeyboardInterrupt:
            left = len(store.pending(out, record["runs"], record["batch"]))
            print(
                f"\ncampaign: interrupted; every finished batch is in {out}/batches ({left} left): "
                f"hinfgen campaign --resume {out} finishes it",
                file=sys.stderr,
            )
            return 130
        finally:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None and args.scheduler is None:
                cluster.close()
    wall = time.perf_counter() - start
    rows = [r for rows in store.finished(out).values() for r in rows]
    if len(rows) != record["runs"]:
        raise HinfgenError(f"{out}: {len(rows)} of {record['runs']} runs on disk after the campaign; run --resume")
    s = write_results(
        out,
        experiment,
        rows,
        record,
        wall_time=wall,
        compute_time=compute[0],
        workers=workers or 1,
        source_text=source_text,
        source_name=source_name,
        plots=not args.no_plots,
    )
    lo, hi = s["pass_rate_ci"]
    print(
        f"wrote {out}/: {s['runs']} runs, pass rate {s['pass_rate'] * 100:.1f} % (95 % CI {lo * 100:.1f}-"
        f"{hi * 100:.1f} %), {s['diverged']} diverged, worst run {s['worst_run']}; wall time {wall:.1f} s"
    )
    return 0
