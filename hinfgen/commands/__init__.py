"""Sub-commands of ``hinfgen``; each module has ``register(subparsers)``."""
from . import model, gains, generate, verify, bench, simulate, excite, identify

COMMANDS = [model, gains, generate, verify, bench, simulate, excite, identify]
