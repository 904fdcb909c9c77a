"""Simulated measurements for the identification tests: the NumPy reference's torques along a
Fourier trajectory, plus the drives' armature and friction added here explicitly (so that
nothing depends on how the plant models them)."""
from __future__ import annotations

import numpy as np

from hinfgen import reference
from hinfgen.excitation import Fourier
from hinfgen.regressor import without_drives


def drive_torque(robot, qd, qdd):
    out = np.zeros_like(qd)
    for i, joint in enumerate(robot.joints):
        tc_plus, tc_minus = joint.friction.coulomb
        out[:, i] = (joint.armature * qdd[:, i] + joint.friction.viscous * qd[:, i]
                     + np.where(qd[:, i] > 0, tc_plus, 0.0) + np.where(qd[:, i] < 0, tc_minus, 0.0))
    return out


def plant_torque(robot, q, qd, qdd):
    rigid = without_drives(robot)
    tau = np.array([reference.rnea(rigid, a, b, c) for a, b, c in zip(q, qd, qdd)])
    return tau + drive_torque(robot, qd, qdd)


def random_fourier(robot, seed, harmonics=3, period=4.0, amplitude=0.6):
    """A smooth random excitation (not optimised) with every joint moving."""
    rng = np.random.default_rng(seed)
    n = robot.ndof
    scale = amplitude / np.arange(1, harmonics + 1)
    return Fourier(2 * np.pi / period, rng.uniform(-0.3, 0.3, n), rng.normal(size=(n, harmonics)) * scale,
                   rng.normal(size=(n, harmonics)) * scale)


def experiment(robot, fourier, rate=500.0, periods=2):
    """Samples a quarter step off the period boundaries, where an excitation is at rest: there
    q̇ = 0 exactly, the plant's Coulomb friction is 0 and any estimate of q̇ has a sign (a real
    log never samples an exact zero; stiction at rest is not in the identified model)."""
    t = (np.arange(int(round(periods * fourier.period * rate))) + 0.25) / rate
    q, qd, qdd = fourier.evaluate(t)
    return t, q, qd, qdd, plant_torque(robot, q, qd, qdd)
