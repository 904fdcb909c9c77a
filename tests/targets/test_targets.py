"""The real-time targets: the host SIL program, the real-time step, and the DS1103 application.

The SIL program runs the generated real-time step (the code of the DS1103 interrupt) against the
simulated robot; the DS1103 files compile on the host against the RTLib declarations header.
"""
from __future__ import annotations

import csv
import dataclasses
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from support.cbuild import STRICT
from hinfgen.codegen import render as codegen
from hinfgen.design.closed_form import particular_design
from hinfgen.dynamics import reference
from hinfgen.util.errors import HinfgenError
from hinfgen.robot.robotfile import load_robot
from hinfgen.codegen.spec import ControllerSpec

ROOT = Path(__file__).resolve().parents[2]
LIBM = {"sin", "cos", "sqrt", "fabs", "sinf", "cosf", "sqrtf", "fabsf", "sincos", "sincosf"}
COMMON = {"{p}_hinf.h", "{p}_hinf.c", "{p}_traj.h", "{p}_traj.c", "Makefile", ".hinfgen-manifest",
          "{p}_rt.h", "{p}_rt.c", "{p}_board.h", "{p}_board_sil.h", "{p}_board_sil.c", "{p}_sil_main.c"}
DS1103_ONLY = {"{p}_board_ds1103.c", "{p}_ds1103_main.c", "ds1103_rtlib_decl.h"}
DS1103_FILES = ("{p}_board_ds1103.c", "{p}_ds1103_main.c")


def design(n: int):
    return particular_design(n, 0.5, 1.0, 3.0, 0.4)


def generate(robot, out: Path, target: str = "ds1103", precision: str = "double") -> Path:
    spec = ControllerSpec(robot, design(robot.ndof), precision=precision, target=target)
    return codegen.write(codegen.render(spec), out)


def make(directory: Path, *goals: str, **variables: str) -> subprocess.CompletedProcess:
    extra = [f"{k}={v}" for k, v in variables.items()]
    return subprocess.run(["make", "-s", "-C", str(directory), *goals, *extra], capture_output=True, text=True)


def build_sil(directory: Path, prefix: str) -> Path:
    result = make(directory, f"{prefix}_sil")
    assert result.returncode == 0, result.stderr[-3000:]
    return directory / f"{prefix}_sil"


def run_sil(exe: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=exe.parent, timeout=300)


def summary(stdout: str) -> dict:
    """Per-joint max |e| and final e, the stop line and the verdict of the SIL summary."""
    rows = re.findall(r"^(\d+)\s+(\S+)\s+(\S+)\s+(\S+)$", stdout, re.M)
    return {"e_max": np.array([float(r[1]) for r in rows]), "e_final": np.array([float(r[2]) for r in rows]),
            "stopped": re.search(r"^stopped: (.*)$", stdout, re.M).group(1),
            "verdict": stdout.strip().splitlines()[-1]}


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def rm10_with_joint2_torque(tmp: Path, limit: float, full_scale: float) -> Path:
    """rm10.yaml with joint 2's torque limit and DAC full scale replaced."""
    text = (ROOT / "hinfgen" / "robot" / "builtin" / "rm10.yaml").read_text()
    old_limits = "limits: {position: [-2.27, 1.57], velocity: 2.5, torque: 600.0}"
    old_drive = "drive: {encoder_lines: 4096, gear_ratio: 160.0, torque_full_scale: 800.0}"
    if old_limits not in text or old_drive not in text:
        pytest.fail("rm10.yaml's joint 2 changed: update rm10_with_joint2_torque")
    text = text.replace(old_limits, f"limits: {{position: [-2.27, 1.57], velocity: 2.5, torque: {limit}}}")
    text = text.replace(old_drive, f"drive: {{encoder_lines: 4096, gear_ratio: 160.0, torque_full_scale: {full_scale}}}")
    path = tmp / "rm10.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def planar2_sil(tmp_path_factory):
    directory = generate(load_robot("planar2"), tmp_path_factory.mktemp("p2") / "planar2")
    return build_sil(directory, "planar2")


@pytest.fixture(scope="module")
def rm10_outputs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rm10")
    robot = load_robot("rm10")
    return {prec: generate(robot, tmp / prec, precision=prec) for prec in ("double", "float")}


# ---------------------------------------------------------------- files and determinism

@pytest.mark.parametrize("target", ["host", "ds1103"])
def test_files_per_target(target):
    rendered = codegen.render(ControllerSpec(load_robot("planar2"), design(2), target=target))
    want = COMMON | (DS1103_ONLY if target == "ds1103" else set())
    assert set(rendered.files) == {name.format(p="planar2") for name in want}


def test_render_twice_is_byte_identical():
    spec = ControllerSpec(load_robot("planar2"), design(2), target="ds1103", precision="float")
    assert codegen.render(spec).files == codegen.render(spec).files


def test_byte_identical_under_different_hash_seeds(tmp_path):
    script = ("import sys; from hinfgen.codegen import render as codegen; from hinfgen.design.closed_form import particular_design;"
              "from hinfgen.robot.robotfile import load_robot;"
              "from hinfgen.codegen.spec import ControllerSpec; r = load_robot('planar2');"
              "d = particular_design(2, 0.5, 1.0, 3.0, 0.4);"
              "codegen.write(codegen.render(ControllerSpec(r, d, target='ds1103')), sys.argv[1])")
    for seed in ("3", "9001"):
        subprocess.run([sys.executable, "-c", script, str(tmp_path / seed)], check=True, cwd=ROOT,
                       env=dict(os.environ, PYTHONHASHSEED=seed))
    names = sorted(p.name for p in (tmp_path / "3").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "9001").iterdir())
    for name in names:
        assert (tmp_path / "3" / name).read_bytes() == (tmp_path / "9001" / name).read_bytes(), name


def test_ds1103_refuses_more_joints_than_encoder_channels():
    planar2 = load_robot("planar2")
    robot = dataclasses.replace(planar2, joints=planar2.joints * 4)
    spec = ControllerSpec(robot, design(8), target="ds1103")
    with pytest.raises(HinfgenError, match="6 digital incremental-encoder channels"):
        codegen._realtime_context(spec, "X_LIT")
    codegen._realtime_context(dataclasses.replace(spec, target="host"), "X_LIT")  # the host has no such limit


def test_drive_data_reaches_the_adapters(rm10_outputs):
    robot = load_robot("rm10")
    source = (rm10_outputs["double"] / "rm10_board_ds1103.c").read_text()
    table = re.search(r"rm10_lines_per_unit\[RM10_NDOF\] = \{([^}]*)\}", source).group(1)
    lines = [float(x.strip().strip("()")) for x in table.split(",")]
    want = [j.drive.encoder_lines * j.drive.gear_ratio / (2 * np.pi) for j in robot.joints]
    np.testing.assert_allclose(lines, want, rtol=1e-15)
    rt = (rm10_outputs["double"] / "rm10_rt.c").read_text()
    scales = re.search(r"full_scale\[RM10_NDOF\] = \{([^}]*)\}", rt).group(1)
    assert [float(re.sub(r"RM10_LIT\((.*)\)", r"\1", x.strip())) for x in scales.split(",")] == \
        [j.drive.torque_full_scale for j in robot.joints]
    assert "rm10_channel[RM10_NDOF] = { 1, 2, 3, 4, 5, 6 };" in source
    assert "ds1103_inc_position_read(rm10_channel[i], DS1103_INC_LINE_SUBDIV_4)" in source


# ---------------------------------------------------------------- the DS1103 files

@pytest.mark.parametrize("compiler", ["gcc", "clang"])
@pytest.mark.parametrize("std", ["c89", "c99"])
@pytest.mark.parametrize("precision", ["double", "float"])
def test_ds1103_files_compile_against_the_declarations(rm10_outputs, tmp_path, compiler, std, precision):
    if shutil.which(compiler) is None:
        pytest.fail(f"{compiler} is not installed (.ci/run installs it)")
    directory = rm10_outputs[precision]
    flags = [f"-std={std}", "-O2", *STRICT, "-DHINFGEN_HOST_CHECK"]
    flags += ["-Wdouble-promotion"] if precision == "float" else []
    for name in DS1103_FILES:
        source = directory / name.format(p="rm10")
        result = subprocess.run([compiler, *flags, "-c", str(source), "-o", str(tmp_path / "x.o")],
                                capture_output=True, text=True)
        assert result.returncode == 0, f"{compiler} {' '.join(flags)} {source.name}:\n{result.stderr[:3000]}"


def test_ds1103_files_compile_for_the_powerpc_750(rm10_outputs, tmp_path):
    compiler = "powerpc-linux-gnu-gcc"
    if shutil.which(compiler) is None:
        pytest.fail(f"{compiler} is not installed (.ci/run installs it)")
    for name in DS1103_FILES:
        source = rm10_outputs["double"] / name.format(p="rm10")
        result = subprocess.run([compiler, "-mcpu=750", "-std=c89", "-O2", *STRICT, "-DHINFGEN_HOST_CHECK", "-c",
                                 str(source), "-o", str(tmp_path / "x.o")], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr[:3000]


RTLIB_DOUBLE = ROOT / "tests" / "c" / "ds1103_rtlib_double.c"


@pytest.fixture(scope="module")
def ds1103_program(tmp_path_factory):
    """The generated DS1103 main and board adapter linked against the RTLib test double, for an
    RM-10 whose joint 2 has a 150 N m DAC full scale (holding q = 0 needs 199.6 N m: it clips)."""
    tmp = tmp_path_factory.mktemp("ds1103")
    robot = load_robot(rm10_with_joint2_torque(tmp, 600.0, 150.0))
    directory = generate(robot, tmp / "rm10")
    lines = [j.drive.encoder_lines * j.drive.gear_ratio / (2 * np.pi) for j in robot.joints]
    scale = [j.drive.torque_full_scale for j in robot.joints]
    exe = tmp / "ds1103_run"
    sources = [RTLIB_DOUBLE] + [directory / f"rm10_{n}.c" for n in ("ds1103_main", "board_ds1103", "rt", "hinf",
                                                                     "traj")]
    command = ["gcc", "-std=c89", "-O1", *STRICT, "-DHINFGEN_HOST_CHECK", "-DHP=rm10", "-DHPU=RM10",
               f"-DLINES_PER_UNIT={{{', '.join(repr(x) for x in lines)}}}",
               f"-DFULL_SCALE={{{', '.join(repr(x) for x in scale)}}}", "-I", str(directory),
               *map(str, sources), "-lm", "-o", str(exe)]
    build = subprocess.run(command, capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[:3000]
    return exe


@pytest.mark.parametrize("scenario", ["run", "overrun", "watchdog"])
def test_ds1103_program_runs_against_an_rtlib_double(ds1103_program, scenario):
    """main() and the ISR of the DS1103 application, unchanged, for thousands of periods: encoder
    counts to radians (sign, scale), DAC scaling and clipping, the turnaround variables, the
    operator's move and stop, the overrun stop and the watchdog (tests/c/ds1103_rtlib_double.c)."""
    run = subprocess.run([str(ds1103_program)], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, HINFGEN_DS1103_SCENARIO=scenario))
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    last = run.stdout.strip().splitlines()[-1]
    assert last.endswith(" passed, 0 failed") and int(last.split()[0]) > (3000 if scenario == "run" else 300), last


def test_make_ds1103_check(rm10_outputs):
    result = make(rm10_outputs["double"], "ds1103-check")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "compile against the RTLib declarations" in result.stdout


def test_ds1103_files_refuse_a_plain_host_build(rm10_outputs, tmp_path):
    for name in (*DS1103_FILES, "ds1103_rtlib_decl.h"):
        source = rm10_outputs["double"] / name.format(p="rm10")
        result = subprocess.run(["gcc", "-std=c89", "-x", "c", "-c", str(source), "-o", str(tmp_path / "x.o")],
                                capture_output=True, text=True)
        assert result.returncode != 0 and "#error" in result.stderr, name


def _symbols(obj: Path) -> list[tuple[str, str]]:
    table = subprocess.run(["nm", "-P", str(obj)], capture_output=True, text=True, check=True).stdout
    return [tuple(line.split()[:2]) for line in table.splitlines()]


def test_controldesk_globals_only_in_the_target_file(rm10_outputs, tmp_path):
    directory = rm10_outputs["double"]
    objects = {}
    for name in ("rm10_ds1103_main.c", "rm10_board_ds1103.c", "rm10_rt.c", "rm10_board_sil.c"):
        objects[name] = tmp_path / (name + ".o")
        subprocess.run(["gcc", "-std=c89", "-O2", *STRICT, "-DHINFGEN_HOST_CHECK", "-c", str(directory / name),
                        "-o", str(objects[name])], check=True)
    main = dict(_symbols(objects["rm10_ds1103_main.c"]))
    for name in ("rm10_vel_alpha", "rm10_e_max", "rm10_turnaround_limit", "rm10_move_qf", "rm10_move_request",
                 "rm10_stop_request", "rm10_q", "rm10_qd", "rm10_e", "rm10_ei", "rm10_tau", "rm10_turnaround",
                 "rm10_turnaround_max", "rm10_fault", "rm10_stop_reason", "rm10_stopped",
                 "rm10_saturated_count", "rm10_watchdog_tripped"):
        assert main.get(name) in ("B", "D", "C"), f"{name} is not a writable global of the DS1103 main"
    for name in ("rm10_gain_ka", "rm10_gain_kv", "rm10_gain_ku"):
        assert main.get(name) == "R", name
    for symbol, kind in main.items():
        if kind.isupper() and kind != "U":
            assert symbol.startswith("rm10_") or symbol == "main", symbol
    assert not [s for s, kind in _symbols(objects["rm10_rt.c"]) if kind in "BbDdCc"], "globals in the rt step"
    for name in ("rm10_rt.c", "rm10_board_sil.c"):
        for symbol, kind in _symbols(objects[name]):
            if kind == "U":
                assert symbol in LIBM or symbol.startswith("rm10_"), f"{name}: undefined symbol {symbol}"
            elif kind.isupper():
                assert symbol.startswith("rm10_"), f"{name}: exported symbol {symbol} lacks the prefix"
    design_ku = np.asarray(design(6).ku).reshape(-1)
    text = (directory / "rm10_ds1103_main.c").read_text()
    body = text[text.index("rm10_gain_ku[RM10_NDOF * RM10_NX] = {"):]
    values = re.findall(r"RM10_LIT\(([^)]*)\)", body[:body.index("};")])
    np.testing.assert_array_equal([float(v) for v in values], design_ku)


# ---------------------------------------------------------------- the real-time step, unit by unit

RT_CHECK = r"""
#include <stdio.h>
#include "planar2_rt.h"
#include "planar2_board.h"
/* a board that is never called: the checks drive planar2_rt_step directly */
int planar2_board_init(void) { return 0; }
void planar2_board_read_positions(planar2_real q[]) { q[0] = q[1] = 0.0; }
void planar2_board_write_torques(const planar2_real u[]) { (void)u; }
void planar2_board_stop(void) { }
void planar2_board_tic(void) { }
planar2_real planar2_board_time(void) { return 0.0; }
int planar2_board_watchdog(planar2_real t) { (void)t; return 0; }
static int failed = 0;
static void check(int ok, const char *what) { if (!ok) { ++failed; printf("FAIL: %s\n", what); } }
int main(void)
{
    static planar2_rt rt;
    planar2_rt_config c;
    planar2_real q[2], u[2], qf[2], qd = 0.0, v = 0.5, a;
    int k, r;
    planar2_rt_config_default(&c);
    a = c.vel_alpha[0];
    planar2_rt_init(&rt);
    /* velocity estimate on a ramp: qd_k = qd_{k-1} + alpha ((q_k - q_{k-1}) / DT - qd_{k-1}) */
    for (k = 0; k < 50; ++k) {
        q[0] = v * PLANAR2_DT * (planar2_real)k;
        q[1] = 0.0;
        r = planar2_rt_step(&rt, &c, q, u);
        check(r == PLANAR2_RT_STOP_NONE, "ramp: no stop");
        if (k > 0) {
            qd += a * (v - qd);
        }
        check(rt.qd[0] - qd < 1e-12 && qd - rt.qd[0] < 1e-12, "velocity estimate recurrence");
    }
    check(rt.qd[0] > 0.499 && rt.qd[0] < 0.501, "velocity estimate converges to the ramp slope");
    /* moves: accepted once, refused while pending or moving, or with a bad target */
    qf[0] = 0.1; qf[1] = -0.1;
    check(planar2_rt_move(&rt, &c, qf, 0.0) == -1, "move with T = 0 is refused");
    qf[0] = 10.0;
    check(planar2_rt_move(&rt, &c, qf, 1.0) == -1, "move outside the position limits is refused");
    qf[0] = 0.1;
    check(planar2_rt_move(&rt, &c, qf, 1.0) == 0, "move accepted");
    check(planar2_rt_move(&rt, &c, qf, 1.0) == -1, "second move while pending refused");
    q[0] = rt.q[0];
    (void)planar2_rt_step(&rt, &c, q, u);
    check(rt.moving == 1 && rt.qr[0] == 0.0, "move starts from the resting reference (the first posture)");
    check(planar2_rt_move(&rt, &c, qf, 1.0) == -1, "move while moving refused");
    /* a position outside the limits stops, with zero command, latched */
    q[0] = c.q_max[0] + 0.01;
    r = planar2_rt_step(&rt, &c, q, u);
    check(r == PLANAR2_RT_STOP_POSITION && rt.stop_joint == 0 && rt.stopped, "position limit stops joint 1");
    check(u[0] == 0.0 && u[1] == 0.0 && rt.tau[0] == 0.0, "zero torque after the stop");
    q[0] = 0.0;
    r = planar2_rt_step(&rt, &c, q, u);
    check(r == PLANAR2_RT_STOP_POSITION && u[0] == 0.0 && u[1] == 0.0, "stop is latched");
    check(planar2_rt_move(&rt, &c, qf, 1.0) == -1, "no move once stopped");
    /* tracking-error limit */
    planar2_rt_init(&rt);
    q[0] = 0.0; q[1] = 0.0;
    (void)planar2_rt_step(&rt, &c, q, u);
    c.e_max[1] = 1e-4;
    q[1] = 2e-4;
    r = planar2_rt_step(&rt, &c, q, u);
    check(r == PLANAR2_RT_STOP_TRACKING && rt.stop_joint == 1, "tracking-error limit stops joint 2");
    /* velocity limit */
    planar2_rt_config_default(&c);
    planar2_rt_init(&rt);
    q[0] = 0.0; q[1] = 0.0;
    (void)planar2_rt_step(&rt, &c, q, u);
    q[0] = 2.0 * c.qd_max[0] * PLANAR2_DT / c.vel_alpha[0];
    r = planar2_rt_step(&rt, &c, q, u);
    check(r == PLANAR2_RT_STOP_VELOCITY && rt.stop_joint == 0, "velocity limit stops joint 1");
    /* DAC scaling: u = tau / full scale */
    planar2_rt_init(&rt);
    q[0] = 0.0; q[1] = 0.0;
    (void)planar2_rt_step(&rt, &c, q, u);
    check(u[0] == rt.tau[0] / c.full_scale[0] && u[1] == rt.tau[1] / c.full_scale[1], "u = tau / full scale");
    check(rt.tau[0] != 0.0, "gravity needs torque at q = 0");
    printf("%d failed\n", failed);
    return failed != 0;
}
"""


def test_rt_step_behaviour(tmp_path):
    directory = generate(load_robot("planar2"), tmp_path / "planar2", target="host")
    (tmp_path / "check.c").write_text(RT_CHECK)
    exe = tmp_path / "check"
    sources = [str(tmp_path / "check.c")] + [str(directory / f"planar2_{n}.c") for n in ("rt", "hinf", "traj")]
    build = subprocess.run(["gcc", "-std=c89", "-O1", *STRICT, "-I", str(directory), *sources, "-lm", "-o",
                            str(exe)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[:3000]
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip().endswith("0 failed"), run.stdout


# ---------------------------------------------------------------- the SIL program

def test_sil_planar2_tracks_the_paper_trajectory(planar2_sil):
    run = run_sil(planar2_sil, "-o", "track.csv")
    assert run.returncode == 0, run.stdout + run.stderr
    s = summary(run.stdout)
    assert s["verdict"].startswith("SIL planar2: PASS") and s["stopped"] == "no"
    assert np.all(s["e_max"] < 1e-3) and np.all(np.abs(s["e_final"]) < 5e-4), run.stdout
    # the overrun stop runs on simulated time, in which a period takes none: no host load can stop it
    assert "turnaround (simulated time): max 0 us, mean 0 us; limit 900 us" in run.stdout
    rows = read_csv(planar2_sil.parent / "track.csv")
    assert len(rows) == 5300 and rows[0]["t"] == 0.0 and rows[-1]["t"] == pytest.approx(5.299)
    assert rows[-1]["qr1"] == pytest.approx(0.6) and rows[-1]["qr2"] == pytest.approx(-0.3)
    assert rows[-1]["q1"] == pytest.approx(0.6, abs=1e-3) and rows[-1]["q2"] == pytest.approx(-0.3, abs=1e-3)
    assert max(r["stopped"] for r in rows) == 0.0


def test_sil_ideal_io_is_more_accurate_than_quantised(planar2_sil):
    ideal = summary(run_sil(planar2_sil, "-n", "-x").stdout)
    quantised = summary(run_sil(planar2_sil, "-n").stdout)
    assert np.all(ideal["e_max"] < 1e-4) and np.all(ideal["e_max"] < quantised["e_max"])


def test_sil_integral_action_rejects_a_constant_disturbance(planar2_sil):
    run = run_sil(planar2_sil, "-n", "-d", "0.1", "-t", "30", "-e", "0.3", "-f", "2e-3")
    s = summary(run.stdout)
    assert run.returncode == 0, run.stdout
    assert np.all(s["e_max"] > 1e-2), "the disturbance should show"  # 6 and 3 N m with the paper's soft gains
    assert np.all(np.abs(s["e_final"]) < 2e-3)


def test_sil_controller_fault_stops_with_zero_torque(planar2_sil):
    run = run_sil(planar2_sil, "-F", "1000", "-o", "fault.csv")
    assert run.returncode == 1, run.stdout
    s = summary(run.stdout)
    assert s["stopped"].startswith("controller fault (controller fault 1) at t = 1.000000")
    assert s["verdict"] == "SIL planar2: FAIL (stopped: controller fault)"
    rows = read_csv(planar2_sil.parent / "fault.csv")
    before, after = rows[999], rows[1000:]
    assert before["stopped"] == 0.0 and before["tau1"] != 0.0
    assert all(r["stopped"] == 1.0 and r["tau1"] == 0.0 and r["tau2"] == 0.0 for r in after)


@pytest.mark.parametrize("clock", ["sim", "host"])
def test_sil_overrun_stops_with_zero_torque(planar2_sil, clock):
    """An injected delay (period 2000 takes 2 DT) stops the run at that period, on either clock."""
    run = run_sil(planar2_sil, "-O", "2000", "-c", clock, "-t", "2.5", "-o", f"overrun-{clock}.csv")
    assert run.returncode == 1, run.stdout
    label = "host CPU time" if clock == "host" else "simulated time"
    assert re.search(rf"^turnaround \({label}\): max ", run.stdout, re.M), run.stdout
    if clock == "sim":
        assert "turnaround (simulated time): max 2e+03 us" in run.stdout  # on the host clock an earlier period of a loaded machine may overrun first
        assert summary(run.stdout)["stopped"] == "overrun at t = 2.001000 s"  # after the step of period 2000
        rows = read_csv(planar2_sil.parent / f"overrun-{clock}.csv")
        assert all(r["stopped"] == 0.0 for r in rows[:2000]) and rows[1999]["tau1"] != 0.0
        assert all(r["stopped"] == 1.0 and r["tau1"] == 0.0 and r["tau2"] == 0.0 for r in rows[2000:])
    else:
        assert summary(run.stdout)["stopped"].startswith("overrun at t = ")


def test_sil_clock_option(planar2_sil):
    assert run_sil(planar2_sil, "-c", "wall").returncode == 2
    assert "-c sim|host" in run_sil(planar2_sil, "-h").stdout


def test_sil_exit_status_reports_a_failed_bound_and_bad_options(planar2_sil):
    run = run_sil(planar2_sil, "-n", "-e", "1e-9")
    assert run.returncode == 1 and "FAIL (tracking bound" in run.stdout
    assert run_sil(planar2_sil, "-t", "abc").returncode == 2
    assert run_sil(planar2_sil, "-q").returncode == 2
    assert run_sil(planar2_sil, "-h").returncode == 0


def test_make_sil_runs_the_program(planar2_sil):
    result = make(planar2_sil.parent, "sil", SIL_ARGS="-n -t 1")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "SIL planar2: PASS" in result.stdout


@pytest.mark.parametrize("precision", ["float"])
def test_sil_float_build_tracks(tmp_path, precision):
    directory = generate(load_robot("planar2"), tmp_path / "p2f", target="host", precision=precision)
    exe = build_sil(directory, "planar2")
    run = run_sil(exe, "-n")
    assert run.returncode == 0, run.stdout
    assert np.all(summary(run.stdout)["e_max"] < 1e-3)


@pytest.mark.slow
def test_sil_rm10_with_joint2_torque_for_the_paper_posture(tmp_path):
    """The six-axis arm, with joint 2 able to hold the paper's start posture (see the next test)."""
    robot = load_robot(rm10_with_joint2_torque(tmp_path, 1500.0, 2000.0))
    exe = build_sil(generate(robot, tmp_path / "rm10"), "rm10")
    run = run_sil(exe, "-n")
    assert run.returncode == 0, run.stdout
    s = summary(run.stdout)
    assert len(s["e_max"]) == 6 and np.all(s["e_max"] < 1e-3) and np.all(np.abs(s["e_final"]) < 5e-4), run.stdout
    assert s["stopped"] == "no" and "turnaround (simulated time): max 0 us" in run.stdout


@pytest.mark.slow
def test_sil_rm10_builtin_paper_experiment(tmp_path):
    """The built-in rm10 holds q = 0 within its torque limits, so the paper's experiment passes."""
    robot = load_robot("rm10")
    assert np.all(np.abs(reference.gravity(robot, np.zeros(6))) <= robot.torque_limits)  # the scenario
    exe = build_sil(generate(robot, tmp_path / "rm10"), "rm10")
    run = run_sil(exe, "-n")
    assert run.returncode == 0 and "SIL rm10: PASS" in run.stdout, run.stdout
    assert summary(run.stdout)["stopped"] == "no" and "cannot hold itself" not in run.stdout


@pytest.mark.slow
def test_sil_rm10_too_weak_to_hold_itself_stops_safely(tmp_path):
    """Joint 2 limited to 150 N m, below the 199.6 N m that q = 0 needs: the SIL says so and stops
    with zero torque instead of tracking."""
    robot = load_robot(rm10_with_joint2_torque(tmp_path, 150.0, 200.0))
    assert np.abs(reference.gravity(robot, np.zeros(6)))[1] > 150.0  # the scenario
    exe = build_sil(generate(robot, tmp_path / "rm10"), "rm10")
    run = run_sil(exe, "-o", "rm10.csv")
    assert "warning: joint 2 needs 199.56" in run.stdout and "cannot hold itself" in run.stdout, run.stdout
    s = summary(run.stdout)
    assert run.returncode == 1 and s["stopped"] != "no" and "SIL rm10: FAIL (stopped:" in run.stdout, run.stdout
    rows = read_csv(tmp_path / "rm10" / "rm10.csv")
    stopped = [r for r in rows if r["stopped"] == 1.0]
    assert stopped and all(r[f"tau{i}"] == 0.0 for r in stopped for i in range(1, 7))
