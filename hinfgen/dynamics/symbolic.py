"""Symbolic dynamics of the paper: M(q), G(q), Mdot (eq. 9), N (eq. 10), C = Mdot/2 + N, V = C qd.

Two back ends behind one interface, ``derive(robot, backend)``:

* ``casadi`` (CasADi SX): fast, shares every common subexpression in its graph,
  and is what code generation reads;
* ``sympy``: readable expressions and LaTeX for reports.

M and G come from the link Jacobians (``kinematics.jacobian_mass_matrix``);
Mdot and N from the exact partial derivatives dM/dq_k. With the ``diagonal``
model reduction (the paper's section 5) M and C keep only their diagonals, so
C = diag(Mdot)/2 and N = 0.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from typing import Any

import casadi as ca
import numpy as np

from ..robot.model import Robot
from . import kinematics

BACKENDS = ("casadi", "sympy")


@dataclasses.dataclass(frozen=True, eq=False)
class Dynamics:
    """Symbolic M, G, Mdot, N, C, V of one robot in one back end.

    Matrices are n x n (CasADi SX, or SymPy Matrix), vectors n x 1; ``q`` and
    ``qd`` are the symbols they depend on.
    """

    robot: Robot
    backend: str
    q: Any
    qd: Any
    M: Any
    G: Any
    Mdot: Any
    N: Any
    C: Any
    V: Any
    seconds: float

    def evaluate(self, q, qd) -> dict[str, np.ndarray]:
        """Numeric M, G, Mdot, N, C, V at one state (G and V as flat vectors)."""
        values = self._numeric(np.asarray(q, float), np.asarray(qd, float))
        out = {k: np.array(v, dtype=float) for k, v in zip(self._NAMES, values)}
        out["G"], out["V"] = out["G"].reshape(-1), out["V"].reshape(-1)
        return out

    _NAMES = ("M", "G", "Mdot", "N", "C", "V")

    @functools.cached_property
    def _numeric(self):
        outputs = [getattr(self, k) for k in self._NAMES]
        if self.backend == "casadi":
            return ca.Function("dynamics", [self.q, self.qd], outputs)
        import sympy as sp

        return sp.lambdify([list(self.q), list(self.qd)], outputs, modules="numpy", cse=True)

    def op_counts(self) -> dict[str, int]:
        """Operations in M, C and G after common-subexpression elimination."""
        if self.backend == "casadi":
            return {
                name: ca.Function("f", [self.q, self.qd], [getattr(self, name)]).n_instructions()
                for name in ("M", "C", "G")
            }
        import sympy as sp

        out = {}
        for name in ("M", "C", "G"):
            replacements, reduced = sp.cse(list(getattr(self, name)), order="none")
            out[name] = int(sum(sp.count_ops(e) for _, e in replacements) + sum(sp.count_ops(e) for e in reduced))
        return out

    def latex(self) -> dict[str, str]:
        """LaTeX of M, G and C (SymPy back end)."""
        if self.backend != "sympy":
            raise ValueError("LaTeX needs the sympy back end")
        import sympy as sp

        return {name: sp.latex(getattr(self, name)) for name in ("M", "G", "C")}


def derive(robot: Robot, backend: str = "casadi") -> Dynamics:
    """Derive the model of ``robot`` symbolically (paper eqs. 6, 9, 10)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    start = time.perf_counter()
    n = robot.ndof
    if backend == "casadi":
        q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
        qs = [q[i] for i in range(n)]
        mass, grav = kinematics.jacobian_mass_matrix(robot, qs, ca.cos, ca.sin)
        M = _sx_matrix(mass)
        G = _sx_matrix([[g] for g in grav])
        partials = [ca.jacobian(M[:, j], q) for j in range(n)]  # partials[j][i, k] = dM_ij/dq_k

        def dM(i, j, k):
            return partials[j][i, k]
    else:
        import sympy as sp  # imported only for this back end: it costs 0.4 s at start-up

        q, qd = sp.Matrix(sp.symbols(f"q0:{n}")), sp.Matrix(sp.symbols(f"qd0:{n}"))
        mass, grav = kinematics.jacobian_mass_matrix(robot, list(q), sp.cos, sp.sin)
        M = sp.Matrix(n, n, lambda i, j: sp.sympify(mass[i][j]))
        G = sp.Matrix(n, 1, lambda i, _: sp.sympify(grav[i]))
        derivs = [M.diff(q[k]) for k in range(n)]

        def dM(i, j, k):
            return derivs[k][i, j]

    Mdot = [[sum((dM(i, j, k) * qd[k] for k in range(n)), 0) for j in range(n)] for i in range(n)]  # eq. (9)
    N = [
        [sum(((dM(i, k, j) - dM(j, k, i)) * qd[k] for k in range(n)), 0) * 0.5 for j in range(n)] for i in range(n)
    ]  # eq. (10)
    if robot.model_reduction == "diagonal":
        mass_diag = [[mass[i][j] if i == j else 0 for j in range(n)] for i in range(n)]
        Mdot = [[Mdot[i][j] if i == j else 0 for j in range(n)] for i in range(n)]
        N = [[0] * n for _ in range(n)]
        M = _sx_matrix(mass_diag) if backend == "casadi" else sp.Matrix(mass_diag)
    if backend == "casadi":
        Mdot, N = _sx_matrix(Mdot), _sx_matrix(N)
        C = 0.5 * Mdot + N
        V = ca.mtimes(C, qd)
        M, G, Mdot, N, C, V = (ca.densify(x) for x in (M, G, Mdot, N, C, V))
    else:
        Mdot, N = sp.Matrix(Mdot), sp.Matrix(N)
        C = Mdot / 2 + N
        V = C * qd
    return Dynamics(robot, backend, q, qd, M, G, Mdot, N, C, V, time.perf_counter() - start)


def _sx_matrix(rows) -> ca.SX:
    return ca.vertcat(*[ca.horzcat(*[ca.SX(v) if not isinstance(v, ca.SX) else v for v in row]) for row in rows])
