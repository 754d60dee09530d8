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
    handed to check() and then dropped.  Garbage is collected before the window and the
    collector is off in it, but an array another thread frees (a test's leftover worker)
    still lands in a window as a negative count: such a window is measured again, up to
    `tries` times.  A positive count (a leak) is returned at once."""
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
        if min(left) >= 0:
            break
    return left, made
