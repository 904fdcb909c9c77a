"""The Cortex-M execution budget of the generated step (``hinfgen bench --target``, ``make bench``).

For each robot, with the Table 2 design, the controller is generated for the core and measured by
:func:`hinfgen.targets.budget.measure` under QEMU: instructions of ``<p>_control_law``, of
``<p>_step`` without and with every joint saturated and of one ``<p>_sincos``, a cycle estimate at
the core's typical clock as a share of a 1 ms period, the worst-case stack of ``<p>_step`` and
``<p>_rt_cycle``, and the code and constants. ``python -m hinfgen.bench.cortexm`` (``make bench``)
writes ``bench/cortexm.md`` and ``bench/cortexm.json`` for rm10, puma560 and the 7-DOF arm.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from ..codegen import render as codegen
from ..codegen.spec import ControllerSpec, Precision, Target
from ..robot.robotfile import load_robot
from ..targets import budget, cortexm
from .config import DEFAULT_ROBOTS, ROOT, TABLE2

#: (core, precision) of the table: the M7 in both precisions, the M4F in float (its only one).
BUILDS: tuple[tuple[Target, Precision], ...] = (
    ("cortex-m7", "double"),
    ("cortex-m7", "float"),
    ("cortex-m4f", "float"),
)
#: The goal of the step on these builds (instructions).
GOAL = 2000


def measure(robot_name: str, target: Target, precision: Precision, base=None, tip=None) -> tuple[str, budget.Budget]:
    from ..design.closed_form import particular_design

    robot = load_robot(robot_name, base=base, tip=tip)
    core = cortexm.core(target)
    spec = ControllerSpec(robot, particular_design(robot.ndof, *TABLE2), precision=precision, target=target)
    with tempfile.TemporaryDirectory(prefix="hinfgen-bench-cortexm-") as tmp:
        directory = codegen.write(codegen.render(spec), Path(tmp) / robot.name)
        return robot.name, budget.measure(directory, robot.name, core, precision)


def rows(results: list[tuple[str, budget.Budget]]) -> list[str]:
    header = (
        "robot",
        "core",
        "precision",
        "law",
        "step",
        "saturated step",
        "sin/cos",
        "step share of 1 ms",
        "stack step / rt_cycle",
        "code / constants",
    )
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, b in results:
        sincos = (
            (
                f"{b.sincos_calls} x {b.sincos} = {b.sincos_calls * b.sincos} ({b.sincos_calls * b.sincos / b.law:.0%}"
                " of the law)"
            )
            if b.sincos
            else "none"
        )
        out.append(
            f"| {name} | {b.core} @ {b.clock_hz / 1e6:g} MHz | {b.precision} | {b.law} | {b.step} | "
            f"{b.step_saturated} ({b.saturated_joints} joints) | {sincos} | {b.share(b.step):.2%} "
            f"({b.share(b.step_saturated):.2%} saturated) | {b.stack_step} / {b.stack_rt_cycle} B | "
            f"{b.code_step} / {b.constants} B |"
        )
    return out


def markdown(results: list[tuple[str, budget.Budget]]) -> str:
    first = results[0][1]
    lines = [
        "# The generated step on Cortex-M cores (QEMU instruction counts)",
        "",
        "`make bench` (`python -m hinfgen.bench.cortexm`); one robot: `hinfgen bench rm10 --target cortex-m4f "
        "--precision float`. Table 2 design, dt = 1 ms. Instructions counted by hinfgen's QEMU plugin "
        "(`hinfgen/targets/insncount.c`; checked on a loop of 2 n + 3 instructions each run), "
        f"{first.compiler} `{' '.join(f for f in first.flags if not f.startswith(('-W', '-pedantic')))}` "
        "(the M4F's flags on its rows).",
        f"Cycles estimated at {budget.CYCLES_PER_INSTRUCTION:g} per instruction (no flash wait states; "
        "QEMU does not model cycles), at the clock shown; the share is of a 1 ms period. "
        f"Goal: the RM-10 step at most {GOAL} instructions on the M4F in float and the M7 in double.",
        "Stack: worst case from `-fstack-usage` along the call graph, including newlib's sin/cos reduction "
        "of an angle beyond the table's range; rt_cycle with the example's SIL board. Code: `<p>_step` with "
        "its callees.",
        "",
    ]
    return "\n".join(lines + rows(results)) + "\n"


def main() -> int:
    results = []
    for robot in DEFAULT_ROBOTS:
        for target, precision in BUILDS:
            print(f"bench cortexm: {Path(robot).stem} on the {target} in {precision} ...", file=sys.stderr, flush=True)
            results.append(measure(robot, target, precision))
    out = ROOT / "bench"
    (out / "cortexm.md").write_text(markdown(results))
    (out / "cortexm.json").write_text(
        json.dumps([{"robot": n, **b.to_dict()} for n, b in results], indent=1, sort_keys=True) + "\n"
    )
    print(f"wrote {out / 'cortexm.md'} and cortexm.json", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
