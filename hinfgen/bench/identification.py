"""Benchmark of the identification workflow: `excite`, the SIL measurement and `identify`, timed as a user runs them.

``python -m hinfgen.bench.identification`` (part of ``make bench``) writes
``bench/identification.md`` and ``bench/identification.json``. For each robot (the
6-DOF RM-10 and the 7-DOF ``bench/robots/kuka7.yaml``), each step is one fresh
``hinfgen`` process, timed wall and CPU:

* ``hinfgen excite ROBOT`` (period 10 s, 5 harmonics, 3 SLSQP starts): the achieved
  cond(W_b) is read back from the excitation file;
* two measurements of 10 periods at 1 kHz, ``hinfgen simulate --reference --log``
  with encoder quantisation and 1e-4 rad noise on q, seeds 1 and 2 (not part of
  the goal: on a real robot this is the experiment);
* ``hinfgen identify ROBOT run1.csv --validate run2.csv``: the validation relative
  RMS torque error per joint is read back from the identified file.

The goal is each of ``excite`` and ``identify`` under 30 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import yaml

from ..util.outdir import write_files
from .config import KUKA7, ROOT, Config, _say, _timed_cpu

ROBOTS = ("rm10", str(KUKA7))
PERIODS = 10
PERIOD = 10.0
GOAL_SECONDS = 30.0


def _hinfgen(*args: str) -> list[str]:
    return [sys.executable, "-m", "hinfgen", *args]


def bench_robot(spec: str, work: Path, config: Config) -> dict:
    name = Path(spec).stem
    excite_file, runs = work / f"{name}_excite.yaml", [work / f"{name}_run{k}.csv" for k in (1, 2)]
    identified = work / f"{name}_identified.yaml"
    _say(config, f"{name}: excite")
    excite_wall, excite_cpu = _timed_cpu(
        _hinfgen("excite", spec, "--out", str(excite_file), "--period", str(PERIOD)), what=f"excite {name}"
    )
    simulate = []
    for seed, run in enumerate(runs, start=1):
        _say(config, f"{name}: measurement {seed} ({PERIODS} periods at 1 kHz)")
        simulate.append(
            _timed_cpu(
                _hinfgen(
                    "simulate",
                    spec,
                    "--reference",
                    str(excite_file),
                    "--time",
                    str(PERIODS * PERIOD),
                    "--log",
                    str(run),
                    "--encoder",
                    "--noise",
                    "1e-4",
                    "--seed",
                    str(seed),
                    "--no-plots",
                    "--quiet",
                    "--out",
                    str(work / f"{name}_sim{seed}"),
                ),
                what=f"simulate {name}",
            )[0]
        )
    _say(config, f"{name}: identify")
    identify_wall, identify_cpu = _timed_cpu(
        _hinfgen("identify", spec, str(runs[0]), "--validate", str(runs[1]), "--out", str(identified)),
        what=f"identify {name}",
    )
    excitation = yaml.safe_load(excite_file.read_text())
    record = yaml.safe_load(identified.read_text())["identification"]
    return {
        "robot": name,
        "excite_s": excite_wall,
        "excite_cpu_s": excite_cpu,
        "condition_number": excitation["condition_number"],
        "scaled_condition_number": excitation.get("scaled_condition_number"),
        "measurement_s": simulate,
        "identify_s": identify_wall,
        "identify_cpu_s": identify_cpu,
        "validation_relative_rms": record["validation"][0]["relative_rms"],
        "samples": int(PERIODS * PERIOD * 1000),
    }


def table(results: list[dict]) -> str:
    lines = [
        "# Identification workflow (`python -m hinfgen.bench.identification`)",
        "",
        f"Each step is one `hinfgen` process; {PERIODS} periods of {PERIOD:g} s at 1 kHz; goal: "
        f"`excite` and `identify` each under {GOAL_SECONDS:g} s.",
        "",
        "| robot | excite s (CPU) | cond(W_b) | cond, unit-norm columns | measurement s (each) | identify s (CPU) "
        "| validation relative RMS, worst joint |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results:
        sims = ", ".join(f"{s:.1f}" for s in r["measurement_s"])
        scaled = r.get("scaled_condition_number")
        lines.append(
            f"| {r['robot']} | {r['excite_s']:.1f} ({r['excite_cpu_s']:.1f}) | {r['condition_number']:.4g} "
            f"| {'-' if scaled is None else format(scaled, '.4g')} | {sims} "
            f"| {r['identify_s']:.1f} ({r['identify_cpu_s']:.1f}) | "
            f"{100 * max(r['validation_relative_rms']):.3g} % |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m hinfgen.bench.identification", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), metavar="ROBOT")
    parser.add_argument("--out", type=Path, default=ROOT / "bench", help="directory of the tables")
    args = parser.parse_args(argv)
    config = Config()
    with tempfile.TemporaryDirectory(prefix="hinfgen-identbench-") as work:
        results = [bench_robot(spec, Path(work), config) for spec in args.robots]
    text = table(results)
    write_files(
        args.out,
        {"identification.md": text, "identification.json": json.dumps(results, indent=2, sort_keys=True) + "\n"},
    )
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
