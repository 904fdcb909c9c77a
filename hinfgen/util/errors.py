"""Errors that reach the user as a clear message and exit code 2, never a traceback."""

from __future__ import annotations

import dataclasses
import numbers


def shown(value) -> str:
    """``value`` as a message shows it: a number (NumPy's included) as Python writes it, ``0.5``,
    never a NumPy repr ``np.float64(0.5)``; anything else as its repr (``'abc'``, ``None``)."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return repr(int(value))
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return repr(float(value))
    return repr(value)


class HinfgenError(Exception):
    """An input the user can fix. ``str(err)`` is the whole message."""

    exit_code = 2


@dataclasses.dataclass(frozen=True)
class Problem:
    """One thing wrong with an input file: where it is and what is allowed."""

    file: str
    line: int | None
    field: str
    message: str

    def __str__(self) -> str:
        where = self.file if self.line is None else f"{self.file}:{self.line}"
        return f"{where}: {self.field}: {self.message}" if self.field else f"{where}: {self.message}"


class InputFileError(HinfgenError):
    """Every problem found in one input file (robot file, weights file, URDF)."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))
