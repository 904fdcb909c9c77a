"""Start-up time of the ``hinfgen`` command: each command one fresh process, as a user runs it.

``python -m hinfgen.bench.cli_startup`` (part of ``make bench``) writes ``bench/cli.md`` and
``bench/cli.json``: per command the median and the smallest wall time of ``--repeats`` runs
(default 5) of ``python -m hinfgen ...``. ``--source DIR`` runs the hinfgen found in DIR instead (for
example an export of an older commit, to compare before and after; it goes first on PYTHONPATH).
The goals: ``--version`` and ``--help`` within 0.3 s, ``model rm10 --check`` within 1.5 s.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..util.outdir import write_files
from .config import ROOT

#: What is timed: a label, the arguments after ``hinfgen`` ({tmp}: a scratch directory), the goal in s.
COMMANDS = (
    ("--version", ("--version",), 0.3),
    ("--help", ("--help",), 0.3),
    ("model --help", ("model", "--help"), None),
    ("model rm10 --check", ("model", "rm10", "--check"), 1.5),
    ("model rm10", ("model", "rm10"), None),
    ("gains rm10", ("gains", "rm10"), None),
    ("export rm10 --urdf", ("export", "rm10", "--urdf", "{tmp}/rm10.urdf"), None),
    ("generate rm10", ("generate", "rm10", "--out", "{tmp}/generated-rm10"), None),
)


def time_command(
    args: tuple[str, ...], repeats: int, source: Path | None, tmp: Path
) -> tuple[list[float], list[float]]:
    """Wall and CPU (user + system) seconds of ``repeats`` fresh ``python -m hinfgen ARGS`` processes
    (each must succeed), after one untimed run that compiles the byte code."""
    env = dict(os.environ)
    if source is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(source), env.get("PYTHONPATH")]))
    command = [sys.executable, "-m", "hinfgen", *(a.format(tmp=tmp) for a in args)]
    wall, cpu = [], []
    for _ in range(repeats + 1):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        result = subprocess.run(command, capture_output=True, text=True, env=env, cwd=tmp)
        wall.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        if result.returncode != 0:
            raise SystemExit(f"{' '.join(command)} failed ({result.returncode}):\n{result.stderr}")
    return wall[1:], cpu[1:]


def table(results: list[dict], repeats: int, source: str, load: tuple[float, float]) -> str:
    lines = [
        "# Start-up time of the hinfgen command (`python -m hinfgen.bench.cli_startup`)",
        "",
        f"One fresh `python -m hinfgen ...` process, {repeats} runs each ({source}): wall time (the "
        "machine's other load shows in it) and CPU time (user + system, less sensitive to that load). "
        f"Load average (1 min) {load[0]:.1f} at the start, {load[1]:.1f} at the end, on {os.cpu_count()} CPUs.",
        "",
        "| command | wall median s | wall min s | CPU median s | goal s (wall) |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        goal = "" if r["goal"] is None else f"{r['goal']:g}" + ("" if r["min"] <= r["goal"] else " (missed)")
        lines.append(
            f"| `hinfgen {r['label']}` | {r['median']:.2f} | {r['min']:.2f} | {r['cpu_median']:.2f} | {goal} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hinfgen.bench.cli_startup", description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, metavar="N", help="runs per command (default 5)")
    parser.add_argument(
        "--source",
        type=Path,
        default=None,
        metavar="DIR",
        help="time the hinfgen package in DIR (default: the installed one)",
    )
    parser.add_argument("--out", type=Path, default=ROOT / "bench", help="directory of the tables (default bench/)")
    args = parser.parse_args(argv)
    results = []
    load_start = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="hinfgen-clibench-") as tmp:
        for label, command, goal in COMMANDS:
            print(f"timing hinfgen {label}", file=sys.stderr, flush=True)
            wall, cpu = time_command(command, args.repeats, args.source, Path(tmp))
            results.append(
                {
                    "label": label,
                    "wall": wall,
                    "cpu": cpu,
                    "median": statistics.median(wall),
                    "min": min(wall),
                    "cpu_median": statistics.median(cpu),
                    "goal": goal,
                }
            )
    source = f"the package in {args.source}" if args.source else "the installed package"
    text = table(results, args.repeats, source, (load_start, os.getloadavg()[0]))
    write_files(args.out, {"cli.md": text, "cli.json": json.dumps(results, indent=2, sort_keys=True) + "\n"})
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
