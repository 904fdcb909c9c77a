"""Benchmark of the campaign engine: runs per second per core against ``hinfgen simulate``'s loop, and Dask's share.

``python -m hinfgen.bench.campaign`` (part of ``make bench``) writes ``bench/campaign.md`` and
``bench/campaign.json``. The run is the paper's (RM-10, diagonal-model H∞ PID of Table 2, 10 s at
1 ms, the robot file's friction and dead zones, RK4 sub-steps) on perturbed robots of the issue's
perturbation file:

* the compiled loop (``campaign.experiment.run_one``: draws, one C call, figures), ``--runs`` runs
  in this process, CPU and wall seconds each;
* ``loop.run_law`` (what ``hinfgen simulate`` runs: a Python call per sample) on the same perturbed
  robot, one run;
* a campaign of ``--campaign-runs`` runs on a local Dask cluster (one worker process per core): the
  wall time, the CPU time of the runs inside the tasks, and Dask's share
  ``1 − Σ task time / (wall time × workers)`` (scheduling, transfers, idle tail); the cluster's start
  is timed on its own.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from ..util.outdir import write_files
from .config import ROOT

PERTURBATION = """\
seed: 1
mass: 0.2
com: 0.01
payload: [0.0, 5.0]
friction: 0.5
encoder_noise: 1.0e-4
delay: [0, 1]
motion: paper
pass: {max_error: 0.1, final_error: 0.01}
"""


def bench(runs: int, campaign_runs: int, workers: int) -> dict:
    from ..campaign import store
    from ..campaign.engine import client_for, run_batches
    from ..campaign.experiment import prepare, run_one, simulate_draw
    from ..robot.robotfile import load_robot
    from ..sim.loop import build_controller, make_design, run_law
    from ..sim.perturb import draw, parse_perturbation
    from ..sim.plant import CasadiPlant

    robot = load_robot("rm10").with_reduction("diagonal")
    perturbation = parse_perturbation(PERTURBATION, "bench")
    experiment = prepare(robot, perturbation)
    experiment.loop.library_path()
    run_one(experiment, 0)  # load the library
    cpu, wall = [], []
    for k in range(runs):
        c0, w0 = time.process_time(), time.perf_counter()
        run_one(experiment, k)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    d = draw(perturbation, robot.ndof, 0)
    plant, _ = simulate_draw(experiment, d)
    design = make_design("pid", robot.ndof)
    controller, _ = build_controller(robot, design, experiment.dt)
    c0, w0 = time.process_time(), time.perf_counter()
    run_law(robot, design, experiment.scenario(d, plant), plant=CasadiPlant(plant), controller=controller)
    simulate_cpu, simulate_wall = time.process_time() - c0, time.perf_counter() - w0

    w0 = time.perf_counter()
    client = client_for(None, workers)
    startup = time.perf_counter() - w0
    compute = [0.0]
    batch = max(1, campaign_runs // (4 * workers))
    try:
        w0 = time.perf_counter()
        run_batches(
            client,
            experiment,
            store.batch_indices(campaign_runs, batch),
            lambda number, rows, seconds: compute.__setitem__(0, compute[0] + seconds),
        )
        campaign_wall = time.perf_counter() - w0
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    engine_cpu = sum(cpu) / runs
    return {
        "robot": "rm10",
        "simulated_time": experiment.duration,
        "dt": experiment.dt,
        "runs_timed": runs,
        "engine_cpu_per_run": engine_cpu,
        "engine_wall_per_run": sum(wall) / runs,
        "engine_runs_per_s_per_core": 1 / engine_cpu,
        "engine_real_time_factor": experiment.duration / engine_cpu,
        "simulate_cpu_per_run": simulate_cpu,
        "simulate_wall_per_run": simulate_wall,
        "simulate_runs_per_s_per_core": 1 / simulate_cpu,
        "speedup": simulate_cpu / engine_cpu,
        "campaign_runs": campaign_runs,
        "campaign_batch": batch,
        "workers": workers,
        "cluster_start": startup,
        "campaign_wall": campaign_wall,
        "campaign_task_time": compute[0],
        "dask_share": max(0.0, 1 - compute[0] / (campaign_wall * workers)),
        "load_average": os.getloadavg()[0],
    }


def table(r: dict) -> str:
    return "\n".join(
        [
            "# Campaign engine",
            "",
            f"The paper run ({r['simulated_time']:g} s at dt = {r['dt']:g} s, RM-10, friction, RK4 sub-steps) on perturbed "
            f"robots; load average {r['load_average']:.1f} while measuring (the machine is shared: CPU seconds are the "
            "fairer figure).",
            "",
            "| | CPU s per run | wall s per run | runs/s per core | × real time |",
            "|---|---:|---:|---:|---:|",
            f"| campaign engine (one compiled loop per run) | {r['engine_cpu_per_run']:.4f} | {r['engine_wall_per_run']:.4f} | "
            f"{r['engine_runs_per_s_per_core']:.2f} | {r['engine_real_time_factor']:.0f} |",
            f"| `hinfgen simulate`'s loop (run_law) | {r['simulate_cpu_per_run']:.2f} | {r['simulate_wall_per_run']:.2f} | "
            f"{r['simulate_runs_per_s_per_core']:.3f} | {r['simulated_time'] / r['simulate_cpu_per_run']:.1f} |",
            "",
            f"Speed-up {r['speedup']:.0f}×. A campaign of {r['campaign_runs']} runs on {r['workers']} local Dask workers "
            f"(batches of {r['campaign_batch']}): {r['campaign_wall']:.1f} s wall, {r['campaign_task_time']:.1f} s inside "
            f"the tasks, **Dask's share {r['dask_share'] * 100:.0f} %** of the workers' time; starting the cluster took "
            f"{r['cluster_start']:.1f} s more.",
            "",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hinfgen.bench.campaign", description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="runs timed in this process (default 20)")
    parser.add_argument("--campaign-runs", type=int, default=200, help="runs of the Dask campaign (default 200)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=ROOT / "bench", help="directory of the tables")
    args = parser.parse_args(argv)
    result = bench(args.runs, args.campaign_runs, args.workers)
    text = table(result)
    write_files(args.out, {"campaign.md": text, "campaign.json": json.dumps(result, indent=2, sort_keys=True) + "\n"})
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
