"""What each side computes on the test vectors: the NumPy reference, the cffi build, the vector driver (its stdin/stdout protocol)."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import multiprocessing
from typing import Callable

import numpy as np

from ..robot.model import Robot
from ..util.errors import HinfgenError
from . import driver, stepref
from .binding import Controller
from .testvectors import Vectors

Progress = Callable[[str], None]


def _quiet(_: str) -> None:
    pass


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
    chunks = [(robot, q[i : i + size], qd[i : i + size]) for i in range(0, total, size)]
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


def reference_outputs(
    robot: Robot, design, vectors: Vectors, *, jobs: int = 1, progress: Progress = _quiet, compensation=None
) -> Outputs:
    """The reference on ``vectors``: :mod:`hinfgen.dynamics.reference`, ``control_torque`` and
    :class:`~hinfgen.check.stepref.StepReference`, in double; the dynamics in ``jobs`` processes."""
    st, sq = vectors.states, vectors.steps
    n, ns, nk = robot.ndof, len(st), len(sq)
    usable = np.all(np.isfinite(sq.q), axis=1) & np.all(np.isfinite(sq.qd), axis=1)
    M, C, G = _model_terms(
        robot, np.concatenate([st.q, sq.q[usable]]), np.concatenate([st.qd, sq.qd[usable]]), jobs, progress
    )
    law = np.array(
        [
            stepref.reference_law(
                robot,
                design,
                st.q[k],
                st.qd[k],
                st.qr[k],
                st.qdr[k],
                st.qddr[k],
                st.ei[k],
                (M[k], C[k], G[k]),
                compensation,
            )
            for k in range(ns)
        ]
    ).reshape(ns, n)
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

    def cast(a):
        return np.ascontiguousarray(a, dtype=ctrl.dtype)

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
    S = np.array([record(line, "S", 2 * nn + 2 * n) for line in lines[1 : 1 + states]]).reshape(states, 2 * nn + 2 * n)
    T = np.array([record(line, "T", 2 + 2 * n) for line in lines[1 + states :]]).reshape(steps, 2 + 2 * n)
    return Outputs(
        M=S[:, :nn].reshape(states, n, n),
        C=S[:, nn : 2 * nn].reshape(states, n, n),
        G=S[:, 2 * nn : 2 * nn + n],
        law=S[:, 2 * nn + n :],
        code=T[:, 0].astype(int),
        saturated=T[:, 1].astype(int),
        tau=T[:, 2 : 2 + n],
        ei=T[:, 2 + n :],
    )


def driver_outputs(build: driver.DriverBuild, vectors: Vectors, timeout: float = 1800.0) -> Outputs:
    """Run a built vector driver (host, sanitizers or PowerPC under qemu) on ``vectors``."""
    text = driver.run_driver(build, encode_vectors(vectors), timeout=timeout)
    return decode_results(text, vectors.ndof, len(vectors.states), len(vectors.steps))
