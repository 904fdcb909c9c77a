"""The comparison of ``hinfgen verify``: relative error per sample, the tolerances, the report rows and table."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..targets import elf
from .outputs import Outputs

#: Largest accepted relative error against the reference, per precision of the build (module
#: docstring): a few times the worst measured, so that a lost digit fails.
TOLERANCE = {"double": 1e-13, "float": 1e-5}


#: Largest accepted relative difference between the PowerPC 750 and the host build of the same
#: source with the same flags (both IEEE 754, no contraction in ISO C mode; libm may differ by
#: an ulp).
PPC_HOST_TOLERANCE = {"double": 1e-12, "float": 1e-6}


NORM = "||got - ref||_2 / max(1, ||ref||_2) per sample (Frobenius norm for M and C); worst sample shown"


def relative_errors(got: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Per sample (first axis) ``‖got − ref‖₂ / max(1, ‖ref‖₂)``; identical non-finite entries
    count as equal, any other non-finite difference as an infinite error."""
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    if got.shape != ref.shape:
        raise ValueError(f"shapes differ: {got.shape} and {ref.shape}")
    count = got.shape[0]
    got, ref = got.reshape(count, -1), ref.reshape(count, -1)
    with np.errstate(invalid="ignore", over="ignore"):
        same = (got == ref) | (np.isnan(got) & np.isnan(ref))
        diff = np.where(same, 0.0, got - ref)
        bad = ~np.isfinite(diff).all(axis=1)
        scale = np.maximum(1.0, np.linalg.norm(np.where(np.isfinite(ref), ref, 0.0), axis=1))
        err = np.linalg.norm(np.where(np.isfinite(diff), diff, 0.0), axis=1) / scale
    err[bad] = np.inf
    return err


@dataclasses.dataclass(frozen=True)
class Row:
    """One compared quantity. ``worst`` is the largest relative error over ``samples`` (for
    ``step code`` the number of steps whose return code or saturated count differs)."""

    quantity: str
    build: str  # e.g. 'double x86-64', 'float ppc750'
    against: str  # 'reference', 'double build', 'x86-64 build'
    samples: int
    worst: float
    worst_sample: int | None
    tolerance: float

    @property
    def passed(self) -> bool:
        return bool(self.worst <= self.tolerance)

    def to_dict(self) -> dict:
        return {
            "against": self.against,
            "build": self.build,
            "passed": self.passed,
            "quantity": self.quantity,
            "samples": self.samples,
            "tolerance": self.tolerance,
            "worst": self.worst if math.isfinite(self.worst) else str(self.worst),
            "worst_sample": self.worst_sample,
        }


QUANTITIES = (("M", "M"), ("C", "C"), ("G", "G"), ("control_law", "law"), ("step tau", "tau"), ("step ei", "ei"))


def compare(got: Outputs, ref: Outputs, *, build: str, against: str, tolerance: float) -> list[Row]:
    """The rows of ``got`` against ``ref``."""
    rows = []
    for name, field in QUANTITIES:
        a, b = getattr(got, field), getattr(ref, field)
        if a.shape[0] == 0:
            continue
        err = relative_errors(a, b)
        worst = int(np.argmax(err))
        rows.append(Row(name, build, against, int(a.shape[0]), float(err[worst]), worst, tolerance))
    if got.code.shape[0]:
        mismatch = (got.code != ref.code) | (got.saturated != ref.saturated)
        first = np.flatnonzero(mismatch)
        rows.append(
            Row(
                "step code",
                build,
                against,
                int(got.code.shape[0]),
                float(mismatch.sum()),
                int(first[0]) if first.size else None,
                0.0,
            )
        )
    return rows


@dataclasses.dataclass(frozen=True)
class Report:
    robot: str
    ndof: int
    model_reduction: str
    law: str
    precision: str
    target: str
    seed: int
    states: int
    steps: int
    dt: float
    rows: list[Row]
    sequence: dict
    sizes: dict[str, elf.ObjectSizes] = dataclasses.field(default_factory=dict)
    patched_words: dict[str, int] = dataclasses.field(default_factory=dict)
    directories: dict[str, str] = dataclasses.field(default_factory=dict)
    seconds: float = 0.0
    closed_loop: dict | None = None  # closedloop.compare_runs of a Cortex-M float run

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.rows) and (self.closed_loop is None or self.closed_loop["passed"])

    def failures(self) -> list[Row]:
        return [r for r in self.rows if not r.passed]

    def worst(self, quantity: str, build: str | None = None, against: str = "reference") -> float:
        """Largest error of ``quantity`` over the rows of ``build`` (all builds if None)."""
        values = [
            r.worst
            for r in self.rows
            if r.quantity == quantity and r.against == against and (build is None or r.build == build)
        ]
        if not values:
            raise KeyError((quantity, build, against))
        return max(values)

    def to_dict(self) -> dict:
        return {
            "closed_loop": self.closed_loop,
            "directories": dict(sorted(self.directories.items())),
            "dt": self.dt,
            "law": self.law,
            "model_reduction": self.model_reduction,
            "ndof": self.ndof,
            "norm": NORM,
            "passed": self.passed,
            "patched_isa3_mffs_words": dict(sorted(self.patched_words.items())),
            "precision": self.precision,
            "robot": self.robot,
            "rows": [r.to_dict() for r in self.rows],
            "seconds": round(self.seconds, 3),
            "seed": self.seed,
            "sequence": self.sequence,
            "sizes": {k: v.to_dict() for k, v in sorted(self.sizes.items())},
            "states": self.states,
            "steps": self.steps,
            "target": self.target,
            "tolerances": {"ppc_vs_host": PPC_HOST_TOLERANCE, "reference": TOLERANCE},
        }

    def table(self) -> str:
        """The human-readable report."""
        out = [
            f"hinfgen verify {self.robot}: {self.ndof} joints, {self.model_reduction} model, law {self.law}; "
            f"{self.states} states, {self.steps} steps, seed {self.seed}, dt {self.dt:g} s",
            f"relative error = {NORM}",
            "",
        ]
        header = ("quantity", "build", "against", "samples", "worst", "tolerance", "result")
        table = [header]
        for r in self.rows:
            if r.quantity == "step code":
                worst = f"{int(r.worst)} differ"
                tol = "0"
            else:
                worst, tol = f"{r.worst:.3g}", f"{r.tolerance:.0e}"
            table.append((r.quantity, r.build, r.against, str(r.samples), worst, tol, "pass" if r.passed else "FAIL"))
        widths = [max(len(row[i]) for row in table) for i in range(len(header))]
        right = {3, 4, 5}
        for row in table:
            out.append(
                "  ".join(
                    c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(row, widths))
                ).rstrip()
            )
        s = self.sequence
        if s.get("steps"):
            fault = (
                "no fault"
                if s["first_fault"] is None
                else f"fault {s['first_fault_code']} latched at step {s['first_fault']} ({s['fault_steps']} steps)"
            )
            out += [
                "",
                f"step sequence (reference): {s['saturated_steps']} of {s['steps']} steps saturated, "
                f"{s.get('held_joint_steps', 0)} joint-steps with the integral held, {fault}",
            ]
        if self.sizes:
            names = list(self.sizes)
            flags = " ".join(f for f in next(iter(self.sizes.values())).flags if f != "-mcpu=750")
            out += [
                "",
                f"object code of {self.robot}_hinf.c, bytes ({flags}{'; -mcpu=750 for ppc750' if any('ppc' in k for k in names) else ''}):",
            ]
            p = self.robot
            items = [
                (f"{p}_step", lambda z: z.function(f"{p}_step")),
                (f"{p}_control_law", lambda z: z.function(f"{p}_control_law")),
                ("all functions (.text)", lambda z: z.text),
                ("constants (.rodata)", lambda z: z.rodata),
                ("variables (.data, .bss)", lambda z: z.data + z.bss),
                ("other (unwind tables, .got2)", lambda z: z.other),
            ]
            width = max(len(k) for k, _ in items)
            out.append("  " + " " * width + "".join(f"{k:>16}" for k in names))
            for label, get in items:
                out.append("  " + label.ljust(width) + "".join(f"{get(self.sizes[k]):>16}" for k in names))
        for name, count in sorted(self.patched_words.items()):
            out.append(
                f"{name}: {count} ISA 3.0 mffs word(s) of the static libm patched to plain mffs for "
                f"qemu-ppc (none in the controller or driver objects)"
            )
        if self.closed_loop is not None:
            c = self.closed_loop
            out += [
                "",
                f"closed loop (the paper's experiment, {c['periods']} SysTick periods under QEMU): "
                f"{c['build']} against {c['against']} ({', '.join(c['verdicts'])})",
                "  " + "joint".ljust(16) + "".join(f"{i + 1:>12}" for i in range(len(c["e_max"]))),
                "  " + f"max|e| {c['build'].split()[0]}".ljust(16) + "".join(f"{v:12.4e}" for v in c["e_max"]),
                "  "
                + f"max|e| {c['against'].split()[0]}".ljust(16)
                + "".join(f"{v:12.4e}" for v in c["e_max_against"]),
                "  " + "|difference|".ljust(16) + "".join(f"{v:12.2e}" for v in c["e_max_difference"]),
                f"  largest difference of max|e| {c['largest_e_max_difference']:.3g} (of max|e| up to "
                f"{c['largest_e_max']:.3g}), of the final e {c['largest_e_final_difference']:.3g}",
            ]
        failures = self.failures()
        out += [
            "",
            f"{len(self.rows) - len(failures)} of {len(self.rows)} checks passed"
            + (
                f"; FAILED: {', '.join(f'{r.quantity} ({r.build} vs {r.against})' for r in failures)}"
                if failures
                else ""
            )
            + f" ({self.seconds:.1f} s)",
        ]
        return "\n".join(out) + "\n"
