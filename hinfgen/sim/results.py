"""Writing a simulation to disk: summary.md / summary.json, data.csv and the figures, atomically.

The output directory is built in a temporary directory beside the
destination and renamed into place when complete (as ``codegen.write``
does). A directory is only ever replaced when it carries the marker file
:data:`MARKER` that this module writes; anything else is refused.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..util import outdir
from . import section5
from .experiment import Simulation
from .metrics import law_metrics
from .plant_mujoco import mujoco_friction
from .scenario import LAW_TITLES

MARKER = ".hinfgen-simulate"
CSV_NAME = "data.csv"
CSV_FORMAT = "%.12g"


def csv_header(n: int) -> list[str]:
    """``time, law, q1..qn, qr1..qrn, e1..en, ed1..edn, tau1..taun``."""
    cols = ["time", "law"]
    for name in ("q", "qr", "e", "ed", "tau"):
        cols += [f"{name}{i + 1}" for i in range(n)]
    return cols


def csv_text(sim: Simulation) -> str:
    """Every sample of every law, one row each (``tau`` is the torque applied from that sample on)."""
    n = sim.robot.ndof
    out = io.StringIO()
    out.write(",".join(csv_header(n)) + "\n")
    for law, run in sim.runs.items():
        block = np.column_stack([run.t, run.q, run.qr, run.e, run.ed, run.tau])
        lines = io.StringIO()
        np.savetxt(lines, block, fmt=CSV_FORMAT, delimiter=",")
        for line in lines.getvalue().splitlines():
            time_text, rest = line.split(",", 1)
            out.write(f"{time_text},{law},{rest}\n")
    return out.getvalue()


def read_csv(path) -> dict:
    """``law -> {column -> array}`` from a ``data.csv`` (for checks and notebooks)."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    rows: dict[str, list] = {}
    for line in lines[1:]:
        fields = line.split(",")
        rows.setdefault(fields[1], []).append([float(v) for i, v in enumerate(fields) if i != 1])
    names = [h for h in header if h != "law"]
    return {law: {name: np.array(values)[:, i] for i, name in enumerate(names)} for law, values in rows.items()}


def summary_data(sim: Simulation) -> dict:
    """The content of summary.json (plain, deterministic apart from timings)."""
    laws = {}
    for law, run in sim.runs.items():
        laws[law] = {
            "title": LAW_TITLES.get(law, law),
            "design": run.design.to_dict(),  # a Design or a ComputedTorqueDesign
            "spec_digest": run.digest,
            "metrics": law_metrics(run),
        }
        for key in (
            "certificate",
            "Q",
            "R",
            "Cbar",
            "Q_solved",
            "solver",
            "T1",
            "T2",
            "T3",
            "S",
            "Y",
            "Z",
            "Zp",
            "P22",
        ):
            (laws[law]["design"] or {}).pop(key, None)
    return {
        "hinfgen_version": __version__,
        "robot": {
            "name": sim.robot.name,
            "ndof": sim.robot.ndof,
            "model_reduction": sim.robot.model_reduction,
            "digest": sim.robot.digest(),
            "plant_masses": list(sim.plant.masses),
            "torque_limits": None if sim.robot.torque_limits is None else sim.robot.torque_limits.tolist(),
        },
        "controller_model_reduction": sim.robot.model_reduction,
        "plant_friction": None if sim.scenario.friction is None else sim.scenario.friction.to_dict(),
        "plant_friction_notes": plant_friction_notes(sim.scenario),
        "section5": section5_claims(sim),
        "scenario": sim.scenario.to_dict(),
        "laws": laws,
        "law_order": list(sim.runs),
        "predictions": sim.predictions(),
        "failed": sim.failed,
        "verdict": {law: None if run.verdict is None else run.verdict.to_dict() for law, run in sim.runs.items()},
        "warnings": list(sim.warnings),
        "wall_time": sim.wall_time,
    }


def plant_friction_notes(scenario) -> list[str]:
    """What the plant leaves out of the scenario's friction (MuJoCo: ``plant_mujoco.mujoco_friction``)."""
    if scenario.plant != "mujoco" or scenario.friction is None:
        return []
    return list(mujoco_friction(scenario.friction, scenario.friction.n).notes)


def section5_claims(sim: Simulation) -> dict | None:
    """``section5.claims`` of the H∞ PID run of a ``--paper`` simulation (None otherwise)."""
    s = sim.scenario
    if not s.paper or "pid" not in sim.runs or s.friction is None:
        return None
    return section5.claims(sim.runs["pid"], s, s.friction)


def section5_lines(sim: Simulation) -> list[str]:
    """The "Section 5, claim by claim" section of summary.md (none unless ``--paper``)."""
    claims = section5_claims(sim)
    return [] if claims is None else section5.markdown(claims, float(sim.runs["pid"].t[-1]))


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, str):
        return v
    return f"{v:.3g}"


#: How the summary names each plant back end.
PLANT_NAMES = {
    "casadi": "CasADi back end",
    "reference": "NumPy reference back end",
    "mujoco": "MuJoCo back end, an independent engine",
}


def _scenario_lines(sim: Simulation) -> list[str]:
    s = sim.scenario
    q0, qf = s.reference_postures(sim.robot.ndof)
    reference = (
        f"- reference: {s.motion_text}; {s.duration:g} s in all"
        if s.motion_text
        else f"- reference: quintic from {np.round(q0, 4).tolist()} to {np.round(qf, 4).tolist()} in "
        f"{s.transition:g} s, then held; {s.duration:g} s in all"
    )
    lines = [
        reference,
        f"- controller: generated C (`{sim.robot.name}_step`, {s.precision}) on the {sim.robot.model_reduction} "
        f"model, zero-order hold at dt = {s.dt:g} s"
        + (", one-sample computation delay" if s.delay else "")
        + (
            ""
            if s.compensation is None
            else f", friction compensation F = {s.compensation.fraction:g} (feed-forward from the reference velocity)"
        ),
        f"- plant: true dynamics ({PLANT_NAMES.get(s.plant, s.plant)}), RK4 with "
        f"{next(iter(sim.runs.values())).substeps if sim.runs else s.substeps} sub-steps per sample",
    ]
    extras = []
    if s.payload:
        extras.append(f"payload {s.payload:g} kg at the flange (offset {list(s.payload_offset)} m)")
    if s.mismatch:
        extras.append(f"plant link masses and inertias x {1 + s.mismatch:g}")
    if s.friction is not None:
        extras.append(
            s.friction.describe()
            + (
                "; in MuJoCo: damping, frictionloss at the mean Coulomb level and a bias torque for its asymmetry"
                if s.plant == "mujoco"
                else ""
            )
        )
    if s.noise or s.velocity_noise:
        extras.append(f"measurement noise σq = {s.noise:g} rad, σq̇ = {s.velocity_noise:g} rad/s (seed {s.seed})")
    if s.quantize:
        extras.append("encoder quantisation of q")
    if s.initial_error is not None:
        extras.append(f"initial error {list(s.initial_error)} rad")
    if s.external is not None:
        extras.append("extra joint torque d_τ(t)")
    lines.append("- disturbances: " + ("; ".join(extras) if extras else "none (nominal model)"))
    lines += [f"- plant friction note: {note}" for note in plant_friction_notes(s)]
    return lines


def verdict_lines(sim: Simulation) -> list[str]:
    """The verdict of every law's run (``verdict.judge``): PASS, or FAILED and why."""
    out = ["## Verdict", ""]
    for law, run in sim.runs.items():
        title = LAW_TITLES.get(law, law)
        if run.verdict is None or not run.verdict.failed:
            out.append(f"- {title}: PASS (bounded error, within the joint ranges, not saturated most of the run)")
        else:
            f, at = run.verdict.failure, run.verdict.diverged_at
            out.append(
                f"- {title}: **FAILED** ({f.reason}): {f.message}"
                + ("" if at is None else f"; diverged at t = {at:.4g} s")
            )
    out += [
        "",
        "A run fails when |e_i| exceeds half of joint i's range (at most pi rad or 1 m), |qd_i| "
        "twice its velocity limit, q_i leaves its range, the state becomes non-finite, or a joint saturates in "
        "more than half of the samples (`hinfgen/sim/verdict.py`).",
        "",
    ]
    return out


def summary_markdown(sim: Simulation) -> str:
    n = sim.robot.ndof
    metrics = sim.metrics()
    out = [
        f"# Closed-loop simulation: {sim.robot.name}",
        "",
        f"hinfgen {__version__}; laws: {', '.join(LAW_TITLES.get(k, k) for k in sim.runs)}.",
        "",
    ]
    out += _scenario_lines(sim) + [""]
    out += verdict_lines(sim)
    if sim.warnings:
        out += ["**Warnings**", ""] + [f"- {w}" for w in sim.warnings] + [""]
    out += [
        "## Comparison (worst joint)",
        "",
        "| law | max \\|e\\| (rad) | RMS e (rad) | \\|e(end)\\| (rad) | max \\|ė\\| (rad/s) | time saturated (s) "
        "| faults | overruns | dt limit (s) | wall time (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for law, m in metrics.items():
        out.append(
            f"| {LAW_TITLES.get(law, law)} | {_fmt(max(m['max_abs_e']))} | {_fmt(max(m['rms_e']))} | "
            f"{_fmt(max(abs(v) for v in m['final_e']))} | {_fmt(max(m['max_abs_ed']))} | "
            f"{_fmt(m['saturation_time_any'])} | {m['faults']} | {m['overruns']} | {_fmt(m['dt_limit'])} | "
            f"{m['wall_time']:.1f} |"
        )
    out.append("")
    limits = sim.robot.torque_limits
    for law, m in metrics.items():
        run = sim.runs[law]
        out += [f"## {LAW_TITLES.get(law, law)}", ""]
        if m["failure"] is not None:
            out += [
                f"FAILED ({m['failure']['reason']}): {m['failure']['message']}"
                + ("" if m["diverged_at"] is None else f"; diverged at t = {m['diverged_at']:.4g} s")
                + ".",
                "",
            ]
        out += [
            "| joint | max \\|e\\| | RMS e | e(end) | max \\|ė\\| | RMS ė | peak \\|τ\\| | τ limit | saturated (s) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for i in range(n):
            out.append(
                f"| {i + 1} | {_fmt(m['max_abs_e'][i])} | {_fmt(m['rms_e'][i])} | {_fmt(m['final_e'][i])} | "
                f"{_fmt(m['max_abs_ed'][i])} | {_fmt(m['rms_ed'][i])} | {_fmt(m['peak_tau'][i])} | "
                f"{_fmt(None if limits is None else float(limits[i]))} | {_fmt(m['saturation_time'][i])} |"
            )
        out += [
            "",
            f"Faults: {m['faults']}"
            + (f" (first at {m['first_fault']:.4g} s)" if m["first_fault"] else "")
            + f". Host `{sim.robot.name}_step` time: mean {m['step_time_mean'] * 1e6:.1f} µs, max "
            f"{m['step_time_max'] * 1e6:.1f} µs, {m['overruns']} calls longer than dt (host timing, "
            "includes the Python call). "
            f"Spec {run.digest[:16] or '–'}.",
            "",
        ]
    out += section5_lines(sim)
    pred = sim.predictions()
    if pred is not None:
        out += [
            "## Steady state under the gravity disturbance (docs/theory.md §7)",
            "",
            f"d_τ = G_nominal − G_plant at the final posture: {np.round(pred['d_tau'], 6).tolist()} N m.",
            "",
            "| law | predicted e_ss (rad) | simulated e(end) (rad) |",
            "|---|---|---|",
        ]
        for law, e in pred["e_ss"].items():
            out.append(
                f"| {LAW_TITLES.get(law, law)} | {'–' if e is None else [float(f'{v:.4g}') for v in e]} | "
                f"{[float(f'{v:.4g}') for v in metrics[law]['final_e']]} |"
            )
        out += ["", "H∞ PD: e_ss = w_u² (w1/w2) d_τ; laws with integral action: 0.", ""]
    out += [
        "## Files",
        "",
        "- position_errors.png, speed_errors.png, torques.png: the paper's figures 2-4",
        f"- {CSV_NAME}: every sample ({', '.join(csv_header(n)[:2])}, q, qr, e, ed, tau per joint)",
        "- summary.json: these numbers, the scenario and the designs",
        "",
    ]
    return "\n".join(out)


def check_destination(out) -> None:
    """Refuse an output directory that ``hinfgen simulate`` did not write."""
    outdir.check_destination(Path(out), MARKER, "hinfgen simulate")


def write_results(sim: Simulation, out, *, plots: bool = True) -> Path:
    """Write summary.md, summary.json, data.csv and (``plots``) the three PNGs into ``out`` atomically."""

    def fill(staging: Path) -> None:
        files = {
            "summary.md": summary_markdown(sim),
            "summary.json": json.dumps(summary_data(sim), indent=1, sort_keys=True) + "\n",
            CSV_NAME: csv_text(sim),
        }
        for name, text in files.items():
            (staging / name).write_text(text)
        names = sorted(files)
        if plots:
            from .plots import save_figures

            names += [p.name for p in save_figures(sim, staging)]
        (staging / MARKER).write_text(f"hinfgen simulate {__version__}\n" + "\n".join(sorted(names)) + "\n")

    return outdir.replace_directory(out, MARKER, "hinfgen simulate", fill)
