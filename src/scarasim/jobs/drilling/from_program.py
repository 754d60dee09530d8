"""A job's holes from its hole program: read the program, place the board, give each tool
its depth and thrust.

Thrust rule: a ``[[tools]]`` entry's ``force`` and ``per_feed`` are that drill's; a tool
without them gets the job's ``[thrust]`` values, scaled by ``diameter / reference_diameter``
when ``[thrust] reference_diameter`` is given and the program's tool table has the diameter
(at a fixed feed per revolution a twist drill's thrust grows about in proportion to its
diameter), else unscaled.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from ...common.schema import Integer, Number, Reader, Table, Vector
from . import excellon, gcode
from .placement import Placement, fit_fiducials
from .program import EXCELLON_SUFFIXES, GCODE_SUFFIXES, Program, ProgramError
from .records import HEIGHT_M, Hole, Tool

TOOL = Table({
    "tool": Integer("the program's tool number (T01: 1)", minimum=1),
    "depth": Number("m", "depth of this tool's holes below the surface (Excellon; G-code "
                    "takes the program's Z)", default=None, positive=True, minimum=1e-6,
                    maximum=1.0),
    "force": Number("N", "thrust F0 of this drill (default: the [thrust] rule)", default=None,
                    minimum=0.0, maximum=1e4),
    "per_feed": Number("N s/m", "thrust C of this drill (default: the [thrust] rule)",
                       default=None, minimum=0.0, maximum=1e6),
}, "one drill of the program")
BOARD = Table({
    "origin": Vector(2, "x, y in m", "where the program's (0, 0) lies in the base frame",
                     default=None, minimum=-HEIGHT_M, maximum=HEIGHT_M),
    "rotation_deg": Number("deg", "angle of the board's x axis from the base x axis",
                           default=None, minimum=-360.0, maximum=360.0),
}, "where the program's board lies (or fit it to [[fiducials]])", required=False)
FIDUCIAL = Table({
    "nominal": Vector(2, "x, y in m", "the mark in the board's frame (program units "
                      "converted: m)", minimum=-HEIGHT_M, maximum=HEIGHT_M),
    "measured": Vector(2, "x, y in m", "the mark as measured in the base frame",
                       minimum=-HEIGHT_M, maximum=HEIGHT_M),
}, "a fiducial mark")


def read_program(path, *, initial_z: float | None = None) -> Program:
    """Read an Excellon or G-code hole program, chosen by the file's suffix.

    ``initial_z`` (m, program frame: 0 at the plate surface) is the height canned cycles start
    from, needed by incremental (G91) R words."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise ProgramError(f"hole program '{path}': {exc.strerror or exc}") from None
    suffix = path.suffix.lower()
    if suffix in EXCELLON_SUFFIXES:
        return excellon.parse(text, source=str(path))
    if suffix in GCODE_SUFFIXES:
        return gcode.parse(text, source=str(path), initial_z=initial_z)
    raise ProgramError(f"hole program '{path}': unknown suffix {suffix!r}; allowed: Excellon "
                       f"{', '.join(EXCELLON_SUFFIXES)} or G-code {', '.join(GCODE_SUFFIXES)}")


def resolve(base_dir: Path | None, name: str) -> Path:
    path = Path(name)
    return path if path.is_absolute() or base_dir is None else base_dir / path


def read_job_program(rd: Reader, data: Mapping[str, Any], *, base_dir: Path | None,
                     initial_z: float, thrust: Mapping[str, Any], default_depth,
                     error: type):
    """(holes, tools, placement, program path) of a job with ``program = FILE``."""
    path = resolve(base_dir, data["program"])
    try:
        program = read_program(path, initial_z=initial_z)
    except ProgramError as exc:
        raise error(str(exc)) from None
    placement = _placement(rd, data)
    specs = {}
    for n, t in enumerate(data.get("tools", []) or [], start=1):
        where = f"[[tools]] {n}"
        if not isinstance(t, dict):
            raise rd.fail(where, "", t, "must be a table with tool, depth, force, per_feed")
        spec = rd.read(t, where, TOOL)
        if spec["tool"] in specs:
            raise rd.fail(where, "tool", spec["tool"], "given twice")
        specs[spec["tool"]] = spec
    used = sorted({h.tool for h in program.holes})
    for number in specs:
        if number not in used:
            raise rd.fail("[[tools]]", "tool", number, f"the program uses tools {used}")
    tools = tuple(_tool(number, program.tools.get(number), specs.get(number, {}), thrust)
                  for number in used)
    base = placement.apply([(h.x, h.y) for h in program.holes])
    holes = []
    for k, (ph, (x, y)) in enumerate(zip(program.holes, base), start=1):
        depth = ph.depth
        if depth is None:
            depth = specs.get(ph.tool, {}).get("depth") or default_depth
        if depth is None:
            raise error(f"{path}:{ph.line}: hole {k} (tool T{ph.tool:02d}) has no depth: give "
                        f"[[tools]] tool = {ph.tool} depth = ... or [drilling] depth in the job")
        holes.append(Hole(number=k, x=float(x), y=float(y), depth=float(depth), tool=ph.tool,
                          line=ph.line, approach=ph.approach, dwell=ph.dwell, peck=ph.peck))
    return tuple(holes), tools, placement, str(path)


def _tool(number: int, diameter, spec: Mapping[str, Any], thrust: Mapping[str, Any]):
    scale = 1.0
    if thrust.get("reference_diameter") is not None and diameter is not None:
        scale = diameter / thrust["reference_diameter"]
    force = spec.get("force")
    per_feed = spec.get("per_feed")
    return Tool(number=number, diameter=diameter, depth=spec.get("depth"),
                force=thrust["force"] * scale if force is None else force,
                per_feed=thrust["per_feed"] * scale if per_feed is None else per_feed)


def _placement(rd: Reader, data: Mapping[str, Any]) -> Placement:
    import math

    board = rd.read(rd.table(data, "", "board", required=False), "[board]", BOARD)
    fiducials = data.get("fiducials") or []
    if fiducials:
        if board["origin"] is not None or board["rotation_deg"] is not None:
            raise rd.problem("[board]", "give origin and rotation_deg or [[fiducials]], not "
                                        "both")
        if not isinstance(fiducials, list) or not 2 <= len(fiducials) <= 3:
            raise rd.fail("[[fiducials]]", "", fiducials, "2 or 3 tables with nominal = [x, y] "
                                                          "and measured = [x, y]")
        pairs = []
        for n, f in enumerate(fiducials, start=1):
            if not isinstance(f, dict):
                raise rd.fail(f"[[fiducials]] {n}", "", f, "must be a table")
            pairs.append(rd.read(f, f"[[fiducials]] {n}", FIDUCIAL))
        nominal = [p["nominal"] for p in pairs]
        if max(math.dist(a, b) for a in nominal for b in nominal) < 1e-3:
            raise rd.problem("[[fiducials]]", "the nominal marks must lie at least 1 mm apart")
        return fit_fiducials(nominal, [p["measured"] for p in pairs])
    origin = board["origin"] if board["origin"] is not None else (0.0, 0.0)
    angle = board["rotation_deg"] if board["rotation_deg"] is not None else 0.0
    return Placement(origin=(float(origin[0]), float(origin[1])),
                     rotation_rad=math.radians(angle))
