"""The plant's friction (hinfgen.sim.friction, plant.Integrator): static friction holds a joint at rest
below its break-away torque and lets it go above it (Karnopp and Stribeck), asymmetric Coulomb
friction, and the actuator dead zone that passes nothing below its width."""
from __future__ import annotations

import numpy as np
import pytest

from hinfgen.sim import friction as fr
from hinfgen.util.errors import HinfgenError
from hinfgen.robot.robotfile import load_robot, parse_robot
from hinfgen.sim.loop import build_controller
from hinfgen.sim.plant import CasadiPlant, Integrator

#: One horizontal revolute joint (gravity along its axis): at rest nothing but the drive acts on it.
TURNTABLE = """
name: turntable
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - {joint: revolute, alpha: 0.0, a: 0.5, d: 0.0, mass: 2.0, com: [-0.25, 0.0, 0.0],
     inertia: [[0.01, 0, 0], [0, 0.05, 0], [0, 0, 0.05]],
     friction: {viscous: 0.2, coulomb: [1.0, -1.5], static: 2.0, dead_zone: 0.5}}
"""
ROBOT = parse_robot(TURNTABLE, "<turntable>")
DT, SUBSTEPS = 1e-3, 4


def run(friction, torque: float, samples: int = 300, qd0: float = 0.0):
    """Position and velocity after ``samples`` samples with the constant drive torque ``torque``."""
    integ = Integrator(CasadiPlant(ROBOT), friction, DT, SUBSTEPS)
    q, qd = np.zeros(1), np.array([qd0])
    drive = np.full((SUBSTEPS, 1), torque)
    for _ in range(samples):
        q, qd = integ.advance(q, qd, drive)
    return float(q[0]), float(qd[0])


@pytest.mark.parametrize("stribeck", [None, 0.01])
def test_stuck_below_the_static_torque_breaks_away_above(stribeck):
    friction = fr.from_robot(ROBOT)
    if stribeck is not None:
        friction = fr.Friction(friction.coulomb, friction.static, friction.viscous,
                               coulomb_negative=friction.coulomb_negative, stribeck_velocity=[stribeck])
    for torque in (1.99, -1.99, 1.2, -1.6):  # above the Coulomb level, below Fs = 2 N m: held
        assert run(friction, torque) == (0.0, 0.0)
    for torque in (2.05, -2.05):  # above Fs: it breaks away in the direction of the torque
        q, qd = run(friction, torque)
        assert np.sign(q) == np.sign(qd) == np.sign(torque) and abs(q) > 1e-4


def test_asymmetric_coulomb_and_stribeck_levels():
    friction = fr.from_robot(ROBOT)
    np.testing.assert_array_equal(friction.kinetic(np.array([1.0]), np.array([0.3])), [-1.0])
    np.testing.assert_array_equal(friction.kinetic(np.array([-1.0]), np.array([-0.3])), [1.5])
    np.testing.assert_array_equal(friction.kinetic(np.array([0.0]), np.array([0.0])), [0.0])
    stribeck = fr.Friction([1.0], [2.0], [0.0], coulomb_negative=[1.5], stribeck_velocity=[0.01])
    # at rest the kinetic level is Fs (continuous at break-away), one vs later Fc + (Fs - Fc)/e
    np.testing.assert_allclose(stribeck.kinetic(np.array([1.0]), np.array([0.0])), [-2.0], rtol=1e-15)
    np.testing.assert_allclose(stribeck.kinetic(np.array([-1.0]), np.array([-0.01])), [1.5 + 0.5 / np.e], rtol=1e-15)
    # sliding forwards at constant torque 1.2 N m settles where 1.2 = Tc+ + Fv qd (qd = 1 rad/s)
    _, qd = run(fr.Friction([1.0], [2.0], [0.2], coulomb_negative=[1.5]), 1.2, samples=4000, qd0=0.99)
    assert qd == pytest.approx(1.0, rel=1e-3)


def test_dead_zone_passes_nothing_below_its_width():
    friction = fr.from_robot(ROBOT)
    commands = np.array([0.0, 0.2, -0.49, 0.5, -0.5])
    assert np.all(friction.actuator(commands) == 0.0)
    np.testing.assert_allclose(friction.actuator(np.array([0.8, -3.0])), [0.3, -2.5], rtol=0, atol=1e-15)
    # without any friction the joint does not move for a command inside the dead zone ...
    frictionless = fr.Friction([0.0], [0.0], [0.0], dead_zone=[0.5])
    assert run(frictionless, float(frictionless.actuator(np.array([0.45]))[0])) == (0.0, 0.0)
    # ... and the break-away command is the dead zone plus the static friction (2.5 N m)
    assert run(friction, float(friction.actuator(np.array([2.49]))[0])) == (0.0, 0.0)
    assert run(friction, float(friction.actuator(np.array([2.6]))[0]))[0] > 1e-4


def test_from_robot_and_presets():
    rm10 = load_robot("rm10")
    f = fr.friction_model(rm10, "robot")
    limits = rm10.torque_limits
    np.testing.assert_allclose(f.dead_zone, 0.01 * limits, rtol=1e-15)
    np.testing.assert_allclose(f.coulomb, 0.01 * limits, rtol=1e-15)
    np.testing.assert_allclose(f.coulomb_negative, 0.0125 * limits, rtol=1e-15)
    np.testing.assert_allclose(f.static, 0.015 * limits, rtol=1e-15)
    assert "robot file of rm10" in f.describe() and "dead zone" in f.describe()
    puma = fr.friction_model(load_robot("puma560"), "robot")
    np.testing.assert_allclose(puma.viscous[0], 1.48e-3 * 62.6111**2, rtol=1e-5)  # Corke: B G^2
    np.testing.assert_allclose(puma.static, np.maximum(puma.coulomb, puma.coulomb_negative))  # no Fs: Karnopp at Tc
    half = fr.friction_model(rm10, "robot", scale=0.5)
    np.testing.assert_allclose(half.static, 0.5 * f.static)
    with pytest.raises(HinfgenError, match="gives no friction"):
        fr.friction_model(load_robot("planar2"), "robot")
    with pytest.raises(HinfgenError, match="none, viscous, coulomb, robot"):
        fr.friction_model(rm10, "sticky")


# =========================================================================== feed-forward compensation

VISCOUS_TURNTABLE = TURNTABLE.replace(
    "friction: {viscous: 0.2, coulomb: [1.0, -1.5], static: 2.0, dead_zone: 0.5}", "friction: {viscous: 0.8}")


def steady_error(fraction: float, velocity: float = 0.5, duration: float = 8.0) -> float:
    """Tracking error at the end of a constant-velocity reference q_r = v t: generated H∞ PD controller
    (no integral action, so a constant d_τ leaves a constant error), viscous plant friction."""
    from hinfgen.design.pd import pd_design
    from hinfgen.design.compensation import FrictionCompensation

    robot = parse_robot(VISCOUS_TURNTABLE, "<turntable>")
    compensation = FrictionCompensation.from_robot(robot, fraction) if fraction else None
    controller, _ = build_controller(robot, pd_design(1, 0.5, 1.0, 0.4), DT, compensation=compensation)
    integ = Integrator(CasadiPlant(robot), fr.from_robot(robot), DT, SUBSTEPS)
    q, qd = np.zeros(1), np.array([velocity])
    for k in range(int(round(duration / DT))):
        t = k * DT
        _, tau = controller.step(q, qd, np.array([velocity * t]), np.array([velocity]), np.zeros(1))
        q, qd = integ.advance(q, qd, np.tile(tau, (SUBSTEPS, 1)))
    return float(q[0] - velocity * duration)


def test_viscous_compensation_removes_the_viscous_share_of_the_steady_error():
    """The plant's viscous torque B v is a constant d_τ on q_r = v t; the feed-forward F B q̇_r takes F of it out,
    so the steady error scales by exactly 1 - F."""
    uncompensated = steady_error(0.0)
    assert uncompensated < -1e-3  # the friction drags the joint behind the reference
    assert steady_error(0.8) / uncompensated == pytest.approx(0.2, rel=1e-3)
    assert abs(steady_error(1.0)) < 1e-6 * abs(uncompensated)
