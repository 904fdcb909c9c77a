"""NumPy reference of the generated ``<p>_step`` (the rule of ``templates/c/hinf.c.j2``).

Built only from the independent numerical dynamics (:mod:`hinfgen.dynamics.reference`: M, C, G) and the
factored control law :func:`hinfgen.design.law.control_torque`; nothing of the symbolic path
(``dynamics``, ``lawgraph``, ``codegen``) is used, so agreement with the generated C is evidence.

One call of :meth:`StepReference.step` (the template's observable behaviour; when every input
entry provably reaches tau or ``ei_next``, the generated C skips the explicit input check of step 1
and classifies a non-finite result by its inputs instead, which gives the same codes and outputs):

1. If no fault is latched and an input (q, qd, qr, qdr, qddr) has a non-finite entry, latch
   ``FAULT_INPUT``.
2. If no fault is latched: ``tau = law(q, qd, qr, qdr, qddr, ei)`` (+ the friction compensation of
   the reference velocity, when the spec has one) and, forward Euler,
   ``ei_next = ei + dt (q - qr)``; if ``tau`` (before saturation) or ``ei_next`` has a non-finite
   entry, latch ``FAULT_RESULT``.
3. If a fault is latched: return it with the safe torque, ``G(q_safe)`` saturated when a step has
   succeeded since the reset and that torque is finite, zero otherwise; ``ei``, ``q_safe`` and
   ``saturated`` are left as they were. The fault stays until :meth:`reset`.
4. Otherwise clamp ``tau`` to ``±tau_max`` (when the robot gives torque limits for every joint),
   ``saturated`` = the number of clamped joints, and per joint take ``ei_i = ei_next_i`` unless
   the joint is clamped high with ``g_i e_i > 0`` or clamped low with ``g_i e_i < 0``, where
   ``g_i = dtau_i/dei_i`` at (q, qd) (:func:`integral_gain`; integrating moves ``tau_i`` by
   ``g_i dt e_i``, so it would push the joint further into saturation: conditional integration);
   ``q_safe = q``. Return ``FAULT_NONE``.
"""

from __future__ import annotations

import numpy as np

from ..design.law import control_torque, gain_matrices
from ..dynamics import reference
from ..robot.model import Robot

__all__ = [
    "FAULT_NONE",
    "FAULT_INPUT",
    "FAULT_RESULT",
    "model_terms",
    "reference_law",
    "integral_gain",
    "saturate",
    "StepReference",
]

FAULT_NONE = 0
FAULT_INPUT = 1
FAULT_RESULT = 2


def model_terms(robot: Robot, q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(M(q), C(q, qd), G(q))`` of the controller model (the robot's model reduction applies)."""
    return (reference.mass_matrix(robot, q), reference.coriolis_matrix(robot, q, qd), reference.gravity(robot, q))


def reference_law(robot: Robot, design, q, qd, qr, qdr, qddr, ei, terms=None, compensation=None) -> np.ndarray:
    """The control law (no state, no saturation); ``terms`` = precomputed :func:`model_terms`;
    ``compensation``: a ``compensation.FrictionCompensation`` whose feed-forward is added."""
    M, C, G = model_terms(robot, q, qd) if terms is None else terms
    tau = control_torque(design, M, C, G, q, qd, qr, qdr, qddr, ei)
    return tau if compensation is None else tau + compensation.torque(qdr)


def integral_gain(design, M, C) -> np.ndarray:
    """The diagonal of ``dtau/dei`` of the law at one state (``M = M(q)``, ``C = C(q, qd)``): ``-diag(K_I)``
    with the section-4 gains of an H-infinity design (``law.gain_matrices``: ``K_I = C a3 + ku_I``), or
    ``-diag(M Ka3 + C Kv3 + Ku3)`` from the ei blocks of a design given by its law matrices."""
    M, C = np.asarray(M, dtype=float), np.asarray(C, dtype=float)
    if getattr(design, "a3", None) is not None:
        return -np.diag(gain_matrices(design, M, C)[2])
    n = M.shape[0]
    ka, kv, ku = (np.asarray(k, dtype=float)[:, 2 * n :] for k in (design.ka, design.kv, design.ku))
    return -np.diag(M @ ka + C @ kv + ku)


def saturate(tau: np.ndarray, tau_max: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """``(clamped tau, dir)`` with ``dir`` = +1 / -1 where clamped high / low, 0 elsewhere."""
    tau = np.array(tau, dtype=float)
    direction = np.zeros(tau.shape, dtype=int)
    if tau_max is not None:
        high, low = tau > tau_max, tau < -tau_max
        tau[high], tau[low] = tau_max[high], -tau_max[low]
        direction[high], direction[low] = 1, -1
    return tau, direction


def _finite(*vectors) -> bool:
    return all(bool(np.all(np.isfinite(v))) for v in vectors)


class StepReference:
    """The state and step rule of ``<p>_step`` for ``robot`` and ``design`` at sample time ``dt``.

    ``torque_limits`` defaults to ``robot.torque_limits`` (what the generated C is built with);
    ``compensation`` is the spec's friction compensation (``None``: none).
    """

    def __init__(self, robot: Robot, design, dt: float, torque_limits="robot", compensation=None):
        self.robot, self.design, self.dt = robot, design, float(dt)
        self.compensation = compensation
        limits = robot.torque_limits if isinstance(torque_limits, str) and torque_limits == "robot" else torque_limits
        self.tau_max = None if limits is None else np.asarray(limits, dtype=float)
        self.reset()

    def reset(self) -> None:
        """``<p>_init``: clear the integral, the fault and the safe posture."""
        n = self.robot.ndof
        self.ei = np.zeros(n)
        self.q_safe = np.zeros(n)
        self.safe_valid = False
        self.saturated = 0
        self.fault = FAULT_NONE
        self.held = np.zeros(n, dtype=bool)  # joints whose integral the last good step held

    def safe_torque(self) -> np.ndarray:
        if self.safe_valid:
            with np.errstate(all="ignore"):
                tau, _ = saturate(reference.gravity(self.robot, self.q_safe), self.tau_max)
            if _finite(tau):
                return tau
        return np.zeros(self.robot.ndof)

    def step(self, q, qd, qr, qdr, qddr, terms=None) -> tuple[int, np.ndarray]:
        """One control period; ``(code, tau)``. ``terms``: precomputed ``model_terms(q, qd)``."""
        q, qd, qr, qdr, qddr = (np.asarray(v, dtype=float) for v in (q, qd, qr, qdr, qddr))
        if self.fault == FAULT_NONE and not _finite(q, qd, qr, qdr, qddr):
            self.fault = FAULT_INPUT
        if self.fault == FAULT_NONE:
            with np.errstate(all="ignore"):
                terms = model_terms(self.robot, q, qd) if terms is None else terms
                tau = reference_law(self.robot, self.design, q, qd, qr, qdr, qddr, self.ei, terms, self.compensation)
                ei_next = self.ei + self.dt * (q - qr)
            if not _finite(tau, ei_next):
                self.fault = FAULT_RESULT
        if self.fault != FAULT_NONE:
            return self.fault, self.safe_torque()
        tau, direction = saturate(tau, self.tau_max)
        self.saturated = int(np.count_nonzero(direction))
        push = integral_gain(self.design, *terms[:2]) * (q - qr) if direction.any() else np.zeros(len(q))
        self.held = ((direction > 0) & (push > 0)) | ((direction < 0) & (push < 0))
        self.ei = np.where(self.held, self.ei, ei_next)
        self.q_safe = q.copy()
        self.safe_valid = True
        return FAULT_NONE, tau
