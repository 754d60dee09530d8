"""Excellon drill files (the format PCB CAM writes, ``.drl``), read into a :class:`Program`.

Supported: the header ``M48`` .. ``%`` (or ``M95``) with ``METRIC``/``INCH``, the zero format
``LZ``/``TZ`` and a digit format (``METRIC,TZ,000.000``), ``FMAT,1``/``FMAT,2``, ``VER``,
``DETECT``, ``ATC``, ``ICI,ON|OFF`` and the tool table ``T01C0.8`` (F and S words allowed, not
used); in the body tool selections ``T01``, holes ``X..Y..`` (an omitted coordinate keeps its
last value), ``G05`` (drill mode), ``G90``/``G91`` (absolute/incremental), ``M71``/``M72``
(metric/inch), repeat codes ``RnX..Y..`` (n more holes, each offset by X, Y from the one
before), and ``M30``/``M00`` (end).  Routing and slots (``G00``..``G03``, ``G85``, ``M15``..)
are refused: the job drills holes.

Numbers without a decimal point follow the zero format: ``LZ`` keeps the leading zeros (the
digits are read from the left, integer digits first), ``TZ`` keeps the trailing ones (the
last digits are the decimals).  Default: ``LZ``, 2.4 digits in inch, 3.3 in mm.  A number
with a decimal point is read as it is.
"""

from __future__ import annotations

import re

from .program import INCH, MM, NUMBER, WORD, LineReader, Program, ProgramHole

_UNITS = re.compile(r"^(METRIC|INCH)((?:,[A-Z0-9.]+)*)$")
_TOOL_DEF = re.compile(r"^T(\d+)((?:[CFSBHZ][+-]?[0-9.]+)*)$")
_DEFAULT_DIGITS = {"mm": (3, 3), "inch": (2, 4)}
_HEADER_NOOPS = ("VER,", "DETECT,", "ATC,")
_ROUTING = ("G00", "G01", "G02", "G03", "G85", "M15", "M16", "M17")


class _State:
    def __init__(self, source: str):
        self.rd = LineReader(source)
        self.units = "inch"
        self.zeros = "LZ"
        self.digits: tuple[int, int] | None = None
        self.incremental = False
        self.tools: dict[int, float] = {}
        self.tool: int | None = None
        self.x: float | None = None
        self.y: float | None = None
        self.holes: list[ProgramHole] = []

    @property
    def scale(self) -> float:
        return MM if self.units == "mm" else INCH

    def number(self, text: str, letter: str) -> float:
        """A coordinate word's value in m."""
        if not NUMBER.fullmatch(text):
            raise self.rd.error(f"{letter}{text}: not a number")
        if "." in text:
            return float(text) * self.scale
        sign = -1.0 if text.startswith("-") else 1.0
        digits = text.lstrip("+-")
        n_int, n_dec = self.digits or _DEFAULT_DIGITS[self.units]
        if len(digits) > n_int + n_dec:
            raise self.rd.error(f"{letter}{text}: more digits than the format {n_int}.{n_dec}")
        if self.zeros == "LZ":
            digits = digits.ljust(n_int + n_dec, "0")
        return sign * int(digits) / 10 ** n_dec * self.scale


def parse(text: str, *, source: str = "<excellon>") -> Program:
    """Read an Excellon program (see the module's docstring for what is supported)."""
    st = _State(source)
    in_header = False
    seen_header = False
    for st.rd.line, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].strip().upper()
        if not line:
            continue
        if line == "M48":
            if seen_header:
                raise st.rd.error("M48: a second header")
            in_header = seen_header = True
        elif in_header:
            in_header = _header_line(st, line)
        elif line == "%":
            continue
        elif not seen_header:
            raise st.rd.error(f"{line!r} before the header: the file must start with M48")
        elif line in ("M30", "M00"):
            break
        else:
            _body_line(st, line)
    if in_header:
        raise st.rd.error("the header (M48) never ends: expected % or M95")
    if not st.holes:
        raise st.rd.error("no holes in the program")
    return Program(source=source, format="excellon", holes=tuple(st.holes), tools=st.tools,
                   units=st.units)


def _header_line(st: _State, line: str) -> bool:
    """Read one header line; False when it ends the header."""
    if line in ("%", "M95"):
        return False
    m = _UNITS.match(line)
    if m:
        st.units = "mm" if m.group(1) == "METRIC" else "inch"
        for opt in filter(None, m.group(2).split(",")):
            if opt in ("LZ", "TZ"):
                st.zeros = opt
            elif re.fullmatch(r"0+\.0+", opt):
                a, b = opt.split(".")
                st.digits = (len(a), len(b))
            else:
                raise st.rd.error(f"{line}: unknown option {opt!r}; allowed LZ, TZ or a "
                                  "digit format such as 000.000")
        return True
    if line.startswith("FMAT,"):
        if line not in ("FMAT,1", "FMAT,2"):
            raise st.rd.error(f"{line}: allowed FMAT,1 or FMAT,2")
        return True
    if line.startswith("ICI,"):
        st.incremental = line == "ICI,ON"
        return True
    if line.startswith(_HEADER_NOOPS):
        return True
    m = _TOOL_DEF.match(line)
    if m:
        _tool_definition(st, int(m.group(1)), m.group(2), line)
        return True
    raise st.rd.error(f"{line}: unknown header command; allowed METRIC, INCH, FMAT, VER, "
                      "ICI, DETECT, ATC, tool definitions T01C0.8, %")


def _tool_definition(st: _State, tool: int, words: str, line: str) -> None:
    diameter = None
    for letter, value in WORD.findall(words):
        if letter == "C":
            diameter = float(value) * st.scale
    if diameter is None or not diameter > 0:
        raise st.rd.error(f"{line}: a tool definition needs a diameter C > 0, e.g. T01C0.8")
    if tool in st.tools:
        raise st.rd.error(f"{line}: tool T{tool:02d} defined twice")
    st.tools[tool] = diameter


def _body_line(st: _State, line: str) -> None:
    words = WORD.findall(line)
    if "".join(a + b for a, b in words) != line:
        raise st.rd.error(f"{line!r}: not a sequence of code words (letter and number)")
    coords: dict[str, str] = {}
    repeat = None
    for letter, value in words:
        code = letter + value
        if letter in "XY":
            coords[letter] = value
        elif letter == "T":
            _select_tool(st, value, code)
        elif letter == "R":
            if not value.isdigit() or int(value) < 1:
                raise st.rd.error(f"{code}: a repeat count must be a whole number >= 1")
            repeat = int(value)
        elif code in ("G05", "G5", "G90", "G91", "M71", "M72"):
            _mode(st, code)
        elif code in _ROUTING:
            raise st.rd.error(f"{code}: routing and slots are not supported (holes only)")
        else:
            raise st.rd.error(f"{code}: unknown code; allowed T, X, Y, R, G05, G90, G91, "
                              "M71, M72, M30")
    if coords:
        _holes(st, coords, repeat, line)
    elif repeat is not None:
        raise st.rd.error(f"{line}: a repeat code needs an X and/or Y step")


def _select_tool(st: _State, value: str, code: str) -> None:
    if not value.isdigit():
        raise st.rd.error(f"{code}: a tool number must be a whole number")
    tool = int(value)
    if tool == 0:
        st.tool = None  # T0: unload
        return
    if st.tools and tool not in st.tools:
        raise st.rd.error(f"{code}: tool not in the header's tool table "
                          f"({', '.join(f'T{t:02d}' for t in sorted(st.tools))})")
    st.tool = tool


def _mode(st: _State, code: str) -> None:
    if code in ("G90", "G91"):
        st.incremental = code == "G91"
    elif code in ("M71", "M72"):
        st.units = "mm" if code == "M71" else "inch"


def _holes(st: _State, coords: dict[str, str], repeat: int | None, line: str) -> None:
    if st.tool is None:
        raise st.rd.error(f"{line}: a hole before a tool is selected (T01 ...)")
    step = {k: st.number(v, k) for k, v in coords.items()}
    if repeat is not None:
        if st.x is None or st.y is None:
            raise st.rd.error(f"{line}: a repeat code needs a hole before it")
        for _ in range(repeat):
            st.x, st.y = st.x + step.get("X", 0.0), st.y + step.get("Y", 0.0)
            st.holes.append(ProgramHole(line=st.rd.line, x=st.x, y=st.y, tool=st.tool))
        return
    for letter, value in step.items():
        old = st.x if letter == "X" else st.y
        if st.incremental and old is None:
            raise st.rd.error(f"{line}: an incremental {letter} needs a position before it")
        new = old + value if st.incremental else value
        st.x, st.y = (new, st.y) if letter == "X" else (st.x, new)
    if st.x is None or st.y is None:
        missing = "X" if st.x is None else "Y"
        raise st.rd.error(f"{line}: no {missing} yet (the first hole needs both X and Y)")
    st.holes.append(ProgramHole(line=st.rd.line, x=st.x, y=st.y, tool=st.tool))
