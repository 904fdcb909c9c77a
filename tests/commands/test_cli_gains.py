"""``hinfgen gains`` through ``hinfgen.commands.cli.main``: the report, --json, and exit code 2 on bad input."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from hinfgen.commands.cli import main

GAMMA = 0.6


def general_weights(n=2, rho=0.3, gamma=GAMMA):
    """Full weights with cross terms whose Q1 lies on the (1,1) constraint at γ (docs/theory.md §2 step 1)."""
    R = np.diag([0.16, 0.25, 0.2, 0.18, 0.22, 0.3][:n])
    A = np.linalg.inv(R) - np.eye(n) / gamma**2
    rng = np.random.default_rng(42)
    Cbar = np.zeros((3 * n, n))
    Cbar[n:] = 0.02 * rng.normal(size=(2 * n, n))
    Q = np.zeros((3 * n, 3 * n))
    Q[:n, :n] = rho**2 * A
    B = 0.05 * rng.normal(size=(2 * n, 2 * n))
    Q[n:, n:] = np.diag([1.0] * n + [9.0] * n) + B @ B.T
    Q[:n, n:] = 0.02 * rng.normal(size=(n, 2 * n))
    Q[n:, :n] = Q[:n, n:].T
    Q = (Q + Q.T) / 2 + Cbar @ np.linalg.solve(R, Cbar.T)
    return Q, R, Cbar


def write(tmp_path, doc, name="design.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, default_flow_style=None, sort_keys=False, width=10000))
    return str(path)


def general_file(tmp_path, n=2, **extra):
    Q, R, Cbar = general_weights(n)
    return write(tmp_path, {"Q": Q.tolist(), "R": R.tolist(), "Cbar": Cbar.tolist(), **extra})


def run(capsys, *argv):
    code = main(["gains", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def fails(capsys, *argv):
    code, out, err = run(capsys, *argv)
    assert code == 2, (out, err)
    assert "Traceback" not in err
    assert err.startswith("hinfgen gains: error: ")
    return err


def test_default_is_table2(capsys):
    code, out, err = run(capsys, "rm10")
    assert code == 0
    assert "(n = 6), PID law" in out
    assert "a = √(w2² + 2 w1 w3)/w1 = 4" in out
    assert "b = w3/w1 = 6" in out and "r = 1/wu² = 6.25" in out
    assert "K_D = a M + C + r I      = 4 M + C + 6.25 I" in out
    assert "K_P = b M + a (C + r I)  = 6 M + 4 C + 25 I" in out
    assert "K_I = b (C + r I)        = 6 C + 37.5 I" in out
    assert "0.584524 (×6), 6.41548 (×6)" in out
    assert "-2 ± 1.41421j (×6)" in out
    assert "γ·ρ = 0.16" in out
    assert out.rstrip().endswith("result: CERTIFIED")


def test_explicit_weights_equal_default(capsys):
    _, default, _ = run(capsys, "rm10", "--json")
    code, explicit, _ = run(capsys, "rm10", "--w1", "0.5", "--w2", "1", "--w3", "3", "--wu", "0.4", "--json")
    assert code == 0
    a, b = json.loads(default), json.loads(explicit)
    assert a["ku"] == b["ku"] and a["a2"] == b["a2"] and a["gamma"] == b["gamma"]


def test_json(capsys):
    code, out, _ = run(capsys, "planar2", "--json", "--gamma", "1.0")
    assert code == 0
    data = json.loads(out)
    assert list(data) == sorted(data)
    assert data["robot"]["name"] == "planar2" and data["n"] == 2
    assert (data["a"], data["b"], data["r"]) == (4.0, 6.0, 6.25)
    assert data["gamma"] == 1.0 and data["certificate"]["passed"] is True
    assert {c["name"] for c in data["certificate"]["checks"]} >= {
        "eq15_residual", "storage_positive", "R_positive", "schur_positive", "gamma_bound", "filter_hurwitz"}
    assert data["certificate"]["gamma_rho"] == pytest.approx(data["gamma"] * data["rho"])


def test_pd_law(capsys):
    code, out, _ = run(capsys, "planar2", "--law", "pd")
    assert code == 0
    assert "PD law" in out and "K_I = 0" in out
    assert "K_D = (w2/w1) M + C + r I  = 2 M + C + 6.25 I" in out
    assert "K_P = (w2/w1) (C + r I)    = 2 C + 12.5 I" in out
    assert "ku = 6.25 [I, 2 I, 0]" in out
    code, out, _ = run(capsys, "planar2", "--law", "pd", "--json")
    data = json.loads(out)
    assert data["law"] == "pd" and data["a3"] == [[0.0, 0.0], [0.0, 0.0]]


def test_general_weights_file(capsys, tmp_path):
    path = general_file(tmp_path)
    code, out, err = run(capsys, "planar2", "--weights", path, "--gamma", str(GAMMA))
    assert code == 0, err
    assert "general case" in out and "ρ         0.3" in out
    assert "K_D = M a2 + C + ku_D" in out
    assert "result: CERTIFIED" in out
    # the file's gamma is used when --gamma is absent
    path = general_file(tmp_path, gamma=GAMMA)
    code, out2, _ = run(capsys, "planar2", "--weights", path)
    assert code == 0 and out2 == out


def test_general_inflate_and_min_gamma(capsys, tmp_path):
    path = general_file(tmp_path)
    err = fails(capsys, "planar2", "--weights", path, "--gamma", "0.9")
    assert "the weights admit no ρ at γ = 0.9" in err and "--inflate" in err
    code, out, _ = run(capsys, "planar2", "--weights", path, "--gamma", "0.9", "--inflate")
    assert code == 0 and "inflation rule" in out and "HJ inequality" in out
    code, out, _ = run(capsys, "planar2", "--weights", path, "--min-gamma", "--tol", "1e-3", "--json")
    assert code == 0
    data = json.loads(out)
    gs = data["gamma_search"]
    assert gs["lower"] < data["gamma"] == gs["upper"] <= gs["lower"] + 1e-3 and gs["tol"] == 1e-3
    assert data["gamma"] > 0.5  # √λmax(R)
    assert data["certificate"]["passed"]


def test_particular_weights_file(capsys, tmp_path):
    path = write(tmp_path, {"w1": 0.5, "w2": 1, "w3": 3, "wu": 0.4, "gamma": 2.0})
    code, out, _ = run(capsys, "planar2", "--weights", path, "--json")
    assert code == 0 and json.loads(out)["gamma"] == 2.0


@pytest.mark.parametrize("argv,message", [
    (["--wu", "0"], "wu must be a positive number, got 0"),
    (["--w1", "-1"], "w1 must be a positive number"),
    (["--w2", "nan"], "w2 must be a positive number"),
    (["--gamma", "0.4"], "γ must exceed w_u"),
    (["--gamma", "0.1", "--law", "pd"], "γ must exceed w_u"),
    (["--law", "pd", "--w3", "2"], "--w3 weights the integral error"),
    (["--inflate"], "--inflate applies to a general weights file"),
    (["--min-gamma", "--law", "pd"], "--min-gamma uses the general PID algorithm"),
    (["--weights", "/nonexistent/w.yaml"], "cannot read the weights file"),
])
def test_refusals(capsys, argv, message):
    err = fails(capsys, "planar2", *argv)
    assert message in err


def test_refusal_weights_and_flags(capsys, tmp_path):
    err = fails(capsys, "planar2", "--weights", general_file(tmp_path), "--w1", "1")
    assert "give either --weights or --w1, not both" in err


def test_refusal_general_without_gamma(capsys, tmp_path):
    err = fails(capsys, "planar2", "--weights", general_file(tmp_path))
    assert "the general case needs gamma" in err


def test_refusal_wrong_size_for_robot(capsys, tmp_path):
    err = fails(capsys, "rm10", "--weights", general_file(tmp_path), "--gamma", "0.6")
    assert "Q: must be a 18×18 matrix (3n × 3n for n = 6 joints)" in err
    assert "R: must be a 6×6 matrix" in err and "Cbar: must be a 18×6 matrix" in err
    assert "design.yaml:" in err


def test_refusal_nonsymmetric_and_indefinite(capsys, tmp_path):
    Q, R, Cbar = general_weights()
    Qbad = Q.copy()
    Qbad[1, 4] += 0.5
    path = write(tmp_path, {"Q": Qbad.tolist(), "R": R.tolist(), "gamma": GAMMA}, "nonsym.yaml")
    err = fails(capsys, "planar2", "--weights", path)
    assert "nonsym.yaml:3: Q[1][4]: Q is not symmetric" in err
    path = write(tmp_path, {"Q": Q.tolist(), "R": [[0.16, 0.01], [0.0, 0.25]], "gamma": GAMMA}, "rsym.yaml")
    err = fails(capsys, "planar2", "--weights", path)
    assert "rsym.yaml:9: R[0][1]: R is not symmetric" in err
    path = write(tmp_path, {"Q": Q.tolist(), "R": [[0.16, 0.0], [0.0, -0.2]], "gamma": GAMMA}, "indef.yaml")
    err = fails(capsys, "planar2", "--weights", path)
    assert "indef.yaml:9: R: must be positive definite (R > 0), smallest eigenvalue -0.2" in err
    Qneg = Q.copy()
    Qneg[4, 4] = -1.0
    path = write(tmp_path, {"Q": Qneg.tolist(), "R": R.tolist(), "gamma": GAMMA}, "qneg.yaml")
    err = fails(capsys, "planar2", "--weights", path)
    assert "qneg.yaml:2: Q: Q must be positive definite" in err


def test_refusal_bad_gamma_in_file(capsys, tmp_path):
    path = tmp_path / "design.yaml"
    path.write_text("w1: 0.5\nw2: 1\nw3: 3\nwu: 0.4\ngamma: 0.2\n")
    err = fails(capsys, "planar2", "--weights", str(path))
    assert "design.yaml:5: gamma: must exceed wu = 0.4" in err


def test_gamma_and_min_gamma_are_exclusive(capsys):
    with pytest.raises(SystemExit) as info:
        main(["gains", "planar2", "--gamma", "1", "--min-gamma"])
    assert info.value.code == 2
