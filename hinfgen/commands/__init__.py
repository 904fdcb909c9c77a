"""Sub-commands of ``hinfgen``; each module has ``register(subparsers)``."""
from . import model, gains, generate

COMMANDS = [model, gains, generate]
