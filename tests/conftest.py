"""Hypothesis profiles: a red run can always be replayed.

``CI=true`` (set by CI) loads the ``ci`` profile: derandomised, so every CI run draws the same
examples and a failure there fails again on any machine with ``CI=true make test``. Elsewhere the
``dev`` profile draws new examples each run. Both print the ``@reproduce_failure`` blob of a
failing example, and the profile is named in pytest's header. ``HYPOTHESIS_PROFILE`` picks one.
"""
from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True, database=None)
settings.register_profile("dev", print_blob=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI", "").lower() == "true" else "dev")
settings.load_profile(PROFILE)


def pytest_report_header(config):
    return (f"hypothesis profile '{PROFILE}' (derandomize={settings.default.derandomize}, "
            f"print_blob={settings.default.print_blob})")
