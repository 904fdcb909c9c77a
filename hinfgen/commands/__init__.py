"""Sub-commands of ``hinfgen``; each module has ``register(subparsers)``."""
from . import model, generate

COMMANDS = [model, generate]
