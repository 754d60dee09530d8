"""Subcommands of feature modules (one file each), registered in cli.COMMAND_MODULES.

Each module defines ``register(subparsers)``, which adds its parsers with
``set_defaults(func=...)``; a command function takes the parsed args and returns the exit
status.  User errors are raised as ScarasimError (the CLI prints one line and exits 2).
"""
