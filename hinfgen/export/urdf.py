"""The frozen ``Robot`` (from a DH table or any front end) as URDF, for ROS, Pinocchio, Drake, yourdfpy.

``model.py`` already uses URDF's convention, so each joint is written as it
stands: link ``i`` is the child of a ``revolute``/``prismatic`` joint whose
``<origin>`` is ``Joint.origin`` (``xyz`` and roll-pitch-yaw) and whose
``<axis>`` is ``Joint.axis``; its ``<inertial>`` has the COM as origin
(``rpy = 0``: link-frame axes) and the inertia about the COM. ``<limit>`` holds
what the robot gives of the position, velocity and torque limits and nothing
else: an unknown limit is left out, never written as 0 (ROS tools read
``effort="0"`` as "no torque allowed"), a revolute joint without position
limits is ``continuous``, and a joint with no limit at all has no ``<limit>``.
``<dynamics>`` holds the viscous and mean Coulomb friction (``values``). The
drives' armature and an asymmetric Coulomb pair go into hinfgen's extension
elements ``<hinfgen:armature value>`` and ``<hinfgen:coulomb positive
negative>`` (namespace ``urdfxml.EXTENSION_NS``, ``docs/urdf.md``), which
``robot/urdf.py`` reads back and other readers skip. The tool frame is a fixed
joint to a link ``tool``.

URDF has no gravity: readers take ``-9.81`` along ``z`` of the root link. A
robot whose gravity has that magnitude but another direction gets a root link
``world`` above its base, turned so that its ``-z`` is the robot's gravity
(``urdf.py`` reads the chain from the root by default, so the base frame
becomes ``world``'s and M, C, G stay the same); any other magnitude is
refused.
"""

from __future__ import annotations

import math

import numpy as np

from ..dynamics.reference import full_model
from ..robot.model import Robot
from ..robot.urdfxml import EXTENSION_NS
from ..util.errors import HinfgenError
from .values import joint_friction, num, nums

STANDARD_GRAVITY = 9.81


def rpy(rotation) -> tuple[float, float, float]:
    """Roll, pitch, yaw of URDF (``R = Rz(yaw) Ry(pitch) Rx(roll)``)."""
    r = np.asarray(rotation, dtype=float)
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    if math.hypot(r[0, 0], r[1, 0]) < 1e-12:  # gimbal lock: put all of the turn in roll
        return math.atan2(-r[1, 2], r[1, 1]), pitch, 0.0
    return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])


def _origin(transform) -> str:
    return f'<origin xyz="{nums(transform[:3, 3])}" rpy="{nums(rpy(transform[:3, :3]))}"/>'


def _world_rotation(gravity: np.ndarray) -> np.ndarray | None:
    """R (world <- base) with ``R g = (0, 0, -|g|)``: its rows are the world axes in base coordinates,
    the last one ``-g/|g|`` (up); None when gravity is already along -z."""
    up = -gravity / np.linalg.norm(gravity)
    if np.array_equal(up, [0.0, 0.0, 1.0]):
        return None
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, up)
    x /= np.linalg.norm(x)
    return np.vstack([x, np.cross(up, x), up])


def _inertial(mass, com, inertia, indent) -> list[str]:
    i = np.asarray(inertia, dtype=float)
    return [
        f"{indent}<inertial>",
        f'{indent}  <origin xyz="{nums(com)}" rpy="0 0 0"/>',
        f'{indent}  <mass value="{num(mass)}"/>',
        f'{indent}  <inertia ixx="{num(i[0, 0])}" ixy="{num(i[0, 1])}" ixz="{num(i[0, 2])}" '
        f'iyy="{num(i[1, 1])}" iyz="{num(i[1, 2])}" izz="{num(i[2, 2])}"/>',
        f"{indent}</inertial>",
    ]


def _limit(limits) -> list[str]:
    """``<limit>`` with the limits the robot gives, none made up (module docstring)."""
    attributes = []
    if limits.position is not None:
        attributes += [f'lower="{num(limits.position[0])}"', f'upper="{num(limits.position[1])}"']
    if limits.torque is not None:
        attributes.append(f'effort="{num(limits.torque)}"')
    if limits.velocity is not None:
        attributes.append(f'velocity="{num(limits.velocity)}"')
    return [f"    <limit {' '.join(attributes)}/>"] if attributes else []


def _limit_notes(robot: Robot) -> tuple[str, ...]:
    notes = []
    for i, joint in enumerate(robot.joints):
        unknown = [
            name
            for name, value in (("effort", joint.limits.torque), ("velocity", joint.limits.velocity))
            if value is None
        ]
        if unknown:
            notes.append(
                f"{robot.joint_label(i)}: no {' and no '.join(unknown)} limit in the robot file; "
                f"left out of <limit> rather than written as 0 (which reads as 'none allowed')"
            )
    return tuple(notes)


def _extensions(joint) -> list[str]:
    """hinfgen's extension elements of one joint: the armature, an asymmetric Coulomb pair."""
    out = []
    if joint.armature:
        out.append(f'    <hinfgen:armature value="{num(joint.armature)}"/>')
    tc_plus, tc_minus = joint.friction.coulomb
    if tc_plus != -tc_minus:
        out.append(f'    <hinfgen:coulomb positive="{num(tc_plus)}" negative="{num(tc_minus)}"/>')
    return out


def write_urdf(robot: Robot) -> tuple[str, tuple[str, ...]]:
    """The URDF text of ``robot`` and the notes on what URDF could not hold (module docstring)."""
    robot = full_model(robot)
    gravity = np.asarray(robot.gravity, dtype=float)
    if not math.isclose(float(np.linalg.norm(gravity)), STANDARD_GRAVITY, rel_tol=1e-12):
        raise HinfgenError(
            f"URDF has no gravity field (readers use {STANDARD_GRAVITY} m/s^2 along -z of the root "
            f"link); this robot's gravity {gravity.tolist()} has another magnitude"
        )
    friction = joint_friction(robot, "URDF", keeps_pair=True)
    lines = ['<?xml version="1.0"?>', f'<robot name="{robot.name}" xmlns:hinfgen="{EXTENSION_NS}">']
    notes = friction.notes + _limit_notes(robot)
    lines += [f"  <!-- {note} -->" for note in notes]
    turn = _world_rotation(gravity)
    if turn is not None:
        lines += [
            '  <link name="world"/>',
            '  <joint name="world_to_base" type="fixed">',
            '    <parent link="world"/>',
            '    <child link="base"/>',
            f"    {_origin(np.block([[turn, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]]))}",
            "  </joint>",
        ]
    lines.append('  <link name="base"/>')
    parent = "base"
    for i, joint in enumerate(robot.joints):
        link = f"link{i + 1}"
        kind = joint.kind if joint.kind == "prismatic" or joint.limits.position else "continuous"
        lines += [
            f'  <link name="{link}">',
            *_inertial(joint.mass, joint.com, joint.inertia, "    "),
            "  </link>",
            f'  <joint name="{joint.name}" type="{kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{link}"/>',
            f"    {_origin(joint.origin)}",
            f'    <axis xyz="{nums(joint.axis)}"/>',
            *_limit(joint.limits),
            f'    <dynamics damping="{num(friction.viscous[i])}" friction="{num(friction.coulomb[i])}"/>',
            *_extensions(joint),
            "  </joint>",
        ]
        parent = link
    lines += [
        '  <link name="tool"/>',
        '  <joint name="tool_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        '    <child link="tool"/>',
        f"    {_origin(robot.tool)}",
        "  </joint>",
        "</robot>",
    ]
    return "\n".join(lines) + "\n", notes
