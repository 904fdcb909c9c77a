"""Conditional integration from the true sign of the integral column (docs/theory.md §6).

The step holds a saturated joint's integral when integrating would push its torque further into the
limit. Integrating moves tau_i by g_i DT e_i with g_i = dtau_i/dei_i; in the particular case
g_i = -b (C_ii(q, qd) + r), which is positive once C_ii < -r. The RM-10 reaches that at 20 % of its
velocity limits, where the old rule (the sign of e alone) integrates the wrong way.
"""
from __future__ import annotations

import numpy as np
import pytest

from hinfgen.codegen import render as codegen, lawgraph
from hinfgen.design.closed_form import particular_design
from hinfgen.design.gains import TABLE2
from hinfgen.dynamics import reference
from hinfgen.check import stepref
from hinfgen.check.binding import load_controller
from hinfgen.robot.robotfile import load_robot
from hinfgen.codegen.spec import ControllerSpec

#: RM-10 at rest in joints 4-6, joints 1-3 at 20 % of their velocity limits (2.5 rad/s).
Q = np.array([0.0, 0.25, -1.25, 0.0, 0.0, 0.0])
QD = np.array([0.5, -0.5, -0.5, 0.0, 0.0, 0.0])
DT = 1e-3


@pytest.fixture(scope="module")
def rm10(tmp_path_factory):
    robot = load_robot("rm10")
    design = particular_design(robot.ndof, **TABLE2)
    out = codegen.write(codegen.render(ControllerSpec(robot, design, dt=DT)), tmp_path_factory.mktemp("aw") / "rm10")
    return robot, design, load_controller(out)


def test_integral_gain_is_the_diagonal_of_minus_ki(rm10):
    robot, design, ctrl = rm10
    M, C, _ = stepref.model_terms(robot, Q, QD)
    assert C[0, 0] < -design.r  # -24.1 < -6.25: the case the old rule gets wrong
    expected = -design.b * (np.diag(C) + design.r)  # particular case, docs/theory.md §4
    np.testing.assert_allclose(stepref.integral_gain(design, M, C), expected, rtol=1e-14)
    np.testing.assert_allclose(ctrl.integral_gain(Q, QD), expected, rtol=1e-12)
    assert ctrl.integral_gain(Q, QD)[0] > 0 and np.all(ctrl.integral_gain(Q, 0 * QD) < 0)


def test_saturated_joint_holds_where_the_old_rule_integrates(rm10):
    """Joint 1 clamped high with q > qr: the old rule integrates (e > 0 'lowers tau'); here integrating
    raises tau_1, so the new rule holds. Both the C and the reference; the law shows the push."""
    robot, design, ctrl = rm10
    qr = Q - np.array([0.02, 0, 0, 0, 0, 0])
    qddr = np.array([400.0, 0, 0, 0, 0, 0])
    ei = np.zeros(6)
    law = ctrl.control_law(Q, QD, qr, QD, qddr, ei)
    assert law[0] > robot.torque_limits[0]
    pushed = ctrl.control_law(Q, QD, qr, QD, qddr, ei + DT * (Q - qr))
    assert pushed[0] > law[0]  # integrating would push joint 1 further into its limit
    ctrl.reset()
    code, tau = ctrl.step(Q, QD, qr, QD, qddr)
    assert code == 0 and tau[0] == robot.torque_limits[0] and ctrl.ei[0] == 0.0
    ref = stepref.StepReference(robot, design, DT)
    ref.step(Q, QD, qr, QD, qddr)
    old_held = Q[0] < qr[0]
    assert ref.held[0] and not old_held
    np.testing.assert_array_equal(ctrl.ei, ref.ei)
    # at rest the sign is the textbook one: joint 1 integrates (integrating lowers tau_1)
    ctrl.reset()
    code, tau = ctrl.step(Q, 0 * QD, qr, 0 * QD, qddr)
    assert code == 0 and tau[0] == robot.torque_limits[0] and ctrl.ei[0] == DT * (Q[0] - qr[0])


@pytest.mark.parametrize("reduction", ["full", "diagonal"])
def test_general_ei_blocks_use_the_whole_rows(reduction):
    """Full Kv3 and Ka3 (a general design's A3, or computed torque's KI): the graph's g equals
    -diag(M Ka3 + C Kv3 + Ku3) of the reference at random states."""
    robot = load_robot("rm10").with_reduction(reduction)
    n = robot.ndof
    rng = np.random.default_rng(14)
    ka, kv, ku = (rng.normal(size=(n, 3 * n)) for _ in range(3))
    gain = lawgraph.integral_gain_function(robot, ka, kv, ku)
    for _ in range(3):
        q, qd = rng.uniform(-1.5, 1.5, n), rng.uniform(-2.0, 2.0, n)
        M, C = reference.mass_matrix(robot, q), reference.coriolis_matrix(robot, q, qd)
        want = -np.diag(M @ ka[:, 2 * n:] + C @ kv[:, 2 * n:] + ku[:, 2 * n:])
        np.testing.assert_allclose(np.array(gain(q, qd)).ravel(), want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
