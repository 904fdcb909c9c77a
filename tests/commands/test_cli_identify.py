"""The ``excite`` and ``identify`` commands: files in, files out, and every bad input (exit 2)."""
from __future__ import annotations

from importlib.resources import files
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from hinfgen.commands.cli import main
from hinfgen.ident.excitation import read_excitation
from hinfgen.ident.excite import limits_of, margins_of
from hinfgen.ident.measurements import write_measurement
from hinfgen.ident.regressor import standard_parameters
from hinfgen.robot.robotfile import load_robot
from hinfgen.robot.urdf import load_urdf
from support.ident_data import experiment, plant_torque, random_fourier
from support.ident_robots import with_drives
from support.urdf_data import UR5, robot_data


def log(path, robot, seed, periods=2, rate=200.0):
    t, q, qd, qdd, tau = experiment(robot, random_fourier(robot, seed), rate=rate, periods=periods)
    write_measurement(path, t, q, tau)
    return t, q, tau


def test_identify_writes_a_normal_robot_file_that_predicts_the_torques(tmp_path, capsys):
    true = with_drives(load_robot("planar2"))
    log(tmp_path / "fit.csv", true, 1)
    log(tmp_path / "check.csv", true, 2)
    out = tmp_path / "out" / "planar2_identified.yaml"
    assert main(["identify", "planar2", str(tmp_path / "fit.csv"), "--out", str(out),
                 "--validate", str(tmp_path / "check.csv")]) == 0
    printed = capsys.readouterr().out
    assert "validation" in printed and "cond(W_b)" in printed
    identified = load_robot(out)
    assert (out.parent / "planar2_identified_report.png").stat().st_size > 10_000
    block = yaml.safe_load(out.read_text())["identification"]
    assert [d["file"] for d in block["data"]] == [str(tmp_path / "fit.csv")]
    assert len(block["data"][0]["sha256"]) == 64 and block["not_excited"] == []
    assert max(block["validation"][0]["relative_rms"]) < 1e-6
    assert len(block["base_parameters"]) == 13
    assert out.read_text().startswith("# Identified by hinfgen identify")
    t, q, qd, qdd, tau = experiment(true, random_fourier(true, 3), rate=50.0, periods=1)
    assert np.linalg.norm(plant_torque(identified, q, qd, qdd) - tau) < 1e-6 * np.linalg.norm(tau)
    phi = standard_parameters(identified)
    assert np.all(phi[20::4] >= 0) and np.all(phi[23::4] <= 0)


def bad_csv(tmp_path, kind):
    robot = with_drives(load_robot("planar2"))
    path = tmp_path / f"{kind}.csv"
    t, q, tau = log(path, robot, 1)
    lines = path.read_text().splitlines()
    if kind == "missing":  # drop the tau2 column
        drop = lines[0].split(",").index("tau2")
        lines = [",".join(c for k, c in enumerate(line.split(",")) if k != drop) for line in lines]
    elif kind == "backwards":
        lines[10], lines[11] = lines[11], lines[10]
    elif kind == "nan":
        cells = lines[5].split(",")
        cells[2] = "nan"
        lines[5] = ",".join(cells)
    elif kind == "wrong_n":
        three = with_drives(load_robot("puma560"))
        log(path, three, 1, periods=1)
        return path, "6 joints", "has 2"
    elif kind == "few":
        rm10 = with_drives(load_robot("rm10"))
        t, q, qd, qdd, tau = experiment(rm10, random_fourier(rm10, 1, period=2.2), rate=200.0, periods=1)
        write_measurement(path, t, q, tau)
        return path, "too few", "base parameters"
    path.write_text("\n".join(lines) + "\n")
    return path, {"missing": ":1: missing column(s) tau2", "backwards": ":12: column 'time'",
                  "nan": ":6: column 'q2'"}[kind], {"missing": "q1..q2, tau1..tau2"}.get(kind, "must be")


@pytest.mark.parametrize("kind", ["missing", "backwards", "nan", "wrong_n", "few"])
def test_identify_bad_inputs(tmp_path, capsys, kind):
    path, first, second = bad_csv(tmp_path, kind)
    robot = "rm10" if kind == "few" else "planar2"
    out = tmp_path / "out.yaml"
    assert main(["identify", robot, str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    if kind == "wrong_n":
        assert "robot with 6 joints" in err and "this robot has 2" in err
    else:
        assert first in err and second in err
        assert kind == "few" or str(path) in err
    assert not out.exists() and not (tmp_path / "out_report.png").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_identify_refuses_an_output_of_another_format(tmp_path, capsys):
    assert main(["identify", "planar2", "x.csv", "--out", str(tmp_path / "x.urdf")]) == 2
    assert "must be .yaml or .yml" in capsys.readouterr().err
    urdf = tmp_path / "r.urdf"
    urdf.write_text((Path(__file__).parents[1] / "fixtures" / "planar2.urdf").read_text())
    assert main(["identify", str(urdf), "--base", "base_link", "x.csv", "--out", str(tmp_path / "o.yaml")]) == 2
    assert "must be .urdf (the same format as the input)" in capsys.readouterr().err
    assert not (tmp_path / "o.yaml").exists()


def identify_ur5(tmp_path, source, out):
    return main(["identify", str(source), "--base", "base_link", "--tip", "tool0", str(tmp_path / "fit.csv"),
                 "--out", str(out), "--validate", str(tmp_path / "check.csv"), "--cutoff", "40"])


def test_identify_urdf_in_urdf_out_loads_everywhere_and_predicts_the_torques(tmp_path, capsys):
    import yourdfpy
    from lxml import etree

    ur5 = robot_data(UR5)
    true = with_drives(load_urdf(ur5, "base_link", "tool0"))
    log(tmp_path / "fit.csv", true, 1, periods=1)
    log(tmp_path / "check.csv", true, 2, periods=1)
    out = tmp_path / "out" / "ur5_identified.urdf"
    assert identify_ur5(tmp_path, ur5, out) == 0
    capsys.readouterr()
    identified = load_urdf(out, "base_link", "tool0")  # our front end, armature and Coulomb pair included
    t, q, qd, qdd, tau = experiment(true, random_fourier(true, 3), rate=50.0, periods=1)
    assert np.linalg.norm(plant_torque(identified, q, qd, qdd) - tau) < 1e-6 * np.linalg.norm(tau)
    for got, want in zip(identified.joints[2:], true.joints[2:]):  # joints 1, 2: armature not separable
        assert got.armature == pytest.approx(want.armature, rel=1e-6)
        assert got.friction.coulomb == pytest.approx(want.friction.coulomb, rel=1e-5)
    library = yourdfpy.URDF.load(str(out), load_meshes=False, build_scene_graph=False).robot
    joint = {j.name: j for j in library.joints}["wrist_3_joint"]
    tc_plus, tc_minus = identified.joints[5].friction.coulomb
    assert float(joint.dynamics.friction) == pytest.approx((tc_plus - tc_minus) / 2, rel=1e-15)
    assert float(joint.dynamics.damping) == identified.joints[5].friction.viscous
    # the whole body is on the moving link; the links fixed to it carry a zero inertial
    links = {link.name: link for link in library.links}
    assert links["ee_link"].inertial.mass == 0 and not np.any(links["ee_link"].inertial.inertia)
    assert links["wrist_3_link"].inertial.mass == pytest.approx(identified.joints[5].mass, rel=1e-15)
    # the rest of the document is kept: the base's inertial, the meshes, the transmissions
    original = etree.parse(str(ur5)).getroot()
    written = etree.parse(str(out)).getroot()
    def serialised(root, path):  # without the namespace declarations an element inherits from <robot>
        return [re.sub(rb' xmlns:\w+="[^"]*"', b"", etree.tostring(e)) for e in root.findall(path)]

    for path in ("link[@name='base_link']/inertial", "link/visual", "transmission", "gazebo"):
        assert serialised(written, path) == serialised(original, path) != []
    block = yaml.safe_load(written.find("{urn:hinfgen:urdf}identification").text)
    assert [d["file"] for d in block["data"]] == [str(tmp_path / "fit.csv")]
    assert max(block["validation"][0]["relative_rms"]) < 1e-6
    text = out.read_text()
    assert text.count("<!-- Identified by hinfgen identify from ur5_robot.urdf") == 1
    # identified again, the file keeps one of each element and one header
    again = tmp_path / "again.urdf"
    assert identify_ur5(tmp_path, out, again) == 0
    text = again.read_text()
    assert text.count("Identified by hinfgen identify") == 1 and text.count("<hinfgen:identification format") == 1
    assert text.count("<hinfgen:armature value") == 6 and text.count("<hinfgen:coulomb positive") == 6
    assert text.count("<inertial>") == out.read_text().count("<inertial>")


def test_excite_writes_a_trajectory_within_the_limits_starting_at_rest(tmp_path, capsys):
    out = tmp_path / "excite.yaml"
    assert main(["excite", "planar2", "--out", str(out), "--period", "4", "--harmonics", "3", "--seeds", "2"]) == 0
    printed = capsys.readouterr()
    assert "cond(W_b)" in printed.out and "seed 1" in printed.err
    robot = load_robot("planar2")
    fourier = read_excitation(out, robot.ndof)
    data = yaml.safe_load(out.read_text())
    assert data["robot"] == "planar2" and data["harmonics"] == 3 and data["period"] == pytest.approx(4.0)
    _, qd, qdd = fourier.evaluate(np.array([0.0]))
    assert np.abs(qd).max() < 1e-9 and np.abs(qdd).max() < 1e-9
    margins = margins_of(robot, fourier, limits_of(robot))
    assert all(min(v) >= 0 for v in margins.values())
    assert data["margins"].keys() == margins.keys()
    for kind, values in margins.items():
        assert data["margins"][kind] == pytest.approx(values, rel=1e-12)
    assert 1 < data["condition_number"] < 1e3


def test_excite_refuses_a_robot_without_limits(tmp_path, capsys):
    data = yaml.safe_load((files("hinfgen.robot.builtin") / "planar2.yaml").read_text())
    for link in data["links"]:
        del link["limits"]
    path = tmp_path / "nolimits.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["excite", str(path), "--out", str(tmp_path / "e.yaml")]) == 2
    assert "no position limits" in capsys.readouterr().err
    assert not (tmp_path / "e.yaml").exists()


def test_sil_excitation_run_logs_what_identify_reads(tmp_path, capsys):
    """excite -> simulate --reference --log (the generated C in the loop, 1 ms ZOH) -> identify."""
    run = ["--out", str(tmp_path / "res"), "--no-plots", "--quiet"]
    assert main(["excite", "planar2", "--out", str(tmp_path / "e.yaml"), "--period", "4", "--harmonics", "3",
                 "--seeds", "1"]) == 0
    other = yaml.safe_load((tmp_path / "e.yaml").read_text())
    other["a"], other["b"] = [row[::-1] for row in other["a"]], [[0.5 * v for v in row] for row in other["b"]]
    (tmp_path / "other.yaml").write_text(yaml.safe_dump(other))
    assert main(["simulate", "planar2", "--reference", str(tmp_path / "e.yaml"), "--time", "8",
                 "--log", str(tmp_path / "run.csv")] + run) == 0
    assert main(["simulate", "planar2", "--reference", str(tmp_path / "other.yaml"), "--time", "4",
                 "--log", str(tmp_path / "check.csv")] + run) == 0
    fourier = read_excitation(tmp_path / "e.yaml", 2)
    logged = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(logged[0, 1:3], fourier.at(0.0)[0], atol=1e-12)  # starts where the excitation does
    np.testing.assert_allclose(logged[:, 1:3], fourier.evaluate(logged[:, 0])[0], atol=2e-3)  # and follows it
    out = tmp_path / "p.yaml"
    capsys.readouterr()
    assert main(["identify", "planar2", str(tmp_path / "run.csv"), "--out", str(out),
                 "--validate", str(tmp_path / "check.csv")]) == 0
    validation = yaml.safe_load(out.read_text())["identification"]["validation"][0]
    assert max(validation["relative_rms"]) < 0.005


def test_an_identification_block_must_be_a_mapping(tmp_path, capsys):
    text = (files("hinfgen.robot.builtin") / "planar2.yaml").read_text() + "identification: 3\n"
    (tmp_path / "r.yaml").write_text(text)
    assert main(["model", str(tmp_path / "r.yaml"), "--check"]) == 2
    assert "identification: must be a mapping" in capsys.readouterr().err
