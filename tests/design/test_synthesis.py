"""``design.synthesise``: default weights for the robot and dt, refusal of unstable designs, and the commands."""
from __future__ import annotations

import dataclasses
import json

import pytest

from hinfgen.commands.cli import main
from hinfgen.design import sampling
from hinfgen.design.synthesis import design_of_weights, synthesise
from hinfgen.design.weights import ParticularWeights, table2
from hinfgen.robot.robotfile import load_robot
from hinfgen.util.errors import HinfgenError


def bare(robot):
    """The robot without its drives' armature."""
    return dataclasses.replace(robot, joints=tuple(dataclasses.replace(j, armature=0.0) for j in robot.joints))


def test_rm10_keeps_table2_with_a_thin_margin_warning():
    result = synthesise(load_robot("rm10"), 1e-3)
    assert result.design.weights == {"form": "particular", "w1": 0.5, "w2": 1.0, "w3": 3.0, "wu": 0.4}
    assert "Table 2" in result.choice
    assert result.sampled.thin and len(result.warnings) == 1 and "more than half" in result.warnings[0]
    assert any("J_m G^2" in note for note in result.notes)  # the RM-10's rotor inertias are unknown


def test_puma_with_its_drives_keeps_table2_without_notes():
    result = synthesise(load_robot("puma560"), 1e-3)
    assert result.design.weights["wu"] == 0.4
    assert result.notes == () and result.warnings == ()


def test_bare_puma_gets_the_smallest_wu_that_passes_with_margin():
    robot = bare(load_robot("puma560"))
    result = synthesise(robot, 1e-3)
    wu = result.design.weights["wu"]
    assert wu > 0.4 and result.sampled.margin >= sampling.WARN_MARGIN
    assert (result.design.weights["w1"], result.design.weights["w2"], result.design.weights["w3"]) == (0.5, 1.0, 3.0)
    assert f"wu = {wu:g}" in result.choice and "Table 2" in result.choice
    smaller = [w for w in sampling_ladder() if 0.4 <= w < wu][-1]
    below = synthesise(robot, 1e-3, ParticularWeights(0.5, 1.0, 3.0, smaller), allow_unstable=True)
    assert below.sampled.margin < sampling.WARN_MARGIN


def sampling_ladder():
    from hinfgen.design.synthesis import WU_LADDER

    assert WU_LADDER[0] == 0.4 and all(float(f"{w:.2g}") == w for w in WU_LADDER)
    return WU_LADDER


def test_explicit_unstable_weights_are_refused_with_remedies():
    robot = load_robot("rm10")
    with pytest.raises(HinfgenError) as err:
        synthesise(robot, 2e-3, ParticularWeights(0.5, 1.0, 3.0, 0.1))
    text = str(err.value)
    assert "unstable at dt = 0.002 s" in text and "--dt " in text and "--wu " in text and "armature" in text
    limit = float(text.split("only for dt < ")[1].split(" s")[0])
    assert limit < 2e-3
    wu = float(text.split("--wu ")[1].split()[0])
    assert synthesise(robot, 2e-3, ParticularWeights(0.5, 1.0, 3.0, wu)).sampled.margin >= sampling.WARN_MARGIN


def test_allow_unstable_goes_on_and_says_so():
    result = synthesise(load_robot("rm10"), 2e-3, ParticularWeights(0.5, 1.0, 3.0, 0.1), allow_unstable=True)
    assert result.allowed_unstable and not result.sampled.stable
    assert "UNSTABLE" in result.warnings[0] and any("UNSTABLE" in line for line in result.lines())


def test_pd_default_is_checked_too():
    result = synthesise(load_robot("planar2"), 1e-3, law="pd")
    assert result.design.law == "pd" and result.design.weights["wu"] == table2("pd").wu
    assert result.sampled.stable


def test_gains_prints_the_check_and_refuses(capsys):
    assert main(["gains", "planar2", "--dt", "0.001"]) == 0
    out = capsys.readouterr().out
    assert "weights: Table 2" in out and "zero-order-hold loop stable at dt" in out and "sampled-data check" in out
    assert main(["gains", "rm10", "--wu", "0.1", "--dt", "0.002"]) == 2
    assert "unstable at dt = 0.002 s" in capsys.readouterr().err
    assert main(["gains", "rm10", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["synthesis"]["sampled_data"]["dt_limit"] == sampling.check(
        load_robot("rm10"), synthesise(load_robot("rm10"), 1e-3).design, 1e-3).dt_limit


def test_generate_refuses_unstable_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "ctrl"
    assert main(["generate", "rm10", "--wu", "0.1", "--dt", "0.002", "--out", str(out)]) == 2
    assert not out.exists()
    assert "What works" in capsys.readouterr().err
    assert main(["generate", "rm10", "--wu", "0.1", "--dt", "0.002", "--allow-unstable", "--out", str(out)]) == 0
    header = (out / "rm10_hinf.h").read_text()
    assert "UNSTABLE at this sample time, generated on request (--allow-unstable)" in header
    assert "unstable" in header and "sampled-data check at dt = 0.002 s" in header


def test_simulate_refuses_unstable_before_running(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["simulate", "rm10", "--wu", "0.1", "--dt", "0.002", "--time", "0.05", "--quiet", "--no-plots",
                 "--out", str(out)]) == 2
    assert not out.exists() and "What works" in capsys.readouterr().err


def test_a_gamma_search_of_pid_weights_without_w3_says_what_is_missing():
    weights = ParticularWeights(0.5, 1.0, None, 0.4)  # law pid, no integral weight
    with pytest.raises(HinfgenError, match="--min-gamma: the PID law needs w3"):
        design_of_weights(6, weights, search="min-gamma")
