"""MISRA C:2012 compliance of the generated files: cppcheck's MISRA addon, the deviations, ``MISRA.md``.

:func:`analyse` runs ``cppcheck --addon=misra.json`` (Debian's ``cppcheck`` ships ``misra.py``;
without the licensed rule texts it still names every rule) on every generated ``.c`` file of a
directory, with the headers they include, and counts the violations per rule and file.

The rule categories (mandatory, required, advisory) are those of MISRA C:2012; a rule not in
:data:`MANDATORY` or :data:`ADVISORY` is required. Compliance (MISRA Compliance:2020): no
mandatory rule may be violated; a required rule that fires needs a deviation with its rationale
(:data:`DEVIATIONS`, at most ten rules); an advisory rule may be disapplied, also with a reason
(:data:`DISAPPLIED`). :func:`problems` lists what breaks that: a violation of a rule in neither
list, a mandatory violation, and a listed rule that no longer fires in any target (checked over
all targets by the tests). :func:`markdown` writes the table of ``MISRA.md``.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..util.cache import cache_root
from ..util.errors import HinfgenError

MANDATORY = frozenset(
    {
        "9.1",
        "12.5",
        "13.6",
        "17.3",
        "17.4",
        "17.6",
        "19.1",
        "21.13",
        "21.17",
        "21.18",
        "21.19",
        "21.20",
        "22.2",
        "22.4",
        "22.5",
        "22.6",
    }
)
ADVISORY = frozenset(
    {
        "1.2",
        "2.3",
        "2.4",
        "2.5",
        "2.6",
        "2.7",
        "4.2",
        "5.9",
        "8.7",
        "8.9",
        "8.11",
        "8.13",
        "10.5",
        "11.4",
        "11.5",
        "12.1",
        "12.3",
        "12.4",
        "13.3",
        "13.4",
        "15.1",
        "15.4",
        "15.5",
        "17.5",
        "17.8",
        "18.4",
        "18.5",
        "19.2",
        "20.1",
        "20.5",
        "20.10",
        "21.12",
    }
)
MAX_DEVIATIONS = 10


def category(rule: str) -> str:
    return "mandatory" if rule in MANDATORY else "advisory" if rule in ADVISORY else "required"


@dataclasses.dataclass(frozen=True)
class Deviation:
    scope: str  # where it applies
    rationale: str


#: Required rules that fire, with the reason the generated code departs from them.
DEVIATIONS = {
    "8.4": Deviation(
        "the DS1103 application's ControlDesk variables",
        "ControlDesk finds them by name in the linked map file; no other translation unit refers to "
        "them, so a declaration in a header would be read by nobody",
    ),
    "8.6": Deviation(
        "main, <p>_sil_clock and the board adapter's functions",
        "the directory holds alternative programs (the host SIL program, the DS1103 application, the "
        "Cortex-M example) and alternative board adapters (<p>_board_ds1103.c, <p>_board_sil.c), each "
        "linked on its own with one definition; the analysis of the whole directory sees two",
    ),
    "10.3": Deviation(
        "int variables assigned a relational or logical result",
        "the code is C89, which has no Boolean type: an effectively Boolean value is an int that is "
        "0 or 1, and only ever tested against 0",
    ),
    "21.6": Deviation(
        "the host SIL program and the Cortex-M example",
        "their one job is to report a run (printf to the host, through semihosting on the target); "
        "the controller and the real-time step use no standard I/O",
    ),
    "21.8": Deviation(
        "the Cortex-M start-up code",
        "exit(main()) hands the example's status to the semihosting host (QEMU's exit status); a "
        "controller on a real board never returns from main",
    ),
    "21.10": Deviation(
        "the host SIL program",
        "clock() measures the host CPU time of <p>_rt_cycle for information (and the optional "
        "host clock of its overrun test); the controller does not use <time.h>",
    ),
}

#: Advisory rules not applied to generated code, with the reason.
DISAPPLIED = {
    "2.3": "the rtlib_decl.h stand-in declares the RTLib types the DS1103 application may use, not only those it does",
    "2.5": "macros of the public interface (limits, Cortex-M register addresses) are provided for the user's code",
    "8.7": "functions of the public interface are extern even when one generated program calls them",
    "8.9": "constants and tables stay at file scope next to the code that documents them",
    "8.11": "the vector table's size is fixed by its initialiser in one place",
    "11.4": "memory-mapped Cortex-M registers (CPACR, SysTick) are accessed through their fixed addresses",
    "12.1": "expressions rely on C's precedence of * and / over + and -, and of comparisons over && and || "
    "(the printed law would double in length with redundant brackets)",
    "12.3": "several variables declared in one declaration, as C89 code does",
    "13.3": "argv[++i] in the SIL program's option parser",
    "20.10": "the float build's literal suffix is pasted with ## (<P>_LIT(x) x##f): one literal text serves both "
    "precisions",
    "15.5": "early returns for the fault paths keep the normal path flat",
}


@dataclasses.dataclass(frozen=True)
class Analysis:
    """Violations per rule and per (rule, file), and the cppcheck that found them."""

    cppcheck: str
    counts: dict[str, int]
    files: dict[str, dict[str, int]]  # rule -> file -> count
    missing: str = ""

    def rules(self) -> list[str]:
        return sorted(self.counts, key=_rule_key)


def _rule_key(rule: str) -> tuple[int, ...]:
    return tuple(int(part) for part in rule.split("."))


_LINE = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+):misra-c2012-(?P<rule>\d+\.\d+)$")
CACHE_FORMAT = "1"


def cppcheck_version() -> str:
    result = subprocess.run(["cppcheck", "--version"], capture_output=True, text=True)
    return result.stdout.strip() or "cppcheck"


def analyse(files: dict[str, str], defines=("HINFGEN_HOST_CHECK",)) -> Analysis:
    """The MISRA violations of the generated ``files`` (name -> text), cached by their text."""
    if shutil.which("cppcheck") is None:
        return Analysis("", {}, {}, missing="cppcheck not found (apt-get install cppcheck)")
    version = cppcheck_version()
    sources = {name: text for name, text in files.items() if name.endswith((".c", ".h"))}
    key = hashlib.sha256(
        "\0".join([CACHE_FORMAT, version, *defines, *(f"{k}\0{v}" for k, v in sorted(sources.items()))]).encode()
    ).hexdigest()
    cached = cache_root() / "misra" / f"{key}.json"
    if cached.exists():
        try:
            return Analysis(**json.loads(cached.read_text()))
        except (ValueError, TypeError):
            pass
    with tempfile.TemporaryDirectory(prefix="hinfgen-misra-") as tmp:
        directory = Path(tmp)
        for name, text in sources.items():
            (directory / name).write_text(text)
        (directory / "misra.json").write_text('{"script": "misra.py"}\n')
        command = [
            "cppcheck",
            "--addon=misra.json",
            "--quiet",
            "--std=c99",
            "--template={file}:{line}:{id}",
            *(f"-D{d}" for d in defines),
            "-I.",
            *sorted(n for n in sources if n.endswith(".c")),
        ]
        result = subprocess.run(command, capture_output=True, text=True, cwd=directory)
        if result.returncode != 0:
            raise HinfgenError(f"{' '.join(command)} failed:\n{result.stderr[-3000:]}")
    counts: collections.Counter = collections.Counter()
    per_file: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for line in result.stderr.splitlines():
        match = _LINE.match(line.strip())
        if match:
            counts[match["rule"]] += 1
            per_file[match["rule"]][Path(match["file"]).name] += 1
    analysis = Analysis(
        version, dict(sorted(counts.items())), {rule: dict(sorted(c.items())) for rule, c in sorted(per_file.items())}
    )
    cached.parent.mkdir(parents=True, exist_ok=True)
    staging = cached.with_name(f"{key}.{os.getpid()}.tmp")
    staging.write_text(json.dumps(dataclasses.asdict(analysis), sort_keys=True))
    staging.replace(cached)
    return analysis


def problems(analysis: Analysis) -> list[str]:
    """Violations that break compliance (module docstring); empty when compliant."""
    out = []
    if len(DEVIATIONS) > MAX_DEVIATIONS:
        out.append(f"{len(DEVIATIONS)} deviations, more than {MAX_DEVIATIONS}")
    for rule in DEVIATIONS:
        if category(rule) != "required":
            out.append(f"rule {rule} is {category(rule)}: only a required rule can be deviated")
    for rule in DISAPPLIED:
        if category(rule) != "advisory":
            out.append(f"rule {rule} is {category(rule)}: only an advisory rule can be disapplied")
    for rule in analysis.rules():
        where = ", ".join(f"{f} ({n})" for f, n in analysis.files[rule].items())
        if category(rule) == "mandatory":
            out.append(f"mandatory rule {rule} violated {analysis.counts[rule]} times: {where}")
        elif rule not in DEVIATIONS and rule not in DISAPPLIED:
            out.append(
                f"{category(rule)} rule {rule} violated {analysis.counts[rule]} times, with no deviation: {where}"
            )
    return out


def markdown(prefix: str, target: str, analysis: Analysis) -> str:
    """``MISRA.md`` of a generated directory."""
    lines = [f"# MISRA C:2012 compliance of the '{prefix}' controller (target {target})", ""]
    if analysis.missing:
        return "\n".join(lines + [f"Not analysed: {analysis.missing}."]) + "\n"
    lines += [
        f"Checked with {analysis.cppcheck} and its MISRA addon (`cppcheck --addon=misra.json --std=c99`, "
        "`-DHINFGEN_HOST_CHECK`) on every generated .c file and the headers it includes. Categories as in "
        "MISRA C:2012; compliance as in MISRA Compliance:2020: no mandatory rule is violated, each required "
        "rule that fires has a deviation, each advisory rule that fires is disapplied with its reason.",
        "",
        f"{sum(analysis.counts.values())} findings of {len(analysis.counts)} rules; "
        f"{sum(1 for r in analysis.counts if category(r) == 'required')} required rules deviated "
        f"(at most {MAX_DEVIATIONS}).",
        "",
        "| rule | category | findings | files | status |",
        "|---|---|---|---|---|",
    ]
    for rule in analysis.rules():
        where = ", ".join(f"{f.replace(prefix, '<p>', 1)} ({n})" for f, n in analysis.files[rule].items())
        if rule in DEVIATIONS:
            d = DEVIATIONS[rule]
            status = f"deviation ({d.scope}): {d.rationale}"
        elif rule in DISAPPLIED:
            status = f"disapplied: {DISAPPLIED[rule]}"
        else:
            status = "**not compliant: no deviation**"
        lines.append(f"| {rule} | {category(rule)} | {analysis.counts[rule]} | {where} | {status} |")
    lines += [
        "",
        "Fixed in the templates (no longer firing): 8.4 for the vector table (declared before its definition), 10.8 (no cast "
        "of a composite expression), 14.2 (well-formed loops), 14.4 (essentially Boolean conditions), 15.7 "
        "(every else-if chain ends in else), 17.7 (the return values of printf and the like are cast to "
        "void), 22.8 and 22.9 (errno cleared before strtod and strtol and tested after).",
    ]
    return "\n".join(lines) + "\n"
