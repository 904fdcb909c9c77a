"""The frozen results of the public API (``hinfgen.api``) that the stages do not already have.

A design is :class:`hinfgen.design.gains.Design` and a verification
:class:`hinfgen.check.compare.Report`; these hold what ``model``, ``generate``, ``simulate`` and
``export`` return.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping


@dataclasses.dataclass(frozen=True)
class ModelSummary:
    """A robot's derived dynamics in numbers (what ``hinfgen model`` prints).

    ``op_counts``: operations of M, C and G after common-subexpression elimination;
    ``dynamics``: the symbolic :class:`hinfgen.dynamics.symbolic.Dynamics` (M, G, Ṁ, N, C, V).
    """

    name: str
    dof: int
    joints: tuple[str, ...]
    masses_kg: tuple[float, ...]
    model_reduction: str
    backend: str
    derivation_seconds: float
    op_counts: Mapping[str, int]
    digest: str
    armature: tuple[float, ...]
    drives: tuple[Mapping[str, Any], ...]
    friction: tuple[Mapping[str, Any], ...]
    dynamics: Any = dataclasses.field(repr=False, compare=False)

    def to_dict(self) -> dict:
        """The summary as JSON-ready data (``hinfgen model --json``), without ``dynamics``."""
        return {
            "name": self.name,
            "dof": self.dof,
            "joints": list(self.joints),
            "masses_kg": list(self.masses_kg),
            "model_reduction": self.model_reduction,
            "backend": self.backend,
            "derivation_seconds": round(self.derivation_seconds, 3),
            "op_counts_after_cse": dict(self.op_counts),
            "digest": self.digest,
            "armature": list(self.armature),
            "drives": [dict(d) for d in self.drives],
            "friction": [dict(f) for f in self.friction],
        }


@dataclasses.dataclass(frozen=True)
class Generated:
    """A controller written to ``directory`` (what ``hinfgen generate`` writes).

    ``files``: the names written; ``digest``: the spec hash in the header; ``operations``: the
    operation count (``codegen.cprinter.OpCount``: ``total``, ``adds``, ``multiplies``, …) per
    generated function (``law`` is ``<p>_control_law``); ``ppc750``: the
    PowerPC 750 object sizes (``target='ds1103'``) or ``None``; ``synthesis``: the
    :class:`~hinfgen.design.synthesis.Synthesis` (the weights chosen and why, the sampled-data check)
    or ``None`` for a design given as it is; ``motion``: what the real-time program follows;
    ``misra``: the MISRA C:2012 analysis (``targets.misra.Analysis``; ``MISRA.md``) or ``None``;
    ``notes``, ``warnings``: what a user should know before running it (a drive without inertia, a
    sample time near the stability limit, a compensation with no friction to compensate).
    """

    directory: Path
    prefix: str
    files: tuple[str, ...]
    digest: str
    operations: Mapping[str, Any]
    ppc750: Any
    warnings: tuple[str, ...]
    notes: tuple[str, ...] = ()
    synthesis: Any = dataclasses.field(default=None, repr=False)
    motion: str = ""
    misra: Any = dataclasses.field(default=None, repr=False)


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """A closed-loop run of one or more laws (what ``hinfgen simulate`` writes).

    ``metrics``: per law the figures of ``sim.metrics.law_metrics`` (``max_abs_e``, ``rms_e``,
    ``final_e`` per joint, ``saturation_time_any``, ``faults``, …); ``simulation``: the whole
    :class:`hinfgen.sim.experiment.Simulation` (time series per law); ``directory``: where the
    figures, ``summary.md`` and ``data.csv`` went, or ``None``; ``choices``: per H∞ law, the weights
    chosen and why; ``failures``: per failed law, why (``sim.verdict``); ``motion``: the reference
    followed; ``duration``: the simulated time (s); ``disturbance_ratios``: per H∞ law ``ratio``
    ‖z‖/‖d_τ‖ and ``bound`` γ·ρ of a run with a disturbance file, else ``None``; ``log``: the
    measurement file written, or ``None`` (none given, or the run failed).
    """

    metrics: Mapping[str, Mapping[str, Any]]
    simulation: Any = dataclasses.field(repr=False, compare=False)
    directory: Path | None = None
    warnings: tuple[str, ...] = ()
    choices: Mapping[str, str] = dataclasses.field(default_factory=dict)
    failures: Mapping[str, str] = dataclasses.field(default_factory=dict)
    motion: str = ""
    duration: float = 0.0
    disturbance_ratios: Mapping[str, Mapping[str, float]] | None = None
    log: Path | None = None

    @property
    def failed(self) -> bool:
        """True when some law's run failed (diverged, left a range, non-finite, saturated most of the run)."""
        return bool(self.failures)


@dataclasses.dataclass(frozen=True)
class Exported:
    """A robot model written as MJCF or URDF: the file, its format and what it could not hold."""

    path: Path
    format: str
    notes: tuple[str, ...]
