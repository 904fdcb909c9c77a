"""The operation counts the generated header states are those of the emitted C, and the README's.

The count here reads the C text of ``<p>_control_law`` and ``<p>_integral_gain`` statement by
statement (binary operators, unary minus, calls of the math macros and of ``<p>_sincos``),
independently of the printer's own count (``codegen/cprinter.py``), and compares it with the
figures in the header's comment. README, "What it measures": the RM-10's control law takes 417
operations, the PUMA 560's (with its drives' armature) 441; the goal for both is at most 450.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design.closed_form import particular_design
from hinfgen.robot.robotfile import load_robot

#: README, "What it measures": operations of each built-in 6-DOF arm's control law.
README_LAW_OPS = {"rm10": 417, "puma560": 441}

#: The goal for every built-in 6-DOF arm's control law.
LAW_OPS_GOAL = 450

ASSIGNMENT = re.compile(r"^(\w+(?:\[\d+\])?) = (.*);$")
OPERAND = r"(?:\(-\w+_LIT\([^()]*\)\)|\w+_LIT\([^()]*\)|\w+\[\d+\]|\w+)"
BINARY = re.compile(rf"^{OPERAND} ([-+*/]) {OPERAND}$")
UNARY = re.compile(rf"^-{OPERAND}$")
CALL = re.compile(rf"^\w+_(SIN|COS|SQRT|FABS)\({OPERAND}\)$")
COPY = re.compile(rf"^{OPERAND}$")
SINCOS = re.compile(r"^\w+_sincos\(\w+\[\d+\], &sin_\w+, &cos_\w+\);$")
KIND = {"+": "adds", "-": "adds", "*": "multiplies", "/": "divisions"}


def function_body(source: str, name: str) -> list[str]:
    """The statements of the C function ``name`` (its definition, not its prototype)."""
    start = re.search(rf"^void {name}\([^;{{]*\)\s*\{{", source, re.M)
    assert start, f"no definition of {name}"
    end = source.index("\n}\n", start.end())
    return [line.strip() for line in source[start.end():end].splitlines() if line.strip()]


def count_c(statements: list[str]) -> dict[str, int]:
    """Operations of straight-line C: every statement must be one the printer is allowed to emit."""
    counts = {"adds": 0, "multiplies": 0, "divisions": 0, "calls": 0}
    for line in statements:
        if line.startswith(("double ", "float ", "(void)")) or re.match(r"^\w+_real ", line):
            continue
        if SINCOS.match(line):
            counts["calls"] += 1
            continue
        match = ASSIGNMENT.match(line)
        assert match, f"unexpected statement {line!r}"
        rhs = match.group(2)
        if binary := BINARY.match(rhs):
            counts[KIND[binary.group(1)]] += 1
        elif UNARY.match(rhs):
            counts["adds"] += 1
        elif CALL.match(rhs):
            counts["calls"] += 1
        else:
            assert COPY.match(rhs), f"unexpected expression {rhs!r}"
    return counts


def stated(header: str, prefix: str, function: str) -> dict[str, int]:
    """The figures of the header's comment for ``function``."""
    if function == "control_law":
        pattern = rf"per {prefix}_control_law: (\d+) \((\d+) add/sub, (\d+) mul, (\d+) div, (\d+) calls\)"
    else:
        pattern = rf"one {prefix}_integral_gain, (\d+) \((\d+) add/sub, (\d+) mul, (\d+) div, (\d+) calls\)"
    match = re.search(pattern, header)
    assert match, f"the header states no count for {function}"
    total, adds, multiplies, divisions, calls = map(int, match.groups())
    assert total == adds + multiplies + divisions + calls
    return {"adds": adds, "multiplies": multiplies, "divisions": divisions, "calls": calls}


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("opcount")
    out = {}
    for name in ("rm10", "puma560"):
        robot = load_robot(name)
        spec = ControllerSpec(robot, particular_design(robot.ndof, 0.5, 1.0, 3.0, 0.4))
        out[name] = codegen.write(codegen.render(spec), tmp / name)
    return out


@pytest.mark.parametrize("name", ["rm10", "puma560"])
@pytest.mark.parametrize("function", ["control_law", "integral_gain"])
def test_header_states_the_count_of_the_emitted_c(generated, name, function):
    header = (generated[name] / f"{name}_hinf.h").read_text()
    source = (generated[name] / f"{name}_hinf.c").read_text()
    assert count_c(function_body(source, f"{name}_{function}")) == stated(header, name, function)


@pytest.mark.parametrize("name", ["rm10", "puma560"])
def test_law_within_the_readme_figure(generated, name):
    source = (generated[name] / f"{name}_hinf.c").read_text()
    assert sum(count_c(function_body(source, f"{name}_control_law")).values()) <= README_LAW_OPS[name]


@pytest.mark.parametrize("name", ["rm10", "puma560"])
def test_law_within_the_goal(generated, name):
    source = (generated[name] / f"{name}_hinf.c").read_text()
    assert sum(count_c(function_body(source, f"{name}_control_law")).values()) <= LAW_OPS_GOAL


def test_counter_sees_every_operation():
    """The counter is not blind: a planted statement of each kind is counted, an unknown one fails."""
    counts = count_c(["w0 = q[0] - qr[0];", "w1 = (-P_LIT(0.5)) * w0;", "w1 = -w1;", "w2 = w1 / qd[1];",
                      "w2 = P_SQRT(w2);", "p_sincos(q[1], &sin_q1, &cos_q1);", "tau[0] = w2;"])
    assert counts == {"adds": 2, "multiplies": 1, "divisions": 1, "calls": 2}
    with pytest.raises(AssertionError):
        count_c(["w0 = w1 * w2 + w3;"])
