"""Exact rigid-body arithmetic shared by the robot-file readers (DH, URDF) and the exports.

Homogeneous transforms ``rot_x``, ``rot_z``, ``trans``; ``snap`` (entries 0 or +-1 up to
rounding made exact); ``move_inertia`` (a COM and inertia moved to another frame) and
``combine_bodies`` (the parallel-axis theorem). All in ``util.exact`` arithmetic: the bytes of
the generated C must not depend on BLAS or libm. ``C_IDENTIFIER``: what a robot's name (its C
prefix) may be.
"""

from __future__ import annotations

import re

import numpy as np

from ..util import exact

C_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
SNAP_TOLERANCE = 1e-12


def rot_x(angle) -> list:
    c, s = exact.cos(angle), exact.sin(angle)
    return exact.matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def rot_z(angle) -> list:
    c, s = exact.cos(angle), exact.sin(angle)
    return exact.matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def trans(x, y, z) -> list:
    out = exact.identity(4)
    for k, v in enumerate((x, y, z)):
        out[k][3] = exact.rational(v)
    return out


def snap(matrix) -> list:
    """Make entries that are 0 or +-1 up to rounding (cos(pi/2) = 6e-17) exact, so that the
    symbolic derivation folds them away (a vector or a matrix, exact values returned)."""

    def one(v):
        v = exact.rational(v)
        for target in (0, 1, -1):
            if abs(v - target) < SNAP_TOLERANCE:
                return exact.rational(target)
        return v

    if len(matrix) and isinstance(matrix[0], (list, tuple, np.ndarray)):
        return [[one(v) for v in row] for row in matrix]
    return [one(v) for v in matrix]


def move_inertia(transform, com, inertia):
    """Express a COM and inertia given in frame B in frame A, for ``transform`` = A<-B (exact)."""
    t = exact.matrix(transform)
    rotation = [row[:3] for row in t[:3]]
    com = exact.add(exact.matvec(rotation, exact.vector(com)), [row[3] for row in t[:3]])
    return com, exact.matmul(exact.matmul(rotation, exact.matrix(inertia)), exact.transpose(rotation))


def combine_bodies(m1, c1, i1, m2, c2, i2):
    """One rigid body from two in the same frame (parallel-axis theorem), exact:
    (mass, com, inertia about the com)."""
    m1, m2 = exact.rational(m1), exact.rational(m2)
    c1, c2 = exact.vector(c1), exact.vector(c2)
    mass = m1 + m2
    com = exact.scale(1 / mass, exact.add(exact.scale(m1, c1), exact.scale(m2, c2)))

    def shift(m, c):
        r = exact.sub(c, com)
        return exact.scale(m, exact.sub(exact.scale(exact.dot(r, r), exact.identity(3)), exact.outer(r, r)))

    total = exact.add(exact.add(exact.matrix(i1), shift(m1, c1)), exact.add(exact.matrix(i2), shift(m2, c2)))
    return mass, com, total
