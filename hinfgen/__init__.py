"""hinfgen: nonlinear H-infinity PID controllers for robot manipulators as certified embedded C.

Data flows one way: robot file -> model (validated, frozen) -> dynamics (symbolic)
-> gains (certified) -> codegen (templates) -> binding (cffi) -> simulation.
"""
__version__ = "0.1.0"


def load_controller(path, **kwargs):
    """Build (cached) and load a generated controller directory with cffi."""
    from .check.binding import load_controller as _load
    return _load(path, **kwargs)
