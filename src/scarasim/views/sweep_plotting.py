"""Figures of design studies (matplotlib): a metric against one parameter, a heatmap over two,
the Pareto front of two metrics.  Imported only by `scarasim sweep-plot`.

Every ``plot_*`` function takes the result rows of :func:`scarasim.jobs.sweep.read_results`,
``ax=None``, and returns the axes it drew on.  Failed runs are drawn as grey crosses (lines,
Pareto) or hatched cells (heatmap), never silently dropped.  :func:`figure` returns one such
drawing as a Figure (for a notebook), :func:`save` writes it.  No pyplot: the backend stays
whatever the caller chose.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Mapping, Sequence

import numpy as np
from matplotlib import colormaps
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from ..jobs.sweep import pareto_front
from .figures import new_figure, write_figure
from .labels import axis_label, value_text


def _ok(row: Mapping) -> bool:
    return row["status"] == "ok"


def _log_axis(values: Sequence[float]) -> bool:
    v = [x for x in values if math.isfinite(x)]
    return bool(v) and min(v) > 0 and max(v) / min(v) >= 10


def _best(values) -> int | None:
    """Index of the one smallest value (NaN ignored), or None where there is no single best:
    every value equal, or the smallest shared (a marker on one of them would mislead)."""
    v = np.ravel(np.asarray(values, dtype=float))
    finite = np.flatnonzero(np.isfinite(v))
    if finite.size < 2:
        return None
    lowest = np.min(v[finite])
    winners = finite[v[finite] == lowest]
    return int(winners[0]) if winners.size == 1 else None


def plot_metric_vs_parameter(rows: Sequence[Mapping], key: str, metric: str,
                             others: Sequence[str] = (), ax=None):
    """The metric against one parameter; one line per combination of the ``others``
    parameters (at most 10 lines; beyond that, points)."""
    if ax is None:
        _, ax = new_figure((7, 4.5))
    groups: dict[tuple, list[Mapping]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in others)].append(r)
    cmap = colormaps["viridis"]
    if len(groups) > 10:  # samples, not a grid: points coloured by the next parameter
        ok = [r for r in rows if _ok(r)]
        points = ax.scatter([r[key] for r in ok], [r[metric] for r in ok], s=14,
                            c=[r[others[0]] for r in ok], cmap=cmap, edgecolors="none")
        ax.figure.colorbar(points, ax=ax).set_label(axis_label(others[0]))
        groups = {}
    for n, (label_values, members) in enumerate(sorted(groups.items())):
        ok = sorted((r[key], r[metric]) for r in members if _ok(r))
        if not ok:
            continue
        x, y = np.array(ok).T
        label = "; ".join(value_text(k, v) for k, v in zip(others, label_values))
        color = cmap(n / max(1, len(groups) - 1)) if len(groups) > 1 else "#1f77b4"
        ax.plot(x, y, "-o" if len(x) <= 40 else "o", ms=4, lw=1.4, color=color,
                label=label or None)
    failed = [r[key] for r in rows if not _ok(r)]
    if failed:
        ax.plot(failed, np.zeros(len(failed)), "x", color="0.4", ms=7, mew=1.5, clip_on=False,
                transform=ax.get_xaxis_transform(), label=f"failed run ({len(failed)})")
    xs = sorted({r[key] for r in rows})
    if _log_axis(xs):
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
        if len(xs) <= 12:  # a grid: tick its values
            ax.set_xticks(xs)
    ax.set_xlabel(axis_label(key))
    ax.set_ylabel(axis_label(metric))
    ax.yaxis.get_major_formatter().set_useOffset(False)
    ax.grid(True, lw=0.3, which="both")
    if (others and groups) or failed:
        ax.legend(fontsize=7, loc="best", ncol=1 if len(groups) <= 6 else 2)
    return ax


def heatmap_grid(rows: Sequence[Mapping], key_x: str, key_y: str, metric: str):
    """(x values, y values, Z (ny, nx), n_failed (ny, nx), reduced) of a heatmap: Z is the
    smallest ok value over the runs of a cell (the other parameters), NaN where none is ok."""
    xs = sorted({r[key_x] for r in rows})
    ys = sorted({r[key_y] for r in rows})
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    Z = np.full((len(ys), len(xs)), np.nan)
    n_failed = np.zeros((len(ys), len(xs)), dtype=int)
    count = np.zeros((len(ys), len(xs)), dtype=int)
    for r in rows:
        j, i = iy[r[key_y]], ix[r[key_x]]
        count[j, i] += 1
        if not _ok(r):
            n_failed[j, i] += 1
        elif math.isfinite(r[metric]):
            Z[j, i] = r[metric] if math.isnan(Z[j, i]) else min(Z[j, i], r[metric])
    return xs, ys, Z, n_failed, bool(np.any(count > 1))


def plot_heatmap(rows: Sequence[Mapping], key_x: str, key_y: str, metric: str, ax=None):
    """The metric over two parameters (a grid); the best cell is outlined in red (where one
    cell alone has the smallest value), failed cells hatched.  With more parameters a cell shows the best over the others."""
    if ax is None:
        _, ax = new_figure((7.5, 5.5))
    n_x = len({r[key_x] for r in rows})
    n_y = len({r[key_y] for r in rows})
    if n_x * n_y > 4 * len(rows) or max(n_x, n_y) > 60:  # random samples: no grid
        return plot_scatter(rows, key_x, key_y, metric, ax=ax)
    xs, ys, Z, n_failed, reduced = heatmap_grid(rows, key_x, key_y, metric)
    mesh = ax.pcolormesh(np.arange(len(xs) + 1) - 0.5, np.arange(len(ys) + 1) - 0.5,
                         np.ma.masked_invalid(Z), cmap="viridis", shading="flat")
    cbar = ax.figure.colorbar(mesh, ax=ax)
    cbar.set_label(axis_label(metric) + (", best over the other parameters" if reduced
                                         else ""))
    finite = Z[np.isfinite(Z)]
    lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    if len(xs) * len(ys) <= 225:
        for j in range(len(ys)):
            for i in range(len(xs)):
                if np.isfinite(Z[j, i]):
                    light = (Z[j, i] - lo) / (hi - lo) > 0.6 if hi > lo else False
                    ax.text(i, j, f"{Z[j, i]:.3g}", ha="center", va="center", fontsize=7,
                            color="black" if light else "white")
                elif n_failed[j, i]:
                    ax.text(i, j, "failed", ha="center", va="center", fontsize=7, color="0.2")
    for j, i in zip(*np.nonzero(~np.isfinite(Z))):
        ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, facecolor="0.85", hatch="xx",
                               edgecolor="0.6", lw=0))
    best = _best(Z)
    if best is not None:
        j, i = np.unravel_index(best, Z.shape)
        ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, fill=False, edgecolor="red", lw=2.2))
    ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs], rotation=45 if len(xs) > 8 else 0)
    ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
    ax.set_xlabel(axis_label(key_x))
    ax.set_ylabel(axis_label(key_y))
    return ax


def plot_scatter(rows: Sequence[Mapping], key_x: str, key_y: str, metric: str, ax=None):
    """The runs in the plane of two parameters, coloured by the metric (samples that do not
    form a grid); the best run ringed in red (where one alone is best), failed runs as grey
    crosses."""
    if ax is None:
        _, ax = new_figure((7.5, 5.5))
    ok = [r for r in rows if _ok(r) and math.isfinite(r[metric])]
    x = np.array([r[key_x] for r in ok])
    y = np.array([r[key_y] for r in ok])
    z = np.array([r[metric] for r in ok])
    points = ax.scatter(x, y, c=z, cmap="viridis", s=18, edgecolors="none")
    ax.figure.colorbar(points, ax=ax).set_label(axis_label(metric))
    k = _best(z)
    if k is not None:
        ax.plot(x[k], y[k], "o", ms=11, mfc="none", mec="red", mew=2,
                label=f"best: {value_text(metric, z[k])}")
    failed = [r for r in rows if not _ok(r)]
    if failed:
        ax.plot([r[key_x] for r in failed], [r[key_y] for r in failed], "x", color="0.4",
                ms=6, label=f"failed run ({len(failed)})")
    for axis, key in ((ax.xaxis, key_x), (ax.yaxis, key_y)):
        if _log_axis([r[key] for r in rows]):
            (ax.set_xscale if axis is ax.xaxis else ax.set_yscale)("log")
            axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
            axis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(axis_label(key_x))
    ax.set_ylabel(axis_label(key_y))
    ax.grid(True, lw=0.3, which="both")
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize=8, loc="upper right")
    return ax


def plot_pareto(rows: Sequence[Mapping], metric_a: str, metric_b: str,
                keys: Sequence[str] = (), ax=None):
    """Every ok run in the plane of two metrics, the Pareto front (both minimized) in red with
    the parameter values of its points."""
    if ax is None:
        _, ax = new_figure((7.5, 5.5))
    ok = [r for r in rows if _ok(r) and math.isfinite(r[metric_a]) and math.isfinite(r[metric_b])]
    a = np.array([r[metric_a] for r in ok])
    b = np.array([r[metric_b] for r in ok])
    ax.plot(a, b, "o", color="0.6", ms=4, label=f"runs ({len(ok)})")
    front = pareto_front(a, b)
    if front:
        ax.plot(a[front], b[front], "o-", color="#d62728", ms=6, lw=1.5, drawstyle="steps-post",
                label=f"Pareto front ({len(front)}), both minimized")
        # numbers at the points, their parameter values in a box: labels would overlap
        lines = []
        for n, k in enumerate(front[:20], start=1):
            ax.annotate(str(n), (a[k], b[k]), textcoords="offset points", xytext=(4, 5),
                        fontsize=7, color="#8b1a1a", fontweight="bold")
            lines.append(f"{n}: " + "; ".join(value_text(key, ok[k][key]) for key in keys))
        if len(front) > 20:
            lines.append(f"... {len(front) - 20} more")
        ax.text(0.98, 0.80, "\n".join(lines), transform=ax.transAxes, ha="right", va="top", multialignment="left",
                fontsize=6.5, family="monospace", color="#8b1a1a",
                bbox=dict(boxstyle="round", facecolor="white", edgecolor="#d62728", alpha=0.9))
    n_failed = sum(not _ok(r) for r in rows)
    ax.set_xlabel(axis_label(metric_a))
    ax.set_ylabel(axis_label(metric_b))
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="upper right",
              title=f"{n_failed} failed run(s) not shown" if n_failed else None,
              title_fontsize=7)
    return ax


def figure(draw, *, title: str = "", size=(7.5, 5.5), **kwargs):
    """``draw(ax=ax, **kwargs)`` on a new Figure of ``size`` inches, titled; returns it."""
    fig, ax = new_figure(size)
    draw(ax=ax, **kwargs)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def save(draw, path, *, title: str = "", size=(7.5, 5.5), dpi: int = 120, **kwargs) -> None:
    """The :func:`figure` of ``draw`` saved atomically (PNG, SVG or PDF by the suffix)."""
    write_figure(figure(draw, title=title, size=size, **kwargs), path, dpi)
