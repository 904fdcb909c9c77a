"""Classical computed torque with a constant PID: the baseline the H-infinity laws are compared with.

The law (``lawgraph``'s affine form with ``Ka = [KD I, KP I, KI I]``, ``Kv = 0``,
``Ku = 0``)::

    tau = M(q) (qdd_r − KD ė − KP e − KI ∫e) + C(q, q̇) q̇ + G(q)

gives, with an exact model, the decoupled linear error dynamics
``e''' + KD ë + KP ė + KI e = d/dt(M⁻¹ d_τ)``. The default gains place the three
poles of each joint at ``−ω`` (a critically damped triple,
``(λ + ω)³ = λ³ + 3ωλ² + 3ω²λ + ω³``) with ``ω`` the natural frequency of the
H∞ error filter ``λ² + aλ + b`` of the same weights (paper section 4, notes
§1/§4: ``a = √(w2² + 2 w1 w3)/w1``, ``b = w3/w1``, ``ω = √b``; Table 2 gives
``ω = √6 ≈ 2.45 rad/s``). Unlike the H∞ laws it has no model-independent
sliding-variable feedback ``r s``: its robustness to a model error ``ΔM``
comes only through ``M KP``.

The design object carries what ``codegen`` and ``spec.design_fingerprint``
read (:data:`hinfgen.codegen.spec.DESIGN_FIELDS`); the fields of the H∞ contract that
do not apply (``gamma``, ``rho``, ``a2``, ``a3``) are ``None``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..util.errors import HinfgenError, shown

__all__ = ["ComputedTorqueDesign", "computed_torque_design", "filter_bandwidth", "zoh_dt_limit"]


def _frozen(X) -> np.ndarray:
    X = np.array(X, dtype=float)
    X.setflags(write=False)
    return X


def filter_bandwidth(w1: float, w3: float) -> float:
    """``ω = √b = √(w3/w1)``: natural frequency of the H∞ error filter ``λ² + aλ + b`` (docs/theory.md §1)."""
    if not (w1 > 0 and w3 > 0):
        raise HinfgenError(f"w1 and w3 must be positive, got w1 = {shown(w1)}, w3 = {shown(w3)}")
    return math.sqrt(w3 / w1)


@dataclasses.dataclass(frozen=True, eq=False)
class ComputedTorqueDesign:
    """Computed torque + constant PID, ``law = 'ct'``; ``ka`` (n×3n) = ``[KD I, KP I, KI I]``.

    ``kv`` and ``ku`` are n×3n zeros (the law uses ``C(q, q̇) q̇`` and no
    extra feedback). ``bandwidth`` is the pole magnitude ω of the critically
    damped default (``None`` when the gains were given directly).
    """

    n: int
    kp: float
    kd: float
    ki: float
    bandwidth: float | None = None
    source: str = ""
    law: str = "ct"
    case: str = "computed-torque"

    def __post_init__(self):
        if not isinstance(self.n, (int, np.integer)) or isinstance(self.n, bool) or self.n < 1:
            raise HinfgenError(f"n (number of joints) must be a positive integer, got {shown(self.n)}")
        for name in ("kp", "kd", "ki"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value >= 0):
                raise HinfgenError(f"{name} must be a finite number >= 0, got {shown(value)}")
            object.__setattr__(self, name, float(value))
        object.__setattr__(self, "n", int(self.n))
        # Routh-Hurwitz for λ³ + KD λ² + KP λ + KI: all positive and KD KP > KI
        if not (self.kd > 0 and self.kp > 0 and self.kd * self.kp > self.ki):
            raise HinfgenError(
                f"the error dynamics λ³ + {self.kd:g}λ² + {self.kp:g}λ + {self.ki:g} are not "
                "Hurwitz (need KD > 0, KP > 0, KD·KP > KI)"
            )

    @property
    def ka(self) -> np.ndarray:
        eye = np.eye(self.n)
        return _frozen(np.hstack([self.kd * eye, self.kp * eye, self.ki * eye]))

    @property
    def kv(self) -> np.ndarray:
        return _frozen(np.zeros((self.n, 3 * self.n)))

    @property
    def ku(self) -> np.ndarray:
        return _frozen(np.zeros((self.n, 3 * self.n)))

    # the H∞ contract's fields that do not apply
    gamma = None
    rho = None
    rho_rule = None
    a2 = None
    a3 = None

    @property
    def poles(self) -> np.ndarray:
        """Roots of ``λ³ + KD λ² + KP λ + KI`` (every joint has the same)."""
        return np.roots([1.0, self.kd, self.kp, self.ki])

    def dt_limit(self, delay: bool = False) -> float:
        """Zero-order-hold stability limit of the nominal error loop (:func:`zoh_dt_limit`)."""
        return zoh_dt_limit(self.kp, self.kd, self.ki, delay=delay)

    def to_dict(self) -> dict:
        """JSON-serialisable and deterministic (keys sorted at every level)."""
        weights = {
            "bandwidth": self.bandwidth,
            "form": "computed-torque",
            "kd": self.kd,
            "ki": self.ki,
            "kp": self.kp,
            "source": self.source,
        }
        return {
            "a2": None,
            "a3": None,
            "case": self.case,
            "gamma": None,
            "ka": self.ka.tolist(),
            "kd": self.kd,
            "ki": self.ki,
            "kp": self.kp,
            "ku": self.ku.tolist(),
            "kv": self.kv.tolist(),
            "law": self.law,
            "n": self.n,
            "rho": None,
            "rho_rule": None,
            "weights": weights,
        }


def computed_torque_design(
    n: int,
    *,
    bandwidth: float | None = None,
    w1: float = 0.5,
    w3: float = 3.0,
    kp: float | None = None,
    kd: float | None = None,
    ki: float | None = None,
) -> ComputedTorqueDesign:
    """Computed torque with the critically damped PID ``KD = 3ω, KP = 3ω², KI = ω³``.

    ``bandwidth`` ω defaults to :func:`filter_bandwidth` of ``w1``, ``w3`` (the
    H∞ error filter of the same weights; Table 2: ``√6`` rad/s). Giving all of
    ``kp``, ``kd``, ``ki`` overrides the triple.
    """
    given = [k for k in (kp, kd, ki) if k is not None]
    if given:
        if len(given) != 3 or bandwidth is not None:
            raise HinfgenError("give either the bandwidth or all three of kp, kd, ki")
        return ComputedTorqueDesign(n=n, kp=kp, kd=kd, ki=ki, source="given gains")
    if bandwidth is None:
        omega, source = filter_bandwidth(w1, w3), f"ω = √(w3/w1) of the H∞ filter (w1 = {w1:g}, w3 = {w3:g})"
    else:
        omega, source = float(bandwidth), "given bandwidth"
    if not (math.isfinite(omega) and omega > 0):
        raise HinfgenError(f"the bandwidth must be a positive number (rad/s), got {shown(bandwidth)}")
    return ComputedTorqueDesign(n=n, kp=3 * omega**2, kd=3 * omega, ki=omega**3, bandwidth=omega, source=source)


def _zoh_spectral_radius(kp: float, kd: float, ki: float, dt: float, delay: bool = False) -> float:
    """Spectral radius of the sampled nominal error loop of one joint.

    Plant ``ë = u`` (exact computed torque) with ``u`` held over a sample;
    controller ``u = −(KD ė + KP e + KI ei)`` and ``ei`` by forward Euler,
    updated after ``u`` as in ``<p>_step``; ``delay``: ``u`` applied one sample late.
    """
    A = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [dt, 0.0, 1.0]])  # [e, ė, ei]
    B = np.array([[dt**2 / 2], [dt], [0.0]])
    K = np.array([[kp, kd, ki]])
    if not delay:
        return float(np.max(np.abs(np.linalg.eigvals(A - B @ K))))
    # state [e, ė, ei, u_prev]: the plant sees the previous command, the new one is stored
    Ad = np.block([[A, B], [-K, np.zeros((1, 1))]])
    return float(np.max(np.abs(np.linalg.eigvals(Ad))))


def zoh_dt_limit(kp: float, kd: float, ki: float, dt_max: float = 10.0, delay: bool = False) -> float:
    """Largest sample time for which the sampled nominal CT loop is stable (bisection, seconds).

    With an exact model the computed-torque loop is the double integrator of
    :func:`_zoh_spectral_radius` whatever ``M(q)``, so the bound does not depend
    on the robot (model errors, friction and noise are not in it).
    """
    lo, hi = 0.0, dt_max
    if _zoh_spectral_radius(kp, kd, ki, hi, delay) < 1.0:
        return hi
    for _ in range(80):
        mid = (lo + hi) / 2
        if _zoh_spectral_radius(kp, kd, ki, mid, delay) < 1.0:
            lo = mid
        else:
            hi = mid
    return lo
