"""``bench/results.md``: the benchmark's figures against the goals of the design card, as Markdown and JSON."""

from __future__ import annotations

import json
from pathlib import Path

from ..util import outdir

GOALS = {"law_vs_rnea": 0.15, "step_vs_law": 1.2, "step_ops": 700, "generate_6dof_s": 1.0, "generate_7dof_s": 2.0}


TIMED = (
    "control_law",
    "step",
    "pin_crba_route",
    "pin_rnea2_route",
    "pin_rnea",
    "pin_crba",
    "pin_coriolis",
    "pin_gravity",
)


LABELS = {
    "control_law": "hinfgen `<p>_control_law`",
    "step": "hinfgen `<p>_step`",
    "pin_crba_route": "Pinocchio (a) crba + computeCoriolisMatrix + gravity, then the law",
    "pin_rnea2_route": "Pinocchio (b) two rnea passes (the cheapest correct route)",
    "pin_rnea": "Pinocchio one `rnea` (the unit)",
    "pin_crba": "Pinocchio `crba` alone",
    "pin_coriolis": "Pinocchio `computeCoriolisMatrix` alone",
    "pin_gravity": "Pinocchio `computeGeneralizedGravity` alone",
}


def goals(results: dict) -> list[dict]:
    """The goals of the benchmark issue, measured (PUMA 560 for the per-call ones)."""
    out = []
    by_name = {r["robot"]: r for r in results["robots"]}
    puma = by_name.get("puma560")
    if puma is not None:
        times = puma["times"]
        law = times.get("control_law", {}).get("median_ns")
        rnea = times.get("pin_rnea", {}).get("median_ns")
        step = times.get("step", {}).get("median_ns")
        out.append(
            _goal(
                "PUMA 560 `<p>_control_law` / one Pinocchio `rnea`",
                law / rnea if law and rnea else None,
                GOALS["law_vs_rnea"],
                "x",
            )
        )
        out.append(
            _goal(
                "PUMA 560 `<p>_step` / `<p>_control_law`",
                step / law if step and law else None,
                GOALS["step_vs_law"],
                "x",
            )
        )
        out.append(_goal("PUMA 560 op count of the emitted step", puma["ops"]["step"]["total"], GOALS["step_ops"], ""))
    for entry in results["robots"]:
        limit = {6: GOALS["generate_6dof_s"], 7: GOALS["generate_7dof_s"]}.get(entry["ndof"])
        if limit is not None and entry["seconds"]["hinfgen_generate_cli"] is not None:
            seconds = entry["seconds"]
            out.append(
                _goal(
                    f"`hinfgen generate {entry['robot']}` ({entry['ndof']}-DOF, whole command, wall; "
                    f"CPU {seconds['hinfgen_generate_cli_cpu']:.2f} s, of which start-up "
                    f"{seconds['hinfgen_startup_cli_cpu']:.2f} s)",
                    seconds["hinfgen_generate_cli"],
                    limit,
                    " s",
                )
            )
    return out


def _goal(what: str, value, limit, unit: str) -> dict:
    met = value is not None and value <= limit
    return {
        "goal": what,
        "value": value,
        "limit": limit,
        "unit": unit,
        "met": met,
        "factor": value / limit if value is not None else None,
    }


def _fmt_ns(entry: dict | None, with_ratio: bool) -> str:
    if not entry:
        return "–"
    text = f"{entry['median_ns']:.0f} ({entry['p10_ns']:.0f}–{entry['p90_ns']:.0f})"
    if with_ratio and entry.get("median_vs_rnea") is not None:
        text += f" · {entry['median_vs_rnea']:.2f}×"
    return text


def _fmt_s(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, str):
        return value
    return f"{value:.3f}" if value < 10 else f"{value:.1f}"


def _fmt_value(value, unit: str) -> str:
    if value is None:
        return "–"
    if isinstance(value, int):
        return f"{value}{unit}"
    return f"{value:.3g}{unit}"


def markdown(results: dict) -> str:
    robots = results["robots"]
    head = "| | " + " | ".join(f"{r['robot']} ({r['ndof']}-DOF)" for r in robots) + " |"
    rule = "|---|" + "---|" * len(robots)
    pin = results.get("pinocchio")
    lines = [
        f"# hinfgen benchmark ({results['date']})",
        "",
        f"Machine: {results['machine']['cpu']}, {results['machine']['cores']} cores, "
        f"{results['machine']['platform']}; load average at start "
        f"{_loads(results['machine'].get('load_average_start'))}, at end "
        f"{_loads(results['machine'].get('load_average_end'))}.",
        f"Our C: `{results['machine']['cc']}`, `{results['cflags']}`; design {results['design']}; double.",
    ]
    if pin:
        lines.append(
            f"Pinocchio {pin['version']} ({pin['build']}), Eigen headers {pin['eigen']}, "
            f"`{results['machine']['cxx']}`, `{pin['cxxflags']}`."
        )
    else:
        lines.append(f"Pinocchio baselines: {results.get('pinocchio_skipped')}.")
    m = results["method"]
    lines += [
        f"Method: {m['states']} stored random states; each function is called once per state in a batch, "
        f"{m['batches']} batches per function (after {m['warmup']} warm-up batches), taken in {m['rounds']} "
        f"interleaved rounds, in one process pinned to CPU {m['cpu']}; figures are ns per call, median "
        "(p10–p90) · ratio of the median to one Pinocchio `rnea` of the same run.",
        "",
        "## Time per call",
        "",
        head,
        rule,
    ]
    for key in TIMED:
        if any(key in r["times"] for r in robots):
            lines.append(f"| {LABELS[key]} | " + " | ".join(_fmt_ns(r["times"].get(key), True) for r in robots) + " |")
    shares = [
        f"{r['robot']} {r['saturated_state_share']:.0%}" for r in robots if r.get("saturated_state_share") is not None
    ]
    if shares:
        lines += [
            "",
            "Stored states at which the torque exceeds a limit (there the step's saturation and "
            "conditional-integration branches run): " + ", ".join(shares) + ".",
        ]
    lines += ["", "## Code", "", head, rule]
    for name, label in (("law", "ops `<p>_control_law`"), ("step", "ops `<p>_step`")):
        lines.append(
            f"| {label} (add/sub, mul, div, calls) | "
            + " | ".join(
                f"{r['ops'][name]['total']} ({r['ops'][name]['adds']}, {r['ops'][name]['multiplies']}, "
                f"{r['ops'][name]['divisions']}, {r['ops'][name]['calls']})"
                for r in robots
            )
            + " |"
        )
    for arch, label in (("x86_64", "x86-64"), ("ppc750", "PowerPC 750")):
        for key, what in (
            ("control_law", "`<p>_control_law`"),
            ("step", "`<p>_step` alone"),
            ("step_and_callees", "`<p>_step` + everything it calls"),
            ("object_text", "whole object, text (incl. constants)"),
        ):
            cells = []
            for r in robots:
                sizes = r["object_bytes"].get(arch)
                cells.append("–" if not sizes or sizes.get(key) is None else f"{sizes[key]}")
            lines.append(f"| {label} bytes: {what} | " + " | ".join(cells) + " |")
    lines += ["", "## Derivation, generation, compilation (seconds)", "", head, rule]
    for key, label in (
        ("casadi_derive", "CasADi derivation of M, C, G (`derive(robot, 'casadi')`)"),
        ("sympy_derive", "SymPy derivation of M, C, G (derive only, no lambdify)"),
        ("render", "`codegen.render` (graphs + C text, in process)"),
        ("gcc_O2_compile", "`cc -O2 -c <p>_hinf.c` (x86-64)"),
        ("ppc750_O2_compile", "`powerpc-linux-gnu-gcc -mcpu=750 -O2 -c`"),
        ("hinfgen_generate_cli", "`hinfgen generate` (whole command, wall, median)"),
        ("hinfgen_generate_cli_cpu", "`hinfgen generate` (whole command, CPU user + sys)"),
        ("hinfgen_startup_cli", "of which start-up: `hinfgen --version` (wall)"),
        ("hinfgen_startup_cli_cpu", "`hinfgen --version` (CPU user + sys)"),
    ):
        lines.append(f"| {label} | " + " | ".join(_fmt_s(r["seconds"].get(key)) for r in robots) + " |")
    lines += ["", "## Checks (worst relative difference, max(1, |x|) scale)", "", head, rule]
    keys = sorted({k for r in robots for k in r["check"] if k != "tolerance"})
    for key in keys:
        lines.append(
            f"| {key} | " + " | ".join(f"{r['check'][key]:.1e}" if key in r["check"] else "–" for r in robots) + " |"
        )
    if results.get("goals"):
        lines += ["", "## Goals", "", "| goal | measured | goal | status |", "|---|---|---|---|"]
        for g in results["goals"]:
            status = (
                "met" if g["met"] else (f"not met ({g['factor']:.2f}× the goal)" if g["factor"] else "not measured")
            )
            lines.append(
                f"| {g['goal']} | {_fmt_value(g['value'], g['unit'])} | ≤ {g['limit']}{g['unit']} | {status} |"
            )
    lines += ["", "See bench/README.md for how to read these figures and how to scale them to another CPU.", ""]
    return "\n".join(lines)


def _loads(values) -> str:
    return ", ".join(f"{v:.2f}" for v in values) if values else "n/a"


def write(results: dict, out: Path) -> None:
    outdir.write_files(
        out, {"results.json": json.dumps(results, indent=2, sort_keys=True) + "\n", "results.md": markdown(results)}
    )
