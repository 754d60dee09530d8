"""The input files' schema: one description of each key, used to check a file and to publish it.

A file format (robot, drilling job, study) is a tree of :class:`Table` fields whose leaves are
:class:`Number`, :class:`Integer`, :class:`String`, :class:`Boolean`, :class:`Vector` and
:class:`Range`.  :class:`Reader` checks a parsed TOML table against such fields and reports the
first problem as one line in one format for every file::

    FILE: [section] key = value: what is allowed
    FILE: [section] key missing: required: what is allowed
    FILE: unknown key 'k' in [section]; allowed: a, b, c (got k = value)

Rules that tie several keys together stay in the loaders (a height above another), which raise
through :meth:`Reader.fail` so that their messages look the same; "exactly one of these keys"
is also declared on the :class:`Table` (``exactly_one``) so that the JSON Schema carries it.
:func:`json_schema` turns the same fields into a JSON Schema (draft 2020-12) for editors.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from .errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

REQUIRED: Any = type("Required", (), {"__repr__": lambda self: "REQUIRED"})()
_MISSING = object()
JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def _finite_number(x) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)


def _with_unit(text: str, unit: str) -> str:
    return f"{text} {unit}" if unit else text


# --------------------------------------------------------------------------- fields


@dataclass(frozen=True)
class Number:
    """A finite number (TOML integer or float), returned as float.

    ``positive``, ``minimum`` and ``maximum`` bound what can be physical (outside: an error);
    ``usual`` is the range of real machines (outside: a warning, :attr:`Reader.warnings`)."""

    unit: str = ""
    doc: str = ""
    default: Any = REQUIRED
    positive: bool = False
    minimum: float | None = None
    maximum: float | None = None
    usual: tuple[float, float] | None = None

    def check(self, rd: "Reader", where: str, key: str, value) -> float:
        if not _finite_number(value):
            raise rd.fail(where, key, value, _with_unit("must be a finite number", self.unit))
        x = float(value)  # the message shows the value as written
        if self.positive and not x > 0:
            raise rd.fail(where, key, value, _with_unit("must be > 0", self.unit))
        if self.minimum is not None and x < self.minimum:
            raise rd.fail(where, key, value, _with_unit(f"must be >= {self.minimum:g}", self.unit))
        if self.maximum is not None and x > self.maximum:
            raise rd.fail(where, key, value, _with_unit(f"must be <= {self.maximum:g}", self.unit))
        _check_usual(rd, where, key, value, (x,), self.usual, self.unit)
        return x

    def needs(self) -> str:
        return _with_unit("a number", self.unit) + (f" ({self.doc})" if self.doc else "")

    def json(self) -> dict:
        out: dict[str, Any] = {"type": "number"}
        if self.positive:
            out["exclusiveMinimum"] = 0
        if self.minimum is not None:
            out["minimum"] = self.minimum
        if self.maximum is not None:
            out["maximum"] = self.maximum
        return out


def _check_usual(rd: "Reader", where: str, key: str, value, xs, usual, unit: str) -> None:
    if usual is not None and not all(usual[0] <= x <= usual[1] for x in xs):
        rd.warn(where, key, value, _with_unit(f"unusual: real machines have "
                                              f"{usual[0]:g} .. {usual[1]:g}", unit))


def _usual_doc(usual) -> str:
    return f" (usually {usual[0]:g} .. {usual[1]:g})" if usual else ""


@dataclass(frozen=True)
class Integer:
    doc: str = ""
    default: Any = REQUIRED
    minimum: int = 0

    def check(self, rd: "Reader", where: str, key: str, value) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < self.minimum:
            raise rd.fail(where, key, value, f"must be an integer >= {self.minimum}")
        return value

    def needs(self) -> str:
        return f"an integer >= {self.minimum}"

    def json(self) -> dict:
        return {"type": "integer", "minimum": self.minimum}


@dataclass(frozen=True)
class String:
    doc: str = ""
    default: Any = REQUIRED
    choices: tuple[str, ...] | None = None

    def check(self, rd: "Reader", where: str, key: str, value) -> str:
        if self.choices is not None:
            if value not in self.choices:
                raise rd.fail(where, key, value, f"must be one of {', '.join(self.choices)}")
        elif not isinstance(value, str):
            raise rd.fail(where, key, value, "must be a string")
        return value

    def needs(self) -> str:
        return f"one of {', '.join(self.choices)}" if self.choices else "a string"

    def json(self) -> dict:
        return {"type": "string", "enum": list(self.choices)} if self.choices else {"type": "string"}


@dataclass(frozen=True)
class Boolean:
    doc: str = ""
    default: Any = REQUIRED

    def check(self, rd: "Reader", where: str, key: str, value) -> bool:
        if not isinstance(value, bool):
            raise rd.fail(where, key, value, "must be true or false")
        return value

    def needs(self) -> str:
        return "true or false"

    def json(self) -> dict:
        return {"type": "boolean"}


@dataclass(frozen=True)
class Vector:
    """``n`` finite numbers, returned as a tuple of floats; ``per`` says what each one is for.
    Bounds and ``usual`` apply to every entry, as for :class:`Number`."""

    n: int
    unit: str = ""
    doc: str = ""
    default: Any = REQUIRED
    positive: bool = False
    minimum: float | None = None
    per: str = ""
    maximum: float | None = None
    usual: tuple[float, float] | None = None

    def check(self, rd: "Reader", where: str, key: str, value) -> tuple[float, ...]:
        ok = (isinstance(value, list) and len(value) == self.n
              and all(_finite_number(x) and (x > 0 or not self.positive)
                      and (self.minimum is None or x >= self.minimum)
                      and (self.maximum is None or x <= self.maximum) for x in value))
        if not ok:
            raise rd.fail(where, key, value, "must be " + self.needs())
        xs = tuple(float(x) for x in value)
        _check_usual(rd, where, key, value, xs, self.usual, self.unit)
        return xs

    def needs(self) -> str:
        bound = " > 0" if self.positive else (f" >= {self.minimum:g}"
                                              if self.minimum is not None else "")
        if self.maximum is not None:
            bound += f" and <= {self.maximum:g}" if bound else f" <= {self.maximum:g}"
        unit = f" ({self.unit})" if self.unit else ""
        per = f", {self.per}" if self.per else ""
        return f"{self.n} finite numbers{bound}{unit}{per}"

    def json(self) -> dict:
        item = Number(positive=self.positive, minimum=self.minimum, maximum=self.maximum).json()
        return {"type": "array", "items": item, "minItems": self.n, "maxItems": self.n}


@dataclass(frozen=True)
class Range:
    """[min, max] with min < max, returned as a pair of floats times ``scale``."""

    unit: str
    doc: str = ""
    default: Any = REQUIRED
    scale: float = 1.0
    limit: float | None = None  # |min|, |max| <= limit (in ``unit``): beyond it, an error
    usual: tuple[float, float] | None = None  # both ends inside: else a warning

    def check(self, rd: "Reader", where: str, key: str, value) -> tuple[float, float]:
        if not (isinstance(value, list) and len(value) == 2 and all(map(_finite_number, value))):
            raise rd.fail(where, key, value, f"must be [min, max], two finite numbers in {self.unit}")
        lo, hi = float(value[0]), float(value[1])
        if not lo < hi:
            raise rd.fail(where, key, value, f"min must be < max ({self.unit})")
        if self.limit is not None and max(abs(lo), abs(hi)) > self.limit:
            raise rd.fail(where, key, value, f"must lie within [-{self.limit:g}, "
                                             f"{self.limit:g}] {self.unit}")
        _check_usual(rd, where, key, value, (lo, hi), self.usual, self.unit)
        return lo * self.scale, hi * self.scale

    def needs(self) -> str:
        return f"[min, max] in {self.unit}"

    def json(self) -> dict:
        item: dict[str, Any] = {"type": "number"}
        if self.limit is not None:
            item.update(minimum=-self.limit, maximum=self.limit)
        return {"type": "array", "items": item, "minItems": 2, "maxItems": 2}


@dataclass(frozen=True)
class List:
    """A non-empty list of strings or of finite numbers (``item``: "string" or "number")."""

    item: str
    doc: str = ""
    default: Any = REQUIRED

    def check(self, rd: "Reader", where: str, key: str, value) -> list:
        ok_item = _finite_number if self.item == "number" else (lambda x: isinstance(x, str))
        if not (isinstance(value, list) and value and all(map(ok_item, value))):
            raise rd.fail(where, key, value, "must be " + self.needs())
        return list(value)

    def needs(self) -> str:
        return f"a non-empty list of {self.item}s"

    def json(self) -> dict:
        return {"type": "array", "items": {"type": self.item}, "minItems": 1}


@dataclass(frozen=True)
class Table:
    """A TOML table with these keys (in this order); no other key is allowed."""

    fields: Mapping[str, Any]
    doc: str = ""
    required: bool = True
    exactly_one: tuple[tuple[str, ...], ...] = ()  # key groups of which one must be given

    @property
    def default(self):
        return REQUIRED if self.required else {}

    def json(self) -> dict:
        out = {"type": "object", "properties": {k: json_schema(f, root=False)
                                                for k, f in self.fields.items()},
               "required": [k for k, f in self.fields.items() if f.default is REQUIRED],
               "additionalProperties": False}
        if self.exactly_one:
            out["allOf"] = [{"oneOf": [{"required": [k]} for k in group]}
                            for group in self.exactly_one]
        return out


@dataclass(frozen=True)
class TableList:
    """A TOML array of tables (``[[holes]]``), each with the fields of ``item``."""

    item: Table
    doc: str = ""
    required: bool = True
    min_items: int = 1

    @property
    def default(self):
        return REQUIRED if self.required else []

    def json(self) -> dict:
        return {"type": "array", "items": json_schema(self.item, root=False),
                "minItems": self.min_items}


@dataclass(frozen=True)
class AnyOf:
    """A value of one of several kinds (JSON Schema only; the loader checks it)."""

    options: tuple[Any, ...]
    doc: str = ""
    default: Any = REQUIRED

    def json(self) -> dict:
        return {"anyOf": [json_schema(o, root=False) for o in self.options]}


# --------------------------------------------------------------------------- reading


def read_toml(path: str | os.PathLike, error: type = InputError, *,
              no_such_file: str | None = None) -> dict:
    """The parsed TOML file; every failure one ``error``: no such file (``no_such_file``, or
    the OS's words), not valid TOML (with the parser's line and column), cannot read."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise error(no_such_file or f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a text (UTF-8) file: byte {exc.start} cannot be read") \
            from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None


@dataclass
class Reader:
    """Checks the values of one parsed file; every failure is one ``error`` naming the file."""

    source: str
    error: type = InputError
    unknown_top: str = "the top level"
    warnings: list[str] = field(default_factory=list)  # values allowed but unusual

    def warn(self, where: str, key: str, value: Any, text: str) -> None:
        name = f"{where} {key}" if where and key else (where or key)
        self.warnings.append(f"{self.source}: {name} = {value!r}: {text}")

    def fail(self, where: str, key: str, value: Any, allowed: str) -> Exception:
        """The error for a bad value (``value`` is ``None``-safe; use :meth:`missing` for none)."""
        name = f"{where} {key}" if where and key else (where or key)
        shown = "missing" if value is _MISSING else f"= {value!r}"
        return self.error(f"{self.source}: {name} {shown}: {allowed}")

    def missing(self, where: str, key: str, allowed: str) -> Exception:
        return self.fail(where, key, _MISSING, allowed)

    def problem(self, where: str, message: str) -> Exception:
        """An error about a place as a whole (a rule across keys)."""
        return self.error(f"{self.source}: {where}: {message}" if where
                          else f"{self.source}: {message}")

    def only_keys(self, table: Mapping, where: str, allowed: Sequence[str]) -> None:
        for key in table:
            if key not in allowed:
                place = where or self.unknown_top
                raise self.error(f"{self.source}: unknown key '{key}' in {place}; allowed: "
                                 f"{', '.join(allowed)} (got {key} = {_short(table[key])})")

    def table(self, data: Mapping, where: str, key: str, *, required: bool = True) -> dict:
        if key not in data:
            if required:
                sec = f"{where[1:-1]}.{key}" if where.startswith("[") else key
                raise self.error(f"{self.source}: section [{sec}] missing")
            return {}
        value = data[key]
        if not isinstance(value, dict):
            raise self.fail(where, key, value, "must be a table")
        return value

    def value(self, data: Mapping, where: str, key: str, spec, default: Any = _MISSING):
        """The checked value of ``data[key]`` (the spec's default, or ``default``, if absent)."""
        if key not in data:
            fallback = spec.default if default is _MISSING else default
            if fallback is REQUIRED:
                raise self.missing(where, key, "required: " + spec.needs())
            return fallback
        return spec.check(self, where, key, data[key])

    def read(self, data: Mapping, where: str, spec: Table) -> dict[str, Any]:
        """Every leaf field of ``spec`` checked (unknown keys refused first); tables are left
        to the caller, which reads them with their own ``where``."""
        self.only_keys(data, where, tuple(spec.fields))
        return {k: self.value(data, where, k, f) for k, f in spec.fields.items()
                if not isinstance(f, (Table, TableList, AnyOf))}


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- publishing


def json_schema(spec, *, title: str | None = None, root: bool = True) -> dict:
    """The JSON Schema of a field tree (``root``: with ``$schema`` and ``title``)."""
    out = spec.json()
    doc = getattr(spec, "doc", "") + _usual_doc(getattr(spec, "usual", None))
    unit = getattr(spec, "unit", "")
    if doc or unit:
        out["description"] = f"{doc} [{unit}]" if doc and unit else (doc or f"[{unit}]")
    default = getattr(spec, "default", REQUIRED)
    if default is not REQUIRED and not isinstance(spec, (Table, TableList)) \
            and default is not None:
        out["default"] = list(default) if isinstance(default, tuple) else default
    if root:
        out = {"$schema": JSON_SCHEMA_DIALECT, **({"title": title} if title else {}), **out}
    return out
