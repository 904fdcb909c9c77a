"""The benchmark against Pinocchio (``benchmark.py``, ``make bench``) and its C/C++ harness sources (package data)."""
