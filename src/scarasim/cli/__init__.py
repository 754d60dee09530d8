"""The ``scarasim`` command line: one module per command, each with ``register(subparsers)``.

Rule: the top layer; may import everything, and nothing imports it.  Commands import the heavy
modules inside their functions so that ``scarasim fk`` starts fast.
"""

from .main import main

__all__ = ["main"]
