"""URDF import: hand-written URDFs equal the built-in DH models, fixed-joint
merging, every joint type, every error, and two real third-party URDFs."""
from __future__ import annotations

import argparse
import dataclasses
import textwrap
from pathlib import Path

import numpy as np
import pytest

import hinfgen.robot

from support.urdf_data import PANDA, UR5, library_fk, robot_data
from hinfgen.dynamics import reference
from hinfgen.util.errors import InputFileError
from hinfgen.robot.robotfile import load_robot
from hinfgen.robot.urdf import describe_chain, load_urdf, read_chain, robot_identifier

FIXTURES = Path(__file__).parents[1] / "fixtures"
RNG_SEED = 20240601


# --------------------------------------------------------------------------- helpers

def rodrigues(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def chain_transforms(robot, q):
    """Base <- link i, written out here independently of hinfgen.dynamics.reference."""
    out, current = [], np.eye(4)
    for joint, qi in zip(robot.joints, q):
        motion = np.eye(4)
        if joint.kind == "revolute":
            motion[:3, :3] = rodrigues(joint.axis, qi)
        else:
            motion[:3, 3] = qi * joint.axis
        current = current @ joint.origin @ motion
        out.append(current)
    return out


def without_armature(robot):
    return dataclasses.replace(robot, joints=tuple(dataclasses.replace(j, armature=0.0) for j in robot.joints))


def assert_same_dynamics(a, b, samples=3, tol=1e-10):
    rng = np.random.default_rng(RNG_SEED)
    assert a.ndof == b.ndof
    for _ in range(samples):
        q = rng.uniform(-np.pi, np.pi, a.ndof)
        qd = rng.normal(size=a.ndof) * 2
        np.testing.assert_allclose(reference.mass_matrix(a, q), reference.mass_matrix(b, q), rtol=0, atol=tol)
        np.testing.assert_allclose(reference.coriolis_matrix(a, q, qd), reference.coriolis_matrix(b, q, qd),
                                   rtol=0, atol=tol)
        np.testing.assert_allclose(reference.gravity(a, q), reference.gravity(b, q), rtol=0, atol=tol)


def assert_same_parameters(a, b, tol=1e-12):
    assert [j.name for j in a.joints] == [j.name for j in b.joints]
    for ja, jb in zip(a.joints, b.joints):
        assert ja.kind == jb.kind
        np.testing.assert_allclose(ja.origin, jb.origin, rtol=0, atol=tol, err_msg=ja.name)
        np.testing.assert_allclose(ja.axis, jb.axis, rtol=0, atol=tol, err_msg=ja.name)
        assert ja.mass == pytest.approx(jb.mass, abs=tol)
        np.testing.assert_allclose(ja.com, jb.com, rtol=0, atol=tol, err_msg=ja.name)
        np.testing.assert_allclose(ja.inertia, jb.inertia, rtol=0, atol=tol, err_msg=ja.name)
    np.testing.assert_allclose(a.tool, b.tool, rtol=0, atol=tol)


def write_urdf(tmp_path, body, name="t"):
    path = tmp_path / f"{name}.urdf"
    path.write_text(f'<?xml version="1.0"?>\n<robot name="{name}">\n{textwrap.dedent(body).strip()}\n</robot>\n')
    return path


def inertial(mass=1.0, xyz="0 0 0", diag=(0.01, 0.01, 0.01)):
    return (f'<inertial><origin xyz="{xyz}"/><mass value="{mass}"/>'
            f'<inertia ixx="{diag[0]}" ixy="0" ixz="0" iyy="{diag[1]}" iyz="0" izz="{diag[2]}"/></inertial>')


def link(name, body=None):
    return f'<link name="{name}">{inertial() if body is None else body}</link>'


def joint(name, parent, child, kind="revolute", extra='<axis xyz="0 0 1"/>'):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0.1 0 0"/>{extra}</joint>')


def problems_of(path, **kwargs):
    with pytest.raises(InputFileError) as info:
        load_urdf(path, **kwargs)
    return info.value.problems


# --------------------------------------------------------------------------- the built-in models as URDFs

@pytest.mark.parametrize("name", ["planar2", "puma560"])
def test_urdf_equals_builtin_dh_model(name):
    urdf_robot = load_urdf(FIXTURES / f"{name}.urdf", base="base_link")
    # URDF has no rotor inertia: compare with the built-in model's rigid bodies
    dh_robot = without_armature(load_robot(name))
    assert urdf_robot.name == name
    assert_same_parameters(urdf_robot, dh_robot)
    np.testing.assert_allclose(urdf_robot.gravity, dh_robot.gravity, rtol=0, atol=1e-12)
    for ja, jb in zip(urdf_robot.joints, dh_robot.joints):
        assert ja.limits.position == jb.limits.position
        assert ja.limits.torque == jb.limits.torque
        assert ja.limits.velocity == jb.limits.velocity
    assert_same_dynamics(urdf_robot, dh_robot)
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, dh_robot.ndof)
        for ta, tb in zip(chain_transforms(urdf_robot, q), chain_transforms(dh_robot, q)):
            np.testing.assert_allclose(ta, tb, rtol=0, atol=1e-12)
        np.testing.assert_allclose(chain_transforms(urdf_robot, q)[-1] @ urdf_robot.tool,
                                   chain_transforms(dh_robot, q)[-1] @ dh_robot.tool, rtol=0, atol=1e-12)


def test_planar2_from_the_root_turns_the_base_and_keeps_the_dynamics():
    """From ``world`` (z up), the +90 deg base rotation goes into the first origin
    and gravity is -z; the chain is the DH one seen from the rotated frame."""
    urdf_robot = load_urdf(FIXTURES / "planar2.urdf")
    dh_robot = load_robot("planar2")
    np.testing.assert_array_equal(urdf_robot.gravity, [0.0, 0.0, -9.81])
    turn = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=float)
    np.testing.assert_array_equal(urdf_robot.joints[0].origin, turn)  # snapped: exact 0 and 1
    rng = np.random.default_rng(RNG_SEED)
    q = rng.uniform(-np.pi, np.pi, 2)
    for ta, tb in zip(chain_transforms(urdf_robot, q), chain_transforms(dh_robot, q)):
        np.testing.assert_allclose(ta, turn @ tb, rtol=0, atol=1e-12)
    assert_same_dynamics(urdf_robot, dh_robot)


def test_puma_keeps_the_triangle_inequality_warnings_of_the_yaml():
    robot = load_urdf(FIXTURES / "puma560.urdf")
    fields = [w.field for w in robot.warnings]
    assert fields == ["link[name=link1].inertial.inertia", "link[name=link3].inertial.inertia"]
    assert "triangle inequality" in robot.warnings[0].message
    assert robot.warnings[0].line == 25


def test_meshes_are_never_opened(monkeypatch):
    import trimesh

    def refuse(*args, **kwargs):
        raise AssertionError("a mesh was loaded")

    monkeypatch.setattr(trimesh, "load", refuse)
    monkeypatch.setattr(trimesh, "load_mesh", refuse)
    robot = load_urdf(FIXTURES / "planar2.urdf")  # its mesh files do not exist
    assert robot.ndof == 2


# --------------------------------------------------------------------------- fixed joints

def test_fixed_joints_merge_like_the_hand_merged_robot():
    merged = load_urdf(FIXTURES / "arm_fixed.urdf")
    by_hand = load_urdf(FIXTURES / "arm_premerged.urdf")
    assert_same_parameters(merged, by_hand)
    assert_same_dynamics(merged, by_hand)
    # the pedestal and base_link masses (60 kg) are on the base: not in the model
    assert merged.masses == pytest.approx((2.0, 2.0))
    assert merged.name == "arm_fixed_2"


def test_fixed_chain_description():
    chain = read_chain(FIXTURES / "arm_fixed.urdf")
    assert (chain.base, chain.tip) == ("world", "tool")  # the pedestal branch does not move
    assert [(j.name, j.type, j.parent, j.link, j.merged, j.fixed_before) for j in chain.joints] == [
        ("shoulder", "revolute", "base_link", "link1", ("link1b",), ("world_to_base",)),
        ("elbow", "revolute", "link1b", "link2", ("tool",), ("link1_mount",)),
    ]
    assert chain.tool_joints == ("tool_joint",)
    assert chain.on_base == ("base_link", "pedestal")
    text = describe_chain(FIXTURES / "arm_fixed.urdf")
    assert "chain world -> tool, 2 moving joints" in text
    assert "[merged: link1b]" in text and "tool: fixed tool_joint" in text
    assert [line.split()[:2] for line in text.splitlines()[1:3]] == [["q1", "shoulder"], ["q2", "elbow"]]  # 1..n


def test_links_fixed_beyond_the_tip_still_move_with_the_last_link():
    to_tool = load_urdf(FIXTURES / "arm_fixed.urdf", tip="tool")
    to_link2 = load_urdf(FIXTURES / "arm_fixed.urdf", tip="link2")
    np.testing.assert_array_equal(to_link2.tool, np.eye(4))
    np.testing.assert_allclose(to_tool.tool[:3, 3], [0.4, 0.0, 0.0])
    assert to_link2.joints[1].mass == to_tool.joints[1].mass == 2.0
    np.testing.assert_allclose(to_link2.joints[1].inertia, to_tool.joints[1].inertia)


# --------------------------------------------------------------------------- joint types

def test_continuous_prismatic_skew_axis_and_inertial_rpy():
    robot = load_urdf(FIXTURES / "joints.urdf")
    turntable, lift, skew = robot.joints
    assert [j.kind for j in robot.joints] == ["revolute", "prismatic", "revolute"]  # one coordinate each
    assert turntable.limits.position is None  # continuous: lower/upper ignored
    assert (turntable.limits.torque, turntable.limits.velocity) == (10.0, 2.0)
    assert (lift.limits.position, lift.limits.torque, lift.limits.velocity) == ((0.0, 0.5), 100.0, 0.3)
    np.testing.assert_array_equal(lift.axis, [0.0, 0.0, 1.0])  # "0 0 2" normalised
    np.testing.assert_allclose(skew.axis, [0.0, 2 ** -0.5, 2 ** -0.5], rtol=0, atol=1e-15)
    # forearm inertial: rpy (0, 0, 90 deg) swaps Ixx and Iyy in the link frame
    np.testing.assert_allclose(skew.inertia, np.diag([0.002, 0.001, 0.003]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(skew.com, [0.1, 0.02, -0.03])


def test_joint_types_match_the_library_forward_kinematics():
    path = FIXTURES / "joints.urdf"
    robot = load_urdf(path)
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(2):
        q = rng.uniform(-1.0, 1.0, 3)
        q[1] = abs(q[1]) / 2
        ours = chain_transforms(robot, q)
        # yourdfpy moves a prismatic joint by q * axis as written ("0 0 2"), unnormalised;
        # hinfgen normalises the axis (URDF: a unit vector), so q means metres here.
        theirs = library_fk(path, "base_link", ["column", "carriage", "forearm"],
                            {"turntable": q[0], "lift": q[1] / 2, "skew": q[2]})
        for a, b in zip(ours, theirs):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_prismatic_joint_dynamics():
    """The lift is vertical whatever the turntable does: it carries 2.3 kg."""
    robot = load_urdf(FIXTURES / "joints.urdf")
    rng = np.random.default_rng(RNG_SEED)
    q = rng.uniform(-1.0, 1.0, 3)
    assert reference.mass_matrix(robot, q)[1, 1] == pytest.approx(2.3, abs=1e-12)
    assert reference.gravity(robot, q)[1] == pytest.approx(2.3 * 9.81, abs=1e-12)


def test_robot_name_as_c_identifier_or_override():
    assert robot_identifier("UR-5 Robot") == "ur_5_robot"
    assert robot_identifier("5dof.arm") == "robot_5dof_arm"
    assert robot_identifier("") == "robot"
    assert load_urdf(FIXTURES / "joints.urdf", name="my_arm").name == "my_arm"
    problems = problems_of(FIXTURES / "joints.urdf", name="my-arm")
    assert problems[0].field == "name" and "C identifier" in problems[0].message


def test_limits_and_warnings(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b")}{link("l1")}{link("l2")}
        {joint("j1", "b", "l1", extra='<axis xyz="0 0 1"/><limit lower="0" upper="0" effort="0" velocity="1"/>')}
        {joint("j2", "l1", "l2", extra='<axis xyz="0 0 1"/>')}
    """)
    robot = load_urdf(path)
    assert robot.joints[0].limits.position is None and robot.joints[0].limits.torque is None
    assert robot.joints[0].limits.velocity == 1.0
    assert robot.joints[1].limits.position is None  # no <limit> at all
    messages = [w.message for w in robot.warnings]
    assert "lower = upper = 0: read as 'no position limits'" in messages
    assert "effort = 0: read as 'no torque limit'" in messages


def test_dynamics_damping_and_friction_are_viscous_and_coulomb(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b")}{link("l1")}{link("l2")}
        {joint("j1", "b", "l1", extra='<axis xyz="0 0 1"/><dynamics damping="0.5" friction="1.25"/>')}
        {joint("j2", "l1", "l2", extra='<axis xyz="0 0 1"/>')}
    """)
    first, second = load_urdf(path).joints
    assert first.friction.viscous == 0.5 and first.friction.coulomb == (1.25, -1.25)
    assert second.friction.is_zero and first.armature == 0.0


EXTENSION = 'xmlns:hinfgen="urn:hinfgen:urdf"'


def test_hinfgen_extension_gives_armature_and_asymmetric_coulomb(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b")}{link("l1")}{link("l2")}
        {joint("j1", "b", "l1", extra=f'<axis xyz="0 0 1"/><dynamics damping="0.5" friction="1.0"/>'
               f'<hinfgen:armature {EXTENSION} value="0.25"/>'
               f'<hinfgen:coulomb {EXTENSION} positive="1.5" negative="-0.5"/>')}
        {joint("j2", "l1", "l2", extra=f'<axis xyz="0 0 1"/><hinfgen:armature {EXTENSION} value="0.125"/>')}
    """)
    first, second = load_urdf(path).joints
    assert first.armature == 0.25 and first.friction.coulomb == (1.5, -0.5) and first.friction.viscous == 0.5
    assert second.armature == 0.125 and second.friction.is_zero
    import yourdfpy  # the extension elements are tolerated by yourdfpy
    assert yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False).robot.joints[0].name == "j1"


@pytest.mark.parametrize("extra, tag, message", [
    (f'<hinfgen:armature {EXTENSION} value="-1"/>', "armature", "value must be a finite number >= 0, got '-1'"),
    (f'<hinfgen:armature {EXTENSION}/>', "armature", "value must be a finite number >= 0, got None"),
    (f'<hinfgen:coulomb {EXTENSION} positive="1" negative="0.5"/>', "coulomb",
     "negative must be a finite number <= 0, got '0.5'"),
])
def test_bad_hinfgen_extension_is_refused_with_its_line(tmp_path, extra, tag, message):
    path = write_urdf(tmp_path, f"""
        {link("b")}{link("l1")}
        {joint("j1", "b", "l1", extra='<axis xyz="0 0 1"/>' + extra)}
    """)
    (problem,) = problems_of(path)
    assert problem.message == message and problem.line == 4 and problem.field == f"joint[name=j1].hinfgen:{tag}"


def test_negative_damping_is_refused(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b")}{link("l1")}
        {joint("j1", "b", "l1", extra='<axis xyz="0 0 1"/><dynamics damping="-0.5"/>')}
    """)
    (problem,) = problems_of(path)
    assert "damping must be a finite number >= 0 (N m s/rad)" in problem.message


# --------------------------------------------------------------------------- errors

def test_branching_tree_needs_tip(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b")}{link("l1")}{link("left")}{link("right")}
        {joint("j1", "b", "l1")}{joint("jl", "l1", "left")}{joint("jr", "l1", "right")}
    """)
    (problem,) = problems_of(path)
    assert problem.field == "link[name=l1]"
    assert problem.line == 3
    assert problem.message == ("the chain branches here (jl -> left, jr -> right); choose its end with --tip "
                               "(leaf links below b: left, right)")
    assert load_urdf(path, tip="right").ndof == 2


def test_mimic_joint(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b")}{link("l1")}{link("l2")}
        {joint("j1", "b", "l1")}
        {joint("j2", "l1", "l2", extra='<axis xyz="0 0 1"/><mimic joint="j1" multiplier="2"/>')}
    """)
    (problem,) = problems_of(path)
    assert problem.field == "joint[name=j2].mimic"
    assert problem.line == 5
    assert problem.message == "mimics joint 'j1'; coupled (mimic) joints are not supported in the chain"


@pytest.mark.parametrize("kind", ["floating", "planar"])
def test_floating_or_planar_joint(tmp_path, kind):
    path = write_urdf(tmp_path, f"""
        {link("world", "")}{link("b")}{link("l1")}
        {joint("free", "world", "b", kind=kind)}
        {joint("j1", "b", "l1")}
    """)
    (problem,) = problems_of(path)
    assert problem.field == "joint[name=free].type"
    assert problem.message == (f"a {kind} joint cannot be part of the chain (only revolute, continuous, "
                               "prismatic and fixed joints can); choose --base below it")
    robot = load_urdf(path, base="b")  # below it, fine; gravity taken with it at q = 0
    assert robot.ndof == 1
    assert "gravity is taken with them at q = 0" in robot.warnings[0].message


def test_missing_inertial_on_a_moving_link(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1", "")}{link("l2")}
        {joint("j1", "b", "l1")}{joint("j2", "l1", "l2")}
    """)
    (problem,) = problems_of(path)
    assert problem.field == "link[name=l1].inertial"
    assert problem.line == 3
    assert problem.message.startswith("missing: link 'l1' is moved by joint 'j1', and neither it gives an "
                                      "<inertial>; every moving link needs mass data")


def test_missing_inertial_on_the_last_link_is_an_error_too(tmp_path):
    """Documented decision: a massless leaf would make its joint's column of M zero."""
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1")}{link("l2", "")}
        {joint("j1", "b", "l1")}{joint("j2", "l1", "l2")}
    """)
    (problem,) = problems_of(path)
    assert problem.field == "link[name=l2].inertial"
    assert "M(q) is singular" in problem.message


def test_inertial_on_a_fixed_child_is_enough(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1", "")}{link("l1_mass")}
        {joint("j1", "b", "l1")}{joint("m", "l1", "l1_mass", kind="fixed", extra="")}
    """)
    robot = load_urdf(path)
    assert robot.masses == (1.0,)
    np.testing.assert_allclose(robot.joints[0].com, [0.1, 0, 0])


def test_explicit_zero_mass_is_accepted(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1", inertial(mass=0, diag=(0, 0.3, 0)))}{link("l2")}
        {joint("j1", "b", "l1")}{joint("j2", "l1", "l2", extra='<axis xyz="0 1 0"/>')}
    """)
    robot = load_urdf(path)
    assert robot.joints[0].mass == 0.0
    np.testing.assert_allclose(robot.joints[0].inertia, np.diag([0, 0.3, 0]))


def test_inertia_not_positive_semidefinite(tmp_path):
    bad = ('<inertial><mass value="1"/>'
           '<inertia ixx="0.01" ixy="0.05" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>')
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("upper_arm", bad)}
        {joint("j1", "b", "upper_arm")}
    """)
    (problem,) = problems_of(path)
    assert problem.field == "link[name=upper_arm].inertial.inertia"
    assert problem.line == 3
    assert problem.message.startswith("must be positive semidefinite; its eigenvalues are [-0.04")


def test_bad_mass_and_missing_inertia_attributes(tmp_path):
    negative = '<inertial><mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>'
    partial = '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1", negative)}
        {joint("j1", "b", "l1")}
    """)
    (problem,) = problems_of(path)
    assert (problem.field, problem.message) == ("link[name=l1].inertial.mass", "must be a finite number >= 0 (kg), got -1.0")
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1", partial)}
        {joint("j1", "b", "l1")}
    """)
    (problem,) = problems_of(path)
    assert problem.field == "link[name=l1].inertial.inertia"
    assert problem.message == ("missing attributes ixy, ixz, iyz; URDF needs all of ixx, ixy, ixz, iyy, iyz, izz")


def test_origins_need_three_finite_numbers(tmp_path):
    """The transforms are computed exactly from the file's numbers, so each must be one."""
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1", inertial(xyz="0 nan 0"))}
        {joint("j1", "b", "l1", extra='<origin xyz="0 0" rpy="0 0 x"/><axis xyz="0 0 1"/>')}
    """)
    text = path.read_text().replace('<origin xyz="0.1 0 0"/>', "")
    path.write_text(text)
    problems = problems_of(path)
    assert [(p.field, p.line, p.message) for p in problems] == [
        ("joint[name=j1].origin.xyz", 4, "must be three finite numbers, got '0 0'"),
        ("joint[name=j1].origin.rpy", 4, "must be three finite numbers, got '0 0 x'"),
        ("link[name=l1].inertial.origin.xyz", 3, "must be three finite numbers, got '0 nan 0'"),
    ]


@pytest.mark.parametrize("option", ["base", "tip"])
def test_unknown_base_or_tip(option):
    (problem,) = problems_of(FIXTURES / "arm_fixed.urdf", **{option: "link_2"})
    assert problem.field == f"--{option}"
    assert problem.message == "no link named 'link_2' in the URDF; did you mean 'link2' or 'link1' or 'link1b'?"


def test_base_not_above_tip():
    (problem,) = problems_of(FIXTURES / "arm_fixed.urdf", base="link2", tip="link1")
    assert problem.field == "--base"
    assert problem.message == ("link 'link2' is not on the way from the root to the tip 'link1' "
                               "(the tip's root is 'world')")


def test_no_moving_joint_between_base_and_tip():
    (problem,) = problems_of(FIXTURES / "arm_fixed.urdf", base="world", tip="base_link")
    assert problem.message == "no revolute, continuous or prismatic joint between 'world' and 'base_link'"


def test_zero_axis_and_bad_limits_are_all_reported(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1")}{link("l2")}
        {joint("j1", "b", "l1", extra='<axis xyz="0 0 0"/>')}
        {joint("j2", "l1", "l2", extra='<axis xyz="1 0 0"/><limit lower="1" upper="-1" effort="-2"/>')}
    """)
    problems = problems_of(path)
    assert [(p.field, p.line, p.message) for p in problems] == [
        ("joint[name=j1].axis", 4, "must be a non-zero finite vector, got [0.0, 0.0, 0.0]"),
        ("joint[name=j2].limit", 5, "lower (1) must not be above upper (-1)"),
        ("joint[name=j2].limit", 5, "effort must be a finite number >= 0 (N m or N), got -2.0"),
    ]


def test_structural_errors(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1")}{link("l1")}
        {joint("j1", "b", "l1", kind="hinge")}
        {joint("j2", "l1", "nowhere")}
    """)
    problems = problems_of(path)
    assert [(p.field, p.message) for p in problems] == [
        ("link[name=l1]", "a second link of this name (the first is on line 3)"),
        ("joint[name=j1].type", "unknown joint type 'hinge'; URDF joint types: revolute, continuous, prismatic, "
                                "fixed, floating, planar"),
        ("joint[name=j2].child", "no link named 'nowhere'"),
    ]


def test_closed_chain(tmp_path):
    path = write_urdf(tmp_path, f"""
        {link("b", "")}{link("l1")}{link("l2")}
        {joint("j1", "b", "l1")}{joint("j2", "l1", "l2")}{joint("j3", "b", "l2")}
    """)
    (problem,) = problems_of(path)
    assert problem.field == "joint[name=j3].child"
    assert "already the child of joint 'j2'" in problem.message


def test_not_xml_not_urdf_no_file(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="x">\n  <link name="a">\n</robot>\n')
    (problem,) = problems_of(path)
    assert problem.line == 3 and problem.message.startswith("not well-formed XML")
    path.write_text('<sdf version="1.6"/>\n')
    (problem,) = problems_of(path)
    assert problem.message == "the root element is <sdf>, a URDF file has <robot>"
    (problem,) = problems_of(tmp_path / "missing.urdf")
    assert problem.message == "no such file"


# --------------------------------------------------------------------------- the front ends

def test_load_robot_and_the_command_line_options():
    from hinfgen.commands.common import add_robot_argument, robot_from_args  # an ImportError fails the test
    parser = argparse.ArgumentParser()
    add_robot_argument(parser)
    args = parser.parse_args([str(FIXTURES / "arm_fixed.urdf"), "--tip", "link2"])
    robot = robot_from_args(args, show_warnings=False)
    assert robot.ndof == 2 and np.array_equal(robot.tool, np.eye(4))
    assert load_robot(FIXTURES / "puma560.urdf", base="base_link").ndof == 6
    with pytest.raises(InputFileError, match=r"planar2: --base b and --tip t: only a URDF robot has links"):
        load_robot("planar2", base="b", tip="t")  # a DH robot is a chain already: not silently ignored
    with pytest.raises(InputFileError, match=r"--tip t: only a URDF robot"):
        load_robot(Path(hinfgen.robot.__file__).parent / "builtin" / "rm10.yaml", tip="t")
    args = parser.parse_args(["planar2"])
    assert (args.base, args.tip) == (None, None)


# --------------------------------------------------------------------------- third-party URDFs



@pytest.mark.parametrize("relative, base, tip, ndof", [
    (UR5, "base_link", "tool0", 6),
    (PANDA, "panda_link0", "panda_link8", 7),
    (PANDA, "panda_link0", "panda_hand_tcp", 7),
])
def test_third_party_urdf(relative, base, tip, ndof):
    path = robot_data(relative)
    robot = load_urdf(path, base=base, tip=tip)
    chain = read_chain(path, base=base, tip=tip)
    assert robot.ndof == ndof
    rng = np.random.default_rng(RNG_SEED)
    q = np.array([rng.uniform(*j.limits.position) for j in robot.joints])
    qd = rng.normal(size=ndof)
    m = reference.mass_matrix(robot, q)
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12)
    assert np.linalg.eigvalsh(m)[0] > 0
    skew = reference.mass_matrix_derivative(robot, q, qd) - 2 * reference.coriolis_matrix(robot, q, qd)
    np.testing.assert_allclose(skew, -skew.T, rtol=0, atol=1e-10)
    assert np.all(np.isfinite(reference.gravity(robot, q)))
    links = [j.link for j in chain.joints]
    theirs = library_fk(path, base, links + [tip], {j.name: qi for j, qi in zip(chain.joints, q)})
    ours = chain_transforms(robot, q)
    for a, b in zip(ours + [ours[-1] @ robot.tool], theirs):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_ur5_details():
    path = robot_data(UR5)
    robot = load_urdf(path, base="base_link", tip="tool0")
    assert robot.name == "ur5"
    assert [j.limits.torque for j in robot.joints] == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    assert robot.joints[0].limits.velocity == 3.15
    chain = read_chain(path, base="base_link", tip="tool0")
    assert chain.joints[-1].merged == ("ee_link", "tool0")
    assert chain.on_base == ("base",)
    (problem,) = problems_of(path)  # the tree branches at the wrist: ee_link and tool0
    assert problem.field == "link[name=wrist_3_link]"
    assert "choose its end with --tip" in problem.message


def test_panda_hand_is_merged_and_fingers_left_out():
    path = robot_data(PANDA)
    robot = load_urdf(path, tip="panda_hand")
    chain = read_chain(path, tip="panda_hand")
    assert chain.base == "panda_link0"
    assert chain.joints[-1].merged == ("panda_link8", "panda_hand", "panda_hand_tcp")
    assert chain.ignored == ("panda_leftfinger", "panda_rightfinger")
    assert [w.field for w in robot.warnings] == ["joint[name=panda_finger_joint1]", "joint[name=panda_finger_joint2]"]
    assert robot.warnings[0].message == ("prismatic joint off the chain: panda_leftfinger (0.015 kg) left out of "
                                         "the model; pick a different --tip to include it")
    # link7 (0.735522 kg) + hand (0.73 kg)
    assert robot.joints[-1].mass == pytest.approx(0.735522 + 0.73)
    (problem,) = problems_of(path)  # without --tip: the fingers branch
    assert problem.field == "link[name=panda_hand]"


@pytest.mark.slow
@pytest.mark.parametrize("relative, base, tip", [(UR5, "base_link", "tool0"), (PANDA, "panda_link0", "panda_link8")])
def test_third_party_urdf_generates_verified_c(tmp_path, relative, base, tip):
    """The whole path for a real URDF: hinfgen generate, then the C against the NumPy reference."""
    from hinfgen.design.closed_form import particular_design
    from hinfgen.commands.cli import main
    from hinfgen.check.verify import verify_controller

    path = robot_data(relative)
    out = tmp_path / "ctrl"
    assert main(["generate", str(path), "--base", base, "--tip", tip, "--out", str(out)]) == 0
    assert any(out.glob("*_hinf.c"))
    robot = load_urdf(path, base=base, tip=tip)
    report = verify_controller(robot, particular_design(robot.ndof, 0.5, 1.0, 3.0, 0.4), states=50, steps=100)
    assert report.passed, report
