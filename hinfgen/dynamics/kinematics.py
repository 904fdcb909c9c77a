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


def _term(a, b) -> tuple:
    """The product a b as (constant coefficient, expression); a number for a constant product."""
    if _num(a) and _num(b):
        return 1.0, a * b
    if _num(a):
        return float(a), b
    if _num(b):
        return float(b), a
    return 1.0, a * b


def lincomb(terms) -> object:
    """sum c_k x_k over (c_k, x_k) with constant c_k: the coefficients of one expression x are
    added, then the terms of equal |c| are added before their one multiplication
    (c x + c y = c (x + y)), groups in order of first appearance; numeric x_k fold into one
    constant."""
    constant = 0.0
    merged: dict = {}  # expression key -> [coefficient, expression], in order of first appearance
    for c, x in terms:
        c = float(c)
        if c == 0:
            continue
        if _num(x):
            constant += c * x
            continue
        entry = merged.setdefault(_key(x), [0.0, x])
        entry[0] += c
    groups: dict[float, list] = {}
    for c, x in merged.values():
        if c != 0:
            groups.setdefault(abs(c), []).append((c > 0, x))
    parts = [(True, constant)] if constant else []
    for size, members in groups.items():
        plus = [x for positive, x in members if positive]
        minus = [x for positive, x in members if not positive]
        if plus:
            parts.append((True, mul(size, _signed_sum(plus, minus))))
        else:
            parts.append((False, mul(size, _signed_sum(minus, []))))
    return _signed_sum([x for positive, x in parts if positive], [x for positive, x in parts if not positive])


def _key(x):
    """The identity of a symbolic scalar: CasADi's node, or the SymPy expression itself."""
    return ("sx", x.element_hash()) if hasattr(x, "element_hash") else x


def _signed_sum(plus: list, minus: list):
    total = 0.0
    for x in plus:
        total = add(total, x)
    for x in minus:
        total = sub(total, x)
    return total


def dot(u: Sequence, v: Sequence):
    return lincomb(_term(a, b) for a, b in zip(u, v))


def matvec(m: Sequence[Sequence], v: Sequence) -> list:
    return [dot(row, v) for row in m]


def matTvec(m: Sequence[Sequence], v: Sequence) -> list:
    return [dot([m[r][c] for r in range(3)], v) for c in range(3)]


def matmul(a: Sequence[Sequence], b: Sequence[Sequence]) -> list:
    return [[dot(a[i], [b[k][j] for k in range(3)]) for j in range(3)] for i in range(3)]


def cross(u: Sequence, v: Sequence) -> list:
    return _summed(_cross_terms(u, v))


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


#: The distinct entries of a symmetric 3x3 matrix, in the order ``velocity_products`` returns them.
SYMMETRIC_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
LEVI_CIVITA = {(0, 1, 2): 1.0, (1, 2, 0): 1.0, (2, 0, 1): 1.0, (0, 2, 1): -1.0, (2, 1, 0): -1.0, (1, 0, 2): -1.0}


def velocity_products(wa: Sequence, wh: Sequence, known: dict | None = None) -> list:
    """The entries of Pi = wa wh^T + wh wa^T: T_i = wa_i wh_i (Pi_ii = 2 T_i) for the
    diagonal pairs and S_ij = wa_i wh_j + wa_j wh_i (= Pi_ij) for the others; ``known`` gives
    entries already computed (pair -> expression)."""
    known = known or {}
    return [
        known[(i, j)] if (i, j) in known else mul(wa[i], wh[i]) if i == j else add(mul(wa[i], wh[j]), mul(wa[j], wh[i]))
        for i, j in SYMMETRIC_PAIRS
    ]


def _coordinate_index(axis: Sequence[float]) -> int | None:
    """k when the axis is +-e_k exactly, else None."""
    nonzero = [k for k, v in enumerate(axis) if v != 0]
    return nonzero[0] if len(nonzero) == 1 else None


@dataclass
class _Spread:
    """The angular velocities of a link are ``direction`` sigma_t plus a part tau_t along e_axis only
    (t = a, h; no such part for ``axis`` None); ``along`` holds the terms of
    P = sigma_a tau_h + tau_a sigma_h, so that Pi's entries (j, axis) are direction_j P; the
    angular acceleration is ``direction`` times the first joint's acceleration ``accel`` plus
    P direction x e_axis plus a part along e_axis."""

    direction: list
    sigmas: list
    axis: int | None
    along: list
    accel: object


def _spread_direction(spread: _Spread | None, rt: Sequence[Sequence], k: int):
    """(r', s) with r' = R^T r when the previous link's angular velocities r sigma_t + e_m tau_t
    (``spread``) reach this link as r' sigma_t off its axis e_k and s tau_t along it: R e_k = s e_m
    (s = +-1; s = 1 without an axis part) and r'_k = 0 exactly; else None."""
    if spread is None:
        return None
    m, sign = spread.axis, 1.0
    if m is not None:
        column = [rt[row][k] for row in range(3)]  # R e_k
        if not all(_num(c) and c == (c if row == m else 0) for row, c in enumerate(column)) or abs(column[m]) != 1:
            return None
        sign = float(column[m])
    direction = matTvec(rt, spread.direction)
    return (direction, sign) if _num(direction[k]) and direction[k] == 0 else None


def _share(pair: tuple[int, int], i: int, j: int) -> float:
    """Pi_ij per unit of the entry of ``pair``."""
    if (min(i, j), max(i, j)) != pair:
        return 0.0
    return 2.0 if i == j else 1.0


def double_cross_terms(products, p: Sequence) -> list[list]:
    """wa x (wh x p) + wh x (wa x p) = Pi p - tr(Pi) p from the Pi entries, as the terms of each
    component (none without products); a constant p (the usual case) gives constant coefficients
    of the entries."""
    if products is None:
        return [[], [], []]
    if all(_num(c) for c in p):
        p = [float(c) for c in p]
        return _combine_terms(
            products,
            [
                [
                    sum(_share(pair, i, j) * p[j] for j in range(3)) - (2.0 * p[i] if pair[0] == pair[1] else 0.0)
                    for pair in SYMMETRIC_PAIRS
                ]
                for i in range(3)
            ],
        )
    entry = dict(zip(SYMMETRIC_PAIRS, products))
    pi = [
        [mul(_share((min(i, j), max(i, j)), i, j), entry[(min(i, j), max(i, j))]) for j in range(3)] for i in range(3)
    ]
    trace = add(add(pi[0][0], pi[1][1]), pi[2][2])
    return [[(1.0, sub(dot(pi[i], p), mul(trace, p[i])))] for i in range(3)]


def gyroscopic_coefficients(inertia: Sequence[Sequence[float]]) -> list[list[float]]:
    """wa x (J wh) + wh x (J wa), component i = sum eps_ijk J_kl Pi_jl, as coefficients of the Pi
    entries (an isotropic part of J drops out exactly)."""
    out = []
    for i in range(3):
        row = []
        for pair in SYMMETRIC_PAIRS:
            total = 0.0
            for (a, j, k), sign in LEVI_CIVITA.items():
                if a == i:
                    total += sign * sum(float(inertia[k][l]) * _share(pair, j, l) for l in range(3))
            row.append(total)
        out.append(row)
    return out


def _combine_terms(products, coefficients: list[list[float]]) -> list[list]:
    """The terms of the vector coefficients @ products (none without velocity products)."""
    if products is None:
        return [[], [], []]
    return [list(zip(row, products)) for row in coefficients]


def _vector_terms(v: Sequence, scale=1.0) -> list[list]:
    return [[_term(scale, x)] for x in v]


def _cross_terms(u: Sequence, v: Sequence) -> list[list]:
    """The terms of each component of u x v."""
    out = []
    for j, k in ((1, 2), (2, 0), (0, 1)):
        (c1, x1), (c2, x2) = _term(u[j], v[k]), _term(u[k], v[j])
        out.append([(c1, x1), (-c2, x2)])
    return out


def _matvec_terms(m: Sequence[Sequence], v: Sequence) -> list[list]:
    return [[_term(a, b) for a, b in zip(row, v)] for row in m]


def _joined(*parts: list[list]) -> list[list]:
    """Per component, the terms of all ``parts`` (the vector sum, not yet added up)."""
    return [[t for part in parts for t in part[k]] for k in range(3)]


def _summed(terms: list[list]) -> list:
    return [lincomb(t) for t in terms]


def _axisymmetric(link, axis: Sequence[float]) -> bool:
    """Whether the link's parameters are invariant under rotations about its joint axis, a
    coordinate axis e_k: the first moment along it and J_O = lam (I - e_k e_k^T) + mu e_k e_k^T
    (compared exactly: the parameters are rounded once, ``inertia.LinkInertia``)."""
    k = _coordinate_index(axis)
    if k is None:
        return False
    i, j = (k + 1) % 3, (k + 2) % 3
    inertia = link.inertia
    return (
        link.first_moment[i] == 0
        and link.first_moment[j] == 0
        and inertia[i][i] == inertia[j][j]
        and all(inertia[r][c] == 0 for r in range(3) for c in range(3) if r != c)
    )


def _axis_moment_only_here(robot, i: int) -> bool:
    """Whether the moment of joint i's wrench along its (revolute) axis reaches no other torque:
    for the first joint, and for the second when its axis (constant in the first link's frame)
    is orthogonal to the first's; the torque is then one linear combination with the armature's
    term."""
    if i == 0:
        return True
    first, second = robot.joints[0], robot.joints[1]
    if i != 1 or first.kind != "revolute":
        return False
    origin = [[float(v) for v in row[:3]] for row in second.origin[:3]]
    return dot([float(c) for c in first.axis], matvec(origin, [float(c) for c in second.axis])) == 0


def _first_axis_chain(robot, rotations: Sequence[Sequence[Sequence]]) -> list[tuple[list, float]]:
    """(r_i, s_i) for the links i = 0..K (0-based) of the chain: r_i = R_i^T r_{i-1}, the first
    (revolute) joint's axis in link i's frame (r_0 = u_0), off joint i's coordinate axis e_k
    (r_i,k = 0 exactly), and for i >= 2 joint i parallel to joint i - 1 (on e_m): R_i e_k = s_i e_m,
    s_i = +-1 (s_1 = 1); empty when there is no link 1 in it."""
    joints = robot.joints
    if len(joints) < 2 or joints[0].kind != "revolute":
        return []
    chain = [([float(c) for c in joints[0].axis], 1.0)]
    for i in range(1, len(joints)):
        k = _coordinate_index(joints[i].axis) if joints[i].kind == "revolute" else None
        if k is None:
            break
        rt, sign = rotations[i], 1.0
        if i >= 2:
            m = _coordinate_index(joints[i - 1].axis)
            assert m is not None  # joint i - 1 is in the chain
            column = [rt[row][k] for row in range(3)]  # R e_k
            if not all(_num(c) and c == (c if row == m else 0) for row, c in enumerate(column)) or abs(column[m]) != 1:
                break
            sign = float(column[m])
        direction = matTvec(rt, chain[-1][0])
        if not (_num(direction[k]) and direction[k] == 0):
            break
        chain.append((direction, sign))
    return chain if len(chain) > 1 else []


def _lever_terms(robot, poses: Sequence[LinkPose], chain: list, i: int, force: Sequence) -> list[list]:
    """The terms of p x R f as they reach r_{i-1} . n_{i-1}, per component, for the force f of link
    i (a parallel joint, i >= 2) in its own frame at p (``_first_axis_chain``): with R e_k = s e_m
    (k, m the joints' axes), p = p_m e_m + p_perp and r_{i-1}, r_i off the axes,
    r_{i-1} x p = p_m r_{i-1} x e_m + (r_{i-1} . (p_perp x e_m)) e_m, and a rotation keeps cross
    products, so r_{i-1} . (p x R f) = r_i . (s p_m e_k x f) + r_{i-1} . (s f_k (p_perp x e_m)):
    the first part (``own``) joins link i's moment, the second link i - 1's."""
    s = chain[i][1]
    m, k = _coordinate_index(robot.joints[i - 1].axis), _coordinate_index(robot.joints[i].axis)
    assert m is not None and k is not None  # both joints are in the chain
    p = [float(c) for c in poses[i].position]
    axis_k = [1.0 if j == k else 0.0 for j in range(3)]
    own = [[(s * p[m] * c, x) for c, x in terms] for terms in _cross_terms(axis_k, force)]
    lever = cross([0.0 if j == m else p[j] for j in range(3)], [1.0 if j == m else 0.0 for j in range(3)])
    return [own, [[(s * float(lever[j]), force[k])] for j in range(3)]]


def _frame_rotation(robot, poses: Sequence[LinkPose], links: Sequence, i: int) -> list:
    """The rotation from link i - 1's frame to the frame of link i's wrench: the joint's, but for an
    axisymmetric last link (revolute) the one before the joint's own rotation (its wrench does not
    depend on it)."""
    joint = robot.joints[i]
    if i == robot.ndof - 1 and joint.kind == "revolute" and _axisymmetric(links[i], joint.axis):
        return [[float(v) for v in row[:3]] for row in joint.origin[:3]]
    return poses[i].rotation


def _spread_reaches_next(robot, poses: Sequence[LinkPose], links: Sequence, i: int, spread) -> bool:
    """Whether no other link needs link i's angular velocities off its axis: it is the last link, or
    the next one takes them as a spread direction times sigma (``_spread_direction``)."""
    if i + 1 == robot.ndof:
        return True
    joint = robot.joints[i + 1]
    k = _coordinate_index(joint.axis) if joint.kind == "revolute" else None
    return k is not None and _spread_direction(spread, _frame_rotation(robot, poses, links, i + 1), k) is not None


def newton_euler(
    robot, poses: Sequence[LinkPose], links: Sequence, velocities: tuple | None, qdd: Sequence, gravity: bool
) -> list:
    """Recursive Newton–Euler in link frames (eq. 6) with the Christoffel product.

    Returns ``M(q) qdd + C(q, a) b [+ G(q)]`` for ``velocities = (a, b)`` (no velocity
    terms for ``None``), C the Christoffel matrix (eqs. 9, 10). M includes each joint's
    drive armature I_a (link side, constant): ``I_a,i qdd_i`` is added to tau_i, its own
    base parameter (a constant diagonal term leaves Mdot and C unchanged). ``C(q, a) b`` is the
    symmetric bilinear form B(a, b) with B(w, w) = V(q, w), so every product P(w, w)
    of two velocity terms of the textbook recursion becomes P(a, h) + P(h, a) with
    h = b / 2; the linear chain (accelerations, forces) and the backward pass run
    once. With ``(qd, qd)`` this is the plain inverse dynamics. The products of the
    two angular velocities of a link enter only through the symmetric matrix
    Pi = w_a w_h^T + w_h w_a^T (``velocity_products``), shared by the link's force,
    its moment and the next link's acceleration, each a constant linear map of Pi. While the
    angular velocities are r sigma_t plus a part along the joint axis (r a unit vector off the
    axis: after the first revolute joint, and along joints parallel to the previous one), the
    transport term takes one product r_j c per velocity pair, c = sigma_a h_i + a_i sigma_h (a_i,
    h_i joint i's rates), the entries (j, k) of Pi are r_j P with P = sigma_a tau_h + tau_a sigma_h,
    the signed sum of the c of the parallel joints so far (``_Spread``), and the off-axis entries are
    twice one product and sigma_a sigma_h less another (``_spread_direction``); when no other link
    needs the link's angular velocities off its axis (the next one is spread too, or there is
    none) those products are r_j r_l sigma_a sigma_h and r_j^2 sigma_a sigma_h
    (``_spread_reaches_next``).
    The angular acceleration is then r qdd_1 + P r x e_k plus its part along the axis (the
    transports of the parallel joints are P's terms), so after a parallel joint its components
    off the axis take r_j qdd_1 and the products r_l P of Pi, not the rotation of the parent's.

    ``links`` holds each link's parameters about its frame origin (``inertia.LinkInertia``:
    m, s = m c, J_O), so the link wrench is ``F = m a + alpha x s + w x (w x s)``,
    ``N = J_O alpha + w x J_O w + s x a`` with ``a`` the acceleration of the origin
    (Khalil & Kleinfinger); zero parameters (e.g. regrouped ones, ``inertia.base_parameters``)
    fold away. Each component of a sum of such vectors (the origin's acceleration before its
    rotation, F, N, and the backward pass's wrench sums) is one linear combination with constant
    coefficients (``lincomb``): the terms of equal coefficient, wherever they come from, share
    one multiplication.

    The first (revolute) joint's torque is the moment of link 1's wrench along its axis u_1; only
    that component of link 1's moment is needed, and when joint 2 is perpendicular to u_1 (on a
    coordinate axis) and the joints 3..K are parallel to joint 2, u_1 is r_i in link i's frame
    (``_first_axis_chain``), so the backward pass carries the scalar r_i . n_i = r_i . N_i +
    r_{i+1} . n_{i+1} + r_i . (p_{i+1} x R_{i+1} f_{i+1}) instead of rotating each of these links'
    moments off their axes into the parent frame; the last term, from the child's force in its own
    frame, is one part along r_i and one along r_{i+1} (``_lever_terms``), each a term of that
    link's moment components before their one product with r.
    """
    n = robot.ndof
    if velocities is None:
        rates = []
    else:
        a, b = velocities
        rates = [list(a), [mul(0.5, x) for x in b]]
    omegas = [[0.0, 0.0, 0.0] for _ in rates]

    products = None  # Pi of the previous link's angular velocities (velocity_products)
    spread: _Spread | None = None
    alpha: list = [0.0, 0.0, 0.0]
    accel = [-float(g) for g in robot.gravity] if gravity else [0.0, 0.0, 0.0]
    forces, moments = [], []  # per link, the terms of each component
    rotations = []  # parent -> frame of each link's wrench
    for i in range(n):
        joint, pose, link = robot.joints[i], poses[i], links[i]
        u = [float(c) for c in joint.axis]
        rt = _frame_rotation(robot, poses, links, i)
        accel = matTvec(
            rt,
            _summed(
                _joined(
                    _vector_terms(accel),
                    _cross_terms(alpha, pose.position),
                    double_cross_terms(products, pose.position),
                )
            ),
        )
        revolute = joint.kind == "revolute"
        alpha = vadd(matTvec(rt, alpha), vscale(u, qdd[i])) if revolute else matTvec(rt, alpha)
        omegas_in = [matTvec(rt, omega) for omega in omegas]
        k = _coordinate_index(u) if revolute else None
        spread_in = _spread_direction(spread, rt, k) if rates and k is not None else None
        direction: list | None = None
        along: list = []  # the terms of P for this link (_Spread)
        if spread_in is not None:  # omegas_in = r sigma_t off the axis (r_k = 0)
            assert spread is not None
            direction = r = spread_in[0]
            omegas_in = [
                [w[j] if j == k else mul(r[j], sigma) for j in range(3)] for w, sigma in zip(omegas_in, spread.sigmas)
            ]
        known = {}  # entries of Pi that the transport term already holds
        if rates:
            (wa, wh), (ra, rh) = omegas_in, rates
            if k is not None:
                # with inc_j = wa_j rh_i + ra_i wh_j (j != k) the transport is inc x u; for incoming
                # velocities r sigma_a, r sigma_h off the axis inc_j = r_j (sigma_a rh_i + ra_i sigma_h)
                if direction is None:
                    inc = [0.0 if j == k else add(mul(wa[j], rh[i]), mul(ra[i], wh[j])) for j in range(3)]
                else:
                    assert spread is not None and spread_in is not None
                    common = add(mul(spread.sigmas[0], rh[i]), mul(ra[i], spread.sigmas[1]))
                    inc = [0.0 if j == k else mul(direction[j], common) for j in range(3)]
                    # P = s P_in + u_k common: the incoming axis part s tau plus this joint's rates
                    along = [(spread_in[1] * c, x) for c, x in spread.along] + [(u[k], common)]
                transport = cross(inc, u)
                if all(_num(w[k]) and w[k] == 0 for w in omegas_in):
                    # no incoming velocity along the axis: Pi's entries (j, k) are u_k inc_j
                    known = {(min(j, k), max(j, k)): mul(u[k], inc[j]) for j in range(3) if j != k}
            else:
                transport = vadd(vscale(cross(wa, u), rh[i]), vscale(cross(wh, u), ra[i]))
            if spread_in is not None and spread is not None and spread.axis is not None:
                # after a parallel joint the transports so far are P r x e_k: alpha = r qdd_1 + P r x e_k
                # off the axis, no rotation of the parent's
                p_along = lincomb(along)
                along = [(1.0, p_along)]
                r = spread_in[0]
                alpha = [
                    alpha[j]
                    if j == k
                    else lincomb(
                        [_term(r[j], spread.accel)]
                        + [(eps, mul(r[b], p_along)) for (a, b, c), eps in LEVI_CIVITA.items() if a == j and c == k]
                    )
                    for j in range(3)
                ]
            elif revolute:
                alpha = vadd(alpha, transport)
            else:
                accel = vadd(accel, vscale(transport, 2.0))
        omegas = [vadd(w, vscale(u, r[i])) if revolute else w for w, r in zip(omegas_in, rates)]
        spread_out: _Spread | None = None
        if rates and k is not None:
            if direction is not None:
                assert spread is not None
                spread_out = _Spread(direction, spread.sigmas, k, along, spread.accel)
            elif i == 0:
                spread_out = _Spread(list(u), [r[0] for r in rates], None, [], qdd[0])  # omega = u qd_1
        if direction is not None:
            assert k is not None and spread is not None  # a direction is only found along a joint axis k
            (wa, wh), (sa, sh) = omegas, spread.sigmas
            if not known:
                # Pi_jk = wa_j wh_k + wa_k wh_j = r_j (sigma_a wh_k + wa_k sigma_h) = r_j P
                p_along = lincomb(along)
                assert spread_out is not None
                spread_out.along = [(1.0, p_along)]
                known = {(min(j, k), max(j, k)): mul(direction[j], p_along) for j in range(3) if j != k}
            j, l = (c for c in range(3) if c != k)
            sigma2 = mul(sa, sh)
            if _spread_reaches_next(robot, poses, links, i, spread_out):
                # nothing else needs wa_j, wh_j, wh_l: T_jj = r_j^2 sigma_a sigma_h, Pi_jl = 2 r_j r_l sigma_a sigma_h
                diagonal = mul(mul(direction[j], direction[j]), sigma2)
                product = mul(mul(direction[j], direction[l]), sigma2)
            else:
                diagonal = mul(wa[j], wh[j])
                product = mul(wa[j], wh[l])  # = wa_l wh_j = r_j r_l sigma_a sigma_h
            known[(j, l)] = add(product, product)
            known[(j, j)] = diagonal
            known[(l, l)] = sub(sigma2, diagonal)  # r_j^2 + r_l^2 = 1: sigma_a sigma_h shared
        spread = spread_out
        products = velocity_products(omegas[0], omegas[1], known) if rates else None
        if not revolute:
            accel = vadd(accel, vscale(u, qdd[i]))
        first = list(link.first_moment)
        inertia = [list(row) for row in link.inertia]
        rotations.append(rt)
        forces.append(
            _joined(_vector_terms(accel, link.mass), _cross_terms(alpha, first), double_cross_terms(products, first))
        )
        moments.append(
            _joined(
                _matvec_terms(inertia, alpha),
                _cross_terms(first, accel),
                _combine_terms(products, gyroscopic_coefficients(inertia)),
            )
        )
    tau: list[object] = [None] * n
    chain = _first_axis_chain(robot, rotations)
    deepest = len(chain) - 1  # the links 1..deepest carry the projection r_i . n_i
    f_next, n_next = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    child_force: list = []  # the force of link i + 1 in its own frame
    projected = None  # r_{i+1} . n_{i+1}
    for i in reversed(range(n)):
        joint = robot.joints[i]
        force = _summed(_joined(forces[i], _vector_terms(f_next)))
        moment_terms = _joined(moments[i], [[] for _ in range(3)] if i == 0 and chain else _vector_terms(n_next))
        if i + 1 < n:
            moment_terms = _joined(moment_terms, _cross_terms(poses[i + 1].position, f_next))
        moment = _summed(moment_terms)
        u = [float(c) for c in joint.axis]
        armature = (float(joint.armature), qdd[i])
        if joint.kind == "revolute" and _axis_moment_only_here(robot, i):
            extra = [(1.0, projected)] if i == 0 and chain else []
            tau[i] = lincomb([(a * c, x) for a, terms in zip(u, moment_terms) for c, x in terms] + extra + [armature])
        else:
            tau[i] = lincomb(
                [_term(a, m) for a, m in zip(u, moment if joint.kind == "revolute" else force)] + [armature]
            )
        if 0 < i <= deepest:  # r_i . n_i, and its child's r_{i+1} . n_{i+1} with the child's lever
            parts = [moment_terms if i == deepest else moments[i]]
            if i >= 2:
                parts.append(_lever_terms(robot, poses, chain, i, force)[0])
            if i < deepest:
                parts.append(_lever_terms(robot, poses, chain, i + 1, child_force)[1])
            projection = [_term(r, lincomb(terms)) for r, terms in zip(chain[i][0], _joined(*parts))]
            projected = lincomb(projection + ([(1.0, projected)] if i < deepest else []))
        child_force = force
        f_next = matvec(rotations[i], force)
        n_next = matvec(rotations[i], moment)
    return tau


def jacobian_mass_matrix(robot, q: Sequence, cos: Callable, sin: Callable) -> tuple[list, list]:
    """M(q) and G(q) from the link Jacobians (energy form, eq. 6):
    M = sum_k m_k Jv_k^T Jv_k + Jw_k^T R_k I_k R_k^T Jw_k + diag(I_a),  G = -sum_k m_k Jv_k^T g,
    with I_a the drives' armatures (link side)."""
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
    for i, joint in enumerate(robot.joints):
        mass[i][i] = add(mass[i][i], float(joint.armature))  # drive armature, link side
        for j in range(i):
            mass[i][j] = mass[j][i]
    return mass, grav
