"""Generated C vs the independent NumPy reference (hinfgen.check.verify, hinfgen.check.stepref, ``hinfgen verify``).

Every comparison is ``‖got − ref‖₂ / max(1, ‖ref‖₂)`` per sample, worst sample against
``TOLERANCE`` (1e-13 double, 1e-5 float, a few times the README's figures); step return
codes and saturated counts must agree exactly.
"""
from __future__ import annotations

import dataclasses
import json
import math
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from hinfgen.design.closed_form import particular_design, particular_matrices
from hinfgen.design.general import general_design
from hinfgen.design.law import law_matrices
from hinfgen.design.pd import pd_design
from hinfgen.dynamics import reference
from hinfgen.check import stepref
from hinfgen.check import compare as compare_module
from hinfgen.check.compare import Report, relative_errors
from hinfgen.check.outputs import decode_results, encode_vectors
from hinfgen.check.testvectors import make_vectors
from hinfgen.check.verify import verify_controller
from hinfgen.commands.cli import main
from hinfgen.robot.robotfile import load_robot, parse_robot

from support.robot_strategies import robots

BUILTINS = ("planar2", "rm10", "puma560", "rm10_diagonal")
QUANTITIES = ("M", "C", "G", "control_law", "step tau", "step ei", "step code")
FAST_FLAGS = ("-O1", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


def table2(robot, law: str = "pid"):
    if law == "pd":
        return pd_design(robot.ndof, 0.5, 1.0, 0.4)
    return particular_design(robot.ndof, 0.5, 1.0, 3.0, 0.4)


def with_torque_limits(robot, limits):
    joints = [dataclasses.replace(j, limits=dataclasses.replace(j.limits, torque=float(t)))
              for j, t in zip(robot.joints, limits)]
    return dataclasses.replace(robot, joints=tuple(joints))


def assert_passed(report: Report) -> None:
    assert report.passed, report.table()
    builds = {r.build for r in report.rows}
    for build in builds:
        assert {r.quantity for r in report.rows if r.build == build and r.against == "reference"} >= set(QUANTITIES)


# --------------------------------------------------------------------------- the error measure

def test_relative_error_is_the_stated_norm():
    ref = np.array([[3.0, 4.0], [0.1, 0.0], [np.nan, 1.0], [np.inf, 1.0]])
    got = np.array([[3.0, 4.5], [0.1, 0.2], [np.nan, 1.0], [1.0, 1.0]])
    err = relative_errors(got, ref)
    np.testing.assert_allclose(err[:2], [0.5 / 5.0, 0.2 / 1.0])  # ‖Δ‖₂ / max(1, ‖ref‖₂)
    assert err[2] == 0.0 and err[3] == np.inf  # identical NaNs agree; a lost infinity does not
    matrices = relative_errors(np.ones((1, 2, 2)) * 2, np.ones((1, 2, 2)))
    assert matrices[0] == pytest.approx(2.0 / 2.0)  # Frobenius


def test_vectors_are_reproducible_and_representable_in_float():
    robot = load_robot("rm10")
    a, b = make_vectors(robot, 20, 150, seed=7), make_vectors(robot, 20, 150, seed=7)
    c = make_vectors(robot, 20, 150, seed=8)
    for field in ("q", "qd", "qr", "qdr", "qddr", "ei"):
        x = getattr(a.states, field)
        assert np.array_equal(x, getattr(b.states, field)) and not np.array_equal(x, getattr(c.states, field))
        assert np.array_equal(x, x.astype(np.float32).astype(np.float64))
    low = np.array([j.limits.position[0] for j in robot.joints])
    high = np.array([j.limits.position[1] for j in robot.joints])
    assert np.all(a.states.q >= low - 1e-6) and np.all(a.states.q <= high + 1e-6)
    assert np.isnan(a.steps.qd[150 - 1, 0]) and np.isfinite(a.steps.qd[:148]).all()


def test_driver_protocol_round_trip():
    vectors = make_vectors(load_robot("planar2"), 3, 120, seed=1)
    text = encode_vectors(vectors)
    lines = text.splitlines()
    assert lines[0] == "hinfgen-vectors 1 2 3 120" and len(lines) == 1 + 3 + 120
    assert "nan" in lines[1 + 3 + 119] and "nan" not in text.replace(lines[1 + 3 + 119], "")
    numbers = np.array([float(x) for x in lines[1].split()])
    assert np.array_equal(numbers[:2], vectors.states.q[0])
    n = 2
    out = ["hinfgen-results 1 2 1 1", "S " + " ".join(str(float(i)) for i in range(2 * n * n + 2 * n)),
           "T 2 1 " + " ".join(["nan", "-inf", "1.5", "0.25"])]
    decoded = decode_results("\n".join(out) + "\n", n, 1, 1)
    assert decoded.M[0].tolist() == [[0, 1], [2, 3]] and decoded.law[0].tolist() == [10, 11]
    assert decoded.code.tolist() == [2] and decoded.saturated.tolist() == [1]
    assert np.isnan(decoded.tau[0, 0]) and decoded.tau[0, 1] == -np.inf and decoded.ei[0].tolist() == [1.5, 0.25]


# --------------------------------------------------------------------------- the step rule reference

def test_step_reference_rule_by_hand():
    """stepref against the rule of hinf.c.j2 worked out by hand on planar2 (limits 60, 30 N m)."""
    robot = load_robot("planar2")
    design = table2(robot)
    ref = stepref.StepReference(robot, design, dt=0.01)
    limits = robot.torque_limits
    q, qr, z = np.array([0.3, -0.2]), np.array([0.1, 0.1]), np.zeros(2)
    code, tau = ref.step(q, z, qr, z, z)
    law = stepref.reference_law(robot, design, q, z, qr, z, z, np.zeros(2))
    assert code == 0 and np.allclose(tau, np.clip(law, -limits, limits))
    assert np.array_equal(ref.ei, 0.01 * (q - qr)) and np.array_equal(ref.q_safe, q)
    # a huge desired acceleration saturates both joints; the integral moves only where integrating
    # does not push the torque further into the limit (held: clamped high with q < qr, or low with q > qr)
    qddr = np.array([1e4, 1e4])
    before = ref.ei.copy()
    code, tau = ref.step(q, z, qr, z, qddr)
    assert code == 0 and np.array_equal(tau, limits) and ref.saturated == 2
    held = np.array([False, True])  # joint 0: q > qr, integrating lowers tau; joint 1: q < qr, it would raise it
    assert np.array_equal(ref.held, held)
    assert np.array_equal(ref.ei, np.where(held, before, before + 0.01 * (q - qr)))
    # a non-finite input latches FAULT_INPUT: safe torque = G(q_safe) saturated, integral untouched
    good_ei, good_q = ref.ei.copy(), ref.q_safe.copy()
    code, tau = ref.step(np.array([np.nan, 0.0]), z, qr, z, z)
    assert code == stepref.FAULT_INPUT
    np.testing.assert_array_equal(tau, np.clip(reference.gravity(robot, good_q), -limits, limits))
    code, _ = ref.step(q, z, qr, z, z)  # latched, even with good inputs
    assert code == stepref.FAULT_INPUT and np.array_equal(ref.ei, good_ei)
    ref.reset()
    code, tau = ref.step(q, z, np.array([np.inf, 0.0]), z, z)
    assert code == stepref.FAULT_INPUT and np.array_equal(tau, z)  # no good step yet: zero torque
    ref.reset()
    code, tau = ref.step(np.array([1.7e308, 0.0]), z, np.array([-1.7e308, 0.0]), z, z)  # e overflows
    assert code == stepref.FAULT_RESULT and np.array_equal(tau, z) and np.array_equal(ref.ei, z)


def test_step_reference_uses_only_the_numpy_path():
    import ast
    import inspect
    tree = ast.parse(inspect.getsource(stepref))
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            imported |= {f"{'.' * node.level}{node.module or ''}:{alias.name}" for alias in node.names}
        elif isinstance(node, ast.Import):
            imported |= {alias.name for alias in node.names}
    assert imported == {"__future__:annotations", "numpy", "..dynamics:reference", "..design.law:control_torque",
                        "..design.law:gain_matrices", "..robot.model:Robot"}, imported


# --------------------------------------------------------------------------- built-in models

@pytest.fixture(scope="module")
def planar2_report():
    robot = load_robot("planar2")
    return verify_controller(robot, table2(robot), states=100, steps=1000, precision="float", jobs=2)


def test_planar2_double_and_float(planar2_report):
    report = planar2_report
    assert_passed(report)
    for quantity in QUANTITIES[:-1]:
        assert report.worst(quantity, "double x86-64") <= 1e-13, quantity
        assert report.worst(quantity, "float x86-64") <= 1e-5, quantity
    loss = [r for r in report.rows if r.against == "double build"]
    assert {r.quantity for r in loss} == set(QUANTITIES) and all(r.build == "float x86-64" for r in loss)
    # float really loses something, and double really is near machine precision
    assert 1e-9 < report.worst("control_law", "float x86-64", "double build") < 1e-5
    assert report.worst("control_law", "double x86-64") < 1e-13
    # the sequence exercised saturation, the conditional integration and the latched fault
    seq = report.sequence
    assert seq["saturated_steps"] > 50 and seq["held_joint_steps"] > 10
    assert seq["first_fault"] == 990 and seq["first_fault_code"] == stepref.FAULT_INPUT and seq["fault_steps"] == 10


def test_rm10_double():
    robot = load_robot("rm10")
    report = verify_controller(robot, table2(robot), states=30, steps=150, jobs=2)
    assert_passed(report)
    assert report.sequence["saturated_steps"] > 0 and report.sequence["held_joint_steps"] > 0


def test_constants_with_12_digits_fail(monkeypatch):
    """The double tolerance notices constants printed with 12 significant digits instead of 17."""
    from hinfgen.codegen import cprinter

    robot = load_robot("rm10")
    monkeypatch.setattr(cprinter, "repr", lambda value: format(value, ".12g"), raising=False)
    with tempfile.TemporaryDirectory() as cache, pytest.MonkeyPatch.context() as mp:
        mp.setenv("HINFGEN_CACHE", cache)
        report = verify_controller(robot, table2(robot), states=30, steps=150, jobs=1, flags=FAST_FLAGS)
    assert not report.passed
    failed = {r.quantity for r in report.failures()}
    assert {"M", "G", "control_law"} <= failed, report.table()
    assert max(report.worst(q, "double x86-64") for q in ("M", "G", "control_law")) < 1e-10  # 1e-10 passed them


def test_float_constants_with_5_digits_fail(monkeypatch):
    """The float tolerance (1e-5, README) notices constants printed with 5 significant digits
    instead of 17: the float build's errors against the reference grow from about 2e-7 to 3e-5–8e-5
    (measured), which a tolerance 1000× looser would let through."""
    from hinfgen.codegen import cprinter

    robot = load_robot("rm10")
    monkeypatch.setattr(cprinter, "repr", lambda value: format(value, ".5g"), raising=False)
    with tempfile.TemporaryDirectory() as cache, pytest.MonkeyPatch.context() as mp:
        mp.setenv("HINFGEN_CACHE", cache)
        report = verify_controller(robot, table2(robot), states=30, steps=150, jobs=1, flags=FAST_FLAGS,
                                   precision="float")
    failed = {r.quantity for r in report.failures() if r.build == "float x86-64" and r.against == "reference"}
    assert {"M", "G", "control_law"} <= failed, report.table()
    assert max(report.worst(q, "float x86-64") for q in ("M", "G", "control_law")) < 1e-3  # 1e-2 passed them


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_models_full(name):
    robot = load_robot(name)
    report = verify_controller(robot, table2(robot), states=1000, steps=1000, precision="float", jobs=2,
                                      sizes=True)
    print(report.table())
    assert_passed(report)
    assert report.sequence["saturated_steps"] > 0


@pytest.mark.slow
def test_pd_law():
    robot = load_robot("puma560")
    report = verify_controller(robot, table2(robot, "pd"), states=200, steps=1000, precision="float", jobs=2)
    assert_passed(report)


# --------------------------------------------------------------------------- random robots

PRISMATIC = """
name: slide_arm
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - {joint: revolute, alpha: 1.5707963267948966, a: 0.1, d: 0.3, mass: 4.0, com: [0.0, -0.1, 0.0],
     inertia: [[0.05, 0, 0], [0, 0.04, 0], [0, 0, 0.05]]}
  - {joint: prismatic, alpha: 0.0, a: 0.2, d: 0.2, theta: 0.3, mass: 2.0, com: [-0.1, 0.0, -0.3],
     inertia: [[0.02, 0, 0], [0, 0.02, 0], [0, 0, 0.01]]}
"""


def test_prismatic_joint():
    """A revolute-prismatic arm: every built-in model is all-revolute, so this is the fixed witness
    for prismatic joints (random robots below cover the rest)."""
    robot = parse_robot(PRISMATIC, "<slide_arm>")
    report = verify_controller(robot, table2(robot), states=30, steps=150, jobs=1, flags=FAST_FLAGS)
    assert_passed(report)


limits_strategy = st.one_of(st.none(), st.lists(st.floats(1.0, 200.0), min_size=7, max_size=7))

#: Random robots (links up to 1 m, prismatic joints, up to 7 joints, any DH angles, masses and
#: inertias over decades) round more than the built-in models whose figures the README states:
#: up to 2.7e-12 was measured in double (C of a 6-joint, mostly prismatic arm at -O2), so they are
#: held at 1e-10 in double (a bound for arms no one has looked at, not a measured figure); float
#: stays at 1e-5.
RANDOM_TOLERANCE = {"double": 1e-10, "float": 1e-5}


def assert_within(report: Report, tolerance: dict[str, float]) -> None:
    """Every row within ``tolerance`` of its build's precision; step codes exactly equal."""
    for r in report.rows:
        limit = 0.0 if r.quantity == "step code" else tolerance[r.build.split()[0]]
        assert r.worst <= limit, report.table()
    assert {r.quantity for r in report.rows if r.against == "reference"} == set(QUANTITIES)


def _check_random(robot, limits, precision, states, steps, flags):
    if limits is not None:
        robot = with_torque_limits(robot, limits[:robot.ndof])
    with tempfile.TemporaryDirectory() as cache, pytest.MonkeyPatch.context() as mp:
        mp.setenv("HINFGEN_CACHE", cache)  # one-off robots: do not fill the user's build cache
        report = verify_controller(robot, table2(robot), states=states, steps=steps, precision=precision,
                                          flags=flags, jobs=1)
    assert_within(report, RANDOM_TOLERANCE)


# Every example compiles a controller (1-10 s), so these do not shrink: the failing robot and the
# report table are printed as found.
NO_SHRINK = [Phase.explicit, Phase.reuse, Phase.generate]
SLOW_HEALTH = [HealthCheck.too_slow, HealthCheck.data_too_large]


@settings(max_examples=4, deadline=None, phases=NO_SHRINK, suppress_health_check=SLOW_HEALTH)
@given(robot=robots(1, 3), limits=limits_strategy)
def test_random_robots(robot, limits):
    _check_random(robot, limits, "double", 15, 120, FAST_FLAGS)


@pytest.mark.slow
@settings(max_examples=12, deadline=None, phases=NO_SHRINK, suppress_health_check=SLOW_HEALTH)
@given(robot=robots(1, 7), limits=limits_strategy)
def test_random_robots_float_and_double(robot, limits):
    _check_random(robot, limits, "float", 40, 300, FAST_FLAGS)


@pytest.mark.slow
@settings(max_examples=6, deadline=None, phases=NO_SHRINK, suppress_health_check=SLOW_HEALTH)
@given(robot=robots(5, 7, joint_kinds=("prismatic", "revolute")), limits=limits_strategy)
def test_random_robots_at_O2(robot, limits):
    _check_random(robot, limits, "double", 30, 200, ("-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"))


# --------------------------------------------------------------------------- the command

def test_cli_table_and_json(capsys, tmp_path):
    assert main(["verify", "planar2", "--states", "20", "--steps", "120", "--seed", "3", "--jobs", "1"]) == 0
    text = capsys.readouterr().out
    assert "quantity" in text and "worst" in text and "tolerance" in text and "FAIL" not in text
    assert "max(1, ||ref||_2)" in text and "control_law" in text
    out = tmp_path / "keep"
    assert main(["verify", "planar2", "--states", "10", "--steps", "20", "--json", "--precision", "float",
                 "--out", str(out), "--sizes", "--jobs", "1"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["passed"] and data["states"] == 10 and data["steps"] == 20 and data["precision"] == "float"
    assert {r["quantity"] for r in data["rows"]} == set(QUANTITIES)
    assert data["sizes"]["double x86-64"]["functions"]["planar2_step"] > 0
    assert (out / "planar2_double" / "planar2_hinf.c").is_file() and (out / "planar2_float").is_dir()


def test_cli_exits_nonzero_on_a_failed_check(capsys, monkeypatch):
    monkeypatch.setitem(compare_module.TOLERANCE, "double", 0.0)  # nothing but bitwise equality passes
    assert main(["verify", "planar2", "--states", "5", "--steps", "10", "--jobs", "1"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_cli_tolerance_option_sets_the_bound_against_the_reference(capsys):
    """--tolerance replaces the default bound: a bound below any rounding fails, the tolerance is reported."""
    args = ["verify", "planar2", "--states", "5", "--steps", "10", "--jobs", "1", "--json"]
    assert main(args + ["--tolerance", "1e-300"]) == 1
    rows = json.loads(capsys.readouterr().out)["rows"]
    numeric = [r for r in rows if r["against"] == "reference" and r["quantity"] != "step code"]
    assert {r["tolerance"] for r in numeric} == {1e-300} and not any(r["passed"] for r in numeric if r["worst"] > 0)
    assert main(args + ["--tolerance", "1e-11"]) == 0
    capsys.readouterr()
    assert main(args + ["--tolerance", "0"]) == 2
    assert "tolerance must be a relative error in (0, 1)" in capsys.readouterr().err


@pytest.mark.parametrize("option,value", [("--states", "0"), ("--states", "-1"), ("--steps", "0"),
                                          ("--jobs", "0")])
def test_cli_refuses_counts_below_one(capsys, option, value):
    """A count < 1 would compare nothing (``--states 0`` used to print "3 of 3 checks passed")."""
    assert main(["verify", "planar2", option, value]) == 2
    captured = capsys.readouterr()
    assert f"error: {option} must be a count >= 1" in captured.err and f"got {value}" in captured.err
    assert "checks passed" not in captured.out


# --------------------------------------------------------------------------- general designs reach the C

def general_weights_text(n: int, seed: int) -> str:
    """Table 2's WᵀW plus random cross terms everywhere (C̄ ≠ 0, full Q), as a weights file."""
    rng = np.random.default_rng(seed)
    Q, R, _ = particular_matrices(n, 0.5, 1.0, 3.0, 0.4)
    WtW = np.block([[Q, np.zeros((3 * n, n))], [np.zeros((n, 3 * n)), R]])
    X = rng.normal(scale=0.02, size=(4 * n, 4 * n))
    WtW = WtW + (X + X.T) / 2
    assert np.linalg.eigvalsh(WtW).min() > 0.02
    rows = lambda M: "\n".join(f"  - [{', '.join(repr(float(v)) for v in row)}]" for row in M)  # noqa: E731
    gamma = 1.5 * math.sqrt(np.linalg.eigvalsh(WtW[3 * n:, 3 * n:]).max())
    return (f"Q:\n{rows(WtW[:3 * n, :3 * n])}\nR:\n{rows(WtW[3 * n:, 3 * n:])}\n"
            f"Cbar:\n{rows(WtW[:3 * n, 3 * n:])}\ngamma: {gamma!r}\n")


@pytest.mark.parametrize("name", ["planar2", "rm10"])
def test_general_design_with_cross_terms_generated_and_verified(name, tmp_path, capsys):
    """``generate --weights`` with a general-algorithm design (C̄ ≠ 0, off-diagonal a2): the law's
    full constant feedback Ku x (``lawgraph._const_matvec`` on all of x) is compiled and verified."""
    from hinfgen.design.weights import load_weights

    robot = load_robot(name)
    path = tmp_path / "design.yaml"
    path.write_text(general_weights_text(robot.ndof, seed=4))
    w = load_weights(path, robot.ndof)
    design = general_design(w.Q, w.R, w.Cbar, w.gamma, inflate=True)
    n = robot.ndof
    assert np.abs(design.Cbar).max() > 0.01 and np.abs(design.a2 - np.diag(np.diag(design.a2))).max() > 1e-3
    ka, kv, ku = law_matrices(design)
    assert not np.allclose(ku, ku[:, :n] @ kv, rtol=1e-15, atol=0.0)  # not r s: the general branch
    out = tmp_path / "gen"
    assert main(["generate", name, "--weights", str(path), "--inflate", "--out", str(out)]) == 0
    assert f"wrote {out}/" in capsys.readouterr().out
    kept = tmp_path / "verify"
    assert main(["verify", name, "--weights", str(path), "--inflate", "--states", "30", "--steps", "150",
                 "--jobs", "1", "--json", "--out", str(kept)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["passed"] and {r["quantity"] for r in data["rows"]} == set(QUANTITIES)
    assert all(r["worst"] <= 1e-13 for r in data["rows"] if r["quantity"] != "step code")
    # what verify compiled is byte for byte what generate wrote
    verified = kept / f"{name}_double" / f"{name}_hinf.c"
    assert verified.read_text() == (out / f"{name}_hinf.c").read_text()
