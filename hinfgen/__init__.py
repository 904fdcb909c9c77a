"""hinfgen: nonlinear H-infinity PID controllers for robot manipulators as certified embedded C.

One sub-package per pipeline stage, imports flowing one way (``tests/test_layout.py``):
util <- robot <- dynamics <- ident <- export <- design <- targets <- codegen <- check <- sim
<- bench <- commands.
"""
__version__ = "0.1.0"


def load_controller(path, **kwargs):
    """Build (cached) and load a generated controller directory with cffi."""
    from .check.binding import load_controller as _load
    return _load(path, **kwargs)
