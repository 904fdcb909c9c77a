"""Sub-commands of ``hinfgen``; each module has ``register(subparsers)``."""
from . import model, gains, generate, verify, bench, simulate

COMMANDS = [model, gains, generate, verify, bench, simulate]
