"""Sample-time limit of the zero-order-hold controller (notes §6).

The stiff part of the closed loop is the sliding variable s = ed + A2 e + A3 ei,
whose nominal dynamics are M sdot = -(C + Ku_ed) s. Frozen at a posture and
sampled with a zero-order hold it stays stable only while

    DT < 2 / (r lambda_max(M^-1) + a),

with r the largest eigenvalue of the velocity feedback Ku[:, :n] (1/wu^2 in the
particular case) and a the largest eigenvalue magnitude of the acceleration
feedback Ka[:, :n] (A2; KD for computed torque, where r = 0). M includes the
drives' armature (``Joint.armature``), which is what keeps lambda_min(M) of a
geared arm's wrist away from zero. This module estimates the bound over postures
drawn inside the joint limits.
"""
from __future__ import annotations

import numpy as np

from .law import law_matrices
from ..dynamics.graphs import mass_matrix_function
from ..robot.model import Robot


def postures(robot: Robot, count: int, seed: int = 0) -> np.ndarray:
    """Joint positions drawn uniformly inside the position limits (+-pi where none)."""
    rng = np.random.default_rng(seed)
    low, high = [], []
    for joint in robot.joints:
        lo, hi = joint.limits.position or ((-np.pi, np.pi) if joint.kind == "revolute" else (-0.5, 0.5))
        low.append(lo)
        high.append(hi)
    return rng.uniform(low, high, size=(count, robot.ndof))


def dt_limit(robot: Robot, design, samples: int = 64) -> float:
    """Smallest 2 / (r / lambda_min(M) + a) over sampled postures (seconds)."""
    mass_matrix = mass_matrix_function(robot)
    n = robot.ndof
    ka, _, ku = law_matrices(design)
    r = max(0.0, float(np.max(np.linalg.eigvals(ku[:, :n]).real)))
    a = float(np.max(np.abs(np.linalg.eigvals(ka[:, :n]))))
    lam_min = min(float(np.linalg.eigvalsh(np.array(mass_matrix(q)).reshape(n, n))[0])
                  for q in postures(robot, samples))
    return 2.0 / (r / lam_min + a)
