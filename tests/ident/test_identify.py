"""Identification on simulated data from known robots: noise-free, noisy, unexcited."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hinfgen.ident.estimation import physical
from hinfgen.ident.excite import limits_of, optimise
from hinfgen.ident.identify import identify
from hinfgen.ident.measurements import Measurement
from hinfgen.robot.model import Limits
from hinfgen.ident.regressor import robot_with_parameters, standard_parameters
from hinfgen.robot.robotfile import load_robot
from support.ident_data import experiment, plant_torque, random_fourier
from support.ident_robots import generic_robot, named_robot, with_drives

RATE = 200.0


def measurement(robot, fourier, name, noise=0.0, seed=0, periods=2, rate=RATE):
    t, q, qd, qdd, tau = experiment(robot, fourier, rate=rate, periods=periods)
    if noise:
        rng = np.random.default_rng(seed)
        tau = tau + noise * np.sqrt(np.mean(tau ** 2, axis=0)) * rng.normal(size=tau.shape)
        step = 2 * np.pi / (4 * 4096 * 100)  # 4096-line encoder (x4) behind a 100:1 gear
        q = np.round(q / step) * step
    return Measurement(name, "0" * 64, t, q, tau)


def wrong_prior(robot, spread=0.3, seed=11):
    """The nominal model a user starts from: every parameter off by up to +-30 %."""
    phi = standard_parameters(robot)
    return robot_with_parameters(robot, phi * np.random.default_rng(seed).uniform(1 - spread, 1 + spread, phi.size))


def relative(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def run(true, harmonics=3, noise=0.0, fourier=None, rate=RATE, cutoff=10.0):
    fourier = fourier or random_fourier(true, 1, harmonics)
    data = measurement(true, fourier, "fit.csv", noise, seed=1, rate=rate)
    check_fourier = random_fourier(true, 2, harmonics)
    check = measurement(true, check_fourier, "check.csv", noise, seed=2)
    result = identify(wrong_prior(true), [data], cutoff=cutoff, validate=[check])
    return result, check_fourier


def check_noise_free(true, harmonics=3, fourier=None, rate=RATE):
    # noise-free: a high cut-off, so that even the torque's harmonics far above the excitation's
    # (a nonlinear robot's, which the regressor columns carry unfiltered) pass the filter untouched
    result, check_fourier = run(true, harmonics, fourier=fourier, rate=rate, cutoff=40.0)
    theta_true = result.base.K @ standard_parameters(true)
    assert result.least_squares.excited.all()
    assert relative(result.least_squares.theta, theta_true) < 1e-6
    # the consistent robot, through the independent reference, predicts another trajectory
    t, q, qd, qdd, tau = experiment(true, check_fourier, rate=50.0, periods=1)
    assert relative(plant_torque(result.robot, q, qd, qdd), tau) < 1e-6


@pytest.mark.parametrize("name", ["planar2", "rm10", "ur5"])
def test_noise_free_known_robots(name):
    robot = named_robot(name)
    check_noise_free(with_drives(robot))


@pytest.mark.parametrize("kinds", [("revolute", "revolute"), ("revolute", "prismatic", "revolute")])
def test_noise_free_random_robots(kinds):
    check_noise_free(with_drives(generic_robot(kinds, seed=3)))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda", "generic7"])
def test_noise_free_seven_joints_along_an_optimised_excitation(name):
    """A random trajectory leaves a 7-joint arm's regressor ill-conditioned; ``excite``'s is not."""
    robot = generic_robot(("revolute",) * 7, seed=7) if name == "generic7" else named_robot(name)
    robot = dataclasses.replace(robot, joints=tuple(
        dataclasses.replace(j, limits=Limits(position=j.limits.position or (-2.5, 2.5), velocity=j.limits.velocity,
                                             torque=None)) for j in robot.joints))
    optimised = optimise(robot, limits_of(robot, max_velocity=1.5, max_acceleration=3.0), period=4.0, harmonics=4,
                         seeds=1)
    check_noise_free(with_drives(robot), fourier=optimised.fourier, rate=500.0)


def test_noise_on_q_and_tau():
    true = load_robot("rm10")
    result, _ = run(true, noise=0.01)
    validation = result.validations[0]
    assert validation.total_relative < 0.03
    assert validation.total_relative < 3 * validation.total_relative_ls  # consistency costs little
    assert physical(standard_parameters(result.robot), true.ndof)
    ls = result.least_squares
    theta_true = result.base.K @ standard_parameters(true)
    error = np.abs(ls.theta - theta_true)
    print(f"noise: validation {validation.total_relative:.3%}, within 1 sigma {np.mean(error <= ls.std):.0%}, "
          f"within 3 sigma {np.mean(error <= 3 * ls.std):.0%}")
    assert np.mean(error <= 3 * ls.std) >= 0.9  # Gaussian: 99.7 %
    assert np.mean(error <= ls.std) >= 0.5  # Gaussian: 68 %


def test_a_joint_that_does_not_move_is_reported_not_identified():
    true = with_drives(load_robot("planar2"))
    fourier = random_fourier(true, 1)
    still = dataclasses.replace(fourier, a=fourier.a * [[1], [0]], b=fourier.b * [[1], [0]])
    result = identify(true, [measurement(true, still, "still.csv")], cutoff=10.0)
    unexcited = result.unexcited()
    assert unexcited and all(np.isnan(result.least_squares.theta[~result.least_squares.excited]))
    assert any("Fv_2" in label for label in unexcited)
    assert "Fv_2" in [result.base.names[k] for k in result.consistent.from_prior]


def test_a_real_robots_log_jittery_100_hz_measured_velocity_current_noise():
    """As a user brings it: ~100 Hz with 2-16 ms steps, measured q̇, quantised q, noisy torque."""
    true = with_drives(load_robot("rm10"))
    rng = np.random.default_rng(5)
    fourier = random_fourier(true, 1)
    t = np.cumsum(rng.uniform(0.002, 0.016, 1400))
    q, qd, qdd = fourier.evaluate(t)
    tau = plant_torque(true, q, qd, qdd)
    tau_noisy = tau + 0.01 * np.sqrt(np.mean(tau ** 2, axis=0)) * rng.normal(size=tau.shape)
    step = 2 * np.pi / (4 * 4096 * 100)
    data = Measurement("ur_log.csv", "0" * 64, t, np.round(q / step) * step, tau_noisy, qd=qd)
    check = measurement(true, random_fourier(true, 2), "check.csv")
    result = identify(wrong_prior(true), [data], cutoff=5.0, validate=[check])
    assert any("resampled onto a uniform" in note for note in result.notes), result.notes
    validation = result.validations[0]
    assert validation.total_relative < 0.03
    assert result.least_squares.excited.all()


def test_several_experiments_are_stacked():
    true = with_drives(load_robot("planar2"))
    parts = [measurement(true, random_fourier(true, seed, harmonics=2), f"part{seed}.csv") for seed in (1, 4)]
    result = identify(wrong_prior(true), parts, cutoff=40.0)
    single = identify(wrong_prior(true), parts[:1], cutoff=40.0)
    assert result.rows == 2 * single.rows
    assert [f for f, _ in result.data] == ["part1.csv", "part4.csv"]
    theta_true = result.base.K @ standard_parameters(true)
    assert relative(result.least_squares.theta, theta_true) < 1e-6
