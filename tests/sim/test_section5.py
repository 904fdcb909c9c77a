"""The section 5 claim measures (hinfgen.sim.section5) on a hand-made run with a known answer."""
from __future__ import annotations

import types

import numpy as np
import pytest

from hinfgen.sim import section5


def test_ramp_and_breakaway_of_a_held_joint():
    """Joint 1 is held from 1 s while its command ramps at 2 N m/s, breaks away at 3 s and stops at 3.5 s;
    joint 2 creeps (stuck for 20 ms only, below MIN_STICK) and moves to the end."""
    dt = 1e-3
    t = np.arange(0, 5.0 + dt / 2, dt)
    qd = np.ones((len(t), 2))
    held = (t >= 1.0) & (t < 3.0)
    qd[held, 0] = 0.0
    qd[t >= 3.5, 0] = 0.0
    qd[(t >= 2.0) & (t < 2.02), 1] = 0.0
    tau = np.column_stack([5.0 + 2.0 * t, np.full(len(t), -1.0)])
    e = np.column_stack([0.01 * np.sin(t), np.full(len(t), 0.002)])
    run = types.SimpleNamespace(t=t, e=e, qd=qd, held=qd == 0.0, tau_cmd=tau, dt=dt)
    first, second = section5.joint_claims(run, travel=np.array([0.5, 0.0]), transition=0.5)
    assert first["breakaways"] == 1 and first["last_breakaway"] == pytest.approx(3.0, abs=dt / 2)
    assert first["ramp"] == pytest.approx(2.0, rel=1e-9)
    assert first["stuck_at_end"] and not first["moves_at_end"]
    assert first["max_abs_e"] == pytest.approx(0.01 * np.sin(np.pi / 2), rel=1e-6)
    assert first["travel_share"] == pytest.approx(0.02, rel=1e-6)
    assert second["breakaways"] == 0 and second["ramp"] is None and second["moves_at_end"]
    assert second["travel_share"] is None and second["final_abs_e"] == 0.002
