"""Writing outputs: whole directories of generated files and single files, never half-written.

Everything hinfgen writes goes through here:

* :func:`check_writable` / :func:`check_destination` run before the long work: a destination that
  cannot be written fails at once, not after the computation;
* a file is written to a temporary name beside it and renamed into place (:func:`write_files`),
  so it is either the old file or the whole new one;
* a generated directory (:func:`replace_directory`) carries a manifest of the files hinfgen wrote
  into it. A new directory is filled beside its destination and moved into place in one rename;
  regenerating into an existing one replaces the files of its old manifest and removes those the
  new one no longer lists, and keeps everything else (the user's ``my_app.c``, object files, ...);
* files and directories get the permissions of the user's umask (``0644``/``0755`` under ``022``),
  not the private ``0600``/``0700`` of temporary files;
* an operating-system error on output (a read-only or missing file system, no space, no
  permission) becomes a :class:`HinfgenError` naming the user's path (not a temporary name),
  and nothing is left behind: no staging directory, no partial file, no parent directory created
  for the output.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from .errors import HinfgenError

#: Prefixes of the temporary names beside a destination (never shown in a message).
STAGING_TAGS = (".tmp-", ".old-")


def umask() -> int:
    """The process's umask (read without changing it where Linux allows, else set and restored)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _public(path: Path, directory: bool) -> None:
    """Give a temporary file (0600) or directory (0700) the mode an ordinary one would have."""
    os.chmod(path, (0o777 if directory else 0o666) & ~umask())


def manifest_names(text: str) -> set[str]:
    """The file names a manifest lists: one a line; its header lines (with a space) are not names."""
    return {line for line in text.splitlines() if line and not any(c.isspace() for c in line)}


def _nearest_existing(path: Path) -> Path:
    for parent in (path, *path.parents):
        if parent.exists():
            return parent
    return Path(".")


def _unwritable(path: Path) -> str | None:
    """Why no file could be created at ``path`` (None: it could): its nearest existing parent is
    not a directory, or creating a temporary file there fails (tried for real, so that it also
    holds for root and for read-only file systems)."""
    parent = _nearest_existing(path.parent)
    if not parent.is_dir():
        return f"{parent} is not a directory"
    try:
        handle, probe = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=parent)
        os.close(handle)
        os.unlink(probe)
    except OSError as err:
        return str(err.strerror or err)
    return None


def check_writable(path) -> Path:
    """Fail now, before any long work, when the file ``path`` could not be written: a directory of
    that name, an existing file without write permission, or no file can be created where it goes.
    The message names ``path``."""
    path = Path(path)
    if path.is_dir():
        raise HinfgenError(f"{path} is a directory; give a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise HinfgenError(f"cannot write {path}: permission denied; choose a writable destination")
    reason = _unwritable(path)
    if reason is not None:
        raise HinfgenError(f"cannot write {path}: {reason}; choose a writable destination")
    return path


def check_destination(out: Path, marker: str, writer: str) -> None:
    """Refuse ``out`` when it exists and holds anything but a directory with ``marker`` in it, or
    when it could not be written."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not (out / marker).is_file())):
        raise HinfgenError(
            f"{out} exists and was not written by {writer} (no {marker}); "
            "refusing to overwrite it; choose another --out or remove it"
        )
    reason = _unwritable(out / marker)
    if reason is not None:
        raise HinfgenError(f"cannot write {out}: {reason}; choose a writable destination")


def _cannot_write(out: Path, err: OSError) -> HinfgenError:
    name = str(err.filename or "")
    temporary = any(tag in Path(name).name for tag in STAGING_TAGS)
    where = f" ({name})" if name and name != str(out) and not temporary else ""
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


def _staged_names(staging: Path, marker: str) -> list[str]:
    names = sorted(p.name for p in staging.iterdir())
    if marker not in names:
        raise RuntimeError(f"the directory writer wrote no {marker}")  # a programming error, not the user's
    if any((staging / name).is_dir() for name in names):
        raise RuntimeError("a generated directory holds files only")
    return names


def _update_in_place(out: Path, staging: Path, marker: str, writer: str) -> None:
    """Move the staged files into the existing ``out``: the files of the new manifest replace
    theirs, the files only the old manifest lists are removed, the marker goes last; the
    user's own files stay. A user's file with the name of a new generated one is refused."""
    old = manifest_names((out / marker).read_text(errors="replace")) if (out / marker).is_file() else set()
    names = _staged_names(staging, marker)
    clash = sorted(n for n in names if n != marker and n not in old and (out / n).exists())
    if clash:
        raise HinfgenError(
            f"{out} holds {', '.join(clash)}, which {writer} would now write but did not write "
            f"before (not in its {marker}); move {'them' if len(clash) > 1 else 'it'} away first"
        )
    for name in names:
        if name != marker:
            os.replace(staging / name, out / name)
    for name in sorted(old - set(names)):
        stale = out / name
        if stale.is_file() or stale.is_symlink():
            stale.unlink()
    os.replace(staging / marker, out / marker)


def replace_directory(out, marker: str, writer: str, fill: Callable[[Path], None]) -> Path:
    """``fill`` a staging directory beside ``out`` with the files to write (it must write
    ``marker``, the manifest: one file name a line), then move it into place: one rename when
    ``out`` is new, else the files of the manifest one by one (module docstring). On an error
    before the move, nothing is left behind and ``out`` is unchanged."""
    out = Path(out)
    check_destination(out, marker, writer)

    def stage_and_move() -> None:
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
        try:
            _public(staging, directory=True)
            fill(staging)
            _staged_names(staging, marker)
            check_destination(out, marker, writer)
            if out.exists():
                _update_in_place(out, staging, marker, writer)
                staging.rmdir()
            else:
                os.rename(staging, out)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise

    _guarded(out, out.parent, stage_and_move)
    return out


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
                _public(Path(temporary), directory=False)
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
