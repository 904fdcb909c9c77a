"""C drivers of hinfgen verify (read through importlib.resources; see hinfgen/cross.py)."""
