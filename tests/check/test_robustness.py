"""``<p>_step`` under extreme and non-finite inputs, and the generated C under ASan + UBSan.

The invariants of every step (templates/c/hinf.c.j2): the return code is 0, 1 or 2 and equals
``state.fault``; tau and the integral are always finite; a fault latches, leaves the integral
bit-for-bit unchanged and writes the safe torque (G at the last good posture, saturated, or zero);
a good step writes the saturated law and moves each joint's integral by exactly ``DT (q - qr)``
unless the conditional integration holds it. The expected values are computed from the
controller's own pure functions and NumPy arithmetic in the controller's precision, so they are
bitwise; :class:`hinfgen.check.stepref.StepReference` is compared on top.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hinfgen.codegen import render as codegen
from hinfgen.targets import toolchain
from hinfgen.check import driver
from hinfgen.design.closed_form import particular_design
from hinfgen.check import stepref
from hinfgen.check.compare import compare, relative_errors
from hinfgen.check.outputs import controller_outputs, driver_outputs
from hinfgen.check.testvectors import StateSet, Vectors, make_vectors
from hinfgen.check.binding import load_controller
from hinfgen.robot.robotfile import load_robot
from hinfgen.codegen.spec import ControllerSpec

DT = 1e-3
CASES = (("planar2", "double"), ("planar2", "float"), ("rm10", "double"))


def table2(robot):
    return particular_design(robot.ndof, 0.5, 1.0, 3.0, 0.4)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("robust")
    out = {}
    for name, precision in CASES + (("rm10", "float"),):
        robot = load_robot(name)
        spec = ControllerSpec(robot, table2(robot), dt=DT, precision=precision)
        out[(name, precision)] = codegen.write(codegen.render(spec), tmp / f"{name}_{precision}")
    return out


@pytest.fixture(scope="module")
def controllers(generated):
    return {key: (load_robot(key[0]), load_controller(directory)) for key, directory in generated.items()
            if key in CASES}


# --------------------------------------------------------------------------- inputs

EXTREMES = (0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, 1e15, -1e15, 1e300, -1e300,
            1.7976931348623157e308, -1.7976931348623157e308, 3.4028234663852886e38, -3.4028234663852886e38,
            1.4e-45, float("nan"), float("inf"), float("-inf"))


def values(width: int, low: float, high: float):
    return st.floats(low, high, width=width)


def wild(width: int):
    extremes = st.sampled_from(EXTREMES).map(lambda x: _to_float32(x) if width == 32 else x)
    return st.one_of(extremes, st.floats(width=width))


def _to_float32(x: float) -> float:
    with np.errstate(over="ignore"):
        return float(np.float32(x))  # beyond the float range: an infinity, as a float input would be


def vector(n: int, element):
    return st.lists(element, min_size=n, max_size=n)


def nominal_step(n: int, width: int):
    """Finite inputs; qddr up to 1e5 so that the torque limits are often hit."""
    moderate = values(width, -3.0, 3.0)
    return st.tuples(*(vector(n, moderate) for _ in range(4)), vector(n, values(width, -1e5, 1e5)))


def mixed_step(n: int, width: int):
    element = st.one_of(values(width, -3.0, 3.0), wild(width))
    return st.tuples(*(vector(n, element) for _ in range(5)))


def non_finite_step(n: int, width: int):
    """Nominal inputs with one entry replaced by NaN or an infinity."""
    return st.tuples(nominal_step(n, width), st.integers(0, 5 * n - 1),
                     st.sampled_from([float("nan"), float("inf"), float("-inf")])).map(_poison)


def _poison(args):
    step, index, bad = args
    vectors = [list(v) for v in step]
    n = len(vectors[0])
    vectors[index // n][index % n] = bad
    return tuple(vectors)


def sequences(n: int, width: int, kinds):
    return st.lists(st.one_of(*kinds), min_size=1, max_size=10)


# --------------------------------------------------------------------------- the invariants

def saturate(tau, tau_max):
    if tau_max is None:
        return tau.copy(), np.zeros(tau.shape, dtype=int)
    out = np.clip(tau, -tau_max, tau_max)
    return out, np.where(tau > tau_max, 1, np.where(tau < -tau_max, -1, 0))


def bitwise_equal(a, b) -> bool:
    return a.dtype == b.dtype and a.tobytes() == b.tobytes()


def run_checked(robot, ctrl, sequence):
    """Run ``sequence`` from a reset and check every invariant of every step."""
    real = ctrl.dtype.type
    dt = real(DT)
    tau_max = None if robot.torque_limits is None else robot.torque_limits.astype(ctrl.dtype)
    ctrl.reset()
    latched, q_safe = 0, None
    codes = []
    for step in sequence:
        q, qd, qr, qdr, qddr = (np.array(v, dtype=ctrl.dtype) for v in step)
        ei_before = ctrl.ei
        with np.errstate(all="ignore"):
            law = ctrl.control_law(q, qd, qr, qdr, qddr, ei_before)
            ei_next = ei_before + dt * (q - qr)
        code, tau = ctrl.step(q, qd, qr, qdr, qddr)
        ei = ctrl.ei
        codes.append(code)
        assert code in (0, 1, 2) and code == ctrl.fault
        assert np.isfinite(tau).all(), (step, tau)
        assert np.isfinite(ei).all(), (step, ei)
        finite_inputs = all(np.isfinite(v).all() for v in (q, qd, qr, qdr, qddr))
        if latched:
            expected = latched
        elif not finite_inputs:
            expected = stepref.FAULT_INPUT
        elif not (np.isfinite(law).all() and np.isfinite(ei_next).all()):
            expected = stepref.FAULT_RESULT
        else:
            expected = stepref.FAULT_NONE
        assert code == expected, (step, code, expected)
        if code:
            latched = code
            assert bitwise_equal(ei, ei_before), "a faulted step changed the integral"
            safe = np.zeros(robot.ndof, dtype=ctrl.dtype)
            if q_safe is not None:
                g, _ = saturate(ctrl.gravity(q_safe), tau_max)
                if np.isfinite(g).all():
                    safe = g
            assert bitwise_equal(tau, safe), (tau, safe)
        else:
            want, direction = saturate(law, tau_max)
            assert bitwise_equal(tau, want)
            assert ctrl.saturated == np.count_nonzero(direction)
            with np.errstate(all="ignore"):
                push = ctrl.integral_gain(q, qd) * (q - qr)  # how integrating moves tau, per DT
            held = ((direction > 0) & (push > 0)) | ((direction < 0) & (push < 0))
            assert bitwise_equal(ei, np.where(held, ei_before, ei_next))
            q_safe = q
    ctrl.reset()
    assert ctrl.fault == 0 and not ctrl.ei.any()
    return codes


@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(c))
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_step_survives_extreme_and_non_finite_inputs(controllers, case, data):
    robot, ctrl = controllers[case]
    width = 32 if case[1] == "float" else 64
    n = robot.ndof
    kinds = (nominal_step(n, width), nominal_step(n, width), mixed_step(n, width), non_finite_step(n, width))
    run_checked(robot, ctrl, data.draw(sequences(n, width, kinds)))


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(c))
@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_step_survives_extreme_and_non_finite_inputs_long(controllers, case, data):
    robot, ctrl = controllers[case]
    width = 32 if case[1] == "float" else 64
    n = robot.ndof
    kinds = (nominal_step(n, width), mixed_step(n, width), mixed_step(n, width), non_finite_step(n, width))
    run_checked(robot, ctrl, data.draw(sequences(n, width, kinds)))


def test_fixed_adversarial_sequence(controllers):
    """Saturation, then an overflowing error (FAULT_RESULT) with the safe torque, then reset."""
    robot, ctrl = controllers[("rm10", "double")]
    n = robot.ndof
    z, big = [0.0] * n, [1e5] * n
    codes = run_checked(robot, ctrl, [(z, z, [0.1] * n, z, big), ([1.7e308] * n, z, [-1.7e308] * n, z, z),
                                      (z, z, z, z, z)])
    assert codes == [0, stepref.FAULT_RESULT, stepref.FAULT_RESULT]
    codes = run_checked(robot, ctrl, [([float("nan")] + z[1:], z, z, z, z)])
    assert codes == [stepref.FAULT_INPUT]


#: Drawn step sequences (saturating, faulting, extreme but finite inputs) reach 1.0e-13 in double on
#: the RM-10 (measured), beyond the verify vectors' 3.4e-14 that compare.TOLERANCE holds.
SEQUENCE_TOLERANCE = {"double": 1e-12, "float": 1e-5}  # float: the README's bound against the reference


def _compare_with_reference(robot, ctrl, sequence, tolerance):
    ref = stepref.StepReference(robot, table2(robot), DT)
    ctrl.reset()
    for step in sequence:
        arrays = [np.array(v, dtype=ctrl.dtype) for v in step]
        code, tau = ctrl.step(*arrays)
        want_code, want_tau = ref.step(*(a.astype(float) for a in arrays))
        assert code == want_code
        assert relative_errors(tau[None], want_tau[None])[0] <= tolerance
        assert relative_errors(ctrl.ei[None], ref.ei[None])[0] <= tolerance
    ctrl.reset()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_matches_the_step_reference_on_faulting_sequences(controllers, data):
    robot, ctrl = controllers[("planar2", "double")]
    kinds = (nominal_step(2, 64), nominal_step(2, 64), non_finite_step(2, 64))
    _compare_with_reference(robot, ctrl, data.draw(sequences(2, 64, kinds)), SEQUENCE_TOLERANCE["double"])


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(c))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_matches_the_step_reference_on_faulting_sequences_long(controllers, case, data):
    robot, ctrl = controllers[case]
    width = 32 if case[1] == "float" else 64
    n = robot.ndof
    kinds = (nominal_step(n, width), nominal_step(n, width), non_finite_step(n, width))
    _compare_with_reference(robot, ctrl, data.draw(sequences(n, width, kinds)), SEQUENCE_TOLERANCE[case[1]])


# --------------------------------------------------------------------------- sanitizers

def sanitizer_vectors(robot, precision):
    """The usual vectors plus states full of extreme and non-finite values (control_law, M, C, G
    are pure, so every entry reaches the arithmetic)."""
    base = make_vectors(robot, 40, 300, seed=5)
    rng = np.random.default_rng(9)
    extremes = np.array([x for x in EXTREMES if precision == "double" or abs(x) < 3.5e38 or not np.isfinite(x)])
    if precision == "float":
        extremes = extremes.astype(np.float32).astype(np.float64)
    pick = rng.choice(extremes, size=(6, 60, robot.ndof))
    fields = {}
    for k, name in enumerate(("q", "qd", "qr", "qdr", "qddr", "ei")):
        fields[name] = np.concatenate([getattr(base.states, name), pick[k]])
    return Vectors(StateSet(**fields), base.steps, base.seed, base.dt)


def _sanitized_run(directory, robot, precision, tmp_path):
    missing = toolchain.missing_tools(toolchain.HOST)
    assert not missing, missing
    build = driver.build_driver(directory, tmp_path, toolchain.sanitizer_toolchain())
    vectors = sanitizer_vectors(robot, precision)
    out = driver_outputs(build, vectors)  # raises on any sanitizer report (stderr) or exit status
    same = controller_outputs(load_controller(directory), vectors)
    # double: the same arithmetic; float: the C89 driver calls (float)sin((double)x) where the C99
    # cffi build calls sinf(x), an ulp apart now and then
    tolerance = 1e-12 if precision == "double" else 1e-6  # float: one build against another
    for row in compare(out, same, build="asan+ubsan", against="cffi", tolerance=tolerance):
        assert row.passed, row


def test_asan_ubsan_planar2(generated, tmp_path):
    _sanitized_run(generated[("planar2", "double")], load_robot("planar2"), "double", tmp_path)


def test_sanitizer_reports_are_caught(tmp_path):
    """The harness does notice a sanitizer report: an out-of-bounds read in a fake controller."""
    directory = tmp_path / "bad"
    directory.mkdir()
    (directory / "bad_hinf.h").write_text(
        "#define BAD_NDOF 1\ntypedef double bad_real;\n"
        "typedef struct { bad_real ei[1]; bad_real q_safe[1]; int safe_valid; int saturated; int fault; } bad_state;\n"
        "void bad_init(bad_state *s); int bad_step(bad_state *s, const bad_real q[], const bad_real qd[],"
        " const bad_real qr[], const bad_real qdr[], const bad_real qddr[], bad_real tau[]);\n"
        "void bad_control_law(const bad_real q[], const bad_real qd[], const bad_real qr[], const bad_real qdr[],"
        " const bad_real qddr[], const bad_real ei[], bad_real tau[]);\n"
        "void bad_mass_matrix(const bad_real q[], bad_real M[]);\n"
        "void bad_coriolis_matrix(const bad_real q[], const bad_real qd[], bad_real C[]);\n"
        "void bad_gravity(const bad_real q[], bad_real G[]);\n")
    (directory / "bad_hinf.c").write_text(
        '#include "bad_hinf.h"\n'
        "void bad_init(bad_state *s) { s->ei[0] = 0; s->saturated = 0; s->fault = 0; }\n"
        "int bad_step(bad_state *s, const bad_real q[], const bad_real qd[], const bad_real qr[],"
        " const bad_real qdr[], const bad_real qddr[], bad_real tau[])"
        " { (void)s; (void)qd; (void)qr; (void)qdr; (void)qddr; tau[0] = q[1]; return 0; }\n"
        "void bad_control_law(const bad_real q[], const bad_real qd[], const bad_real qr[], const bad_real qdr[],"
        " const bad_real qddr[], const bad_real ei[], bad_real tau[])"
        " { (void)qd; (void)qr; (void)qdr; (void)qddr; (void)ei; tau[0] = q[0]; }\n"
        "void bad_mass_matrix(const bad_real q[], bad_real M[]) { M[0] = q[0]; }\n"
        "void bad_coriolis_matrix(const bad_real q[], const bad_real qd[], bad_real C[]) { C[0] = q[0] * qd[0]; }\n"
        "void bad_gravity(const bad_real q[], bad_real G[]) { G[0] = q[0]; }\n")
    build = driver.build_driver(directory, tmp_path / "work", toolchain.sanitizer_toolchain())
    with pytest.raises(Exception, match="AddressSanitizer|stack-buffer-overflow"):
        driver.run_driver(build, "hinfgen-vectors 1 1 0 1\n0 0 0 0 0\n")


@pytest.mark.slow
@pytest.mark.parametrize("case", [("planar2", "float"), ("rm10", "double"), ("rm10", "float")],
                         ids=lambda c: "-".join(c))
def test_asan_ubsan_models(generated, tmp_path, case):
    _sanitized_run(generated[case], load_robot(case[0]), case[1], tmp_path)
