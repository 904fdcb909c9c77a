"""Weighted least squares (Gautier 1997) against ordinary least squares: with torque noise whose
level differs per joint, the weights must measurably lower both the error of the base parameters
and their standard deviations (a WLS whose weights are computed but not applied fails here)."""
from __future__ import annotations

import numpy as np

from hinfgen.ident import baseparams
from hinfgen.ident.estimation import least_squares
from hinfgen.ident.regressor import build_regressor, standard_parameters
from hinfgen.robot.robotfile import load_robot
from support.ident_data import experiment, random_fourier
from support.ident_robots import with_drives

NOISE = np.array([0.3, 0.003, 0.003, 0.003, 0.003, 0.003])  # N m: joint 1's drive is 100 x noisier


def test_weighting_lowers_the_error_and_the_standard_deviations():
    true = with_drives(load_robot("rm10"))
    reg = build_regressor(true)
    base = baseparams.numeric(reg)
    t, q, qd, qdd, tau = experiment(true, random_fourier(true, 1), rate=50.0, periods=2)
    w_b = reg.stacked(q, qd, qdd)[:, base.independent]
    joint = np.tile(np.arange(true.ndof), t.size)
    theta_true = base.K @ standard_parameters(true)
    errors, stds = {}, {}
    for seed in range(3):
        y = (tau + NOISE * np.random.default_rng(seed).normal(size=tau.shape)).reshape(-1)
        for weighted in (False, True):
            fit = least_squares(w_b, y, joint, true.ndof, base.scale, weighted=weighted)
            assert fit.method == ("WLS" if weighted else "OLS")
            # in torque units: each base parameter's error times its column's typical size
            errors.setdefault(weighted, []).append(np.linalg.norm(base.scale * (fit.theta - theta_true)))
            stds.setdefault(weighted, []).append(np.median(fit.std / np.abs(theta_true)))
    error_ratio = np.mean(errors[True]) / np.mean(errors[False])
    std_ratio = np.mean(stds[True]) / np.mean(stds[False])
    print(f"WLS / OLS: parameter error {error_ratio:.3f}, median relative std {std_ratio:.3f}")
    assert error_ratio < 0.5
    assert std_ratio < 0.5
    # the weights are those of the OLS residuals: joint 1's is about 100 x smaller than the others'
    fit = least_squares(w_b, y, joint, true.ndof, base.scale)
    assert 30 < np.median(fit.joint_weight[1:]) / fit.joint_weight[0] < 300
