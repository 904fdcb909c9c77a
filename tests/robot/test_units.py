"""Values plausible only in other units (degrees, millimetres, grams) are warnings naming the unit expected."""
from __future__ import annotations

import subprocess
import sys

import pytest

from hinfgen.robot.robotfile import builtin_names, load_robot, parse_robot
from hinfgen.robot.urdf import load_urdf

GOOD = """\
name: arm
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - joint: revolute
    alpha: 1.5707963267948966
    a: 0.4
    d: 0.3
    theta: 0.0
    mass: 8.0
    com: [-0.2, 0.0, 0.0]
    inertia: [[0.01, 0, 0], [0, 0.05, 0], [0, 0, 0.05]]
    limits: {position: [-2.9, 2.9], velocity: 3.0, torque: 100.0}
"""


def warnings_of(text: str) -> list[str]:
    return [str(w) for w in parse_robot(text, "arm.yaml").warnings]


def test_a_file_in_si_units_has_no_warnings():
    assert warnings_of(GOOD) == []


@pytest.mark.parametrize("name", builtin_names())
def test_the_builtins_have_no_unit_warnings(name):
    assert [str(w) for w in load_robot(name).warnings if " is in " in str(w) or " are in " in str(w)] == []


@pytest.mark.parametrize("old,new,expected", [
    ("alpha: 1.5707963267948966", "alpha: 90", "arm.yaml:6: links[0].alpha: alpha = 90 rad is beyond ±6.283 rad: "
                                               "alpha is in rad (degrees? 90° = 1.5708 rad)"),
    ("theta: 0.0", "theta: -180",
     "arm.yaml:9: links[0].theta: theta = -180 rad is beyond ±6.283 rad: theta is in rad"),
    ("a: 0.4", "a: 400", "arm.yaml:7: links[0].a: a = 400 m is above 5 m: lengths are in m (millimetres? 400 mm = "
                         "0.4 m)"),
    ("d: 0.3", "d: 300", "arm.yaml:8: links[0].d: d = 300 m is above 5 m: lengths are in m"),
    ("mass: 8.0", "mass: 8000", "arm.yaml:10: links[0].mass: mass = 8000 kg is above a tonne: masses are in kg "
                                "(grams? 8000 g = 8 kg)"),
    ("com: [-0.2, 0.0, 0.0]", "com: [-200, 0.0, 0.0]", "arm.yaml:11: links[0].com: com = -200 m is above 5 m"),
    ("position: [-2.9, 2.9]", "position: [-170, 170]", "links[0].limits.position: a position limit = -170 rad is "
                                                       "beyond ±12.57 rad: a position limit is in rad (degrees?"),
    ("velocity: 3.0", "velocity: 180", "links[0].limits.velocity: velocity limit 180 rad/s is above 62.83 rad/s"),
    ("[[0.01, 0, 0], [0, 0.05, 0], [0, 0, 0.05]]", "[[10000, 0, 0], [0, 50000, 0], [0, 0, 50000]]",
     "links[0].inertia: a principal moment of inertia 50000 kg m^2 is above mass x (5 m)^2 = 200 kg m^2: inertias "
     "are in kg m^2 about the COM (kg mm^2?"),
    ("gravity: [0.0, 0.0, -9.81]", "gravity: [0.0, 0.0, -9810]", "arm.yaml:3: gravity: gravity -9810 m/s^2 is above "
                                                                "100 m/s^2: gravity is in m/s^2 (mm/s^2?"),
])
def test_values_in_other_units_warn(old, new, expected):
    assert old in GOOD
    found = warnings_of(GOOD.replace(old, new))
    assert len(found) == 1 and expected in found[0], found


@pytest.mark.parametrize("extra,expected", [
    ("    armature: 15000.0\n", "arm.yaml:14: links[0].armature: armature = 15000 kg m^2 is above 1000 kg m^2: the "
                              "link-side drive inertia is in kg m^2, rotor_inertia x gear_ratio^2 (rotor inertia in "
                              "kg cm^2? 15000 kg cm^2 = 1.5 kg m^2)"),
    ("    drive: {rotor_inertia: 1.5, gear_ratio: 100}\n", "arm.yaml:14: links[0].drive: armature = 15000 kg m^2 is "
                                                         "above 1000 kg m^2"),
    ("    friction: {coulomb: [120.0, -80.0]}\n", "arm.yaml:14: links[0].friction: the Coulomb friction 120 N m is at "
                                               "least the torque limit 100 N m: the drive could never move the joint"),
    ("    friction: {coulomb: [20.0, -20.0], static: 100.0}\n", "links[0].friction: the static friction 100 N m is at "
                                                              "least the torque limit 100 N m"),
    ("    friction: {dead_zone: 150.0}\n", "links[0].friction: the dead zone 150 N m is at least the torque limit"),
])
def test_drive_values_no_drive_could_have_warn(extra, expected):
    found = warnings_of(GOOD + extra)
    assert len(found) == 1 and expected in found[0], found


def test_drive_values_a_drive_can_have_do_not_warn():
    assert warnings_of(GOOD + "    armature: 26.0\n    friction: {coulomb: [30.0, -25.0], static: 40.0}\n") == []
    assert warnings_of(GOOD + "    friction: {coulomb: [99.0, -99.0]}\n") == []


def test_a_prismatic_range_in_millimetres_warns_in_metres():
    text = GOOD.replace("joint: revolute", "joint: prismatic").replace("position: [-2.9, 2.9]", "position: [0, 800]")
    (warning,) = warnings_of(text.replace("velocity: 3.0", "velocity: 0.5"))
    assert "links[0].limits.position: position = 800 m is above 5 m: lengths are in m (millimetres?" in warning


def test_model_check_prints_the_warnings_and_exits_0(tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text(GOOD.replace("alpha: 1.5707963267948966", "alpha: 90").replace("mass: 8.0", "mass: 8000"))
    run = subprocess.run([sys.executable, "-m", "hinfgen", "model", str(path), "--check"], capture_output=True,
                         text=True)
    assert run.returncode == 0, run.stderr
    assert "valid (1 joints, 2 warnings)" in run.stdout
    assert "alpha is in rad (degrees?" in run.stderr and "masses are in kg (grams?" in run.stderr


def test_urdf_in_grams_and_degrees_warns(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text("""<robot name="arm">
  <link name="base"/>
  <link name="l1"><inertial><mass value="5000"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <origin xyz="0 0 400"/>
    <limit lower="-170" upper="170" effort="10" velocity="1"/></joint>
</robot>
""")
    found = [str(w) for w in load_urdf(path).warnings]
    assert any("mass = 5000 kg is above a tonne: masses are in kg (grams?" in w for w in found), found
    assert any("a position limit = -170 rad is beyond" in w and "joint[name=j1].limit" in w for w in found), found
    assert any("joint[name=j1].origin: origin xyz 400 m is above 5 m: lengths are in m (millimetres?" in w
               for w in found), found
    assert len(found) == 3, found


def test_urdf_drive_values_no_drive_could_have_warn(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text("""<robot name="arm" xmlns:hinfgen="urn:hinfgen:urdf">
  <link name="base"/>
  <link name="l1"><inertial><mass value="5"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
    <dynamics damping="0.1" friction="12"/>
    <hinfgen:armature value="20000"/></joint>
</robot>
""")
    found = sorted(str(w) for w in load_urdf(path).warnings)
    assert len(found) == 2, found
    assert ("arm.urdf:7: joint[name=j1].dynamics: the Coulomb friction 12 N m is at least the torque limit 10 N m"
            in found[0])
    assert "arm.urdf:8: joint[name=j1].hinfgen:armature: armature = 20000 kg m^2 is above 1000 kg m^2" in found[1]
