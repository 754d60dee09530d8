"""G-code drill programs (``.nc``), read into a :class:`Program`.

Supported: ``G20``/``G21`` (inch/mm, mm until told), ``G90``/``G91`` (absolute/incremental),
the canned cycles ``G81`` (drill), ``G82`` (drill, dwell ``P`` seconds at the bottom) and
``G83`` (peck drill, ``Q`` per peck) with modal ``R``, ``Z``, ``P``, ``Q`` words, ``G80``
(cancel), ``G00``/``G01`` (positioning: X and Y move, Z is left to the job's safe height),
tool changes ``T.. M06``, comments ``( )`` and ``;``, line numbers ``N``, ``%``, and as no-ops
``G17 G40 G49 G54 G94 G98 G99``, ``F``, ``S``, ``M03 M04 M05 M08 M09 M00 M01``; ``M30``/``M02``
end the program.  A canned cycle drills at the position of its own line and at every later line
with X or Y until G80 or G00/G01.  ``L`` repeats and arcs are refused.

Heights (the mapping to the quill): the program's Z is measured from the plate surface, the
usual CAM work zero "Z0 on top of the stock": program height z is tool-point height
``surface_z + z`` of the robot's base frame, so the quill stroke is
``d3 = d1 - d4 - (surface_z + z)``.  A cycle's bottom ``Z`` (< 0) gives the hole's depth ``-Z``;
its ``R`` plane (>= 0) is where the plunge at the feed rate starts (the job's ``approach``
for that hole).  In ``G91`` the R word is the distance from the initial height (the job's
safe height) down to the R plane and Z the distance from the R plane to the bottom (both
negative downwards), as Fanuc and LinuxCNC read them.  G98/G99 change nothing: the job always
retracts to its safe height.
"""

from __future__ import annotations

import re

from .program import INCH, MM, NUMBER, WORD, LineReader, Program, ProgramHole

_COMMENT = re.compile(r"\([^)]*\)")
_NOOP_G = {17, 40, 49, 54, 94, 98, 99}
_NOOP_M = {0, 1, 3, 4, 5, 8, 9}
_CYCLES = {81, 82, 83}


class _State:
    def __init__(self, source: str, initial_z: float | None):
        self.rd = LineReader(source)
        self.scale = MM
        self.incremental = False
        self.cycle: int | None = None
        self.modal: dict[str, float] = {}  # R, Z, P, Q of the active cycle, program units
        self.pending_tool: int | None = None
        self.tool: int | None = None
        self.x = self.y = 0.0
        self.initial_z = initial_z
        self.holes: list[ProgramHole] = []
        self.used_inch = False


def parse(text: str, *, source: str = "<gcode>", initial_z: float | None = None) -> Program:
    """Read a G-code drill program (see the module's docstring).  ``initial_z`` (m above the
    plate surface) is needed only by incremental R words."""
    st = _State(source, initial_z)
    for st.rd.line, raw in enumerate(text.splitlines(), start=1):
        line = _COMMENT.sub("", raw.split(";", 1)[0]).replace(" ", "").replace("\t", "").upper()
        if "(" in line or ")" in line:
            raise st.rd.error("unbalanced parenthesis in a comment")
        if not line or line == "%":
            continue
        if _line(st, line):
            break
    if not st.holes:
        raise st.rd.error("no holes in the program (no G81/G82/G83 cycle drilled)")
    return Program(source=source, format="gcode", holes=tuple(st.holes), tools={},
                   units="inch" if st.used_inch else "mm")


def _words(st: _State, line: str) -> list[tuple[str, str]]:
    words = WORD.findall(line)
    if "".join(a + b for a, b in words) != line:
        raise st.rd.error(f"{line!r}: not a sequence of code words (letter and number)")
    for letter, value in words:
        if not NUMBER.fullmatch(value):
            raise st.rd.error(f"{letter}{value}: not a number")
    return words


def _line(st: _State, line: str) -> bool:
    """Run one line; True at the program's end."""
    words = _words(st, line)
    values: dict[str, float] = {}
    drill_here = False
    for letter, text in words:
        v = float(text)
        if letter == "G":
            drill_here |= _g_code(st, v, letter + text)
        elif letter == "M":
            if _m_code(st, v, letter + text):
                return True
        elif letter == "T":
            if v != int(v) or v < 0:
                raise st.rd.error(f"{letter}{text}: a tool number must be a whole number")
            st.pending_tool = int(v)
        elif letter in "XYRZPQ":
            values[letter] = v
        elif letter == "L":
            raise st.rd.error(f"{letter}{text}: repeat counts (L) are not supported")
        elif letter not in "NFSO":
            raise st.rd.error(f"{letter}{text}: unknown word; allowed G, M, T, X, Y, Z, R, P, "
                              "Q, F, S, N")
    for k in "RZPQ":
        if k in values:
            st.modal[k] = values[k]
    moved = "X" in values or "Y" in values
    _move(st, values)
    if st.cycle is not None and (drill_here or moved):
        _drill(st)
    return False


def _g_code(st: _State, v: float, code: str) -> bool:
    """Apply a G code; True when it starts a canned cycle (which drills on this line)."""
    g = int(v) if v == int(v) else None
    if g in (20, 21):
        st.scale = INCH if g == 20 else MM
        st.used_inch |= g == 20
    elif g in (90, 91):
        st.incremental = g == 91
    elif g in _CYCLES:
        st.cycle = g
        return True
    elif g in (80, 0, 1):
        st.cycle = None
    elif g in (2, 3):
        raise st.rd.error(f"{code}: arcs are not supported (a drill program: G81, G82, G83)")
    elif g not in _NOOP_G:
        raise st.rd.error(f"{code}: unknown code; allowed G00 G01 G20 G21 G80 G81 G82 G83 G90 "
                          "G91 and the no-ops G17 G40 G49 G54 G94 G98 G99")
    return False


def _m_code(st: _State, v: float, code: str) -> bool:
    """Apply an M code; True at the program's end."""
    m = int(v) if v == int(v) else None
    if m == 6:
        if st.pending_tool is None:
            raise st.rd.error(f"{code}: a tool change without a tool (T.. M06)")
        st.tool = st.pending_tool
    elif m in (30, 2):
        return True
    elif m not in _NOOP_M:
        raise st.rd.error(f"{code}: unknown code; allowed M06 M30 M02 and the no-ops "
                          "M00 M01 M03 M04 M05 M08 M09")
    return False


def _move(st: _State, values: dict[str, float]) -> None:
    for letter in "XY":
        if letter in values:
            d = values[letter] * st.scale
            old = st.x if letter == "X" else st.y
            new = old + d if st.incremental else d
            if letter == "X":
                st.x = new
            else:
                st.y = new


def _drill(st: _State) -> None:
    code = f"G{st.cycle}"
    if st.tool is None:
        raise st.rd.error(f"{code}: a hole before a tool is selected (T.. M06)")
    for k in "RZ":
        if k not in st.modal:
            raise st.rd.error(f"{code}: no {k} word yet (the cycle needs R and Z)")
    r, z = st.modal["R"] * st.scale, st.modal["Z"] * st.scale
    if st.incremental:
        if st.initial_z is None:
            raise st.rd.error(f"{code}: an incremental (G91) R needs the initial height "
                              "(the job's safe height)")
        r = st.initial_z + r
        z = r + z
    if r < 0:
        raise st.rd.error(f"{code}: the R plane {r / st.scale:g} is below the plate surface "
                          "(Z0); the plunge must start at or above it")
    if not z < 0:
        raise st.rd.error(f"{code}: the bottom Z {z / st.scale:g} is not below the plate "
                          "surface (Z0): no hole")
    dwell = peck = None
    if st.cycle == 82:
        if "P" not in st.modal or st.modal["P"] < 0:
            raise st.rd.error("G82: needs a dwell P >= 0 (seconds)")
        dwell = st.modal["P"]
    if st.cycle == 83:
        if "Q" not in st.modal or not st.modal["Q"] > 0:
            raise st.rd.error("G83: needs a peck increment Q > 0")
        peck = st.modal["Q"] * st.scale
    st.holes.append(ProgramHole(line=st.rd.line, x=st.x, y=st.y, tool=st.tool, depth=-z,
                                approach=r, dwell=dwell, peck=peck))
