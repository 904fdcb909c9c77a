"""hinfgen's cache directory (compiled templates, cffi builds, PowerPC footprints, plant builds, the
benchmark harness, Cortex-M stack figures, MISRA analyses, the QEMU instruction-count plugin) and the one
way something is built into it: :func:`cached`."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

CACHE_ENV = "HINFGEN_CACHE"


def cache_root() -> Path:
    """hinfgen's cache directory (``$HINFGEN_CACHE``, default ``~/.cache/hinfgen``)."""
    return Path(os.environ.get(CACHE_ENV, Path.home() / ".cache" / "hinfgen"))


def cached(kind: str, key: str, build: Callable[[Path], None]) -> Path:
    """The cache entry ``cache_root()/kind/key``, a directory, built once.

    When it is missing, ``build(directory)`` writes the entry's files into a fresh directory beside
    it, which is then moved into place in one rename: an entry is complete or absent, never half
    built, and when two processes build the same entry at once the second rename fails harmlessly
    (the first entry stays). ``key`` must change with everything the entry depends on (the source,
    the compiler and its flags). An error in ``build`` leaves nothing behind."""
    entry = cache_root() / kind / key
    if entry.is_dir():
        return entry
    entry.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{key[:24]}.tmp-", dir=entry.parent))
    try:
        build(work)
        try:
            os.rename(work, entry)
        except OSError:
            if not entry.is_dir():  # not a lost race: a real error
                raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return entry


def forget(kind: str, key: str) -> None:
    """Remove a damaged cache entry, so that :func:`cached` builds it again."""
    shutil.rmtree(cache_root() / kind / key, ignore_errors=True)
