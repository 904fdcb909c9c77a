"""Tests of the independent NumPy reference dynamics (hinfgen/reference.py)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from hinfgen import reference as ref
from hinfgen.robotfile import load_robot

try:
    from robot_strategies import robot_states, robots
except ImportError:  # tests/ imported as a package
    from tests.robot_strategies import robot_states, robots

BUILTINS = ("planar2", "puma560", "rm10", "rm10_diagonal")
PROPERTY_SETTINGS = settings(max_examples=30, deadline=None)


def _close(actual, expected, tol=1e-9, scale=None):
    """|actual - expected| <= tol * scale (scale: largest |entry| of expected, at least 1)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    if scale is None:
        scale = float(np.max(np.abs(expected), initial=0.0))
    np.testing.assert_allclose(actual, expected, rtol=0, atol=tol * max(1.0, scale))


def _random_state(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)


def _builtin_states():
    return [(name, seed) for name in BUILTINS for seed in range(3)]


# --------------------------------------------------------------------------- planar 2-link arm

# Textbook two-link arm in a vertical plane (e.g. Spong, Hutchinson & Vidyasagar,
# "Robot Modeling and Control", sec. 7.4 / 6.4): uniform links, COM at mid-link,
# I = m l^2 / 12, gravity along -y of the base, q = 0 along +x.
M1, M2, L1, L2, GRAV = 2.0, 1.0, 0.5, 0.4, 9.81
LC1, LC2 = L1 / 2, L2 / 2
I1, I2 = M1 * L1**2 / 12, M2 * L2**2 / 12


def planar_closed_form(q, qd):
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m11 = I1 + I2 + M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2)
    m12 = I2 + M2 * (LC2**2 + L1 * LC2 * c2)
    m22 = I2 + M2 * LC2**2
    h = -M2 * L1 * LC2 * s2
    mass = np.array([[m11, m12], [m12, m22]])
    coriolis = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    g1 = (M1 * LC1 + M2 * L1) * GRAV * np.cos(q[0]) + M2 * LC2 * GRAV * np.cos(q[0] + q[1])
    g2 = M2 * LC2 * GRAV * np.cos(q[0] + q[1])
    mdot = np.array([[2 * h * qd[1], h * qd[1]], [h * qd[1], 0.0]])
    return mass, coriolis, np.array([g1, g2]), mdot


PLANAR_STATES = [
    ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]),
    ([0.3, -0.7], [1.1, 0.4], [0.5, -2.0]),
    ([np.pi / 2, np.pi / 2], [-2.0, 3.0], [1.0, 1.0]),
    ([-2.5, 1.9], [0.2, -1.7], [-3.0, 0.4]),
    ([np.pi, -np.pi / 3], [4.0, 4.0], [0.0, 0.0]),
]


@pytest.mark.parametrize("q, qd, qdd", PLANAR_STATES)
def test_planar2_matches_closed_form(q, qd, qdd):
    robot = load_robot("planar2")
    np.testing.assert_allclose(robot.gravity, [0.0, -9.81, 0.0])
    mass, coriolis, grav, mdot = planar_closed_form(q, qd)
    _close(ref.mass_matrix(robot, q), mass, 1e-14)
    _close(ref.coriolis_matrix(robot, q, qd), coriolis, 1e-13)
    _close(ref.mass_matrix_derivative(robot, q, qd), mdot, 1e-13)
    _close(ref.gravity(robot, q), grav, 1e-14)
    _close(ref.coriolis_vector(robot, q, qd), coriolis @ qd, 1e-13)
    _close(ref.rnea(robot, q, qd, qdd), mass @ qdd + coriolis @ qd + grav, 1e-13)
    _close(ref.rnea(robot, q, qd, qdd, gravity=False), mass @ qdd + coriolis @ qd, 1e-13)
    h = -M2 * L1 * LC2 * np.sin(q[1])
    _close(ref.n_matrix(robot, q, qd), [[0.0, h * (qd[0] + qd[1] / 2)], [-h * (qd[0] + qd[1] / 2), 0.0]], 1e-13)


# --------------------------------------------------------------------------- PUMA 560 vs. Corke

# Published numbers of Peter Corke's Robotics Toolbox, whose Puma 560 model
# (mdl_puma560 / models.DH.Puma560: Armstrong, Khatib & Burdick 1986 via Corke &
# Armstrong-Helouvry 1994, standard DH, m1 = 0, g = 9.81) has exactly the
# rigid-body parameters and drive data of hinfgen/robots/puma560.yaml. The toolbox
# adds motor armature Jm G^2 to the diagonal of the inertia matrix (and to rne);
# so does our model, from the file's rotor_inertia and gear_ratio (nothing is
# added here). Its coriolis() removes friction and is the symmetric (Christoffel) split of the velocity terms, i.e. the same C as ours. Values are
# printed to 4 decimals, so they are compared to 1e-4.
PUMA_QN = np.array([0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, 0.0])

# Python toolbox, petercorke/robotics-toolbox-python tests/test_DHRobot.py
# (commit 1aec32357e5ea6996676402c326c64ec65d24faa): test_inertia, test_gravload,
# test_coriolis (qd = [1, 2, 3, 1, 2, 3]) and test_itorque (qdd = [1, 2, 3, 1, 2, 3]),
# all at qn = [0, pi/4, pi, 0, pi/4, 0].
RTBP_INERTIA_QN = [
    [3.6594, -0.4044, 0.1006, -0.0025, 0.0000, -0.0000],
    [-0.4044, 4.4137, 0.3509, 0.0000, 0.0024, 0.0000],
    [0.1006, 0.3509, 0.9378, 0.0000, 0.0015, 0.0000],
    [-0.0025, 0.0000, 0.0000, 0.1925, 0.0000, 0.0000],
    [0.0000, 0.0024, 0.0015, 0.0000, 0.1713, 0.0000],
    [-0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941],
]
RTBP_GRAVLOAD_QN = [-0.0000, 31.6399, 6.0351, 0.0000, 0.0283, 0]
RTBP_CORIOLIS_QD = [1, 2, 3, 1, 2, 3]
RTBP_CORIOLIS_QN = [
    [-0.1735, -2.0494, -0.1178, -0.0002, -0.0045, 0.0001],
    [0.6274, 1.1572, 1.9287, -0.0015, -0.0003, -0.0000],
    [-0.3608, -0.7734, -0.0018, -0.0009, -0.0064, -0.0000],
    [0.0011, 0.0005, -0.0001, 0.0002, 0.0002, -0.0001],
    [-0.0002, 0.0028, 0.0046, -0.0002, -0.0000, -0.0000],
    [0.0001, 0.0000, 0.0000, 0.0000, 0.0000, 0],
]
RTBP_ITORQUE_QDD = [1, 2, 3, 1, 2, 3]
RTBP_ITORQUE_QN = [3.1500, 9.4805, 3.6189, 0.1901, 0.3519, 0.5823]
# Same file, test_rne in later revisions: tr1 = rne(qn, qd=0, qdd=1) = (M + armature) 1 + G
# (no friction at qd = 0), printed to 6 significant digits.
RTBP_RNE_QN_QDD1 = [3.35311, 36.0025, 7.42596, 0.190043, 0.203441, 0.194133]

# MATLAB toolbox, petercorke/robotics-toolbox-matlab unit_test/SerialLinkTest.m
# (commit 38f19609815d44ed0c2b76b780d3ee29e1798642): inertia_test, gravload_test,
# coriolis_test (qd = 0.5 * ones) and itorque_test (qdd = 0.5 * ones) at
# q = [0 pi/4 -pi 1 pi/4 0] and [0 pi/2 -pi 1 pi/2 0].
RTBM_Q1 = np.array([0.0, np.pi / 4, -np.pi, 1.0, np.pi / 4, 0.0])
RTBM_Q2 = np.array([0.0, np.pi / 2, -np.pi, 1.0, np.pi / 2, 0.0])
RTBM_INERTIA_Q1 = [
    [3.6591, -0.4042, 0.1013, -0.0021, -0.0015, -0.0000],
    [-0.4042, 4.4128, 0.3504, -0.0008, 0.0017, 0.0000],
    [0.1013, 0.3504, 0.9377, -0.0008, 0.0008, 0.0000],
    [-0.0021, -0.0008, -0.0008, 0.1925, 0.0000, 0.0000],
    [-0.0015, 0.0017, 0.0008, 0.0000, 0.1713, 0.0000],
    [-0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941],
]
RTBM_INERTIA_Q2 = [
    [2.6621, -0.6880, 0.0035, -0.0007, -0.0010, 0.0000],
    [-0.6880, 4.4114, 0.3487, -0.0010, 0.0015, 0.0000],
    [0.0035, 0.3487, 0.9359, -0.0010, 0.0003, 0.0000],
    [-0.0007, -0.0010, -0.0010, 0.1926, 0.0000, 0.0000],
    [-0.0010, 0.0015, 0.0003, 0.0000, 0.1713, 0.0000],
    [0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941],
]
RTBM_GRAVLOAD_Q1 = [-0.0000, 31.6334, 6.0286, -0.0119, 0.0218, 0]
RTBM_GRAVLOAD_Q2 = [0.0000, 7.7198, 8.7439, -0.0238, -0.0000, 0]
RTBM_CORIOLIS_Q1_QD05 = [
    [-0.1336, -0.6458, 0.0845, 0.0005, -0.0008, 0.0000],
    [0.3136, 0.1922, 0.3851, -0.0018, -0.0007, 0.0000],
    [-0.1803, -0.1934, -0.0005, -0.0009, -0.0014, 0.0000],
    [0.0007, 0.0008, 0.0003, 0.0001, 0.0003, -0.0000],
    [-0.0004, 0.0005, 0.0005, -0.0003, -0.0000, -0.0000],
    [0.0000, 0.0000, 0.0000, -0.0000, 0.0000, 0],
]
RTBM_CORIOLIS_Q2_QD02 = [
    [-0.0715, -0.1242, -0.0534, 0.0008, -0.0001, -0.0000],
    [0.0731, 0.0765, 0.1535, -0.0009, -0.0007, 0.0000],
    [-0.0023, -0.0772, -0.0003, -0.0004, -0.0007, 0.0000],
    [0.0004, 0.0006, 0.0003, 0.0000, 0.0002, -0.0000],
    [0.0002, 0.0004, 0.0004, -0.0002, 0.0000, 0.0000],
    [-0.0000, 0.0000, 0.0000, -0.0000, -0.0000, 0],
]
RTBM_ITORQUE_Q1_QDD05 = [1.6763, 2.1799, 0.6947, 0.0944, 0.0861, 0.0971]

PRINTED = 0.5e-4 + 1e-9  # half a unit in the 4th decimal, plus rounding


@pytest.fixture(scope="module")
def puma():
    return load_robot("puma560")


def test_puma_python_toolbox_qn(puma):
    inertia = ref.mass_matrix(puma, PUMA_QN)
    np.testing.assert_allclose(inertia, RTBP_INERTIA_QN, rtol=0, atol=PRINTED)
    np.testing.assert_allclose(ref.gravity(puma, PUMA_QN), RTBP_GRAVLOAD_QN, rtol=0, atol=PRINTED)
    np.testing.assert_allclose(ref.coriolis_matrix(puma, PUMA_QN, RTBP_CORIOLIS_QD), RTBP_CORIOLIS_QN,
                               rtol=0, atol=PRINTED)
    np.testing.assert_allclose(inertia @ RTBP_ITORQUE_QDD, RTBP_ITORQUE_QN, rtol=0, atol=PRINTED)
    tau = ref.rnea(puma, PUMA_QN, np.zeros(6), np.ones(6))
    np.testing.assert_allclose(tau, RTBP_RNE_QN_QDD1, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("q, inertia, gravload", [
    (RTBM_Q1, RTBM_INERTIA_Q1, RTBM_GRAVLOAD_Q1),
    (RTBM_Q2, RTBM_INERTIA_Q2, RTBM_GRAVLOAD_Q2),
])
def test_puma_matlab_toolbox_inertia_gravload(puma, q, inertia, gravload):
    np.testing.assert_allclose(ref.mass_matrix(puma, q), inertia, rtol=0, atol=PRINTED)
    np.testing.assert_allclose(ref.gravity(puma, q), gravload, rtol=0, atol=PRINTED)


def test_puma_matlab_toolbox_coriolis_itorque(puma):
    np.testing.assert_allclose(ref.coriolis_matrix(puma, RTBM_Q1, 0.5 * np.ones(6)), RTBM_CORIOLIS_Q1_QD05,
                               rtol=0, atol=PRINTED)
    np.testing.assert_allclose(ref.coriolis_matrix(puma, RTBM_Q2, 0.2 * np.ones(6)), RTBM_CORIOLIS_Q2_QD02,
                               rtol=0, atol=PRINTED)
    itorque = (ref.mass_matrix(puma, RTBM_Q1)) @ (0.5 * np.ones(6))
    np.testing.assert_allclose(itorque, RTBM_ITORQUE_Q1_QDD05, rtol=0, atol=PRINTED)


# --------------------------------------------------------------------------- CRBA vs. RNEA

def _rnea_columns(robot, q):
    n = robot.ndof
    return np.column_stack([ref.rnea(robot, q, np.zeros(n), np.eye(n)[j], gravity=False) for j in range(n)])


@pytest.mark.parametrize("name, seed", _builtin_states())
def test_crba_equals_rnea_columns_builtins(name, seed):
    robot = load_robot(name)
    q, _, _ = _random_state(robot.ndof, seed)
    _close(ref.mass_matrix(robot, q, full=True), _rnea_columns(robot, q), 1e-12)


@PROPERTY_SETTINGS
@given(robot_states())
def test_crba_equals_rnea_columns_random(state):
    robot, q, _, _ = state
    _close(ref.mass_matrix(robot, q), _rnea_columns(robot, q), 1e-11)


# --------------------------------------------------------------------------- structural properties

def check_properties(robot, q, qd, qdd, tol=1e-9):
    """Every property the controller's proof relies on, at one state (full model)."""
    n = robot.ndof
    mass = ref.mass_matrix(robot, q, full=True)
    scale_m = float(np.max(np.abs(mass)))
    # M symmetric positive definite
    _close(mass, mass.T, 1e-14, scale_m)
    assert np.linalg.eigvalsh(mass)[0] > 1e-10 * scale_m
    np.linalg.cholesky(mass)

    mdot = ref.mass_matrix_derivative(robot, q, qd, full=True)
    n_mat = ref.n_matrix(robot, q, qd, full=True)
    c_mat = ref.coriolis_matrix(robot, q, qd, full=True)
    scale_c = max(float(np.max(np.abs(mdot))), float(np.max(np.abs(c_mat))), scale_m)
    # N skew, Mdot - 2C skew, C = Mdot/2 + N
    _close(n_mat + n_mat.T, np.zeros((n, n)), 1e-14, scale_c)
    skew = mdot - 2 * c_mat
    _close(skew + skew.T, np.zeros((n, n)), 1e-13, scale_c)
    _close(c_mat, 0.5 * mdot + n_mat, 1e-14, scale_c)
    # C qd = V (CRBA partials vs. Newton-Euler)
    v = ref.coriolis_vector(robot, q, qd, full=True)
    _close(c_mat @ qd, v, tol, scale_c * max(1.0, float(np.max(np.abs(qd)))))

    # Mdot = d/dt M(q(t)) along q(t) = q + t qd + t^2/2 qdd, central differences
    h = 1e-5

    def m_at(t):
        return ref.mass_matrix(robot, q + t * qd + 0.5 * t * t * qdd, full=True)

    finite = (m_at(h) - m_at(-h)) / (2 * h)
    _close(finite, mdot, 1e-6, scale_c)

    # rnea = M qdd + C qd + G, and forward dynamics inverts it
    grav = ref.gravity(robot, q)
    tau = ref.rnea(robot, q, qd, qdd)
    expected = mass @ qdd + c_mat @ qd + grav
    _close(tau, expected, tol, float(np.max(np.abs(expected))) + scale_c)
    _close(ref.rnea(robot, q, qd, qdd, gravity=False) + grav, tau, 1e-12)
    qdd_back = ref.forward_dynamics(robot, q, qd, tau)
    cond = np.linalg.cond(mass)
    _close(qdd_back, qdd, max(tol, 1e-14 * cond), float(np.max(np.abs(qdd))))


@pytest.mark.parametrize("name, seed", _builtin_states())
def test_properties_builtins(name, seed):
    robot = load_robot(name)
    check_properties(robot, *_random_state(robot.ndof, seed))


@PROPERTY_SETTINGS
@given(robot_states())
def test_properties_random_robots(state):
    check_properties(*state)


@settings(max_examples=15, deadline=None)
@given(robots(min_dof=1, max_dof=7, joint_kinds=("prismatic",)))
def test_properties_all_prismatic(robot):
    check_properties(robot, *_random_state(robot.ndof, 7))


# --------------------------------------------------------------------------- complex step

@pytest.mark.parametrize("name", ["planar2", "puma560", "rm10"])
def test_complex_step_partials_match_finite_differences(name):
    robot = load_robot(name)
    q, qd, qdd = _random_state(robot.ndof, 11)
    partials = ref.mass_matrix_partials(robot, q)
    h = 1e-6
    for k in range(robot.ndof):
        step = np.eye(robot.ndof)[k] * h
        finite = (ref.mass_matrix(robot, q + step) - ref.mass_matrix(robot, q - step)) / (2 * h)
        _close(partials[k], finite, 1e-7, float(np.max(np.abs(ref.mass_matrix(robot, q)))))
        # rnea accepts complex q: its complex-step derivative agrees too
        tau_step = ref.rnea(robot, q + 1j * 1e-30 * np.eye(robot.ndof)[k], qd, qdd).imag / 1e-30
        tau_finite = (ref.rnea(robot, q + step, qd, qdd) - ref.rnea(robot, q - step, qd, qdd)) / (2 * h)
        _close(tau_step, tau_finite, 1e-7, float(np.max(np.abs(ref.rnea(robot, q, qd, qdd)))))


def test_partials_reject_complex_q():
    robot = load_robot("planar2")
    with pytest.raises(ValueError):
        ref.mass_matrix_partials(robot, [0.1 + 1e-30j, 0.2])


def test_wrong_length_rejected():
    robot = load_robot("planar2")
    with pytest.raises(ValueError):
        ref.mass_matrix(robot, [0.1, 0.2, 0.3])


# --------------------------------------------------------------------------- diagonal reduction

def test_diagonal_reduction_rm10():
    reduced = load_robot("rm10_diagonal")
    full = load_robot("rm10")
    assert reduced.model_reduction == "diagonal"
    n = reduced.ndof
    q, qd, qdd = _random_state(n, 5)

    m_full = ref.mass_matrix(full, q)
    off = m_full - np.diag(np.diag(m_full))
    assert np.max(np.abs(off)) > 1e-3  # the reduction really drops something
    np.testing.assert_array_equal(ref.mass_matrix(reduced, q), np.diag(np.diag(m_full)))
    np.testing.assert_array_equal(ref.mass_matrix(reduced, q, full=True), m_full)
    np.testing.assert_array_equal(ref.mass_matrix(ref.full_model(reduced), q), m_full)
    assert ref.full_model(full) is full

    partials = ref.mass_matrix_partials(reduced, q)
    partials_full = ref.mass_matrix_partials(full, q)
    for k in range(n):
        np.testing.assert_array_equal(partials[k], np.diag(np.diag(partials_full[k])))

    mdot = ref.mass_matrix_derivative(reduced, q, qd)
    mdot_full = ref.mass_matrix_derivative(full, q, qd)
    _close(mdot, np.diag(np.diag(mdot_full)), 1e-14)
    np.testing.assert_array_equal(ref.n_matrix(reduced, q, qd), np.zeros((n, n)))
    assert np.max(np.abs(ref.n_matrix(reduced, q, qd, full=True))) > 1e-6
    c_red = ref.coriolis_matrix(reduced, q, qd)
    _close(c_red, 0.5 * mdot, 1e-14)
    _close(c_red, np.diag(np.diag(ref.coriolis_matrix(full, q, qd))), 1e-13)
    _close(ref.coriolis_matrix(reduced, q, qd, full=True), ref.coriolis_matrix(full, q, qd), 1e-14)
    # the reduced model keeps the properties the proof needs
    skew = mdot - 2 * c_red
    _close(skew + skew.T, np.zeros((n, n)), 1e-14, float(np.max(np.abs(mdot))))
    h = 1e-5
    finite = (ref.mass_matrix(reduced, q + h * qd) - ref.mass_matrix(reduced, q - h * qd)) / (2 * h)
    _close(finite, mdot, 1e-6, float(np.max(np.abs(ref.mass_matrix(reduced, q)))))
    # V of the reduced model is C_diag qd; the full V is still available
    _close(ref.coriolis_vector(reduced, q, qd), c_red @ qd, 1e-14)
    _close(ref.coriolis_vector(reduced, q, qd, full=True), ref.coriolis_vector(full, q, qd), 1e-14)
    # gravity, rnea and forward dynamics are the full physics
    np.testing.assert_array_equal(ref.gravity(reduced, q), ref.gravity(full, q))
    np.testing.assert_array_equal(ref.rnea(reduced, q, qd, qdd), ref.rnea(full, q, qd, qdd))
    tau = ref.rnea(full, q, qd, qdd)
    _close(ref.forward_dynamics(reduced, q, qd, tau), qdd, 1e-10)


@settings(max_examples=10, deadline=None)
@given(robot_states(min_dof=2, max_dof=5, model_reduction="diagonal"))
def test_diagonal_reduction_random(state):
    robot, q, qd, _ = state
    full = ref.full_model(robot)
    m_red, m_full = ref.mass_matrix(robot, q), ref.mass_matrix(full, q)
    np.testing.assert_array_equal(m_red, np.diag(np.diag(m_full)))
    np.testing.assert_array_equal(ref.n_matrix(robot, q, qd), 0.0)
    mdot = ref.mass_matrix_derivative(robot, q, qd)
    _close(ref.coriolis_matrix(robot, q, qd), 0.5 * mdot, 1e-14, float(np.max(np.abs(mdot))))
    np.testing.assert_array_equal(ref.gravity(robot, q), ref.gravity(full, q))


# --------------------------------------------------------------------------- forward dynamics

def test_forward_dynamics_external_force():
    robot = load_robot("puma560")
    q, qd, qdd = _random_state(robot.ndof, 3)
    d_tau = np.array([1.0, -2.0, 0.5, 0.1, -0.2, 0.05])
    tau = ref.rnea(robot, q, qd, qdd)
    # tau + d_tau produces the motion that rnea needs tau + d_tau for
    qdd_d = ref.forward_dynamics(robot, q, qd, tau, external=d_tau)
    _close(ref.rnea(robot, q, qd, qdd_d), tau + d_tau, 1e-10)
    _close(ref.forward_dynamics(robot, q, qd, tau + d_tau), qdd_d, 1e-12)
