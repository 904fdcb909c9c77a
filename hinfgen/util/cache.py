"""hinfgen's cache directory: compiled templates, cffi builds, PowerPC footprints, plant builds, Cortex-M
stack figures, MISRA analyses, the QEMU instruction-count plugin."""
from __future__ import annotations

import os
from pathlib import Path


CACHE_ENV = "HINFGEN_CACHE"


def cache_root() -> Path:
    """hinfgen's cache directory (``$HINFGEN_CACHE``, default ``~/.cache/hinfgen``)."""
    return Path(os.environ.get(CACHE_ENV, Path.home() / ".cache" / "hinfgen"))
