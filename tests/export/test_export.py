"""``hinfgen export``: MJCF and URDF files that load back (MuJoCo, our URDF front end, yourdfpy), same dynamics."""
from __future__ import annotations

import dataclasses
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from hinfgen.dynamics import reference
from hinfgen.commands.cli import main
from hinfgen.export.urdf import write_urdf
from hinfgen.robot.robotfile import builtin_names, load_robot
from hinfgen.robot.urdf import load_urdf
from support.robot_strategies import robots
from support.urdf_data import library_fk

TOL = 1e-12


def states(robot, count=3, seed=7):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-2, 2, robot.ndof), rng.uniform(-2, 2, robot.ndof)) for _ in range(count)]


def close(a, b, scale=1.0):
    np.testing.assert_allclose(a, b, rtol=0, atol=TOL * max(np.max(np.abs(b)), scale))


def gravity_scale(robot) -> float:
    """|g| x total mass x a length bound of the arm: the size of G that 1e-12 is relative to (the URDF
    front end snaps entries within 1e-12 of 0 and +-1, so a DH angle of 1e-12 comes back as 0)."""
    reach = 1.0 + sum(float(np.linalg.norm(j.origin[:3, 3]) + np.linalg.norm(j.com)) for j in robot.joints)
    return float(np.linalg.norm(robot.gravity)) * sum(robot.masses) * reach


def assert_same_mcg(robot, other):
    for q, qd in states(robot):
        M = reference.mass_matrix(robot, q, full=True)
        close(reference.mass_matrix(other, q, full=True), M)
        close(reference.coriolis_matrix(other, q, qd, full=True), reference.coriolis_matrix(robot, q, qd, full=True),
              np.max(np.abs(M)) * np.max(np.abs(qd)))  # C ~ M q̇: the scale of a snapped 1e-12
        close(reference.gravity(other, q), reference.gravity(robot, q), gravity_scale(robot))


@pytest.mark.parametrize("name", builtin_names())
def test_mjcf_file_loads_in_mujoco_with_the_same_m_c_g(name, tmp_path, capsys):
    path = tmp_path / f"{name}.xml"
    assert main(["export", name, "--mjcf", str(path)]) == 0
    assert f"wrote {path}" in capsys.readouterr().out
    robot = load_robot(name)
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    n = robot.ndof
    for q, qd in states(robot):
        data.qpos[:], data.qvel[:] = q, np.zeros(n)
        mujoco.mj_forward(model, data)
        M = np.zeros((n, n))
        mujoco.mj_fullM(model, data, M)
        G = data.qfrc_bias.copy()
        data.qvel[:] = qd
        mujoco.mj_forward(model, data)
        close(M, reference.mass_matrix(robot, q, full=True))
        close(G, reference.gravity(robot, q))
        close(data.qfrc_bias - G, reference.coriolis_matrix(robot, q, qd, full=True) @ qd)
    limits = [j.limits.torque for j in robot.joints]
    np.testing.assert_array_equal(model.actuator_ctrlrange[:, 1], limits)
    np.testing.assert_array_equal(model.opt.gravity, robot.gravity)
    assert not np.any(model.geom_contype) and not np.any(model.geom_conaffinity)


@pytest.mark.parametrize("name", builtin_names())
def test_urdf_file_loads_back_with_the_same_m_c_g_and_yourdfpy_agrees(name, tmp_path):
    path = tmp_path / f"{name}.urdf"
    assert main(["export", name, "--urdf", str(path)]) == 0
    robot, back = load_robot(name), load_urdf(path)
    assert_same_mcg(robot, back)
    q = states(robot, 1)[0][0]
    links = [f"link{i + 1}" for i in range(robot.ndof)] + ["tool"]
    frames = reference.link_transforms(robot, q)
    ours = frames + [frames[-1] @ robot.tool]
    root = "world" if not np.array_equal(robot.gravity, [0.0, 0.0, -9.81]) else "base"
    theirs = library_fk(path, "base", links, dict(zip([j.name for j in robot.joints], q)))
    for a, b in zip(ours, theirs):
        np.testing.assert_allclose(b, a, rtol=0, atol=TOL)
    assert (root == "world") == (name == "planar2")  # planar2's gravity is along -y: a turned root link


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(robots(1, 7))
def test_random_dh_robots_round_trip_through_urdf(tmp_path, robot):
    g = np.asarray(robot.gravity)
    robot = dataclasses.replace(robot, gravity=9.81 * g / np.linalg.norm(g) if np.linalg.norm(g) > 0.1
                                else np.array([0.0, 0.0, -9.81]))
    path = tmp_path / "random.urdf"
    path.write_text(write_urdf(robot)[0])
    assert_same_mcg(robot, load_urdf(path))


def test_urdf_refuses_what_it_cannot_hold():
    robot = load_robot("rm10")
    heavy = dataclasses.replace(robot, gravity=np.array([0.0, 0.0, -3.7]))
    with pytest.raises(Exception, match="URDF has no gravity field"):
        write_urdf(heavy)


def test_armature_and_the_coulomb_pair_round_trip_through_the_extension_elements(tmp_path):
    """URDF has no armature: hinfgen writes ``<hinfgen:armature>`` (and ``<hinfgen:coulomb>`` for an
    asymmetric pair); read back, M (which holds the armature on its diagonal) is the same."""
    from hinfgen.robot.model import Friction

    robot = load_robot("puma560")
    assert all(robot.armatures)  # its drives' J_m G^2
    joints = (dataclasses.replace(robot.joints[0], friction=Friction(viscous=1.5, coulomb=(2.9, -3.2))),) + \
        robot.joints[1:]
    robot = dataclasses.replace(robot, joints=joints)
    text, notes = write_urdf(robot)
    assert text.count("<hinfgen:armature value=") == robot.ndof and 'xmlns:hinfgen="urn:hinfgen:urdf"' in text
    asymmetric = [j.friction.coulomb[0] != -j.friction.coulomb[1] for j in robot.joints]
    assert '<hinfgen:coulomb positive="2.9" negative="-3.2"/>' in text
    assert text.count("<hinfgen:coulomb") == sum(asymmetric) >= 1
    assert any("asymmetric" in note and "hinfgen:coulomb keeps the pair" in note for note in notes)
    path = tmp_path / "puma560.urdf"
    path.write_text(text)
    back = load_urdf(path)
    assert back.armatures == robot.armatures
    assert [j.friction.coulomb for j in back.joints] == [j.friction.coulomb for j in robot.joints]
    assert_same_mcg(robot, back)
    without = dataclasses.replace(robot, joints=tuple(dataclasses.replace(j, armature=0.0) for j in robot.joints))
    q = states(robot, 1)[0][0]
    assert np.max(np.abs(reference.mass_matrix(back, q, full=True)
                         - reference.mass_matrix(without, q, full=True))) > 0.1  # the armature is really there


def test_urdf_writes_no_made_up_limits(tmp_path):
    """An unknown limit is left out, never 0 (ROS reads effort="0" as 'no torque allowed'); a revolute
    joint without position limits is continuous and, with no limit at all, has no <limit>."""
    from hinfgen.robot.model import Limits

    robot = load_robot("planar2")
    free = dataclasses.replace(robot.joints[0], limits=Limits())
    speed_only = dataclasses.replace(robot.joints[1], limits=Limits(position=(-1.0, 2.0), velocity=3.0))
    robot = dataclasses.replace(robot, joints=(free, speed_only))
    text, notes = write_urdf(robot)
    assert 'effort="0' not in text and 'velocity="0' not in text
    first, second = (text.split(f'<joint name="{j.name}"')[1].split("</joint>")[0] for j in robot.joints)
    assert 'type="continuous"' in first and "<limit" not in first
    assert 'type="revolute"' in second and '<limit lower="-1.0" upper="2.0" velocity="3.0"/>' in second
    assert [note.split(":")[0] for note in notes] == ["joint 1 (joint1)", "joint 2 (joint2)"]
    path = tmp_path / "limits.urdf"
    path.write_text(text)
    back = load_urdf(path)
    assert [dataclasses.astuple(j.limits) for j in back.joints] == [(None, None, None), ((-1.0, 2.0), 3.0, None)]
    assert not back.warnings


def test_friction_is_written_and_asymmetric_coulomb_as_its_mean(tmp_path, capsys):
    from hinfgen.export.mjcf import load_model, write_mjcf
    from hinfgen.robot.model import Friction

    robot = load_robot("rm10")
    joints = (dataclasses.replace(robot.joints[0], friction=Friction(viscous=5.8, coulomb=(2.9, -3.2))),) + \
        robot.joints[1:]
    doc = write_mjcf(dataclasses.replace(robot, joints=joints))
    model = load_model(doc.text)
    assert model.dof_damping[0] == 5.8 and model.dof_frictionloss[0] == pytest.approx(3.05, abs=1e-15)
    assert any("asymmetric" in note and "3.05" in note for note in doc.notes)


def test_export_errors_exit_2_and_write_nothing(tmp_path, capsys):
    assert main(["export", "rm10"]) == 2
    assert "give --mjcf FILE and/or --urdf FILE" in capsys.readouterr().err
    assert main(["export", "rm10", "--urdf", str(tmp_path)]) == 2  # a directory
    assert main(["export", "rm10", "--mjcf", str(tmp_path / "a.xml"), "--urdf", str(tmp_path / "b.urdf")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.xml", "b.urdf"]  # no staging files left


def test_without_mujoco_the_plant_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    assert main(["simulate", "planar2", "--plant", "mujoco", "--time", "0.1", "--out", str(tmp_path / "r")]) == 2
    assert "pip install 'hinfgen[mujoco]'" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
