"""New matplotlib figures without pyplot.

A Figure with its own Agg canvas draws and saves the same pixels as ``pyplot.subplots`` but
touches no global state: importing the views never switches the backend a notebook or a script
chose (Jupyter's inline plots keep working), and a figure nobody refers to any more is freed
without ``pyplot.close``.  In a notebook a returned Figure shows itself as the cell's output.
"""

from __future__ import annotations


def new_figure(figsize, nrows: int = 1, ncols: int = 1, **subplots_kw):
    """(figure, axes) as ``pyplot.subplots(nrows, ncols, figsize=figsize, **subplots_kw)``."""
    fig = blank_figure(figsize)
    return fig, fig.subplots(nrows, ncols, **subplots_kw)


def blank_figure(figsize):
    """A figure without axes, on an Agg canvas (it writes PNG, PDF and SVG files)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


#: PNG written with zlib level 1: several times faster to write than the default 6, for files
#: some 10-30 % larger
PNG_OPTIONS = {"pil_kwargs": {"compress_level": 1}}


def write_figure(fig, path, dpi: int) -> None:
    """``fig`` written atomically at ``dpi``; the format follows the suffix (PNG, SVG, PDF)."""
    from ..common.fileio import save_figure

    save_figure(fig, path, dpi=dpi, **(PNG_OPTIONS if str(path).lower().endswith(".png")
                                       else {}))
