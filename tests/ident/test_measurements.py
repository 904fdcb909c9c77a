"""Measurement CSV files: round trip, optional columns, several files, jitter resampled."""
from __future__ import annotations

import numpy as np
import pytest

from hinfgen.util.errors import InputFileError
from hinfgen.ident.measurements import read_measurement, uniform, write_measurement


def test_round_trip_with_optional_columns_and_extra_ones(tmp_path):
    rng = np.random.default_rng(0)
    t = np.arange(50) * 0.01
    q, tau, qd, qdd = rng.normal(size=(4, 50, 3))
    path = tmp_path / "m.csv"
    write_measurement(path, t, q, tau, qd, qdd)
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0] + ",note"] + [line + ",x" for line in lines[1:]]) + "\n")
    m = read_measurement(path, 3)
    for got, want in ((m.time, t), (m.q, q), (m.tau, tau), (m.qd, qd), (m.qdd, qdd)):
        np.testing.assert_array_equal(got, want)
    assert len(m.sha256) == 64 and uniform(m) is m


def test_jitter_is_resampled_onto_the_median_step_and_said_so(tmp_path):
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.002, 0.016, 400))
    q = np.stack([np.sin(t), 0.5 * t], axis=1)
    path = tmp_path / "j.csv"
    write_measurement(path, t, q, 2 * q)
    m = uniform(read_measurement(path, 2))
    step = np.diff(m.time)
    assert np.ptp(step) < 1e-12 and step[0] == pytest.approx(np.median(np.diff(t)))
    assert "resampled onto a uniform" in m.note and "2." in m.note
    np.testing.assert_allclose(m.q[:, 1], 0.5 * m.time, rtol=1e-12)  # linear interpolation is exact here
    np.testing.assert_allclose(m.q[:, 0], np.sin(m.time), atol=1e-4)


def test_partial_optional_columns_are_an_error(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("time,q1,q2,tau1,tau2,qd1\n0,0,0,0,0,0\n1,0,0,0,0,0\n2,0,0,0,0,0\n")
    with pytest.raises(InputFileError, match=r"p.csv:1: has qd1 but not all of qd1..qd2"):
        read_measurement(path, 2)


def test_a_time_going_back_is_named_with_plain_numbers(tmp_path):
    path = tmp_path / "back.csv"
    path.write_text("time,q1,tau1\n0,0,0\n0.6,0,0\n0.5,0,0\n0.7,0,0\n")
    with pytest.raises(InputFileError) as failed:
        read_measurement(path, 1)
    assert str(failed.value) == f"{path}:4: column 'time': must be strictly increasing: 0.5 after 0.6"  # no np.float64
