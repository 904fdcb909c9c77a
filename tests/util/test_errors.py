"""How a message shows a value: NumPy numbers as plain numbers."""
from __future__ import annotations

import numpy as np
import pytest

from hinfgen.sim.scenario import Scenario
from hinfgen.util.errors import HinfgenError, shown


def test_shown_writes_numbers_as_python_does():
    assert [shown(v) for v in (np.float64(0.5), np.float32(0.25), np.int64(3), 0.1, 2)] == \
        ["0.5", "0.25", "3", "0.1", "2"]
    assert [shown(v) for v in ("abc", None, True)] == ["'abc'", "None", "True"]


def test_a_numpy_value_in_a_scenario_is_named_plainly():
    with pytest.raises(HinfgenError, match=r"^dt must be a positive number and below 1, got -0.5$"):
        Scenario(dt=np.float64(-0.5))
