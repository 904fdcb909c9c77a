"""``hinfgen campaign`` on Dask: the same per-run results however it is run, no run lost or run twice,
results a user can act on, and the worst run replayed by ``hinfgen simulate``.

The campaigns are short (0.4-1 s of the paper run, a few dozen runs); each starts a local Dask cluster.
"""
from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from hinfgen.campaign import store
from hinfgen.campaign.engine import client_for, run_batches
from hinfgen.campaign.experiment import prepare
from hinfgen.campaign.results import read_parquet, wilson
from hinfgen.commands.cli import main
from hinfgen.robot.robotfile import load_robot
from hinfgen.sim.perturb import parse_perturbation

PERTURBATION = """\
seed: 7
mass: 0.3
com: 0.01
payload: [0.0, 8.0]
friction: 0.5
encoder_noise: 1.0e-4
delay: [0, 1]
pass: {max_error: 0.1, final_error: 0.1}
"""
RUNS = 24
TIME = "0.4"


@pytest.fixture(scope="module")
def perturb_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("perturb") / "robust.yaml"
    path.write_text(PERTURBATION)
    return path


def campaign(out, perturb_file, *extra) -> int:
    return main(["campaign", "rm10", "--perturb", str(perturb_file), "--runs", str(RUNS), "--time", TIME,
                 "--out", str(out), "--quiet", "--no-plots", *extra])


@pytest.fixture(scope="module")
def reference(tmp_path_factory, perturb_file):
    out = tmp_path_factory.mktemp("campaign") / "one-worker"
    assert campaign(out, perturb_file, "--workers", "1", "--batch", "5") == 0
    return out


def _same_rows(a, b):
    ta, tb = read_parquet(a / "runs.parquet"), read_parquet(b / "runs.parquet")
    assert list(ta) == list(tb)
    for key in ta:
        assert np.array_equal(ta[key], tb[key], equal_nan=ta[key].dtype.kind == "f"), key


def test_results_a_user_can_act_on(reference):
    table = read_parquet(reference / "runs.parquet")
    assert np.array_equal(table["index"], np.arange(RUNS))
    for column in ("payload", "delay", "mass_1", "com_x_1", "viscous_6", "max_error", "final_error",
                   "max_torque_ratio", "saturation_time", "diverged", "passed"):
        assert column in table
    s = json.loads((reference / "summary.json").read_text())
    passed = int(np.count_nonzero(table["passed"]))
    assert (s["runs"], s["passed"]) == (RUNS, passed) and s["pass_rate"] == pytest.approx(passed / RUNS)
    assert s["pass_rate_ci"] == pytest.approx(list(wilson(passed, RUNS)))
    assert 0 < passed < RUNS  # the criteria split this campaign, so correlations exist
    assert s["wall_time"] > 0 and s["failure_correlation"]
    # max |e| is the largest tracking error of the run: never below the error at the end
    assert np.all(table["max_error"] >= table["final_error"])
    assert "pass rate" in (reference / "summary.md").read_text()


def test_wilson_interval_matches_the_textbook():
    lo, hi = wilson(5, 10)  # 95 %: (0.2366, 0.7634)
    assert (lo, hi) == pytest.approx((0.23659, 0.76341), abs=1e-5)


@pytest.mark.slow
def test_bit_identical_across_workers_and_batch_sizes(reference, perturb_file, tmp_path):
    out = tmp_path / "two-workers"
    assert campaign(out, perturb_file, "--workers", "2", "--batch", "3") == 0
    _same_rows(reference, out)


@pytest.mark.slow
def test_killed_then_resumed_loses_nothing_and_runs_nothing_twice(reference, perturb_file, tmp_path):
    out = tmp_path / "killed"
    runs = 4 * RUNS  # long enough for the kill to land mid-campaign on a fast machine
    command = [sys.executable, "-m", "hinfgen", "campaign", "rm10", "--perturb", str(perturb_file), "--runs",
               str(runs), "--time", TIME, "--out", str(out), "--quiet", "--no-plots", "--workers", "1", "--batch", "1"]
    child = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and len(list((out / "batches").glob("*.json"))) < 3:
            time.sleep(0.005)
    finally:
        os.killpg(child.pid, signal.SIGKILL)  # the campaign, its scheduler and its worker: a kill of everything
        child.wait()
    before = {p.name: p.stat().st_mtime_ns for p in (out / "batches").glob("*.json")}
    assert 3 <= len(before) < runs, "the kill must land mid-campaign"
    assert not (out / "runs.parquet").exists()
    assert main(["campaign", "--resume", str(out), "--quiet", "--no-plots", "--workers", "2"]) == 0
    after = {p.name: p.stat().st_mtime_ns for p in (out / "batches").glob("*.json")}
    assert {k: after[k] for k in before} == before  # finished batches were not run again
    assert len(after) == runs
    resumed, expected = read_parquet(out / "runs.parquet"), read_parquet(reference / "runs.parquet")
    assert np.array_equal(resumed["index"], np.arange(runs))
    for key in expected:  # run k depends on (seed, k) alone: the first RUNS runs are the reference's
        assert np.array_equal(resumed[key][:RUNS], expected[key], equal_nan=expected[key].dtype.kind == "f"), key


@pytest.mark.slow
def test_a_killed_worker_loses_no_run(reference, perturb_file):
    perturbation = parse_perturbation(PERTURBATION, "robust.yaml")
    experiment = prepare(load_robot("rm10").with_reduction("diagonal"), perturbation, duration=float(TIME))
    experiment.loop.library_path()
    client = client_for(None, 2)
    rows, killed = [], []

    def on_batch(number, batch_rows, seconds):
        rows.extend(batch_rows)
        if not killed:  # kill one worker process while the other batches are queued or running
            pid = next(iter(client.run(os.getpid).values()))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
    try:
        run_batches(client, experiment, store.batch_indices(RUNS, 1), on_batch)
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert killed
    expected = read_parquet(reference / "runs.parquet")
    got = sorted(rows, key=lambda r: r["index"])
    assert [r["index"] for r in got] == list(range(RUNS))
    assert np.array_equal([r["max_error"] for r in got], expected["max_error"])


@pytest.mark.slow
def test_the_worst_run_replays_in_simulate(reference, tmp_path):
    command = (reference / "worst" / "replay.txt").read_text().splitlines()[-1]
    argv = shlex.split(command)
    assert argv[:2] == ["hinfgen", "simulate"]
    row = json.loads((reference / "worst" / "run.json").read_text())
    assert main(argv[1:] + ["--out", str(tmp_path / "replay"), "--no-plots", "--quiet"]) == 0
    metrics = json.loads((tmp_path / "replay" / "summary.json").read_text())["laws"]["pid"]["metrics"]
    assert max(metrics["max_abs_e"]) == pytest.approx(row["max_error"], abs=1e-9)
    assert max(abs(v) for v in metrics["final_e"]) == pytest.approx(row["final_error"], abs=1e-9)
    motion = (reference / "worst" / "motion.yaml").read_text()
    assert "waypoints:" in motion and "duration:" in motion


def test_the_verdict_is_simulates_and_counts_a_fall_as_diverged():
    """The campaign's verdict is ``sim.verdict.judge`` (the criterion of ``hinfgen simulate``) and the pass criteria."""
    from hinfgen.campaign.experiment import verdict
    from hinfgen.robot.robotfile import load_robot
    from hinfgen.sim.verdict import judge

    criteria = parse_perturbation("pass: {max_error: 0.1, final_error: 0.01}\n", "p.yaml")
    robot = load_robot("rm10")
    t = np.arange(101) * 1e-3
    qr = np.zeros((101, robot.ndof))
    unsaturated = np.zeros_like(qr, dtype=bool)

    def judged(q, qd=None, stopped_at=None):
        return judge(t, q, np.zeros_like(q) if qd is None else qd, qr, unsaturated, robot, stopped_at=stopped_at)

    assert verdict(judged(qr), 0.05, 0.005, criteria) == (False, True)
    assert verdict(judged(qr), 0.05, 0.02, criteria) == (False, False)  # final error too large
    fallen = qr.copy()
    fallen[60:, 1] = -3.0  # joint 2 falls far beyond half its range
    assert verdict(judged(fallen), 3.0, 3.0, criteria) == (True, False)
    assert verdict(judged(qr, stopped_at=0.05), 0.01, 0.001, criteria) == (True, False)  # the loop stopped
    nan = qr.copy()
    nan[50, 0] = np.nan
    assert verdict(judged(nan), float("nan"), 0.0, criteria) == (True, False)


@pytest.mark.slow
def test_a_campaign_runs_a_motion_file_and_its_worst_run_replays(tmp_path):
    """``motion: FILE`` in the perturbation file: every run follows its waypoints (the reference is the
    motion's, checked against the limits), and the worst run replays in ``simulate --motion``."""
    motion = tmp_path / "move.yaml"
    motion.write_text("waypoints:\n  - {time: 0.0, q: [0.1, 0, 0, 0, 0, 0]}\n"
                      "  - {time: 0.3, q: [0.3, -0.2, 0.1, 0, 0.2, 0]}\nduration: 0.4\n")
    perturb = tmp_path / "p.yaml"
    perturb.write_text(PERTURBATION + "motion: move.yaml\n")
    experiment = prepare(load_robot("rm10").with_reduction("diagonal"), parse_perturbation(perturb.read_text(),
                                                                                          str(perturb)))
    assert experiment.duration == pytest.approx(0.4)
    np.testing.assert_allclose(experiment.reference[0, :6], [0.1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(experiment.reference[300, :6], [0.3, -0.2, 0.1, 0, 0.2, 0], atol=1e-12)
    out = tmp_path / "c"
    assert main(["campaign", "rm10", "--perturb", str(perturb), "--runs", "4", "--workers", "1", "--batch", "2",
                 "--out", str(out), "--quiet", "--no-plots"]) == 0
    command = (out / "worst" / "replay.txt").read_text().splitlines()[-1]
    assert "--motion" in command
    row = json.loads((out / "worst" / "run.json").read_text())
    assert main(shlex.split(command)[1:] + ["--out", str(tmp_path / "replay"), "--no-plots", "--quiet"]) == 0
    metrics = json.loads((tmp_path / "replay" / "summary.json").read_text())["laws"]["pid"]["metrics"]
    assert max(metrics["max_abs_e"]) == pytest.approx(row["max_error"], abs=1e-9)
    assert max(abs(v) for v in metrics["final_e"]) == pytest.approx(row["final_error"], abs=1e-9)


def test_a_motion_outside_the_limits_is_refused_before_any_run(tmp_path):
    motion = tmp_path / "far.yaml"
    motion.write_text("waypoints:\n  - {time: 0.0, q: [0, 0, 0, 0, 0, 0]}\n  - {time: 1.0, q: [9, 0, 0, 0, 0, 0]}\n")
    perturb = tmp_path / "p.yaml"
    perturb.write_text("motion: far.yaml\n")
    from hinfgen.util.errors import HinfgenError

    with pytest.raises(HinfgenError, match="joint 1"):
        prepare(load_robot("rm10"), parse_perturbation(perturb.read_text(), str(perturb)))
