"""MuJoCo as a third oracle of M, C q̇ + G and the link frames, and as the plant of the paper's loop."""
from __future__ import annotations

import dataclasses
import json

import mujoco  # a core check: a missing MuJoCo fails here (make test installs hinfgen[mujoco])
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from hinfgen.dynamics import inertia, reference
from hinfgen.commands.cli import main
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
    assert len(notes) == 1 and notes[0].startswith("link 6 (joint joint6): MuJoCo takes its inertial frame as the "
                                                   "link frame (offsets below about 1e-6 m or rad): COM off by 4e-07 m")
    q = np.full(6, 0.4)
    G = MujocoPlant(robot).terms(q, np.zeros(6))[1]
    assert np.max(np.abs(G - reference.gravity(robot, q))) > 1e-7  # the dropped offset, m g |c| ~ 1e-6


def test_refused_links_are_rewritten_with_the_same_base_parameters():
    robot = load_robot("puma560")
    equivalent, notes = mujoco_robot(robot)
    assert [note.split(":")[0] for note in notes] == ["link 1 (joint joint1)", "link 3 (joint joint3)"]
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
    with pytest.raises(HinfgenError, match=r"link 1 \(joint joint1\): MuJoCo refuses .* no dynamically equivalent"):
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


ONE_JOINT = """\
name: one_joint
description: one link turning about the vertical (no gravity torque), friction as the RM-10's drives have
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - joint: revolute
    alpha: 0.0
    a: 0.5
    d: 0.0
    mass: 2.0
    com: [-0.25, 0.0, 0.0]
    inertia: [[0.01, 0.0, 0.0], [0.0, 0.041666666666666664, 0.0], [0.0, 0.0, 0.041666666666666664]]
    friction: {viscous: 0.5, coulomb: [2.0, -3.0], static: 4.0, stribeck_velocity: 0.01}
"""


@pytest.fixture(scope="module")
def one_joint(tmp_path_factory):
    path = tmp_path_factory.mktemp("robot") / "one_joint.yaml"
    path.write_text(ONE_JOINT)
    robot = load_robot(str(path))
    return robot, friction_model(robot, "robot")


def push(robot, friction, torque, qd0=0.0, samples=200):
    """``samples`` 1-ms samples of the MuJoCo plant under a constant joint torque from ``q = 0, q̇ = qd0``."""
    integrator = MujocoPlant(robot).integrator(friction, 1e-3, 4)
    q, qd = np.zeros(1), np.array([qd0])
    for _ in range(samples):
        q, qd = integrator.advance(q, qd, np.full((4, 1), torque))
    return q[0], qd[0], bool(integrator.held(q, qd)[0])


def test_asymmetric_coulomb_is_exact_on_mujoco_while_the_joint_slides(one_joint):
    """Driven with the torque friction.py says balances its friction at 0.5 rad/s (Tc+ = 2 forwards,
    |Tc-| = 3 backwards, plus Fv q̇; Stribeck gone at 50 v_s), the joint keeps its velocity both ways:
    MuJoCo's frictionloss (the mean 2.5) and the bias torque (+0.5) give exactly friction.py's torque.
    A bias of the wrong sign would change q̇ by 1/I ≈ 5 rad/s in 0.2 s."""
    robot, friction = one_joint
    integrator = MujocoPlant(robot).integrator(friction, 1e-3, 4)
    np.testing.assert_array_equal(integrator.model.dof_frictionloss, [2.5])
    np.testing.assert_array_equal(integrator.friction.bias, [0.5])
    np.testing.assert_array_equal(integrator.model.dof_damping, [0.5])
    for v in (0.5, -0.5):
        sign = np.sign([v])
        torque = -(friction.kinetic(sign, np.array([v])) - friction.viscous * v)[0]  # friction.py's, cancelled
        assert torque == pytest.approx(2.25 if v > 0 else -3.25, abs=1e-15)
        q, qd, held = push(robot, friction, torque, qd0=v)
        assert qd == pytest.approx(v, abs=1e-9) and q == pytest.approx(0.2 * v, abs=1e-9) and not held


def test_asymmetric_coulomb_at_rest_holds_in_its_asymmetric_band(one_joint):
    """From rest, MuJoCo holds the joint while -|Tc-| <= u <= Tc+ (-3 <= u <= 2) and lets it slide outside:
    +2.5 N m slides, -2.5 N m is held (it creeps: a soft constraint). The Karnopp plant holds both up to
    Fs = 4: the static level MuJoCo does not model, which docs/mujoco.md says."""
    robot, friction = one_joint
    slide = {u: push(robot, friction, u) for u in (1.8, 2.2, -2.7, -3.3, 2.5, -2.5)}
    for u in (1.8, -2.7, -2.5):  # held: creeps up to 2.8e-3 rad in 0.2 s (measured)
        q, qd, held = slide[u]
        assert held and abs(q) < 3.5e-3, (u, q)
    for u in (2.2, -3.3, 2.5):  # slides: (|u| - level) / I >= 1.2 rad/s^2, 0.020 rad or more in 0.2 s (measured)
        q, qd, held = slide[u]
        assert not held and abs(q) > 0.015 and np.sign(q) == np.sign(u), (u, q)
    notes = MujocoPlant(robot).integrator(friction, 1e-3, 4).friction.notes
    assert notes[0].startswith("joint 1") and "static friction Fs = 4" in notes[0] and "Tc+ = 2" in notes[0]
    assert "|Tc-| = 3" in notes[0] and "Stribeck curve (v_s = 0.01" in notes[0]
    assert "soft constraint" in notes[-1] and len(notes) == 2


def test_a_karnopp_model_asked_for_as_such_is_refused_on_mujoco():
    """The robot file's friction is approximated with notes; a Friction built as a Karnopp or Stribeck model
    (not from a robot file) is refused."""
    robot = load_robot("planar2")
    for friction, message in ((Friction([1.0, 0.0], [1.5, 0.0], [0.0, 0.0]), "cannot express Karnopp stiction"),
                              (Friction([2.0, 0.0], [2.0, 0.0], [0.0, 0.0], coulomb_negative=[1.0, 0.0]),
                               "cannot express Karnopp stiction"),  # Fs = 2 above |Tc-| = 1
                              (Friction([1.0, 0.0], [1.0, 0.0], [0.0, 0.0], stribeck_velocity=[0.01, 0.0]),
                               "no Stribeck friction")):
        with pytest.raises(HinfgenError, match=message):
            MujocoPlant(robot).integrator(friction, 1e-3, 4)
    assert main(["simulate", "planar2", "--plant", "mujoco", "--friction", "coulomb", "--time", "0.1",
                 "--no-plots", "--quiet"]) == 2


@pytest.mark.slow
def test_paper_run_on_mujoco_leaves_the_error_of_section_5_like_casadi(tmp_path):
    """`hinfgen simulate rm10 --paper --plant mujoco` against the CasADi plant (docs/mujoco.md's figures).

    Per joint the largest error agrees within 5 % except on joint 5 (CasADi 0.0048 rad, MuJoCo 0.013 rad);
    the error does not vanish on either (largest at the end 7.5e-3 rad, joint 1, CasADi; 6.7e-3 rad,
    joint 2, MuJoCo). Karnopp holds a joint exactly until the dead zone + static friction is reached and it
    breaks away (joints 1, 5, 6); MuJoCo has no static level and a held joint creeps (up to 4.9e-3 rad in the
    last second, joint 4) while the integral charges: every joint is held at the end, none broke away.
    """
    runs = {}
    for plant in ("casadi", "mujoco"):
        out = tmp_path / plant
        assert main(["simulate", "rm10", "--paper", "--plant", plant, "--no-plots", "--quiet", "--out", str(out)]) == 0
        runs[plant] = (json.loads((out / "summary.json").read_text()), (out / "summary.md").read_text())
    casadi, mj = (runs[p][0] for p in ("casadi", "mujoco"))
    text = runs["mujoco"][1]
    assert "MuJoCo back end" in text and "## Section 5, claim by claim" in text
    assert mj["scenario"]["plant"] == "mujoco" and casadi["plant_friction_notes"] == []
    notes = mj["plant_friction_notes"]
    assert len(notes) == 7 and all(f"- plant friction note: {note}" in text for note in notes)
    assert "joint 2" in notes[1] and "static friction Fs = 9" in notes[1] and "|Tc-| = 7.5" in notes[1]
    e_c, e_m = (np.array(s["laws"]["pid"]["metrics"]["max_abs_e"]) for s in (casadi, mj))
    close = np.abs(e_m / e_c - 1) < 0.05
    assert close.tolist() == [True, True, True, True, False, True]
    assert e_c[4] == pytest.approx(0.0048, rel=0.02) and e_m[4] == pytest.approx(0.0133, rel=0.02)
    claims = mj["section5"]
    assert claims["a_max_abs_e"] == pytest.approx(0.0771, rel=0.02) and claims["a_worst_joint"] == 3
    assert claims["b_final_abs_e"] == pytest.approx(6.7e-3, rel=0.02) and claims["b_worst_joint"] == 2
    assert casadi["section5"]["b_final_abs_e"] == pytest.approx(7.5e-3, rel=0.02)
    assert claims["b_joints_stuck_at_end"] == [1, 2, 3, 4, 5, 6] and claims["c_joints_with_breakaway"] == []
    assert max(j["end_drift"] for j in claims["joints"]) == pytest.approx(4.9e-3, rel=0.05)
    assert casadi["section5"]["c_joints_with_breakaway"] == [1, 5, 6]
