"""Griffe extension: reads scarasim's docstrings as mkdocstrings' numpy parser expects them.

The package's docstrings are tested by ``pytest --doctest-modules`` and written for ``help()``:
their examples often stand on their own after the text (no ``Examples`` heading), and they
cross-reference with Sphinx roles (``:func:`simulate```).  Without a heading the numpy parser
reads an example as part of the section before it (and warns about each line); the roles
would be printed as they are.  This extension, before the docstrings are parsed, puts an
``Examples`` heading above the first free-standing example and turns a role into inline code.
"""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:func|class|mod|meth|attr|data|exc|obj|const):`~?([^`]+)`")
EXAMPLES_HEADING = re.compile(r"^Examples?\n-+$", re.MULTILINE)


def with_examples_heading(text: str) -> str:
    """``text`` with an ``Examples`` section heading above its first ``>>>`` line, unless
    the docstring has that heading already (or no example)."""
    lines = text.split("\n")
    first = next((i for i, line in enumerate(lines) if line.startswith(">>>")), None)
    if first is None or EXAMPLES_HEADING.search("\n".join(lines[:first])):
        return text
    before = lines[:first]
    while before and not before[-1].strip():
        before.pop()
    return "\n".join([*before, "", "Examples", "--------", *lines[first:]])


def readable(text: str) -> str:
    """The docstring as the numpy parser and Markdown read it (see the module's text)."""
    return with_examples_heading(ROLE.sub(r"`\1`", text))


class ScarasimDocstrings(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = readable(obj.docstring.value)
