"""The γ minimising γ·ρ (hinfgen.design.search, ``hinfgen gains --min-gamma-rho``, docs/theory.md §2(c)).

Particular case: γ·ρ = w1 wu γ² / √(γ² − wu²) is smallest at γ = √2·wu, where it is 2 w1 wu².
General case: against a brute-force grid of fully certified designs (ρ by the inflation rule).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hinfgen.design.closed_form import particular_matrices
from hinfgen.design.general import general_design
from hinfgen.design.search import min_gamma_design
from hinfgen.commands.cli import main
from hinfgen.util.errors import HinfgenError
from hinfgen.design.search import gamma_rho, min_gamma_rho_design


def wtw_2dof(seed=0):
    """WᵀW of a random W for 2 joints: full Q, R and C̄ (cross terms everywhere)."""
    rng = np.random.default_rng(seed)
    W = rng.normal(size=(8, 8))
    WW = W.T @ W / 8 + 0.3 * np.eye(8)
    return WW[:6, :6], WW[6:, 6:], WW[:6, 6:]


@pytest.mark.parametrize("w1,w2,w3,wu", [(0.5, 1.0, 3.0, 0.4), (1.0, 2.0, 0.5, 0.7)])
def test_particular_closed_form(w1, w2, w3, wu):
    Q, R, Cbar = particular_matrices(2, w1, w2, w3, wu)
    d = min_gamma_rho_design(Q, R, Cbar, tol=1e-6)
    gs = d.gamma_search
    assert gs["lower"] <= math.sqrt(2) * wu <= gs["upper"] and gs["upper"] - gs["lower"] <= 1e-6
    assert d.gamma == pytest.approx(math.sqrt(2) * wu, abs=1e-6)
    assert d.gamma_rho == pytest.approx(2 * w1 * wu**2, rel=1e-10)
    assert d.certificate.passed and d.rho_rule == "inflated"


def test_general_2dof_against_brute_force_grid():
    Q, R, Cbar = wtw_2dof()
    bound = math.sqrt(np.linalg.eigvalsh(R).max())
    d = min_gamma_rho_design(Q, R, Cbar, tol=1e-4)
    assert d.certificate.passed and d.gamma > bound
    grid = bound * (1 + np.geomspace(0.02, 3.0, 60))
    certified = []
    for g in grid:
        try:
            certified.append((g, general_design(Q, R, Cbar, g, inflate=True).gamma_rho))
        except HinfgenError:  # a γ without a certified design is not a candidate
            continue
    assert len(certified) >= 50
    g_best, phi_best = min(certified, key=lambda item: item[1])
    assert d.gamma_rho <= phi_best * (1 + 1e-9)
    k = int(np.argmin(np.abs(grid - g_best)))
    assert grid[max(k - 1, 0)] <= d.gamma <= grid[min(k + 1, len(grid) - 1)]
    # the grid's certified designs and the search's cheap φ agree
    assert gamma_rho(Q, R, Cbar, g_best) == pytest.approx(phi_best, rel=1e-12)
    assert d.gamma == pytest.approx(2.1246, abs=1e-4) and d.gamma_rho == pytest.approx(5.528, rel=1e-3)  # README


def test_min_gamma_end_is_far_worse():
    """The README's figures: ρ grows without bound as γ → √λmax(R), where --min-gamma ends."""
    Q, R, Cbar = wtw_2dof()
    bound = math.sqrt(np.linalg.eigvalsh(R).max())
    low = min_gamma_design(Q, R, Cbar, tol=1e-4)
    assert bound == pytest.approx(1.4876, abs=1e-4) and low.gamma == pytest.approx(1.4877, abs=1e-4)
    assert low.gamma_rho == pytest.approx(170, rel=0.01)


def test_cli_text_and_json(capsys, tmp_path):
    Q, R, Cbar = wtw_2dof()
    path = tmp_path / "design.yaml"
    path.write_text(json.dumps({"Q": Q.tolist(), "R": R.tolist(), "Cbar": Cbar.tolist()}))
    assert main(["gains", "planar2", "--weights", str(path), "--min-gamma-rho", "--tol", "1e-3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    gs = data["gamma_search"]
    assert gs["objective"] == "gamma_rho" and gs["tol"] == 1e-3 and gs["upper"] - gs["lower"] <= 1e-3
    assert abs(data["gamma"] - (gs["lower"] + gs["upper"]) / 2) <= 1e-3
    assert min(gs["gamma_rho_lower"], gs["gamma_rho_upper"]) >= data["gamma_rho"] * (1 - 1e-6)
    assert main(["gains", "planar2", "--weights", str(path), "--min-gamma-rho", "--tol", "1e-3"]) == 0
    out = capsys.readouterr().out
    assert "the γ minimising γ·ρ_min(γ)" in out and "tolerance 0.001" in out and "result: CERTIFIED" in out
    with pytest.raises(SystemExit) as exit_info:  # argparse: the two searches are exclusive
        main(["gains", "planar2", "--min-gamma", "--min-gamma-rho"])
    assert exit_info.value.code == 2
