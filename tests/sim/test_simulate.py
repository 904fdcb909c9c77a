"""Closed-loop simulation (hinfgen.sim.simulate): plant, friction, the H∞ property (docs/theory.md §5), PD/PID steady state
(docs/theory.md §7), the computed-torque baseline, the SIL loop's options and the written results.

Fast tests use the planar 2-link arm of docs/theory.md §5 and short horizons; the RM-10 experiments are marked slow.
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from hinfgen.design import baseline
from hinfgen.design.closed_form import particular_design
from hinfgen.design.law import law_matrices
from hinfgen.dynamics import reference
from hinfgen.commands.cli import main
from hinfgen.util.errors import HinfgenError
from hinfgen.sim.results import MARKER, read_csv, write_results
from hinfgen.robot.robotfile import load_robot
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.sim.dissipation import dissipation, dissipation_rate, run_continuous, worst_case_disturbance
from hinfgen.sim.experiment import Simulation, holding_warnings, simulate
from hinfgen.sim.friction import Friction, friction_model
from hinfgen.sim.loop import _measure, build_controller, dt_limit, dt_warnings, encoder_resolution, make_design, run_law
from hinfgen.sim.metrics import gravity_disturbance, law_metrics, predicted_steady_state
from hinfgen.sim.plant import CasadiPlant, Integrator, ReferencePlant, default_substeps
from hinfgen.sim.scenario import LAWS, Scenario, plant_robot

PLANAR = load_robot("planar2")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def generic_disturbance(t, x):
    """A smooth, persistent d_τ (N m) that excites both joints."""
    return np.array([2 * np.sin(3 * t) + 1.0, np.cos(5 * t) - 0.5])


@pytest.fixture(scope="module")
def pid_design():
    return make_design("pid", 2)


@pytest.fixture(scope="module")
def pid_controller(pid_design):
    controller, _ = build_controller(PLANAR, pid_design, 1e-3)
    return controller


def without_torque_limits(robot):
    joints = tuple(dataclasses.replace(j, limits=dataclasses.replace(j.limits, torque=None)) for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


def with_torque_limits(robot, limits):
    joints = tuple(dataclasses.replace(j, limits=dataclasses.replace(j.limits, torque=float(t)))
                   for j, t in zip(robot.joints, limits))
    return dataclasses.replace(robot, joints=joints)


# =========================================================================== the plant

@pytest.mark.parametrize("name", ["planar2", "rm10", "rm10_diagonal", "puma560"])
def test_casadi_plant_matches_reference(name):
    """Compiled CasADi plant = reference (CRBA + RNEA) to 1e-9 relative: accelerations, with stuck joints, RK4
    (the PUMA 560 with its drives' armature)."""
    robot = load_robot(name)
    compiled = name == "planar2"  # the 6-DOF plant's C takes seconds to compile: its graph is the same
    fast, ref = CasadiPlant(robot, compiled=compiled), ReferencePlant(robot)
    assert fast.compiled == compiled  # the C compiler is there (CI installs gcc)
    rng = np.random.default_rng(7)
    n = robot.ndof
    for _ in range(3):
        q, qd, u, fv = rng.uniform(-1.5, 1.5, n), rng.uniform(-2, 2, n), rng.uniform(-50, 50, n), rng.uniform(0, 2, n)
        mask = (rng.uniform(size=n) > 0.4).astype(float)
        M, bias = fast.terms(q, qd)
        np.testing.assert_allclose(M, reference.mass_matrix(robot, q, full=True), rtol=0, atol=1e-9 * np.abs(M).max())
        np.testing.assert_allclose(bias, reference.rnea(robot, q, qd, np.zeros(n)), rtol=0,
                                   atol=1e-9 * max(1, np.abs(bias).max()))
        for m in (np.ones(n), mask):
            a, b = fast.accel(q, qd, u, fv, m), ref.accel(q, qd, u, fv, m)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * max(1, np.abs(b).max()))
            assert np.all(a[m == 0] == 0)
        plain = reference.forward_dynamics(robot, q, qd, u)
        np.testing.assert_allclose(fast.accel(q, qd, u), plain, rtol=0, atol=1e-9 * max(1, np.abs(plain).max()))
        (q1, v1), (q2, v2) = fast.rk4(q, qd, u, fv, mask, 1e-3), ref.rk4(q, qd, u, fv, mask, 1e-3)
        np.testing.assert_allclose(q1, q2, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v1, v2, rtol=0, atol=1e-9)


def test_sil_run_agrees_with_the_reference_plant(pid_design, pid_controller):
    """60 ms of the SIL loop with a payload: both plants give the same trajectory to 1e-11 rad."""
    scenario = dict(duration=0.06, payload=0.3, mismatch=0.1, transition=0.2, substeps=2)
    runs = [run_law(PLANAR, pid_design, Scenario(plant=backend, **scenario), controller=pid_controller)
            for backend in ("casadi", "reference")]
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(runs[0].tau, runs[1].tau, rtol=0, atol=1e-8)
    assert np.max(np.abs(runs[0].e)) > 1e-4  # the payload really disturbs


def test_substeps_are_converged(pid_design, pid_controller):
    """With the torque held the plant ODE is smooth: 1 and 4 RK4 sub-steps per ms agree to 1e-10 rad."""
    runs = [run_law(PLANAR, pid_design, Scenario(duration=1.0, transition=1.0, substeps=k, payload=0.2),
                        controller=pid_controller) for k in (1, 4)]
    assert runs[1].substeps == 4
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-10)
    assert default_substeps(1e-3) == 4 and default_substeps(2e-3) == 8


def test_plant_robot_payload_and_mismatch():
    """Payload merged at the flange, masses and inertias x (1 + m); d_τ is the payload's gravity torque."""
    truth = plant_robot(PLANAR, payload=0.5, mismatch=0.2)
    assert sum(truth.masses) == pytest.approx(1.2 * sum(PLANAR.masses) + 0.5)
    np.testing.assert_allclose(truth.joints[0].inertia, 1.2 * PLANAR.joints[0].inertia)
    q = np.array([0.6, -0.3])
    # a point mass at the flange (tool origin) feels m g; its gravity torque is -m J_v^T g
    frames = reference.link_transforms(PLANAR, q)
    p = (frames[-1] @ PLANAR.tool)[:3, 3]
    origins = [frames[0][:3, 3], frames[1][:3, 3]]  # joint i sits at the origin of link frame i
    Jv = np.column_stack([np.cross([0, 0, 1], p - o) for o in origins])
    payload_only = plant_robot(PLANAR, payload=0.5)
    np.testing.assert_allclose(gravity_disturbance(PLANAR, payload_only, q), 0.5 * Jv.T @ PLANAR.gravity,
                               atol=1e-12)
    with pytest.raises(HinfgenError, match="mismatch"):
        Scenario(mismatch=-1.0)


# =========================================================================== Karnopp friction (docs/theory.md §6)

def test_karnopp_sticks_below_static_and_breaks_away_above():
    plant = CasadiPlant(PLANAR)
    friction = Friction(coulomb=(0.8, 0.4), static=(1.2, 0.6), viscous=(0.1, 0.1))
    q = np.array([0.4, -0.2])
    hold = reference.gravity(PLANAR, q)
    integ = Integrator(plant, friction, 1e-3, 4)
    drive = np.tile(hold + np.array([1.1, -0.55]), (4, 1))  # inside the static band of both joints
    p, v = q.copy(), np.zeros(2)
    for _ in range(200):
        p, v = integ.advance(p, v, drive)
    assert np.all(v == 0) and np.all(p == q)
    integ = Integrator(plant, friction, 1e-3, 4)
    drive = np.tile(hold + np.array([1.3, 0.0]), (4, 1))  # joint 1 above Fs
    p, v = q.copy(), np.zeros(2)
    for _ in range(50):
        p, v = integ.advance(p, v, drive)
    assert p[0] > q[0] + 1e-5 and v[0] > 0
    # a joint sliding to rest against Coulomb friction stops and stays: no creeping, no chatter
    integ = Integrator(plant, friction, 1e-3, 4)
    p, v = q.copy(), np.array([0.05, 0.0])
    drive = np.tile(hold, (4, 1))
    for _ in range(400):
        p, v = integ.advance(p, v, drive)
    stop = p.copy()
    for _ in range(200):
        p, v = integ.advance(p, v, drive)
    assert np.all(v == 0) and np.all(p == stop) and stop[0] > q[0]


def test_friction_model_defaults():
    f = friction_model(PLANAR, "coulomb")
    np.testing.assert_allclose(f.coulomb, [1.2, 0.6])
    assert np.all(f.static > f.coulomb) and np.all(f.viscous > 0)
    assert not friction_model(PLANAR, "viscous").dry.any()
    assert friction_model(PLANAR, "none") is None
    with pytest.raises(HinfgenError, match="static"):
        Friction(coulomb=(1.0, 1.0), static=(0.5, 1.0), viscous=(0, 0))


# =========================================================================== the H∞ property (docs/theory.md §5)

GAMMAS = (0.42, math.sqrt(2) * 0.4, 1.0, 3.0)  # all > wu = 0.4; the law is the same for every one
SHORT = dict(duration=3.0, transition=2.0, h=1e-3)


@pytest.fixture(scope="module")
def runs_x0(pid_design, pid_controller):
    """Generic d_τ, x(0) ≠ 0 (the V(x0) term matters) and x(0) = 0 (the plain L2-gain ratio)."""
    return {label: run_continuous(PLANAR, pid_design, pid_controller, disturbance=generic_disturbance,
                                      initial_error=ie, record_every=25, **SHORT)
            for label, ie in (("x0", (0.05, -0.05)), ("zero", None))}


@pytest.mark.parametrize("gamma", GAMMAS)
def test_dissipation_inequality_with_initial_storage(runs_x0, pid_design, gamma):
    """∫|z|² ≤ γ²∫|d|² + 2V(x0) − 2V(x(T)) for several γ, exact model, d = ρ d_τ, u = −ρ r s (docs/theory.md §5)."""
    result = dissipation(pid_design, runs_x0["x0"], PLANAR, gamma)
    assert result["V0"] > 1e-4  # the initial storage is really in the balance
    assert result["margin"] >= -1e-9 * result["rhs"], result
    # with x0 ≠ 0 the V(x0) term is needed only for γ close to the worst case; its size is reported
    assert result["rho"] == pytest.approx(particular_design(2, 0.5, 1, 3, 0.4, gamma).rho)


def test_l2_gain_ratio_below_gamma(runs_x0, pid_design):
    """x(0) = 0: √(∫|z|²/∫|d|²) < γ for every γ; and the L2 gain d_τ → s ≤ 1/r = wu² (docs/theory.md §4)."""
    run = runs_x0["zero"]
    for gamma in GAMMAS:
        result = dissipation(pid_design, run, PLANAR, gamma)
        assert result["V0"] == 0.0
        assert result["ratio"] < gamma, result
    K = np.hstack([np.eye(2), pid_design.a2, pid_design.a3])  # s = K x
    s2 = float(np.sum((K.T @ K) * run.Jxx))
    assert math.sqrt(s2 / run.Jd) <= 0.4**2


def test_worst_case_disturbance_makes_the_balance_tight(pid_controller):
    """d = γ⁻² T x turns the inequality into an equality (docs/theory.md §0): both sides agree to 1e-5 relative."""
    design = particular_design(2, 0.5, 1.0, 3.0, 0.4, gamma=0.5)
    run = run_continuous(PLANAR, design, pid_controller, disturbance=worst_case_disturbance(design),
                             initial_error=(0.05, -0.05), **SHORT)
    result = dissipation(design, run, PLANAR)
    assert abs(result["margin"]) <= 1e-5 * result["z2"], result
    assert result["V0"] > 0 and result["d2"] > 0


def test_pointwise_dissipation_identity(runs_x0, pid_design):
    """D(t) = dV/dt + ½|z|² − ½γ²|d|² (dV/dt from the plant's q̈) equals −½γ²|d − γ⁻²Tx|² ≤ 0."""
    run = runs_x0["x0"]
    worst = 0.0
    for k in range(0, len(run.t), 4):
        D, identity = dissipation_rate(pid_design, PLANAR, run.q[k], run.qd[k], run.qdd[k], run.qr[k],
                                           run.qdr[k], run.qddr[k], run.ei[k], run.d_tau[k])
        scale = max(abs(identity), 1e-3 * pid_design.gamma**2 * pid_design.rho**2 * float(run.d_tau[k] @ run.d_tau[k]))
        worst = max(worst, abs(D - identity) / scale)
        assert identity <= 0
    assert worst < 1e-6


# =========================================================================== steady state (docs/theory.md §7)

def test_payload_steady_state_pid_vs_pd_prediction():
    """Constant payload: the PID's error → 0; the PD's → e_ss = wu² (w1/w2) d_τ (d_τ from the reference at qf)."""
    designs = {law: make_design(law, 2) for law in ("pid", "pd")}
    result = simulate(PLANAR, designs, Scenario(duration=5.0, transition=1.0, payload=0.05))
    pred = result.predictions()
    _, qf = result.scenario.reference_postures(2)
    d_tau = gravity_disturbance(PLANAR, result.plant, qf)
    np.testing.assert_allclose(pred["d_tau"], d_tau)
    expected = 0.4**2 * (0.5 / 1.0) * d_tau
    np.testing.assert_allclose(pred["e_ss"]["pd"], expected, rtol=1e-12)
    pid, pd = result.runs["pid"].e[-1], result.runs["pd"].e[-1]
    assert np.max(np.abs(pid)) < 1e-6
    assert np.all(np.abs(pd) > 1e-2)
    np.testing.assert_allclose(pd, expected, rtol=0.03)  # d_τ taken at qf, not at qf + e_ss
    # the same prediction at the posture actually reached is exact
    e = np.array(expected)
    for _ in range(30):
        e = predicted_steady_state(designs["pd"], gravity_disturbance(PLANAR, result.plant, qf + e))
    np.testing.assert_allclose(pd, e, rtol=1e-3)


# =========================================================================== the computed-torque baseline

def test_computed_torque_design_contract():
    ct = baseline.computed_torque_design(3)
    omega = math.sqrt(3.0 / 0.5)
    assert (ct.kd, ct.kp, ct.ki) == pytest.approx((3 * omega, 3 * omega**2, omega**3))
    np.testing.assert_allclose(ct.poles, -omega, atol=1e-4)
    ka, kv, ku = law_matrices(ct)
    assert ka.shape == kv.shape == ku.shape == (3, 9) and not kv.any() and not ku.any()
    np.testing.assert_array_equal(ka[:, 3:6], ct.kp * np.eye(3))
    data = ct.to_dict()
    for key in ("law", "case", "n", "gamma", "rho", "rho_rule", "weights", "a2", "a3", "ku"):
        assert key in data
    assert data["law"] == "ct" and data["gamma"] is None
    assert json.dumps(data, sort_keys=True) == json.dumps(baseline.computed_torque_design(3).to_dict(), sort_keys=True)
    spec = [ControllerSpec(PLANAR, baseline.computed_torque_design(2)).digest() for _ in range(2)]
    assert spec[0] == spec[1] != ControllerSpec(PLANAR, baseline.computed_torque_design(2, bandwidth=3.0)).digest()
    with pytest.raises(HinfgenError, match="Hurwitz"):
        baseline.ComputedTorqueDesign(n=2, kp=1.0, kd=1.0, ki=5.0)


def test_computed_torque_generated_law_matches_formula():
    ct = baseline.computed_torque_design(2)
    controller, _ = build_controller(PLANAR, ct, 1e-3)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, qd, qr, qdr, qddr, ei = (rng.uniform(-1, 1, 2) for _ in range(6))
        e, ed = q - qr, qd - qdr
        M = reference.mass_matrix(PLANAR, q)
        expected = (M @ (qddr - ct.kd * ed - ct.kp * e - ct.ki * ei) + reference.coriolis_vector(PLANAR, q, qd)
                    + reference.gravity(PLANAR, q))
        np.testing.assert_allclose(controller.control_law(q, qd, qr, qdr, qddr, ei), expected, atol=1e-10)


def test_computed_torque_zoh_limit():
    ct = baseline.computed_torque_design(2, bandwidth=50.0)
    limit = ct.dt_limit()
    assert baseline._zoh_spectral_radius(ct.kp, ct.kd, ct.ki, 0.98 * limit) < 1
    assert baseline._zoh_spectral_radius(ct.kp, ct.kd, ct.ki, 1.02 * limit) > 1


# =========================================================================== SIL options and diagnostics

def test_dt_warnings():
    """dt against the ZOH stability limit (sampling.dt_limit): the PUMA 560 without its drives' armature far
    above, RM-10 near, planar2 fine."""
    pid6 = make_design("pid", 6)
    puma = load_robot("puma560")
    bare = dataclasses.replace(puma, joints=tuple(dataclasses.replace(j, armature=0.0) for j in puma.joints))
    assert "above" in dt_warnings(bare, pid6, 1e-3)[0]
    assert dt_warnings(puma, pid6, 1e-3) == []
    rm10 = dt_warnings(load_robot("rm10"), pid6, 1e-3)
    assert len(rm10) == 1 and "more than half" in rm10[0]
    assert dt_warnings(PLANAR, make_design("pid", 2), 1e-3) == []
    assert dt_limit(load_robot("rm10"), pid6) == pytest.approx(1.9e-3, rel=0.05)


def test_zoh_limit_with_delay_matches_simulation():
    """planar2's s-loop limit (5.48 ms) halves with a one-sample delay: 2.4 ms stays put, 3.0 ms oscillates."""
    robot = without_torque_limits(PLANAR)
    design = make_design("pid", 2)
    assert dt_limit(robot, design, delay=True) == pytest.approx(dt_limit(robot, design) / 2)
    assert dt_limit(robot, design) == pytest.approx(5.48e-3, rel=0.01)
    late = {}
    for dt in (2.4e-3, 3.0e-3):
        run = run_law(robot, design, Scenario(duration=1.5, transition=1.0, dt=dt, delay=True))
        late[dt] = np.max(np.abs(run.ed[-50:]))
    assert late[2.4e-3] < 1e-2 and late[3.0e-3] > 1.0
    assert "above" in dt_warnings(robot, design, 3.0e-3, delay=True)[0]


def test_noise_is_seeded(pid_design, pid_controller):
    def run(**kw):
        return run_law(PLANAR, pid_design, Scenario(duration=0.3, **kw), controller=pid_controller).q
    a, b, c = run(noise=1e-4, seed=1), run(noise=1e-4, seed=1), run(noise=1e-4, seed=2)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-9
    assert np.max(np.abs(a - run())) > 1e-9


def test_encoder_quantisation():
    scenario = Scenario(quantize=True)
    resolution = encoder_resolution(PLANAR)
    qm, _ = _measure(np.random.default_rng(0), scenario, resolution, np.array([0.1234567, -0.7654321]),
                         np.zeros(2))
    np.testing.assert_allclose(qm / resolution, np.round(qm / resolution), atol=1e-9)
    assert np.all(np.abs(qm - [0.1234567, -0.7654321]) <= resolution / 2 + 1e-15)


def test_delay_saturation_and_holding_warning():
    """Small torque limits: the C saturates (counted), the gravity check warns; a delayed loop still runs."""
    weak = with_torque_limits(PLANAR, (8.0, 30.0))
    assert any("joint 1" in w for w in holding_warnings(weak, weak, Scenario()))
    design = make_design("pid", 2)
    run = run_law(weak, design, Scenario(duration=0.3, transition=0.5, delay=True))
    m = law_metrics(run)
    assert m["saturation_time"][0] > 0 and m["saturation_time"][1] == 0 and m["faults"] == 0
    np.testing.assert_array_equal(run.tau[1:], run.tau_cmd[:-1])  # the delay: applied = previous command
    assert np.all(np.abs(run.tau_cmd[:, 0]) <= 8.0)


# =========================================================================== the command and its output

@pytest.fixture(scope="module")
def cli_output(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "planar2"
    code = main(["simulate", "planar2", "--law", "pid", "--law", "pd", "--law", "ct", "--time", "1.0",
                 "--transition", "1.0", "--payload", "0.1", "--friction", "coulomb", "--noise", "1e-5",
                 "--seed", "3", "--out", str(out), "--quiet"])
    assert code == 0
    return out


def test_cli_writes_figures_summary_and_data(cli_output):
    for name in ("position_errors.png", "speed_errors.png", "torques.png"):
        data = (cli_output / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    for name in ("summary.md", "summary.json", "data.csv", MARKER):
        assert (cli_output / name).stat().st_size > 0
    summary = json.loads((cli_output / "summary.json").read_text())
    assert summary["law_order"] == ["pid", "pd", "ct"] and set(summary["laws"]) == {"pid", "pd", "ct"}
    assert summary["scenario"]["payload"] == 0.1 and summary["scenario"]["friction"]["coulomb"] == [1.2, 0.6]
    assert summary["predictions"]["e_ss"]["pid"] == [0.0, 0.0]
    text = (cli_output / "summary.md").read_text()
    assert "H∞ PID (this paper)" in text and "computed torque + PID" in text and "d_τ" in text
    assert "Host `planar2_step` time" in text and "<p>" not in text


def test_csv_matches_summary(cli_output):
    """Max, RMS and final error and peak torque recomputed from data.csv equal summary.json's."""
    summary = json.loads((cli_output / "summary.json").read_text())
    data = read_csv(cli_output / "data.csv")
    assert list(data) == ["pid", "pd", "ct"]
    for law, columns in data.items():
        m = summary["laws"][law]["metrics"]
        assert len(columns["time"]) == m["samples"] == 1001
        e = np.column_stack([columns["e1"], columns["e2"]])
        tau = np.column_stack([columns["tau1"], columns["tau2"]])
        np.testing.assert_allclose(np.max(np.abs(e), axis=0), m["max_abs_e"], rtol=1e-10)
        np.testing.assert_allclose(np.sqrt(np.mean(e**2, axis=0)), m["rms_e"], rtol=1e-9)
        np.testing.assert_allclose(e[-1], m["final_e"], rtol=1e-10)
        np.testing.assert_allclose(np.max(np.abs(tau), axis=0), m["peak_tau"], rtol=1e-10)
        np.testing.assert_allclose(columns["q1"] - columns["qr1"], columns["e1"], atol=1e-11)


def test_refuses_foreign_directory_and_replaces_its_own(tmp_path, pid_design, pid_controller):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    run = run_law(PLANAR, pid_design, Scenario(duration=0.05), controller=pid_controller)
    result = Simulation(robot=PLANAR, plant=PLANAR, scenario=Scenario(duration=0.05), runs={"pid": run},
                            warnings=[], wall_time=0.0)
    with pytest.raises(HinfgenError, match="refusing"):
        write_results(result, foreign, plots=False)
    assert (foreign / "notes.txt").read_text() == "mine" and len(list(foreign.iterdir())) == 1
    assert main(["simulate", "planar2", "--time", "0.05", "--out", str(foreign), "--quiet"]) == 2
    own = tmp_path / "own"
    write_results(result, own, plots=False)
    (own / "stale.png").write_text("old")  # as if an earlier run had written a figure (it is in the manifest)
    (own / MARKER).write_text((own / MARKER).read_text() + "stale.png\n")
    (own / "notes.txt").write_text("the user's")  # not in the manifest: kept
    write_results(result, own, plots=False)
    assert not (own / "stale.png").exists() and (own / "summary.md").is_file()
    assert (own / "notes.txt").read_text() == "the user's"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


# =========================================================================== slow: the RM-10 experiments

@pytest.fixture(scope="module")
def rm10_paper(tmp_path_factory):
    robot = load_robot("rm10")  # the built-in model with its (assumed) torque limits
    designs = {law: make_design(law, 6) for law in LAWS}
    result = simulate(robot, designs, Scenario())
    out = write_results(result, tmp_path_factory.mktemp("rm10") / "rm10")
    return result, out


@pytest.mark.slow
def test_rm10_paper_experiment(rm10_paper):
    """Quintic 0 → [0.6 −0.3 −0.3 0.6 0.6 0.6] in 4.3 s, DT = 1 ms, exact model: sub-mrad errors, no faults."""
    result, out = rm10_paper
    assert not [w for w in result.warnings if "cannot hold" in w]
    for law, m in result.metrics().items():
        assert m["faults"] == 0 and m["diverged_at"] is None and m["samples"] == 6001
        assert m["saturation_time_any"] == 0
        assert max(m["max_abs_e"]) < 2e-3, (law, m["max_abs_e"])  # measured 0.13 (pid), 0.84 (pd), 0.12 (ct) mrad
        assert max(m["max_abs_ed"]) < 2e-3, (law, m["max_abs_ed"])
    pid, pd = result.metrics()["pid"], result.metrics()["pd"]
    assert max(pid["rms_e"]) < max(pd["rms_e"])
    assert any("more than half" in w for w in result.warnings)
    for name in ("position_errors.png", "speed_errors.png", "torques.png"):
        assert (out / name).read_bytes().startswith(PNG_MAGIC)


@pytest.mark.slow
def test_rm10_disturbed_experiment(tmp_path):
    """The issue's example: 10 kg payload, Karnopp friction, +20 % masses, 1e-4 rad noise, three laws.

    Table 2's r = 1/wu² = 6.25 N m s/rad is soft for this arm (joint 2's s-loop time constant M/r is seconds),
    so the errors are large; the runs must stay bounded and fault-free, and the PID end below the PD. The PD,
    without integral action, sags out of joint 2's range (q2 > 1.57 rad) and diverges: that run fails, the command
    exits 1.
    """
    out = tmp_path / "rm10"
    assert main(["simulate", "rm10", "--payload", "10", "--friction", "coulomb", "--mismatch", "0.2", "--noise",
                 "1e-4", "--law", "pd", "--law", "pid", "--law", "ct", "--out", str(out), "--quiet"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    metrics = {law: summary["laws"][law]["metrics"] for law in summary["law_order"]}
    assert metrics["pd"]["failure"]["reason"] == "position range" and metrics["pd"]["failure"]["joint"] == 2
    assert metrics["pid"]["failure"] is None and metrics["ct"]["failure"] is None
    for law, m in metrics.items():
        assert m["faults"] == 0 and m["samples"] == 6001
    assert metrics["pid"]["diverged_at"] is None and metrics["ct"]["diverged_at"] is None
    assert metrics["pd"]["diverged_at"] > metrics["pd"]["failure"]["time"]  # it leaves the range, then diverges
    pid_end = np.abs(metrics["pid"]["final_e"][:3]).sum()
    pd_end = np.abs(metrics["pd"]["final_e"][:3]).sum()
    assert pid_end < pd_end
    assert summary["predictions"]["e_ss"]["pid"] == [0.0] * 6


@pytest.mark.slow
def test_rm10_sil_agrees_with_the_reference_plant():
    robot = load_robot("rm10")
    design = make_design("pid", 6)
    controller, _ = build_controller(robot, design, 1e-3)
    runs = [run_law(robot, design, Scenario(duration=0.03, plant=backend, payload=5.0),
                        controller=controller) for backend in ("casadi", "reference")]
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-11)


@pytest.mark.slow
def test_stiction_leaves_a_constant_error():
    """Notes §6 friction on the planar arm: PID stops with a small error that does not change for seconds."""
    friction = Friction(coulomb=(0.8, 0.4), static=(1.2, 0.6), viscous=(0.0, 0.0))
    run = run_law(PLANAR, make_design("pid", 2), Scenario(duration=10.0, friction=friction))
    at = {t: run.e[int(round(t / 1e-3))] for t in (5.0, 10.0)}
    assert 1e-6 < np.max(np.abs(at[10.0])) < 1e-3
    np.testing.assert_array_equal(at[5.0], at[10.0])
    assert np.all(run.qd[5000:] == 0)


@pytest.mark.slow
def test_dissipation_notes_setup(pid_design, pid_controller):
    """Notes §5 set-up: quintic in 4.3 s, T = 8 s, RK4 at 1 kHz; x(0) ≠ 0; several γ."""
    run = run_continuous(PLANAR, pid_design, pid_controller, duration=8.0, h=1e-3,
                             disturbance=generic_disturbance, initial_error=(0.1, -0.1))
    for gamma in (0.41, 0.45, 0.5657, 0.8, 2.0, 10.0):
        result = dissipation(pid_design, run, PLANAR, gamma)
        assert result["margin"] >= -1e-9 * result["rhs"], result


# =========================================================================== section 5 as run (--paper)

def test_paper_preset_summary_says_what_ran(tmp_path):
    """--paper: diagonal-model controller, plant friction from the robot file; the claims' section is written."""
    out = tmp_path / "paper"
    assert main(["simulate", "rm10", "--paper", "--time", "0.5", "--no-plots", "--quiet", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller_model_reduction"] == "diagonal"
    assert summary["plant_friction"]["source"] == "robot file of rm10"
    assert summary["plant_friction"]["dead_zone"] == [4.0, 6.0, 3.5, 0.9, 0.6, 0.4]
    assert summary["scenario"]["paper"] is True and summary["scenario"]["dt"] == 1e-3
    assert summary["laws"]["pid"]["design"]["weights"]["wu"] == 0.4 and len(summary["section5"]["joints"]) == 6
    text = (out / "summary.md").read_text()
    assert "## Section 5, claim by claim" in text and "on the diagonal model" in text
    plain = tmp_path / "plain"
    assert main(["simulate", "planar2", "--time", "0.2", "--no-plots", "--quiet", "--out", str(plain)]) == 0
    summary = json.loads((plain / "summary.json").read_text())
    assert summary["controller_model_reduction"] == "full" and summary["plant_friction"] is None
    assert summary["section5"] is None


@pytest.mark.slow
def test_paper_run_claims(tmp_path):
    """The README's figures of `hinfgen simulate rm10 --paper` (10 s): (a) max |e| 0.078 rad (joint 3);
    (b) |e(end)| 7.5e-3 rad on joint 1, five joints stuck; (c) joint 1's command ramps at 0.29 N m/s
    until it breaks away at 9.68 s, where |tau| reaches its dead zone + static friction (10 N m)."""
    out = tmp_path / "paper"
    assert main(["simulate", "rm10", "--paper", "--no-plots", "--quiet", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    claims = summary["section5"]
    assert claims["a_max_abs_e"] == pytest.approx(0.078, rel=0.02) and claims["a_worst_joint"] == 3
    assert claims["b_final_abs_e"] == pytest.approx(7.5e-3, rel=0.02) and claims["b_worst_joint"] == 1
    assert claims["b_joints_stuck_at_end"] == [2, 3, 4, 5, 6]
    first = claims["joints"][0]
    assert first["ramp"] == pytest.approx(0.29, rel=0.03) and first["last_breakaway"] == pytest.approx(9.68, abs=0.02)
    assert 1 in claims["c_joints_with_breakaway"] and first["moves_at_end"]
    data = read_csv(out / "data.csv")["pid"]
    k = int(np.searchsorted(data["time"], first["last_breakaway"]))
    assert abs(data["tau1"][k - 1]) == pytest.approx(4.0 + 6.0, rel=0.01)  # dead zone + static friction of joint 1


@pytest.mark.slow
def test_paper_run_with_friction_compensation(tmp_path):
    """The README's F = 0.8 figures: the feed-forward from q̇_r cuts the largest error during the motion
    (0.078 -> 0.050 rad) but not the final one (7.5e-3 -> 1.4e-2 rad): it vanishes when the reference stops."""
    out = tmp_path / "paper"
    assert main(["simulate", "rm10", "--paper", "--friction-compensation", "0.8", "--no-plots", "--quiet",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["compensation"]["fraction"] == 0.8
    claims = summary["section5"]
    assert claims["a_max_abs_e"] == pytest.approx(0.050, rel=0.02)
    assert claims["b_final_abs_e"] == pytest.approx(0.0142, rel=0.02) and claims["b_worst_joint"] == 2
