"""Numba runtime allocation counts for the tests that check a compiled loop frees what it makes."""
import gc


def balance():
    """(allocations - frees, meminfos made - freed) of numba's runtime so far."""
    from numba.core.runtime import _nrt_python, rtsys

    _nrt_python.memsys_enable_stats()
    s = rtsys.get_allocation_stats()
    return s.alloc - s.free, s.mi_alloc - s.mi_free


def left_by(run, check=None, tries=3):
    """(what one call of run() left allocated, as balance(); allocations it made), its result
    handed to check() and then dropped. The collector is off in the window and run first before it, but an array freed by
    another thread (a test's leftover worker) still lands in a window: a window that balances
    out of `tries` is taken, a leak shows in every one."""
    from numba.core.runtime import rtsys

    for _ in range(tries):
        gc.collect()
        gc.disable()
        try:
            before, count = balance(), rtsys.get_allocation_stats().alloc
            out = run()
            made = rtsys.get_allocation_stats().alloc - count
            if check is not None:
                check(out)
            del out
            gc.collect()
            after = balance()
        finally:
            gc.enable()
        left = (after[0] - before[0], after[1] - before[1])
        if left == (0, 0):
            break
    return left, made
