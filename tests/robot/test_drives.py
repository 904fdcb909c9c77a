"""Drive armature on M's diagonal in every path: symbolic (CasADi, SymPy), the NumPy reference and
the generated C, at random states (1e-12 relative), and its place in the sample-time limit."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hinfgen.design import sampling
from hinfgen.design.closed_form import particular_design
from hinfgen.dynamics import reference
from hinfgen.check import stepref
from hinfgen.dynamics.symbolic import derive
from hinfgen.robot.robotfile import load_robot, parse_robot
from hinfgen.sim.loop import build_controller

RTOL = 1e-12

#: A revolute-prismatic-revolute arm with a drive armature on every joint (kg m^2 / kg).
ARM = """
name: driven_arm
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - {joint: revolute, alpha: 1.5707963267948966, a: 0.1, d: 0.3, mass: 4.0, com: [0.0, -0.1, 0.0],
     inertia: [[0.05, 0, 0], [0, 0.04, 0], [0, 0, 0.05]], armature: 0.9}
  - {joint: prismatic, alpha: 0.0, a: 0.2, d: 0.2, theta: 0.3, mass: 2.0, com: [-0.1, 0.0, -0.3],
     inertia: [[0.02, 0, 0], [0, 0.02, 0], [0, 0, 0.01]], armature: 3.5}
  - {joint: revolute, alpha: 0.0, a: 0.3, d: 0.0, mass: 1.0, com: [-0.15, 0.0, 0.0],
     inertia: [[0.001, 0, 0], [0, 0.008, 0], [0, 0, 0.008]],
     drive: {gear_ratio: 100.0, rotor_inertia: 2.0e-5}}
"""


def relative(got, want) -> float:
    return float(np.max(np.abs(np.asarray(got) - want))) / max(1.0, float(np.max(np.abs(want))))


def without_armature(robot):
    return dataclasses.replace(robot, joints=tuple(dataclasses.replace(j, armature=0.0) for j in robot.joints))


@pytest.fixture(scope="module")
def arm():
    return parse_robot(ARM, "<driven_arm>")


def states(n: int, count: int = 5, seed: int = 7):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-1.5, 1.5, n), rng.normal(size=n)) for _ in range(count)]


def test_armature_is_on_the_diagonal_of_the_reference(arm):
    assert arm.armatures == (0.9, 3.5, 0.2)  # the third: rotor_inertia 2e-5 * G^2 = 100^2
    bare = without_armature(arm)
    for q, qd in states(arm.ndof):
        np.testing.assert_allclose(reference.mass_matrix(arm, q) - reference.mass_matrix(bare, q),
                                   np.diag(arm.armatures), rtol=0, atol=1e-15)
        # the RNEA (a separate algorithm) carries it too; C, G unchanged (the armature is constant)
        qdd = np.array([0.3, -1.1, 2.0])
        np.testing.assert_allclose(reference.rnea(arm, q, qd, qdd) - reference.rnea(bare, q, qd, qdd),
                                   np.array(arm.armatures) * qdd, rtol=0, atol=1e-13)
        np.testing.assert_allclose(reference.coriolis_matrix(arm, q, qd), reference.coriolis_matrix(bare, q, qd),
                                   rtol=0, atol=1e-15)


@pytest.mark.parametrize("backend", ["casadi", "sympy"])
def test_symbolic_equals_reference_with_armature(arm, backend):
    dyn = derive(arm, backend)
    for q, qd in states(arm.ndof):
        got = dyn.evaluate(q, qd)
        assert relative(got["M"], reference.mass_matrix(arm, q)) < RTOL
        assert relative(got["C"], reference.coriolis_matrix(arm, q, qd)) < RTOL
        assert relative(got["G"], reference.gravity(arm, q)) < RTOL


@pytest.mark.parametrize("name", ["arm", "puma560"])
def test_generated_c_equals_reference_with_armature(arm, name):
    """<p>_mass_matrix and the law (lawgraph's Newton–Euler on the base parameters) carry the armature."""
    robot = arm if name == "arm" else load_robot("puma560")
    assert min(robot.armatures) > 0
    design = particular_design(robot.ndof, 0.5, 1.0, 3.0, 0.4)
    controller, _ = build_controller(robot, design, 1e-3)
    rng = np.random.default_rng(11)
    n = robot.ndof
    for q, qd in states(n):
        qr, qdr, qddr, ei = (rng.normal(size=n) for _ in range(4))
        mass = controller.mass_matrix(q)
        assert relative(mass, reference.mass_matrix(robot, q)) < RTOL
        tau = controller.control_law(q, qd, qr, qdr, qddr, ei)
        want = stepref.reference_law(robot, design, q, qd, qr, qdr, qddr, ei)
        assert relative(tau, want) < RTOL


def test_diagonal_reduction_keeps_the_armature(arm):
    diagonal = arm.with_reduction("diagonal")
    q = states(arm.ndof)[0][0]
    np.testing.assert_allclose(np.diag(reference.mass_matrix(diagonal, q)), np.diag(reference.mass_matrix(arm, q)),
                               rtol=0, atol=0)
    design = particular_design(arm.ndof, 0.5, 1.0, 3.0, 0.4)
    controller, _ = build_controller(diagonal, design, 1e-3)
    assert relative(controller.mass_matrix(q), reference.mass_matrix(diagonal, q)) < RTOL


def test_puma_sample_time_limit_with_and_without_armature():
    """Notes §6: 2 / (r / lambda_min(M) + a). The armature lifts the PUMA's lambda_min(M) from 4e-5
    kg m^2, so the Table 2 design's limit goes from 12 us to 49 ms: it runs at 1 ms."""
    puma = load_robot("puma560")
    design = particular_design(6, 0.5, 1.0, 3.0, 0.4)
    with_drives = sampling.dt_limit(puma, design)
    bare = sampling.dt_limit(without_armature(puma), design)
    assert 1.2e-5 < bare < 1.3e-5
    assert 0.045 < with_drives < 0.055


def test_cli_model_prints_drives_and_friction(capsys):
    from hinfgen.commands.cli import main

    assert main(["model", "puma560"]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.split()[:1] == ["1"])
    # joint 1: |G| = 62.61, Jm = 2e-4, armature Jm G^2 = 0.784, viscous B G^2 = 5.802, Coulomb Tc |G|
    assert row.split() == ["1", "62.61", "0.0002", "0.784", "5.802", "24.73", "/", "-27.24", "-", "-", "0"]
    assert "the armature is on the diagonal of M" in out
