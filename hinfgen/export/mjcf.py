"""The frozen ``Robot`` as a MuJoCo model (MJCF), with the same M(q), C(q, q̇), G(q) of eq. (6).

One body per link, nested base to tip. Body ``i``'s frame is the joint frame
at ``q = 0`` (its ``pos`` and ``xyaxes`` are ``Joint.origin``); the joint sits at
the body origin on ``Joint.axis`` (``hinge`` or ``slide``), so after the motion
the body frame is the link frame of ``model.py`` and the ``<inertial>`` (mass,
COM ``pos``, ``fullinertia`` about the COM) is the link's as it stands. Joint
``armature`` is the drive inertia on the link side, ``damping`` the viscous and
``frictionloss`` the Coulomb friction (``exports.joint_friction``); ``range``
the position limits; a ``motor`` per joint with ``ctrlrange`` = the torque
limit; ``<option gravity>`` the robot's gravity. Geoms are capsules from each
joint to the next, for a viewer only: collisions off, no mass
(``inertiafromgeom="false"``). Every number is written exactly (``repr``).

MuJoCo refuses a moving body whose mass or principal inertia is below
``mjMINVAL`` or whose principal moments break the triangle inequality: the
PUMA 560's link 1 (zero mass, ``Iyy`` only). Such a link is written with a
dynamically equivalent body (:func:`mujoco_robot`), never with MuJoCo's
``boundmass``/``boundinertia``, which change the dynamics: the part of a link
that its joint cannot move (a mass on the joint axis, an inertia
``λ (I − u uᵀ)`` about the axis ``u``) is exactly the part that the
base-parameter regrouping (``inertia.py``) moves to the parent, so it can be
taken *from* the parent (or from the fixed base, for the first link) without
changing a single base parameter, hence not M, C, G.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..dynamics.reference import full_model
from ..robot.bodies import combine_bodies
from ..robot.model import Robot
from ..util import exact
from ..util.errors import HinfgenError
from .values import joint_friction, num, nums

#: The MuJoCo integrator and time step written to exported files, and used by ``plant_mujoco``.
INTEGRATOR = "RK4"
TIMESTEP = 2.5e-4
#: Capsule radius of the viewer geoms (m).
GEOM_RADIUS = 0.03
#: Mass taken from the parent (or the base) to make a massless link acceptable, as a fraction.
BORROWED_MASS = 1e-3
#: First try of the lent inertia λ, as a fraction of the trace of the link's inertia (then doubled).
START_FRACTION = 1e-3
#: What MuJoCo's compiled frames may differ from the robot's (relative) before a note says so.
RESOLUTION = 1e-12
#: Below this a link has no mass or no inertia about its axis (kg, kg m^2).
MIN_VALUE = 1e-12


@dataclasses.dataclass(frozen=True)
class Mjcf:
    """An MJCF document and the notes on what it changed or could not express."""

    text: str
    notes: tuple[str, ...]


def accepted(mass: float, inertia: np.ndarray) -> bool:
    """Does MuJoCo take a moving body of this mass and inertia about its COM? (MuJoCo's compiler judges.)"""
    mujoco = import_mujoco()
    body = (
        f'<mujoco><worldbody><body><inertial pos="0 0 0" mass="{num(mass)}" '
        f'fullinertia="{_fullinertia(inertia)}"/><joint type="hinge"/></body></worldbody></mujoco>'
    )
    try:
        mujoco.MjModel.from_xml_string(body)
    except ValueError:
        return False
    return True


def _effective_frame(mujoco, flag, pos, quat, body_pos, body_quat):
    """Position and rotation MuJoCo uses for a frame given its ``sameframe`` flag."""
    kinds = mujoco.mjtSameFrame
    if flag == kinds.mjSAMEFRAME_BODY:
        pos, quat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    elif flag == kinds.mjSAMEFRAME_BODYROT:
        quat = np.array([1.0, 0.0, 0.0, 0.0])
    elif flag == kinds.mjSAMEFRAME_INERTIA:
        pos, quat = body_pos, body_quat
    elif flag == kinds.mjSAMEFRAME_INERTIAROT:
        quat = body_quat
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(quat, dtype=float))
    return np.asarray(pos, dtype=float), rotation.reshape(3, 3)


def resolution_notes(robot: Robot, model) -> tuple[str, ...]:
    """Notes on COM, inertia axes and tool frames that MuJoCo's compiled ``model`` rounds to its body frames.

    MuJoCo takes a frame within about 1e-6 (m, rad) of its body frame as the
    body frame itself (``body_sameframe``, ``site_sameframe``): a COM offset or
    a tilt of the principal axes that small is dropped, and M, C, G change by
    about that much relative. Compared here with what the robot holds.
    """
    mujoco = import_mujoco()
    notes = []
    for i, j in enumerate(robot.joints):
        pos, rotation = _effective_frame(
            mujoco, model.body_sameframe[i + 1], model.body_ipos[i + 1], model.body_iquat[i + 1], None, None
        )
        inertia = rotation @ np.diag(model.body_inertia[i + 1]) @ rotation.T
        com_error = float(np.linalg.norm(pos - j.com))
        inertia_error = float(np.max(np.abs(inertia - j.inertia))) / max(float(np.max(np.abs(j.inertia))), MIN_VALUE)
        if com_error > RESOLUTION * max(1.0, float(np.linalg.norm(j.com))) or inertia_error > RESOLUTION:
            notes.append(
                f"link {i + 1} (joint {j.name}): MuJoCo takes its inertial frame as the link frame "
                f"(offsets below about 1e-6 m or rad): COM off by {com_error:.3g} m, inertia off by "
                f"{inertia_error:.3g} relative; M, C, G differ by about that much"
            )
    n = robot.ndof
    pos, rotation = _effective_frame(
        mujoco, model.site_sameframe[0], model.site_pos[0], model.site_quat[0], model.body_ipos[n], model.body_iquat[n]
    )
    tool_error = max(
        float(np.linalg.norm(pos - robot.tool[:3, 3])), float(np.max(np.abs(rotation - robot.tool[:3, :3])))
    )
    if tool_error > RESOLUTION * max(1.0, float(np.linalg.norm(robot.tool[:3, 3]))):
        notes.append(
            f"the tool site is off by {tool_error:.3g} (m or rad): MuJoCo takes frames within about 1e-6 "
            "of the last link's as that frame"
        )
    return tuple(notes)


def _axis_inertia(joint, magnitude) -> list:
    """``λ (I − u uᵀ)``, exact."""
    u = exact.vector(joint.axis)
    return exact.scale(magnitude, exact.sub(exact.identity(3), exact.outer(u, u)))


def _first_link(joint, mass, com, inertia, delta):
    """Link 1 on the fixed base: only ``uᵀ J_O u`` and ``m c`` reach the torques (it only turns about u).

    ``δ`` kg are added at the origin (on the axis) and the inertia about the
    COM becomes isotropic, ``a I`` with ``a`` the moment about the axis through
    the (new) COM that keeps ``uᵀ J_O u``: the moments about the other axes are
    invisible to M, C and G. Exact arithmetic (``exact``).
    """
    u = exact.vector(joint.axis)
    point = exact.sub(exact.scale(exact.dot(com, com), exact.identity(3)), exact.outer(com, com))
    about_origin = exact.add(inertia, exact.scale(mass, point))
    grown_mass = mass + delta
    grown_com = exact.scale(mass / grown_mass, com)
    offset = exact.sub(grown_com, exact.scale(exact.dot(u, grown_com), u))
    axial = exact.dot(u, exact.matvec(about_origin, u)) - grown_mass * exact.dot(offset, offset)
    return grown_mass, grown_com, exact.scale(axial, exact.identity(3))


def _lent(joint, body, parent, delta, lam):
    """Link i > 1: ``δ`` kg at its joint origin and ``λ (I − u uᵀ)`` move from link i−1 to link i
    (the regrouping of ``inertia.base_parameters`` in reverse: the base parameters stay). Exact arithmetic."""
    none = exact.zeros(3, 3)
    grown = combine_bodies(*body, delta, exact.zeros(1, 3)[0], none) if delta else body
    grown = (grown[0], grown[1], exact.add(grown[2], _axis_inertia(joint, lam)))
    at = exact.vector(joint.origin[:3, 3])  # the joint origin in the parent frame
    turn = exact.matrix(joint.origin[:3, :3])
    shrunk = combine_bodies(*parent, -delta, at, none) if delta else parent
    lent = exact.matmul(exact.matmul(turn, _axis_inertia(joint, lam)), exact.transpose(turn))
    return grown, (shrunk[0], shrunk[1], exact.sub(shrunk[2], lent))


def mujoco_robot(robot: Robot) -> tuple[Robot, tuple[str, ...]]:
    """``robot`` with every link MuJoCo refuses replaced by a dynamically equivalent one, and notes.

    A refused link on a revolute joint with axis u gets ``δ`` kg on its joint
    axis when it has no mass (1/1000 of the robot's, or of its parent's), and
    inertia about axes it can never turn about: link 1 (:func:`_first_link`)
    from the fixed base, link i > 1 (:func:`_lent`) from link i−1, with ``λ``
    doubling from 1/1000 of the trace of the link's inertia until MuJoCo
    accepts both bodies (so at most twice the smallest that works). A
    prismatic joint's link, or one without inertia about its own axis, has
    no such equivalent: a clear error. The new bodies are computed exactly
    (``exact``) and rounded once.
    """
    robot = full_model(robot)
    bodies = [(exact.rational(j.mass), exact.vector(j.com), exact.matrix(j.inertia)) for j in robot.joints]
    notes = []
    for i, joint in enumerate(robot.joints):
        mass, inertia = exact.to_float(bodies[i][0]), exact.to_array(bodies[i][2])
        if accepted(mass, inertia):
            continue
        u = np.asarray(joint.axis, dtype=float)
        where = f"link {i + 1} (joint {joint.name})"
        refused = (
            f"{where}: MuJoCo refuses its mass {mass:g} kg and inertia {np.round(inertia, 12).tolist()} "
            "kg m^2 about the COM"
        )
        if joint.kind != "revolute" or float(u @ inertia @ u) <= MIN_VALUE:
            raise HinfgenError(
                f"{refused}, and no dynamically equivalent body exists for it (a prismatic joint, "
                "or no inertia about its revolute axis); give the link a positive mass and a valid "
                "inertia"
            )
        source = sum(b[0] for b in bodies) if i == 0 else bodies[i - 1][0]
        delta = exact.rational(BORROWED_MASS) * source if mass <= MIN_VALUE else exact.rational(0)
        size = exact.rational(START_FRACTION) * max(
            sum(bodies[i][2][k][k] for k in range(3)), exact.rational(MIN_VALUE)
        )  # the trace: exact, unlike eigenvalues
        for _ in range(80):
            if i == 0:
                grown, shrunk = _first_link(joint, *bodies[i], delta), None
            else:
                grown, shrunk = _lent(joint, bodies[i], bodies[i - 1], delta, size)
            if accepted(exact.to_float(grown[0]), exact.to_array(grown[2])) and (
                shrunk is None or accepted(exact.to_float(shrunk[0]), exact.to_array(shrunk[2]))
            ):
                break
            size *= 2
        else:
            raise HinfgenError(
                f"{refused}, and its parent link is too light to lend it an equivalent mass and "
                "inertia; give the link a positive mass and a valid inertia"
            )
        bodies[i] = grown
        if shrunk is not None:
            bodies[i - 1] = shrunk
        how = (
            f"inertia about the COM {float(grown[2][0][0]):.6g} I kg m^2 (same moment about the joint axis; "
            "the fixed base takes the rest)"
            if i == 0
            else f"{float(size):.6g} (I - u u^T) kg m^2 about the axis, taken from link {i}"
        )
        notes.append(
            f"{refused}; written dynamically equivalent (same base parameters, same M, C, G): "
            f"{float(delta):.6g} kg added on the joint axis, {how}"
        )
    joints = tuple(
        dataclasses.replace(j, mass=exact.to_float(b[0]), com=exact.to_array(b[1]), inertia=exact.to_array(b[2]))
        for j, b in zip(robot.joints, bodies)
    )
    return dataclasses.replace(robot, joints=joints), tuple(notes)


def _frame(transform) -> str:
    rotation = np.asarray(transform, dtype=float)[:3, :3]
    return f'pos="{nums(transform[:3, 3])}" xyaxes="{nums(rotation[:, 0])} {nums(rotation[:, 1])}"'


def _fullinertia(inertia) -> str:
    i = np.asarray(inertia, dtype=float)
    return nums([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])


def _geom(end) -> str:
    end = np.asarray(end, dtype=float)
    common = 'contype="0" conaffinity="0" group="1" rgba="0.7 0.7 0.75 1"'
    if np.linalg.norm(end) < GEOM_RADIUS:
        return f'<geom type="sphere" size="{num(GEOM_RADIUS)}" {common}/>'
    return f'<geom type="capsule" size="{num(GEOM_RADIUS)}" fromto="0 0 0 {nums(end)}" {common}/>'


def write_mjcf(
    robot: Robot,
    *,
    damping=None,
    frictionloss=None,
    joint_limits: bool = True,
    actuators: bool = True,
    timestep: float = TIMESTEP,
    integrator: str = INTEGRATOR,
) -> Mjcf:
    """The MJCF text of ``robot`` (module docstring).

    ``damping`` / ``frictionloss`` (one value per joint) replace the robot
    file's friction (the simulation plant passes its scenario's);
    ``joint_limits=False`` leaves out the ranges and ``actuators=False`` the
    motors (the plant applies joint torques as ``qfrc_applied``).
    """
    body_robot, notes = mujoco_robot(robot)
    n = body_robot.ndof
    friction = joint_friction(body_robot, "MJCF")
    if damping is None and frictionloss is None:
        notes = notes + friction.notes
    damping = friction.viscous if damping is None else tuple(float(v) for v in damping)
    frictionloss = friction.coulomb if frictionloss is None else tuple(float(v) for v in frictionloss)
    if len(damping) != n or len(frictionloss) != n:
        raise HinfgenError(f"damping and frictionloss need {n} values (one per joint)")
    lines = [f'<mujoco model="{body_robot.name}">']
    lines += [f"  <!-- {note} -->" for note in notes]
    lines += [
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option gravity="{nums(body_robot.gravity)}" timestep="{num(timestep)}" integrator="{integrator}"/>',
        "  <worldbody>",
    ]
    indent = "    "
    for i, joint in enumerate(body_robot.joints):
        nxt = body_robot.joints[i + 1].origin[:3, 3] if i + 1 < n else body_robot.tool[:3, 3]
        kind = "hinge" if joint.kind == "revolute" else "slide"
        attributes = [
            f'name="{joint.name}"',
            f'type="{kind}"',
            'pos="0 0 0"',
            f'axis="{nums(joint.axis)}"',
            f'armature="{num(joint.armature)}"',
            f'damping="{num(damping[i])}"',
            f'frictionloss="{num(frictionloss[i])}"',
        ]
        if joint_limits and joint.limits.position is not None:
            attributes.append(f'range="{nums(joint.limits.position)}"')
        lines += [
            f'{indent}<body name="link{i + 1}" {_frame(joint.origin)}>',
            f'{indent}  <inertial pos="{nums(joint.com)}" mass="{num(joint.mass)}" '
            f'fullinertia="{_fullinertia(joint.inertia)}"/>',
            f"{indent}  <joint {' '.join(attributes)}/>",
            f"{indent}  {_geom(nxt)}",
        ]
        indent += "  "
    lines.append(f'{indent}<site name="tool" {_frame(body_robot.tool)}/>')
    for _ in range(n):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines.append("  </worldbody>")
    if actuators:
        lines.append("  <actuator>")
        for joint in body_robot.joints:
            limit = joint.limits.torque
            bound = f' ctrlrange="{nums([-limit, limit])}"' if limit is not None else ' ctrllimited="false"'
            lines.append(f'    <motor name="{joint.name}_motor" joint="{joint.name}" gear="1"{bound}/>')
        lines.append("  </actuator>")
    lines.append("</mujoco>")
    text = "\n".join(lines) + "\n"
    return Mjcf(text, notes + resolution_notes(body_robot, load_model(text)))


def load_model(text: str):
    """``mujoco.MjModel`` of an MJCF text; a clear error when MuJoCo is missing or refuses it."""
    mujoco = import_mujoco()
    try:
        return mujoco.MjModel.from_xml_string(text)
    except ValueError as err:
        raise HinfgenError(f"MuJoCo refused the model: {err}") from err


def import_mujoco():
    """The ``mujoco`` module, or a clear error that says how to install it."""
    try:
        import mujoco
    except ImportError as err:
        raise HinfgenError(
            f"this needs MuJoCo, an optional dependency: pip install 'hinfgen[mujoco]' (or pip install mujoco) ({err})"
        ) from err
    return mujoco
