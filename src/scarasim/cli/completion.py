"""Shell completion of ``scarasim`` through argcomplete, when it is installed (the optional
``completion`` extra: ``pip install 'scarasim[completion]'``), activated in bash or zsh by

    eval "$(register-python-argcomplete scarasim)"

The shell's hook runs ``scarasim`` with ``_ARGCOMPLETE`` set: the parser prints the words that
complete the line and the process ends.  Without argcomplete, or outside the hook, this is the
plain command line: nothing is imported and nothing changes.
"""

# PYTHON_ARGCOMPLETE_OK  (lets argcomplete's global activation find this command)

from __future__ import annotations

import os

from .main import build_parser, main as _main


def complete(**kwargs) -> None:
    """Answer the shell's completion request (and exit) if this is one and argcomplete is
    installed; otherwise return at once.  ``kwargs`` go to ``argcomplete.autocomplete``."""
    if "_ARGCOMPLETE" not in os.environ:
        return
    try:
        import argcomplete
    except ImportError:  # the extra is not installed: no completion, the command still works
        return
    argcomplete.autocomplete(build_parser(), **kwargs)


def main(argv: list[str] | None = None) -> int:
    """The ``scarasim`` program: completion first (when asked), then the command line."""
    complete()
    return _main(argv)
