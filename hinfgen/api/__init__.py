"""The public Python API of hinfgen: the pipeline as functions, re-exported from ``hinfgen``.

``load_robot`` → ``gains`` (or ``synthesise``) → ``generate`` → ``load_controller`` (and ``model``,
``verify``, ``simulate``, ``export_robot``), each the function behind the command of the same name
(``docs/api.md``); the commands only parse their options, call these and print what they return.
The results are frozen: :class:`~hinfgen.design.gains.Design`,
:class:`~hinfgen.design.synthesis.Synthesis`, :class:`~hinfgen.check.compare.Report` and those of
:mod:`hinfgen.api.results`.
"""

from .functions import export_robot, gains, generate, load_controller, load_robot, model, synthesise, verify
from .results import Exported, Generated, ModelSummary, SimulationResult
from .simulation import simulate

__all__ = [
    "load_robot",
    "model",
    "gains",
    "synthesise",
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
