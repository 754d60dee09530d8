"""scarasim's build backend: setuptools' (``setuptools.build_meta``), whose wheel also carries the
compiled simulation kernels (issue 15).

``pip install .``, ``pip wheel .``, ``python -m build`` and ``pip install scarasim-X.tar.gz`` all
build the wheel here: after setuptools has built it, ``scarasim warmup`` runs once against the
built package (numba compiles every kernel into its in-tree cache, ``__pycache__/*.nbi|nbc``,
one to a few minutes), and the cache files are added to the wheel and its RECORD.  The first
command after the install then loads the kernels instead of compiling them: common/jit.py stamps
the cache by the sources' content, so the install's new file times keep it valid.  numba
itself decides whether a kernel fits: the same numba, Python and CPU as at the build (a wheel
built elsewhere compiles at its first run, with the one line saying so).

An editable install (``pip install -e .``) warms the source tree up in place.
A wheel with kernels is tagged for this Python and platform (``cp311-none-linux_x86_64``, not
``py3-none-any``): numba's machine code fits no other.
``SCARASIM_KERNEL_SEED=FOLDER`` names a package folder whose valid kernels the build borrows
(then it only loads them: seconds; the tests do); by default a build compiles afresh: a tree's
cache can hold kernels compiled with a developer switch (``SCARASIM_FASTMATH``), which numba's
cache key does not tell apart.  ``SCARASIM_PRECOMPILE=0`` builds the plain wheel (and asks for no numba
at build time): for a wheel meant for other machines.  Where numba cannot be imported at build
time (``--no-build-isolation`` without it) or the warm-up fails, the plain wheel is built, with
a line on stderr; its first run compiles.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F401,F403 - the hooks not wrapped below

# what the warm-up imports, for the build environment: pyproject's dependencies but matplotlib,
# with their bounds (tests/test_packaging_backend.py holds the two lists equal)
KERNEL_REQUIRES = [
    "numpy>=1.24; python_version < '3.12'",
    "numpy>=1.26; python_version == '3.12'",
    "numpy>=2.1; python_version >= '3.13'",
    "scipy>=1.10; python_version < '3.12'",
    "scipy>=1.11.2; python_version == '3.12'",
    "scipy>=1.14.1; python_version >= '3.13'",
    "numba>=0.58; python_version < '3.12'",
    "numba>=0.59; python_version == '3.12'",
    "numba>=0.61; python_version >= '3.13'",
    "tqdm>=4.62",
    "tomli>=2.0; python_version < '3.11'",
]
PACKAGE = "scarasim"
_WARM_UP = ("import json, sys\n"
            "from pathlib import Path\n"
            "from scarasim.cli import warmup\n"
            "used = warmup.warm_up()\n"
            "files = warmup.kernel_cache_files(Path(sys.argv[1]), used)\n"
            "Path(sys.argv[2]).write_text(json.dumps([str(f) for f in files]))\n")


def _precompile() -> bool:
    return os.environ.get("SCARASIM_PRECOMPILE", "1") != "0"


#: The terminal the build's lines also go to: pip captures a backend's output and shows it only
#: with -v or on failure, and the kernels take minutes to compile.
TERMINAL = "/dev/tty"


def _say(message: str) -> None:
    """A line on stderr and, when pip has taken stderr away from a terminal, on the terminal
    itself (where there is one: not on CI)."""
    line = f"scarasim build: {message}"
    print(line, file=sys.stderr, flush=True)
    if sys.stderr.isatty():
        return
    try:
        with open(TERMINAL, "w") as tty:
            tty.write(line + "\n")
    except OSError:  # no controlling terminal
        pass


def get_requires_for_build_wheel(config_settings=None):
    extra = KERNEL_REQUIRES if _precompile() else []
    return [*_setuptools.get_requires_for_build_wheel(config_settings), *extra]


def get_requires_for_build_editable(config_settings=None):
    extra = KERNEL_REQUIRES if _precompile() else []
    return [*_setuptools.get_requires_for_build_editable(config_settings), *extra]


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    name = _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)
    if _precompile() and _numba_importable():
        try:
            name = _add_kernels(Path(wheel_directory) / name).name
        except Exception as exc:  # noqa: BLE001 - a full disk, a bad zip: the plain wheel
            _say(f"the kernels could not be added ({type(exc).__name__}: {exc}): none in the "
                 "wheel (its first run compiles them)")
    return name


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    name = _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)
    if _precompile() and _numba_importable():
        package = Path("src", PACKAGE).resolve()
        _say("compiling the simulation kernels in the source tree (once; later builds load them)")
        with tempfile.TemporaryDirectory(prefix="scarasim-kernels-") as tmp:
            _warm_up(package.parent, package, Path(tmp, "files.json"))
    return name


def _numba_importable() -> bool:
    import importlib.util

    if importlib.util.find_spec("numba") is None:
        _say("numba is not importable here: no compiled kernels in the wheel "
             "(its first run compiles them)")
        return False
    return True


def _add_kernels(wheel: Path) -> Path:
    """Compile the kernels against the wheel's own files and add their cache files to it,
    tagged for this Python and platform: the wheel's path then (unchanged if none were
    added, or where adding them failed)."""
    with tempfile.TemporaryDirectory(prefix="scarasim-kernels-") as tmp:
        root = Path(tmp, "tree")
        with zipfile.ZipFile(wheel) as whl:
            whl.extractall(root, [n for n in whl.namelist() if n.startswith(PACKAGE + "/")])
        package = root / PACKAGE
        lent = _borrow_kernels(package)
        _say("compiling the simulation kernels into the wheel (one to a few minutes; "
             "SCARASIM_PRECOMPILE=0 skips)" if not lent else
             f"the source tree lent {lent} kernel cache files: compiling only what they lack")
        files = _warm_up(root, package, Path(tmp, "files.json"))
        if not files:
            return wheel
        tagged = _append_to_wheel(wheel, root, files, _interpreter_tag())
        _say(f"added {len(files)} kernel cache files: {tagged.name}")
        return tagged


def _borrow_kernels(package: Path) -> int:
    """Copy SCARASIM_KERNEL_SEED's kernel cache (a package folder) into the built package, if
    that is set: valid kernels then load instead of compiling (common.jit's stamp covers each
    kernel's callees).  Not the tree's own by default: a kernel compiled with
    SCARASIM_FASTMATH=1 would be lent as if exact; a build compiles afresh unless told."""
    if not os.environ.get("SCARASIM_KERNEL_SEED"):
        return 0
    seed = Path(os.environ["SCARASIM_KERNEL_SEED"])
    copied = 0
    for cached in sorted(seed.glob("**/__pycache__/*.nb[ic]")):
        target = package / cached.relative_to(seed)
        if target.parent.parent.is_dir():  # a source folder the wheel has
            target.parent.mkdir(exist_ok=True)
            shutil.copyfile(cached, target)
            copied += 1
    return copied


def _warm_up(root: Path, package: Path, listing: Path) -> list[Path]:
    """Run ``scarasim warmup`` on the package under root in a fresh process; the cache files it
    leaves that numba would load (an empty list, with a line saying why, if it failed)."""
    # numba's own cache folder, no JIT, fastmath (not in numba's cache key): not for a wheel
    unset = ("NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT", "SCARASIM_FASTMATH")
    env = {k: v for k, v in os.environ.items() if k not in unset}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(root), env.get("PYTHONPATH")]))
    p = subprocess.run([sys.executable, "-c", _WARM_UP, str(package), str(listing)], cwd=root,
                       env=env, capture_output=True, text=True)
    if p.returncode != 0:
        tail = (p.stderr.strip().splitlines() or ["(no message)"])[-1]
        _say(f"the kernels did not compile ({tail}): none in the wheel (its first run compiles)")
        return []
    return [Path(f) for f in json.loads(listing.read_text())]


def _interpreter_tag() -> str:
    """The wheel tag of kernels compiled here: numba's cache holds machine code for this
    Python's version and this platform (cp311-none-linux_x86_64), whatever the ABI."""
    import sysconfig

    platform = sysconfig.get_platform().replace("-", "_").replace(".", "_")
    return f"cp{sys.version_info[0]}{sys.version_info[1]}-none-{platform}"


def _record_line(arcname: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{arcname},sha256={digest},{len(data)}"


def _append_to_wheel(wheel: Path, root: Path, files: list[Path], tag: str | None = None) -> Path:
    """The wheel rewritten with the files added (before its .dist-info, RECORD last) and, if
    ``tag`` is given, renamed and its WHEEL file's Tag set to it (from py3-none-any: with the
    kernels it fits one Python and platform, so pip neither takes it from its cache for
    another Python nor installs it where its kernels cannot load).  Written aside and renamed:
    a failure leaves the wheel as it was and no part file; returns the new wheel's path."""
    target = wheel if tag is None else wheel.with_name(
        "-".join(wheel.name[:-len(".whl")].split("-")[:2] + [tag]) + ".whl")
    part = target.with_name(target.name + ".part")
    try:
        with zipfile.ZipFile(wheel) as old, \
                zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as new:
            items = old.infolist()
            record = next(i for i in items if i.filename.endswith(".dist-info/RECORD"))
            own = record.filename + ","
            lines = [ln for ln in old.read(record).decode().splitlines()
                     if ln and not ln.startswith(own)]
            contents = {i.filename: old.read(i) for i in items if i is not record}
            if tag is not None:
                info = next(n for n in contents if n.endswith(".dist-info/WHEEL"))
                kept = [ln for ln in contents[info].decode().splitlines()
                        if not ln.startswith("Tag:")]
                contents[info] = ("\n".join([*kept, f"Tag: {tag}"]) + "\n").encode()
                lines = [_record_line(info, contents[info]) if ln.startswith(info + ",") else ln
                         for ln in lines]
            meta = [i for i in items if ".dist-info/" in i.filename and i is not record]
            for item in [i for i in items if ".dist-info/" not in i.filename]:
                new.writestr(item, contents[item.filename])
            for path in files:
                arcname, data = path.relative_to(root).as_posix(), path.read_bytes()
                added = zipfile.ZipInfo(arcname, date_time=record.date_time)
                added.external_attr, added.compress_type = 0o644 << 16, zipfile.ZIP_DEFLATED
                new.writestr(added, data)
                lines.append(_record_line(arcname, data))
            for item in meta:
                new.writestr(item, contents[item.filename])
            new.writestr(record, "\n".join([*lines, own + ","]) + "\n")
        os.replace(part, target)
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    if target != wheel:
        with contextlib.suppress(OSError):  # (the plain wheel beside it is only clutter)
            wheel.unlink()
    return target
