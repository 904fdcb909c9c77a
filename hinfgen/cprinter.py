"""Print a CasADi SX function as straight-line C89 statements, counting the operations.

CasADi's SX algorithm is already free of common subexpressions and reuses its
work slots; each slot becomes a local ``w<k>``. Inputs and constants are used
in place, never copied into a slot. Literals go through the ``<P>_LIT`` macro
and functions through ``<P>_SIN``-style macros, so that the precision is
chosen in one place (the generated header). The sine and cosine of an input
entry (a joint angle) are computed together, once, by the generated
``<p>_sincos`` (``sincos.py``) at the top of the body, into ``sin_q1``,
``cos_q1``, ...; each such pair counts as one call.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

BINARY = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
CALLS = {ca.OP_SIN: "SIN", ca.OP_COS: "COS", ca.OP_SQRT: "SQRT", ca.OP_FABS: "FABS"}
KIND = {ca.OP_ADD: "adds", ca.OP_SUB: "adds", ca.OP_NEG: "adds", ca.OP_MUL: "multiplies",
        ca.OP_SQ: "multiplies", ca.OP_TWICE: "adds", ca.OP_DIV: "divisions", ca.OP_INV: "divisions",
        ca.OP_SIN: "calls", ca.OP_COS: "calls", ca.OP_SQRT: "calls", ca.OP_FABS: "calls"}


@dataclasses.dataclass(frozen=True)
class OpCount:
    adds: int = 0
    multiplies: int = 0
    divisions: int = 0
    calls: int = 0

    @property
    def total(self) -> int:
        return self.adds + self.multiplies + self.divisions + self.calls

    def __add__(self, other: "OpCount") -> "OpCount":
        return OpCount(*(getattr(self, f.name) + getattr(other, f.name) for f in dataclasses.fields(self)))

    def __str__(self) -> str:
        return (f"{self.total} ({self.adds} add/sub, {self.multiplies} mul, "
                f"{self.divisions} div, {self.calls} calls)")


@dataclasses.dataclass(frozen=True)
class PrintedBody:
    """The statements of one function body and what they cost."""

    declarations: list[str]
    statements: list[str]
    ops: OpCount
    uses_sincos: bool = False


def literal(value: float, macro: str, precision: str = "double") -> str:
    """A C literal with all 17 significant digits (repr round-trips exactly).

    In float precision a value too small for a float (it would round to zero, and
    compilers reject such a literal) is written as the zero it becomes."""
    value = float(value)
    text = repr(value)
    if text in ("inf", "-inf", "nan"):
        raise ValueError(f"non-finite constant {text} in the generated expression")
    if precision == "float":
        if abs(value) > float(np.finfo(np.float32).max):
            raise ValueError(f"constant {text} does not fit in a float: generate with --precision double")
        if value != 0.0 and np.float32(value) == 0.0:
            text = "0.0"
    if "." not in text and "e" not in text:
        text += ".0"
    if text.startswith("-"):
        return f"(-{macro}({text[1:]}))"
    return f"{macro}({text})"


def print_function(function: ca.Function, inputs: list[str], outputs: list[str],
                   prefix_upper: str, real: str, precision: str = "double", sincos: str = "sincos") -> PrintedBody:
    """C statements computing ``function``; ``inputs``/``outputs`` are the C array names and
    ``sincos`` the name of the generated sine-and-cosine helper."""
    lit = f"{prefix_upper}_LIT"
    entries: dict[str, str] = {}  # input entry "q[1]" -> its stem "q1"
    trig: dict[str, tuple[str, str]] = {}  # input entry -> (sin local, cos local)
    expr: dict[int, str] = {}
    assigned: set[int] = set()
    statements: list[str] = []
    counts = {"adds": 0, "multiplies": 0, "divisions": 0, "calls": 0}
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = function.instruction_input(k)
        outs = function.instruction_output(k)
        if op == ca.OP_INPUT:
            expr[outs[0]] = f"{inputs[args[0]]}[{args[1]}]"
            entries[expr[outs[0]]] = f"{inputs[args[0]]}{args[1]}"
            continue
        if op == ca.OP_CONST:
            expr[outs[0]] = literal(function.instruction_constant(k), lit, precision)
            continue
        if op == ca.OP_OUTPUT:
            statements.append(f"{outputs[outs[0]]}[{outs[1]}] = {expr[args[0]]};")
            continue
        a = expr[args[0]]
        if op in (ca.OP_SIN, ca.OP_COS) and a in entries:
            if a not in trig:
                trig[a] = (f"sin_{entries[a]}", f"cos_{entries[a]}")
            expr[outs[0]] = trig[a][0 if op == ca.OP_SIN else 1]
            continue
        if op in BINARY:
            rhs = f"{a} {BINARY[op]} {expr[args[1]]}"
        elif op == ca.OP_NEG:
            rhs = f"-{a}"
        elif op == ca.OP_SQ:
            rhs = f"{a} * {a}"
        elif op == ca.OP_TWICE:
            rhs = f"{a} + {a}"
        elif op == ca.OP_INV:
            rhs = f"{lit}(1.0) / {a}"
        elif op in CALLS:
            rhs = f"{prefix_upper}_{CALLS[op]}({a})"
        elif op == ca.OP_ASSIGN:
            expr[outs[0]] = a
            continue
        else:
            raise NotImplementedError(f"CasADi operation {op} has no C form in hinfgen")
        counts[KIND[op]] += 1
        name = f"w{outs[0]}"
        statements.append(f"{name} = {rhs};")
        assigned.add(outs[0])
        expr[outs[0]] = name
    names = [f"w{i}" for i in sorted(assigned)] + [name for pair in trig.values() for name in pair]
    declarations = [f"{real} {', '.join(names[start:start + 12])};" for start in range(0, len(names), 12)]
    calls = [f"{sincos}({arg}, &{s}, &{c});" for arg, (s, c) in trig.items()]
    counts["calls"] += len(calls)
    return PrintedBody(declarations, calls + statements, OpCount(**counts), uses_sincos=bool(trig))
