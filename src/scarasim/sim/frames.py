"""Results for notebooks and other tools: pandas and xarray tables, MATLAB files, short reprs.

Shared by :class:`~scarasim.sim.simulation.Result`, the batch result and the drilling
``JobResult``.  pandas and xarray are optional (``pip install 'scarasim[data]'``): they are
imported only when a table is asked for.  scipy (a dependency) writes the ``.mat`` files.
"""

from __future__ import annotations

import copy
import html
import json
import math
import re
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..common.errors import InputError
from ..common.fileio import atomic_path

DATA_EXTRA = "pip install 'scarasim[data]'"


class MissingExtra(InputError, ImportError):
    """An optional package (pandas, xarray) is not installed."""


def optional_import(name: str, what: str):
    """The module ``name``, or MissingExtra naming the extra that installs it."""
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError:
        raise MissingExtra(f"{what} needs {name}, which is not installed: {DATA_EXTRA}") \
            from None


#: The CSV number format: 12 significant digits, as np.savetxt(fmt="%.12g") wrote before.
CSV_FORMAT = "%.12g"
CSV_CHUNK_ROWS = 8192  # rows formatted per call: a bounded piece of text


def csv_text(names: Sequence[str], columns: Mapping[str, np.ndarray]) -> str:
    """A header line and one line per sample, byte for byte what ``np.savetxt(..., ",",
    fmt="%.12g")`` writes (:func:`csv_pieces`)."""
    return b"".join(csv_pieces(names, columns)).decode("ascii")


def csv_pieces(names: Sequence[str], columns: Mapping[str, np.ndarray]):
    """:func:`csv_text` as ASCII bytes in pieces of :data:`CSV_CHUNK_ROWS` rows (to stream
    them to a file): each piece formatted by the compiled ``%.12g`` (sim/csv_format.py), or
    by Python's ``%`` when it holds a value the compiled one leaves to Python.  The rows of
    a run's derived columns are computed per piece (run_columns.block_rows)."""
    from .csv_format import format_rows
    from .run_columns import block_rows

    yield (",".join(names) + "\n").encode("ascii")
    n = len(columns[names[0]]) if names else 0
    for start in range(0, n, CSV_CHUNK_ROWS):
        block = block_rows(columns, names, start, min(start + CSV_CHUNK_ROWS, n))
        text = format_rows(block)
        yield text if text is not None else _percent_rows(block).encode("ascii")


def _percent_rows(block: np.ndarray) -> str:
    """The rows as ``%.12g`` CSV lines by Python's formatting, one ``%`` call for the block."""
    row = ",".join([CSV_FORMAT] * block.shape[1]) + "\n"
    return (row * len(block)) % tuple(block.ravel().tolist())


def write_parquet(path, columns: Mapping[str, np.ndarray], units: Mapping[str, str],
                  summary: Mapping[str, Any]) -> None:
    """Write the columns as a Parquet file atomically (float64 as is: exact), the units and
    the summary as JSON in the file's metadata (needs pyarrow)."""
    pa = optional_import("pyarrow", "Parquet output")
    import pyarrow.parquet as pq

    table = pa.table({name: np.asarray(v) for name, v in columns.items()})
    meta = {b"units": json.dumps(dict(units)).encode(),
            b"summary": json.dumps(dict(summary), default=float).encode()}
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def data_frame(columns: Mapping[str, Sequence], *, index=None, units=None, summary=None):
    """A pandas DataFrame of ``columns`` (copied), with ``attrs["units"]`` and
    ``attrs["summary"]`` when given."""
    pd = optional_import("pandas", "to_pandas()")
    df = pd.DataFrame({k: np.array(v) for k, v in columns.items()}, index=index)
    if units is not None:
        df.attrs["units"] = dict(units)
    if summary is not None:
        df.attrs["summary"] = copy.deepcopy(dict(summary))
    return df


def time_index(t):
    pd = optional_import("pandas", "to_pandas()")
    return pd.Index(np.array(t), name="t")


def time_dataset(t, columns: Mapping[str, np.ndarray], units: Mapping[str, str],
                 summary: Mapping[str, Any]):
    """An xarray Dataset: coordinate ``t``, one variable per column with its ``units``
    attribute, the summary as dataset attributes (:func:`plain_attrs`)."""
    xr = optional_import("xarray", "to_xarray()")
    data = {k: ("t", np.array(v), {"units": units[k]}) for k, v in columns.items()}
    return xr.Dataset(data, coords={"t": ("t", np.array(t), {"units": units["t"]})},
                      attrs=plain_attrs(summary))


def plain_attrs(summary: Mapping[str, Any]) -> dict[str, Any]:
    """Summary values as attributes files can hold: numbers and strings as they are, lists of
    numbers as lists, booleans as 0/1, anything else as its JSON text; None left out."""
    out: dict[str, Any] = {}
    for key, value in summary.items():
        if value is None:
            continue
        if isinstance(value, bool):
            out[key] = int(value)
        elif isinstance(value, (int, float, str)):
            out[key] = value
        elif _numbers(value):
            out[key] = [float(v) for v in value]
        else:
            out[key] = json.dumps(value)
    return out


def _numbers(value) -> bool:
    return isinstance(value, (list, tuple)) and bool(value) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)


# --------------------------------------------------------------------------- MATLAB

def matlab_name(name: str) -> str:
    """A valid MATLAB variable or field name for ``name``: other characters become ``_``, a
    name not starting with a letter gets an ``x`` in front, at most 63 characters.

    >>> matlab_name("q1_ref"), matlab_name("peak_current_a.1"), matlab_name("1st")
    ('q1_ref', 'peak_current_a_1', 'x1st')
    """
    fixed = re.sub(r"[^A-Za-z0-9_]", "_", name)
    if not fixed[:1].isalpha():
        fixed = "x" + fixed
    return fixed[:63]


def write_mat(path, columns: Mapping[str, np.ndarray], units: Mapping[str, str],
              summary: Mapping[str, Any]) -> None:
    """Write a MATLAB file atomically: one (N, 1) variable per column, ``columns`` and
    ``units`` (cell arrays of the MATLAB names and their units, in order) and ``summary``
    (a struct)."""
    from scipy.io import savemat

    names = [matlab_name(c) for c in columns]
    if len(set(names)) != len(names):
        raise InputError(f"column names clash as MATLAB names: {', '.join(columns)}")
    data: dict[str, Any] = {n: np.asarray(v, dtype=float).reshape(-1, 1)
                            for n, v in zip(names, columns.values())}
    data["columns"] = _cell(names)
    data["units"] = _cell(units[c] for c in columns)
    data["summary"] = _mat_struct(summary)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        savemat(fh, data, do_compression=True, oned_as="column")


def _cell(texts: Iterable[str]) -> np.ndarray:
    """A 1-by-n cell array of strings (an object array; savemat writes it as a cell)."""
    items = list(texts)
    cell = np.empty((1, len(items)), dtype=object)
    cell[0, :] = items
    return cell


def _mat_struct(mapping: Mapping[str, Any]) -> dict[str, Any]:
    return {matlab_name(k): _mat_value(v) for k, v in mapping.items()}


def _mat_value(value):
    """A summary value as savemat takes it: a struct, numbers, a cell of strings, or text."""
    if isinstance(value, Mapping):
        return _mat_struct(value)
    if value is None:
        return np.zeros((0, 0))
    if isinstance(value, (bool, int, float)):
        return float(value) if not isinstance(value, bool) else value
    if _numbers(value):
        return np.array(value, dtype=float)
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return _cell(value)
    return value if isinstance(value, str) else json.dumps(value)


# --------------------------------------------------------------------------- reprs


def metric_rows(summary: Mapping[str, Any], keys: Sequence[str]) -> list[tuple[str, str]]:
    """(key, value as short text) for each of ``keys`` the summary holds."""
    return [(k, _short(summary[k])) for k in keys if k in summary]


def _short(value) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, (int, float)):
        return f"{value:.4g}" if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return str(value)


def repr_text(head: str, rows: Sequence[tuple[str, str]]) -> str:
    """``head`` and one indented ``key  value`` line per row."""
    width = max((len(k) for k, _ in rows), default=0)
    return "\n".join([head] + [f"  {k:<{width}}  {v}" for k, v in rows])


def repr_html(head: str, rows: Sequence[tuple[str, str]]) -> str:
    """``head`` in bold above a two-column table of the rows (what a notebook shows)."""
    body = "".join(f"<tr><td style='text-align:left'>{html.escape(k)}</td>"
                   f"<td style='text-align:right'>{html.escape(v)}</td></tr>" for k, v in rows)
    return f"<div><b>{html.escape(head)}</b><table>{body}</table></div>"
