"""The failure criterion of a closed-loop run (``sim/verdict.py``) on planted trajectories, and real diverging loops."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hinfgen.codegen.render import SIL_SATURATION_FRACTION
from hinfgen.robot.model import Limits
from hinfgen.robot.robotfile import load_robot
from hinfgen.sim import verdict
from hinfgen.sim.loop import make_design, run_law
from hinfgen.sim.metrics import law_metrics
from hinfgen.sim.scenario import Scenario
from hinfgen.sim.verdict import judge

PLANAR = load_robot("planar2")  # limits: position [-3.14, 3.14] rad, velocity 6 rad/s, torque 60 / 30 N m


def calm(samples: int = 101):
    """A run that passes: small error, slow, no saturation."""
    t = np.linspace(0.0, 1.0, samples)
    qr = np.column_stack([0.5 * t, -0.2 * t])
    q = qr + 1e-4
    qd = np.column_stack([0.5 + 0 * t, -0.2 + 0 * t])
    return t, q, qd, qr, np.zeros((samples, 2), dtype=bool)


def test_a_calm_run_passes():
    v = judge(*calm(), PLANAR)
    assert not v.failed and v.failure is None and v.diverged_at is None and v.saturated_fraction == 0.0
    assert v.to_dict() == {"failed": False, "diverged_at": None, "saturated_fraction": 0.0, "failure": None}


def test_growing_error_is_divergence_at_half_the_range():
    t, q, qd, qr, sat = calm()
    bound = 0.5 * 6.28  # half of joint 2's range, below pi
    q[:, 1] = qr[:, 1] + np.exp(9 * t) * 1e-3  # |e2| crosses the bound at t = ln(3140)/9 = 0.894 s
    v = judge(t, q, qd, qr, sat, PLANAR)
    f = v.failure
    assert f.reason == "tracking error" and f.joint == 2 and f.joint_name == PLANAR.joints[1].name
    first = t[np.argmax(np.abs(q[:, 1] - qr[:, 1]) > bound)]
    assert v.diverged_at == f.time == pytest.approx(first) and 0.88 < first < 0.91
    assert f.bound == pytest.approx(bound) and f.value > bound and "joint 2" in f.message


def test_velocity_beyond_twice_its_limit():
    t, q, qd, qr, sat = calm()
    qd[60:, 0] = 12.5  # joint 1's limit is 6 rad/s
    v = judge(t, q, qd, qr, sat, PLANAR)
    assert v.failure.reason == "velocity" and v.failure.joint == 1 and v.diverged_at == pytest.approx(t[60])
    qd[60:, 0] = 11.9  # below 2 x 6: passes
    assert not judge(t, q, qd, qr, sat, PLANAR).failed


def test_leaving_the_range_fails_without_diverging():
    t, q, qd, qr, sat = calm()
    qr[:, 0] = q[:, 0] = np.linspace(3.0, 3.3, len(t))  # tracked perfectly, out of [-3.14, 3.14] + 1 %
    v = judge(t, q, qd, qr, sat, PLANAR)
    f = v.failure
    assert f.reason == "position range" and f.joint == 1 and v.diverged_at is None
    assert f.value > 3.14 + 0.01 * 6.28 and f.bound == 3.14 and "[-3.14, 3.14]" in f.message


def test_non_finite_state_and_a_stopped_loop():
    t, q, qd, qr, sat = calm()
    qd[40, 1] = math.nan
    q[70, 0] = math.inf
    v = judge(t, q, qd, qr, sat, PLANAR)
    assert v.failure.reason == "non-finite" and v.failure.joint == 2 and v.diverged_at == pytest.approx(t[40])
    t, q, qd, qr, sat = calm()
    v = judge(t, q, qd, qr, sat, PLANAR, stopped_at=1.01)
    assert v.failure.reason == "non-finite" and v.diverged_at == 1.01


def test_saturated_most_of_the_run():
    t, q, qd, qr, sat = calm()
    sat[:52, 1] = True  # 52 of 101 samples
    sat[:20, 0] = True
    v = judge(t, q, qd, qr, sat, PLANAR)
    assert v.failure.reason == "saturated" and v.failure.joint == 2 and v.diverged_at is None
    assert v.failure.value == pytest.approx(52 / 101) and v.saturated_fraction == pytest.approx(52 / 101)
    sat[50:52, 1] = False  # 50 of 101: not most
    assert not judge(t, q, qd, qr, sat, PLANAR).failed


def test_bounds_without_limits_and_for_prismatic_joints():
    free = dataclasses.replace(PLANAR, joints=tuple(dataclasses.replace(j, limits=Limits()) for j in PLANAR.joints))
    b = verdict.Bounds.of(free)
    assert b.error == (math.pi,) * 2 and b.velocity == (100.0,) * 2 and b.q_min == (-math.inf,) * 2
    slide = dataclasses.replace(PLANAR.joints[1], kind="prismatic", limits=Limits(position=(0.0, 4.0), velocity=0.5))
    b = verdict.Bounds.of(dataclasses.replace(PLANAR, joints=(PLANAR.joints[0], slide)))
    assert b.error[1] == 1.0 and b.velocity[1] == 1.0 and b.units[1] == "m"
    assert b.q_min[1] == pytest.approx(-0.04) and b.q_max[1] == pytest.approx(4.04)


def test_the_sil_uses_the_same_saturation_rule():
    assert SIL_SATURATION_FRACTION == verdict.SATURATION_FRACTION


def test_a_loop_sampled_far_above_its_limit_diverges_and_says_so():
    """planar2 without torque limits, Table 2: the ZOH limit is 5.5 ms; at 12 ms the loop diverges."""
    free = dataclasses.replace(PLANAR, joints=tuple(dataclasses.replace(j, limits=dataclasses.replace(
        j.limits, torque=None)) for j in PLANAR.joints))
    run = run_law(free, make_design("pid", 2), Scenario(duration=2.0, transition=1.0, dt=0.012))
    m = law_metrics(run)
    assert run.failed and m["failure"]["reason"] in ("tracking error", "velocity", "non-finite")
    assert m["diverged_at"] is not None and 0 < m["diverged_at"] < 2.0
    calm_run = run_law(free, make_design("pid", 2), Scenario(duration=2.0, transition=1.0, dt=0.002))
    assert not calm_run.failed and law_metrics(calm_run)["diverged_at"] is None


@pytest.mark.slow
def test_the_ur10_with_table2_at_1ms_fails_in_simulate_and_in_the_sil(tmp_path):
    """The figures of the README: the UR10 of example-robot-data, Table 2 at 1 ms (its ZOH limit is 0.16 ms)."""
    import subprocess

    from hinfgen.codegen import render as codegen
    from hinfgen.codegen.spec import ControllerSpec
    from hinfgen.design.closed_form import particular_design
    from support.ident_robots import third_party

    ur10 = third_party("ur_description/urdf/ur10_robot.urdf", "base_link", "tool0")
    table2 = particular_design(6, 0.5, 1.0, 3.0, 0.4)
    run = run_law(ur10, table2, Scenario(duration=0.05))
    f = run.verdict.failure
    assert (f.reason, f.joint, f.joint_name) == ("velocity", 6, "wrist_3_joint")
    assert f.time == pytest.approx(0.009) and f.value == pytest.approx(56.8, rel=0.01) and f.bound == 6.4
    out = codegen.write(codegen.render(ControllerSpec(ur10, table2)), tmp_path / "ur10")
    assert subprocess.run(["make", "-s", "-C", str(out), "ur10_sil"], capture_output=True).returncode == 0
    sil = subprocess.run([str(out / "ur10_sil"), "-n"], capture_output=True, text=True, cwd=out)
    lines = sil.stdout.strip().splitlines()
    assert sil.returncode == 1 and lines[-1] == "SIL ur10: FAIL (stopped: velocity limit, joint 6 (wrist_3_joint))"
    assert any(line.startswith("stopped: velocity limit (joint 6 (wrist_3_joint): |qd| = ")
               and line.endswith("above 3.2 rad/s) at t = 0.004000 s") for line in lines), lines
