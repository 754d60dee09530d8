"""Imported once by the process the figure workers are forked from (views/figure_workers.py).

Importing this module imports matplotlib and the plotting module and draws one small figure,
which loads the font and fills matplotlib's text caches: each forked worker starts with all of
it in memory, so its first figure costs no more than its next ones.  Figure workers only:
it freezes the collector over what is loaded.
"""

from __future__ import annotations

import gc

import matplotlib.backends.backend_agg  # noqa: F401
import matplotlib.figure  # noqa: F401

from . import plotting  # noqa: F401
from .figures import new_figure


def _draw_once() -> None:
    fig, ax = new_figure((2, 1.5))
    ax.plot([0.0, 1.0], [0.0, 1.0], label="x")
    ax.legend(fontsize=8)
    ax.set_title("y", fontsize=9)
    fig.suptitle("z", fontsize=10)
    fig.canvas.draw()


_draw_once()
# what is loaded now lives as long as the workers: their collector need not scan it, nor
# touch (and so copy) its pages (Python's advice for processes that fork workers)
gc.freeze()
