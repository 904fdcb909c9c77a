"""The benchmark runs (smoke test on the 2-DOF arm; the real figures come from `make bench`)."""
from __future__ import annotations

import json

import numpy as np

from hinfgen.bench.benchmark import main, table2_design
from hinfgen.bench.config import Config
from hinfgen.bench.harness import input_text, parse_output, random_states
from hinfgen.commands import cli
from hinfgen.robot.robotfile import load_robot

FAST = ["--states", "8", "--batches", "20", "--rounds", "2", "--repeats", "1"]


def test_python_m_bench_writes_the_table_and_json(tmp_path):
    out = tmp_path / "bench"
    assert main(["--robots", "planar2", "--out", str(out), "--skip-sympy", "--skip-pinocchio", *FAST]) == 0
    results = json.loads((out / "results.json").read_text())
    (entry,) = results["robots"]
    assert entry["robot"] == "planar2" and entry["ndof"] == 2
    for name in ("control_law", "step"):
        timing = entry["times"][name]
        assert 0 < timing["p10_ns"] <= timing["median_ns"] <= timing["p90_ns"]
        assert timing["samples"] == 20
    assert entry["ops"]["step"]["total"] >= entry["ops"]["law"]["total"] > 0
    assert entry["object_bytes"]["x86_64"]["control_law"] > 0
    assert entry["check"]["hinfgen_vs_reference"] <= 1e-10  # the bound bench/README.md states
    assert entry["seconds"]["hinfgen_generate_cli"] > 0 and entry["seconds"]["sympy_derive"] is None
    table = (out / "results.md").read_text()
    assert "`<p>_control_law`" in table and "planar2 (2-DOF)" in table and "skipped" in table


def test_hinfgen_bench_command_prints_json(capsys):
    assert cli.main(["bench", "planar2", "--skip-pinocchio", "--skip-generate", "--json", *FAST]) == 0
    results = json.loads(capsys.readouterr().out)
    assert [r["robot"] for r in results["robots"]] == ["planar2"]
    assert results["robots"][0]["times"]["step"]["median_ns"] > 0


def test_input_file_holds_the_robot_the_gains_and_the_states():
    robot = load_robot("puma560")
    design = table2_design(robot.ndof)
    states = random_states(robot, 3, seed=1)
    config = Config(batches=7, rounds=1, warmup=0, check_states=5)
    text = input_text(robot, design, states, config)
    tokens = text.split()
    assert tokens[:4] == ["hinfbench", "1", "ndof", "6"]
    scalar = tokens.index("scalar")
    assert tokens[scalar + 1:scalar + 5] == ["1", "4.0", "6.0", "6.25"]  # Table 2: a, b, r
    assert tokens[-9:] == ["batches", "7", "rounds", "1", "warmup", "0", "ncheck", "3", "end"]
    for k, joint in enumerate(robot.joints):
        lo, hi = joint.limits.position
        assert np.all((lo <= states[:, k]) & (states[:, k] <= hi))


def test_harness_output_is_parsed():
    parsed = parse_output("prefix puma560\ncheck pin_rnea2_route 1e-16\n"
                                "time control_law 300 290 320 305 280 2000\n")
    assert parsed["info"] == {"prefix": "puma560"}
    assert parsed["harness_checks"] == {"pin_rnea2_route": 1e-16}
    assert parsed["times"]["control_law"]["median_ns"] == 300.0
    assert parsed["times"]["control_law"]["samples"] == 2000
