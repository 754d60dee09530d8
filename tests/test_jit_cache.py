"""The kernels' cache stamped by content (common/jit.py, issue 15): a cached kernel loads after
its source file gets a new time (pip installs a wheel's files with the time of the install, git
checks files out with the time of the checkout) and compiles again when its content changes,
even at the same size and time.  Each case builds a fresh dispatcher from the module file, as a
new process would, and counts numba's compile events (a cache load raises none)."""

from __future__ import annotations

import hashlib
import itertools
import os
from pathlib import Path

import pytest

from scarasim.common import jit

pytestmark = pytest.mark.skipif(not jit.COMPILED, reason="needs numba")

MODULE = "def twice(x):\n    return 2.0 * x\n"
_names = itertools.count()


def _fresh_kernel(path: Path, callees=None):
    """The module's function compiled through scarasim's jit, from its source as a new process
    reads it (compiled from the text: no .pyc, whose check is the file's time and size)."""
    jit._content_hash.cache_clear()  # (a new process hashes afresh)
    jit._layers_digest.cache_clear()
    jit._layer_entries.cache_clear()
    namespace = {"__name__": f"_cache_probe_{next(_names)}", **(callees or {})}
    exec(compile(path.read_text(), str(path), "exec"), namespace)
    return jit.jit(namespace["twice"])


def _call_counting_compiles(kernel, x: float) -> tuple[float, int]:
    from numba.core import event

    class Count(event.Listener):
        n = 0

        def on_start(self, ev) -> None:
            self.n += 1

        def on_end(self, ev) -> None:
            pass

    counter = Count()
    with event.install_listener("numba:compile", counter):
        value = kernel(x)
    return value, counter.n


@pytest.fixture
def own_folder(tmp_path, monkeypatch) -> Path:
    """tmp_path taken for scarasim's package folder, numba's NUMBA_CACHE_DIR unset."""
    import numba

    monkeypatch.setattr(jit, "_PACKAGE_ROOT", str(tmp_path))
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    return tmp_path


def test_a_new_file_time_keeps_the_cache_and_new_content_compiles(own_folder):
    source = own_folder / "kernels.py"
    source.write_text(MODULE)
    kernel = _fresh_kernel(source)
    assert isinstance(kernel._cache._impl.locator, jit.CacheLocator)
    assert _call_counting_compiles(kernel, 1.5) == (3.0, 1)
    assert len(list((own_folder / "__pycache__").glob("kernels.twice-1.py*.nbi"))) == 1
    st = source.stat()
    os.utime(source, ns=(st.st_atime_ns, st.st_mtime_ns + 3_600 * 10**9))  # an hour later
    assert _call_counting_compiles(_fresh_kernel(source), 1.5) == (3.0, 0)  # loaded
    # the same size, time and bytecode (only a constant differs): the content decides
    source.write_text(MODULE.replace("2.0", "3.0"))
    os.utime(source, ns=(st.st_atime_ns, st.st_mtime_ns + 3_600 * 10**9))
    assert source.stat().st_size == st.st_size
    assert _call_counting_compiles(_fresh_kernel(source), 1.5) == (4.5, 1)
    assert _call_counting_compiles(_fresh_kernel(source), 1.5) == (4.5, 0)


def test_the_index_carries_the_sources_sha256(own_folder):
    source = own_folder / "kernels.py"
    source.write_text(MODULE)
    kernel = _fresh_kernel(source)
    kernel(1.0)
    assert jit.source_stamp(str(source)) == hashlib.sha256(MODULE.encode()).digest()
    assert kernel._cache._cache_file._source_stamp == jit.source_stamp(str(source))


def test_an_edited_callee_in_a_lower_layer_recompiles_its_caller(own_folder):
    """numba stamps a kernel by its own file; a callee in another file is compiled into it.
    A kernel in sim/ calling one in model/: editing model/ recompiles it (numba's own stamp
    would load the old result, 3.0), editing a front-end layer (views/) does not."""
    for folder in ("sim", "model", "views"):
        (own_folder / folder).mkdir()
    caller, callee, front = (own_folder / "sim" / "kernels.py", own_folder / "model" / "inner.py",
                             own_folder / "views" / "plot.py")
    caller.write_text("def twice(x):\n    return inner(x)\n")
    front.write_text("X = 1\n")

    def fresh(factor: str):
        callee.write_text(f"def inner(x):\n    return {factor} * x\n")
        jit._content_hash.cache_clear()
        jit._layers_digest.cache_clear()
        jit._layer_entries.cache_clear()
        namespace = {"__name__": f"_callee_probe_{next(_names)}"}
        exec(compile(callee.read_text(), str(callee), "exec"), namespace)
        return _fresh_kernel(caller, {"inner": jit.jit(namespace["inner"])})

    assert _call_counting_compiles(fresh("2.0"), 1.5) == (3.0, 2)  # caller and callee
    assert _call_counting_compiles(fresh("2.0"), 1.5) == (3.0, 0)  # both loaded
    assert _call_counting_compiles(fresh("3.0"), 1.5) == (4.5, 2)  # not the stale 3.0
    front.write_text("X = 2\n")
    assert _call_counting_compiles(fresh("3.0"), 1.5) == (4.5, 0)
    assert jit.source_stamp(str(caller)) != jit.source_stamp(str(front))
    assert jit.source_stamp(str(front)) == hashlib.sha256(b"X = 2\n").digest()


def test_the_stamp_is_the_same_through_a_link_to_the_package(tmp_path, monkeypatch):
    """numba names a kernel's file as imported, the warm-up (build_backend) as resolved on
    disk; through a linked folder (macOS's /var, a linked TMPDIR) the two must agree, or a
    build ships no kernels."""
    real = tmp_path / "real"
    (real / "sim").mkdir(parents=True)
    (real / "sim" / "kernels.py").write_text(MODULE)
    (tmp_path / "link").symlink_to(real, target_is_directory=True)
    for root in (real, tmp_path / "link"):
        monkeypatch.setattr(jit, "_PACKAGE_ROOT", str(root))
        stamps = {jit.source_stamp(str(base / "sim" / "kernels.py"))
                  for base in (real, tmp_path / "link")}
        assert len(stamps) == 1 and stamps != {hashlib.sha256(MODULE.encode()).digest()}


def test_other_files_and_a_chosen_cache_folder_keep_numbas_locators(tmp_path, monkeypatch):
    import numba
    from numba.core import caching

    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "kernels.py").write_text(MODULE)
    monkeypatch.setattr(jit, "_PACKAGE_ROOT", str(tmp_path / "scarasim"))
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    locator = _fresh_kernel(outside / "kernels.py")._cache._impl.locator
    assert type(locator) is caching.InTreeCacheLocator  # not scarasim's: numba's own
    monkeypatch.setattr(jit, "_PACKAGE_ROOT", str(outside))
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "chosen"))
    locator = _fresh_kernel(outside / "kernels.py")._cache._impl.locator
    assert type(locator) is caching.UserProvidedCacheLocator  # NUMBA_CACHE_DIR is obeyed


def test_the_locators_are_registered_once_and_first():
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    assert impl._locator_classes[:2] == [jit.CacheLocator, jit.UserCacheLocator]
    assert jit._register_content_locators(caching) == (jit.CacheLocator, jit.UserCacheLocator)
    assert [c.__name__ for c in impl._locator_classes].count("ScarasimCacheLocator") == 1


def test_a_read_only_package_lends_its_kernels_to_the_users_cache(own_folder, monkeypatch):
    """A system-wide install: the package's folder holds the wheel's kernels but the user may
    not write there (simulated: root writes anywhere), so numba's cache is the user's folder,
    which borrows them: nothing compiles.  A fresh index of the user's own is kept."""
    source = own_folder / "kernels.py"
    source.write_text(MODULE)
    assert _call_counting_compiles(_fresh_kernel(source), 1.5) == (3.0, 1)  # the "wheel's"

    def read_only(self):
        raise PermissionError(13, "Permission denied", self.get_cache_path())

    monkeypatch.setattr(jit.CacheLocator, "ensure_cache_path", read_only)
    monkeypatch.setenv("XDG_CACHE_HOME", str(own_folder / "home-cache"))
    monkeypatch.setattr(jit, "_lent", set())
    kernel = _fresh_kernel(source)
    locator = kernel._cache._impl.locator
    assert type(locator) is jit.UserCacheLocator
    user_cache = Path(locator.get_cache_path())
    assert user_cache.is_relative_to(own_folder / "home-cache")
    installed = sorted(p.name for p in (own_folder / "__pycache__").glob("kernels.*.nb?"))
    assert sorted(p.name for p in user_cache.iterdir()) == installed  # lent
    assert _call_counting_compiles(kernel, 1.5) == (3.0, 0)
    assert _call_counting_compiles(kernel, 2) == (4.0, 1)  # a new signature: the user's index
    monkeypatch.setattr(jit, "_lent", set())  # (a new process)
    index = next(user_cache.glob("*.nbi"))
    own = index.read_bytes()
    assert own != next((own_folder / "__pycache__").glob("*.nbi")).read_bytes()
    kernel = _fresh_kernel(source)
    assert index.read_bytes() == own  # fresh: not replaced by the package's
    assert _call_counting_compiles(kernel, 2) == (4.0, 0)


def test_the_locators_register_with_numba_before_0_62s_private_names(monkeypatch):
    """numba 0.58-0.61 (the floor is 0.58) name the classes _CacheImpl, _InTreeCacheLocator,
    _UserWideCacheLocator: the registration finds them there too."""
    import types

    from numba.core import caching

    old = types.SimpleNamespace(config=caching.config)
    impl = type("_CacheImpl", (), {"_locator_classes": []})
    old._CacheImpl = impl
    old._InTreeCacheLocator = caching.InTreeCacheLocator
    old._UserWideCacheLocator = caching.UserWideCacheLocator
    found = jit._register_content_locators(old)
    assert [c.__name__ for c in impl._locator_classes] == ["ScarasimCacheLocator",
                                                         "ScarasimUserCacheLocator"]
    assert issubclass(found[0], caching.InTreeCacheLocator)
    assert issubclass(found[1], caching.UserWideCacheLocator)
