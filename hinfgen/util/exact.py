"""Exact arithmetic for the numbers that reach a generated file.

The bytes of a generated controller must depend only on its inputs and the
hinfgen version. NumPy's ``@``, ``dot``, ``einsum`` and ``linalg`` go through
BLAS/LAPACK kernels chosen at run time for the CPU (``OPENBLAS_CORETYPE``) and
through SIMD loops whose summation order differs between machines, and
``math.sin``/``math.cos``/``math.exp`` are whatever the platform's libm gives.
So every constant of a generated file (the model after DH conversion, fixed-joint
merging and base-parameter regrouping, the gains, the drive scale factors) is
computed here instead:

* numbers are ``fractions.Fraction``; a float is read as the shortest decimal
  that rounds to it (``repr``: the decimal the robot or weights file wrote), so
  sums and products of the file's values are exact;
* square roots, sines, cosines, exponentials and pi are computed by ``mpmath``
  at ``DIGITS`` significant digits in a private context, and the result is
  taken exactly as a Fraction (pure integer arithmetic: the same on every
  machine);
* ``to_float``/``to_array`` round once to double (``Fraction.__float__`` is
  correctly rounded).

Matrices are lists of rows (lists of Fractions); the sizes are 3x3, 4x4 and
n x n for n joints, so the cost is negligible next to the symbolic derivation.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Iterable, Sequence

import mpmath
import numpy as np

#: Significant digits of the mpmath results (trigonometry, square roots, exp, pi).
DIGITS = 50

_MP = mpmath.MPContext()
_MP.dps = DIGITS


def rational(value) -> Fraction:
    """The exact value of an int, Fraction, NumPy scalar, mpmath number or float (a float as the
    shortest decimal that rounds to it)."""
    if isinstance(value, Fraction):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return Fraction(int(value))
    if isinstance(value, (mpmath.mpf, _MP.mpf)):
        return _from_mp(value)
    value = float(value)
    if value != value or value in (float("inf"), float("-inf")):
        raise ValueError(f"not a finite number: {value!r}")
    return Fraction(repr(value))


def _mp(value) -> mpmath.mpf:
    q = rational(value)
    return _MP.mpf(q.numerator) / q.denominator


def _from_mp(value) -> Fraction:
    """The exact value of a finite mpmath number (its ``_mpf_`` is sign, mantissa, exponent, bits)."""
    sign, man, exp, _ = value._mpf_
    if man == 0:
        if exp != 0:
            raise ValueError(f"not a finite number: {value}")
        return Fraction(0)
    man = -int(man) if sign else int(man)
    return Fraction(man * 2**exp) if exp >= 0 else Fraction(man, 2**-exp)


def cos(angle) -> Fraction:
    return _from_mp(_MP.cos(_mp(angle)))


def sin(angle) -> Fraction:
    return _from_mp(_MP.sin(_mp(angle)))


def sqrt(value) -> Fraction:
    return _from_mp(_MP.sqrt(_mp(value)))


def exp(value) -> Fraction:
    return _from_mp(_MP.exp(_mp(value)))


def pi() -> Fraction:
    return _from_mp(+_MP.pi)


def mp_value(value) -> mpmath.mpf:
    """``value`` as a number of the private mpmath context (for iterative refinement, ``design.polish``)."""
    return _mp(value)


def mp_context() -> mpmath.MPContext:
    """The private mpmath context at ``DIGITS`` digits."""
    return _MP


# ------------------------------------------------------------------ vectors and matrices


def vector(values: Iterable) -> list[Fraction]:
    return [rational(v) for v in values]


def matrix(rows: Iterable[Iterable]) -> list[list[Fraction]]:
    return [vector(row) for row in rows]


def identity(n: int) -> list[list[Fraction]]:
    return [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]


def zeros(rows: int, cols: int) -> list[list[Fraction]]:
    return [[Fraction(0)] * cols for _ in range(rows)]


def transpose(a: Sequence[Sequence]) -> list[list]:
    return [list(col) for col in zip(*a)]


def dot(u: Sequence, v: Sequence) -> Fraction:
    return sum((x * y for x, y in zip(u, v)), Fraction(0))


def matvec(a: Sequence[Sequence], v: Sequence) -> list:
    return [dot(row, v) for row in a]


def matmul(a: Sequence[Sequence], b: Sequence[Sequence]) -> list[list]:
    columns = transpose(b)
    return [[dot(row, col) for col in columns] for row in a]


def outer(u: Sequence, v: Sequence) -> list[list]:
    return [[x * y for y in v] for x in u]


def add(a, b):
    """Entrywise sum of two vectors or two matrices."""
    if a and isinstance(a[0], list):
        return [add(x, y) for x, y in zip(a, b)]
    return [x + y for x, y in zip(a, b)]


def sub(a, b):
    if a and isinstance(a[0], list):
        return [sub(x, y) for x, y in zip(a, b)]
    return [x - y for x, y in zip(a, b)]


def scale(s, a):
    """``s`` times a vector or a matrix."""
    if a and isinstance(a[0], list):
        return [scale(s, row) for row in a]
    return [s * x for x in a]


def inverse(a: Sequence[Sequence]) -> list[list[Fraction]]:
    """Exact inverse by Gauss-Jordan elimination (first non-zero pivot); ValueError if singular."""
    n = len(a)
    work = [list(matrix([row])[0]) + [Fraction(int(i == j)) for j in range(n)] for i, row in enumerate(a)]
    for col in range(n):
        pivot = next((r for r in range(col, n) if work[r][col] != 0), None)
        if pivot is None:
            raise ValueError("singular matrix")
        work[col], work[pivot] = work[pivot], work[col]
        p = work[col][col]
        work[col] = [x / p for x in work[col]]
        for r in range(n):
            if r != col and work[r][col] != 0:
                f = work[r][col]
                work[r] = [x - f * y for x, y in zip(work[r], work[col])]
    return [row[n:] for row in work]


def eigenvalue_range(symmetric) -> tuple[Fraction, Fraction]:
    """Smallest and largest eigenvalue of a symmetric matrix (mpmath's ``eigsy`` at ``DIGITS`` digits)."""
    values = _MP.eigsy(_MP.matrix([[_mp(v) for v in row] for row in symmetric]), eigvals_only=True)
    values = [_from_mp(v) for v in values]
    return min(values), max(values)


# ------------------------------------------------------------------ the one rounding


def to_float(value) -> float:
    """Round an exact value once to the nearest double."""
    return float(rational(value))


def to_array(values) -> np.ndarray:
    """A vector or matrix of exact values rounded once, entry by entry, to a float array."""
    if len(values) and isinstance(values[0], (list, tuple, np.ndarray)):
        return np.array([[to_float(v) for v in row] for row in values], dtype=float)
    return np.array([to_float(v) for v in values], dtype=float)
