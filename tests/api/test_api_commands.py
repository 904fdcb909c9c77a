"""The commands are thin wrappers of the API: the same inputs through ``hinfgen.<function>`` and through
``hinfgen <command>`` give the same bytes, the same design and the same run."""
from __future__ import annotations

import json

import numpy as np
import pytest

import hinfgen
from hinfgen.commands.cli import main
from hinfgen.design.synthesis import Synthesis
from hinfgen.util.errors import HinfgenError


def test_synthesise_is_what_gains_json_prints(capsys):
    synthesis = hinfgen.synthesise("planar2", dt=2e-3, wu=0.5)
    assert isinstance(synthesis, Synthesis) and synthesis.design.r == pytest.approx(1 / 0.5**2)
    assert main(["gains", "planar2", "--dt", "2e-3", "--wu", "0.5", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["synthesis"] == json.loads(json.dumps(synthesis.to_dict()))
    assert printed["gamma"] == synthesis.design.gamma
    assert hinfgen.gains("planar2", dt=2e-3, wu=0.5).to_dict() == synthesis.design.to_dict()


def test_generate_writes_the_bytes_of_the_command(tmp_path, capsys):
    motion = tmp_path / "move.yaml"
    motion.write_text("waypoints:\n  - {time: 0.0, q: [0.0, 0.0]}\n  - {time: 2.0, q: [0.4, -0.2]}\n")
    out = hinfgen.generate("planar2", out=tmp_path / "api", motion=motion, wu=0.5, friction_compensation=0.5)
    assert main(["generate", "planar2", "--out", str(tmp_path / "cli"), "--motion", str(motion), "--wu", "0.5",
                 "--friction-compensation", "0.5"]) == 0
    err = capsys.readouterr().err
    files = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert files == sorted(p.name for p in (tmp_path / "api").iterdir()) and "MISRA.md" in files
    for name in files:
        assert (tmp_path / "api" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    assert out.synthesis.choice == "as given (command line)" and out.motion == f"the motion of {motion}"
    assert out.misra is not None and not out.misra.missing
    (warning,) = [w for w in out.warnings if "adds nothing" in w]  # planar2 has no friction to compensate
    assert warning in err
    header = (tmp_path / "api" / "planar2_hinf.h").read_text()
    assert " * weights: as given (command line)\n * sampled-data check at dt = 0.001 s: stable for dt < " in header


def test_generate_takes_a_synthesis_or_a_design_but_not_a_design_and_weights(tmp_path):
    synthesis = hinfgen.synthesise("planar2")
    written = hinfgen.generate("planar2", synthesis, tmp_path / "s", misra=False)
    assert written.synthesis is synthesis and "MISRA.md" not in written.files
    default = hinfgen.generate("planar2", out=tmp_path / "d", misra=False)
    for name in written.files:
        assert (tmp_path / "s" / name).read_bytes() == (tmp_path / "d" / name).read_bytes(), name
    with pytest.raises(HinfgenError, match=r"give a design or the options to make one \(wu\), not both"):
        hinfgen.generate("planar2", synthesis.design, tmp_path / "x", wu=0.5)
    assert not (tmp_path / "x").exists()


def test_simulate_runs_what_the_command_runs(tmp_path):
    options = dict(laws=("pid", "ct"), duration=0.6, payload=0.3, noise=1e-5, plots=False)
    result = hinfgen.simulate("planar2", out=tmp_path / "api", **options)
    assert main(["simulate", "planar2", "--law", "pid", "--law", "ct", "--time", "0.6", "--payload", "0.3",
                 "--noise", "1e-5", "--no-plots", "--quiet", "--out", str(tmp_path / "cli")]) == 0
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert not result.failed and set(result.choices) == {"pid"} and "Table 2" in result.choices["pid"]
    assert result.duration == 0.6 and result.directory == tmp_path / "api"
    for law in ("pid", "ct"):
        assert np.array_equal(result.metrics[law]["max_abs_e"], summary["laws"][law]["metrics"]["max_abs_e"]), law
    api_data = (tmp_path / "api" / "data.csv").read_bytes()
    assert api_data == (tmp_path / "cli" / "data.csv").read_bytes()
