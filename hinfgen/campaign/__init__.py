"""Robustness campaigns on Dask and the falsifier of the certified L2 bound (docs/theory.md §10)."""
