"""MuJoCo as a third oracle of M, C q̇ + G and the link frames, and as the plant of the paper's loop."""
from __future__ import annotations

import dataclasses

import mujoco  # a core check: a missing MuJoCo fails here (make test installs hinfgen[mujoco])
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from hinfgen.dynamics import inertia, reference
from hinfgen.util.errors import HinfgenError
from hinfgen.export.mjcf import load_model, mujoco_robot, write_mjcf
from hinfgen.robot.model import Friction as ModelFriction
from hinfgen.sim.plant_mujoco import MujocoPlant
from hinfgen.robot.robotfile import builtin_names, load_robot
from hinfgen.sim.friction import Friction, friction_model
from hinfgen.sim.scenario import Scenario
from hinfgen.sim.loop import make_design
from hinfgen.sim.experiment import simulate
from hinfgen.robot.urdf import load_urdf
from support.robot_strategies import robots
from support.urdf_data import PANDA, UR5, robot_data

RNG_SEED = 20261215
TOL = 1e-9


def with_armature(robot, rng):
    joints = tuple(dataclasses.replace(j, armature=float(rng.uniform(0.0, 2.0))) for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


def assert_mujoco_equals_reference(robot, samples=3, seed=RNG_SEED):
    model = load_model(write_mjcf(robot).text)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    n = robot.ndof
    for _ in range(samples):
        q, qd = rng.uniform(-2.0, 2.0, n), rng.uniform(-2.0, 2.0, n)
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        M = np.zeros((n, n))
        mujoco.mj_fullM(model, data, M)
        M_ref = reference.mass_matrix(robot, q, full=True)
        bias_ref = reference.rnea(robot, q, qd, np.zeros(n))
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=TOL * np.max(np.abs(M_ref)))
        np.testing.assert_allclose(data.qfrc_bias, bias_ref, rtol=0, atol=TOL * max(np.max(np.abs(bias_ref)), 1.0))
        frames = reference.link_transforms(robot, q)
        reach = 1.0 + sum(np.linalg.norm(j.origin[:3, 3]) for j in robot.joints) + np.linalg.norm(robot.tool[:3, 3])
        for i, frame in enumerate(frames):  # body i + 1 is link i (body 0 is the world)
            np.testing.assert_allclose(data.xpos[i + 1], frame[:3, 3], rtol=0, atol=TOL * reach)
            np.testing.assert_allclose(data.xmat[i + 1].reshape(3, 3), frame[:3, :3], rtol=0, atol=TOL)
        tool = frames[-1] @ robot.tool  # (MuJoCo 4 drops a site offset of 1e-10 m: hence relative to the reach)
        np.testing.assert_allclose(data.site_xpos[0], tool[:3, 3], rtol=0, atol=TOL * reach)
        np.testing.assert_allclose(data.site_xmat[0].reshape(3, 3), tool[:3, :3], rtol=0, atol=TOL)


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_models_equal_the_reference_in_mujoco(name):
    robot = load_robot(name)
    assert_mujoco_equals_reference(robot)
    assert_mujoco_equals_reference(with_armature(robot, np.random.default_rng(1)))


@pytest.mark.parametrize("relative, base, tip", [(UR5, "base_link", "tool0"), (PANDA, "panda_link0", "panda_hand_tcp")])
def test_ur5_and_panda_equal_the_reference_in_mujoco(relative, base, tip):
    robot = load_urdf(robot_data(relative), base=base, tip=tip)
    assert_mujoco_equals_reference(with_armature(robot, np.random.default_rng(2)))


def below_mujoco_resolution(robot) -> bool:
    return any("MuJoCo takes" in note for note in write_mjcf(robot).notes)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robots(1, 7))
def test_random_robots_with_prismatic_joints_equal_the_reference_in_mujoco(robot):
    assume(not below_mujoco_resolution(robot))  # the writer says so for those: the next test
    assert_mujoco_equals_reference(with_armature(robot, np.random.default_rng(robot.ndof)), samples=2)


def test_offsets_below_mujoco_resolution_are_named():
    """MuJoCo takes a COM within 1e-6 m of its body origin as the origin: the writer notes it, and it is real."""
    robot = load_robot("rm10")
    robot = dataclasses.replace(robot, joints=tuple(dataclasses.replace(j, friction=ModelFriction())
                                                    for j in robot.joints))  # only the offset to note
    last = dataclasses.replace(robot.joints[-1], com=np.array([4e-7, 0.0, 0.0]), inertia=np.diag([0.03, 0.02, 0.01]))
    robot = dataclasses.replace(robot, joints=robot.joints[:-1] + (last,))
    notes = write_mjcf(robot).notes
    assert len(notes) == 1 and notes[0].startswith("link 6 (joint joint5): MuJoCo takes its inertial frame as the "
                                                   "link frame (offsets below about 1e-6 m or rad): COM off by 4e-07 m")
    q = np.full(6, 0.4)
    G = MujocoPlant(robot).terms(q, np.zeros(6))[1]
    assert np.max(np.abs(G - reference.gravity(robot, q))) > 1e-7  # the dropped offset, m g |c| ~ 1e-6


def test_refused_links_are_rewritten_with_the_same_base_parameters():
    robot = load_robot("puma560")
    equivalent, notes = mujoco_robot(robot)
    assert [note.split(":")[0] for note in notes] == ["link 1 (joint joint0)", "link 3 (joint joint2)"]
    assert equivalent.joints[0].mass > 0 and equivalent.joints[2].mass == robot.joints[2].mass
    changed = [not np.array_equal(a.inertia, b.inertia) for a, b in zip(robot.joints, equivalent.joints)]
    assert changed == [True, True, True, False, False, False]  # link 2 lent link 3 its inertia
    for a, b in zip(inertia.base_parameters(robot), inertia.base_parameters(equivalent)):
        assert b.mass == pytest.approx(a.mass, abs=1e-12)
        np.testing.assert_allclose(b.first_moment, a.first_moment, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.inertia, a.inertia, rtol=0, atol=1e-12)
    assert "boundmass" not in write_mjcf(robot).text and "boundinertia" not in write_mjcf(robot).text


def test_a_link_without_an_equivalent_is_refused_clearly():
    robot = load_robot("planar2")
    bad = dataclasses.replace(robot.joints[0], kind="prismatic", mass=0.0)
    with pytest.raises(HinfgenError, match=r"link 1 \(joint joint0\): MuJoCo refuses .* no dynamically equivalent"):
        write_mjcf(dataclasses.replace(robot, joints=(bad, robot.joints[1])))


def test_the_plant_reports_mujoco_terms():
    robot = with_armature(load_robot("rm10"), np.random.default_rng(3))
    q, qd = np.full(6, 0.3), np.linspace(-1, 1, 6)
    M, bias = MujocoPlant(robot).terms(q, qd)
    np.testing.assert_allclose(M, reference.mass_matrix(robot, q, full=True), rtol=0, atol=1e-12 * np.max(M))
    np.testing.assert_allclose(bias, reference.rnea(robot, q, qd, np.zeros(6)), rtol=0, atol=1e-11)


# --------------------------------------------------------------------------- the closed loop

def paper_run(plant, friction=None):
    robot = load_robot("rm10")
    sim = simulate(robot, {"pid": make_design("pid", 6)}, Scenario(plant=plant, friction=friction))
    return sim.runs["pid"]


def test_paper_experiment_on_mujoco_equals_casadi_without_friction():
    """Both integrate eq. (6) with classical RK4 at 0.25 ms: only rounding and the engines' algorithms differ
    (measured 9.3e-15 rad over the 6 s run; max |e| 1.3e-4 rad on both)."""
    casadi, mj = paper_run("casadi"), paper_run("mujoco")
    assert np.max(np.abs(mj.q - casadi.q)) < 1e-13
    assert np.max(np.abs(mj.tau - casadi.tau)) < 1e-11
    assert np.max(np.abs(mj.e)) == pytest.approx(1.3e-4, rel=0.01)


def test_paper_experiment_with_dry_friction_leaves_an_error_on_both_plants():
    """Coulomb + viscous friction (2 % / 1 % of the torque limits, no stiction above Coulomb) on both plants.

    Measured: max |e| 0.091 rad on both (joint 1); the error at the end stays
    6e-4 – 2e-2 rad per joint on both, but per joint it differs up to 10x: Karnopp
    holds a joint exactly until the integral has built up the break-away torque
    (stick-slip), MuJoCo's frictionloss is a soft constraint under which a held
    joint creeps and the integral ramps differently.
    """
    base = friction_model(load_robot("rm10"), "coulomb")
    friction = Friction(base.coulomb, base.coulomb, base.viscous)
    casadi, mj = paper_run("casadi", friction), paper_run("mujoco", friction)
    for run in (casadi, mj):
        assert np.max(np.abs(run.e)) == pytest.approx(0.0905, rel=0.02)
        end = np.abs(run.e[-1])
        assert np.all(end > 5e-4) and np.max(end) < 0.03
    assert np.max(np.abs(mj.q - casadi.q)) > 1e-3  # the friction models differ, visibly


def test_karnopp_stiction_is_refused_on_mujoco():
    with pytest.raises(HinfgenError, match="cannot express Karnopp stiction"):
        paper_run("mujoco", friction_model(load_robot("rm10"), "coulomb"))


def test_robot_file_friction_is_mujoco_damping_and_frictionloss():
    """One joint of a weightless arm, pushed with half and twice its Coulomb friction for 0.2 s from rest."""
    robot = load_robot("planar2")
    first = dataclasses.replace(robot.joints[0], friction=ModelFriction(viscous=0.5, coulomb=(2.0, -2.0)))
    second = dataclasses.replace(robot.joints[1], friction=ModelFriction(viscous=0.5, coulomb=(2.0, -2.0)))
    robot = dataclasses.replace(robot, joints=(first, second), gravity=np.zeros(3))
    plant = MujocoPlant(robot)
    friction = friction_model(robot, "robot")  # --friction robot: the file's friction is the scenario's
    integrator = plant.integrator(friction, 1e-3, 4)
    np.testing.assert_array_equal(integrator.model.dof_damping, [0.5, 0.5])
    np.testing.assert_array_equal(integrator.model.dof_frictionloss, [2.0, 2.0])
    assert not np.any(plant.integrator(None, 1e-3, 4).model.dof_frictionloss)  # no scenario friction: none
    moved = {}
    for push in (1.0, 4.0):
        q, qd = np.zeros(2), np.zeros(2)
        integrator = plant.integrator(friction, 1e-3, 4)
        for _ in range(200):
            q, qd = integrator.advance(q, qd, np.tile([push, 0.0], (4, 1)))
        moved[push] = abs(q[0])
    # below frictionloss the joint only creeps (soft constraint; measured 8.6e-4 rad against 0.058 rad)
    assert 0 < moved[1.0] < 0.03 * moved[4.0]
    assert moved[4.0] > 0.05


def test_what_the_mujoco_plant_cannot_express_is_refused():
    robot = load_robot("planar2")
    for friction, message in ((ModelFriction(coulomb=(2.0, -1.0)), "asymmetric Coulomb"),
                              (ModelFriction(coulomb=(1.0, -1.0), static=1.5), "Karnopp stiction"),
                              (ModelFriction(coulomb=(1.0, -1.0), static=1.5, stribeck_velocity=0.01),
                               "Karnopp stiction")):
        joints = (dataclasses.replace(robot.joints[0], friction=friction), robot.joints[1])
        with_friction = dataclasses.replace(robot, joints=joints)
        with pytest.raises(HinfgenError, match=message):
            MujocoPlant(with_friction).integrator(friction_model(with_friction, "robot"), 1e-3, 4)
    stribeck = Friction([1.0, 0.0], [1.0, 0.0], [0.0, 0.0], stribeck_velocity=[0.01, 0.0])
    with pytest.raises(HinfgenError, match="no Stribeck friction"):
        MujocoPlant(robot).integrator(stribeck, 1e-3, 4)
