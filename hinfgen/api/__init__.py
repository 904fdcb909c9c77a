"""The public Python API of hinfgen: the pipeline as functions, re-exported from ``hinfgen``.

``load_robot`` → ``gains`` → ``generate`` → ``load_controller`` (and ``model``, ``verify``,
``simulate``, ``export_robot``), each the function behind the command of the same name (``docs/api.md``).
The results are frozen: :class:`~hinfgen.design.gains.Design`, :class:`~hinfgen.check.compare.Report`
and those of :mod:`hinfgen.api.results`.
"""

from .functions import export_robot, gains, generate, load_controller, load_robot, model, simulate, verify
from .results import Exported, Generated, ModelSummary, SimulationResult

__all__ = [
    "load_robot",
    "model",
    "gains",
    "generate",
    "verify",
    "simulate",
    "export_robot",
    "load_controller",
    "ModelSummary",
    "Generated",
    "SimulationResult",
    "Exported",
]
