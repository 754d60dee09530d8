"""Markdown key tables of an input file (robot, drilling job, study), read off its field tree.

The same field trees (``scarasim.common.schema``) check the files when scarasim loads them, so
these tables cannot drift from what the loader accepts.  One table per TOML section: key, type,
unit, default, bounds (outside: an error), usual range (outside: a warning), description.
Used by ``docs/hooks.py`` for the ``<!-- generated: schema KIND -->`` markers.
"""

from __future__ import annotations

import importlib

from scarasim.cli.schema import SCHEMAS
from scarasim.common import schema as sc

HEADER = ("| key | type | unit | default | bounds | usual range | description |\n"
          "|---|---|---|---|---|---|---|")


def _num(x: float) -> str:
    return f"{x:g}"


def _type(f) -> str:
    if isinstance(f, sc.Vector):
        return f"{f.n} numbers"
    if isinstance(f, sc.Range):
        return "[min, max]"
    if isinstance(f, sc.List):
        return f"list of {f.item}s"
    return type(f).__name__.lower()


def _default(f) -> str:
    value = f.default
    if value is sc.REQUIRED:
        return "**required**"
    if value is None:
        return "optional"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, (tuple, list)):
        return "`[" + ", ".join(_num(x) for x in value) + "]`"
    return f"`{_num(value)}`"


def _interval(f) -> str:
    """Bounds of a Number or of each entry of a Vector: [min, max], > 0, >= min, <= max."""
    low = f.minimum
    if f.positive and (low is None or low <= 0):
        low_text = "> 0"
    else:
        low_text = None if low is None else f">= {_num(low)}"
    if low_text and low_text.startswith(">=") and f.maximum is not None:
        return f"[{_num(low)}, {_num(f.maximum)}]"
    parts = [p for p in (low_text, None if f.maximum is None else f"<= {_num(f.maximum)}") if p]
    return ", ".join(parts)


def _bounds(f) -> str:
    if isinstance(f, sc.Number):
        return _interval(f)
    if isinstance(f, sc.Vector):
        text = _interval(f)
        return f"each {text}" if text else ""
    if isinstance(f, sc.Range):
        return "min < max" + (f", within ±{_num(f.limit)}" if f.limit is not None else "")
    if isinstance(f, sc.Integer):
        return f">= {f.minimum}"
    if isinstance(f, sc.String) and f.choices:
        return ", ".join(f"`{c}`" for c in f.choices)
    return ""


def _usual(f) -> str:
    usual = getattr(f, "usual", None)
    return f"{_num(usual[0])} .. {_num(usual[1])}" if usual else ""


def _description(f) -> str:
    per = getattr(f, "per", "")
    return f.doc + (f" ({per})" if per else "")


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def key_row(key: str, f) -> str:
    """One table row: key, type, unit, default, bounds, usual range, description."""
    cells = (f"`{key}`", _type(f), getattr(f, "unit", ""), _default(f), _bounds(f),
             _usual(f), _description(f))
    return "| " + " | ".join(_cell(c) for c in cells) + " |"


def _sections(table: sc.Table, path: str):
    """(TOML heading, Table) of ``table`` and, depth first, of every table below it."""
    yield path, table
    for key, f in table.fields.items():
        child = f"{path}.{key}" if path else key
        if isinstance(f, sc.Table):
            yield from _sections(f, child)
        elif isinstance(f, sc.TableList):
            yield from _sections(f.item, f"[{child}]")
        elif isinstance(f, sc.AnyOf):
            for option in f.options:
                if isinstance(option, sc.TableList):
                    yield from _sections(option.item, f"[{child}]")
                    break


def _heading(path: str) -> str:
    return "top level" if not path else f"[{path}]"


def _notes(table: sc.Table) -> list[str]:
    notes = [table.doc + "."] if table.doc else []
    if not table.required:
        notes.append("The whole section is optional.")
    for group in table.exactly_one:
        notes.append("Exactly one of " + ", ".join(f"`{k}`" for k in group) + ".")
    return notes


def schema_tables(tree: sc.Table, *, level: int = 3) -> str:
    """Markdown: per section of ``tree`` a heading, its notes and a table of its keys.

    Sections that share one field table (``[drives.1]`` .. ``[drives.3]``) get one table.
    """
    groups: list[tuple[list[str], sc.Table]] = []
    for path, table in _sections(tree, ""):
        if groups and groups[-1][1] is table:
            groups[-1][0].append(path)
        else:
            groups.append(([path], table))
    out = []
    for paths, table in groups:
        out += ["#" * level + " " + ", ".join(f"`{_heading(p)}`" for p in paths), ""]
        notes = _notes(table)
        if notes:
            out += [" ".join(notes), ""]
        leaves = {k: f for k, f in table.fields.items()
                  if not isinstance(f, (sc.Table, sc.TableList, sc.AnyOf))}
        if leaves:  # a table of tables ([links], [drives]) has only its notes
            out += [HEADER, *(key_row(k, f) for k, f in leaves.items()), ""]
    return "\n".join(out)


def field_tree(kind: str) -> sc.Table:
    """The field tree of a file kind ("robot", "job", "study"), as ``scarasim schema`` uses."""
    module, name, _title = SCHEMAS[kind]
    return getattr(importlib.import_module(module), name)


def schema_markdown(kind: str) -> str:
    return schema_tables(field_tree(kind))
