"""``python -m hinfgen.bench`` (``make bench``): the benchmark of ``benchmark.py``."""

import sys

from .benchmark import main

sys.exit(main())
