"""Compilation switches shared by the compiled modules (kernel, metrics, fastkin).

numba compiles the decorated functions to machine code, cached on disk (``cache=True``) so a
second process loads them instead of compiling; the cache beside the sources is stamped by their
content, so the kernels a wheel carries (build_backend/) load after pip installs it.  Without
numba, or with NUMBA_DISABLE_JIT=1, the same functions run as plain Python: slower, same
numbers (to rounding).

Where neither the package folder nor the user's cache folder is writable, numba refuses to
cache ("no locator available"); the kernels are then cached in a private folder under the
temporary directory (one warning line on stderr), or not cached at all when even that fails.
:func:`announce_compilation` prints one line on a terminal while a kernel really compiles (a
cache miss), so the first run's wait is explained.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import stat
import sys
import tempfile

# Parallel regions (simulate_batch) must not leave OpenMP threads spinning afterwards: on a
# 2-core machine they would steal the core of the serial code that runs next.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

COMPILING_MESSAGE = "scarasim: compiling the simulation kernels (once; later runs load them)..."
_cache = {"enabled": True}  # False once no folder at all can hold the cache
_announcing: list = []  # the streams a compilation is announced on (one listener each)


def private_cache_dir() -> str | None:
    """A folder under the temporary directory that only this user can write, or None.

    Its kernels are loaded by later processes (numba unpickles them), so a folder someone else
    created or can write is never used: a fresh ``mkdtemp`` folder is taken instead.
    """
    path = os.path.join(tempfile.gettempdir(), f"scarasim-numba-{os.getuid()}")
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.lstat(path)
        if (stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid()
                and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)):
            return path
        return tempfile.mkdtemp(prefix="scarasim-numba-")
    except OSError:
        return None


def _preload_cython_blas() -> None:
    """Load scipy.linalg.cython_blas without the package scipy.linalg.

    numba probes for BLAS when its registries load (before the first kernel runs, cached or
    not) by importing scipy.linalg.cython_blas, whose package imports all of scipy.linalg
    (about 0.2 s; no kernel uses it).  The extension module alone loads in about 10 ms: it
    is imported once under a bare stand-in for its package, which is removed again, so a
    later ``import scipy.linalg`` loads the real package and numba's probe finds the module
    it asks for.  Any failure leaves the import to numba, as before.
    """
    if "scipy.linalg" in sys.modules or "scipy.linalg.cython_blas" in sys.modules:
        return
    import importlib
    import importlib.util
    import types

    try:
        import scipy

        spec = importlib.util.find_spec("scipy.linalg")
        stand_in = types.ModuleType("scipy.linalg")
        stand_in.__path__ = list(spec.submodule_search_locations)
        stand_in.__spec__ = spec
        sys.modules["scipy.linalg"] = stand_in
        try:
            importlib.import_module("scipy.linalg.cython_blas")
        finally:
            del sys.modules["scipy.linalg"]
            if vars(scipy).get("linalg") is stand_in:  # (getattr would import it)
                delattr(scipy, "linalg")
    except Exception:  # noqa: BLE001 - numba imports it the usual way
        sys.modules.pop("scipy.linalg.cython_blas", None)


# --------------------------------------------------------------------------- kernels by content
# The in-tree cache (numba's ``__pycache__/*.nbi`` index and ``*.nbc`` kernels beside each source)
# stamped by the source's content, for scarasim's own files: a wheel's prebuilt kernels
# (build_backend/) then load after pip installs them with new file times, as do a checkout's
# after git touches its files.  numba 0.68 (here) stamps by content itself; older releases
# (0.58, the floor) by the file's time and size.  Whether a kernel fits stays numba's check:
# its version, the Python, the function's bytecode, the signature and the CPU.
_PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the scarasim folder


@functools.lru_cache(maxsize=None)
def _content_hash(path: str, mtime_ns: int, size: int) -> bytes:
    with open(path, "rb") as f:  # (time and size in the key: a file edited while running)
        return hashlib.sha256(f.read()).digest()


def _file_hash(path: str) -> bytes:
    st = os.stat(path)
    return _content_hash(path, st.st_mtime_ns, st.st_size)


# A kernel is compiled with the code of the jitted functions it calls and the values of the
# globals it reads, from whichever file; numba stamps it by its own file alone, so an edited
# callee elsewhere would leave a stale kernel loading (after a `git pull` into an editable
# install, say).  The layers (tests/test_architecture.py) bound what a file may import: a
# kernel's stamp covers its folder and every lower layer, the folders that may hold compiled
# code.  engines, views and cli hold none and no kernel imports them.
KERNEL_LAYERS = ("common", "model", "motion", "sim", "jobs")


@functools.lru_cache(maxsize=None)
def _layer_entries(root: str, layer: str) -> bytes:
    """Each .py file of one layer under root as its path and sha256 (once a process)."""
    entries = []
    for folder, dirs, files in sorted(os.walk(os.path.join(root, layer))):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(f for f in files if f.endswith(".py")):
            path = os.path.join(folder, name)
            entries.append(os.path.relpath(path, root).encode() + b"\0" + _file_hash(path))
    return b"".join(entries)


@functools.lru_cache(maxsize=None)
def _layers_digest(root: str, upto: str) -> bytes:
    """sha256 over the .py files of KERNEL_LAYERS up to ``upto`` under root (each layer read
    once a process)."""
    digest = hashlib.sha256()
    for layer in KERNEL_LAYERS[: KERNEL_LAYERS.index(upto) + 1]:
        digest.update(_layer_entries(root, layer))
    return digest.digest()


@functools.lru_cache(maxsize=None)
def _layer_of(path: str, root: str) -> tuple[str, str | None]:
    """(the package root, the KERNEL_LAYERS folder of path or None), both paths with their
    links resolved: numba names a kernel's file as imported, the warm-up as found on disk."""
    root = os.path.realpath(root)
    parts = os.path.relpath(os.path.realpath(path), root).split(os.sep)
    return root, parts[0] if len(parts) > 1 and parts[0] in KERNEL_LAYERS else None


def source_stamp(path: str) -> bytes:
    """The stamp an index of scarasim's kernel cache carries: for a file in KERNEL_LAYERS the
    sha256 of its layer's and the lower layers' sources, else the sha256 of the file."""
    root, layer = _layer_of(path, _PACKAGE_ROOT)
    return _file_hash(path) if layer is None else _layers_digest(root, layer)


def _is_own_source(path: str) -> bool:
    root = os.path.join(_PACKAGE_ROOT, "")
    return os.path.abspath(path).startswith(root)


def _numba_class(caching, name: str) -> type:
    """numba.core.caching's class ``name``: public from numba 0.62, ``_name`` before."""
    found = getattr(caching, name, None)
    return found if found is not None else getattr(caching, "_" + name)


def _register_content_locators(caching) -> tuple[type, type]:
    """Put the content-stamped locators first in numba's list, once: the in-tree cache, then
    the user's cache folder (where the package's folder is read-only), which borrows the kernels
    the package's folder holds."""
    impl = _numba_class(caching, "CacheImpl")
    known = {cls.__name__: cls for cls in impl._locator_classes}
    if "ScarasimCacheLocator" in known:
        return known["ScarasimCacheLocator"], known["ScarasimUserCacheLocator"]

    class _OwnSources:
        def get_source_stamp(self):
            return source_stamp(self._py_file)

        @classmethod
        def from_function(cls, py_func, py_file):
            if caching.config.CACHE_DIR or not _is_own_source(py_file):
                return None  # NUMBA_CACHE_DIR set, or not scarasim's: numba's own locators
            return super().from_function(py_func, py_file)

    class ScarasimCacheLocator(_OwnSources, _numba_class(caching, "InTreeCacheLocator")):
        """numba's in-tree cache, stamped by content, for scarasim's own sources only."""

    class ScarasimUserCacheLocator(_OwnSources, _numba_class(caching, "UserWideCacheLocator")):
        """numba's user-wide cache folder, stamped by content, for scarasim's own sources where
        their folder is read-only (a system-wide install), lent the kernels it holds."""

        @classmethod
        def from_function(cls, py_func, py_file):
            self = super().from_function(py_func, py_file)
            if self is not None:
                _lend_installed_kernels(py_file, self.get_cache_path())
            return self

    impl._locator_classes[:0] = [ScarasimCacheLocator, ScarasimUserCacheLocator]
    return ScarasimCacheLocator, ScarasimUserCacheLocator


_lent: set = set()  # (source, cache folder) pairs done in this process


def _lend_installed_kernels(py_file: str, cache_path: str) -> None:
    """Copy the kernels a read-only package folder holds for py_file (``__pycache__`` beside it)
    into the user's cache folder, index by index, where that holds no fresh index of its own."""
    if (py_file, cache_path) in _lent:
        return
    _lent.add((py_file, cache_path))
    installed = os.path.join(os.path.dirname(py_file), "__pycache__")
    module = os.path.splitext(os.path.basename(py_file))[0] + "."
    try:
        names = sorted(n for n in os.listdir(installed) if n.startswith(module))
    except OSError:
        return
    stamp = source_stamp(py_file)
    for index in [n for n in names if n.endswith(".nbi")]:
        if _index_stamp(os.path.join(cache_path, index)) == stamp:
            continue  # the user's own is fresh (and may hold more signatures)
        kernels = [n for n in names if n.startswith(index[:-3]) and n.endswith(".nbc")]
        for name in kernels + [index]:  # the index last: it names the kernels
            _copy_atomically(os.path.join(installed, name), os.path.join(cache_path, name))


def read_index(path) -> tuple | None:
    """A numba cache index's (numba version, source stamp, {signature key: kernel file}),
    or None where it is missing, partial or foreign."""
    import pickle

    try:
        with open(path, "rb") as f:
            version = pickle.load(f)
            stamp, overloads = pickle.loads(f.read())
        return version, stamp, overloads
    except Exception:  # noqa: BLE001 - not an index numba would read either
        return None


def _index_stamp(path: str):
    """The source stamp a numba cache index carries (None if unreadable)."""
    index = read_index(path)
    return None if index is None else index[1]


def _copy_atomically(source: str, target: str) -> None:
    import shutil

    from .fileio import atomic_path

    with contextlib.suppress(OSError), atomic_path(target) as part:  # (else it compiles)
        shutil.copyfile(source, part)
# --------------------------------------------------------------------------- (end)


def _import_numba():
    """numba, imported without PyYAML where no ``.numba_config.yaml`` is in the working folder.

    numba's config imports yaml, if installed (dask and mkdocs bring it), only to read that
    file: about 30 ms of a command's start.  yaml is held out of that import alone (a None in
    sys.modules) and put back; a yaml imported before, or the file present, is left as it is.
    """
    held = "yaml" not in sys.modules and not os.path.isfile(".numba_config.yaml")
    if held:
        sys.modules["yaml"] = None  # type: ignore[assignment]
    try:
        import numba
    finally:
        if held and sys.modules.get("yaml", 0) is None:
            del sys.modules["yaml"]
    if held:  # numba reads the file again at each compile: yaml then imports when it is there
        import importlib.util

        if importlib.util.find_spec("yaml") is not None:
            config = sys.modules["numba.core.config"]
            config.yaml, config._HAVE_YAML = _YamlOnUse(), True
    return numba


class _YamlOnUse:
    """PyYAML, imported when numba's config first reads a .numba_config.yaml with it."""

    def __getattr__(self, name):
        import yaml

        return getattr(yaml, name)


try:
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        raise ImportError
    numba = _import_numba()
    from numba.core import caching

    _preload_cython_blas()
    try:
        CacheLocator, UserCacheLocator = _register_content_locators(caching)
    except Exception:  # noqa: BLE001 - a numba whose caching differs: its own locators, as before
        CacheLocator = UserCacheLocator = None

    # IEEE arithmetic as written: a function gives the same bits whether it runs alone or
    # inlined into a batch loop (simulate_batch equals one-by-one runs exactly).  Measured:
    # FMA contraction and reassociation made the integrator no faster here.
    _FASTMATH = os.environ.get("SCARASIM_FASTMATH") == "1"  # developer switch for comparisons

    def _no_locator(exc: RuntimeError) -> bool:
        return "no locator available" in str(exc)

    def _fall_back_cache() -> None:
        """numba found no writable cache folder: a private temporary one, or no caching."""
        path = private_cache_dir()
        if path is None:
            _cache["enabled"] = False
            where = "not caching them (every process compiles them again)"
        else:
            numba.config.CACHE_DIR = path
            where = f"caching them in {path}"
        print("scarasim: warning: neither the package folder nor the user's cache folder is "
              f"writable for the compiled kernels; {where} (set NUMBA_CACHE_DIR to choose)",
              file=sys.stderr)

    def _njit(fn, **options):
        try:
            return numba.njit(cache=_cache["enabled"], **options)(fn)
        except RuntimeError as exc:
            if not _no_locator(exc):
                raise
        _fall_back_cache()
        try:
            return numba.njit(cache=_cache["enabled"], **options)(fn)
        except RuntimeError as exc:  # the private folder refused too
            if not _no_locator(exc):
                raise
            _cache["enabled"] = False
            return numba.njit(cache=False, **options)(fn)

    def jit(fn):
        return _njit(fn, fastmath=_FASTMATH, nogil=True)

    def jit_exact(fn):
        """IEEE arithmetic as written (no FMA contraction): results match numpy's bit for bit
        where numpy computes the same expression."""
        return _njit(fn, nogil=True)

    def jit_exact_inline(fn):
        return _njit(fn, nogil=True, inline="always")

    def jit_inline(fn):
        """Small blocks, inlined into their callers at compile time."""
        return _njit(fn, fastmath=_FASTMATH, nogil=True, inline="always")

    def jit_parallel(fn):
        """Loops over independent items (``prange``), spread over the cores."""
        return _njit(fn, fastmath=_FASTMATH, nogil=True, parallel=True)

    def jit_borrowing(fn):
        """A function that allocates no array and returns none: compiled without numba's
        reference counting (``_nrt=False``), its arrays borrowed from the caller.  Each array
        an inlined block with a branch is handed otherwise costs two atomic operations a call
        (sim/servo.py's loop spent 60 % of its time on them).  numba compiles a callee that
        does not say otherwise without it too: one that allocates must be :func:`jit_counting`.
        """
        return _njit(fn, fastmath=_FASTMATH, nogil=True, _nrt=False)

    def jit_counting(fn):
        """:func:`jit` with reference counting even when a jit_borrowing function calls it."""
        return _njit(fn, fastmath=_FASTMATH, nogil=True, _nrt=True)

    prange = numba.prange
    COMPILED = True
except ImportError:  # pragma: no cover - exercised with NUMBA_DISABLE_JIT=1 in the tests
    def jit(fn):
        return fn

    jit_inline = jit_parallel = jit_exact = jit_exact_inline = jit
    jit_borrowing = jit_counting = jit
    prange = range
    COMPILED = False


def _is_scarasim_kernel(event) -> bool:
    py_func = getattr(event.data.get("dispatcher"), "py_func", None)
    return str(getattr(py_func, "__module__", "")).startswith("scarasim.")


def announce_compilation(stream=None, *, terminal_only: bool = True) -> bool:
    """Say once on ``stream`` (stderr) when a kernel compiles in this process (a cache miss;
    loading cached kernels says nothing).  Only on a terminal unless ``terminal_only`` is False:
    a script's captured stderr stays clean.  Returns whether the listener was installed."""
    stream = sys.stderr if stream is None else stream
    if not COMPILED or (terminal_only and not (hasattr(stream, "isatty") and stream.isatty())):
        return False
    if stream in _announcing:
        return True
    _announcing.append(stream)
    from numba.core import event

    class Announcer(event.Listener):
        said = False

        def on_start(self, ev) -> None:
            if not self.said and _is_scarasim_kernel(ev):
                self.said = True
                print(COMPILING_MESSAGE, file=stream, flush=True)

        def on_end(self, ev) -> None:
            pass

    event.register("numba:compile", Announcer())
    return True


from . import notices  # noqa: E402  (set by the command line before this module loads)

if notices.announce_compilation:
    announce_compilation()
