"""Generated C: compiles as embedded C, behaves (C test program), is deterministic and safe to write."""
from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from support.cbuild import STRICT, compile_c
from hinfgen.codegen import render as codegen
from hinfgen.design.closed_form import particular_design
from hinfgen.design.law import control_torque
from hinfgen.design.pd import pd_design
from hinfgen.dynamics import reference
from hinfgen.check.binding import load_controller
from hinfgen.util.errors import HinfgenError
from hinfgen.robot.robotfile import load_robot
from hinfgen.codegen.spec import ControllerSpec

ROOT = Path(__file__).resolve().parents[2]
CHECK_PROGRAM = ROOT / "tests" / "c" / "check_controller.c"
# gcc -O2 merges sin(x) and cos(x) into glibc's sincos: still libm, and only at the optimiser's choice
LIBM = {"sin", "cos", "sqrt", "fabs", "sinf", "cosf", "sqrtf", "fabsf", "sincos", "sincosf"}


def table2_design(n: int, law: str = "pid"):
    if law == "pd":
        return pd_design(n, 0.5, 1.0, 0.4)
    return particular_design(n, 0.5, 1.0, 3.0, 0.4)


def generate(tmp: Path, name: str, precision: str = "double", law: str = "pid") -> Path:
    robot = load_robot(name)
    spec = ControllerSpec(robot, table2_design(robot.ndof, law), precision=precision)
    return codegen.write(codegen.render(spec), tmp / f"{name}_{precision}_{law}")


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("gen")
    return {(name, prec): generate(tmp, name, prec) for name in ("planar2", "rm10", "puma560")
            for prec in ("double", "float")}


@pytest.mark.parametrize("name", ["planar2", "rm10"])
@pytest.mark.parametrize("precision", ["double", "float"])
def test_compiles_c89_gcc(outputs, tmp_path, name, precision):
    compile_c(outputs[(name, precision)], "gcc", "c89", "-O0", precision, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name,compiler,std,opt,precision", [
    combo for combo in itertools.product(("rm10", "puma560"), ("gcc", "clang"), ("c89", "c99"), ("-O0", "-O2"),
                                         ("double", "float"))])
def test_compile_matrix(outputs, tmp_path, name, compiler, std, opt, precision):
    if shutil.which(compiler) is None:
        pytest.fail(f"{compiler} is not installed (.ci/run installs it)")
    compile_c(outputs[(name, precision)], compiler, std, opt, precision, tmp_path)


@pytest.mark.parametrize("name", ["planar2", "rm10", "puma560"])
@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_check_program(outputs, tmp_path, name, precision):
    directory = outputs[(name, precision)]
    robot = load_robot(name)
    limits = robot.torque_limits
    defines = [f"-DHP={name}", f"-DHPU={name.upper()}"]
    if limits is not None:
        defines += ["-DHAS_LIMITS", f"-DTAU_MAX={{{', '.join(repr(float(t)) for t in limits)}}}"]
    exe = tmp_path / "check"
    sources = [str(CHECK_PROGRAM), str(directory / f"{name}_hinf.c"), str(directory / f"{name}_traj.c")]
    build = subprocess.run(["gcc", "-std=c89", "-O1", *STRICT, *defines, "-I", str(directory), *sources, "-lm",
                            "-o", str(exe)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[:3000]
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout
    assert run.stdout.strip().endswith(" 0 failed") and " passed" in run.stdout


def test_exported_symbols_are_prefixed_and_only_libm_is_undefined(outputs, tmp_path):
    directory = outputs[("rm10", "double")]
    compile_c(directory, "gcc", "c89", "-O2", "double", tmp_path)
    # the embedded code; the SIL harness (host program with main and stdio) is checked in test_targets
    embedded = [tmp_path / f"rm10_{part}.o" for part in ("hinf", "traj", "rt")]
    for obj in embedded:
        table = subprocess.run(["nm", "-P", str(obj)], capture_output=True, text=True, check=True).stdout
        for line in table.splitlines():
            symbol, kind = line.split()[:2]
            if kind in "TDRBC" and kind.isupper():
                assert symbol.startswith("rm10_"), f"{obj.name}: exported symbol {symbol} lacks the prefix"
            if kind == "U":
                assert symbol in LIBM or symbol.startswith("rm10_"), f"{obj.name}: undefined symbol {symbol}"
    hinf = subprocess.run(["nm", "-P", str(tmp_path / "rm10_hinf.o")], capture_output=True, text=True).stdout
    assert {line.split()[0] for line in hinf.splitlines() if line.split()[1] == "U"} <= LIBM
    data = [line for line in hinf.splitlines() if line.split()[1] in "DdBbCc"]
    assert data == [], f"writable globals in the controller: {data}"


def test_control_law_matches_numpy_reference(outputs):
    for name in ("planar2", "rm10", "puma560"):
        robot = load_robot(name)
        design = table2_design(robot.ndof)
        ctrl = load_controller(outputs[(name, "double")])
        rng = np.random.default_rng(3)
        for _ in range(5):
            q, qd, qr, qdr, qddr, ei = rng.uniform(-1.5, 1.5, size=(6, robot.ndof))
            want = control_torque(design, reference.mass_matrix(robot, q), reference.coriolis_matrix(robot, q, qd),
                                        reference.gravity(robot, q), q, qd, qr, qdr, qddr, ei)
            got = ctrl.control_law(q, qd, qr, qdr, qddr, ei)
            assert np.linalg.norm(got - want) <= 1e-12 * max(1.0, np.linalg.norm(want)), name


def _render_with_seed(seed: str, out: Path) -> None:
    script = ("import sys; from hinfgen.codegen import render as codegen; from hinfgen.design.closed_form import particular_design;"
              "from hinfgen.robot.robotfile import load_robot;"
              "from hinfgen.codegen.spec import ControllerSpec; r = load_robot('rm10');"
              "d = particular_design(6, 0.5, 1.0, 3.0, 0.4);"
              "codegen.write(codegen.render(ControllerSpec(r, d, precision='float')), sys.argv[1])")
    env = dict(os.environ, PYTHONHASHSEED=seed)
    subprocess.run([sys.executable, "-c", script, str(out)], check=True, env=env, cwd=ROOT)


def test_byte_identical_under_different_hash_seeds(tmp_path):
    _render_with_seed("1", tmp_path / "a")
    _render_with_seed("4242", tmp_path / "b")
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "b").iterdir())
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_header_states_version_hash_and_no_date(outputs):
    header = (outputs[("rm10", "double")] / "rm10_hinf.h").read_text()
    robot = load_robot("rm10")
    spec = ControllerSpec(robot, table2_design(6))
    assert spec.digest() in header and "hinfgen 0.1.0" in header
    assert "Operation count per rm10_control_law" in header
    for word in ("2026", "2025", "Date", "date:"):
        assert word not in header


def test_float_mode_is_really_float(outputs):
    source = (outputs[("rm10", "float")] / "rm10_hinf.c").read_text()
    header = (outputs[("rm10", "float")] / "rm10_hinf.h").read_text()
    assert "typedef float rm10_real;" in header and "#define RM10_LIT(x) x##f" in header
    assert "double" not in source


def test_refuses_to_overwrite_foreign_directory(tmp_path):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    robot = load_robot("planar2")
    rendered = codegen.render(ControllerSpec(robot, table2_design(2)))
    with pytest.raises(HinfgenError, match="not written by hinfgen generate"):
        codegen.write(rendered, foreign)
    assert (foreign / "notes.txt").read_text() == "keep me" and len(list(foreign.iterdir())) == 1
    out = codegen.write(rendered, tmp_path / "gen")
    codegen.write(rendered, out)  # its own directory may be regenerated
    assert sorted(p.name for p in out.iterdir()) == sorted(rendered.files)


def test_failed_write_leaves_nothing_behind(tmp_path, monkeypatch):
    robot = load_robot("planar2")
    rendered = codegen.render(ControllerSpec(robot, table2_design(2)))
    calls = []
    real_write = Path.write_text

    def failing(self, text, *args, **kwargs):
        calls.append(self)
        if len(calls) == 3:
            raise OSError("disk full")
        return real_write(self, text, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", failing)
    with pytest.raises(HinfgenError, match=r"cannot write .*/new/parents/gen: disk full"):
        codegen.write(rendered, tmp_path / "new" / "parents" / "gen")
    assert list(tmp_path.iterdir()) == []  # no staging directory, and not the parents it created


@pytest.mark.parametrize("out", ["/proc/hinfgen-x", "/proc/hinfgen-x/deeper/gen"])
def test_cli_unwritable_destination_is_a_clear_error(capsys, out):
    from hinfgen.commands.cli import main

    assert main(["generate", "planar2", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"hinfgen generate: error: cannot write {out}: ") and "Traceback" not in err
    assert not [p.name for p in Path("/proc").iterdir() if "hinfgen-x" in p.name]


def test_cli_unusable_cache_is_a_clear_error(capsys, monkeypatch, tmp_path):
    from hinfgen.commands.cli import main

    monkeypatch.setenv("HINFGEN_CACHE", "/proc/hinfgen-cache")
    codegen._environment.cache_clear()  # the template environment keeps its cache directory
    try:
        assert main(["generate", "planar2", "--out", str(tmp_path / "gen")]) == 2
    finally:
        codegen._environment.cache_clear()
    err = capsys.readouterr().err
    assert err.startswith("hinfgen generate: error: /proc/hinfgen-cache") and "Traceback" not in err
    assert not (tmp_path / "gen").exists()


def test_pd_law_has_no_integral_gain(tmp_path):
    directory = generate(tmp_path, "planar2", law="pd")
    ctrl = load_controller(directory)
    q, qd, qr, qdr, qddr = np.full((5, 2), 0.1)
    a = ctrl.control_law(q, qd, qr, qdr, qddr, np.zeros(2))
    b = ctrl.control_law(q, qd, qr, qdr, qddr, np.full(2, 5.0))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


MASSLESS = """\
name: massless
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - {joint: revolute, alpha: 0.0, a: 0.3, d: 0.0, mass: 0.0, com: [0, 0, 0],
     inertia: [[0, 0, 0], [0, 0, 0], [0, 0, 0]]}
"""


@pytest.mark.parametrize("robot_text", [None, MASSLESS])
def test_every_non_finite_input_is_a_fault(tmp_path, robot_text):
    """Normally a non-finite input is caught where it reaches tau; when an input cannot reach tau
    (a massless arm: qdd_r has no effect), the inputs are checked before the law instead."""
    from hinfgen.robot.robotfile import parse_robot

    robot = load_robot("planar2") if robot_text is None else parse_robot(robot_text, "massless.yaml")
    rendered = codegen.render(ControllerSpec(robot, table2_design(robot.ndof)))
    source = rendered.files[f"{robot.name}_hinf.c"]
    assert ("inspected only to name the fault" in source) == (robot_text is None)
    ctrl = load_controller(codegen.write(rendered, tmp_path / robot.name))
    n = robot.ndof
    for which in range(5):
        for bad in (np.nan, np.inf, -np.inf):
            ctrl.reset()
            args = [np.full(n, 0.1) for _ in range(5)]
            assert ctrl.step(*args)[0] == 0
            before = ctrl.ei
            args[which] = args[which].copy()
            args[which][-1] = bad
            code, tau = ctrl.step(*args)
            assert code == 1 and ctrl.fault == 1, (which, bad)
            assert np.all(np.isfinite(tau)) and np.array_equal(ctrl.ei, before)


def test_float_literals_that_underflow_become_zero_and_overflow_is_refused():
    from hinfgen.codegen.cprinter import literal

    assert literal(1e-50, "P_LIT", "float") == "P_LIT(0.0)"
    assert literal(1e-50, "P_LIT", "double") == "P_LIT(1e-50)"
    assert literal(-2.5e-3, "P_LIT", "float") == "(-P_LIT(0.0025))"
    with pytest.raises(ValueError, match="does not fit in a float"):
        literal(1e40, "P_LIT", "float")


@pytest.mark.parametrize("precision,tolerance,limit", [("double", 2.3e-16, 65536.0), ("float", 1.2e-7, 64.0)])
def test_sincos_helper_is_accurate(outputs, tmp_path, precision, tolerance, limit):
    """The generated sin/cos of the joint angles: within about 1 ulp of libm everywhere."""
    directory = outputs[("rm10", precision)]
    exe = tmp_path / "check_sincos"
    flags = [f"-DHP=rm10", '-DSOURCE="rm10_hinf.c"', f"-DTOL={tolerance!r}", f"-DLIMIT={limit!r}"]
    build = subprocess.run(["gcc", "-std=c89", "-O2", *STRICT, "-Wno-unused-function", *flags, "-I", str(directory),
                            str(ROOT / "tests" / "c" / "check_sincos.c"), "-lm", "-o", str(exe)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[:3000]
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout
