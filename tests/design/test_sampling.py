"""The sampled-data check (``design.sampling``): its numbers, its worst case, and closed-loop simulation at dt."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hinfgen.design import sampling
from hinfgen.design.synthesis import design_of_weights
from hinfgen.design.weights import ParticularWeights, table2
from hinfgen.robot.robotfile import load_robot
from hinfgen.sim.loop import run_law
from support.small_motion import small_motion, start_and_goal, without_torque_limits
from support.urdf_data import UR5, robot_data


def table2_design(robot):
    return design_of_weights(robot.ndof, table2())


def test_round_down_is_exact_decimal():
    assert sampling.round_down(0.0018899999) == 0.00188
    assert sampling.round_down(0.00189) == 0.00189  # the float nearest 0.00189 is below it, but its decimal is 0.00189
    assert sampling.round_down(12345.678, 2) == 12000.0
    assert sampling.round_down(0.0) == 0.0


def test_rm10_table2_limit_and_determinism():
    """The RM-10's Table 2 design: 1.88 ms (at rest the scalar bound gives 1.89 ms); the same bytes twice."""
    robot = load_robot("rm10")
    first = sampling.check(robot, table2_design(robot), 1e-3)
    second = sampling.check(robot, table2_design(robot), 1e-3)
    assert first == second
    assert first.dt_limit == pytest.approx(1.88e-3, abs=0.011e-3)
    assert first.margin == pytest.approx(first.dt_limit / 1e-3, rel=1e-15)
    assert first.thin and first.stable and first.with_margin


def test_stability_is_the_spectral_radius():
    """Just below the limit every sampled state is stable; at the worst state, just above it is not."""
    robot = load_robot("planar2")
    design = table2_design(robot)
    check = sampling.check(robot, design, 1e-3)
    ws = sampling.Workspace(robot)
    assert ws.stable_at(design, 0.999 * check.dt_limit)
    worst = sampling.FrozenModel(robot).matrices(np.array([check.worst_q]), np.array([check.worst_qd]))
    assert sampling.spectral_radius(design, worst, 1.01 * check.dt_limit)[0] > 1.0


@pytest.mark.parametrize("name", ["planar2", "rm10"])
def test_the_worst_case_holds_on_fresh_states(name):
    """States drawn with another seed do not cross below the reported limit."""
    robot = load_robot(name)
    design = table2_design(robot)
    limit = sampling.check(robot, design, 1e-3).dt_limit
    q, qd = sampling.workspace_states(robot, 256, seed=7)
    assert sampling.critical_dt_at(robot, design, q, qd) >= 0.99 * limit


def test_armature_raises_the_limit():
    """PUMA 560 with its drives' armature 49 ms; without, 12 us (the rotor inertia lifts lambda_min(M))."""
    puma = load_robot("puma560")
    bare = dataclasses.replace(puma, joints=tuple(dataclasses.replace(j, armature=0.0) for j in puma.joints))
    design = table2_design(puma)
    assert sampling.check(puma, design, 1e-3).dt_limit == pytest.approx(0.049, rel=0.03)
    assert sampling.check(bare, design, 1e-3).dt_limit == pytest.approx(1.25e-5, rel=0.05)


def test_skew_part_of_c_keeps_the_passive_loop_stable():
    """At the README's RM-10 state with C_11 < -r, freezing all of C gives an unstable continuous loop;
    the check (skew part of C) still finds the sampled-data limit, near the rest value."""
    robot = load_robot("rm10")
    design = table2_design(robot)
    q, qd = (0, 0.25, -1.25, 0, 0, 0), (0.5, -0.5, -0.5, 0, 0, 0)
    limit = sampling.critical_dt_at(robot, design, q, qd)
    at_rest = sampling.critical_dt_at(robot, design, q, np.zeros(6))
    assert 0.5 * at_rest < limit < 2 * at_rest


def _run(robot, design, dt):
    """A small motion, long enough (200 samples at least) for a slowly growing oscillation to show."""
    plant_robot = without_torque_limits(robot)
    return run_law(plant_robot, design, small_motion(plant_robot, dt, duration=max(0.5, 200 * dt), transition=0.3,
                                                        fraction=0.02))


def _diverges(run) -> bool:
    return run.diverged_at is not None or not np.all(np.isfinite(run.e)) or np.max(np.abs(run.e)) > 1.0


def _robots():
    return [("planar2", load_robot("planar2")), ("rm10", load_robot("rm10")),
            ("ur5", load_robot(robot_data(UR5), base="base_link", tip="tool0"))]


@pytest.mark.slow
@pytest.mark.parametrize("index", range(3), ids=["planar2", "rm10", "ur5"])
def test_check_predicts_the_simulated_loop(index):
    """Where the check says stable with margin (dt = dt_limit / 2) the simulated loop stays bounded; at 1.3 times
    the critical dt of the start posture (which the check calls unstable) it diverges (docs/sampled_data.md:
    the simulated limit is 0.98-1.18 times that prediction)."""
    name, robot = _robots()[index]
    design = table2_design(robot)
    check = sampling.check(robot, design, 1e-3)
    stable = _run(robot, design, check.dt_limit / 2)
    assert not _diverges(stable) and np.max(np.abs(stable.e)) < 0.05, name
    q0, _ = start_and_goal(robot)
    at_start = sampling.critical_dt_at(robot, design, q0, np.zeros(robot.ndof))
    assert at_start >= check.dt_limit
    assert _diverges(_run(robot, design, 1.3 * at_start)), name


@pytest.mark.slow
def test_a_larger_wu_is_stable_where_table2_is_not():
    """UR5 at 1.5 times Table 2's limit: Table 2 diverges, wu = 0.8 (a quarter of r) stays bounded."""
    _, robot = _robots()[2]
    table = table2_design(robot)
    dt = 1.5 * sampling.check(robot, table, 1e-3).dt_limit
    soft = design_of_weights(robot.ndof, ParticularWeights(0.5, 1.0, 3.0, 0.8))
    assert sampling.check(robot, soft, dt).with_margin
    assert _diverges(_run(robot, table, dt))
    assert not _diverges(_run(robot, soft, dt))
