"""Writing outputs atomically: whole directories (only over one that hinfgen wrote itself) and
single files. An operating-system error on output (a read-only or missing file system, no space,
no permission) becomes a :class:`HinfgenError` naming the destination, and nothing is left
behind: no staging directory, no partial file, no parent directory created for the output."""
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


def _cannot_write(out: Path, err: OSError) -> HinfgenError:
    staging = err.filename and Path(str(err.filename)).name.startswith(f".{out.name}.")  # never name a temp file
    where = f" ({err.filename})" if err.filename and str(err.filename) != str(out) and not staging else ""
    return HinfgenError(f"cannot write {out}: {err.strerror or err}{where}; choose a writable destination")


def _make_parents(directory: Path) -> list[Path]:
    """Create ``directory`` and its missing parents; the ones created, deepest first."""
    missing = []
    for parent in (directory, *directory.parents):
        if parent.exists():
            break
        missing.append(parent)
    for parent in reversed(missing):
        parent.mkdir()
    return missing


def _remove_created(created: list[Path]) -> None:
    for parent in created:
        try:
            parent.rmdir()
        except OSError:
            break


def _guarded(out: Path, parent: Path, body: Callable[[], None]) -> None:
    """Run ``body`` after creating ``parent``; on any error remove the parents it created, and
    turn an operating-system error into a clear :class:`HinfgenError`."""
    created: list[Path] = []
    try:
        created = _make_parents(parent)
        body()
    except OSError as err:
        _remove_created(created)
        raise _cannot_write(out, err) from None
    except BaseException:
        _remove_created(created)
        raise


def replace_directory(out, marker: str, writer: str, fill: Callable[[Path], None]) -> Path:
    """``fill`` a staging directory beside ``out`` (it must write ``marker``), then move it into
    place in one rename; on any error nothing is left behind and ``out`` is unchanged."""
    out = Path(out)
    check_destination(out, marker, writer)

    def stage_and_rename() -> None:
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
        try:
            fill(staging)
            check_destination(out, marker, writer)
            if out.exists():
                retired = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
                os.rename(out, retired / "old")
                try:
                    os.rename(staging, out)
                except BaseException:
                    os.rename(retired / "old", out)
                    retired.rmdir()
                    raise
                shutil.rmtree(retired)
            else:
                os.rename(staging, out)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise

    _guarded(out, out.parent, stage_and_rename)
    return out


def check_writable(path) -> Path:
    """Refuse, before any long computation, a file ``path`` that could not be written: a directory
    of that name, an existing file without write permission, or a parent that is not a writable
    directory (the nearest existing one, when the parents are to be created). The message names
    ``path``."""
    path = Path(path)
    if path.is_dir():
        raise HinfgenError(f"{path} is a directory; give a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise HinfgenError(f"cannot write {path}: permission denied; choose a writable destination")
    parent = next((p for p in (path.parent, *path.parent.parents) if p.exists()), Path("."))
    if not parent.is_dir():
        raise HinfgenError(f"cannot write {path}: {parent} is not a directory; choose a writable destination")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise HinfgenError(f"cannot write {path}: {parent} is not writable; choose a writable destination")
    return path


def write_files(directory, files: dict[str, str | bytes]) -> None:
    """Write each of ``files`` (name → text or bytes) into ``directory`` through a temporary file
    and one rename, so that a file is either the old one or the whole new one."""
    directory = Path(directory)

    def write_all() -> None:
        for name, text in files.items():
            target = directory / name
            handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.tmp-", dir=directory)
            try:
                with os.fdopen(handle, "wb" if isinstance(text, bytes) else "w") as stream:
                    stream.write(text)
                os.replace(temporary, target)
            except BaseException:
                Path(temporary).unlink(missing_ok=True)
                raise

    _guarded(directory / next(iter(files)) if len(files) == 1 else directory, directory, write_all)


def write_file(path, text: str | bytes) -> Path:
    """Write one file atomically (see :func:`write_files`); refuse a directory as the name."""
    path = Path(path)
    if path.is_dir():
        raise HinfgenError(f"{path} is a directory; give a file name")
    write_files(path.parent, {path.name: text})
    return path
