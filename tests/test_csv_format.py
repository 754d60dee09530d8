"""The compiled "%.12g" of the CSV writer (sim/csv_format.py): the same text as Python's
``%`` for every float64 it formats, and a block it cannot decide left to Python (so the CSV
stays byte for byte np.savetxt's)."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scarasim.sim import frames
from scarasim.sim.csv_format import format_rows

SPECIAL = [0.0, -0.0, float("nan"), -float("nan"), float("inf"), -float("inf"), 1.0, -1.0,
           0.1, 1e-4, 9.99999999999e-5, 1e-5, 1e11, 1e12, 99999999999.95, 999999999999.4,
           123456789012.0, 1e15, 1e16, 1.5e-300, 2.5e290, 5e-324, 2.2250738585072014e-308,
           1.7976931348623157e308, -0.001, 600.0, 0.0001220703125, 2.0 ** -18,
           123456789012.5, 999999999999.5, 0.30000000000000004, 1 / 3, -2 / 3 * 1e-200]


def _python(values) -> str:
    return "".join("%.12g\n" % v for v in values)


def _compiled(values):
    text = format_rows(np.asarray(values, dtype=float).reshape(-1, 1))
    return None if text is None else text.decode("ascii")


@pytest.mark.parametrize("x", SPECIAL, ids=repr)
def test_special_values_format_as_python_or_are_left_to_it(x):
    got = _compiled([x])
    assert got is None or got == _python([x])
    assert frames.csv_text(["c"], {"c": np.array([x])}) == "c\n" + _python([x])


def test_which_values_are_left_to_python():
    """True ties of the 13th digit (2^-18 = 3.814697265625e-06: half to even gives ...562)
    and values beyond the table of powers; everything else is compiled."""
    assert _compiled([2.0 ** -18]) is None and "%.12g" % 2.0 ** -18 == "3.81469726562e-06"
    assert _compiled([999999999999.5]) is None and "%.12g" % 999999999999.5 == "1e+12"
    for x in (5e-324, 1e-300, 1e300, 1.7976931348623157e308):
        assert _compiled([x]) is None
    decided = [0.0, -0.0, float("nan"), float("inf"), -float("inf"), 1e-5, 1e-267, 1e290,
               123456789012.0, 99999999999.95, 0.1]
    assert _compiled(decided) == _python(decided)


def test_layouts_of_g():
    """C's %g: fixed notation from 1e-4 up to below 1e12, trailing zeros and a bare point
    dropped, a signed exponent of at least two digits, -0 kept, nan without a sign."""
    cases = {0.0001: "0.0001", 9.99999999999e-5: "9.99999999999e-05", 1e11: "100000000000",
             1e12: "1e+12", 2.5: "2.5", -0.0: "-0", -float("nan"): "nan", 1e-100: "1e-100",
             123.456: "123.456", -1.25e-7: "-1.25e-07", 999999999999.6: "1e+12"}
    for x, text in cases.items():
        assert _compiled([x]) == text + "\n" == "%.12g\n" % x


def _from_bits(bits: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


@settings(max_examples=3000, deadline=None)
@given(st.one_of(st.integers(0, 2 ** 64 - 1).map(_from_bits),
                 st.floats(allow_nan=True, allow_infinity=True, width=64),
                 st.builds(lambda m, e: m * 10.0 ** e, st.integers(-10 ** 13, 10 ** 13),
                           st.integers(-280, 280))))
def test_every_float_formats_as_python_or_is_left_to_it(x):
    got = _compiled([x])
    assert got is None or got == _python([x])


@settings(max_examples=300, deadline=None)
@given(st.builds(lambda m, e: (m + 0.5) * 10.0 ** e, st.integers(10 ** 11, 10 ** 12 - 1),
                 st.integers(-30, 30)))
def test_values_near_a_half_of_the_last_digit(x):
    """The hardest cases: a 13th digit of 5 (the product's rounding error decides)."""
    got = _compiled([x])
    assert got is None or got == _python([x])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(width=64), min_size=1, max_size=30), st.integers(1, 4))
def test_rows_read_back_as_python_text_does(values, width):
    """Rows of any width; reading the text back gives the numbers of Python's text, within
    12 significant digits of the values."""
    n = len(values) // width * width or width
    data = np.resize(np.array(values), n).reshape(-1, width)
    text = format_rows(data)
    want = "".join(",".join("%.12g" % v for v in row) + "\n" for row in data)
    if text is None:
        return
    assert text.decode("ascii") == want
    back = np.array([[float(v) for v in line.split(",")]
                     for line in text.decode("ascii").splitlines()])
    finite = np.isfinite(data)
    np.testing.assert_allclose(back[finite], data[finite], rtol=5e-12, atol=0)
    assert np.array_equal(np.isnan(back), np.isnan(data))
    assert np.array_equal(np.signbit(back[data == 0]), np.signbit(data[data == 0]))


def test_a_block_with_an_undecided_value_is_formatted_by_python(monkeypatch):
    """One tie in a block: the block's text comes from ``%``, still byte for byte."""
    calls = []
    real = frames._percent_rows
    monkeypatch.setattr(frames, "_percent_rows", lambda b: calls.append(len(b)) or real(b))
    monkeypatch.setattr(frames, "CSV_CHUNK_ROWS", 3)
    col = np.array([0.5, 1.5, 2.0 ** -18, 4.0, 5.25, 6.0, 7.0])
    text = frames.csv_text(["a"], {"a": col})
    assert text == "a\n" + _python(col)
    assert calls == [3]  # only the block holding the tie
