"""Feed-forward friction compensation from the reference velocity (hinfgen.design.compensation).

tau_c = F (B qd_r + Tc(sat(qd_r / v_s))) is added to the law by the C (lawgraph's branch-free
graph) and by the reference (NumPy), which must agree; F = 0 or a robot without friction changes
no byte; a bad F or v_s is refused with exit code 2.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hinfgen.codegen import render as codegen
from hinfgen.design.closed_form import particular_design
from hinfgen.design.gains import TABLE2
from hinfgen.check import stepref
from hinfgen.check.verify import verify_controller
from hinfgen.check.binding import load_controller
from hinfgen.commands.cli import main
from hinfgen.design.compensation import DEFAULT_VELOCITY, FrictionCompensation, smooth_sign
from hinfgen.util.errors import HinfgenError
from hinfgen.robot.model import Friction
from hinfgen.robot.robotfile import load_robot
from hinfgen.codegen.spec import ControllerSpec

from support.cbuild import compile_c

FRICTIONS = (Friction(viscous=0.8, coulomb=(1.2, -1.5), static=1.8, stribeck_velocity=0.02),
             Friction(viscous=0.3, coulomb=(0.4, -0.4)))


def planar2_with_friction():
    robot = load_robot("planar2")
    joints = tuple(dataclasses.replace(j, friction=f) for j, f in zip(robot.joints, FRICTIONS))
    return dataclasses.replace(robot, joints=joints)


def design(n):
    return particular_design(n, **TABLE2)


def test_torque_by_hand():
    robot = planar2_with_friction()
    comp = FrictionCompensation.from_robot(robot, 0.8)
    assert comp.velocity == (0.02, DEFAULT_VELOCITY)  # the file's stribeck_velocity, else the default
    # beyond v_s the saturation is exactly ±1: F (B qd_r + Tc+) moving up, F (B qd_r + Tc-) moving down
    np.testing.assert_allclose(comp.torque([0.5, -0.2]), [0.8 * (0.8 * 0.5 + 1.2), 0.8 * (0.3 * -0.2 - 0.4)],
                               rtol=1e-15)
    np.testing.assert_allclose(comp.torque([-0.5, 0.2]), [0.8 * (0.8 * -0.5 - 1.5), 0.8 * (0.3 * 0.2 + 0.4)],
                               rtol=1e-15)
    # inside: the cubic y (3 - y^2)/2 at y = qd_r / v_s, odd, slope 3/2 at rest, 0 at |y| = 1
    np.testing.assert_allclose(comp.torque([0.01, -0.005]),
                               [0.8 * (0.8 * 0.01 + 1.2 * 0.6875), 0.8 * (0.3 * -0.005 - 0.4 * 0.6875)], rtol=1e-14)
    assert comp.torque([0.0, 0.0]).tolist() == [0.0, 0.0]
    x = np.linspace(-2, 2, 401)
    assert np.all(np.diff(smooth_sign(x)) >= 0) and np.array_equal(smooth_sign(-x), -smooth_sign(x))
    assert FrictionCompensation.from_robot(robot, 0.5, velocity=0.1).velocity == (0.02, 0.1)


@pytest.mark.parametrize("fraction", [-0.1, 1.01, float("nan"), float("inf")])
def test_bad_fraction_refused(fraction):
    with pytest.raises(HinfgenError, match="0 <= F <= 1"):
        FrictionCompensation.from_robot(planar2_with_friction(), fraction)


def test_cli_refuses_bad_values_with_exit_2(tmp_path, capsys):
    out = tmp_path / "ctrl"
    assert main(["generate", "planar2", "--out", str(out), "--friction-compensation", "1.5"]) == 2
    assert "0 <= F <= 1" in capsys.readouterr().err and not out.exists()
    assert main(["generate", "planar2", "--out", str(out), "--friction-compensation", "0.5",
                 "--friction-velocity", "0"]) == 2
    assert "positive velocity" in capsys.readouterr().err and not out.exists()
    assert main(["generate", "planar2", "--out", str(out), "--friction-compensation", "0.5"]) == 0
    assert "adds nothing" in capsys.readouterr().err  # the built-in planar2 has no friction


def test_zero_fraction_changes_no_byte(tmp_path):
    assert main(["generate", "planar2", "--out", str(tmp_path / "a")]) == 0
    assert main(["generate", "planar2", "--out", str(tmp_path / "b"), "--friction-compensation", "0"]) == 0
    for path in sorted((tmp_path / "a").iterdir()):
        assert path.read_bytes() == (tmp_path / "b" / path.name).read_bytes(), path.name
    robot = planar2_with_friction()
    assert FrictionCompensation.from_robot(robot, 0.0) is None
    assert FrictionCompensation.from_robot(load_robot("planar2"), 1.0) is None  # nothing to compensate
    plain = codegen.render(ControllerSpec(robot, design(2))).files
    comp = FrictionCompensation.from_robot(robot, 0.8)
    with_comp = codegen.render(ControllerSpec(robot, design(2), friction_compensation=comp)).files
    assert plain.keys() == with_comp.keys()
    differ = {name for name in plain if plain[name] != with_comp[name]}
    assert {"planar2_hinf.c", "planar2_hinf.h"} <= differ
    assert "fabs" not in plain["planar2_hinf.c"].split("void planar2_control_law")[1].split("void ")[0].lower()
    assert "Friction compensation" in with_comp["planar2_hinf.h"]
    assert "Friction compensation" not in plain["planar2_hinf.h"]


def test_c_equals_reference_with_compensation(tmp_path):
    """The generated law and step with F = 0.8 against the reference with the same compensation;
    the law differs from the uncompensated one by exactly tau_c."""
    robot = planar2_with_friction()
    comp = FrictionCompensation.from_robot(robot, 0.8)
    report = verify_controller(robot, design(2), states=200, steps=300, out=tmp_path, compensation=comp)
    assert report.passed, report.table()
    ctrl = load_controller(tmp_path / "planar2_double")
    rng = np.random.default_rng(3)
    for qdr in ([0.5, -0.2], [0.013, -0.004], [0.0, 0.0], [-3.0, 1e-6]):
        q, qd, qr, qddr, ei = (rng.normal(size=2) for _ in range(5))
        qdr = np.array(qdr)
        got = ctrl.control_law(q, qd, qr, qdr, qddr, ei)
        plain = stepref.reference_law(robot, design(2), q, qd, qr, qdr, qddr, ei)
        np.testing.assert_allclose(got - plain, comp.torque(qdr), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("compiler,std,precision", [("gcc", "c89", "float"), ("clang", "c99", "double"),
                                                    ("gcc", "c99", "double"), ("clang", "c89", "float")])
def test_compensated_c_is_strict_clean(tmp_path, compiler, std, precision):
    robot = planar2_with_friction()
    spec = ControllerSpec(robot, design(2), precision=precision,
                          friction_compensation=FrictionCompensation.from_robot(robot, 0.8))
    directory = codegen.write(codegen.render(spec), tmp_path / "ctrl")
    assert "PLANAR2_FABS(" in (directory / "planar2_hinf.c").read_text().split("void planar2_control_law")[1]
    compile_c(directory, compiler, std, "-O2", precision, tmp_path)


ONE_LINK = """\
name: one_link
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - {joint: revolute, alpha: 0.0, a: 0.3, d: 0.0, mass: 2.0, com: [-0.15, 0, 0],
     inertia: [[0.001, 0, 0], [0, 0.015, 0], [0, 0, 0.015]], limits: {torque: 100.0}}
"""


@pytest.mark.parametrize("fraction", [0.0, 0.5, 1.0])
def test_compensation_removes_its_share_of_the_steady_integral(tmp_path, fraction):
    """Physics: a joint with viscous B and Coulomb Tc+ moving at a constant reference speed w > v_s
    (gravity along the axis, so G = 0 and C = 0): M sdot + r s = d_tau with d_tau = -(1 - F)(B w + Tc+)
    at steady state, so e -> 0 and the integral settles at ei = d_tau / (r b) (docs/theory.md §4), the friction
    share not compensated. The generated step against an exact plant M qdd = tau - B qd - Tc+."""
    from hinfgen.robot.robotfile import parse_robot

    friction = Friction(viscous=0.6, coulomb=(0.9, -0.9))
    plain = parse_robot(ONE_LINK, "one_link.yaml")
    robot = dataclasses.replace(plain, joints=(dataclasses.replace(plain.joints[0], friction=friction),))
    d = design(1)
    comp = FrictionCompensation.from_robot(robot, fraction) if fraction else None
    spec = ControllerSpec(robot, d, dt=1e-3, friction_compensation=comp)
    ctrl = load_controller(codegen.write(codegen.render(spec), tmp_path / "one_link"))
    inertia = float(ctrl.mass_matrix(np.zeros(1))[0, 0])
    w, dt, steps = 0.5, 1e-3, 8000
    q, qd = np.zeros(1), np.array([w])
    for k in range(steps):
        t = k * dt
        code, tau = ctrl.step(q, qd, np.array([w * t]), np.array([w]), np.zeros(1))
        assert code == 0
        # exact solution of M qdd = tau - B qd - Tc+ (qd > 0) over one hold interval
        decay = np.exp(-friction.viscous * dt / inertia)
        drift = (tau - friction.coulomb[0]) / friction.viscous
        q = q + drift * dt + (qd - drift) * inertia / friction.viscous * (1 - decay)
        qd = drift + (qd - drift) * decay
        assert qd[0] > 0
    d_tau = -(1 - fraction) * (friction.viscous * w + friction.coulomb[0])
    assert abs(q[0] - w * steps * dt) < 1e-6
    np.testing.assert_allclose(ctrl.ei, d_tau / (d.r * d.b), rtol=1e-3, atol=1e-9)
