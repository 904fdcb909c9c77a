"""The falsifier (campaign.falsify, ``hinfgen falsify``): the certified bound γ·ρ holds in continuous time,
a deliberately wrong plant breaks it, CMA-ES beats random search and approaches the H∞ norm of the
linearised loop, and ``hinfgen simulate --disturbance`` replays the worst disturbance's ratio."""
from __future__ import annotations

import dataclasses
import json
import shlex

import pytest

from hinfgen.campaign import falsify as fz
from hinfgen.commands.cli import main
from hinfgen.robot.robotfile import load_robot

SHORT = dict(horizon=1.0, tail=0.5, pieces=4, h=5e-4)


def heavier(robot, k):
    return dataclasses.replace(robot, joints=tuple(dataclasses.replace(j, mass=j.mass * k, inertia=j.inertia * k)
                                                   for j in robot.joints))


@pytest.mark.parametrize("name", ["planar2", "puma560", "rm10"])
def test_never_above_the_bound_in_continuous_time_on_the_builtins(name):
    """The exact model (each built-in's full model: the certificate's set-up), small budgets of both searches."""
    falsifier = fz.prepare(load_robot(name), amplitude=0.2, **SHORT)
    evaluate = fz.Evaluator(falsifier)
    best, _ = fz.cma_search(evaluate, "continuous", 12, seed=1)
    random, _ = fz.random_search(evaluate, "continuous", 6, seed=1)
    assert 0 < max(best, random) <= falsifier.bound


def test_finds_the_planted_violation():
    """The controller's model is three times lighter than the plant: the bound no longer applies, and the
    falsifier says so (in continuous time and at dt)."""
    robot = load_robot("planar2")
    falsifier = fz.prepare(robot, plant=heavier(robot, 3.0), amplitude=0.2, **SHORT)
    evaluate = fz.Evaluator(falsifier)
    best, _ = fz.cma_search(evaluate, "continuous", 12, seed=1)
    sampled, _ = fz.cma_search(evaluate, "sampled", 12, seed=1)
    assert best > falsifier.bound and sampled > falsifier.bound


@pytest.mark.slow
def test_cma_beats_random_search_and_approaches_the_linearisation():
    """At a held posture with a tiny disturbance the loop is linear: the best ratio must come close to
    (and stay below) ‖G‖∞ of the linearisation, and beat a random search with the same budget."""
    robot = load_robot("planar2")
    falsifier = fz.prepare(robot, posture=[0.6, -0.3], amplitude=1e-5, horizon=8.0, tail=4.0, pieces=4, h=1e-3)
    norm, _ = fz.hinf_norm_of_linearisation(falsifier)
    assert norm <= falsifier.bound
    evaluate = fz.Evaluator(falsifier)
    best, _ = fz.cma_search(evaluate, "continuous", 120, seed=0)
    random, _ = fz.random_search(evaluate, "continuous", 120, seed=0)
    assert random < best <= norm * (1 + 1e-4)
    assert best >= 0.95 * norm


@pytest.mark.slow
def test_the_worst_disturbance_replays_in_simulate(tmp_path):
    out = tmp_path / "falsify"
    assert main(["falsify", "planar2", "--budget", "8", "--out", str(out), "--horizon", "1", "--tail", "0.5",
                 "--pieces", "4", "--step", "5e-4", "--workers", "1", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("best_ratio", "bound", "simulations", "random_search_ratio"):
        assert key in summary
    assert summary["simulations"] == 24 and summary["best_ratio"] <= summary["bound"]
    argv = shlex.split(summary["replay"])
    assert main(argv[1:] + ["--out", str(tmp_path / "replay"), "--no-plots", "--quiet"]) == 0
    replayed = json.loads((tmp_path / "replay" / "disturbance_ratio.json").read_text())["pid"]
    assert replayed["bound"] == pytest.approx(summary["bound"], rel=1e-12)
    assert replayed["ratio"] == pytest.approx(summary["sampled_best_ratio"], rel=1e-9)
