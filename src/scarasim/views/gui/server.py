"""The browser tool's server: static files and a small JSON API, standard library only.

Endpoints (JSON in, JSON out; SI units: rad, m, s, A, V):

=========================  ======================================================================
``GET  /api/robot``         the robot: name, geometry, joint limits, drawing sizes, API limits
``GET  /api/cases``         the paper's cases (start and end configurations) and reference modes
``GET  /api/workspace``     radial and vertical reach, and the reachable x-y region as row runs
                            of a grid (kinematics.reachable_xy, joint limits included)
``POST /api/fk``            ``{"q": [theta1, theta2, d3, theta4]}`` -> tool pose (x, y, z, phi),
                            T, and the points that draw the robot (animation.robot_skeleton)
``POST /api/ik``            ``{"target": [x, y, z, phi]}`` -> both elbow solutions with their
                            limit check, or ``reachable: false`` and the library's message
``POST /api/simulate``      ``{"case": "paper-3", "mode": "quintic"|"step", "t_move", "t_end",
                            "dt_out", "values"}`` or ``{"from": q, "to": q, ...}`` -> time
                            series of the closed loop (joints, tool, currents, voltages,
                            tracking errors, path deviation, drawing points), the ideal path
                            and the summary; ``values`` edits the robot (``{"controller.kp.1":
                            800, ...}``, see /api/parameters), 422 with a message per key
``GET  /api/parameters``    the editable robot values (gains, drive values) with units
``GET  /api/jobs``          the shipped drilling jobs (name and TOML text)
``POST /api/drill``         ``{"toml": job text, "name", "values"}`` -> the drilling cycle as a
                            run (as /api/simulate) plus plate, per-hole errors, cycle time;
                            with ``"plan_only": true`` the job checked, its holes and plate
=========================  ======================================================================

Every input is validated (types, ranges, joint limits, durations between 1 ms and 20 s,
``dt_out`` between 10 us and min(1 s, t_end / 2), at most 20000 output samples, a 64 kB body); a
bad request gets a 4xx answer ``{"error": "..."}``.  Requests are answered by a pool of worker
threads (:mod:`.transport`: bounded threads and connections, read time-outs) and at most
``max_simulations`` simulations run at once (the compiled kernel releases the GIL), so a long
simulation does not hold up the other requests; one more gets 429.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import traceback
from http import HTTPStatus
from typing import Any, Callable

import numpy as np

from ...common.errors import ScarasimError
from . import workbench
from .transport import (MAX_BODY_BYTES, MAX_CONNECTIONS, MAX_HANDLERS, READ_TIMEOUT_S,
                        REQUEST_DEADLINE_S, STATIC_DIR, BoundedServer, Handler)

__all__ = ["Api", "ApiError", "make_server", "serve_in_thread", "STATIC_DIR", "MAX_BODY_BYTES"]

#: Caps on what one request may ask for.
MAX_T_END_S = 20.0
#: t_move, t_end: shorter is no physical move for the page (1e-300 once crashed the kernel)
API_MIN_DURATION_S = 1e-3
DT_OUT_RANGE_S = (1e-5, 1.0)
MAX_SAMPLES = 20_000
MAX_SIMULATIONS = 2
DEFAULT_DT_OUT_S = 2e-3
WORKSPACE_GRID = 201  # cells per side of the workspace grid
MAX_COORD_M = 100.0  # |x|, |y|, |z| of an IK target; anything larger is a typo
MAX_ANGLE_RAD = 1000.0

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1", "[::1]")


class ApiError(Exception):
    """A request the API refuses: HTTP status and a message for the page."""

    def __init__(self, status: int, message: str, fields: dict | None = None):
        super().__init__(message)
        self.status = int(status)
        self.message = message
        self.fields = fields  # per input field, for a message beside each


def _bad(message: str) -> ApiError:
    return ApiError(HTTPStatus.BAD_REQUEST, message)


# --------------------------------------------------------------------------- input checks

_MISSING = object()


def _only_keys(body: dict, allowed: tuple[str, ...]) -> None:
    for key in body:
        if key not in allowed:
            raise _bad(f"unknown key '{key[:60]}'; allowed: {', '.join(allowed)}")


def _show(value) -> str:
    """A value as JSON for an error message, shortened (it may be 60 kB, or nested deep)."""
    try:
        text = json.dumps(value)
    except (RecursionError, ValueError):
        return "a value nested too deeply"
    return text if len(text) <= 60 else text[:60] + "..."


def _as_float(value) -> float | None:
    """``value`` as a finite float, or None: bools, non-numbers, NaN, inf and integers beyond
    the float range (a 400-digit literal) are no numbers here."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        value = float(value)
    except OverflowError:
        return None
    return value if math.isfinite(value) else None


def _number(body: dict, key: str, *, default: Any = _MISSING, unit: str = "") -> float:
    value = body.get(key, default)
    u = f" {unit}" if unit else ""
    if value is _MISSING:
        raise _bad(f"'{key}' is required (a number{u})")
    number = _as_float(value)
    if number is None:
        raise _bad(f"'{key}' must be a finite number{u}; got {_show(value)}")
    return number


def _duration(body: dict, key: str, default: float, lo: float, hi: float,
              allowed: str = "") -> float:
    """A time in seconds within [lo, hi]; the refusal names the field and the allowed range."""
    value = _number(body, key, default=default, unit="s")
    allowed = f"(allowed {allowed or f'{lo:g} s to {hi:g} s'})"
    if value <= 0:
        raise _bad(f"'{key}' = {value:g} s must be > 0 {allowed}")
    if value < lo:
        raise _bad(f"'{key}' = {value:g} s must be >= {lo:g} s {allowed}")
    if value > hi:
        raise _bad(f"'{key}' = {value:g} s must be <= {hi:g} s {allowed}")
    return value


def _vector(body: dict, key: str, names: tuple[str, ...], bounds: tuple[float, ...]) -> list[float]:
    value = body.get(key, _MISSING)
    if value is _MISSING:
        raise _bad(f"'{key}' is required: [{', '.join(names)}]")
    if not isinstance(value, list) or len(value) != len(names):
        raise _bad(f"'{key}' must be a list of {len(names)} numbers [{', '.join(names)}]; "
                   f"got {_show(value)}")
    out = []
    for name, bound, v in zip(names, bounds, value):
        number = _as_float(v)
        if number is None:
            raise _bad(f"'{key}': {name} must be a finite number; got {_show(v)}")
        if abs(number) > bound:
            raise _bad(f"'{key}': {name} = {number:g} is out of range (|{name}| <= {bound:g})")
        out.append(number)
    return out


def _choice(body: dict, key: str, allowed: tuple[str, ...], default: str) -> str:
    value = body.get(key, default)
    if value not in allowed:
        raise _bad(f"'{key}' must be one of {', '.join(allowed)}; got {_show(value)}")
    return value


def _finite(obj):
    """JSON-safe copy: NaN and infinities become null (JSON has no NaN)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return _finite(obj.item())
    return obj


def _series(values, decimals: int) -> list:
    a = np.round(np.asarray(values, dtype=float), decimals)
    return [None if not math.isfinite(v) else v for v in a.tolist()]


# --------------------------------------------------------------------------- the API


class Api:
    """The JSON API over one robot.  ``handle(method, path, body)`` -> (status, answer)."""

    JOINTS = ("theta1", "theta2", "d3", "theta4")

    def __init__(self, robot, *, max_simulations: int = MAX_SIMULATIONS):
        self.robot = robot
        self._sim_slots = threading.BoundedSemaphore(max_simulations)
        self.max_simulations = max_simulations
        self._workspace = None
        self._lock = threading.Lock()
        self.routes: dict[tuple[str, str], Callable[[dict], dict]] = {
            ("GET", "/api/robot"): self.robot_info,
            ("GET", "/api/cases"): self.cases,
            ("GET", "/api/workspace"): self.workspace,
            ("POST", "/api/fk"): self.fk,
            ("POST", "/api/ik"): self.ik,
            ("POST", "/api/simulate"): self.simulate,
            ("GET", "/api/parameters"): self.parameters,
            ("GET", "/api/jobs"): self.jobs,
            ("POST", "/api/drill"): self.drill,
        }

    # -- dispatch ------------------------------------------------------------------------------

    def handle(self, method: str, path: str, body: bytes | None = None) -> tuple[int, dict]:
        """Answer one request.  Never raises: errors become ``{"error": ...}`` with a status."""
        try:
            route = self.routes.get((method, path))
            if route is None:
                if any(p == path for _, p in self.routes):
                    allowed = [m for m, p in self.routes if p == path]
                    raise ApiError(HTTPStatus.METHOD_NOT_ALLOWED,
                                   f"{method} {path}: use {', '.join(allowed)}")
                raise ApiError(HTTPStatus.NOT_FOUND, f"no such endpoint: {path}; have "
                               + ", ".join(sorted({p for _, p in self.routes})))
            data: dict = {}
            if method == "POST":
                data = self._parse(body)
            return HTTPStatus.OK, _finite(route(data))
        except ApiError as exc:
            return exc.status, {"error": exc.message, **({"fields": exc.fields}
                                                          if exc.fields else {})}
        except workbench.FieldErrors as exc:
            return HTTPStatus.UNPROCESSABLE_ENTITY, {"error": str(exc), "fields": exc.fields}
        except ScarasimError as exc:  # the library's own message: limits, unreachable, ...
            return HTTPStatus.UNPROCESSABLE_ENTITY, {"error": str(exc)}
        except Exception as exc:  # a bug: say so, keep serving
            traceback.print_exc(file=sys.stderr)
            return HTTPStatus.INTERNAL_SERVER_ERROR, {
                "error": f"internal error ({type(exc).__name__}: {exc}); please report it"}

    @staticmethod
    def _parse(body: bytes | None) -> dict:
        if not body:
            raise _bad("the request body must be a JSON object; got an empty body")
        if len(body) > MAX_BODY_BYTES:
            raise ApiError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                           f"request body of {len(body)} bytes; at most {MAX_BODY_BYTES}")
        try:
            text = body.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise _bad(f"the request body is not UTF-8 text (byte {exc.start}); send JSON "
                       "encoded as UTF-8") from None
        try:
            data = json.loads(text)
        except RecursionError:  # json's decoder recurses once per level
            raise _bad("the request body is nested too deeply to be a request") from None
        except ValueError as exc:
            raise _bad(f"the request body is not valid JSON: {str(exc)[:120]}") from None
        if not isinstance(data, dict):
            raise _bad(f"the request body must be a JSON object; got {type(data).__name__}")
        return data

    # -- endpoints -----------------------------------------------------------------------------

    def robot_info(self, _: dict) -> dict:
        from ..skeleton import drawing_scale
        from ...model.kinematics import workspace
        from ...model.robot import preset_names

        r = self.robot
        g, lim = r.geometry, r.limits
        w = workspace(r)
        s = drawing_scale(r)
        return {
            "name": r.name, "description": r.description, "source": r.source,
            "presets": preset_names(),
            "geometry": {"L1": g.L1, "L2": g.L2, "d1": g.d1, "d4": g.d4},
            "limits": {n: list(getattr(lim, n)) for n in self.JOINTS},
            "workspace": {"r_min": w.r_min, "r_max": w.r_max, "z_min": w.z_min,
                          "z_max": w.z_max},
            "drawing": {"reach": s.reach, "base_radius": s.base_radius, "floor_z": s.floor_z,
                        "quill_length": s.quill_length},
            "can_simulate": r.controller is not None and r.links is not None
            and r.drives is not None,
            "supply_voltage": [d.Vs for d in r.drives] if r.drives else None,
            "home": self._home(),
            "api_limits": {"max_t_end_s": MAX_T_END_S, "min_duration_s": API_MIN_DURATION_S,
                           "dt_out_range_s": list(DT_OUT_RANGE_S), "max_samples": MAX_SAMPLES,
                           "max_simulations": self.max_simulations,
                           "default_dt_out_s": DEFAULT_DT_OUT_S,
                           "max_body_bytes": MAX_BODY_BYTES},
        }

    def _home(self) -> list[float]:
        """A configuration inside every limit to start the page at: mid-range, elbow bent."""
        lim = self.robot.limits
        mid = [0.5 * (lo + hi) for lo, hi in (lim.theta1, lim.theta2, lim.d3, lim.theta4)]
        t2 = min(max(math.pi / 2, lim.theta2[0]), lim.theta2[1])
        return [mid[0], t2, lim.d3[0], mid[3]]

    def cases(self, _: dict) -> dict:
        from ...motion import scenarios

        return {"cases": [{"name": c.name, "q_start": list(c.q_start), "q_end": list(c.q_end),
                           "figure": c.figure} for c in scenarios.PAPER_CASES.values()],
                "modes": list(scenarios.MODES), "t_move_s": scenarios.T_MOVE,
                "t_end_s": scenarios.T_END}

    def workspace(self, _: dict) -> dict:
        with self._lock:
            if self._workspace is None:
                self._workspace = self._compute_workspace()
            return self._workspace

    def _compute_workspace(self) -> dict:
        from ...model.kinematics import reachable_xy, workspace

        w = workspace(self.robot)
        n = WORKSPACE_GRID
        half = 1.05 * w.r_max
        step = 2 * half / n
        centres = -half + step * (np.arange(n) + 0.5)
        X, Y = np.meshgrid(centres, centres)  # row j: y = centres[j]
        ok = reachable_xy(self.robot, X, Y)
        runs = []
        for j in range(n):
            row = np.concatenate([[False], ok[j], [False]]).astype(np.int8)
            edges = np.flatnonzero(np.diff(row))
            runs.extend([j, int(a), int(b)] for a, b in zip(edges[::2], edges[1::2]))
        return {"r_min": w.r_min, "r_max": w.r_max, "z_min": w.z_min, "z_max": w.z_max,
                "theta1_range": list(w.theta1_range),
                "boundary": workbench.workspace_boundary(self.robot),
                "grid": {"x0": -half, "y0": -half, "step": step, "n": n, "runs": runs,
                         "note": "each run [row, i0, i1] covers the cells i0 <= i < i1 of "
                                 "row j; cell (j, i) spans x0 + i step .. x0 + (i + 1) step"}}

    def _joints(self, body: dict, key: str) -> np.ndarray:
        from ...model.kinematics import limit_violations

        q = _vector(body, key, self.JOINTS, (MAX_ANGLE_RAD, MAX_ANGLE_RAD, MAX_COORD_M,
                                             MAX_ANGLE_RAD))
        bad = limit_violations(self.robot, np.array(q))
        if bad:
            raise ApiError(HTTPStatus.UNPROCESSABLE_ENTITY,
                           f"'{key}' is outside the joint limits: {'; '.join(bad)}")
        return np.array(q)

    def _pose(self, q: np.ndarray) -> dict:
        from ..skeleton import robot_skeleton

        T = self.robot.fk(q)
        sk = robot_skeleton(self.robot, q)
        phi = float(sk["phi"])
        return {"q": q.tolist(),
                "pose": {"x": float(T[0, 3]), "y": float(T[1, 3]), "z": float(T[2, 3]),
                         "phi": phi},
                "T": T.tolist(),
                "skeleton": {k: v.tolist() for k, v in sk.items() if k != "phi"}}

    def fk(self, body: dict) -> dict:
        _only_keys(body, ("q",))
        q = self._joints(body, "q")
        return {**self._pose(q), "within_limits": True}

    def ik(self, body: dict) -> dict:
        from ...model import kinematics
        from ...common.errors import JointLimitError, UnreachableError

        _only_keys(body, ("target",))
        target = _vector(body, "target", ("x", "y", "z", "phi"),
                         (MAX_COORD_M, MAX_COORD_M, MAX_COORD_M, MAX_ANGLE_RAD))
        message = ""
        try:
            sols = [(s.elbow, s.q, s.violations) for s in self.robot.ik(target, elbow="both")]
        except UnreachableError as exc:
            return {"target": target, "reachable": False, "solutions": [], "message": str(exc)}
        except JointLimitError as exc:  # reachable, but no branch within limits: show both
            message = str(exc)
            batch = kinematics.ik(self.robot, np.array([target]), elbow="both")
            sols = [(e, batch.q[0, b], kinematics.limit_violations(self.robot, batch.q[0, b]))
                    for b, e in enumerate(kinematics.ELBOWS)]
        out = []
        for elbow, q, violations in sols:
            q = np.asarray(q, dtype=float)
            pose = self.robot.tool_pose(q)
            out.append({"elbow": elbow, "q": q.tolist(), "within_limits": not violations,
                        "violations": list(violations),
                        "pose": {"x": float(pose[0]), "y": float(pose[1]), "z": float(pose[2]),
                                 "phi": float(pose[3])}})
        return {"target": target, "reachable": True, "solutions": out, "message": message}

    def simulate(self, body: dict) -> dict:
        from ...motion import scenarios, trajectory

        _only_keys(body, ("case", "from", "to", "mode", "t_move", "t_end", "dt_out", "values"))
        self.robot.require_controller()
        robot = workbench.apply_values(self.robot, body.get("values"))
        mode = _choice(body, "mode", tuple(scenarios.MODES), "quintic")
        has_case = "case" in body
        if has_case == ("from" in body or "to" in body):
            raise _bad("give either 'case' (" + ", ".join(scenarios.PAPER_CASES)
                       + ") or both 'from' and 'to' (joint values)")
        t_move, t_end, dt_out = self._durations(body, has_case)
        n_samples = int(round(t_end / dt_out)) + 1
        if n_samples > MAX_SAMPLES:
            raise _bad(f"t_end / dt_out gives {n_samples} samples; at most {MAX_SAMPLES} "
                       f"(raise dt_out to >= {t_end / (MAX_SAMPLES - 1):.3g} s)")
        if mode == "quintic" and t_move > t_end:
            raise _bad(f"'t_move' = {t_move:g} s is longer than 't_end' = {t_end:g} s")
        if has_case:
            case = _choice(body, "case", tuple(scenarios.PAPER_CASES), "")
            ref = scenarios.paper_reference(robot, case, mode=mode, t_move=t_move,
                                            t_end=t_end)
            title = f"{case} ({mode})"
        else:
            if "from" not in body or "to" not in body:
                raise _bad("a motion needs both 'from' and 'to' (joint values)")
            q0, q1 = self._joints(body, "from"), self._joints(body, "to")
            ref = (trajectory.step(robot, q0, q1, t_final=t_end) if mode == "step"
                   else trajectory.quintic(robot, q0, q1, t_move, t_final=t_end))
            title = f"motion ({mode})"
        from ...sim.simulation import simulate

        result = self._bounded(lambda: simulate(robot, ref, t_end=t_end, dt_out=dt_out))
        return self._result_json(robot, result, ref, title)

    def _bounded(self, run: Callable[[], Any]) -> Any:
        """``run()`` in one of the ``max_simulations`` slots; 429 when all are taken."""
        if not self._sim_slots.acquire(blocking=False):
            raise ApiError(HTTPStatus.TOO_MANY_REQUESTS,
                           f"{self.max_simulations} simulations are running already; "
                           "try again when one has finished")
        try:
            return run()
        finally:
            self._sim_slots.release()

    def parameters(self, _: dict) -> dict:
        return {"fields": workbench.editable_fields(self.robot),
                "payload": True}

    def jobs(self, _: dict) -> dict:
        return {"jobs": workbench.example_jobs()}

    def drill(self, body: dict) -> dict:
        _only_keys(body, ("toml", "name", "values", "plan_only"))
        self.robot.require_controller()
        text = body.get("toml")
        if not isinstance(text, str) or not text.strip():
            raise _bad("'toml' is required: the job file's text (see GET /api/jobs)")
        name = body.get("name", "uploaded job")
        name = name[:80] if isinstance(name, str) and name.strip() else "uploaded job"
        job = workbench.load_job_text(text, name)
        if body.get("plan_only", False) is True:  # checked and drawn, not run
            return workbench.job_plan_json(job)
        robot = workbench.apply_values(self.robot, body.get("values"))
        res = self._bounded(lambda: workbench.drill(robot, job))
        stride = -(-res.result.t.size // MAX_SAMPLES)  # at most MAX_SAMPLES to the page
        out = self._result_json(res.job.robot, res.result, res.plan.reference,
                                f"drilling {res.job.name}", stride)
        out["drill"] = workbench.drill_json(res)
        return out

    @staticmethod
    def _durations(body: dict, has_case: bool) -> tuple[float, float, float]:
        """t_move, t_end, dt_out: each within its physical range (a motion's t_end defaults
        to t_move + 1 s, dt_out to 2 ms or t_end / 2, whichever is smaller)."""
        from ...motion import scenarios

        t_move = _duration(body, "t_move", scenarios.T_MOVE, API_MIN_DURATION_S, MAX_T_END_S)
        default_end = scenarios.T_END if has_case else min(t_move + 1.0, MAX_T_END_S)
        t_end = _duration(body, "t_end", default_end, API_MIN_DURATION_S, MAX_T_END_S)
        lo, hi = DT_OUT_RANGE_S
        dt_out = _duration(body, "dt_out", min(DEFAULT_DT_OUT_S, t_end / 2), lo,
                           min(hi, t_end / 2), f"{lo:g} s to min({hi:g} s, t_end / 2)")
        return t_move, t_end, dt_out

    @staticmethod
    def _result_json(robot, result, ref, title: str, stride: int = 1) -> dict:
        from ..skeleton import robot_skeleton

        errors = workbench.error_columns(robot, result, ref)

        def col(name):  # every stride-th sample
            return np.asarray(errors[name] if name in errors else result[name])[::stride]

        q = result.array(["q1", "q2", "q3", "q4"])[::stride]
        sk = robot_skeleton(robot, q)
        ideal = robot.tool_pose(ref.ideal_path(n=501))
        cols: dict[str, list] = {"t": _series(result.t[::stride], 6)}
        for j in range(1, 5):
            d = 7 if j == 3 else 6
            cols[f"q{j}"] = _series(col(f"q{j}"), d)
            cols[f"q{j}_ref"] = _series(col(f"q{j}_ref"), d)
        for j in range(1, 4):
            cols[f"i{j}"] = _series(col(f"i{j}"), 5)
            cols[f"v{j}"] = _series(col(f"v{j}"), 4)
            cols[f"e{j}"] = _series(col(f"e{j}"), 9)
        cols["path_dev"] = _series(col("path_dev"), 10)
        for n in ("x", "y", "z"):
            cols[n] = _series(col(n), 7)
        cols["phi"] = _series(col("phi"), 6)
        cols["elbow_x"] = _series(sk["elbow"][:, 0], 7)
        cols["elbow_y"] = _series(sk["elbow"][:, 1], 7)
        cols["flange_z"] = _series(sk["flange"][:, 2], 7)
        cols["quill_top_z"] = _series(sk["quill_top"][:, 2], 7)
        cols["axis_x"] = _series(sk["tool_axis"][:, 0], 5)
        cols["axis_y"] = _series(sk["tool_axis"][:, 1], 5)
        return {"title": title, "success": bool(result.success), "message": result.message,
                "reference": ref.kind, "n_samples": len(cols["t"]), "columns": cols,
                "ideal_path": {"x": _series(ideal[:, 0], 7), "y": _series(ideal[:, 1], 7)},
                "summary": dict(result.summary),
                "supply_voltage": [d.Vs for d in robot.drives]}


# --------------------------------------------------------------------------- the server


def make_server(robot, *, host: str = "127.0.0.1", port: int = 0, quiet: bool = True,
                max_simulations: int = MAX_SIMULATIONS, read_timeout: float = READ_TIMEOUT_S,
                max_handlers: int = MAX_HANDLERS, max_connections: int = MAX_CONNECTIONS,
                request_deadline: float = REQUEST_DEADLINE_S) -> BoundedServer:
    """An HTTP server for the page and the API over ``robot`` (not yet serving).

    ``port=0`` picks a free port; the server's ``url`` attribute gives the address.  Call
    ``serve_forever()`` (or :func:`serve_in_thread`) and ``shutdown()``; ``server_close()``.
    ``read_timeout`` (s) closes a connection that sends nothing for that long, and a request
    must arrive whole within ``request_deadline`` (s); at most
    ``max_handlers`` requests are answered at once, and past ``max_connections`` open
    connections a client gets 503 (:mod:`.transport`).  ValueError for a limit out of range.
    """
    api = Api(robot, max_simulations=max_simulations)
    loopback = host in LOOPBACK_NAMES
    handler = type("ApiHandler", (Handler,), {
        "api": api, "quiet": quiet,
        "allowed_hosts": ("127.0.0.1", "localhost", "::1") if loopback else None})
    server_cls = BoundedServer
    if ":" in host:  # an IPv6 literal
        import socket

        server_cls = type("BoundedServer6", (BoundedServer,), {"address_family": socket.AF_INET6})
    server = server_cls((host.strip("[]"), port), handler, read_timeout=read_timeout,
                        max_handlers=max_handlers, max_connections=max_connections,
                        request_deadline=request_deadline)
    server.api = api
    shown = f"[{host.strip('[]')}]" if ":" in host else host
    server.url = f"http://{shown}:{server.server_address[1]}/"
    return server


def serve_in_thread(server: BoundedServer) -> threading.Thread:
    """Run ``server.serve_forever`` in a daemon thread (tests, notebooks); returns the thread."""
    thread = threading.Thread(target=server.serve_forever, name="scarasim-gui", daemon=True)
    thread.start()
    return thread
