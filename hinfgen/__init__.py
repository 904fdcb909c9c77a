"""hinfgen: nonlinear H-infinity PID controllers for robot manipulators as certified embedded C.

One sub-package per pipeline stage, imports flowing one way (``tests/test_layout.py``):
util <- robot <- dynamics <- ident <- export <- design <- targets <- codegen <- check <- sim
<- campaign <- bench <- api <- commands.

The public API (``docs/api.md``) is re-exported here from :mod:`hinfgen.api`, and imported only
when first used, so that ``import hinfgen`` (and ``hinfgen --version``) loads no numerical library::

    robot = hinfgen.load_robot("rm10")
    design = hinfgen.gains(robot)                   # the paper's Table 2, certified
    out = hinfgen.generate(robot, design, "build/rm10")
    controller = hinfgen.load_controller(out.directory)
"""

__version__ = "0.1.0"

#: The names of :mod:`hinfgen.api` that ``hinfgen`` re-exports (its ``__all__``; not imported from it, so
#: that ``import hinfgen`` stays light: ``tests/api/test_api.py`` keeps the two equal).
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


def __getattr__(name: str):
    if name in __all__:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'hinfgen' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
