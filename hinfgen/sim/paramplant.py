"""The plant's M(q) and V(q, q̇) + G(q) (eq. 6) as one CasADi graph *parametric in the inertial data*.

A robustness campaign integrates thousands of robots that share the geometry (DH frames, axes,
gravity) and differ in masses, centres of mass, inertias and payload. The graphs of ``plant.Plant``
fold those numbers in, so each robot would need a new graph and a new C compilation (seconds);
here they are an input vector ``phi`` instead, so one C build serves every perturbed robot of a
campaign. Per link, ``phi`` holds the ten parameters about the link origin that Newton–Euler is
linear in (Khalil & Kleinfinger, as ``dynamics.inertia``): ``m, s = m c (3), J_O (xx, xy, xz, yy,
yz, zz)``, then one armature per joint. :func:`parameters` computes them from a ``Robot``.

The recursions are the textbook ones in link frames (recursive Newton–Euler for V + G, the
composite-rigid-body algorithm for M), written here for symbolic parameters
(``kinematics.newton_euler`` folds numeric ones); the tests check them against the independent
NumPy reference.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..dynamics import kinematics as kin
from ..robot.model import Robot

#: Parameters per link in ``phi`` (m, s, J_O's six distinct entries).
LINK_PARAMETERS = 10
_J_INDEX = ((0, 1, 2), (1, 3, 4), (2, 4, 5))  # J_O[r][c] -> position among the six entries


def parameter_count(n: int) -> int:
    """Length of ``phi`` for ``n`` joints: ten per link and one armature per joint."""
    return LINK_PARAMETERS * n + n


def parameters(robot: Robot) -> np.ndarray:
    """``phi`` of ``robot`` (its links as they are; the model reduction plays no part)."""
    rows = []
    for joint in robot.joints:
        m, c, ic = float(joint.mass), np.asarray(joint.com, float), np.asarray(joint.inertia, float)
        jo = 0.5 * (ic + ic.T) + m * (float(c @ c) * np.eye(3) - np.outer(c, c))
        rows.append([m, *(m * c), jo[0, 0], jo[0, 1], jo[0, 2], jo[1, 1], jo[1, 2], jo[2, 2]])
    return np.concatenate([np.ravel(rows), [float(j.armature) for j in robot.joints]])


def _rnea(robot: Robot, poses, phi, qd, qdd, gravity: bool) -> list:
    """τ = M(q) q̈ + V(q, q̇) [+ G(q)] by recursive Newton–Euler with symbolic link parameters."""
    n = robot.ndof
    w = [0.0, 0.0, 0.0]
    alpha = [0.0, 0.0, 0.0]
    accel = [-float(g) for g in robot.gravity] if gravity else [0.0, 0.0, 0.0]
    forces, moments = [], []
    for i, joint in enumerate(robot.joints):
        base = LINK_PARAMETERS * i
        m = phi[base]
        s = [phi[base + 1 + k] for k in range(3)]
        J = [[phi[base + 4 + _J_INDEX[r][c]] for c in range(3)] for r in range(3)]
        rt, p = poses[i].rotation, poses[i].position
        u = [float(c) for c in joint.axis]
        accel = kin.matTvec(rt, kin.vadd(kin.vadd(accel, kin.cross(alpha, p)), kin.cross(w, kin.cross(w, p))))
        w_in = kin.matTvec(rt, w)
        alpha = kin.matTvec(rt, alpha)
        if joint.kind == "revolute":
            w = kin.vadd(w_in, kin.vscale(u, qd[i]))
            alpha = kin.vadd(kin.vadd(alpha, kin.vscale(u, qdd[i])), kin.cross(w_in, kin.vscale(u, qd[i])))
        else:
            w = w_in
            accel = kin.vadd(kin.vadd(accel, kin.vscale(kin.cross(w, u), 2.0 * qd[i])), kin.vscale(u, qdd[i]))
        force = kin.vadd(kin.vadd(kin.vscale(accel, m), kin.cross(alpha, s)), kin.cross(w, kin.cross(w, s)))
        moment = kin.vadd(kin.vadd(kin.matvec(J, alpha), kin.cross(w, kin.matvec(J, w))), kin.cross(s, accel))
        forces.append(force)
        moments.append(moment)
    tau = [None] * n
    f_next, n_next = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    for i in reversed(range(n)):
        joint = robot.joints[i]
        force = kin.vadd(forces[i], f_next)
        moment = kin.vadd(moments[i], n_next)
        if i + 1 < n:
            moment = kin.vadd(moment, kin.cross(poses[i + 1].position, f_next))
        u = [float(c) for c in joint.axis]
        tau[i] = kin.dot(moment if joint.kind == "revolute" else force, u) + phi[LINK_PARAMETERS * n + i] * qdd[i]
        f_next = kin.matvec(poses[i].rotation, force)
        n_next = kin.matvec(poses[i].rotation, moment)
    return tau


def _link(phi, i: int):
    base = LINK_PARAMETERS * i
    s = [phi[base + 1 + k] for k in range(3)]
    J = [[phi[base + 4 + _J_INDEX[r][c]] for c in range(3)] for r in range(3)]
    return phi[base], s, J


def _to_parent(m, s, J, rotation, position):
    """A body's (m, s, J_O) in its frame moved to the parent frame about the parent's origin
    (parallel-axis theorem with a first moment, as ``inertia._shift_to_parent``)."""
    rs = kin.matvec(rotation, s)
    rj = kin.matmul(kin.matmul(rotation, J), [list(col) for col in zip(*rotation)])
    pp, ps = kin.dot(position, position), kin.dot(position, rs)
    J2 = [
        [
            rj[a][b]
            + m * ((pp if a == b else 0.0) - position[a] * position[b])
            + ((2 * ps) if a == b else 0.0)
            - (position[a] * rs[b] + rs[a] * position[b])
            for b in range(3)
        ]
        for a in range(3)
    ]
    return m, kin.vadd(rs, kin.vscale(position, m)), J2


def _mass_crba(robot: Robot, poses, phi) -> list:
    """M(q) by the composite-rigid-body algorithm: column j is the wrench of the composite body j..n
    under a unit acceleration of joint j, carried to every joint below it (Featherstone, ch. 6)."""
    n = robot.ndof
    composite: dict[int, tuple[ca.SX, list, list]] = {}  # link i -> (m, s, J_O) of bodies i..n
    for i in reversed(range(n)):
        m, s, J = _link(phi, i)
        if i + 1 < n:
            cm, cs, cJ = _to_parent(*composite[i + 1], poses[i + 1].rotation, poses[i + 1].position)
            m, s = m + cm, kin.vadd(s, cs)
            J = [[J[a][b] + cJ[a][b] for b in range(3)] for a in range(3)]
        composite[i] = (m, s, J)
    M = [[None] * n for _ in range(n)]
    for j in range(n):
        m, s, J = composite[j]
        u = [float(c) for c in robot.joints[j].axis]
        if robot.joints[j].kind == "revolute":
            force, moment = kin.cross(u, s), kin.matvec(J, u)
        else:
            force, moment = kin.vscale(u, m), kin.cross(s, u)
        for i in range(j, -1, -1):
            if i < j:
                rotation, position = poses[i + 1].rotation, poses[i + 1].position
                force = kin.matvec(rotation, force)
                moment = kin.vadd(kin.matvec(rotation, moment), kin.cross(position, force))
            axis = [float(c) for c in robot.joints[i].axis]
            value = kin.dot(moment if robot.joints[i].kind == "revolute" else force, axis)
            M[i][j] = M[j][i] = value + (phi[LINK_PARAMETERS * n + j] if i == j else 0.0)
    return M


def terms_function(robot: Robot) -> ca.Function:
    """``plant_terms(q, q̇, phi) -> (M row-major, V + G)``: M by the composite-rigid-body algorithm
    (half the operations of n Newton–Euler passes at rest), ``V + G`` by Newton–Euler with q̈ = 0."""
    n = robot.ndof
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    phi = ca.SX.sym("phi", parameter_count(n))
    qs, qds = [q[i] for i in range(n)], [qd[i] for i in range(n)]
    p = [phi[k] for k in range(phi.shape[0])]
    poses = kin.link_poses(robot, qs, ca.cos, ca.sin)
    zeros = [0.0] * n
    M = _mass_crba(robot, poses, p)
    mass = ca.vertcat(*[ca.SX(M[i][j]) for i in range(n) for j in range(n)])
    bias = ca.vertcat(*[ca.SX(v) for v in _rnea(robot, poses, p, qds, zeros, gravity=True)])
    return ca.Function("plant_terms", [q, qd, phi], [ca.cse(ca.densify(mass)), ca.cse(ca.densify(bias))])
