"""`scarasim animate RUN_DIR --out FILE.gif|FILE.mp4`: an animation of a simulated run."""

from __future__ import annotations

import argparse
from pathlib import Path


def _view_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT in pixels, e.g. 800x600")
    return w, h


def _fps(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    from ..views.animation import MAX_FPS, MIN_FPS

    if not (MIN_FPS <= value <= MAX_FPS):
        raise argparse.ArgumentTypeError(f"{text} frames per second: allowed {MIN_FPS:g} to "
                                         f"{MAX_FPS:g}")
    return value


def cmd_animate(args) -> int:
    from ..views import animation
    from ._common import UserError
    from ..common.errors import RobotFileError
    from ..model.robot import load_robot
    from ..views.report import check_writable

    check_writable(args.out)  # before reading and rendering anything
    if Path(args.out).is_dir():
        raise UserError(f"--out {args.out}: is a folder; give the animation file's name, "
                        "e.g. run.gif")
    columns, summary = animation.read_run(args.run_dir)
    robot_ref = args.robot if args.robot is not None else summary.get("robot")
    if not robot_ref:
        raise UserError(f"{args.run_dir}: summary.json names no robot; give --robot NAME|FILE")
    try:
        robot = load_robot(robot_ref)
    except RobotFileError as exc:
        if args.robot is not None:
            raise
        # summary.json holds the robot's name; a robot from a file is not found by its name
        raise UserError(f"{args.run_dir}: summary.json names robot '{robot_ref}', which "
                        f"cannot be loaded ({exc}); give --robot NAME|FILE") from None
    out = animation.animate(columns, robot, args.out, fps=args.fps, view=args.view,
                            size=args.size, progress=not args.quiet)
    print(f"wrote {out}")
    return 0


def register(subparsers) -> None:
    from ..views.animation import DEFAULT_FPS, VIEWS

    p = subparsers.add_parser(
        "animate", help="animate a simulated run into a GIF or an MP4",
        description="Draw the robot (base, main arm, fore arm, quill, tool) to scale from the "
        "robot file at each frame of a run written by `scarasim simulate ... --out DIR`, with "
        "the tool path traced and the time and joint values shown.  GIF through Pillow; MP4 "
        "through ffmpeg (install it with e.g. `apt-get install ffmpeg`).  One frame every "
        "1/FPS s of simulated time (real-time playback).")
    p.add_argument("run_dir", metavar="RUN_DIR",
                   help="folder with timeseries.csv and summary.json (from `scarasim simulate`)")
    p.add_argument("--out", required=True, metavar="FILE.gif|FILE.mp4",
                   help="animation file to write; the format follows the suffix")
    p.add_argument("--fps", type=_fps, default=DEFAULT_FPS,
                   help=f"frames per second of simulated time (default {DEFAULT_FPS:g})")
    p.add_argument("--view", choices=VIEWS, default="both",
                   help="top (x-y), side (x-z), 3d, or both = top and side (default both)")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="robot preset or TOML file (default: the robot named in summary.json)")
    p.add_argument("--size", type=_view_size, default=None, metavar="WxH",
                   help="frame size in pixels (default depends on the view, e.g. 1000x500)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=cmd_animate)
