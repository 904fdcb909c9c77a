"""Robot files: validation errors name the field, line and what is allowed; built-ins load; DH front end."""
from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from hinfgen.dynamics import reference
from hinfgen.commands.cli import main
from hinfgen.util.errors import InputFileError
from hinfgen.robot.robotfile import builtin_names, load_robot, parse_robot
from hinfgen.util.yamlsource import LocatedYaml

GOOD = textwrap.dedent("""\
    name: arm
    convention: standard_dh
    gravity: [0.0, -9.81, 0.0]
    links:
      - joint: revolute
        alpha: 0.0
        a: 0.5
        d: 0.0
        mass: 2.0
        com: [-0.25, 0.0, 0.0]
        inertia: [[0.01, 0, 0], [0, 0.05, 0], [0, 0, 0.05]]
        limits: {position: [-3, 3], velocity: 5, torque: 50}
    """)


def problems_of(text: str) -> list[str]:
    with pytest.raises(InputFileError) as info:
        parse_robot(text, "robot.yaml")
    return [str(p) for p in info.value.problems]


def edit(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


def test_good_file_parses():
    robot = parse_robot(GOOD, "robot.yaml")
    assert robot.ndof == 1 and robot.name == "arm" and robot.warnings == ()
    assert robot.joints[0].limits.torque == 50 and robot.torque_limits.tolist() == [50.0]


@pytest.mark.parametrize("old,new,expected", [
    ("name: arm", "name: 2arm", "robot.yaml:1: name: must be a C identifier"),
    ("name: arm", "name: my-arm", "robot.yaml:1: name: must be a C identifier"),
    ("convention: standard_dh", "convention: dh", "robot.yaml:2: convention: must be one of standard_dh, modified_dh"),
    ("gravity: [0.0, -9.81, 0.0]", "gravity: [0.0, -9.81]", "robot.yaml:3: gravity: must be a list of 3 numbers (m/s^2)"),
    ("mass: 2.0", "mass: -2.0", "robot.yaml:9: links[0].mass: must be >= 0 (kg), got -2.0"),
    ("mass: 2.0", "mass: .inf", "robot.yaml:9: links[0].mass: must be finite (kg)"),
    ("a: 0.5", "a: .nan", "robot.yaml:7: links[0].a: must be finite (m)"),
    ("a: 0.5", "a: half", "robot.yaml:7: links[0].a: must be a number (m), got 'half'"),
    ("joint: revolute", "joint: spherical", "links[0].joint: must be 'revolute' or 'prismatic'"),
    ("[[0.01, 0, 0], [0, 0.05, 0], [0, 0, 0.05]]", "[[0.01, 0.02, 0], [0, 0.05, 0], [0, 0, 0.05]]",
     "robot.yaml:11: links[0].inertia: must be symmetric"),
    ("[[0.01, 0, 0], [0, 0.05, 0], [0, 0, 0.05]]", "[[-0.01, 0, 0], [0, 0.05, 0], [0, 0, 0.05]]",
     "robot.yaml:11: links[0].inertia: must be positive semidefinite"),
    ("    d: 0.0\n", "    d: 0.0\n    colour: red\n", "links[0].colour: unknown key; allowed here:"),
    ("    d: 0.0\n", "", "robot.yaml:5: links[0]: missing required field 'd'"),
    ("position: [-3, 3]", "position: [3, -3]", "links[0].limits.position: must be [lower, upper] with lower < upper"),
    ("torque: 50", "torque: 0", "links[0].limits.torque: must be > 0 (N m)"),
    ("gravity:", "gravitation:", "gravitation: unknown key"),
])
def test_each_validation_error_names_field_and_rule(old, new, expected):
    found = problems_of(edit(old, new))
    assert any(expected in p for p in found), found


DRIVE_LINE = "    limits: {position: [-3, 3], velocity: 5, torque: 50}\n"


def with_drive(extra: str) -> str:
    return edit(DRIVE_LINE, DRIVE_LINE + textwrap.indent(textwrap.dedent(extra), "    "))


def test_drive_armature_and_friction_parse():
    robot = parse_robot(with_drive("""\
        drive: {gear_ratio: 62.5, rotor_inertia: 200.0e-6, encoder_lines: 4096, torque_full_scale: 60}
        friction: {viscous: 5.8, coulomb: [2.9, -3.2], static: 3.5, stribeck_velocity: 0.01, dead_zone: 1.5}
        """), "robot.yaml")
    joint = robot.joints[0]
    assert joint.armature == 0.78125  # rotor_inertia * G^2, link side (exact, rounded once)
    assert joint.drive.rotor_inertia == 200.0e-6 and joint.drive.torque_full_scale == 60
    f = joint.friction
    assert (f.viscous, f.coulomb, f.static, f.stribeck_velocity, f.dead_zone) == (5.8, (2.9, -3.2), 3.5, 0.01, 1.5)
    assert reference.mass_matrix(robot, [0.3])[0, 0] == pytest.approx(0.05 + 2.0 * 0.25**2 + 0.78125, rel=1e-14)  # Izz + m c^2 + I_a
    direct = parse_robot(with_drive("armature: 0.78125\n"), "robot.yaml")
    assert direct.joints[0].armature == 0.78125 and direct.joints[0].friction.is_zero


@pytest.mark.parametrize("extra,expected", [
    ("armature: 0.5\ndrive: {rotor_inertia: 1.0e-4, gear_ratio: 50}\n",
     "robot.yaml:13: links[0].armature: give either armature (link side) or drive.rotor_inertia"),
    ("armature: -0.5\n", "robot.yaml:13: links[0].armature: must be >= 0 (kg m^2, link side), got -0.5"),
    ("drive: {rotor_inertia: -1.0e-4}\n", "links[0].drive.rotor_inertia: must be >= 0 (kg m^2, motor side)"),
    ("friction: {viscous: -1}\n", "robot.yaml:13: links[0].friction.viscous: must be >= 0 (N m s/rad), got -1.0"),
    ("friction: {dead_zone: -1}\n", "links[0].friction.dead_zone: must be >= 0 (N m)"),
    ("friction: {static: 1.0, coulomb: [2.0, -1.0]}\n",
     "links[0].friction.static: the static (break-away) friction 1 N m must be at least the Coulomb friction 2 N m"),
    ("friction: {coulomb: [-2.0, 1.0]}\n", "links[0].friction.coulomb: must be [Tc+, Tc-] with Tc+ >= 0 >= Tc-"),
    ("friction: {stribeck_velocity: 0.01}\n", "links[0].friction.stribeck_velocity: needs friction.static"),
    ("friction: {stribeck_velocity: 0}\n", "links[0].friction.stribeck_velocity: must be > 0 (rad/s)"),
    ("friction: {sticky: 1}\n", "links[0].friction.sticky: unknown key; allowed here: coulomb, dead_zone"),
])
def test_drive_and_friction_validation(extra, expected):
    found = problems_of(with_drive(extra))
    assert any(expected in p for p in found), found


def test_all_problems_reported_together():
    text = edit("name: arm", "name: 9").replace("mass: 2.0", "mass: -1").replace("a: 0.5", "a: .nan")
    found = problems_of(text)
    assert len(found) == 3


def test_missing_file_and_unknown_builtin():
    with pytest.raises(InputFileError, match="no such file"):
        load_robot("does/not/exist.yaml")
    with pytest.raises(InputFileError, match="not a built-in model"):
        load_robot("ur99")


def test_not_yaml():
    found = problems_of("name: [unclosed\n")
    assert found[0].startswith("robot.yaml:") and "not valid YAML" in found[0]


def test_triangle_inequality_is_a_warning():
    robot = load_robot("puma560")
    assert any("links[0].inertia" in str(w) and "triangle inequality" in str(w) for w in robot.warnings)
    assert robot.ndof == 6


def test_builtins_load():
    assert {"planar2", "puma560", "rm10", "rm10_diagonal"} <= set(builtin_names())
    rm10 = load_robot("rm10")
    assert rm10.masses == (38.65, 51.80, 84.10, 33.89, 7.36, 5.00)  # paper, Table 1
    assert load_robot("rm10_diagonal").model_reduction == "diagonal"
    assert "ASSUMED" in rm10.description


def test_modified_and_standard_dh_describe_the_same_arm():
    """planar2 rewritten in Craig's modified DH: frames differ, dynamics are the same."""
    modified = textwrap.dedent("""\
        name: planar2m
        convention: modified_dh
        gravity: [0.0, -9.81, 0.0]
        links:
          - {joint: revolute, alpha: 0.0, a: 0.0, d: 0.0, mass: 2.0, com: [0.25, 0, 0],
             inertia: [[0, 0, 0], [0, 0.041666666666666664, 0], [0, 0, 0.041666666666666664]]}
          - {joint: revolute, alpha: 0.0, a: 0.5, d: 0.0, mass: 1.0, com: [0.2, 0, 0],
             inertia: [[0, 0, 0], [0, 0.013333333333333334, 0], [0, 0, 0.013333333333333334]]}
        """)
    a, b = load_robot("planar2"), parse_robot(modified, "m.yaml")
    q, qd = np.array([0.4, -1.1]), np.array([0.3, 0.9])
    np.testing.assert_allclose(reference.mass_matrix(a, q), reference.mass_matrix(b, q), rtol=1e-14)
    np.testing.assert_allclose(reference.gravity(a, q), reference.gravity(b, q), rtol=1e-14)
    np.testing.assert_allclose(reference.coriolis_matrix(a, q, qd), reference.coriolis_matrix(b, q, qd), atol=1e-15)


def test_payload_is_merged_into_last_link():
    with_payload = GOOD + "payload: {mass: 1.0, com: [0.0, 0.0, 0.0]}\n"
    robot = parse_robot(with_payload, "p.yaml")
    assert robot.joints[-1].mass == 3.0
    # 2 kg at -0.25 and 1 kg at the DH frame origin (x = 0), measured in the link frame (x = +0.5 shift)
    np.testing.assert_allclose(robot.joints[-1].com, [(2 * 0.25 + 1 * 0.5) / 3, 0, 0])
    bare = parse_robot(GOOD, "g.yaml")
    q = np.array([0.3])
    g_extra = reference.gravity(robot, q) - reference.gravity(bare, q)
    np.testing.assert_allclose(g_extra, [1.0 * 9.81 * 0.5 * np.cos(0.3)], rtol=1e-12)


def test_cli_check_reports_problems_and_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(edit("mass: 2.0", "mass: -2.0"))
    assert main(["model", str(bad), "--check"]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:9: links[0].mass: must be >= 0" in err and "Traceback" not in err
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    assert main(["model", str(good), "--check"]) == 0
    assert "valid" in capsys.readouterr().out


def test_cli_model_summary(capsys):
    assert main(["model", "planar2"]) == 0
    out = capsys.readouterr().out
    assert "2 DOF" in out and "operations after CSE" in out and "masses (kg): 2, 1" in out


# --------------------------------------------------------------------------- YAML 1.2 scalars, duplicate keys

@pytest.mark.parametrize("spelling,value", [("1e-3", 1e-3), ("1E3", 1e3), ("2.5e+2", 250.0), (".5", 0.5),
                                            ("-0.0", -0.0), ("1e308", 1e308), ("200e-6", 200e-6), ("3", 3.0)])
def test_numbers_are_read_as_yaml_1_2(spelling, value):
    """PyYAML alone (YAML 1.1) reads 1e-3 and 1E3 as strings; robot files use the 1.2 core schema."""
    scalar = LocatedYaml(f"x: {spelling}\n", "robot.yaml").data["x"]
    assert isinstance(scalar, (int, float)) and scalar == value
    assert math.copysign(1.0, scalar) == math.copysign(1.0, value)
    # the model's arithmetic is exact, where -0.0 and 0.0 are the same number
    robot = parse_robot(edit("mass: 2.0", f"mass: {spelling}"), "robot.yaml")
    mass = robot.joints[0].mass
    assert isinstance(mass, float) and mass == value


@pytest.mark.parametrize("spelling", ["yes", "1_000", "0x", "1e", "1.2.3", "'1e-3'"])
def test_yaml_1_1_only_spellings_are_not_numbers(spelling):
    found = problems_of(edit("mass: 2.0", f"mass: {spelling}"))
    assert any(p.startswith("robot.yaml:9: links[0].mass: must be a number (kg), got") for p in found), found


def test_a_key_given_twice_names_both_lines():
    text = edit("mass: 2.0\n", "mass: 2.0\n    mass: 3.0\n")
    found = problems_of(text)
    assert found == ["robot.yaml:10: links[0].mass: key 'mass' given twice, on lines 9 and 10; give it once"]
    twice_top = GOOD + "name: other\n"
    assert problems_of(twice_top) == [f"robot.yaml:{GOOD.count(chr(10)) + 1}: name: key 'name' given twice, "
                                      f"on lines 1 and {GOOD.count(chr(10)) + 1}; give it once"]


def test_a_directory_named_like_a_builtin_is_not_a_robot_file(tmp_path, monkeypatch):
    """What ``hinfgen generate rm10 --out rm10`` leaves: ``rm10`` is the built-in, not a missing file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rm10").mkdir()
    (tmp_path / "mine").mkdir()
    (tmp_path / "out.d").mkdir()
    assert load_robot("rm10").name == "rm10" and load_robot("rm10").ndof == 6
    with pytest.raises(InputFileError, match=r"mine: a directory, not a robot file, and not a built-in model"):
        load_robot("mine")
    with pytest.raises(InputFileError, match=r"out.d: is a directory, not a robot file"):
        load_robot("out.d")
