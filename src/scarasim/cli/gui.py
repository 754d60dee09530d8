"""`scarasim gui`: the interactive browser tool on a local web server."""

from __future__ import annotations

import argparse

from ._common import _robot_arg

DEFAULT_PORT = 8765


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a port number") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port {value}: allowed 0 (any free port) .. 65535")
    return value


def cmd_gui(args) -> int:
    import sys
    import webbrowser

    from ._common import UserError
    from ..views.gui.server import LOOPBACK_NAMES, make_server
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    try:
        server = make_server(robot, host=args.host, port=args.port, quiet=not args.verbose)
    except OSError as exc:
        hint = " (give --port 0 for any free port)" if args.port else ""
        raise UserError(f"cannot serve on {args.host}:{args.port}: {exc.strerror or exc}{hint}") \
            from None
    if args.host not in LOOPBACK_NAMES:
        print(f"warning: serving on {args.host}: anyone who can reach this address can use "
              "the page and run simulations on this machine", file=sys.stderr)
    print(f"scarasim gui: robot '{robot.name}' at {server.url}  (Ctrl-C to stop)", flush=True)
    if not args.no_browser:
        webbrowser.open(server.url)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        print("scarasim gui: stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "gui", help="interactive browser tool: 3-D view, joints, IK, simulations, compare, drilling",
        description="Serve the browser tool on a local web server and open it: the robot "
        "drawn to scale in 3-D, from above and from the side, joint sliders with the tool "
        "pose, inverse kinematics, the reachable workspace, closed-loop simulations of the "
        "paper's cases or of a motion between two poses with plots (path deviation, tracking "
        "error, joints, currents, voltages; SVG/PNG/CSV export) and playback, gains and drive "
        "values to edit and up to four runs to compare, and drilling jobs with per-hole "
        "errors and the cycle time.  Every "
        "number comes from the library through the server's JSON API; the page needs no "
        "internet.  A bad request gets a 4xx JSON error; a connection silent for 10 s is "
        "closed, and a request must arrive whole within 30 s; 64 requests are answered at "
        "once, and past 512 open connections a client gets 503.")
    _robot_arg(p)
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=_port, default=DEFAULT_PORT,
                   help=f"port to listen on (default {DEFAULT_PORT}; 0 = any free port)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.add_argument("--verbose", action="store_true", help="log every request on stderr (one short line each)")
    p.set_defaults(func=cmd_gui)
