"""Writing an output directory atomically, and only over one that hinfgen wrote itself."""
from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from .errors import HinfgenError


def check_destination(out: Path, marker: str, writer: str) -> None:
    """Refuse ``out`` when it exists and holds anything but a directory with ``marker`` in it."""
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not (out / marker).is_file())):
        raise HinfgenError(f"{out} exists and was not written by {writer} (no {marker}); "
                           "refusing to overwrite it; choose another --out or remove it")


def replace_directory(out, marker: str, writer: str, fill: Callable[[Path], None]) -> Path:
    """``fill`` a staging directory beside ``out`` (it must write ``marker``), then move it into
    place in one rename; on any error nothing is left behind and ``out`` is unchanged."""
    out = Path(out)
    check_destination(out, marker, writer)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        fill(staging)
        check_destination(out, marker, writer)
        if out.exists():
            retired = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            os.rename(out, retired / "old")
            os.rename(staging, out)
            shutil.rmtree(retired)
        else:
            os.rename(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return out


def write_file(path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file beside it and one rename:
    a reader sees the old file or the whole new one, never a part."""
    path = Path(path)
    if path.is_dir():
        raise HinfgenError(f"{path} is a directory; give a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, staged = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(staged, path)
    except BaseException:
        Path(staged).unlink(missing_ok=True)
        raise
    return path
