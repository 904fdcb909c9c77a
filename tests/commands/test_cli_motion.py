"""``generate``/``simulate`` with the user's motion, targets outside the limits, and runs that fail (exit 1).

The SIL program is built from ``generate`` and run: it follows the motion file exactly as the
Python reference does, refuses (exit 2, saying which joint) a motion outside the position limits,
and ends a failing run with a last line that says why.
"""
from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design.synthesis import synthesise
from hinfgen.commands.cli import main
from hinfgen.robot.motion import Motion, read_motion
from hinfgen.robot.robotfile import load_robot
from hinfgen.sim.loop import make_design

ROOT = Path(__file__).resolve().parents[2]
MOVE = """\
# joint positions in rad (revolute) or m (prismatic), times in s from the start of the run
waypoints:
  - {time: 0.0, q: [0.1, 0.2]}
  - {time: 1.5, q: [0.6, -0.3]}
  - {time: 3.0, q: [-0.4, 0.5]}
duration: 3.5
"""
SCARA = """\
name: scara
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - joint: revolute
    alpha: 0.0
    a: 0.35
    d: 0.4
    mass: 6.0
    com: [-0.17, 0.0, 0.0]
    inertia: [[0.01, 0, 0], [0, 0.07, 0], [0, 0, 0.07]]
    limits: {position: [-2.5, 2.5], velocity: 3.0, torque: 60.0}
    armature: 0.5
  - joint: revolute
    alpha: 3.141592653589793
    a: 0.3
    d: 0.0
    mass: 4.0
    com: [-0.15, 0.0, 0.0]
    inertia: [[0.005, 0, 0], [0, 0.04, 0], [0, 0, 0.04]]
    limits: {position: [-2.5, 2.5], velocity: 3.0, torque: 30.0}
    armature: 0.3
  - joint: prismatic
    alpha: 0.0
    a: 0.0
    d: 0.0
    mass: 1.5
    com: [0.0, 0.0, -0.1]
    inertia: [[0.005, 0, 0], [0, 0.005, 0], [0, 0, 0.001]]
    limits: {position: [0.05, 0.3], velocity: 0.5, torque: 100.0}
    armature: 2.0
"""
OUTSIDE = MOVE.replace("q: [-0.4, 0.5]", "q: [-0.4, 3.5]")  # planar2's joint 2: [-3.14, 3.14] rad


def write(tmp_path, name, text) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def weak_planar(tmp_path) -> Path:
    """planar2 with 1 N m actuators: it cannot hold itself up, falls at its torque limits."""
    text = (ROOT / "hinfgen" / "robot" / "builtin" / "planar2.yaml").read_text()
    assert "torque: 60.0" in text and "torque: 30.0" in text
    return write(tmp_path, "weak2.yaml", text.replace("name: planar2", "name: weak2")
                 .replace("torque: 60.0", "torque: 1.0").replace("torque: 30.0", "torque: 1.0"))


def sil(directory: Path, *args: str) -> subprocess.CompletedProcess:
    build = subprocess.run(["make", "-s", "-C", str(directory), f"{directory.name}_sil"], capture_output=True,
                           text=True)
    assert build.returncode == 0, build.stderr[-3000:]
    return subprocess.run([str(directory / f"{directory.name}_sil"), *args], capture_output=True, text=True,
                          cwd=directory, timeout=300)


@pytest.fixture(scope="module")
def planar_motion(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("motion")
    move = write(tmp, "move.yaml", MOVE)
    assert main(["generate", "planar2", "--motion", str(move), "--out", str(tmp / "planar2")]) == 0
    return tmp, move


def test_generate_and_the_sil_follow_the_motion_file(planar_motion):
    tmp, move = planar_motion
    header = (tmp / "planar2" / "planar2_traj.h").read_text()
    assert "#define PLANAR2_MOTION_POINTS 3" in header and "#define PLANAR2_MOTION_DURATION PLANAR2_LIT(3.5)" in header
    run = sil(tmp / "planar2", "-x", "-o", "motion.csv")
    assert run.returncode == 0 and run.stdout.strip().splitlines()[-1].startswith("SIL planar2: PASS"), run.stdout
    data = np.genfromtxt(tmp / "planar2" / "motion.csv", delimiter=",", names=True)
    assert data["t"][-1] == pytest.approx(3.499)  # the file's duration
    motion = read_motion(move, 2)
    expected = np.array([motion.at(t)[0] for t in data["t"]])
    np.testing.assert_allclose(np.column_stack([data["qr1"], data["qr2"]]), expected, atol=1e-8)  # CSV: 9 digits
    np.testing.assert_allclose([data["q1"][0], data["q2"][0]], [0.1, 0.2])  # the arm starts at the first waypoint


def test_the_papers_motion_keeps_the_files_of_the_papers_experiment(tmp_path, capsys):
    assert main(["generate", "planar2", "--out", str(tmp_path / "p")]) == 0
    assert "  motion: the paper's motion: 0 -> [0.6, -0.3] in 4.3 s" in capsys.readouterr().out
    robot = load_robot("planar2")
    synthesis = synthesise(robot, 1e-3)
    spec = ControllerSpec(robot, synthesis.design, synthesis=synthesis)
    for name, text in codegen.render(spec).files.items():
        if name != ".hinfgen-manifest":  # generate's manifest also lists the MISRA.md it adds
            assert (tmp_path / "p" / name).read_text() == text, name
    assert "MOTION" not in (tmp_path / "p" / "planar2_traj.h").read_text()


def test_targets_outside_the_limits_are_refused(tmp_path, capsys):
    outside = write(tmp_path, "outside.yaml", OUTSIDE)
    name = load_robot("planar2").joints[1].name
    assert main(["generate", "planar2", "--motion", str(outside), "--out", str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err
    assert f"waypoint 3 (t = 3 s): joint 2 ({name}): q = 3.5 rad is outside its range [-3.14, 3.14] rad" in err
    assert not (tmp_path / "g").exists()
    assert main(["simulate", "planar2", "--motion", str(outside), "--out", str(tmp_path / "s"), "--quiet"]) == 2
    assert f"joint 2 ({name}): q = 3.5 rad is outside its range [-3.14, 3.14] rad" in capsys.readouterr().err
    assert main(["simulate", "planar2", "--qf", "0", "-3.5", "--out", str(tmp_path / "s"), "--quiet"]) == 2
    assert f"joint 2 ({name}): q = -3.5 rad is outside its range" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_the_sil_refuses_a_motion_outside_its_limits_and_says_why(tmp_path):
    """A motion planted past generate's check: the SIL program itself refuses it (exit 2) and names the joint."""
    robot = load_robot("planar2")
    motion = Motion((0.0, 1.0), ((0.0, 0.0), (0.5, 3.5)))
    out = codegen.write(codegen.render(ControllerSpec(robot, make_design("pid", 2), motion=motion)),
                        tmp_path / "planar2")
    run = sil(out, "-n")
    assert run.returncode == 2
    assert run.stdout.strip().splitlines()[-1] == (
        f"SIL planar2: FAIL (waypoint 2 of the motion: joint 2 ({robot.joints[1].name}): q = 3.5 rad is outside its "
        "range [-3.14, 3.14] rad)")


def test_the_sils_last_line_says_why_a_run_failed(planar_motion):
    tmp, _ = planar_motion
    run = sil(tmp / "planar2", "-n", "-d", "0.9")  # 0.9 x the torque limit against every joint
    lines = run.stdout.strip().splitlines()
    assert run.returncode == 1
    assert lines[-1].startswith("SIL planar2: FAIL (stopped: tracking-error limit, joint ")
    assert any(line.startswith("stopped: tracking-error limit (joint ") and "above 0.25 rad" in line for line in lines)


def test_simulate_follows_the_motion_file(planar_motion, tmp_path):
    _, move = planar_motion
    out = tmp_path / "run"
    assert main(["simulate", "planar2", "--motion", str(move), "--out", str(out), "--quiet", "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] is False and summary["verdict"]["pid"]["failure"] is None
    assert summary["scenario"]["duration"] == 3.5 and summary["scenario"]["q0"] == [0.1, 0.2]
    assert f"reference: the motion of {move}" in (out / "summary.md").read_text()
    data = np.genfromtxt(out / "data.csv", delimiter=",", names=True, dtype=None, encoding=None)
    motion = read_motion(move, 2)
    expected = np.array([motion.at(t)[0] for t in data["time"]])
    np.testing.assert_allclose(np.column_stack([data["qr1"], data["qr2"]]), expected, rtol=1e-11, atol=1e-12)
    assert max(summary["laws"]["pid"]["metrics"]["max_abs_e"]) < 1e-2


def test_a_failing_run_exits_1_and_keeps_no_identification_log(tmp_path, capsys):
    robot = weak_planar(tmp_path)
    log, out = tmp_path / "run.csv", tmp_path / "out"
    args = ["simulate", str(robot), "--time", "1", "--quiet", "--no-plots", "--out", str(out), "--log", str(log)]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "FAIL: H∞ PID (this paper): joint 1" in err and "no measurement log written" in err
    assert not log.exists()
    summary = json.loads((out / "summary.json").read_text())
    failure = summary["laws"]["pid"]["metrics"]["failure"]
    assert summary["failed"] is True and failure["joint"] == 1 and failure["reason"] == "saturated"
    assert summary["laws"]["pid"]["metrics"]["diverged_at"] is None and failure["value"] > 0.9
    assert "**FAILED** (saturated): joint 1" in (out / "summary.md").read_text()
    assert main(args + ["--keep-failed-log"]) == 1 and log.exists()


def test_a_run_leaving_its_range_is_reported(tmp_path):
    """planar2 with joint 2's range [-0.31, 3.0] rad, started 0.36 rad below 0: outside its range (+ 1 % of it),
    within the error bound (half the range, 1.66 rad): the run fails for the range, without diverging."""
    text = (ROOT / "hinfgen" / "robot" / "builtin" / "planar2.yaml").read_text()
    old = "limits: {position: [-3.14, 3.14], velocity: 6.0, torque: 30.0}"
    assert old in text
    robot = write(tmp_path, "narrow.yaml", text.replace(old, "limits: {position: [-0.31, 3.0], velocity: 6.0, "
                                                             "torque: 30.0}").replace("name: planar2", "name: narrow"))
    out = tmp_path / "out"
    code = main(["simulate", str(robot), "--time", "0.5", "--quiet", "--no-plots", "--out", str(out),
                 "--qf", "0.6", "0.3", "--initial-error", "0", "-0.36"])
    metrics = json.loads((out / "summary.json").read_text())["laws"]["pid"]["metrics"]
    failure = metrics["failure"]
    assert code == 1 and failure["reason"] == "position range" and failure["joint"] == 2, failure
    assert failure["value"] == pytest.approx(-0.36) and failure["time"] == 0.0 and metrics["diverged_at"] is None
    assert "outside its range [-0.31, 3] rad" in failure["message"]


def test_an_excitation_file_as_the_motion_is_the_reference_and_is_checked(tmp_path, capsys):
    from hinfgen.ident.excitation import Fourier, write_excitation

    small = Fourier(2 * np.pi / 4.0, np.zeros(2), np.array([[0.2, 0.1], [-0.1, 0.05]]), np.zeros((2, 2)))
    path = tmp_path / "excite.yaml"
    write_excitation(path, "planar2", small, 10.0, {})
    assert main(["generate", "planar2", "--motion", str(path), "--out", str(tmp_path / "m")]) == 0
    assert main(["generate", "planar2", "--reference", str(path), "--out", str(tmp_path / "r")]) == 0
    for name in ("planar2_excite.c", "planar2_rt.c", "planar2_traj.h", ".hinfgen-manifest"):
        assert (tmp_path / "m" / name).read_text() == (tmp_path / "r" / name).read_text(), name
    fast = dataclasses.replace(small, a=small.a * 25)  # |qd1| up to 25 x 0.3 = 7.5 rad/s; planar2: 6 rad/s
    write_excitation(path, "planar2", fast, 10.0, {})
    assert main(["generate", "planar2", "--motion", str(path), "--out", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err
    assert "leaves planar2's limits" in err and "joint 1 (" in err and "above its velocity limit 6 rad/s" in err


def test_a_scara_gets_a_default_motion_inside_its_ranges(tmp_path, capsys):
    """RRP: the prismatic joint's range [0.05, 0.3] m holds neither 0 nor the paper's -0.3: a default that fits."""
    robot = write(tmp_path, "scara.yaml", SCARA)
    assert main(["generate", str(robot), "--out", str(tmp_path / "scara")]) == 0
    err = capsys.readouterr().out
    assert ("  motion: the default motion for scara: [0.0, 0.0, 0.175] -> [0.6, -0.3, 0.2375] in 4.3 s (the paper's "
            "move does not fit: joint 3 (joint3): q = 0 m is outside its range [0.05, 0.3] m") in err
    run = sil(tmp_path / "scara", "-n")
    assert run.returncode == 0 and run.stdout.strip().splitlines()[-1].startswith("SIL scara: PASS"), run.stdout
    out = tmp_path / "sim"
    assert main(["simulate", str(robot), "--quiet", "--no-plots", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] is False and summary["scenario"]["q0"] == [0.0, 0.0, 0.175]
    assert "reference: the default motion for scara" in (out / "summary.md").read_text()


def test_a_run_saturated_most_of_the_time_fails_in_simulate_and_in_the_sil(tmp_path):
    """planar2 whose joint 1 has 11.7 N m for the 11.77 N m gravity needs at rest: it sags ~0.11 rad (inside every
    error bound) and stays at its torque limit."""
    text = (ROOT / "hinfgen" / "robot" / "builtin" / "planar2.yaml").read_text()
    robot = write(tmp_path, "sag2.yaml", text.replace("name: planar2", "name: sag2").replace("torque: 60.0",
                                                                                            "torque: 11.7"))
    hold = write(tmp_path, "hold.yaml", "waypoints:\n  - {time: 0.0, q: [0, 0]}\n  - {time: 1.0, q: [0, 0]}\n"
                                        "duration: 3.0\n")
    assert main(["generate", str(robot), "--motion", str(hold), "--out", str(tmp_path / "sag2")]) == 0
    run = sil(tmp_path / "sag2", "-n")
    last = run.stdout.strip().splitlines()[-1]
    assert run.returncode == 1 and last.startswith("SIL sag2: FAIL (saturated in ") and "of 3000 periods" in last
    out = tmp_path / "sim"
    assert main(["simulate", str(robot), "--motion", str(hold), "--quiet", "--no-plots", "--out", str(out)]) == 1
    metrics = json.loads((out / "summary.json").read_text())["laws"]["pid"]["metrics"]
    assert metrics["failure"]["reason"] == "saturated" and metrics["failure"]["joint"] == 1
    assert metrics["diverged_at"] is None and metrics["failure"]["value"] > 0.9
    assert 0.05 < max(metrics["max_abs_e"]) < 0.25


CHECK_RT_MOTION = r"""
#include <stdio.h>
#include "planar2_rt.h"
planar2_real planar2_sil_clock(void) { return 0.0; }
static int failed = 0;
static void check(int ok, const char *what) { if (!ok) { ++failed; printf("FAIL: %s\n", what); } }
int main(void)
{
    static planar2_rt rt;
    planar2_rt_config c;
    planar2_real q[2] = {0.1, 0.2}, u[2];
    int point = 7, joint = 7, k;
    planar2_rt_config_default(&c);
    planar2_rt_init(&rt);
    check(planar2_rt_motion_check(&c, &point, &joint) == 0 && point == -1 && joint == -1, "the motion fits");
    c.q_max[1] = 0.4;  /* waypoint 3 has q2 = 0.5 */
    check(planar2_rt_motion_check(&c, &point, &joint) == -1 && point == 2 && joint == 1, "waypoint 3, joint 2");
    check(planar2_rt_start_motion(&rt, &c) == -1 && !rt.motion_pending, "refused outside the limits");
    c.q_max[1] = 3.14;
    c.e_max[0] = c.e_max[1] = 10.0;  /* the arm stays put below */
    check(planar2_rt_start_motion(&rt, &c) == 0, "started");
    check(planar2_rt_start_motion(&rt, &c) == -1, "refused while pending");
    for (k = 0; k < 1500; ++k) {  /* the arm does not move: measured q stays at the start */
        (void)planar2_rt_step(&rt, &c, q, u);
        if (rt.stopped) break;
    }
    check(!rt.stopped && rt.in_motion && rt.moving, "in the motion");
    check(rt.qr[0] > 0.1 && rt.qr[0] < 0.6, "the reference moves from the start towards waypoint 2");
    planar2_rt_stop(&rt, PLANAR2_RT_STOP_REQUEST, -1);
    check(planar2_rt_start_motion(&rt, &c) == -1, "refused once stopped");
    printf("%d failed\n", failed);
    return failed != 0;
}
"""


def test_the_real_time_step_starts_and_refuses_the_motion(planar_motion):
    tmp, _ = planar_motion
    directory = tmp / "planar2"
    (directory / "check_rt_motion.c").write_text(CHECK_RT_MOTION)
    exe = directory / "check_rt_motion"
    sources = ["check_rt_motion.c", "planar2_rt.c", "planar2_traj.c", "planar2_hinf.c", "planar2_board_sil.c"]
    build = subprocess.run(["gcc", "-std=c89", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1", *sources, "-o",
                            str(exe), "-lm"], capture_output=True, text=True, cwd=directory)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "0 failed", run.stdout


def test_a_diverging_run_is_reported_and_exits_1(tmp_path, capsys):
    """planar2 without torque limits at dt = 12 ms, above Table 2's 5.5 ms zero-order-hold limit: the loop diverges.
    (Table 2's wu given explicitly: the default weights would adapt to the dt.)"""
    out = tmp_path / "out"
    args = ["simulate", "planar2", "--dt", "0.012", "--wu", "0.4", "--no-torque-limits", "--time", "2", "--transition", "1",
            "--quiet", "--no-plots", "--out", str(out)]
    assert main(args) == 2 and "--allow-unstable" in capsys.readouterr().err  # refused at this dt
    assert main(args + ["--allow-unstable"]) == 1  # studied anyway: it diverges
    metrics = json.loads((out / "summary.json").read_text())["laws"]["pid"]["metrics"]
    assert metrics["failure"]["reason"] in ("tracking error", "velocity", "non-finite")
    assert metrics["diverged_at"] is not None and 0 < metrics["diverged_at"] < 2
    assert "diverged at t = " in (out / "summary.md").read_text()
