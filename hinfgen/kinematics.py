"""Scalar-level symbolic kinematics and Newton–Euler, shared by the CasADi and SymPy back ends.

Everything works on plain Python lists of scalar expressions, so the same code
builds CasADi SX graphs and SymPy expressions. Python numbers are kept as
numbers until they meet a symbol, and the helpers drop exact zeros and ones,
so that the DH zeros and the +-pi/2 twists (snapped to exact 0/+-1 by the
robot file reader) fold away instead of reaching the generated C.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

Number = (int, float)


def _num(x) -> bool:
    return isinstance(x, Number)


def add(a, b):
    if _num(a) and a == 0:
        return b
    if _num(b) and b == 0:
        return a
    return a + b


def sub(a, b):
    if _num(b) and b == 0:
        return a
    if _num(a) and a == 0:
        return neg(b)
    return a - b


def neg(a):
    return -a


def mul(a, b):
    if _num(a):
        if a == 0:
            return 0.0
        if a == 1:
            return b
        if a == -1:
            return neg(b)
    if _num(b):
        if b == 0:
            return 0.0
        if b == 1:
            return a
        if b == -1:
            return neg(a)
    return a * b


def dot(u: Sequence, v: Sequence):
    total = 0.0
    for a, b in zip(u, v):
        total = add(total, mul(a, b))
    return total


def matvec(m: Sequence[Sequence], v: Sequence) -> list:
    return [dot(row, v) for row in m]


def matTvec(m: Sequence[Sequence], v: Sequence) -> list:
    return [dot([m[r][c] for r in range(3)], v) for c in range(3)]


def matmul(a: Sequence[Sequence], b: Sequence[Sequence]) -> list:
    return [[dot(a[i], [b[k][j] for k in range(3)]) for j in range(3)] for i in range(3)]


def cross(u: Sequence, v: Sequence) -> list:
    return [sub(mul(u[1], v[2]), mul(u[2], v[1])),
            sub(mul(u[2], v[0]), mul(u[0], v[2])),
            sub(mul(u[0], v[1]), mul(u[1], v[0]))]


def vadd(u, v):
    return [add(a, b) for a, b in zip(u, v)]


def vscale(u, s):
    return [mul(a, s) for a in u]


def axis_rotation(axis: Sequence[float], c, s) -> list:
    """Rotation by the angle with cosine ``c`` and sine ``s`` about the unit ``axis``:
    R = c (I - u u^T) + s [u]x + u u^T (exact in the zeros of u)."""
    u = [float(a) for a in axis]
    skew = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]]
    out = []
    for i in range(3):
        row = []
        for j in range(3):
            outer = u[i] * u[j]
            row.append(add(add(mul(c, (1.0 if i == j else 0.0) - outer), mul(s, skew[i][j])), outer))
        out.append(row)
    return out


@dataclass
class LinkPose:
    """Pose of one link of the chain, everything as symbolic scalars."""

    rotation: list  # 3x3, parent link -> this link (columns: this link's axes in the parent)
    position: list  # 3, origin of this link in the parent frame


def link_poses(robot, q: Sequence, cos: Callable, sin: Callable) -> list[LinkPose]:
    """Parent-to-link transforms origin_i @ motion(axis_i, q_i) of every link (model.py)."""
    poses = []
    for joint, qi in zip(robot.joints, q):
        origin_r = [[float(v) for v in row[:3]] for row in joint.origin[:3]]
        origin_p = [float(v) for v in joint.origin[:3, 3]]
        if joint.kind == "revolute":
            rotation = matmul(origin_r, axis_rotation(joint.axis, cos(qi), sin(qi)))
            position = origin_p
        else:
            rotation = origin_r
            position = vadd(origin_p, matvec(origin_r, vscale([float(a) for a in joint.axis], qi)))
        poses.append(LinkPose(rotation, position))
    return poses


def world_poses(poses: Sequence[LinkPose]) -> list[tuple[list, list]]:
    """Base-frame rotation and position of every link frame."""
    rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    position = [0.0, 0.0, 0.0]
    out = []
    for pose in poses:
        position = vadd(position, matvec(rotation, pose.position))
        rotation = matmul(rotation, pose.rotation)
        out.append((rotation, position))
    return out


def newton_euler(robot, poses: Sequence[LinkPose], links: Sequence, velocities: tuple | None,
                 qdd: Sequence, gravity: bool) -> list:
    """Recursive Newton–Euler in link frames (eq. 6) with the Christoffel product.

    Returns ``M(q) qdd + C(q, a) b [+ G(q)]`` for ``velocities = (a, b)`` (no velocity
    terms for ``None``), C the Christoffel matrix (eqs. 9, 10). ``C(q, a) b`` is the
    symmetric bilinear form B(a, b) with B(w, w) = V(q, w), so every product P(w, w)
    of two velocity terms of the textbook recursion becomes P(a, h) + P(h, a) with
    h = b / 2; the linear chain (accelerations, forces) and the backward pass run
    once. With ``(qd, qd)`` this is the plain inverse dynamics.

    ``links`` holds each link's parameters about its frame origin (``inertia.LinkInertia``:
    m, s = m c, J_O), so the link wrench is ``F = m a + alpha x s + w x (w x s)``,
    ``N = J_O alpha + w x J_O w + s x a`` with ``a`` the acceleration of the origin
    (Khalil & Kleinfinger); zero parameters (e.g. regrouped ones, ``inertia.base_parameters``)
    fold away.
    """
    n = robot.ndof
    if velocities is None:
        rates = []
    else:
        a, b = velocities
        rates = [list(a), [mul(0.5, x) for x in b]]
    omegas = [[0.0, 0.0, 0.0] for _ in rates]

    def double_cross(p):
        """wa x (wh x p) + wh x (wa x p) = wh (wa.p) + wa (wh.p) - 2 p (wa.wh)."""
        if not rates:
            return [0.0, 0.0, 0.0]
        wa, wh = omegas
        both = dot(wa, wh)
        return vadd(vadd(vscale(wh, dot(wa, p)), vscale(wa, dot(wh, p))), [mul(-2.0 * c, both) for c in p])

    def gyroscopic(inertia):
        """wa x (J wh) + wh x (J wa), unchanged by J -> J - lam I: lam zeros the most diagonal entries."""
        if not rates:
            return [0.0, 0.0, 0.0]
        diagonal = [inertia[k][k] for k in range(3)]
        lam = max([0.0] + diagonal, key=diagonal.count)
        shifted = [[v - (lam if r == c else 0.0) for c, v in enumerate(row)] for r, row in enumerate(inertia)]
        wa, wh = omegas
        return vadd(cross(wa, matvec(shifted, wh)), cross(wh, matvec(shifted, wa)))

    alpha = [0.0, 0.0, 0.0]
    accel = [-float(g) for g in robot.gravity] if gravity else [0.0, 0.0, 0.0]
    forces, moments = [], []
    for i in range(n):
        joint, pose, link = robot.joints[i], poses[i], links[i]
        u = [float(c) for c in joint.axis]
        rt = pose.rotation
        coriolis = double_cross(pose.position)
        accel = matTvec(rt, vadd(vadd(accel, cross(alpha, pose.position)), coriolis))
        revolute = joint.kind == "revolute"
        alpha = vadd(matTvec(rt, alpha), vscale(u, qdd[i])) if revolute else matTvec(rt, alpha)
        omegas_in = [matTvec(rt, omega) for omega in omegas]
        if rates:
            (wa, wh), (ra, rh) = omegas_in, rates
            transport = vadd(vscale(cross(wa, u), rh[i]), vscale(cross(wh, u), ra[i]))
            if revolute:
                alpha = vadd(alpha, transport)
            else:
                accel = vadd(accel, vscale(transport, 2.0))
        omegas = [vadd(w, vscale(u, r[i])) if revolute else w for w, r in zip(omegas_in, rates)]
        if not revolute:
            accel = vadd(accel, vscale(u, qdd[i]))
        first = list(link.first_moment)
        inertia = [list(row) for row in link.inertia]
        force = vadd(vadd(vscale(accel, link.mass), cross(alpha, first)),
                     double_cross(first))
        moment = vadd(vadd(matvec(inertia, alpha), cross(first, accel)),
                      gyroscopic(inertia))
        forces.append(force)
        moments.append(moment)
    tau = [None] * n
    f_next, n_next = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    for i in reversed(range(n)):
        joint = robot.joints[i]
        force = vadd(forces[i], f_next)
        moment = vadd(moments[i], n_next)
        if i + 1 < n:
            moment = vadd(moment, cross(poses[i + 1].position, f_next))
        u = [float(c) for c in joint.axis]
        tau[i] = dot(moment if joint.kind == "revolute" else force, u)
        f_next = matvec(poses[i].rotation, force)
        n_next = matvec(poses[i].rotation, moment)
    return tau


def jacobian_mass_matrix(robot, q: Sequence, cos: Callable, sin: Callable) -> tuple[list, list]:
    """M(q) and G(q) from the link Jacobians (energy form, eq. 6):
    M = sum_k m_k Jv_k^T Jv_k + Jw_k^T R_k I_k R_k^T Jw_k,  G = -sum_k m_k Jv_k^T g."""
    n = robot.ndof
    poses = link_poses(robot, q, cos, sin)
    world = world_poses(poses)
    axes, anchors = [], []
    parent_r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    parent_p = [0.0, 0.0, 0.0]
    for i, joint in enumerate(robot.joints):
        origin_r = [[float(v) for v in row[:3]] for row in joint.origin[:3]]
        joint_r = matmul(parent_r, origin_r)
        axes.append(matvec(joint_r, [float(a) for a in joint.axis]))
        anchors.append(vadd(parent_p, matvec(parent_r, [float(v) for v in joint.origin[:3, 3]])))
        parent_r, parent_p = world[i]
    mass = [[0.0] * n for _ in range(n)]
    grav = [0.0] * n
    g = [float(v) for v in robot.gravity]
    for k, joint in enumerate(robot.joints):
        rotation, position = world[k]
        com = vadd(position, matvec(rotation, [float(c) for c in joint.com]))
        jv, jw = [], []
        for j in range(n):
            if j > k:
                jv.append([0.0] * 3)
                jw.append([0.0] * 3)
            elif robot.joints[j].kind == "revolute":
                jv.append(cross(axes[j], [sub(a, b) for a, b in zip(com, anchors[j])]))
                jw.append(axes[j])
            else:
                jv.append(axes[j])
                jw.append([0.0] * 3)
        inertia_local = [[float(v) for v in row] for row in joint.inertia]
        inertia_world = matmul(matmul(rotation, inertia_local), [list(r) for r in zip(*rotation)])
        m_k = float(joint.mass)
        for i in range(n):
            iw_i = matvec(inertia_world, jw[i])
            for j in range(i, n):
                term = add(mul(m_k, dot(jv[i], jv[j])), dot(jw[j], iw_i))
                mass[i][j] = add(mass[i][j], term)
            grav[i] = sub(grav[i], mul(m_k, dot(jv[i], g)))
    for i in range(n):
        for j in range(i):
            mass[i][j] = mass[j][i]
    return mass, grav
