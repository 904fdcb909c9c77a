"""Helpers every stage may use: errors with exit code 2, exact arithmetic, located YAML, atomic output, the cache."""
