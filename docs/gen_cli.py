"""The command-line reference in Markdown, read off the argparse parsers of ``scarasim``.

Every command and subcommand of :func:`scarasim.cli.main.build_parser` gets a heading, its
one-line help and its ``--help`` text (usage, description, arguments and options), formatted at
a fixed width so that the page does not depend on the terminal of whoever builds it.
Used by ``docs/hooks.py`` for the ``<!-- generated: cli -->`` marker.
"""

from __future__ import annotations

import argparse
from typing import Iterator

from scarasim.cli.main import build_parser

WIDTH = 80  # characters of a help text line: the width of the page's code blocks


def _help_text(parser: argparse.ArgumentParser) -> str:
    original = parser.formatter_class
    parser.formatter_class = lambda prog: original(prog, width=WIDTH)
    try:
        return parser.format_help()
    finally:
        parser.formatter_class = original


def commands(parser: argparse.ArgumentParser | None = None
             ) -> Iterator[tuple[str, str, argparse.ArgumentParser]]:
    """(full command, one-line help, parser) of every command, depth first in --help order."""
    parser = parser or build_parser()
    for action in parser._actions:
        if not isinstance(action, argparse._SubParsersAction):
            continue
        helps = {a.dest: a.help or "" for a in action._choices_actions}
        for name, sub in action.choices.items():
            yield sub.prog, helps.get(name, ""), sub
            yield from commands(sub)


def _anchor(prog: str) -> str:
    return prog.replace(" ", "-")


def cli_markdown() -> str:
    """The whole reference: the top-level help, a list of commands, one section per command."""
    top = build_parser()
    listed = list(commands(top))
    out = ["## `scarasim`", "", "```text", _help_text(top).rstrip(), "```", "",
           "| command | what it does |", "|---|---|"]
    out += [f"| [`{prog}`](#{_anchor(prog)}) | {text} |" for prog, text, _ in listed]
    out.append("")
    for prog, text, sub in listed:
        level = "#" * (prog.count(" ") + 1)
        out += [f"{level} `{prog}` {{ #{_anchor(prog)} }}", ""]
        if text:
            out += [text[0].upper() + text[1:] + ".", ""]
        out += ["```text", _help_text(sub).rstrip(), "```", ""]
    return "\n".join(out)
