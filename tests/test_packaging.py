"""The wheel ships the templates and the built-in robots: install it cleanly and generate elsewhere."""
from __future__ import annotations

import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_wheel_installs_and_generates_from_another_directory(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", str(wheels),
                    str(ROOT)], check=True, cwd=tmp_path)
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    (wheel,) = wheels.glob("hinfgen-*.whl")
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", str(wheel)], check=True, cwd=tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    result = subprocess.run([str(env_dir / "bin" / "hinfgen"), "generate", "rm10", "--out", str(tmp_path / "x")],
                            cwd=work, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    files = sorted(p.name for p in (tmp_path / "x").iterdir())
    assert {"rm10_hinf.h", "rm10_hinf.c", "rm10_traj.h", "rm10_traj.c", "Makefile"} <= set(files)
    build = subprocess.run(["make", "-s", "-C", str(tmp_path / "x")], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
