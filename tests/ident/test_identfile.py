"""The identified YAML file keeps the input's comments, key order and sequence styles (ruamel.yaml
round trip), and loads as a normal robot file with the identified values."""
from __future__ import annotations

from importlib.resources import files

import numpy as np
import pytest
import yaml

from hinfgen.ident.identfile import identified_yaml
from hinfgen.ident.identify import identify
from hinfgen.ident.measurements import Measurement
from hinfgen.robot.robotfile import parse_robot
from support.ident_data import experiment, random_fourier
from support.ident_robots import with_drives

COMMENTED = """\
# A planar arm, commented by its owner.
name: planar2  # the C prefix
description: two links
convention: standard_dh
gravity: [0.0, -9.81, 0.0]   # vertical plane
links:
  # the upper arm
  - joint: revolute
    alpha: 0.0
    a: 0.5
    d: 0.0
    mass: 2.0   # weighed
    com: [-0.25, 0.0, 0.0]
    inertia: [[0.0, 0.0, 0.0], [0.0, 0.0417, 0.0], [0.0, 0.0, 0.0417]]
    friction:
      viscous: 0.5  # guessed
      coulomb: [0.3, -0.3]
    limits: {position: [-3.14, 3.14], velocity: 6.0, torque: 60.0}
  # the forearm
  - joint: revolute
    alpha: 0.0
    a: 0.4
    d: 0.0
    mass: 1.0
    com: [-0.2, 0.0, 0.0]
    inertia:
      - [0.0, 0.0, 0.0]
      - [0.0, 0.0133, 0.0]
      - [0.0, 0.0, 0.0133]
    limits: {position: [-3.14, 3.14], velocity: 6.0, torque: 30.0}
"""


def test_the_identified_file_keeps_comments_key_order_and_styles():
    prior = parse_robot(COMMENTED, "commented.yaml")
    true = with_drives(parse_robot((files("hinfgen.robot.builtin") / "planar2.yaml").read_text(), "planar2"))
    t, q, qd, qdd, tau = experiment(true, random_fourier(true, 1, harmonics=2), rate=100.0, periods=2)
    result = identify(prior, [Measurement("fit.csv", "0" * 64, t, q, tau)], cutoff=20.0)
    text = identified_yaml(COMMENTED, "commented.yaml", result, "test")
    for line in COMMENTED.splitlines():
        if "#" in line:
            assert line[line.index("#"):] in text, line
    data = yaml.safe_load(text)
    assert list(data) == ["name", "description", "convention", "gravity", "links", "source", "identification"]
    assert list(data["links"][0])[:9] == ["joint", "alpha", "a", "d", "mass", "com", "inertia", "friction", "limits"]
    assert "    inertia:\n      - [" in text  # the block sequence of flow rows stays so
    assert "    com: [" in text and "limits: {position: [-3.14, 3.14]" in text
    identified = parse_robot(text, "identified.yaml")
    for got, want in zip(identified.joints, result.robot.joints):
        assert got.mass == pytest.approx(want.mass, rel=1e-12)
        assert got.friction.coulomb == pytest.approx(want.friction.coulomb, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(got.inertia, want.inertia, rtol=1e-9, atol=1e-12)
