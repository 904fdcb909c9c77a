"""The ``hinfgen`` command's wiring: the table of sub-commands, lazy imports, ``--help`` and ``--version``.

Start-up *time* is measured by ``make bench`` (``hinfgen/bench/cli_startup.py``, ``bench/cli.md``);
what is tested here is the property that makes it short: which libraries a process has loaded.
"""
from __future__ import annotations

import argparse
import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import hinfgen
from hinfgen.commands import cli

COMMANDS_DIR = Path(hinfgen.__file__).resolve().parent / "commands"

#: Libraries that take a noticeable time to import and that no ``--help`` or ``--check`` needs.
HEAVY = ("casadi", "sympy", "scipy", "matplotlib", "mujoco", "cvxpy", "yourdfpy", "jinja2", "cffi")


def loaded_after(code: str) -> list[str]:
    """The HEAVY (and numpy) modules a fresh interpreter has loaded after running ``code``."""
    probe = (f"import sys\n{code}\nimport json\n"
             f"print(json.dumps(sorted(m for m in {list(HEAVY) + ['numpy']!r} if m in sys.modules)))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def modules_with_register() -> set[str]:
    """The modules of hinfgen/commands that define ``register`` (a sub-command each)."""
    found = set()
    for path in COMMANDS_DIR.glob("*.py"):
        tree = ast.parse(path.read_text())
        if any(isinstance(node, ast.FunctionDef) and node.name == "register" for node in tree.body):
            found.add(path.stem)
    return found


def test_the_table_names_every_sub_command_with_the_help_its_module_registers():
    assert {module for module, _ in cli.COMMANDS.values()} == modules_with_register()
    for name, (_, helptext) in cli.COMMANDS.items():
        parser = argparse.ArgumentParser()
        sub = parser.add_subparsers()
        cli.command_module(name).register(sub)
        (action,) = sub._choices_actions
        assert (action.dest, action.help) == (name, helptext)


def test_help_lists_every_sub_command_with_its_one_line_help(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--help"])
    assert stop.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for name, (_, helptext) in cli.COMMANDS.items():
        assert f"{name} {' '.join(helptext.split())}" in text


def test_version_and_a_sub_commands_own_help(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--version"])
    assert capsys.readouterr().out.strip() == f"hinfgen {hinfgen.__version__}"
    with pytest.raises(SystemExit):
        cli.main(["model", "--help"])
    assert "--backend {casadi,sympy}" in capsys.readouterr().out


def test_an_unknown_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["modle", "rm10"])
    assert stop.value.code == 2
    assert "invalid choice: 'modle'" in capsys.readouterr().err


def test_importing_the_command_line_loads_no_numerical_library():
    assert loaded_after("import hinfgen.commands.cli") == []
    assert loaded_after("import hinfgen") == []


def test_help_loads_no_numerical_library():
    assert loaded_after("from hinfgen.commands.cli import main\ntry:\n    main(['--help'])\n"
                        "except SystemExit:\n    pass") == []


def test_model_check_loads_no_symbolic_or_optimisation_library():
    assert loaded_after("from hinfgen.commands.cli import main\nassert main(['model', 'rm10', '--check']) == 0") \
        == ["numpy"]


def test_the_model_commands_backends_are_the_symbolic_ones():
    from hinfgen.commands.model import BACKENDS
    from hinfgen.dynamics.symbolic import BACKENDS as SYMBOLIC

    assert BACKENDS == SYMBOLIC
