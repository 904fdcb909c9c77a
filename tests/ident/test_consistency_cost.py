"""What consistency costs on logs like a real arm's (100 Hz with jitter, current-based torque with
noise and an offset, the drive's velocity, a Stribeck peak at reversals), and parameters no data
can separate (reported, regrouped or kept)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hinfgen.ident.identify import identify
from hinfgen.ident.measurements import Measurement
from hinfgen.robot.robotfile import load_robot
from support.ident_data import experiment, plant_torque, random_fourier
from support.ident_logs import REALISTIC, log
from support.ident_robots import with_drives


@pytest.mark.slow
def test_consistency_costs_at_most_2_percent_once_the_offset_is_modelled():
    true = with_drives(load_robot("rm10"))
    fit, check = (random_fourier(true, seed, harmonics=5, period=10.0, amplitude=0.5) for seed in (1, 2))
    data = [log(true, fit, REALISTIC, "fit.csv", 1, 20.0)]
    other = [log(true, check, REALISTIC, "check.csv", 2, 20.0)]
    plain = identify(true, data, 5.0, other).validations[0]
    offset = identify(true, data, 5.0, other, torque_offset=True)
    v = offset.validations[0]
    print(f"consistent / WLS validation error: without the offset {plain.cost_of_consistency:.4f} "
          f"({100 * plain.total_relative:.3f} % / {100 * plain.total_relative_ls:.3f} %), with it "
          f"{v.cost_of_consistency:.4f} ({100 * v.total_relative:.3f} % / {100 * v.total_relative_ls:.3f} %)")
    assert plain.cost_of_consistency > 1.3  # the offset hides in Tc+- of the unconstrained fit only
    assert v.cost_of_consistency <= 1.02
    assert np.all(v.relative_rms <= 1.1 * v.relative_rms_ls)  # per joint: measured 0.67-1.05
    assert v.total_relative < 0.6 * plain.total_relative  # measured 0.977 % against 1.864 %
    # the offset and the Coulomb pair's asymmetry are one base parameter: said, not hidden
    assert sum("torque offset" in line or "Coulomb" in line for line in offset.inseparable_report()) >= true.ndof


def test_an_inseparable_armature_is_said_and_regrouped_or_kept():
    planar = with_drives(load_robot("planar2"))
    # a compact first link, so that its inertia about the axis can carry the armature physically
    true = dataclasses.replace(planar, joints=(dataclasses.replace(planar.joints[0], inertia=np.eye(3)),
                                               planar.joints[1]))
    t, q, qd, qdd, tau = experiment(true, random_fourier(true, 1, harmonics=2), rate=100.0, periods=2)
    data = [Measurement("fit.csv", "0" * 64, t, q, tau)]
    regrouped = identify(true, data, cutoff=20.0)
    kept = identify(true, data, cutoff=20.0, keep_prior=True)
    names = regrouped.base.names
    assert [names[k] for k in regrouped.inseparable] == ["Ia_1"]  # joint 1's axis is fixed: Ia_1 + Jzz_1 only
    report = regrouped.inseparable_report()
    assert len(report) == 1 and "joint 1" in report[0] and "armature" in report[0] and "Jzz_1" in report[0]
    assert "regrouped" in report[0] and "--keep-prior" in kept.inseparable_report()[0]
    assert regrouped.robot.joints[0].armature == pytest.approx(0.0, abs=1e-6 * true.joints[0].armature)
    assert kept.robot.joints[0].armature == pytest.approx(true.joints[0].armature, rel=1e-6)
    for result in (regrouped, kept):  # either way the robot predicts the torques
        t2, q2, qd2, qdd2, tau2 = experiment(true, random_fourier(true, 3), rate=50.0, periods=1)
        assert np.linalg.norm(plant_torque(result.robot, q2, qd2, qdd2) - tau2) < 1e-6 * np.linalg.norm(tau2)
    assert regrouped.robot.joints[1].armature == pytest.approx(true.joints[1].armature, rel=1e-6)
