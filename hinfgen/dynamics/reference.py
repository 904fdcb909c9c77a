"""Independent numerical rigid-body dynamics, the yardstick for everything symbolic.

Nothing here is derived symbolically and nothing is shared with ``dynamics.py``:
the equations of motion of the paper's eq. (6),

    M(q) qdd + V(q, qd) + G(q) = tau (+ d_tau),

with M including the drives' armature ``diag(I_a)`` (link side, ``Joint.armature``),
are evaluated with two textbook recursive algorithms that check each other:

* :func:`rnea` -- recursive Newton-Euler (link-frame vectors, forward pass for
  velocities and accelerations, backward pass for forces) gives
  ``tau = M qdd + V + G`` directly;
* :func:`mass_matrix` -- the composite-rigid-body algorithm (CRBA, spatial
  inertias summed in the base frame), which never calls :func:`rnea`.

The matrices of section 3 of the paper are built from the CRBA mass matrix:
``dM/dq_k`` by complex-step differentiation (exact to machine precision, no
subtractive cancellation), then eq. (9) ``Mdot = sum_k dM/dq_k qd_k``, eq. (10)
``N_ij = 1/2 sum_k (dM_ik/dq_j - dM_jk/dq_i) qd_k`` and ``C = Mdot/2 + N``
(the Christoffel factorisation, ``C qd = V`` and ``Mdot - 2C`` skew).

Every function accepts complex joint positions ``q`` so that it can itself be
complex-step differentiated (only ``numpy`` arithmetic, no ``abs``/``conj``
on ``q``-dependent values).

Model reduction
---------------
The paper's RM-10 experiment (section 5) used "a very simplified model that only
takes into account diagonal terms". A robot with ``model_reduction ==
'diagonal'`` (e.g. the built-in ``rm10_diagonal``) therefore gets, from the
*controller-model* functions

* :func:`mass_matrix`, :func:`mass_matrix_partials`,
  :func:`mass_matrix_derivative`, :func:`coriolis_matrix`: only their diagonals,
  returned as diagonal ``(n, n)`` matrices (``dM[k]`` diagonal for every k);
* :func:`n_matrix`: zero (the diagonal of a skew matrix);
* :func:`coriolis_vector`: ``C_diag qd`` (not the physical ``V``);
* :func:`gravity`: unchanged, the full ``G(q)``.

The reduced matrices keep the two properties the proof needs: ``Mdot_diag`` is
the time derivative of ``M_diag`` and ``Mdot_diag - 2 C_diag = 0`` is skew.
Pass ``full=True`` to any of them (or use :func:`full_model`) to get the full
matrices of such a robot. :func:`rnea` and :func:`forward_dynamics` describe the
*real plant* and always use the full physics, whatever the reduction.
"""

from __future__ import annotations

import numpy as np

from hinfgen.robot.model import Robot

__all__ = [
    "COMPLEX_STEP",
    "full_model",
    "is_reduced",
    "link_transforms",
    "rnea",
    "mass_matrix",
    "gravity",
    "coriolis_vector",
    "mass_matrix_partials",
    "mass_matrix_derivative",
    "n_matrix",
    "coriolis_matrix",
    "forward_dynamics",
]

#: Step of the complex-step derivative ``Im f(q + i h e_k) / h``.
COMPLEX_STEP = 1e-30


# --------------------------------------------------------------------------- helpers


def full_model(robot: Robot) -> Robot:
    """The same robot with ``model_reduction = 'full'`` (all matrices in full)."""
    return robot if robot.model_reduction == "full" else robot.with_reduction("full")


def is_reduced(robot: Robot, full: bool = False) -> bool:
    """True when the controller-model functions return diagonal matrices."""
    return (not full) and robot.model_reduction == "diagonal"


def _vector(values, n: int, name: str) -> np.ndarray:
    """An (n,) float array, or complex if the input is complex (complex step)."""
    out = np.asarray(values)
    out = (out if np.iscomplexobj(out) else out.astype(float)).reshape(-1)
    if out.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {np.shape(values)}")
    return out


def _cross_matrix(v) -> np.ndarray:
    """[v]x, so that _cross_matrix(v) @ w = v x w."""
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]], dtype=np.result_type(v, float))


def _joint_motion(kind: str, axis: np.ndarray, q) -> np.ndarray:
    """4x4 motion of one joint: rotation about / translation along ``axis`` by ``q``.

    Rodrigues' formula, written with numpy functions so that complex ``q`` works.
    """
    dtype = np.result_type(q, float)
    out = np.eye(4, dtype=dtype)
    if kind == "revolute":
        c, s = np.cos(q), np.sin(q)
        out[:3, :3] = c * np.eye(3) + s * _cross_matrix(axis) + (1 - c) * np.outer(axis, axis)
    else:
        out[:3, 3] = q * axis
    return out


def _relative_transforms(robot: Robot, q) -> list[np.ndarray]:
    """X_i = origin_i @ motion_i(q_i): link i-1 frame <- link i frame."""
    return [j.origin @ _joint_motion(j.kind, j.axis, qi) for j, qi in zip(robot.joints, q)]


def link_transforms(robot: Robot, q) -> list[np.ndarray]:
    """Base <- link i transforms T_i(q) = T_{i-1} origin_i motion(axis_i, q_i)."""
    q = _vector(q, robot.ndof, "q")
    out, current = [], np.eye(4)
    for x in _relative_transforms(robot, q):
        current = current @ x
        out.append(current)
    return out


def _gravity_vector(robot: Robot, gravity) -> np.ndarray:
    if gravity is None or isinstance(gravity, (bool, np.bool_)):
        return np.asarray(robot.gravity, dtype=float) if gravity else np.zeros(3)
    return _vector(gravity, 3, "gravity")


# --------------------------------------------------------------------------- Newton-Euler


def rnea(robot: Robot, q, qd, qdd, gravity=True) -> np.ndarray:
    """Inverse dynamics by recursive Newton-Euler: ``tau = M qdd + V(q, qd) + G(q)``.

    The left side of the paper's eq. (6) (without ``d_tau``), always with the
    full physics (the model reduction does not apply: this is the real plant).
    ``gravity=False`` drops ``G``; a 3-vector replaces the robot's gravity.
    Works with complex ``q`` (and ``qd``, ``qdd``) for complex-step use.

    Vectors of link i are in link frame i: angular velocity ``w``, angular
    acceleration ``wd``, linear acceleration ``a`` of the frame origin; the base
    is given the acceleration ``-g`` so that gravity acts on every link.
    """
    n = robot.ndof
    q = _vector(q, n, "q")
    qd = _vector(qd, n, "qd")
    qdd = _vector(qdd, n, "qdd")
    dtype = np.result_type(q, qd, qdd, float)
    xs = _relative_transforms(robot, q)

    w = np.zeros(3, dtype=dtype)
    wd = np.zeros(3, dtype=dtype)
    a = -_gravity_vector(robot, gravity).astype(dtype)
    forces, moments = [], []
    for joint, x, qdi, qddi in zip(robot.joints, xs, qd, qdd):
        rot_t = x[:3, :3].T  # link i <- link i-1
        p = x[:3, 3]  # origin of link i in link i-1
        z = joint.axis
        a = rot_t @ (a + np.cross(wd, p) + np.cross(w, np.cross(w, p)))
        w_parent = rot_t @ w
        if joint.kind == "revolute":
            w = w_parent + qdi * z
            wd = rot_t @ wd + qddi * z + np.cross(w_parent, qdi * z)
        else:
            w = w_parent
            wd = rot_t @ wd
            a = a + 2 * np.cross(w, qdi * z) + qddi * z
        c = joint.com
        a_com = a + np.cross(wd, c) + np.cross(w, np.cross(w, c))
        forces.append(joint.mass * a_com)
        moments.append(joint.inertia @ wd + np.cross(w, joint.inertia @ w))

    tau = np.zeros(n, dtype=dtype)
    f_child = np.zeros(3, dtype=dtype)
    n_child = np.zeros(3, dtype=dtype)
    for i in range(n - 1, -1, -1):
        joint = robot.joints[i]
        if i + 1 < n:
            x = xs[i + 1]
            f_out = x[:3, :3] @ f_child  # force on child, in link i
            n_out = x[:3, :3] @ n_child + np.cross(x[:3, 3], f_out)
        else:
            f_out = np.zeros(3, dtype=dtype)
            n_out = np.zeros(3, dtype=dtype)
        f_child = forces[i] + f_out
        n_child = moments[i] + np.cross(joint.com, forces[i]) + n_out
        tau[i] = (n_child if joint.kind == "revolute" else f_child) @ joint.axis + joint.armature * qdd[i]
    return tau


# --------------------------------------------------------------------------- CRBA


def _spatial_inertia(mass: float, com, inertia) -> np.ndarray:
    """6x6 spatial inertia about the base origin, for twists (omega; v_origin)."""
    cx = _cross_matrix(com)
    out = np.zeros((6, 6), dtype=np.result_type(com, inertia, float))
    out[:3, :3] = inertia + mass * cx @ cx.T
    out[:3, 3:] = mass * cx
    out[3:, :3] = mass * cx.T
    out[3:, 3:] = mass * np.eye(3)
    return out


def _crba(robot: Robot, q) -> np.ndarray:
    """Full M(q) by the composite-rigid-body algorithm, in base-frame coordinates.

    Joint i has the motion subspace ``S_i = (z_i; o_i x z_i)`` (revolute) or
    ``(0; z_i)`` (prismatic), with axis ``z_i`` through the point ``o_i``. With
    the composite inertia ``I^c_i = sum_{k >= i} I_k`` of the links it carries,
    ``M_ij = S_i^T I^c_{max(i, j)} S_j``.
    """
    n = robot.ndof
    transforms = link_transforms(robot, q)
    dtype = np.result_type(transforms[0], float)
    subspaces = np.zeros((n, 6), dtype=dtype)
    inertias = []
    for i, (joint, t) in enumerate(zip(robot.joints, transforms)):
        rot, origin = t[:3, :3], t[:3, 3]
        z = rot @ joint.axis
        if joint.kind == "revolute":
            subspaces[i, :3] = z
            subspaces[i, 3:] = np.cross(origin, z)
        else:
            subspaces[i, 3:] = z
        inertias.append(_spatial_inertia(joint.mass, rot @ joint.com + origin, rot @ joint.inertia @ rot.T))

    m = np.zeros((n, n), dtype=dtype)
    composite = np.zeros((6, 6), dtype=dtype)
    for i in range(n - 1, -1, -1):
        composite = composite + inertias[i]
        force = composite @ subspaces[i]  # I^c_i S_i
        for j in range(i + 1):
            m[i, j] = m[j, i] = subspaces[j] @ force
        m[i, i] += robot.joints[i].armature  # the drive's rotor, reflected through the gearbox
    return m


def _diagonal(matrix: np.ndarray) -> np.ndarray:
    return np.diag(np.diagonal(matrix))


def mass_matrix(robot: Robot, q, full: bool = False) -> np.ndarray:
    """Inertia matrix M(q) of eq. (6), by the CRBA (not from :func:`rnea`).

    Diagonal robots (``model_reduction == 'diagonal'``) get ``diag(M_ii)``
    unless ``full=True``.
    """
    m = _crba(robot, _vector(q, robot.ndof, "q"))
    return _diagonal(m) if is_reduced(robot, full) else m


def gravity(robot: Robot, q) -> np.ndarray:
    """Gravity vector G(q) of eq. (6) (the torque that holds the arm still).

    The same for every model reduction.
    """
    n = robot.ndof
    return rnea(robot, q, np.zeros(n), np.zeros(n), gravity=True)


def mass_matrix_partials(robot: Robot, q, full: bool = False) -> np.ndarray:
    """``dM[k] = dM/dq_k`` (shape ``(n, n, n)``) by complex-step differentiation
    of the CRBA: ``Im M(q + i h e_k) / h`` with ``h = 1e-30``, exact to machine
    precision. These are the partials of eqs. (9) and (10).

    ``q`` must be real here. Diagonal robots get diagonal ``dM[k]`` unless
    ``full=True``.
    """
    n = robot.ndof
    q = _vector(q, n, "q")
    if np.iscomplexobj(q):
        raise ValueError("mass_matrix_partials needs a real q (it uses the complex step itself)")
    out = np.empty((n, n, n))
    for k in range(n):
        shifted = q.astype(complex)
        shifted[k] += 1j * COMPLEX_STEP
        out[k] = _crba(robot, shifted).imag / COMPLEX_STEP
    if is_reduced(robot, full):
        out = np.array([_diagonal(d) for d in out])
    return out


def mass_matrix_derivative(robot: Robot, q, qd, full: bool = False) -> np.ndarray:
    """Mdot of eq. (9): ``Mdot_ij = sum_k dM_ij/dq_k qd_k``.

    Diagonal robots get ``diag(Mdot_ii)`` unless ``full=True``.
    """
    qd = _vector(qd, robot.ndof, "qd")
    return np.tensordot(qd, mass_matrix_partials(robot, q, full=full), axes=1)


def _n_from_partials(partials: np.ndarray, qd: np.ndarray) -> np.ndarray:
    # p[a, b] = sum_k dM_bk/dq_a qd_k, so (10): N = (p^T - p) / 2.
    p = partials @ qd
    return 0.5 * (p.T - p)


def n_matrix(robot: Robot, q, qd, full: bool = False) -> np.ndarray:
    """N of eq. (10): ``N_ij = 1/2 sum_k (dM_ik/dq_j - dM_jk/dq_i) qd_k`` (skew).

    Zero for diagonal robots unless ``full=True`` (the diagonal of a skew matrix).
    """
    n = robot.ndof
    qd = _vector(qd, n, "qd")
    if is_reduced(robot, full):
        return np.zeros((n, n))
    return _n_from_partials(mass_matrix_partials(robot, q, full=True), qd)


def coriolis_matrix(robot: Robot, q, qd, full: bool = False) -> np.ndarray:
    """C(q, qd) = Mdot/2 + N (section 3, below eq. (8)): the Christoffel
    factorisation, with ``C qd = V(q, qd)`` and ``Mdot - 2C`` skew.

    Diagonal robots get ``diag(C_ii) = diag(Mdot_ii) / 2`` unless ``full=True``.
    """
    qd = _vector(qd, robot.ndof, "qd")
    partials = mass_matrix_partials(robot, q, full=True)
    c = 0.5 * np.tensordot(qd, partials, axes=1) + _n_from_partials(partials, qd)
    return _diagonal(c) if is_reduced(robot, full) else c


def coriolis_vector(robot: Robot, q, qd, full: bool = False) -> np.ndarray:
    """V(q, qd) of eq. (6), the centripetal and Coriolis torques (= C qd).

    For a full model, by Newton-Euler: ``rnea(q, qd, 0) - G(q)``, i.e. the
    gravity-free bias. Diagonal robots get the reduced model's ``C_diag qd``
    unless ``full=True``.
    """
    n = robot.ndof
    qd = _vector(qd, n, "qd")
    if is_reduced(robot, full):
        return coriolis_matrix(robot, q, qd) @ qd
    return rnea(robot, q, qd, np.zeros(n), gravity=False)


# --------------------------------------------------------------------------- simulation


def forward_dynamics(robot: Robot, q, qd, tau, external=None) -> np.ndarray:
    """Joint accelerations of the real plant, eq. (6) solved for qdd:
    ``M(q) qdd = tau + external - V(q, qd) - G(q)``.

    ``external`` is an extra generalised joint force (the ``d_tau`` of eq. (6):
    disturbances, friction, payload effects), shape ``(n,)``. Always the full
    physics (full M from the CRBA, bias from Newton-Euler), whatever the
    robot's model reduction.
    """
    n = robot.ndof
    rhs = _vector(tau, n, "tau") - rnea(robot, q, qd, np.zeros(n), gravity=True)
    if external is not None:
        rhs = rhs + _vector(external, n, "external")
    return np.linalg.solve(_crba(robot, _vector(q, n, "q")), rhs)
