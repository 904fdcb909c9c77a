"""The one place that picks a design for a robot and a sample time, and refuses one that is unstable sampled.

:func:`synthesise` chooses the synthesis (closed form of section 4, the general
algorithm of section 3, its γ searches, the PD predecessor), and checks every
design with the sampled-data check of ``sampling`` at the sample time it will
run at (docs/theory.md §6, §9):

* **Weights given** (a weights file, or any of w1, w2, w3, wu): the design is
  theirs. Unstable at ``dt`` (``dt_limit ≤ dt``) it is refused, with the largest
  ``dt`` that works, the control-effort weight that works at ``dt`` and the
  armature remedy, unless ``allow_unstable``; a thin margin
  (``dt_limit < WARN_MARGIN·dt``) is a warning.
* **No weights** (the default): the paper's Table 2 where it passes the check
  with margin (``dt_limit ≥ MARGIN·dt``; the RM-10 at 1 ms does, with its thin
  margin warned); otherwise the certified weights closest to Table 2 that pass
  with ``WARN_MARGIN``: Table 2's error weights w1, w2, w3 (the error filter's
  poles, i.e. the tracking behaviour, stay the paper's) and the smallest
  control-effort weight wu ≥ 0.4 on a two-significant-digit ladder (so the
  choice cannot flip with BLAS noise). A larger wu lowers ``r = 1/wu²``, the
  velocity feedback that the sampled loop cannot hold fast enough on light links.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

from ..robot.model import Robot
from ..util.errors import HinfgenError
from . import sampling
from .closed_form import particular_design, particular_matrices
from .gains import Design
from .general import general_design
from .pd import pd_design
from .search import min_gamma_design, min_gamma_rho_design
from .weights import GeneralWeights, ParticularWeights, table2

#: Control-effort weights tried for the default design: two significant digits, from 0.4 up to 990.
WU_LADDER = tuple(
    sorted(
        {
            round(m * 10.0 ** (e - 1), 10)
            for e in range(-1, 3)
            for m in range(10, 100)
            if m * 10.0 ** (e - 1) >= 0.4 - 1e-12
        }
    )
)

SEARCHES = (None, "min-gamma", "min-gamma-rho")


@dataclasses.dataclass(frozen=True)
class Synthesis:
    """A design with its sampled-data check, why it was chosen, and what the user should know."""

    design: Design
    sampled: sampling.SampledCheck
    choice: str  # which weights and why
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    allowed_unstable: bool = False

    def lines(self) -> list[str]:
        """The choice, the check, the notes and warnings, as printed by the commands."""
        out = [f"weights: {self.choice}"] + self.sampled.describe()
        if self.allowed_unstable:
            out.append("  UNSTABLE at this sample time, generated on request (--allow-unstable)")
        return out

    def to_dict(self) -> dict:
        return {
            "allowed_unstable": self.allowed_unstable,
            "choice": self.choice,
            "notes": list(self.notes),
            "sampled_data": self.sampled.to_dict(),
            "warnings": list(self.warnings),
        }


def design_of_weights(
    n: int, weights, gamma=None, search=None, tol=1e-4, gamma_hi=None, inflate=False, progress=None
) -> Design:
    """The certified design of ``weights`` (closed form, PD, general, or a γ search), without the sampled check."""
    if search is not None:
        option = f"--{search}"
        if weights.law == "pd":
            raise HinfgenError(f"{option} uses the general PID algorithm; the PD law is certified for every gamma > wu")
        if isinstance(weights, ParticularWeights):
            if weights.w3 is None:
                raise HinfgenError(f"{option}: the PID law needs w3, the weight of the integral error")
            Q, R, Cbar = particular_matrices(n, weights.w1, weights.w2, weights.w3, weights.wu)
        else:
            Q, R, Cbar = weights.Q, weights.R, weights.Cbar
        run = min_gamma_design if search == "min-gamma" else min_gamma_rho_design
        return run(Q, R, Cbar, tol=tol, gamma_hi=gamma_hi, progress=progress)
    gamma = gamma if gamma is not None else weights.gamma
    if isinstance(weights, ParticularWeights):
        if weights.law == "pd":
            return pd_design(n, weights.w1, weights.w2, weights.wu, gamma)
        return particular_design(n, weights.w1, weights.w2, weights.w3, weights.wu, gamma)
    if gamma is None:
        raise HinfgenError(
            f"{weights.source}: the general case needs gamma: give --gamma, a 'gamma:' field in "
            f"the weights file, or --min-gamma"
        )
    return general_design(weights.Q, weights.R, weights.Cbar, gamma, inflate=inflate)


def armature_note(robot: Robot) -> str | None:
    """A note for a robot some of whose joints have no drive inertia, or ``None``."""
    bare = [i + 1 for i, j in enumerate(robot.joints) if j.armature == 0.0]
    if not bare:
        return None
    which = (
        "every joint"
        if len(bare) == robot.ndof
        else "joint" + ("s " if len(bare) > 1 else " ") + ", ".join(map(str, bare))
    )
    return (
        f"{which} of {robot.name} has no drive inertia: real drives add the rotor inertia J_m G^2 "
        f"(motor side J_m, gear ratio G) to M's diagonal, which raises the sampled-data limit of light links. "
        f"Give it as `armature: VALUE` (link side) or `drive: {{rotor_inertia: J_m, gear_ratio: G}}` in a "
        f'robot file, or `<hinfgen:armature value="VALUE"/>` under the URDF <joint> (docs/urdf.md)'
    )


def _with_wu(weights: ParticularWeights, wu: float) -> ParticularWeights:
    return dataclasses.replace(weights, wu=wu, gamma=None, source="")


def smallest_wu(
    robot: Robot, weights: ParticularWeights, dt: float, margin: float, workspace: sampling.Workspace
) -> tuple[float, Design, sampling.SampledCheck] | None:
    """The smallest ``wu`` of the ladder (``≥ weights.wu``) whose design passes at ``dt`` with ``margin``."""
    n = robot.ndof
    ladder = [w for w in WU_LADDER if w >= weights.wu]
    passes: list[bool | None] = [None] * len(ladder)

    def quick(i: int) -> bool:
        passed = passes[i]
        if passed is None:
            passed = passes[i] = workspace.stable_at(design_of_weights(n, _with_wu(weights, ladder[i])), margin * dt)
        return passed

    # the pass set is not monotone in wu (a small r leaves the gyroscopic N-rotation of a fast light link
    # undamped): scan one significant digit upwards to the first pass, then bisect the step below it
    coarse = [i for i, w in enumerate(ladder) if float(f"{w:.1g}") == w or i == 0]
    first = next((i for i in coarse if quick(i)), None)
    if first is None:
        return None
    lo, hi = max([i for i in coarse if i < first], default=first), first
    while lo < hi:
        mid = (lo + hi) // 2
        if quick(mid):
            hi = mid
        else:
            lo = mid + 1
    for i in range(hi, min(hi + 8, len(ladder))):  # the full check (its local search) may ask for a step more
        design = design_of_weights(n, _with_wu(weights, ladder[i]))
        check = workspace.check(design, dt)
        if check.margin >= margin:
            return ladder[i], design, check
    return None


def _refusal(
    robot: Robot, weights, design: Design, check: sampling.SampledCheck, dt: float, workspace: sampling.Workspace
) -> str:
    lines = [
        f"the design is unstable at dt = {check.dt:g} s with the zero-order hold: the sampled loop is stable "
        f"only for dt < {check.dt_limit:.3g} s (worst state q = "
        f"({', '.join(f'{v:.3g}' for v in check.worst_q)}), qd = "
        f"({', '.join(f'{v:.3g}' for v in check.worst_qd)})). What works:",
        f"  - a shorter sample time: --dt {sampling.round_down(check.dt_limit / sampling.WARN_MARGIN, 2):g} "
        f"(half the limit) with these weights",
    ]
    if isinstance(weights, ParticularWeights) and design.case == "particular":
        found = smallest_wu(robot, weights, dt, sampling.WARN_MARGIN, workspace)
        if found is not None:
            lines.append(
                f"  - at dt = {dt:g} s, a larger control-effort weight: --wu {found[0]:g} (stable up to "
                f"{found[2].dt_limit:.3g} s), or omit every weight option for the default design"
            )
    else:
        lines.append(
            "  - a larger R (control-effort weight) in the weights file, or omit the weights for the default design"
        )
    note = armature_note(robot)
    if note:
        lines.append(f"  - the drives' inertia: {note}")
    lines.append("  (--allow-unstable generates it anyway, for a study of the failure; docs/theory.md §9)")
    return "\n".join(lines)


def synthesise(
    robot: Robot,
    dt: float,
    weights: ParticularWeights | GeneralWeights | None = None,
    *,
    law: str | None = None,
    gamma: float | None = None,
    search: str | None = None,
    tol: float = 1e-4,
    gamma_hi: float | None = None,
    inflate: bool = False,
    allow_unstable: bool = False,
    progress: Callable[[str], None] | None = None,
    workspace: sampling.Workspace | None = None,
) -> Synthesis:
    """The design for ``robot`` at sample time ``dt`` (module docstring); raises ``HinfgenError`` if refused.

    ``weights=None`` picks the default weights for ``law`` ('pid' or 'pd');
    ``search`` is ``'min-gamma'`` or ``'min-gamma-rho'`` (general algorithm).
    """
    if not (dt > 0 and dt < 1.0):
        raise HinfgenError(f"dt must be a sample time in seconds in (0, 1), got {dt}")
    if search not in SEARCHES:
        raise HinfgenError(f"search must be one of {SEARCHES}, got {search!r}")
    if inflate and not isinstance(weights, GeneralWeights):
        raise HinfgenError(
            "--inflate applies to a general weights file (Q, R, Cbar); the particular case "
            "satisfies the (1,1) block exactly for every gamma > wu"
        )
    n = robot.ndof
    workspace = workspace or sampling.Workspace(robot)
    notes = tuple(x for x in [armature_note(robot)] if x)
    if weights is None and search is None and gamma is None:
        base = table2(law or "pid")
        design = design_of_weights(n, base)
        check = workspace.check(design, dt)
        if check.with_margin:
            choice = (
                f"Table 2 of the paper (w1 = {base.w1:g}, w2 = {base.w2:g}"
                + (f", w3 = {base.w3:g}" if base.w3 is not None else "")
                + f", wu = {base.wu:g}): stable sampled at dt = {dt:g} s with margin "
                f"{check.margin:.3g} >= {sampling.MARGIN:g}"
            )
            return Synthesis(design, check, choice, notes, _margin_warnings(check))
        found = smallest_wu(robot, base, dt, sampling.WARN_MARGIN, workspace)
        if found is None:
            raise HinfgenError(
                f"no default design is stable at dt = {dt:g} s for {robot.name}: Table 2 needs "
                f"dt < {check.dt_limit:.3g} s and no wu up to {WU_LADDER[-1]:g} reaches margin "
                f"{sampling.WARN_MARGIN:g}; give a shorter --dt" + (f"\n  {notes[0]}" if notes else "")
            )
        wu, design, new_check = found
        choice = (
            f"Table 2's error weights (w1 = {base.w1:g}, w2 = {base.w2:g}"
            + (f", w3 = {base.w3:g}" if base.w3 is not None else "")
            + f") with wu = {wu:g} instead of {base.wu:g}: Table 2 is stable sampled only for dt < "
            f"{check.dt_limit:.3g} s (margin {check.margin:.3g} at dt = {dt:g} s, {sampling.MARGIN:g} "
            f"needed); wu = {wu:g} is the smallest control-effort weight (two significant digits) stable "
            f"with margin {new_check.margin:.3g} >= {sampling.WARN_MARGIN:g}"
        )
        return Synthesis(design, new_check, choice, notes, _margin_warnings(new_check))
    weights = weights or table2(law or "pid")
    design = design_of_weights(n, weights, gamma, search, tol, gamma_hi, inflate, progress)
    check = workspace.check(design, dt)
    source = weights.source or "the command line"
    choice = f"as given ({source})"
    if not check.stable:
        if not allow_unstable:
            raise HinfgenError(_refusal(robot, weights, design, check, dt, workspace))
        warning = (
            f"the design is UNSTABLE at dt = {dt:g} s (sampled-data limit {check.dt_limit:.3g} s); "
            f"generated anyway (--allow-unstable)"
        )
        return Synthesis(design, check, choice, notes, (warning,), allowed_unstable=True)
    return Synthesis(design, check, choice, notes, _margin_warnings(check))


def _margin_warnings(check: sampling.SampledCheck) -> tuple[str, ...]:
    if not check.thin:
        return ()
    return (
        f"dt = {check.dt:g} s is more than half the sampled-data limit {check.dt_limit:.3g} s (margin "
        f"{check.margin:.3g}): the sampled loop is stable but lightly damped; a shorter dt or a larger wu "
        f"gives more margin",
    )
