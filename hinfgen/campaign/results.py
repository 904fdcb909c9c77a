"""What a campaign leaves for its user: the table, the summary, the plots and the worst run.

``runs.parquet`` (one row per run, pyarrow), ``summary.json`` / ``summary.md`` (pass rate with its
Wilson 95 % interval, percentiles of every figure, the correlation of failing with each drawn
parameter), ``histograms.png``, ``worst_runs.png`` (the 5 worst runs' tracking errors, run again in
the compiled loop), ``sensitivity.png`` (max |e| against the parameters failing correlates with
most) and ``worst/``: the worst run's plant as a robot file and its motion, which ``hinfgen
simulate`` replays (the command is in summary.md and ``worst/replay.txt``).
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

from ..robot.motion import motion_text
from ..sim.perturb import draw
from ..util.outdir import write_file
from .experiment import Experiment, simulate_draw

FIGURES = ("max_error", "final_error", "max_torque_ratio", "saturation_time")
FIGURE_TITLES = {
    "max_error": "max |e| (rad)",
    "final_error": "|e| at the end (rad)",
    "max_torque_ratio": "max |τ| / limit",
    "saturation_time": "saturation time (s)",
}
PERCENTILES = (5, 50, 95, 99)
NOT_PARAMETERS = ("index", "noise_seed", *FIGURES, "stopped_at", "worst_joint", "diverged", "passed")


def wilson(passed: int, runs: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % for the default z)."""
    if runs == 0:
        return (0.0, 1.0)
    p = passed / runs
    centre = (p + z * z / (2 * runs)) / (1 + z * z / runs)
    half = z / (1 + z * z / runs) * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs))
    return (max(0.0, centre - half), min(1.0, centre + half))


def table(rows: list[dict]) -> dict[str, np.ndarray]:
    rows = sorted(rows, key=lambda r: r["index"])
    return {key: np.array([r[key] if r[key] is not None else np.nan for r in rows]) for key in rows[0]}


def severity(columns: dict) -> np.ndarray:
    """Sort key of the worst runs: diverged first, then failed, then the largest max |e|."""
    return (
        columns["diverged"].astype(float) * 1e6
        + (~columns["passed"].astype(bool)).astype(float) * 1e3
        + np.nan_to_num(columns["max_error"], nan=1e3)
    )


def correlations(columns: dict) -> dict[str, float]:
    """Pearson correlation of failing (1) with each drawn parameter that varies (point-biserial)."""
    failed = (~columns["passed"].astype(bool)).astype(float)
    out = {}
    for key, values in columns.items():
        if key in NOT_PARAMETERS or np.std(values) == 0 or np.std(failed) == 0:
            continue
        out[key] = float(np.corrcoef(values.astype(float), failed)[0, 1])
    return dict(sorted(out.items(), key=lambda kv: -abs(kv[1])))


def summary(columns: dict, wall_time: float, compute_time: float, workers: int, record: dict) -> dict:
    runs = len(columns["index"])
    passed = int(np.count_nonzero(columns["passed"]))
    percentiles = {}
    for key in FIGURES:
        values = columns[key].astype(float)
        values = values[np.isfinite(values)]
        percentiles[key] = (
            {f"p{p}": float(np.percentile(values, p)) for p in PERCENTILES} | {"max": float(np.max(values))}
            if len(values)
            else {}
        )
    worst = int(columns["index"][int(np.argmax(severity(columns)))])
    return {
        "runs": runs,
        "passed": passed,
        "pass_rate": passed / runs if runs else 0.0,
        "pass_rate_ci": list(wilson(passed, runs)),
        "diverged": int(np.count_nonzero(columns["diverged"])),
        "wall_time": wall_time,
        "compute_time": compute_time,
        "workers": workers,
        "dask_share": max(0.0, 1 - compute_time / (wall_time * workers)) if wall_time > 0 and workers else None,
        "percentiles": percentiles,
        "failure_correlation": correlations(columns),
        "worst_run": worst,
        "campaign": record,
    }


def _atomic_bytes(path: Path, data: bytes) -> None:
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_parquet(path: Path, columns: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buffer = io.BytesIO()
    pq.write_table(pa.table({k: pa.array(v) for k, v in columns.items()}), buffer)
    _atomic_bytes(path, buffer.getvalue())


def read_parquet(path: Path) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    t = pq.read_table(path)
    return {name: t.column(name).to_numpy(zero_copy_only=False) for name in t.column_names}


def _markdown(s: dict, replay: str) -> str:
    c = s["campaign"]
    lo, hi = s["pass_rate_ci"]
    lines = [
        f"# Robustness campaign: {c['robot']}",
        "",
        f"{s['runs']} runs of the paper's experiment ({c['duration']:g} s at dt = {c['dt']:g} s), the "
        f"H∞ PID of Table 2 on the {c['reduction']} model, perturbations of `{c['perturbation_file']}` "
        f"(seed {c['perturbation']['seed']}).",
        "",
        f"- **pass rate {s['pass_rate'] * 100:.1f} %** ({s['passed']} of {s['runs']}; Wilson 95 % interval "
        f"{lo * 100:.1f}–{hi * 100:.1f} %); diverged: {s['diverged']}",
        f"- pass criteria: {c['perturbation']['pass']}, and no failure by `hinfgen simulate`'s criterion "
        "(non-finite or stopped, |e| beyond half a joint's range, |q̇| beyond twice its limit, leaving a range, "
        "saturated most of the run; the first three count as diverged)",
        f"- wall time {s['wall_time']:.1f} s on {s['workers']} workers"
        + (f"; Dask's share {s['dask_share'] * 100:.0f} %" if s["dask_share"] is not None else ""),
        "",
        "## Distribution",
        "",
        "| figure | " + " | ".join(f"p{p}" for p in PERCENTILES) + " | max |",
        "|---|" + "---:|" * (len(PERCENTILES) + 1),
    ]
    for key, values in s["percentiles"].items():
        if values:
            title = FIGURE_TITLES[key].replace("|", "\\|")
            lines.append(
                f"| {title} | "
                + " | ".join(f"{values[f'p{p}']:.4g}" for p in PERCENTILES)
                + f" | {values['max']:.4g} |"
            )
    lines += ["", "## What failing correlates with", ""]
    if s["failure_correlation"]:
        lines += ["| parameter | correlation with failing |", "|---|---:|"]
        lines += [f"| {k} | {v:+.3f} |" for k, v in list(s["failure_correlation"].items())[:10]]
    else:
        lines.append("(every run passed, or every run failed: no correlation to show)")
    lines += [
        "",
        f"## The worst run: {s['worst_run']}",
        "",
        "Replay it (the plant as a robot file, the same noise seed and delay):",
        "",
        "```",
        replay,
        "```",
        "",
        "Plots: histograms.png, worst_runs.png, sensitivity.png.",
        "",
    ]
    return "\n".join(lines)


def _plots(out: Path, experiment: Experiment, columns: dict, correlation: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(FIGURES), figsize=(4 * len(FIGURES), 3.2))
    for ax, key in zip(axes, FIGURES):
        values = columns[key].astype(float)
        values = values[np.isfinite(values)]
        ax.hist(values, bins=40, color="tab:blue")
        ax.set_xlabel(FIGURE_TITLES[key])
    axes[0].set_ylabel("runs")
    fig.tight_layout()
    fig.savefig(out / "histograms.png", dpi=110)
    plt.close(fig)

    order = np.argsort(-severity(columns), kind="stable")[:5]
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in order:
        k = int(columns["index"][i])
        _, run = simulate_draw(experiment, draw(experiment.perturbation, experiment.robot.ndof, k))
        rows = run.q.shape[0]
        e = np.max(np.abs(run.q - experiment.reference[:rows, : experiment.robot.ndof]), axis=1)
        ax.plot(np.arange(rows) * experiment.dt, e, label=f"run {k}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max over joints |e| (rad)")
    ax.set_title("the 5 worst runs")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "worst_runs.png", dpi=110)
    plt.close(fig)

    params = list(correlation)[:8] or [k for k in columns if k not in NOT_PARAMETERS and np.std(columns[k]) > 0][:8]
    fig, axes = plt.subplots(1, max(1, len(params)), figsize=(3 * max(1, len(params)), 3), squeeze=False)
    passed = columns["passed"].astype(bool)
    for ax, key in zip(axes[0], params):
        ax.scatter(columns[key][passed], columns["max_error"][passed], s=4, color="tab:green", label="passed")
        ax.scatter(columns[key][~passed], columns["max_error"][~passed], s=4, color="tab:red", label="failed")
        ax.set_xlabel(key)
        ax.set_yscale("log")
    axes[0][0].set_ylabel("max |e| (rad)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "sensitivity.png", dpi=110)
    plt.close(fig)


def worst_robot_yaml(source_text: str, source_name: str, plant) -> str:
    """The plant of a run as a robot file: the nominal file with every link's mass, com, inertia and
    friction replaced (the payload is part of the last link), model_reduction full."""
    from ..ident.identfile import _to_dh_frame

    data = yaml.safe_load(source_text)
    data.pop("payload", None)
    data["model_reduction"] = "full"
    for link, joint in zip(data["links"], plant.joints):
        com, inertia = _to_dh_frame(link, data.get("convention"), joint.com, joint.inertia)
        link["mass"] = float(joint.mass)
        link["com"] = [float(v) for v in com]
        link["inertia"] = [[float(v) for v in row] for row in (inertia + inertia.T) / 2]
        f = joint.friction
        friction = dict(link.get("friction") or {})
        friction.update(
            {
                "viscous": float(f.viscous),
                "coulomb": [float(f.coulomb[0]), float(f.coulomb[1])],
                "dead_zone": float(f.dead_zone),
            }
        )
        if f.static is not None:
            friction["static"] = float(f.static)
        link["friction"] = friction
    header = f"# The plant of the worst run of a hinfgen campaign, from the robot file {source_name}.\n"
    return header + yaml.safe_dump(data, sort_keys=False, width=110)


def motion_yaml(experiment: Experiment) -> str:
    """The campaign's motion in the motion-file format (waypoints; rest to rest, quintic)."""
    return motion_text(dataclasses.replace(experiment.motion, duration=float(experiment.duration)))


def replay_command(record: dict, row: dict, noise: float, out: Path) -> str:
    """The ``hinfgen simulate`` command that replays ``row``'s run (its plant in ``out/worst/robot.yaml``)."""
    reduction = f" --reduction {record['reduction']}"
    parts = [
        f"hinfgen simulate {record['robot']}{reduction} --paper --plant-robot {out / 'worst' / 'robot.yaml'}",
        f"--time {record['duration']:g} --dt {record['dt']:g}",
    ]
    if record["perturbation"]["motion"] != "paper":
        parts.append(f"--motion {out / 'worst' / 'motion.yaml'}")
    if noise > 0:
        parts.append(f"--noise {noise!r} --seed {int(row['noise_seed'])}")
    if int(row["delay"]):
        parts.append(f"--measurement-delay {int(row['delay'])}")
    return " ".join(parts)


def write_results(
    out: Path,
    experiment: Experiment,
    rows: list[dict],
    record: dict,
    *,
    wall_time: float,
    compute_time: float,
    workers: int,
    source_text: str,
    source_name: str,
    plots: bool = True,
) -> dict:
    columns = table(rows)
    s = summary(columns, wall_time, compute_time, workers, record)
    worst = next(r for r in rows if r["index"] == s["worst_run"])
    replay = replay_command(record, worst, experiment.perturbation.encoder_noise, out)
    plant, _ = simulate_draw(experiment, draw(experiment.perturbation, experiment.robot.ndof, s["worst_run"]))
    (out / "worst").mkdir(exist_ok=True)
    write_file(out / "worst" / "robot.yaml", worst_robot_yaml(source_text, source_name, plant))
    write_file(out / "worst" / "motion.yaml", motion_yaml(experiment))
    write_file(out / "worst" / "run.json", json.dumps(worst, indent=2) + "\n")
    write_file(out / "worst" / "replay.txt", f"# from {out}/ (the worst run, {s['worst_run']})\n{replay}\n")
    write_parquet(out / "runs.parquet", columns)
    if plots:
        _plots(out, experiment, columns, s["failure_correlation"])
    write_file(out / "summary.json", json.dumps(s, indent=2) + "\n")
    write_file(out / "summary.md", _markdown(s, replay))
    return s
