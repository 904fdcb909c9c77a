"""Hypothesis profiles: a red run can always be replayed.

``CI=true`` (set by CI) loads the ``ci`` profile: derandomised, so every CI run draws the same
examples and a failure there fails again on any machine with ``CI=true make test``. Elsewhere the
``dev`` profile draws new examples each run. Both print the ``@reproduce_failure`` blob of a
failing example, and the profile is named in pytest's header. ``HYPOTHESIS_PROFILE`` picks one.

Derandomised is not enough for a replay: Hypothesis also draws the literals of every loaded
non-test module (``hypothesis.internal.constants_ast``), so which hinfgen modules a run had imported
before a test changed the examples that test saw (a test failed alone and passed in the whole
suite). Every hinfgen module is therefore imported here, before any test: each run draws from the
same constants, alone or whole, in any order.
"""
from __future__ import annotations

import importlib
import os
import pkgutil

from hypothesis import settings

import hinfgen

settings.register_profile("ci", derandomize=True, print_blob=True, database=None)
settings.register_profile("dev", print_blob=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI", "").lower() == "true" else "dev")
settings.load_profile(PROFILE)

for _module in pkgutil.walk_packages(hinfgen.__path__, "hinfgen."):
    if not _module.name.endswith("__main__"):  # a __main__ runs the command line
        importlib.import_module(_module.name)


def pytest_report_header(config):
    return (f"hypothesis profile '{PROFILE}' (derandomize={settings.default.derandomize}, "
            f"print_blob={settings.default.print_blob})")
