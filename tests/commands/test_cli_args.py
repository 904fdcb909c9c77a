"""The command line's own parsing: negative numbers are values, in every form a user types them."""
from __future__ import annotations

import pytest

from hinfgen.commands.cli import build_parser, main


@pytest.mark.parametrize("text", ["-1e-3", "-1E-3", "-0.001", "-.001", "-1", "-1.", "-2e+1"])
def test_a_negative_number_is_a_value_not_an_option(text):
    args = build_parser("simulate").parse_args(["simulate", "rm10", "--dt", text, "--qf", "0.6", text, "1e-3",
                                      "--initial-error", text])
    assert args.dt == float(text) and args.qf == [0.6, float(text), 1e-3] and args.initial_error == [float(text)]


def test_a_negative_sample_time_is_refused_by_the_command_not_by_argparse(capsys):
    assert main(["generate", "planar2", "--dt", "-1e-3", "--out", "/proc/hinfgen-never"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hinfgen generate: error: ") and "expected one argument" not in err


def test_an_unknown_option_is_still_one():
    with pytest.raises(SystemExit):
        build_parser("simulate").parse_args(["simulate", "rm10", "--dt", "-x"])
