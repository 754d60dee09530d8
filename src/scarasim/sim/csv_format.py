"""A compiled ``"%.12g"`` for CSV rows: the same text as Python's ``%`` formatting (C's
``%.12g`` of the correctly rounded 12 significant digits), about 10x faster.

Each value x is scaled by 10^k (a double-double from a table of exact powers) so that its 12
significant digits are the integer part; the product's rounding error is computed exactly
(Dekker's product), which decides the last digit.  A value whose 13th digit is too close to a
half to decide this way (a true tie, such as 2^-18), or one beyond the table (|x| < 1e-268 or
> 1e291), makes :func:`format_rows` return -1: the caller formats that block with ``%``.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from ..common.jit import jit_exact as jit, jit_exact_inline as jit_inline  # Dekker: no FMA

# the scales 10^k in the table (k = 11 - decimal exponent): |x| within 1e-268 .. 1e291, where
# Dekker's product neither overflows nor underflows
K_MIN, K_MAX = -280, 280
DIGITS = 12
SPLIT = 134217729.0  # 2^27 + 1: Dekker's split of a double into two 26-bit halves
MARGIN = 1e-17  # |13th digit fraction - 0.5| below this is left to Python (error <= 1e-19)
BYTES_PER_VALUE = 26  # the longest "%.12g" text ("-1.23456789012e-308") and a separator


def _power_table() -> np.ndarray:
    """(hi, lo) per k in K_MIN..K_MAX: 10^k = hi + lo to about 106 bits."""
    table = np.empty((K_MAX - K_MIN + 1, 2))
    for k in range(K_MIN, K_MAX + 1):
        exact = Fraction(10) ** k
        hi = float(exact)
        table[k - K_MIN] = hi, float(exact - Fraction(hi))
    return table


POW10 = _power_table()


@jit_inline
def _two_product(a, b):
    """(p, e) with p = fl(a b) and a b = p + e exactly (Dekker; no overflow or underflow)."""
    p = a * b
    c = SPLIT * a
    a_hi = c - (c - a)
    a_lo = a - a_hi
    c = SPLIT * b
    b_hi = c - (c - b)
    b_lo = b - b_hi
    return p, ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo


@jit_inline
def _digits(a, k, pow10):
    """round(a 10^k) to an integer (half to even on the exact product), or -1 when the
    fraction is too close to a half to decide."""
    hi = pow10[k - K_MIN, 0]
    lo = pow10[k - K_MIN, 1]
    p, e = _two_product(a, hi)
    e += a * lo
    n = np.floor(p)
    d = (p - n) - 0.5 + e  # the exact fraction - 0.5, to about 1e-19
    if d > MARGIN:
        return n + 1.0
    if d < -MARGIN:
        return n
    return -1.0


#: "00" "01" .. "99": two digits per division
PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode("ascii"), np.uint8)


@jit_inline
def _put_int(out, pos, value, width):
    """The integer value >= 0 as exactly ``width`` decimal digits at out[pos:]."""
    i = pos + width
    while i - pos >= 2:
        pair = 2 * (value % 100)
        value //= 100
        out[i - 1] = PAIRS[pair + 1]
        out[i - 2] = PAIRS[pair]
        i -= 2
    if i > pos:
        out[pos] = 48 + value % 10
    return pos + width


@jit_inline
def _copy(out, pos, src, start, stop):
    for i in range(start, stop):
        out[pos] = src[i]
        pos += 1
    return pos


@jit_inline
def _put3(out, pos, c0, c1, c2):
    out[pos] = c0
    out[pos + 1] = c1
    out[pos + 2] = c2
    return pos + 3


@jit_inline
def _format_one(x, out, pos, pow10, digits):
    """Write "%.12g" of x at out[pos:]; the new position, or -1 to leave x to Python."""
    if x != x:
        return _put3(out, pos, 110, 97, 110)  # nan
    if x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0):
        out[pos] = 45  # '-'
        pos += 1
    a = abs(x)
    if a == math.inf:
        return _put3(out, pos, 105, 110, 102)  # inf
    if a == 0.0:
        out[pos] = 48
        return pos + 1
    e10 = int(math.floor(math.log10(a)))
    m = -1.0
    for _ in range(3):  # log10 may be one off: correct the exponent from the digits
        k = DIGITS - 1 - e10
        if k < K_MIN or k > K_MAX:
            return -1
        m = _digits(a, k, pow10)
        if m < 0.0:
            return -1
        if m >= 1e12:
            e10 += 1
        elif m < 1e11:
            e10 -= 1
        else:
            break
    if not 1e11 <= m < 1e12:
        return -1
    return _put_digits(out, pos, np.int64(m), e10, digits)


@jit_inline
def _put_digits(out, pos, m, e10, digits):
    """C's %g layout of the 12 digits m (10^11 <= m < 10^12) times 10^(e10 - 11): fixed
    notation for -4 <= e10 < 12, else d.ddde+XX; trailing zeros and a bare '.' dropped.
    ``digits``: scratch for the 12 digit characters (a fixed loop: no branch to mispredict)."""
    _put_int(digits, 0, m, DIGITS)
    kept = DIGITS
    while kept > 1 and digits[kept - 1] == 48:  # the trailing zeros %g drops
        kept -= 1
    if -4 <= e10 < DIGITS:
        if e10 < 0:
            out[pos] = 48  # "0." and the zeros after the point
            out[pos + 1] = 46
            pos += 2
            for _ in range(-e10 - 1):
                out[pos] = 48
                pos += 1
            return _copy(out, pos, digits, 0, kept)
        whole = e10 + 1  # digits before the point
        pos = _copy(out, pos, digits, 0, min(kept, whole))
        for _ in range(whole - kept):
            out[pos] = 48
            pos += 1
        if kept > whole:
            out[pos] = 46  # '.'
            pos = _copy(out, pos + 1, digits, whole, kept)
        return pos
    out[pos] = digits[0]
    pos += 1
    if kept > 1:
        out[pos] = 46
        pos = _copy(out, pos + 1, digits, 1, kept)
    out[pos] = 101  # 'e'
    out[pos + 1] = 45 if e10 < 0 else 43
    ex = abs(e10)
    return _put_int(out, pos + 2, ex, 3 if ex >= 100 else 2)


@jit
def _format_rows(block, out, pow10):
    pos = 0
    digits = np.empty(DIGITS, np.uint8)
    for r in range(block.shape[0]):
        for c in range(block.shape[1]):
            if c > 0:
                out[pos] = 44  # ','
                pos += 1
            pos = _format_one(block[r, c], out, pos, pow10, digits)
            if pos < 0:
                return -1
        out[pos] = 10  # '\n'
        pos += 1
    return pos


def format_rows(block: np.ndarray) -> bytes | None:
    """The rows of ``block`` (n, c) as CSV lines, each value as ``"%.12g" % value``; None when
    a value must be left to Python (the caller formats the block with ``%``)."""
    block = np.ascontiguousarray(block, dtype=np.float64)
    out = np.empty(block.size * BYTES_PER_VALUE + block.shape[0], dtype=np.uint8)
    n = _format_rows(block, out, POW10)
    return None if n < 0 else out[:n].tobytes()
