"""Print a CasADi SX function as straight-line C89 statements, counting the operations.

CasADi's SX algorithm is already free of common subexpressions. The printer
takes it as a graph and emits it in its own order (``_schedule``: depth first
from the last output, shared operands and those that need more registers
first), which keeps fewer values alive than CasADi's order, so the compiled code
spills less (PUMA 560 law on x86-64: 7 % fewer stack accesses, 3 % fewer
instructions, 2–3 % faster). Locals ``w<k>`` are recycled once their last use
is emitted. Inputs and constants are used in place, never copied. Literals go
through the ``<P>_LIT`` macro and functions through ``<P>_SIN``-style macros,
so that the precision is chosen in one place (the generated header). The sine
and cosine of an input entry (a joint angle) are computed together, once, by
the generated ``<p>_sincos`` (``sincos.py``) where first needed, into
``sin_q1``, ``cos_q1``, ...; each such pair counts as one call.
"""

from __future__ import annotations

import dataclasses
import heapq

import casadi as ca
import numpy as np

BINARY = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
CALLS = {ca.OP_SIN: "SIN", ca.OP_COS: "COS", ca.OP_SQRT: "SQRT", ca.OP_FABS: "FABS"}
KIND = {
    ca.OP_ADD: "adds",
    ca.OP_SUB: "adds",
    ca.OP_NEG: "adds",
    ca.OP_MUL: "multiplies",
    ca.OP_SQ: "multiplies",
    ca.OP_TWICE: "adds",
    ca.OP_DIV: "divisions",
    ca.OP_INV: "divisions",
    ca.OP_SIN: "calls",
    ca.OP_COS: "calls",
    ca.OP_SQRT: "calls",
    ca.OP_FABS: "calls",
}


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
        return f"{self.total} ({self.adds} add/sub, {self.multiplies} mul, {self.divisions} div, {self.calls} calls)"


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


@dataclasses.dataclass(frozen=True)
class _Node:
    """One operation of the algorithm; ``args`` are node indices or ready C text (inputs, literals)."""

    op: int
    args: tuple


def _graph(function: ca.Function, inputs: list[str], lit: str, precision: str):
    """The SX algorithm as a DAG: operation nodes, the outputs (C target, node or text), and the
    input entries (C text -> stem, e.g. "q[1]" -> "q1")."""
    value: dict[int, object] = {}  # work slot -> node index or C text
    nodes: list[_Node] = []
    outputs: list[tuple[str, object]] = []
    entries: dict[str, str] = {}
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = function.instruction_input(k)
        outs = function.instruction_output(k)
        if op == ca.OP_INPUT:
            value[outs[0]] = f"{inputs[args[0]]}[{args[1]}]"
            entries[value[outs[0]]] = f"{inputs[args[0]]}{args[1]}"
        elif op == ca.OP_CONST:
            value[outs[0]] = literal(function.instruction_constant(k), lit, precision)
        elif op == ca.OP_OUTPUT:
            outputs.append(((outs[0], outs[1]), value[args[0]]))
        elif op == ca.OP_ASSIGN:
            value[outs[0]] = value[args[0]]
        else:
            arity = 2 if op in BINARY else 1
            nodes.append(_Node(op, tuple(value[args[i]] for i in range(arity))))
            value[outs[0]] = len(nodes) - 1
    return nodes, outputs, entries


def _schedule(nodes: list[_Node], outputs: list[tuple]) -> list[int]:
    """An evaluation order that keeps few values alive (fewer register spills in the compiled
    code): depth-first from the last output to the first; of a node's operands, those that more
    operations share come first (they are needed anyway), then those that need more registers
    (Sethi–Ullman number). Iterative, so that deep graphs do not recurse."""
    need = [0] * len(nodes)
    users = [0] * len(nodes)
    for i, node in enumerate(nodes):  # operands come before their users in the SX order
        kids = sorted((need[a] for a in node.args if isinstance(a, int)), reverse=True)
        need[i] = 1 if not kids else kids[0] if len(kids) == 1 else max(kids[0], kids[1] + 1)
        for a in node.args:
            if isinstance(a, int):
                users[a] += 1
    order, done = [], [False] * len(nodes)
    for _, root in reversed(outputs):
        if not isinstance(root, int) or done[root]:
            continue
        stack = [(root, False)]
        while stack:
            i, expanded = stack.pop()
            if done[i]:
                continue
            if expanded:
                done[i] = True
                order.append(i)
                continue
            stack.append((i, True))
            kids = sorted(
                (a for a in nodes[i].args if isinstance(a, int) and not done[a]), key=lambda a: (-users[a], -need[a])
            )
            stack.extend((a, False) for a in reversed(kids))
    return order


def print_function(
    function: ca.Function,
    inputs: list[str],
    outputs: list[str],
    prefix_upper: str,
    real: str,
    precision: str = "double",
    sincos: str = "sincos",
) -> PrintedBody:
    """C statements computing ``function``; ``inputs``/``outputs`` are the C array names and
    ``sincos`` the name of the generated sine-and-cosine helper."""
    lit = f"{prefix_upper}_LIT"
    nodes, results, entries = _graph(function, inputs, lit, precision)
    order = _schedule(nodes, results)
    remaining = [0] * len(nodes)  # uses not yet emitted, to recycle the locals
    for node in nodes:
        for a in set(node.args):
            if isinstance(a, int):
                remaining[a] += 1
    stores: dict[int, list[str]] = {}
    for (slot, index), root in results:
        target = f"{outputs[slot]}[{index}]"
        if isinstance(root, int):
            stores.setdefault(root, []).append(target)
            remaining[root] += 1
    trig: dict[str, tuple[str, str]] = {}  # input entry -> (sin local, cos local)
    expr: dict[int, str] = {}
    free: list[int] = []  # recycled local numbers, smallest first
    count = 0
    statements: list[str] = []
    counts = {"adds": 0, "multiplies": 0, "divisions": 0, "calls": 0}

    def text(arg) -> str:
        return expr[arg] if isinstance(arg, int) else arg

    def release(i: int) -> None:
        remaining[i] -= 1
        if remaining[i] == 0 and expr[i].startswith("w"):
            heapq.heappush(free, int(expr[i][1:]))

    for i in order:
        node = nodes[i]
        a = text(node.args[0])
        if node.op in (ca.OP_SIN, ca.OP_COS) and a in entries:
            if a not in trig:
                trig[a] = (f"sin_{entries[a]}", f"cos_{entries[a]}")
                statements.append(f"{sincos}({a}, &{trig[a][0]}, &{trig[a][1]});")
            expr[i] = trig[a][0 if node.op == ca.OP_SIN else 1]
        else:
            if node.op in BINARY:
                rhs = f"{a} {BINARY[node.op]} {text(node.args[1])}"
            elif node.op == ca.OP_NEG:
                rhs = f"-{a}"
            elif node.op == ca.OP_SQ:
                rhs = f"{a} * {a}"
            elif node.op == ca.OP_TWICE:
                rhs = f"{a} + {a}"
            elif node.op == ca.OP_INV:
                rhs = f"{lit}(1.0) / {a}"
            elif node.op in CALLS:
                rhs = f"{prefix_upper}_{CALLS[node.op]}({a})"
            else:
                raise NotImplementedError(f"CasADi operation {node.op} has no C form in hinfgen")
            counts[KIND[node.op]] += 1
            for arg in set(node.args):
                if isinstance(arg, int):
                    release(arg)
            number = heapq.heappop(free) if free else count
            count = max(count, number + 1)
            expr[i] = f"w{number}"
            statements.append(f"{expr[i]} = {rhs};")
        for target in stores.get(i, []):
            statements.append(f"{target} = {expr[i]};")
            release(i)
    for (slot, index), root in results:
        if not isinstance(root, int):
            statements.append(f"{outputs[slot]}[{index}] = {root};")
    names = [f"w{k}" for k in range(count)] + [name for pair in trig.values() for name in pair]
    declarations = [f"{real} {', '.join(names[start : start + 12])};" for start in range(0, len(names), 12)]
    counts["calls"] += len(trig)
    return PrintedBody(declarations, statements, OpCount(**counts), uses_sincos=bool(trig))
