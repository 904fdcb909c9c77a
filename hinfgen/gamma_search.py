"""The γ that minimises the physical bound γ·ρ (``hinfgen gains --min-gamma-rho``, notes §2(c)).

The certificate bounds the L2 gain from d to z by γ, but the disturbance of the plant is
``d_τ = d / ρ`` (``d = ρ d_τ``, ``u = ρ τ_fb``), so the bound from d_τ to z is γ·ρ. With ρ by the
inflation rule, ``ρ_min(γ)`` (:func:`hinfgen.gains.rho_min`, the smallest ρ with ``Q1'(ρ) ≥ Q1``),
``φ(γ) = γ·ρ_min(γ)`` grows without bound both as γ → √λmax(R) (where ``--min-gamma`` ends, ρ → ∞)
and as γ → ∞ (ρ_min tends to a constant). In the particular case
``φ² = w1² wu² γ⁴ / (γ² − wu²)``, smallest at ``γ = √2·wu`` with ``φ = 2 w1 wu²`` (notes §2).

The search: φ on a geometric grid ``γ_k = √λmax(R)·(1 + 10⁻³·2^(k/2))`` (up to ``gamma_hi``, or until
φ has risen for three points beyond the best and γ ≥ 2√λmax(R)), then golden-section search on the
two grid cells around the best point until the bracket is narrower than ``tol``. Only ρ_min is
evaluated on the way (no symmetry solve); the design at the end is solved and certified in full
(the general algorithm with the inflation rule). That φ has one minimum is [NOT verified] in general;
a second one narrower than a grid cell would be missed.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from . import gains
from .errors import HinfgenError

#: Golden-section ratio (√5 − 1)/2.
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def gamma_rho(Q, R, Cbar, gamma: float) -> float:
    """φ(γ) = γ·ρ_min(γ)."""
    return gamma * gains.rho_min(Q, R, Cbar, gamma)


def _grid(phi: Callable[[float], float], bound: float, gamma_hi: float | None) -> list[tuple[float, float]]:
    points, k = [], 0
    while True:
        g = bound * (1.0 + 1e-3 * 2.0 ** (k / 2))
        if gamma_hi is not None and g >= gamma_hi:
            points.append((gamma_hi, phi(gamma_hi)))
            return points
        points.append((g, phi(g)))
        best = min(range(len(points)), key=lambda i: points[i][1])
        if gamma_hi is None and len(points) - best > 3 and g >= 2 * bound:
            return points
        k += 1


def min_gamma_rho_design(Q, R, Cbar=None, tol: float = 1e-4, gamma_hi: float | None = None, *,
                         starts: int = 3, progress: Callable[[str], None] | None = None) -> gains.Design:
    """The certified design at the γ minimising γ·ρ_min(γ) (module docstring).

    ``tol`` is absolute on γ; the design is at the midpoint of the final bracket rounded to a
    multiple of ``tol`` (so that round-off in the search does not reach the generated C), refined
    like every general design (``polish.py``). ``gamma_search`` records the bracket ``[lower, upper]``, φ at both ends,
    the tolerance, the grid and the golden-section steps.
    """
    Q, R, Cbar = gains._validated(Q, R, Cbar)
    tol = gains._positive_scalar("tol", tol)
    bound = math.sqrt(float(np.linalg.eigvalsh(R).max()))
    if gamma_hi is not None:
        gamma_hi = gains._positive_scalar("gamma_hi", gamma_hi)
        if gamma_hi <= bound * (1 + 1e-3):
            raise HinfgenError(f"gamma_hi = {gamma_hi:.6g} must exceed √λmax(R) = {bound:.6g}")
    say = progress or (lambda message: None)
    evaluations: list[dict] = []

    def phi(g: float) -> float:
        value = gamma_rho(Q, R, Cbar, g)
        evaluations.append({"gamma": g, "gamma_rho": value})
        return value

    grid = _grid(phi, bound, gamma_hi)
    best = min(range(len(grid)), key=lambda i: grid[i][1])
    lo = grid[best - 1][0] if best > 0 else bound * (1 + 1e-6)
    hi = grid[min(best + 1, len(grid) - 1)][0]
    x1, x2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
    f1, f2 = phi(x1), phi(x2)
    steps = max(0, math.ceil(math.log((hi - lo) / tol) / -math.log(GOLDEN)))
    k = 0
    while hi - lo > tol:
        k += 1
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - GOLDEN * (hi - lo)
            f1 = phi(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + GOLDEN * (hi - lo)
            f2 = phi(x2)
        say(f"min-gamma-rho: step {k}/{steps}: γ ∈ [{lo:.6g}, {hi:.6g}], γ·ρ = {min(f1, f2):.6g}")
    mid = (lo + hi) / 2
    gamma = round(mid / tol) * tol
    if not gamma > bound:
        gamma = mid
    search = {"objective": "gamma_rho", "lower": lo, "upper": hi, "tol": tol, "bound": bound,
              "gamma_rho_lower": gamma_rho(Q, R, Cbar, lo), "gamma_rho_upper": gamma_rho(Q, R, Cbar, hi),
              "grid_points": len(grid), "iterations": k, "evaluations": evaluations}
    try:
        core, root = gains._general_core(Q, R, Cbar, gamma, inflate=True, starts=starts, exhaustive=True)
        return gains._general_from_core(Q, R, Cbar, *gains._refined(Q, R, Cbar, core, root), gamma_search=search)
    except HinfgenError as err:
        raise HinfgenError(f"γ = {gamma:.6g} minimises γ·ρ_min(γ) = {gamma_rho(Q, R, Cbar, gamma):.6g}, but no "
                           f"design is certified there: {err}; --min-gamma finds the smallest certified γ") from None
