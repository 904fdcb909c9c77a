"""Sub-commands of ``hinfgen``; each module has ``register(subparsers)``."""
from . import model, gains, generate, verify, bench, simulate, export, excite, identify, campaign, falsify

COMMANDS = [model, gains, generate, verify, bench, simulate, export, excite, identify, campaign, falsify]
