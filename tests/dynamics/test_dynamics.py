"""Symbolic dynamics (CasADi and SymPy back ends) against the independent NumPy reference."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings

from hinfgen.dynamics import reference
from hinfgen.dynamics.symbolic import derive
from hinfgen.robot.robotfile import load_robot
from support.robot_strategies import robots

QUANTITIES = ("M", "G", "Mdot", "N", "C", "V")


def reference_values(robot, q, qd) -> dict[str, np.ndarray]:
    return {
        "M": reference.mass_matrix(robot, q),
        "G": reference.gravity(robot, q),
        "Mdot": reference.mass_matrix_derivative(robot, q, qd),
        "N": reference.n_matrix(robot, q, qd),
        "C": reference.coriolis_matrix(robot, q, qd),
        "V": reference.coriolis_vector(robot, q, qd),
    }


def assert_matches_reference(dyn, q, qd, rtol=1e-10):
    got = dyn.evaluate(q, qd)
    want = reference_values(dyn.robot, q, qd)
    for name in QUANTITIES:
        scale = max(1.0, float(np.max(np.abs(want[name]))))
        err = float(np.max(np.abs(got[name] - want[name]))) / scale
        assert err < rtol, f"{dyn.robot.name} {dyn.backend} {name}: relative error {err:.3e}"


@pytest.mark.parametrize("name", ["planar2", "puma560", "rm10", "rm10_diagonal"])
def test_casadi_builtins_match_reference(name):
    robot = load_robot(name)
    dyn = derive(robot, "casadi")
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, qd = rng.uniform(-np.pi, np.pi, robot.ndof), rng.uniform(-2, 2, robot.ndof)
        assert_matches_reference(dyn, q, qd)


@settings(max_examples=25, deadline=None)
@given(robots(min_dof=1, max_dof=7))
def test_casadi_random_robots_match_reference(robot):
    dyn = derive(robot, "casadi")
    rng = np.random.default_rng(robot.ndof)
    q, qd = rng.uniform(-2, 2, robot.ndof), rng.uniform(-2, 2, robot.ndof)
    assert_matches_reference(dyn, q, qd)


@settings(max_examples=4, deadline=None)
@given(robots(min_dof=1, max_dof=2))
def test_sympy_agrees_with_casadi_and_reference(robot):
    sym, cas = derive(robot, "sympy"), derive(robot, "casadi")
    q, qd = np.linspace(-1, 1, robot.ndof), np.linspace(0.5, -0.7, robot.ndof)
    a, b = sym.evaluate(q, qd), cas.evaluate(q, qd)
    for name in QUANTITIES:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-12, err_msg=name)
    assert_matches_reference(sym, q, qd)


@pytest.mark.slow
def test_sympy_four_dof_puma_arm_agrees_with_casadi():
    """The PUMA 560's first four joints (SymPy on all six takes ~100 s: see make bench)."""
    puma = load_robot("puma560")
    robot = dataclasses.replace(puma, joints=puma.joints[:4], tool=np.eye(4))
    sym, cas = derive(robot, "sympy"), derive(robot, "casadi")
    q, qd = np.linspace(-1, 1, 4), np.linspace(0.5, -0.7, 4)
    a, b = sym.evaluate(q, qd), cas.evaluate(q, qd)
    for name in QUANTITIES:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-12, err_msg=name)
    assert_matches_reference(cas, q, qd)


@pytest.mark.parametrize("name", ["planar2", "puma560", "rm10"])
def test_structural_properties(name):
    """M SPD, N skew, Mdot - 2C skew, C qd = V, and Mdot = dM/dt along a path (eq. 9)."""
    dyn = derive(load_robot(name), "casadi")
    rng = np.random.default_rng(7)
    n = dyn.robot.ndof
    q0, qd = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    v = dyn.evaluate(q0, qd)
    assert np.allclose(v["M"], v["M"].T, atol=0) and np.linalg.eigvalsh(v["M"]).min() > 0
    assert np.abs(v["N"] + v["N"].T).max() < 1e-12
    skew = v["Mdot"] - 2 * v["C"]
    assert np.abs(skew + skew.T).max() < 1e-12
    assert np.allclose(v["C"] @ qd, v["V"], atol=1e-12)
    h = 1e-6
    fd = (dyn.evaluate(q0 + h * qd, qd)["M"] - dyn.evaluate(q0 - h * qd, qd)["M"]) / (2 * h)
    assert np.abs(fd - v["Mdot"]).max() < 1e-6 * max(1.0, np.abs(v["Mdot"]).max())


def test_planar2_textbook_closed_form():
    """The 2-link arm of docs/theory.md §5, by hand: m = (2, 1), l = (0.5, 0.4), lc = l/2, I = m l^2/12."""
    dyn = derive(load_robot("planar2"), "casadi")
    m1, m2, l1, l2, g = 2.0, 1.0, 0.5, 0.4, 9.81
    lc1, lc2, i1, i2 = l1 / 2, l2 / 2, m1 * l1 ** 2 / 12, m2 * l2 ** 2 / 12
    q, qd = np.array([0.3, -0.8]), np.array([1.1, -0.4])
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m11 = i1 + i2 + m1 * lc1 ** 2 + m2 * (l1 ** 2 + lc2 ** 2 + 2 * l1 * lc2 * c2)
    m12 = i2 + m2 * (lc2 ** 2 + l1 * lc2 * c2)
    h = -m2 * l1 * lc2 * s2
    want_m = np.array([[m11, m12], [m12, i2 + m2 * lc2 ** 2]])
    want_c = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    want_g = np.array([(m1 * lc1 + m2 * l1) * g * np.cos(q[0]) + m2 * lc2 * g * np.cos(q[0] + q[1]),
                       m2 * lc2 * g * np.cos(q[0] + q[1])])
    v = dyn.evaluate(q, qd)
    np.testing.assert_allclose(v["M"], want_m, rtol=1e-13)
    np.testing.assert_allclose(v["C"], want_c, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(v["G"], want_g, rtol=1e-13)


def test_diagonal_reduction_keeps_only_diagonals():
    full, diag = derive(load_robot("rm10"), "casadi"), derive(load_robot("rm10_diagonal"), "casadi")
    q, qd = np.linspace(-0.5, 0.7, 6), np.linspace(1, -1, 6)
    a, b = full.evaluate(q, qd), diag.evaluate(q, qd)
    np.testing.assert_allclose(b["M"], np.diag(np.diag(a["M"])), rtol=1e-14)
    np.testing.assert_allclose(b["C"], np.diag(np.diag(a["C"])), rtol=1e-12, atol=1e-14)
    assert np.abs(a["M"] - np.diag(np.diag(a["M"]))).max() > 0.1  # the reduction really drops terms
    np.testing.assert_allclose(b["G"], a["G"], rtol=1e-14)
