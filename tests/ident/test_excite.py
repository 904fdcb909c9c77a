"""The excitation optimiser: its unit-free criterion, its gradient, the ramp-in's limits, and that it
beats random trajectories of the same form and limits."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hinfgen.ident.excite import limits_of, optimise, problem_of, random_excitation
from hinfgen.ident.excitecriterion import condition_numbers
from hinfgen.robot.robotfile import load_robot

KUKA7 = Path(__file__).parents[2] / "bench" / "robots" / "kuka7.yaml"


def quintic_ramp(fourier, start, t):
    """The ramp-in written out again (q_s + s (q - q_s), s = 10 u^3 - 15 u^4 + 6 u^5, u = t / T)."""
    period = fourier.period
    u = np.clip(t / period, 0, 1)[:, None]
    s = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5
    sd = (30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4) / period
    sdd = (60 * u - 180 * u ** 2 + 120 * u ** 3) / period ** 2
    q, qd, qdd = fourier.evaluate(t)
    return start + s * (q - start), s * qd + sd * (q - start), s * qdd + 2 * sd * qd + sdd * (q - start)


def test_the_scaled_condition_number_does_not_depend_on_units():
    w = np.random.default_rng(0).normal(size=(200, 5))
    units = np.array([1.0, 1e3, 1e-3, 7.0, 0.01])
    plain, scaled = condition_numbers(w)
    plain_units, scaled_units = condition_numbers(w * units)
    assert scaled_units == pytest.approx(scaled, rel=1e-12)
    assert plain_units > 100 * plain


def test_the_criterions_gradient_is_its_derivative():
    robot = load_robot("planar2")
    problem = problem_of(robot, limits_of(robot), period=4.0, harmonics=3)
    x = random_excitation(robot, limits_of(robot), 4.0, 3, seed=0, problem=problem)
    coefficients = np.concatenate([x.fourier.q0, x.fourier.a.reshape(-1), x.fourier.b.reshape(-1)])
    value, gradient = problem.criterion(coefficients)
    assert value == pytest.approx(np.log(x.scaled_condition_number), rel=1e-12)
    rng = np.random.default_rng(1)
    for _ in range(3):
        direction = rng.normal(size=coefficients.size)
        h = 1e-6
        numeric = (problem.criterion(coefficients + h * direction)[0]
                   - problem.criterion(coefficients - h * direction)[0]) / (2 * h)
        assert gradient @ direction == pytest.approx(numeric, rel=1e-4, abs=1e-8)


def test_the_ramp_in_from_a_far_posture_keeps_the_limits():
    robot = load_robot("planar2")
    limits = limits_of(robot)
    start = limits.position[:, 0] + 0.05 * (limits.position[:, 1] - limits.position[:, 0])  # near a stop
    result = optimise(robot, limits, period=3.0, harmonics=3, seeds=1, max_iterations=15, start=start)
    t = np.linspace(0, result.fourier.period, 4001)
    q, qd, qdd = quintic_ramp(result.fourier, start, t)
    assert np.all(q >= limits.position[:, 0]) and np.all(q <= limits.position[:, 1])
    assert np.all(np.abs(qd) <= limits.velocity)
    assert np.all(np.abs(qdd) <= limits.acceleration)
    assert min(result.margins["ramp_in_velocity"]) >= 0 and min(result.margins["ramp_in_acceleration"]) >= 0
    # without the ramp-in's constraints its velocity would exceed the limit: the constraint is active
    assert min(np.array(result.margins["ramp_in_velocity"]) / limits.velocity) < 0.2 or \
        min(np.array(result.margins["ramp_in_acceleration"]) / limits.acceleration) < 0.2


@pytest.mark.slow
@pytest.mark.parametrize("spec", ["rm10", str(KUKA7)])
def test_excite_beats_the_best_of_20_random_trajectories_by_1_5(spec):
    robot = load_robot(spec)
    limits = limits_of(robot)
    problem = problem_of(robot, limits, period=10.0, harmonics=4)
    random = [random_excitation(robot, limits, 10.0, 4, seed, problem=problem).scaled_condition_number
              for seed in range(20)]
    result = optimise(robot, limits, period=10.0, harmonics=4, seeds=1, max_iterations=30)
    print(f"{robot.name}: excite scaled cond {result.scaled_condition_number:.4g} (plain "
          f"{result.condition_number:.4g}); 20 random: best {min(random):.4g}, median {np.median(random):.4g}")
    assert result.scaled_condition_number * 1.5 <= min(random)
    assert all(min(v) >= 0 for v in result.margins.values())
