"""Equivalence of the generated C with the independent NumPy reference (``hinfgen verify``).

For one robot and design, :func:`verify_controller` generates the controller (into a temporary
directory unless ``out`` is given), builds it with cffi, and compares, on reproducible random
test vectors (:func:`make_vectors`):

* ``M``, ``C``, ``G`` and ``control_law`` at ``states`` random states with
  :mod:`hinfgen.dynamics.reference` and :func:`hinfgen.design.law.control_torque`;
* ``steps`` consecutive ``<p>_step`` calls from ``<p>_init`` (tau, the integral after each step,
  the return code and the saturated-joint count) with :class:`hinfgen.check.stepref.StepReference`.
  The sequence follows a smooth reference with a tracking error, has a burst of large
  accelerations in its middle fifth (so a robot with torque limits saturates and the conditional
  integration acts), and, when it has 100 steps or more, a non-finite input at the start of its
  last 1 % (so the latched fault and the safe torque are compared too).

Error measure, per sample: ``‖got − ref‖₂ / max(1, ‖ref‖₂)`` (Frobenius norm for M and C); each
row of the report gives the worst sample. Tolerances: :data:`TOLERANCE` (double 1e-13, float
1e-5: about 3× and 7× the worst errors measured on the built-in models, README "What it measures",
and tight enough that constants printed with 12 significant digits fail). The float build is
also compared with the double build on the same (float-representable) vectors: the precision
lost by float. With ``target='ppc750'`` the controller is cross-compiled
for the PowerPC 750 with the vector driver (:mod:`hinfgen.check.driver`), run under ``qemu-ppc`` and
compared with the reference and with the same driver built for the host with the same flags
(:data:`PPC_HOST_TOLERANCE`).
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import multiprocessing
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from ..codegen import render as codegen
from ..targets import elf, toolchain
from . import driver
from . import stepref
from .binding import DEFAULT_FLAGS, Controller, load_controller
from ..util.errors import HinfgenError
from ..robot.model import Robot
from ..codegen.spec import ControllerSpec

__all__ = [
    "TOLERANCE",
    "PPC_HOST_TOLERANCE",
    "NORM",
    "StateSet",
    "StepSet",
    "Vectors",
    "Outputs",
    "Row",
    "Report",
    "make_vectors",
    "reference_outputs",
    "controller_outputs",
    "driver_outputs",
    "encode_vectors",
    "decode_results",
    "relative_errors",
    "compare",
    "verify_controller",
]

#: Largest accepted relative error against the reference, per precision of the build (module
#: docstring): a few times the worst measured, so that a lost digit fails.
TOLERANCE = {"double": 1e-13, "float": 1e-5}
#: Largest accepted relative difference between the PowerPC 750 and the host build of the same
#: source with the same flags (both IEEE 754, no contraction in ISO C mode; libm may differ by
#: an ulp).
PPC_HOST_TOLERANCE = {"double": 1e-12, "float": 1e-6}
NORM = "||got - ref||_2 / max(1, ||ref||_2) per sample (Frobenius norm for M and C); worst sample shown"

Progress = Callable[[str], None]


def _quiet(_: str) -> None:
    pass


# --------------------------------------------------------------------------- test vectors

@dataclasses.dataclass(frozen=True)
class StateSet:
    """Independent random states, each row one sample, shape (count, n)."""

    q: np.ndarray
    qd: np.ndarray
    qr: np.ndarray
    qdr: np.ndarray
    qddr: np.ndarray
    ei: np.ndarray

    def __len__(self) -> int:
        return self.q.shape[0]


@dataclasses.dataclass(frozen=True)
class StepSet:
    """The inputs of consecutive ``<p>_step`` calls, shape (count, n)."""

    q: np.ndarray
    qd: np.ndarray
    qr: np.ndarray
    qdr: np.ndarray
    qddr: np.ndarray

    def __len__(self) -> int:
        return self.q.shape[0]


@dataclasses.dataclass(frozen=True)
class Vectors:
    """Test vectors; every value is representable in float, so one set serves both precisions."""

    states: StateSet
    steps: StepSet
    seed: int
    dt: float

    @property
    def ndof(self) -> int:
        return self.states.q.shape[1]


def _f32(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return np.asarray(x, dtype=np.float64).astype(np.float32).astype(np.float64)


def _ranges(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(low, high) position and speed bound of each joint: its limits, else ±π rad / ±1 m, 2 /s."""
    low, high, speed = [], [], []
    for joint in robot.joints:
        default = math.pi if joint.kind == "revolute" else 1.0
        lo, hi = joint.limits.position if joint.limits.position is not None else (-default, default)
        low.append(lo)
        high.append(hi)
        speed.append(joint.limits.velocity if joint.limits.velocity else 2.0)
    return np.array(low), np.array(high), np.array(speed)


def make_vectors(robot: Robot, states: int = 1000, steps: int = 1000, seed: int = 0, dt: float = 1e-3) -> Vectors:
    """Reproducible test vectors for ``robot`` (module docstring)."""
    if states < 0 or steps < 0:
        raise HinfgenError(f"the numbers of states and steps must be >= 0, got {states} and {steps}")
    rng = np.random.default_rng(seed)
    n = robot.ndof
    low, high, speed = _ranges(robot)
    shape = (states, n)
    q = rng.uniform(low, high, shape)
    state_set = StateSet(
        q=_f32(q),
        qd=_f32(rng.uniform(-speed, speed, shape)),
        qr=_f32(q + rng.uniform(-0.3, 0.3, shape)),
        qdr=_f32(rng.uniform(-speed, speed, shape)),
        qddr=_f32(rng.uniform(-5.0, 5.0, shape)),
        ei=_f32(rng.uniform(-0.5, 0.5, shape)),
    )
    t = (np.arange(steps) * dt)[:, None]
    centre, half = (low + high) / 2, (high - low) / 2
    amp, w, phase = rng.uniform(0.2, 0.6, n) * half, rng.uniform(1.0, 4.0, n), rng.uniform(0, 2 * math.pi, n)
    err, we, pe = rng.uniform(0.02, 0.2, n), rng.uniform(5.0, 20.0, n), rng.uniform(0, 2 * math.pi, n)
    arg, earg = w * t + phase, we * t + pe
    qr = centre + amp * np.sin(arg)
    qdr = amp * w * np.cos(arg)
    qddr = -amp * w**2 * np.sin(arg)
    q = qr + err * np.sin(earg)
    qd = qdr + err * we * np.cos(earg) + rng.normal(0.0, 0.01, (steps, n))
    burst = slice(int(0.4 * steps), int(0.6 * steps))
    qddr[burst] += 200.0 * rng.choice([-1.0, 1.0], n)
    if steps >= 100:
        qd[steps - steps // 100, 0] = np.nan
    step_set = StepSet(q=_f32(q), qd=_f32(qd), qr=_f32(qr), qdr=_f32(qdr), qddr=_f32(qddr))
    return Vectors(state_set, step_set, seed, dt)


# --------------------------------------------------------------------------- outputs

@dataclasses.dataclass
class Outputs:
    """What one implementation computed on a :class:`Vectors` (float64 arrays)."""

    M: np.ndarray  # (states, n, n)
    C: np.ndarray  # (states, n, n)
    G: np.ndarray  # (states, n)
    law: np.ndarray  # (states, n) control_law
    code: np.ndarray  # (steps,) return code of each step
    saturated: np.ndarray  # (steps,) joints saturated by each step
    tau: np.ndarray  # (steps, n)
    ei: np.ndarray  # (steps, n) integral after each step
    held: np.ndarray | None = None  # (steps, n) integral held (reference only)

    def sequence_summary(self) -> dict:
        first_fault = np.flatnonzero(self.code != 0)
        summary = {
            "steps": int(self.code.shape[0]),
            "saturated_steps": int(np.count_nonzero(self.saturated)),
            "saturated_joint_steps": int(self.saturated.sum()),
            "fault_steps": int(np.count_nonzero(self.code)),
            "first_fault": int(first_fault[0]) if first_fault.size else None,
            "first_fault_code": int(self.code[first_fault[0]]) if first_fault.size else None,
        }
        if self.held is not None:
            summary["held_joint_steps"] = int(np.count_nonzero(self.held))
        return summary


def _chunk_terms(args) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    robot, q, qd = args
    terms = [stepref.model_terms(robot, a, b) for a, b in zip(q, qd)]
    n = robot.ndof
    if not terms:
        return np.zeros((0, n, n)), np.zeros((0, n, n)), np.zeros((0, n))
    return tuple(np.array(x) for x in zip(*terms))


def _model_terms(robot: Robot, q: np.ndarray, qd: np.ndarray, jobs: int, progress: Progress):
    """M, C, G of the reference at each row of (q, qd), in ``jobs`` processes."""
    total = q.shape[0]
    size = max(8, min(100, math.ceil(total / (4 * max(jobs, 1)))))
    chunks = [(robot, q[i:i + size], qd[i:i + size]) for i in range(0, total, size)]
    results, done = [], 0
    if jobs > 1 and len(chunks) > 1:
        try:
            context = multiprocessing.get_context("fork")
        except ValueError:
            context = None
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            for result, chunk in zip(pool.map(_chunk_terms, chunks), chunks):
                results.append(result)
                done += chunk[1].shape[0]
                progress(f"reference dynamics: {done}/{total}")
    else:
        for chunk in chunks:
            results.append(_chunk_terms(chunk))
            done += chunk[1].shape[0]
            progress(f"reference dynamics: {done}/{total}")
    n = robot.ndof
    if not results:
        return np.zeros((0, n, n)), np.zeros((0, n, n)), np.zeros((0, n))
    return tuple(np.concatenate(parts) for parts in zip(*results))


def reference_outputs(robot: Robot, design, vectors: Vectors, *, jobs: int = 1,
                      progress: Progress = _quiet, compensation=None) -> Outputs:
    """The reference on ``vectors``: :mod:`hinfgen.dynamics.reference`, ``control_torque`` and
    :class:`~hinfgen.check.stepref.StepReference`, in double; the dynamics in ``jobs`` processes."""
    st, sq = vectors.states, vectors.steps
    n, ns, nk = robot.ndof, len(st), len(sq)
    usable = np.all(np.isfinite(sq.q), axis=1) & np.all(np.isfinite(sq.qd), axis=1)
    M, C, G = _model_terms(robot, np.concatenate([st.q, sq.q[usable]]), np.concatenate([st.qd, sq.qd[usable]]),
                           jobs, progress)
    law = np.array([stepref.reference_law(robot, design, st.q[k], st.qd[k], st.qr[k], st.qdr[k], st.qddr[k],
                                          st.ei[k], (M[k], C[k], G[k]), compensation)
                    for k in range(ns)]).reshape(ns, n)
    rows = np.full(nk, -1)
    rows[usable] = ns + np.arange(int(usable.sum()))
    ref = stepref.StepReference(robot, design, vectors.dt, compensation=compensation)
    code, saturated = np.zeros(nk, dtype=int), np.zeros(nk, dtype=int)
    tau, ei, held = np.zeros((nk, n)), np.zeros((nk, n)), np.zeros((nk, n), dtype=bool)
    for k in range(nk):
        r = rows[k]
        terms = (M[r], C[r], G[r]) if r >= 0 else None
        code[k], tau[k] = ref.step(sq.q[k], sq.qd[k], sq.qr[k], sq.qdr[k], sq.qddr[k], terms)
        ei[k], saturated[k] = ref.ei, ref.saturated
        held[k] = ref.held if code[k] == stepref.FAULT_NONE else False
    return Outputs(M[:ns], C[:ns], G[:ns], law, code, saturated, tau, ei, held)


def controller_outputs(ctrl: Controller, vectors: Vectors) -> Outputs:
    """A cffi-loaded controller on ``vectors`` (inputs converted to its real type)."""
    st, sq = vectors.states, vectors.steps
    n, ns, nk = ctrl.ndof, len(st), len(sq)
    if vectors.ndof != n:
        raise HinfgenError(f"the vectors have {vectors.ndof} joints, the controller {n}")
    cast = (lambda a: np.ascontiguousarray(a, dtype=ctrl.dtype))
    M, C, G, law = np.zeros((ns, n, n)), np.zeros((ns, n, n)), np.zeros((ns, n)), np.zeros((ns, n))
    for k in range(ns):
        q, qd, qr, qdr, qddr, ei = (cast(v[k]) for v in (st.q, st.qd, st.qr, st.qdr, st.qddr, st.ei))
        M[k], C[k], G[k] = ctrl.mass_matrix(q), ctrl.coriolis_matrix(q, qd), ctrl.gravity(q)
        law[k] = ctrl.control_law(q, qd, qr, qdr, qddr, ei)
    code, saturated = np.zeros(nk, dtype=int), np.zeros(nk, dtype=int)
    tau, ei_out = np.zeros((nk, n)), np.zeros((nk, n))
    ctrl.reset()
    for k in range(nk):
        code[k], tau[k] = ctrl.step(*(cast(v[k]) for v in (sq.q, sq.qd, sq.qr, sq.qdr, sq.qddr)))
        ei_out[k], saturated[k] = ctrl.ei, ctrl.saturated
    ctrl.reset()
    return Outputs(M, C, G, law, code, saturated, tau, ei_out)


# --------------------------------------------------------------------------- the driver protocol

def _numbers(values) -> str:
    return " ".join(format(float(v), ".17g") for v in values)


def encode_vectors(vectors: Vectors) -> str:
    """The stdin of ``hinfgen/check/vectors.c`` (its header comment is the protocol)."""
    st, sq = vectors.states, vectors.steps
    lines = [f"hinfgen-vectors 1 {vectors.ndof} {len(st)} {len(sq)}"]
    for k in range(len(st)):
        lines.append(_numbers(np.concatenate([st.q[k], st.qd[k], st.qr[k], st.qdr[k], st.qddr[k], st.ei[k]])))
    for k in range(len(sq)):
        lines.append(_numbers(np.concatenate([sq.q[k], sq.qd[k], sq.qr[k], sq.qdr[k], sq.qddr[k]])))
    return "\n".join(lines) + "\n"


def decode_results(text: str, n: int, states: int, steps: int) -> Outputs:
    """Parse the driver's stdout for ``states`` states and ``steps`` steps of an n-joint robot."""
    lines = text.splitlines()
    header = f"hinfgen-results 1 {n} {states} {steps}"
    if not lines or lines[0].strip() != header:
        raise HinfgenError(f"vector driver: expected the header {header!r}, got {lines[:1]}")
    if len(lines) != 1 + states + steps:
        raise HinfgenError(f"vector driver: expected {states + steps} result lines, got {len(lines) - 1}")

    def record(line: str, tag: str, size: int) -> list[float]:
        fields = line.split()
        if not fields or fields[0] != tag or len(fields) != size + 1:
            raise HinfgenError(f"vector driver: malformed {tag} line: {line[:200]!r}")
        return [float(x) for x in fields[1:]]

    nn = n * n
    S = np.array([record(line, "S", 2 * nn + 2 * n) for line in lines[1:1 + states]]).reshape(states, 2 * nn + 2 * n)
    T = np.array([record(line, "T", 2 + 2 * n) for line in lines[1 + states:]]).reshape(steps, 2 + 2 * n)
    return Outputs(M=S[:, :nn].reshape(states, n, n), C=S[:, nn:2 * nn].reshape(states, n, n),
                   G=S[:, 2 * nn:2 * nn + n], law=S[:, 2 * nn + n:], code=T[:, 0].astype(int),
                   saturated=T[:, 1].astype(int), tau=T[:, 2:2 + n], ei=T[:, 2 + n:])


def driver_outputs(build: driver.DriverBuild, vectors: Vectors, timeout: float = 1800.0) -> Outputs:
    """Run a built vector driver (host, sanitizers or PowerPC under qemu) on ``vectors``."""
    text = driver.run_driver(build, encode_vectors(vectors), timeout=timeout)
    return decode_results(text, vectors.ndof, len(vectors.states), len(vectors.steps))


# --------------------------------------------------------------------------- comparison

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
        return {"against": self.against, "build": self.build, "passed": self.passed, "quantity": self.quantity,
                "samples": self.samples, "tolerance": self.tolerance,
                "worst": self.worst if math.isfinite(self.worst) else str(self.worst),
                "worst_sample": self.worst_sample}


QUANTITIES = (("M", "M"), ("C", "C"), ("G", "G"), ("control_law", "law"), ("step tau", "tau"),
              ("step ei", "ei"))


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
        rows.append(Row("step code", build, against, int(got.code.shape[0]), float(mismatch.sum()),
                        int(first[0]) if first.size else None, 0.0))
    return rows


# --------------------------------------------------------------------------- the report

@dataclasses.dataclass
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

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.rows)

    def failures(self) -> list[Row]:
        return [r for r in self.rows if not r.passed]

    def worst(self, quantity: str, build: str | None = None, against: str = "reference") -> float:
        """Largest error of ``quantity`` over the rows of ``build`` (all builds if None)."""
        values = [r.worst for r in self.rows if r.quantity == quantity and r.against == against
                  and (build is None or r.build == build)]
        if not values:
            raise KeyError((quantity, build, against))
        return max(values)

    def to_dict(self) -> dict:
        return {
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
        out = [f"hinfgen verify {self.robot}: {self.ndof} joints, {self.model_reduction} model, law {self.law}; "
               f"{self.states} states, {self.steps} steps, seed {self.seed}, dt {self.dt:g} s",
               f"relative error = {NORM}", ""]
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
            out.append("  ".join(c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(row, widths)))
                       .rstrip())
        s = self.sequence
        if s.get("steps"):
            fault = "no fault" if s["first_fault"] is None else \
                f"fault {s['first_fault_code']} latched at step {s['first_fault']} ({s['fault_steps']} steps)"
            out += ["", f"step sequence (reference): {s['saturated_steps']} of {s['steps']} steps saturated, "
                        f"{s.get('held_joint_steps', 0)} joint-steps with the integral held, {fault}"]
        if self.sizes:
            names = list(self.sizes)
            flags = " ".join(f for f in next(iter(self.sizes.values())).flags if f != "-mcpu=750")
            out += ["", f"object code of {self.robot}_hinf.c, bytes ({flags}{'; -mcpu=750 for ppc750' if any('ppc' in k for k in names) else ''}):"]
            p = self.robot
            items = [(f"{p}_step", lambda z: z.function(f"{p}_step")),
                     (f"{p}_control_law", lambda z: z.function(f"{p}_control_law")),
                     ("all functions (.text)", lambda z: z.text), ("constants (.rodata)", lambda z: z.rodata),
                     ("variables (.data, .bss)", lambda z: z.data + z.bss),
                     ("other (unwind tables, .got2)", lambda z: z.other)]
            width = max(len(k) for k, _ in items)
            out.append("  " + " " * width + "".join(f"{k:>16}" for k in names))
            for label, get in items:
                out.append("  " + label.ljust(width) + "".join(f"{get(self.sizes[k]):>16}" for k in names))
        for name, count in sorted(self.patched_words.items()):
            out.append(f"{name}: {count} ISA 3.0 mffs word(s) of the static libm patched to plain mffs for "
                       f"qemu-ppc (none in the controller or driver objects)")
        failures = self.failures()
        out += ["", f"{len(self.rows) - len(failures)} of {len(self.rows)} checks passed"
                    + (f"; FAILED: {', '.join(f'{r.quantity} ({r.build} vs {r.against})' for r in failures)}"
                       if failures else "") + f" ({self.seconds:.1f} s)"]
        return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- the engine

def _generate(robot: Robot, design, dt: float, precision: str, base: Path, compensation=None) -> Path:
    spec = ControllerSpec(robot=robot, design=design, dt=dt, precision=precision,
                          friction_compensation=compensation)
    return codegen.write(codegen.render(spec), base / f"{robot.name}_{precision}")


def verify_controller(robot: Robot, design, *, states: int = 1000, steps: int = 1000, precision: str = "double",
                      target: str = "host", seed: int = 0, dt: float = 1e-3, out=None, jobs: int = 1,
                      flags: tuple[str, ...] = DEFAULT_FLAGS, sizes: bool = False,
                      vectors: Vectors | None = None, reference: Outputs | None = None,
                      progress: Progress = _quiet, compensation=None,
                      tolerance: float | None = None) -> Report:
    """Generate, build and compare (module docstring); never raises on a mismatch, see
    :attr:`Report.passed`.

    ``precision='double'`` checks the double build; ``'float'`` checks the float build and the
    double build and compares the two. ``target='ppc750'`` adds the PowerPC 750 builds under
    qemu. ``out``: keep the generated controllers in ``out/<name>_<precision>`` (default: a
    temporary directory). ``flags``: the compile flags of the cffi build. ``sizes``: report the
    object code sizes (always done for ppc750). ``vectors``/``reference``: reuse precomputed ones
    (they must belong to this robot and design). ``compensation``: the friction compensation
    of the spec (``compensation.FrictionCompensation``), in the C and in the reference.
    ``tolerance``: the bound against the reference in place of :data:`TOLERANCE` (a robot whose
    numbers span many orders of magnitude rounds more than the built-in models).
    """
    if precision not in ("double", "float"):
        raise HinfgenError(f"precision must be 'double' or 'float', got {precision!r}")
    if target not in ("host", "ppc750"):
        raise HinfgenError(f"target must be 'host' or 'ppc750', got {target!r}")
    start = time.perf_counter()
    if target == "ppc750":
        missing = toolchain.missing_tools(toolchain.PPC750)
        if missing:
            raise HinfgenError(f"--target ppc750 needs {', '.join(missing)} "
                               f"(apt-get install {' '.join(toolchain.APT_PACKAGES)})")
    if vectors is None:
        vectors = make_vectors(robot, states, steps, seed, dt)
    if vectors.ndof != robot.ndof:
        raise HinfgenError(f"the vectors have {vectors.ndof} joints, the robot {robot.ndof}")
    if reference is None:
        progress(f"reference: {len(vectors.states)} states, {len(vectors.steps)} steps")
        reference = reference_outputs(robot, design, vectors, jobs=jobs, progress=progress,
                                      compensation=compensation)
    if tolerance is not None and not (0.0 < tolerance < 1.0):
        raise HinfgenError(f"the tolerance must be a relative error in (0, 1), got {tolerance!r}")
    against_reference = dict(TOLERANCE) if tolerance is None else {"double": tolerance, "float": tolerance}
    builds = ["float", "double"] if precision == "float" else ["double"]
    host = toolchain.HOST.name
    rows: list[Row] = []
    report = Report(robot.name, robot.ndof, robot.model_reduction, design.law, precision, target, vectors.seed,
                    len(vectors.states), len(vectors.steps), vectors.dt, rows, reference.sequence_summary())
    with tempfile.TemporaryDirectory(prefix=f"hinfgen-verify-{robot.name}-") as tmp:
        tmp = Path(tmp)
        base = Path(out) if out is not None else tmp / "generated"
        host_out: dict[str, Outputs] = {}
        directories: dict[str, Path] = {}
        for prec in builds:
            progress(f"generating and compiling the {prec} controller")
            directory = _generate(robot, design, vectors.dt, prec, base, compensation)
            directories[prec] = directory
            if out is not None:
                report.directories[prec] = str(directory)
            progress(f"running the {prec} controller on the vectors")
            host_out[prec] = controller_outputs(load_controller(directory, flags=flags), vectors)
            rows += compare(host_out[prec], reference, build=f"{prec} {host}", against="reference",
                            tolerance=against_reference[prec])
        if "float" in host_out:
            rows += compare(host_out["float"], host_out["double"], build=f"float {host}", against="double build",
                            tolerance=TOLERANCE["float"])
        if target == "ppc750":
            for prec in builds:
                directory, work = directories[prec], tmp / f"ppc-{prec}"
                progress(f"cross-compiling the {prec} controller for the PowerPC 750")
                ppc_build = driver.build_driver(directory, work, toolchain.PPC750)
                native = driver.build_driver(directory, work, toolchain.HOST)
                progress(f"running the {prec} controller under qemu-ppc")
                ppc = driver_outputs(ppc_build, vectors)
                native_out = driver_outputs(native, vectors)
                rows += compare(ppc, reference, build=f"{prec} ppc750", against="reference",
                                tolerance=against_reference[prec])
                rows += compare(ppc, native_out, build=f"{prec} ppc750", against=f"{host} build",
                                tolerance=PPC_HOST_TOLERANCE[prec])
                report.patched_words[f"{prec} ppc750"] = ppc_build.patched_words
                report.sizes[f"{prec} {host}"] = native.sizes()
                report.sizes[f"{prec} ppc750"] = ppc_build.sizes()
        elif sizes:
            for prec in builds:
                obj = driver.compile_object(directories[prec], tmp / f"sizes-{prec}", toolchain.HOST)
                report.sizes[f"{prec} {host}"] = elf.object_sizes(obj, toolchain.HOST)
    report.seconds = time.perf_counter() - start
    return report
