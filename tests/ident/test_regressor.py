"""The regressor (symbolic, CasADi) against an independent numeric one (finite parameter
perturbation of the NumPy reference), and the base parameters both ways (docs/theory.md §8)."""
from __future__ import annotations


import numpy as np
import pytest
from hypothesis import given, settings

from hinfgen.ident import baseparams, regressor
from hinfgen.dynamics import reference
from hinfgen.robot.robotfile import builtin_names, load_robot
from support.ident_robots import generic_robot, named_robot, with_drives
from support.robot_strategies import robots

BUILTINS = [name for name in builtin_names() if name != "rm10_diagonal"]


def numeric_link_columns(robot, q, qd, qdd):
    """tau(phi0 + e_k) - tau(phi0) with the NumPy reference: exact, tau is linear in phi."""
    rigid = regressor.without_drives(robot)
    n = robot.ndof
    phi0 = regressor.standard_parameters(rigid)
    phi0[0:10 * n:10] += 1.0
    start = reference.rnea(regressor.robot_with_parameters(rigid, phi0), q, qd, qdd)
    columns = []
    for k in range(10 * n):
        shifted = phi0.copy()
        shifted[k] += 1.0
        columns.append(reference.rnea(regressor.robot_with_parameters(rigid, shifted), q, qd, qdd) - start)
    return np.array(columns).T


def check_columns(robot, states=3):
    reg = regressor.build_regressor(robot)
    q, qd, qdd = baseparams.random_states(robot, states, seed=7)
    y = reg.evaluate(q, qd, qdd)
    for k in range(states):
        numeric = numeric_link_columns(robot, q[k], qd[k], qdd[k])
        scale = max(1.0, np.abs(numeric).max())
        np.testing.assert_allclose(y[k, :, :10 * robot.ndof], numeric, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("name", BUILTINS + ["ur5", "panda"])
def test_link_columns_equal_the_perturbed_reference(name):
    check_columns(named_robot(name))


@settings(max_examples=15, deadline=None)
@given(robots(1, 4))
def test_link_columns_of_random_robots(robot):
    check_columns(robot, states=2)


def test_whole_torque_with_drives_is_the_reference_plus_friction_and_armature():
    robot = with_drives(load_robot("puma560"))
    reg = regressor.build_regressor(robot)
    q, qd, qdd = baseparams.random_states(robot, 4, seed=3)
    qd[0, 2] = 0.0  # neither Coulomb column at rest
    phi = regressor.standard_parameters(robot)
    rigid = regressor.without_drives(robot)
    for k in range(4):
        f = [(j.friction.coulomb[0] if v > 0 else j.friction.coulomb[1] if v < 0 else 0.0)
             + j.friction.viscous * v + j.armature * a for j, v, a in zip(robot.joints, qd[k], qdd[k])]
        expected = reference.rnea(rigid, q[k], qd[k], qdd[k]) + np.array(f)
        np.testing.assert_allclose(reg.evaluate(q[k], qd[k], qdd[k])[0] @ phi, expected, rtol=1e-12, atol=1e-10)
    round_trip = regressor.standard_parameters(regressor.robot_with_parameters(robot, phi))
    np.testing.assert_allclose(round_trip, phi, rtol=1e-12, atol=1e-14)


# --------------------------------------------------------------------------- base parameters both ways

def both_ways(robot):
    """(numeric rank, regrouped parameters whose columns are not identically zero, row spaces nested)."""
    n = robot.ndof
    reg = regressor.build_regressor(robot)
    w = reg.stacked(*baseparams.random_states(robot, 40 * n, seed=1))[:, :10 * n]
    numeric = baseparams.from_matrix(w, reg.names[:10 * n])
    regroup = baseparams.regrouping_matrix(robot)
    np.testing.assert_allclose(w @ regroup, w, rtol=0, atol=1e-10 * np.abs(w).max())  # the regrouping is exact
    kept = np.flatnonzero(np.abs(regroup).sum(axis=1) > 1e-12)
    columns = np.linalg.norm((w @ regroup)[:, kept], axis=0)
    useful = int(np.sum(columns > 1e-9 * np.linalg.norm(w)))
    tol = 1e-8
    nested = (np.linalg.matrix_rank(np.vstack([regroup, numeric.K]), tol=tol)
              == np.linalg.matrix_rank(regroup, tol=tol))
    return numeric.rank, useful, nested


@pytest.mark.parametrize("name", BUILTINS + ["ur5", "panda"])
def test_base_parameters_both_ways_on_known_robots(name):
    rank, useful, nested = both_ways(named_robot(name))
    assert nested
    assert rank == useful


@pytest.mark.parametrize("kinds", [("revolute",) * 3, ("revolute",) * 6,
                                   ("prismatic", "revolute", "revolute", "revolute", "revolute")])
def test_base_parameters_both_ways_on_generic_random_robots(kinds):
    rank, useful, nested = both_ways(generic_robot(kinds, seed=len(kinds)))
    assert nested and rank == useful


def test_a_prismatic_joint_after_a_revolute_one_leaves_a_dependency_to_the_qr():
    """The general regrouping of inertia.py moves a prismatic link's whole inertia to its parent;
    after a revolute joint one more combination is unidentifiable, which only the QR finds."""
    rank, useful, nested = both_ways(generic_robot(("revolute", "prismatic", "revolute", "revolute"), seed=4))
    assert nested and rank == useful - 1


@settings(max_examples=15, deadline=None)
@given(robots(1, 5))
def test_numeric_base_parameters_are_functions_of_the_regrouped_ones(robot):
    rank, useful, nested = both_ways(robot)
    assert nested and rank <= useful


def test_qr_finds_the_extra_dependencies_of_a_scara():
    """All axes parallel (r, r, p, r along z): the general regrouping leaves two dependencies."""
    n = 4
    scara = generic_robot(("revolute", "revolute", "prismatic", "revolute"), seed=5,
                          alpha=[0.0] * n, a=[0.4, 0.3, 0.0, 0.0], d=[0.3, 0.0, 0.0, 0.1])
    rank, useful, nested = both_ways(scara)
    assert nested
    assert rank == useful - 2


def test_armature_of_the_first_joint_joins_its_link():
    """Drive columns: Ia_1 of planar2 is indistinguishable from Jzz_1 (both turn with joint 1 only)."""
    base = baseparams.numeric(regressor.build_regressor(load_robot("planar2")))
    assert base.rank == 6 + 4 * 2 - 1
    assert "Jzz_1 + 0.25 m_2 + Ia_1" in base.labels()
