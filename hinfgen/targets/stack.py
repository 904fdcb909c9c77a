"""The worst-case stack of an entry point: gcc's ``-fstack-usage`` frames along the call graph.

The generated code has no recursion and no function pointers, so the deepest path of the call
graph, with each function's own frame, is the exact worst case (of the code as compiled). The
frames and the graph come from gcc: ``-fstack-usage`` writes one ``.su`` line per function
(``static``: a fixed frame; ``dynamic``: ``alloca`` or a variable-length array; ``dynamic,bounded``)
and ``-fcallgraph-info=su`` one ``.ci`` file (VCG) with the calls. The C library's functions that
the code may call (``sinf`` for an angle beyond the table's range, ``sqrtf`` in the SIL plant,
``memset``) are not compiled here: their frames and calls are read from the linked executable's
disassembly (:func:`library_frames`: ``push``, ``vpush`` and ``sub sp`` summed over the whole
function, an upper bound; a call through a register or a stack pointer set from a register makes
the function unbounded).

:func:`worst_case` fails (``StackError``) on a ``dynamic`` frame, a cycle (recursion), an indirect
call or a function whose frame is unknown: then there is no bound.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
from pathlib import Path

from ..util.errors import HinfgenError


class StackError(HinfgenError):
    """No finite stack bound: a dynamic frame, recursion, an indirect call or an unknown function."""


@dataclasses.dataclass(frozen=True)
class Frame:
    bytes: int
    origin: str  # 'su' (gcc) or 'elf' (the disassembly of a library function)
    qualifier: str = "static"  # of the .su line


@dataclasses.dataclass(frozen=True)
class StackBound:
    """The deepest path from ``root`` and its total, in bytes."""

    root: str
    bytes: int
    path: tuple[tuple[str, int], ...]  # (function, its frame) from the root down

    def to_dict(self) -> dict:
        return {"root": self.root, "bytes": self.bytes, "path": [list(p) for p in self.path]}


_SU = re.compile(r"^(?P<where>.*):(?P<name>[^:\s]+)\t(?P<bytes>\d+)\t(?P<qualifier>[\w,]+)$")
_NODE = re.compile(r'node: \{ title: "(?P<title>[^"]+)"')
_EDGE = re.compile(r'edge: \{ sourcename: "(?P<source>[^"]+)" targetname: "(?P<target>[^"]+)"')


def read_su(paths) -> dict[str, Frame]:
    """Frames of the ``.su`` files; a line that does not parse is an error, not a silent zero."""
    frames = {}
    for path in paths:
        for number, line in enumerate(Path(path).read_text().splitlines(), 1):
            match = _SU.match(line)
            if not match:
                raise StackError(f"{path}:{number}: not a -fstack-usage line: {line!r}")
            frames[match["name"]] = Frame(int(match["bytes"]), "su", match["qualifier"])
    return frames


def read_ci(paths) -> dict[str, set[str]]:
    """Calls of the ``.ci`` files: caller -> callees (every node appears, leaves with no callee)."""
    calls: dict[str, set[str]] = {}
    for path in paths:
        for line in Path(path).read_text().splitlines():
            node, edge = _NODE.search(line), _EDGE.search(line)
            if node:
                calls.setdefault(node["title"], set())
            if edge:
                calls.setdefault(edge["source"], set()).add(edge["target"])
    return calls


_FUNCTION = re.compile(r"^[0-9a-f]+ <(?P<name>[^>]+)>:$")
_PUSH = re.compile(r"\b(?:push|stmdb)(?:\.w)?\s+(?:sp!,\s*)?\{(?P<regs>[^}]*)\}")
_VPUSH = re.compile(r"\bvpush\s+\{(?P<regs>[^}]*)\}")
_SUB_SP = re.compile(r"\bsub(?:w|\.w)?\s+sp,\s*(?:sp,\s*)?#(?P<imm>\d+)")
_CALL = re.compile(r"\b(?:bl|b\.w|b)\s+[0-9a-f]+ <(?P<target>[^>+]+)>")
_INDIRECT = re.compile(r"\bblx\s+r\d+|\b(?:sub|mov)(?:\.w)?\s+sp,\s*(?:sp,\s*)?r\d+")


def _register_count(text: str) -> tuple[int, int]:
    """(registers, bytes each) of a register list: r4-r7, lr / d8-d9 / s16-s17."""
    count, width = 0, 4
    for part in (p.strip() for p in text.split(",") if p.strip()):
        if part.startswith("d"):
            width = 8
        if "-" in part:
            low, high = part.split("-")
            count += int(high.strip()[1:]) - int(low.strip()[1:]) + 1
        else:
            count += 1
    return count, width


def library_frames(disassembly: str, names: set[str]) -> tuple[dict[str, Frame], dict[str, set[str]], dict[str, str]]:
    """Frames and calls of the functions ``names`` (and what they call, transitively) from
    ``objdump -d`` text; third: the functions with an indirect call or a computed stack pointer."""
    bodies: dict[str, list[str]] = {}
    current = None
    for line in disassembly.splitlines():
        header = _FUNCTION.match(line.strip())
        if header:
            current = header["name"]
            bodies[current] = []
        elif current is not None and line.strip():
            bodies[current].append(line)
    frames, calls, unbounded = {}, {}, {}
    todo = sorted(names)
    while todo:
        name = todo.pop()
        if name in frames or name in unbounded:
            continue
        if name not in bodies:
            unbounded[name] = "not in the executable"
            continue
        size, callees = 0, set()
        for line in bodies[name]:
            push, vpush, sub = _PUSH.search(line), _VPUSH.search(line), _SUB_SP.search(line)
            if push:
                n, w = _register_count(push["regs"])
                size += n * w
            if vpush:
                n, w = _register_count(vpush["regs"])
                size += n * w
            if sub:
                size += int(sub["imm"])
            if _INDIRECT.search(line):
                unbounded[name] = f"indirect call or computed stack pointer: {line.strip()}"
            call = _CALL.search(line)
            if call and call["target"] != name:
                callees.add(call["target"])
        frames[name] = Frame(size, "elf")
        calls[name] = callees
        todo.extend(sorted(callees))
    return frames, calls, unbounded


def disassemble(objdump: str, elf: Path) -> str:
    result = subprocess.run([objdump, "-d", "--no-show-raw-insn", str(elf)], capture_output=True, text=True)
    if result.returncode != 0:
        raise HinfgenError(f"{objdump} -d {elf} failed:\n{result.stderr[-2000:]}")
    return result.stdout


def worst_case(
    root: str, frames: dict[str, Frame], calls: dict[str, set[str]], unbounded: dict[str, str] | None = None
) -> StackBound:
    """The deepest frame sum of any call chain from ``root`` (module docstring)."""
    unbounded = unbounded or {}
    done: dict[str, tuple[int, tuple[tuple[str, int], ...]]] = {}

    def visit(name: str, chain: tuple[str, ...]) -> tuple[int, tuple[tuple[str, int], ...]]:
        if name in chain:
            raise StackError(f"recursion: {' -> '.join(chain + (name,))}")
        if name in done:
            return done[name]
        if name in unbounded:
            raise StackError(
                f"{name} (called by {' -> '.join(chain) or 'nobody'}) has no stack bound: {unbounded[name]}"
            )
        frame = frames.get(name)
        if frame is None:
            raise StackError(f"{name} (called by {' -> '.join(chain) or 'nobody'}): its stack frame is unknown")
        if "dynamic" in frame.qualifier:
            raise StackError(f"{name}: its stack frame is {frame.qualifier} (alloca or a variable-length array)")
        deepest: tuple[int, tuple[tuple[str, int], ...]] = (0, ())
        for callee in sorted(calls.get(name, ())):
            below = visit(callee, chain + (name,))
            if below[0] > deepest[0]:
                deepest = below
        done[name] = (frame.bytes + deepest[0], ((name, frame.bytes),) + deepest[1])
        return done[name]

    total, path = visit(root, ())
    return StackBound(root, total, path)
