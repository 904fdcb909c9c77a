"""C and C++ sources of the benchmark harness (read by hinfgen.bench through importlib.resources)."""
