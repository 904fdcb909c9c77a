"""Sub-commands of ``hinfgen``; each module has ``register(subparsers)``.

``cli.COMMANDS`` names them (with their one-line help) so that ``hinfgen --help`` imports none of
them; ``cli.main`` imports only the module of the command that runs.
"""
