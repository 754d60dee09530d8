"""The time series of a run, computed when asked for.

A closed-loop run holds only its output times and states ``[q | qd | i | z]``; the other
columns (the reference, the voltages and drive forces, the tool pose) are derived from them by
the same functions, with the same bits, on first access (and kept), or a block of rows at a
time for writing (kept nowhere), so a long run never holds a second full table.  A kinematic
run holds only its times until a column is read (:class:`KinematicColumns`).
"""

from __future__ import annotations

from typing import Iterator, Mapping

import numpy as np

from . import kernel

SUMMARY_ROWS = 16384  # rows per block of the summary's pass (about 3 MB of scratch)

#: Column -> (group, index in the group's array).  "state" columns are views of the states.
_STATE = {"q1": 0, "q2": 1, "q3": 2, "qd1": 3, "qd2": 4, "qd3": 5, "i1": 6, "i2": 7, "i3": 8}
_GROUPS = {
    **{n: ("state", k) for n, k in _STATE.items()},
    **{f"q{j}_ref": ("qr", j - 1) for j in range(1, 5)}, "q4": ("qr", 3), "qd4": ("qdr", 3),
    **{f"v{j}": ("V", j - 1) for j in range(1, 4)},
    **{f"tau{j}": ("Q", j - 1) for j in range(1, 4)},
    **{n: ("pose", k) for k, n in enumerate(("x", "y", "z", "phi"))},
}


def reference_samples(reference, t) -> tuple[np.ndarray, np.ndarray]:
    """(q, qd) of the reference at the times t, (N, 4) each: Reference.evaluate's numbers, from
    one compiled pass."""
    q, qd = np.empty((len(t), 4)), np.empty((len(t), 4))
    kernel.reference_into(np.ascontiguousarray(t, dtype=float),
                          np.ascontiguousarray(reference.breaks, dtype=float),
                          np.ascontiguousarray(reference.coefs, dtype=float), q, qd)
    return q, qd


class RunColumns(Mapping):
    """Read-only ``{name: (N,) array}`` of a closed-loop run in the order ``names``, derived
    from the states ``Y`` (N, 12) at the times ``t`` on first access."""

    def __init__(self, names, robot, reference, t: np.ndarray, Y: np.ndarray, P: np.ndarray):
        self._names = tuple(names)
        self._robot, self._reference, self._P = robot, reference, P
        self.t = np.ascontiguousarray(t, dtype=float)
        self.states = np.ascontiguousarray(Y, dtype=float)  # writable: numba's usual type
        self._groups: dict[str, np.ndarray] = {}
        self._views: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ the Mapping
    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._views:
            if name not in self._names or (name != "t" and name not in _GROUPS):
                raise KeyError(name)
            self._views[name] = _read_only(self._column(name))
        return self._views[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def _column(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        group, k = _GROUPS[name]
        if group == "state":
            return self.states[:, k]
        if group not in self._groups:
            self._groups.update(self.derived(group))
        return self._groups[group][:, k]

    # ------------------------------------------------------------------ derived arrays
    def derived(self, group: str, rows: slice = slice(None)) -> dict[str, np.ndarray]:
        """The arrays of ``group`` ("qr", "qdr", "V", "Q", "pose") over ``rows``, with the
        groups computed along with it: new arrays kept by no one, or views of the kept
        group when a column of it was asked for before."""
        if group in self._groups:
            return {group: self._groups[group][rows]}
        t, Y = self.t[rows], self.states[rows]
        if group in ("qr", "qdr"):
            qr, qdr = reference_samples(self._reference, t)
            return {"qr": qr, "qdr": qdr}
        if group in ("V", "Q"):
            V, Q = kernel.outputs(t, Y, self._P,
                                  np.ascontiguousarray(self._reference.breaks, dtype=float),
                                  np.ascontiguousarray(self._reference.coefs, dtype=float))
            return {"V": V, "Q": Q}
        return {"pose": _tool_pose(self._robot, self.joints(rows))}

    def joints(self, rows: slice = slice(None), qr=None) -> np.ndarray:
        """(n, 4) joint positions q1..q4 over ``rows`` (q4 follows its reference ``qr``)."""
        qr = self.derived("qr", rows)["qr"] if qr is None else qr
        Y = self.states[rows]
        return np.column_stack([Y[:, 0], Y[:, 1], Y[:, 2], qr[:, 3]])

    def summary_arrays(self, path=None) -> dict[str, np.ndarray]:
        """What the summary reads of the whole run: the reference ``qr`` (N, 3) of the
        integrated joints and its last row ``qr_last`` (4,), voltages ``V`` (N, 3), the tool's
        largest distance ``path_deviation`` (m) to the polyline ``path`` (metrics.polyline;
        NaN if None), final height ``z_last``, and each joint's extremes ``q_min``, ``q_max``
        (NaN if one is): computed :data:`SUMMARY_ROWS` rows at a time, so no other (N, k)
        table exists at once, and kept by no one."""
        n = len(self.t)
        out = {"qr": np.empty((n, 3)), "V": np.empty((n, 3)), "qr_last": np.full(4, np.nan),
               "q_min": np.full(4, np.inf), "q_max": np.full(4, -np.inf),
               "path_deviation": np.nan if n == 0 else 0.0, "z_last": np.array(np.nan)}
        for start in range(0, n, SUMMARY_ROWS):
            rows = slice(start, min(start + SUMMARY_ROWS, n))
            qr, V = self.derived("qr", rows)["qr"], self.derived("V", rows)["V"]
            q = self.joints(rows, qr=qr)
            pose = self.derived("pose", rows)["pose"] if "pose" in self._groups else \
                _tool_pose(self._robot, q)
            out["qr"][rows], out["V"][rows], out["qr_last"] = qr[:, :3], V, qr[-1]
            out["path_deviation"] = _max_keeping_nan(
                out["path_deviation"], _path_deviation(path, pose[:, :2]))
            lo, hi = column_extremes(q)
            np.minimum(out["q_min"], lo, out=out["q_min"])
            np.maximum(out["q_max"], hi, out=out["q_max"])
            out["z_last"] = pose[-1, 2]
        return out

    def block(self, names, start: int, stop: int) -> np.ndarray:
        """Rows start..stop of the columns ``names`` as an (n, len(names)) array, each column
        computed for those rows only: the same numbers as ``self[name][start:stop]``."""
        rows = slice(start, stop)
        found: dict[str, np.ndarray] = {}
        out = np.empty((len(self.t[rows]), len(names)))
        for c, name in enumerate(names):
            if name in self._views or name == "t" or _GROUPS[name][0] == "state":
                out[:, c] = self[name][rows]
                continue
            group, k = _GROUPS[name]
            if group not in found:
                found.update(self.derived(group, rows))
            out[:, c] = found[group][:, k]
        return out


class KinematicColumns(Mapping):
    """Read-only ``{name: (N,) array}`` of a kinematic run in the order ``names``: ``make(t)``
    gives every column at the times t; the whole run on first access (and kept), or a block of
    rows at a time for writing (kept nowhere), from the block and its neighbouring rows: the
    demand's di/dt is a difference of the neighbours (three rows at either end), so a block's
    rows get the same bits as the whole run's."""

    def __init__(self, names, make, t: np.ndarray):
        self._names, self._make, self.t = tuple(names), make, _read_only(t)
        self._whole: dict[str, np.ndarray] | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._names:
            raise KeyError(name)
        if name == "t":  # the times alone: no other column computed
            return self.t
        if self._whole is None:
            made = self._make(self.t)
            self._whole = {n: made[n] for n in self._names}
            for a in self._whole.values():
                a.setflags(write=False)
        return self._whole[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def block(self, names, start: int, stop: int) -> np.ndarray:
        """Rows start..stop of ``names`` as (n, len(names)): the same numbers as
        ``self[name][start:stop]``, computed from rows start - 1 .. stop + 1 (at least 3)."""
        if self._whole is not None:
            return np.stack([self._whole[c][start:stop] for c in names], axis=-1)
        n = len(self.t)
        hi = min(n, stop + 1)
        lo = max(0, min(start - 1, hi - 3))
        hi = min(n, max(hi, lo + 3))
        made = self._make(self.t[lo:hi])
        return np.stack([made[c][start - lo:stop - lo] for c in names], axis=-1)


def whole_columns(columns: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each column as its own contiguous float64 array, in order (what the Parquet and MATLAB
    writers take without a copy of their own); a RunColumns' derived groups are computed one
    at a time and not kept, so the run holds no more afterwards."""
    if not isinstance(columns, RunColumns):
        return {name: np.ascontiguousarray(columns[name]) for name in columns}
    out: dict[str, np.ndarray] = {}
    last: dict[str, np.ndarray] = {}  # the latest derivation (qr and qdr, V and Q, or pose)
    for name in columns:
        group = "state" if name == "t" else _GROUPS[name][0]
        if group == "state" or name in columns._views or group in columns._groups:
            out[name] = np.ascontiguousarray(columns[name])
            continue
        if group not in last:
            last = columns.derived(group)
        out[name] = np.ascontiguousarray(last[group][:, _GROUPS[name][1]])
    return out


def column_extremes(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of each column of a (n, k), NaN where a column holds one; +-inf when empty.
    Reduced as rows of the transpose: numpy's axis-0 reduction of a narrow table is 25x slower."""
    rows = np.ascontiguousarray(a.T)
    if rows.shape[1] == 0:
        return np.full(len(rows), np.inf), np.full(len(rows), -np.inf)
    return rows.min(axis=1), rows.max(axis=1)


def _path_deviation(path, xy: np.ndarray) -> float:
    """The largest distance of the points xy to the prepared polyline (a block's share of the
    run's: the distances are each point's own, so the blocks' largest is the run's)."""
    from .metrics import max_path_deviation

    return max_path_deviation(None, xy, prepared=path)


def _max_keeping_nan(a: float, b: float) -> float:
    """max(a, b), NaN if either is (as the whole run's maximum is when one point is NaN)."""
    return a if a != a or b <= a else b


def _tool_pose(robot, q) -> np.ndarray:
    from ..model.kinematics import tool_pose

    return tool_pose(robot, q)


def _read_only(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.setflags(write=False)
    return view


def block_rows(columns: Mapping[str, np.ndarray], names, start: int, stop: int) -> np.ndarray:
    """Rows start..stop of ``names`` as (n, len(names)) float64, from a RunColumns without
    computing whole columns, else from the arrays."""
    if isinstance(columns, (RunColumns, KinematicColumns)):
        return columns.block(names, start, stop)
    return np.stack([np.asarray(columns[c][start:stop], dtype=float) for c in names], axis=-1)


class LazySummary(Mapping):
    """A read-only summary computed by ``make()`` on first access (a caller that reads only
    the time series does not pay for the metrics), then kept."""

    def __init__(self, make):
        self._make = make
        self._data: dict | None = None

    def _get(self) -> dict:
        if self._data is None:
            self._data, self._make = self._make(), None
        return self._data

    def __getitem__(self, key):
        return self._get()[key]

    def __iter__(self):
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())

    def __repr__(self) -> str:
        return repr(self._get())
