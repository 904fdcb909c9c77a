"""The perturbation file (sim.perturb): validation, draws from (seed, k) alone, physically consistent robots."""
from __future__ import annotations

import numpy as np
import pytest

from hinfgen.commands.cli import main
from hinfgen.robot.robotfile import load_robot
from hinfgen.sim.perturb import Perturbation, draw, parse_perturbation, perturbed_robot
from hinfgen.util.errors import InputFileError

GOOD = """\
seed: 1
mass: 0.2
com: 0.01
payload: [0.0, 5.0]
friction: 0.5
encoder_noise: 1.0e-4
delay: [0, 1]
motion: paper
pass: {max_error: 0.1, final_error: 0.01}
"""


def test_the_issue_example_reads():
    p = parse_perturbation(GOOD, "robust.yaml")
    assert (p.seed, p.mass, p.com, p.payload, p.friction, p.encoder_noise, p.delay, p.motion) == (
        1, 0.2, 0.01, (0.0, 5.0), 0.5, 1e-4, (0, 1), "paper")
    assert (p.max_error, p.final_error) == (0.1, 0.01)


@pytest.mark.parametrize("line, field, allowed", [
    ("mass: 1.5", "mass", "< 1"),
    ("delay: [0, 0.5]", "delay", "whole numbers"),
    ("payload: [5, 1]", "payload", "low <= high"),
    ("colour: red", "colour", "allowed: seed, mass"),
    ("pass: {max_error: -1}", "pass.max_error", "> 0"),
    ("seed: -3", "seed", ">= 0"),
])
def test_a_bad_field_names_file_line_field_and_what_is_allowed(line, field, allowed):
    text = GOOD.replace("seed: 1\n", "seed: 1\n" + line + "\n") if not line.startswith(("seed", "mass", "delay",
                                                                                        "payload", "pass")) else None
    if text is None:
        key = line.split(":")[0]
        text = "\n".join(line if row.startswith(key + ":") else row for row in GOOD.splitlines()) + "\n"
    with pytest.raises(InputFileError) as err:
        parse_perturbation(text, "robust.yaml")
    message = str(err.value)
    number = next(i for i, row in enumerate(text.splitlines(), 1) if row.startswith(line.split(":")[0] + ":"))
    assert f"robust.yaml:{number}" in message and field in message and allowed in message


def test_the_command_exits_2_on_a_bad_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("mass: 2\n")
    code = main(["campaign", "planar2", "--perturb", str(bad), "--runs", "3", "--out", str(tmp_path / "out")])
    assert code == 2
    assert "bad.yaml:1" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_draws_come_from_seed_and_index_alone():
    p = parse_perturbation(GOOD, "robust.yaml")
    a, b = draw(p, 6, 17), draw(p, 6, 17)
    assert all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("mass", "com", "viscous", "dry", "dead_zone"))
    assert (a.payload, a.delay, a.noise_seed) == (b.payload, b.delay, b.noise_seed)
    c = draw(p, 6, 18)
    assert not np.array_equal(a.mass, c.mass)
    other_seed = draw(Perturbation(**{**p.__dict__, "seed": 2}), 6, 17)
    assert not np.array_equal(a.mass, other_seed.mass)
    # each draw within its range
    draws = [draw(p, 6, k) for k in range(200)]
    masses = np.array([d.mass for d in draws])
    assert masses.min() >= 0.8 and masses.max() <= 1.2 and masses.max() - masses.min() > 0.35
    assert {d.delay for d in draws} == {0, 1}
    assert all(0.0 <= d.payload <= 5.0 for d in draws)


@pytest.mark.parametrize("name", ["rm10", "puma560"])
def test_every_perturbed_robot_is_physically_consistent(name):
    robot = load_robot(name)
    p = Perturbation(seed=4, mass=0.9, com=0.05, payload=(0.0, 20.0), friction=1.0)
    for k in range(30):
        d = draw(p, robot.ndof, k)
        plant = perturbed_robot(robot, d)
        for nominal, joint in zip(robot.joints, plant.joints):
            assert joint.mass >= 0 and (joint.mass > 0) == (nominal.mass > 0 or joint is plant.joints[-1])
            def triangle(inertia):  # I_c positive semidefinite with the triangle inequality of a real body
                eig = np.linalg.eigvalsh(inertia)
                return eig[0] >= -1e-15 and 2 * eig.max() <= eig.sum() * (1 + 1e-12) + 1e-15
            if triangle(nominal.inertia):  # the PUMA's link 1 (a massless, rotor-only body) is not one
                assert triangle(joint.inertia)
            f = joint.friction
            if f.static is not None:
                assert f.static >= max(f.coulomb[0], -f.coulomb[1]) - 1e-12
            assert f.viscous >= 0 and f.dead_zone >= 0
        assert plant.joints[-1].mass == pytest.approx(robot.joints[-1].mass * d.mass[-1] + d.payload)
