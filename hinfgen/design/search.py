"""γ searches (docs/theory.md §2(c)): the smallest certified γ (``--min-gamma``, bisection) and the γ minimising γ·ρ (``--min-gamma-rho``).

:func:`min_gamma_design` bisects on γ with the inflation rule of docs/theory.md §2(c).

The certificate bounds the L2 gain from d to z by γ, but the disturbance of the plant is
``d_τ = d / ρ`` (``d = ρ d_τ``, ``u = ρ τ_fb``), so the bound from d_τ to z is γ·ρ. With ρ by the
inflation rule, ``ρ_min(γ)`` (:func:`hinfgen.design.general.rho_min`, the smallest ρ with ``Q1'(ρ) ≥ Q1``),
``φ(γ) = γ·ρ_min(γ)`` grows without bound both as γ → √λmax(R) (where ``--min-gamma`` ends, ρ → ∞)
and as γ → ∞ (ρ_min tends to a constant). In the particular case
``φ² = w1² wu² γ⁴ / (γ² − wu²)``, smallest at ``γ = √2·wu`` with ``φ = 2 w1 wu²`` (docs/theory.md §2).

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

from ..util.errors import HinfgenError
from .gains import Design, _positive_scalar
from .general import _general_core, _general_from_core, _refined, _validated, rho_min
from .linalg import _fmt

#: Golden-section ratio (√5 − 1)/2.
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def gamma_rho(Q, R, Cbar, gamma: float) -> float:
    """φ(γ) = γ·ρ_min(γ)."""
    return gamma * rho_min(Q, R, Cbar, gamma)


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


def min_gamma_rho_design(
    Q,
    R,
    Cbar=None,
    tol: float = 1e-4,
    gamma_hi: float | None = None,
    *,
    starts: int = 3,
    progress: Callable[[str], None] | None = None,
) -> Design:
    """The certified design at the γ minimising γ·ρ_min(γ) (module docstring).

    ``tol`` is absolute on γ; the design is at the midpoint of the final bracket rounded to a
    multiple of ``tol`` (so that round-off in the search does not reach the generated C), refined
    like every general design (``polish.py``). ``gamma_search`` records the bracket ``[lower, upper]``, φ at both ends,
    the tolerance, the grid and the golden-section steps.
    """
    Q, R, Cbar = _validated(Q, R, Cbar)
    tol = _positive_scalar("tol", tol)
    bound = math.sqrt(float(np.linalg.eigvalsh(R).max()))
    if gamma_hi is not None:
        gamma_hi = _positive_scalar("gamma_hi", gamma_hi)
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
    search = {
        "objective": "gamma_rho",
        "lower": lo,
        "upper": hi,
        "tol": tol,
        "bound": bound,
        "gamma_rho_lower": gamma_rho(Q, R, Cbar, lo),
        "gamma_rho_upper": gamma_rho(Q, R, Cbar, hi),
        "grid_points": len(grid),
        "iterations": k,
        "evaluations": evaluations,
    }
    try:
        core, root = _general_core(Q, R, Cbar, gamma, inflate=True, starts=starts, exhaustive=True)
        return _general_from_core(Q, R, Cbar, *_refined(Q, R, Cbar, core, root), gamma_search=search)
    except HinfgenError as err:
        raise HinfgenError(
            f"γ = {gamma:.6g} minimises γ·ρ_min(γ) = {gamma_rho(Q, R, Cbar, gamma):.6g}, but no "
            f"design is certified there: {err}; --min-gamma finds the smallest certified γ"
        ) from None


def min_gamma_design(
    Q,
    R,
    Cbar=None,
    tol: float = 1e-4,
    gamma_hi: float | None = None,
    *,
    starts: int = 3,
    progress: Callable[[str], None] | None = None,
) -> Design:
    """Smallest certified γ by bisection on ``(√λmax(R), γ_hi]`` (docs/theory.md §2(c)).

    At each γ, ρ is chosen by the inflation rule and eq. (15) is solved for the
    inflated ``Q'``; γ is admissible when a root with ``P22 > 0`` and a Hurwitz
    filter exists and the certificate passes. Bisection assumes admissibility
    is closed upward (docs/theory.md §2(a) shows it for fixed T; in general it is
    [NOT verified]). ``tol`` is absolute on γ; the returned design is at the
    upper end of the final bracket, with ``gamma_search`` recording the
    bracket, the tolerance and the evaluations. Without ``gamma_hi`` the upper
    end is found by doubling from ``2·√λmax(R)``. Note that as γ approaches
    √λmax(R), ρ grows without bound; ``γ·ρ`` (the physical bound) is reported.
    """
    Q, R, Cbar = _validated(Q, R, Cbar)
    tol = _positive_scalar("tol", tol)
    lo = math.sqrt(float(np.linalg.eigvalsh(R).max()))
    say = progress or (lambda msg: None)
    evaluations = []

    def attempt(g, warm=None):
        try:
            core, root = _general_core(Q, R, Cbar, g, inflate=True, starts=starts, exhaustive=False, warm=warm)
            d = _general_from_core(Q, R, Cbar, core, root)
        except HinfgenError as err:
            evaluations.append({"gamma": g, "certified": False, "reason": str(err).splitlines()[0]})
            return None, None
        evaluations.append({"gamma": g, "certified": True, "rho": d.rho, "gamma_rho": d.gamma_rho})
        return d, root["start"]

    if gamma_hi is not None:
        hi = _positive_scalar("gamma_hi", gamma_hi)
        if hi <= lo:
            raise HinfgenError(f"gamma_hi = {_fmt(hi)} must exceed √λmax(R) = {_fmt(lo)}")
        best, warm = attempt(hi)
        if best is None:
            raise HinfgenError(f"no certified design at gamma_hi = {_fmt(hi)}: {evaluations[-1]['reason']}")
    else:
        # doubling from 2·√λmax(R); the last uncertified γ becomes the lower end
        hi, best = 2 * lo, None
        for _ in range(40):
            best, warm = attempt(hi)
            if best is not None:
                break
            lo, hi = hi, hi * 2
        if best is None:
            raise HinfgenError(f"no certified γ up to {_fmt(hi)}: {evaluations[-1]['reason']}")
    bound = math.sqrt(float(np.linalg.eigvalsh(R).max()))
    steps = max(0, math.ceil(math.log2(max((hi - lo) / tol, 1.0))))
    k = 0
    while hi - lo > tol:
        k += 1
        mid = (lo + hi) / 2
        d, start = attempt(mid, warm)
        if d is None:
            lo = mid
        else:
            hi, best, warm = mid, d, start
        say(f"min-gamma: step {k}/{steps}: γ ∈ ({lo:.6g}, {hi:.6g}], γ·ρ = {best.gamma_rho:.6g} at γ = {hi:.6g}")
    # final design at hi with the full multi-start search (unique root selection)
    core, root = _general_core(Q, R, Cbar, hi, inflate=True, starts=starts, exhaustive=True, warm=warm)
    search = {"lower": lo, "upper": hi, "tol": tol, "bound": bound, "iterations": k, "evaluations": evaluations}
    return _general_from_core(Q, R, Cbar, *_refined(Q, R, Cbar, core, root), gamma_search=search)
