"""What every figure of :mod:`sim_validate.plots` shares: its canvas and its atomic writer.

Every figure is a :class:`matplotlib.figure.Figure` drawn on its own
:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`: nothing is registered with
:mod:`matplotlib.pyplot`, so the figures are safe in threads and worker processes, leave the
global backend alone and leak nothing (a figure is freed when it has been saved).  Matplotlib
is imported inside the functions, so importing the package is cheap.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from synth.fileio import atomic_open

if TYPE_CHECKING:  # matplotlib is imported when a figure is drawn, not with this module
    from matplotlib.figure import Figure

__all__ = ["DPI", "canvas_figure", "save_png"]

#: Resolution of the PNG files, in dots per inch.
DPI = 100


def canvas_figure(figsize: tuple[float, float]) -> Figure:
    """A :class:`matplotlib.figure.Figure` of ``figsize`` inches on an Agg canvas of its own
    (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Figure, path: str | os.PathLike, dpi: float) -> Path:
    """Write ``fig`` as a PNG file, atomically, and release its artists.

    The PNG goes into a temporary file beside ``path`` that replaces ``path`` only once
    complete (:func:`synth.fileio.atomic_open`): an error or a signal while drawing leaves no
    file, or the old one, and no temporary file.
    """
    path = Path(path)
    try:
        with atomic_open(path, "wb") as fh:
            fig.savefig(fh, dpi=dpi, format="png")
    finally:
        fig.clear()
    return path
