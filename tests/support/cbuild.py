"""Compiling generated C in the tests: the strict warning flags and one compile per source file."""
from __future__ import annotations

import subprocess
from pathlib import Path


STRICT = ["-Wall", "-Wextra", "-Werror", "-pedantic"]


def compile_c(directory: Path, compiler: str, std: str, opt: str, precision: str, out: Path) -> None:
    flags = [f"-std={std}", opt, *STRICT] + (["-Wdouble-promotion"] if precision == "float" else [])
    for source in sorted(directory.glob("*.c")):
        result = subprocess.run([compiler, *flags, "-c", str(source), "-o", str(out / (source.stem + ".o"))],
                                capture_output=True, text=True)
        assert result.returncode == 0, f"{compiler} {' '.join(flags)} {source.name}:\n{result.stderr[:3000]}"
