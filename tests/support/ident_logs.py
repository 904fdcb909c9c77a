"""Simulated logs as a real arm's controller writes them, one condition at a time: ~100 Hz with
jittering time steps, the torque from the motor current (noise and a constant offset per joint),
the velocity from the drive (a lag and noise), friction that is not Coulomb + viscous at velocity
reversals (a Stribeck peak), and an encoder-quantised position."""
from __future__ import annotations

import dataclasses

import numpy as np

from hinfgen.ident.measurements import Measurement
from support.ident_data import plant_torque

ENCODER_STEP = 2 * np.pi / (4 * 4096 * 100)  # 4096-line encoder (x4) behind a 100:1 gear


@dataclasses.dataclass(frozen=True)
class Conditions:
    rate: float = 1000.0  # Hz, the mean sampling rate
    jitter: float = 0.0  # time steps uniform in (1 -+ jitter) / rate
    current_noise: float = 0.0  # torque noise, relative to each joint's RMS torque
    offset: float = 0.0  # constant torque offset, relative to each joint's RMS torque (signs alternate)
    drive_velocity: bool = False  # log q̇ from the drive: lagged by velocity_lag s, with noise
    velocity_lag: float = 0.002
    velocity_noise: float = 2e-3  # rad/s
    stribeck: float = 0.0  # static friction peak, relative to the Coulomb friction, at reversals
    stribeck_velocity: float = 0.05  # rad/s
    quantise: bool = True

    def label(self) -> str:
        parts = [f"{self.rate:g} Hz"]
        parts += [f"jitter +-{100 * self.jitter:g} %"] if self.jitter else []
        parts += [f"current noise {100 * self.current_noise:g} %"] if self.current_noise else []
        parts += [f"offset {100 * self.offset:g} %"] if self.offset else []
        parts += [f"drive q̇ ({1e3 * self.velocity_lag:g} ms lag)"] if self.drive_velocity else []
        parts += [f"Stribeck x{1 + self.stribeck:g}"] if self.stribeck else []
        return ", ".join(parts)


REALISTIC = Conditions(rate=100.0, jitter=0.6, current_noise=0.02, offset=0.03, drive_velocity=True,
                       stribeck=0.5)


def stribeck_torque(robot, qd, peak: float, velocity: float) -> np.ndarray:
    """The extra friction near q̇ = 0: peak x Coulomb x exp(-(q̇/v_s)^2), with the sign of q̇."""
    out = np.zeros_like(qd)
    for i, joint in enumerate(robot.joints):
        tc_plus, tc_minus = joint.friction.coulomb
        bump = peak * np.exp(-(qd[:, i] / velocity) ** 2)
        out[:, i] = np.where(qd[:, i] > 0, tc_plus * bump, np.where(qd[:, i] < 0, tc_minus * bump, 0.0))
    return out


def log(robot, fourier, conditions: Conditions, name: str, seed: int, duration: float) -> Measurement:
    rng = np.random.default_rng(seed)
    c = conditions
    count = int(duration * c.rate)
    steps = rng.uniform(1 - c.jitter, 1 + c.jitter, count) / c.rate if c.jitter else np.full(count, 1 / c.rate)
    t = 0.37 / c.rate + np.concatenate([[0.0], np.cumsum(steps[:-1])])
    q, qd, qdd = fourier.evaluate(t)
    tau = plant_torque(robot, q, qd, qdd)
    if c.stribeck:
        tau = tau + stribeck_torque(robot, qd, c.stribeck, c.stribeck_velocity)
    size = np.sqrt(np.mean(tau ** 2, axis=0))
    signs = np.where(np.arange(robot.ndof) % 2 == 0, 1.0, -1.0)
    measured = tau + c.offset * size * signs + c.current_noise * size * rng.normal(size=tau.shape)
    logged_qd = None
    if c.drive_velocity:
        logged_qd = fourier.evaluate(t - c.velocity_lag)[1] + c.velocity_noise * rng.normal(size=qd.shape)
    if c.quantise:
        q = np.round(q / ENCODER_STEP) * ENCODER_STEP
    return Measurement(name, "0" * 64, t, q, measured, qd=logged_qd)
