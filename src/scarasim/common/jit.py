"""Compilation switches shared by the compiled modules (kernel, metrics, fastkin).

numba compiles the decorated functions to machine code, cached on disk (``cache=True``) so a
second process loads them instead of compiling.  Without numba, or with NUMBA_DISABLE_JIT=1,
the same functions run as plain Python: slower, same numbers (to rounding).
"""

from __future__ import annotations

import os

# Parallel regions (simulate_batch) must not leave OpenMP threads spinning afterwards: on a
# 2-core machine they would steal the core of the serial code that runs next.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

try:
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        raise ImportError
    import numba

    # IEEE arithmetic as written: a function gives the same bits whether it runs alone or
    # inlined into a batch loop (simulate_batch equals one-by-one runs exactly).  Measured:
    # FMA contraction and reassociation made the integrator no faster here.
    _FASTMATH = os.environ.get("SCARASIM_FASTMATH") == "1"  # developer switch for comparisons

    def jit(fn):
        return numba.njit(cache=True, fastmath=_FASTMATH, nogil=True)(fn)

    def jit_exact(fn):
        """IEEE arithmetic as written (no FMA contraction): results match numpy's bit for bit
        where numpy computes the same expression."""
        return numba.njit(cache=True, nogil=True)(fn)

    def jit_exact_inline(fn):
        return numba.njit(cache=True, nogil=True, inline="always")(fn)

    def jit_inline(fn):
        """Small blocks, inlined into their callers at compile time."""
        return numba.njit(cache=True, fastmath=_FASTMATH, nogil=True, inline="always")(fn)

    def jit_parallel(fn):
        """Loops over independent items (``prange``), spread over the cores."""
        return numba.njit(cache=True, fastmath=_FASTMATH, nogil=True, parallel=True)(fn)

    prange = numba.prange
    COMPILED = True
except ImportError:  # pragma: no cover - exercised with NUMBA_DISABLE_JIT=1 in the tests
    def jit(fn):
        return fn

    jit_inline = jit_parallel = jit_exact = jit_exact_inline = jit
    prange = range
    COMPILED = False
