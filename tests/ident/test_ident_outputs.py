"""What ``excite`` and ``identify`` write: through util/outdir (atomic), the destination checked
before the long computation, messages naming the user's path (never a staging file)."""
from __future__ import annotations

import numpy as np
import pytest

from hinfgen.commands import excite as excite_command
from hinfgen.commands import identify as identify_command
from hinfgen.commands.cli import main
from hinfgen.ident.excitation import Fourier, write_excitation
from hinfgen.ident.measurements import write_measurement
from hinfgen.util.errors import HinfgenError


def never(*args, **kwargs):
    raise AssertionError("the long computation started before the output was checked")


@pytest.fixture()
def a_file(tmp_path):
    path = tmp_path / "plain.txt"
    path.write_text("not a directory\n")
    return path


@pytest.mark.parametrize("command", ["excite", "identify"])
@pytest.mark.parametrize("where", ["under_a_file", "a_directory"])
def test_an_unwritable_output_is_refused_before_the_computation(tmp_path, capsys, monkeypatch, a_file, command,
                                                                where):
    monkeypatch.setattr(excite_command, "optimise", never)
    monkeypatch.setattr(identify_command, "identify", never)
    monkeypatch.setattr(identify_command, "read_measurement", never)
    out = a_file / "out.yaml" if where == "under_a_file" else tmp_path / "dir.yaml"
    if where == "a_directory":
        out.mkdir()
    args = ["excite", "planar2", "--out", str(out)] if command == "excite" else \
        ["identify", "planar2", "run.csv", "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert str(out) in err and ".tmp" not in err
    left = ["dir.yaml", "plain.txt"] if where == "a_directory" else ["plain.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == left


def test_identify_checks_its_report_figure_too(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(identify_command, "identify", never)
    monkeypatch.setattr(identify_command, "read_measurement", never)
    (tmp_path / "robot_id_report.png").mkdir()  # the figure's name, derived from --out, is taken
    assert main(["identify", "planar2", "run.csv", "--out", str(tmp_path / "robot_id.yaml")]) == 2
    assert str(tmp_path / "robot_id_report.png") in capsys.readouterr().err


def test_writers_go_through_outdir_and_name_the_users_path(tmp_path, a_file):
    fourier = Fourier(1.0, np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)))
    for write in (lambda p: write_excitation(p, "r", fourier, 1.0, {}),
                  lambda p: write_measurement(p, [0.0, 1.0], [[0.0], [1.0]], [[0.0], [1.0]])):
        with pytest.raises(HinfgenError) as error:
            write(a_file / "x.out")
        assert str(a_file / "x.out") in str(error.value) and ".tmp" not in str(error.value)
        write(tmp_path / "sub" / "x.out")  # a missing parent is created
        assert (tmp_path / "sub" / "x.out").is_file()
        assert [p.name for p in (tmp_path / "sub").iterdir()] == ["x.out"]  # no staging file left
