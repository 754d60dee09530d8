"""`scarasim examples DIR`: copy the example files shipped with scarasim into a folder."""

from __future__ import annotations

from pathlib import Path

from ._common import UserError

#: What each shipped example is, as `scarasim examples` lists it.
ABOUT = {
    "my_path.csv": "a reference t,q1,q2,q3,q4: scarasim simulate --reference my_path.csv",
    "my_robot.toml": "a robot file of your own (desktop SCARA): scarasim robot check my_robot.toml",
    "study.toml": "a 9-run design study: scarasim sweep study.toml --out out/s",
    "study_gear_vs_gain.toml": "a 35-run study, gear ratio against gain: scarasim sweep ...",
    "drill_job.toml": "a 10-hole drilling job: scarasim drill drill_job.toml --out out/drill",
    "pcb_board.drl": "an Excellon drill program (256 holes, 4 drills) for pcb_board_job.toml",
    "pcb_board_job.toml": "a board drilled from its Excellon program: scarasim drill "
                          "pcb_board_job.toml",
    "part_bracket.nc": "a G-code program (G81/G82/G83, inch) for part_bracket_job.toml",
    "part_bracket_job.toml": "a part drilled from G-code, placed by fiducials: scarasim drill "
                             "part_bracket_job.toml",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "examples", help="copy the example files (robot, reference, study, drilling job) out",
        description="Copy the example files shipped with scarasim into DIR (created if "
        "missing) and list what was written: " + "; ".join(
            f"{name}: {text.split(':')[0]}" for name, text in ABOUT.items())
        + ".  Files already in DIR are left alone (nothing is written) unless --force.")
    p.add_argument("dir", metavar="DIR", help="folder to copy the examples into")
    p.add_argument("--force", action="store_true",
                   help="overwrite example files that already exist in DIR")
    p.set_defaults(func=cmd_examples)


def shipped() -> dict[str, str]:
    """The example files in the installed package: {file name: text}."""
    from importlib import resources

    folder = resources.files("scarasim") / "examples"
    return {f.name: f.read_text(encoding="utf-8") for f in sorted(folder.iterdir(),
                                                                    key=lambda f: f.name)
            if f.is_file() and not f.name.startswith((".", "_"))}


def cmd_examples(args) -> int:
    from ..common.fileio import write_text

    out = Path(args.dir)
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a folder")
    files = shipped()
    taken = [name for name in files if (out / name).exists()]
    if taken and not args.force:  # refuse before writing anything
        raise UserError(f"{out} already has {', '.join(taken)}; add --force to overwrite "
                        f"{'it' if len(taken) == 1 else 'them'}")
    for name, text in files.items():
        write_text(out / name, text)
        print(f"wrote {out / name}" + (f"  ({ABOUT[name]})" if name in ABOUT else ""))
    return 0
