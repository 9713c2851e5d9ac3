"""The summary figure of a validation campaign (``sim-validate validate --out DIR``)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from synth.fileio import atomic_open

from .figures import DPI, canvas_figure

__all__ = ["plot_validation_summary"]


def plot_validation_summary(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike, *,
                            certified_rate: float | None = None, worst: int = 10,
                            dpi: float = DPI) -> tuple[Path, Path]:
    """The summary figure of a validation: decay-rate histogram and the worst runs.

    Parameters
    ----------
    rows : sequence of dict
        The rows of a validation (:data:`sim_validate.validate.COLUMNS`): ``run``,
        ``decay_rate``, ``final_error``, ``max_error``, ``passed``.
    path : path
        The PNG file; an SVG of the same figure is written beside it (same stem).
    certified_rate : float, optional
        The certified decay rate, drawn on the histogram.
    worst : int
        How many of the slowest runs the right panel lists.

    Returns
    -------
    tuple of Path
        The PNG and SVG files.
    """
    rates = np.array([r["decay_rate"] for r in rows if r.get("decay_rate") is not None])
    fig = canvas_figure((10.0, 4.2))
    left, right = fig.subplots(1, 2)
    failed = sum(not r["passed"] for r in rows)
    if rates.size:
        left.hist(rates, bins=min(40, max(5, rates.size // 10)), color="tab:blue", alpha=0.8)
        left.axvline(rates.min(), color="tab:red", lw=1, label=f"slowest run {rates.min():.3g}")
    if certified_rate is not None:
        left.axvline(certified_rate, color="black", ls="--", lw=1.2,
                     label=f"certified {certified_rate:.3g}")
    left.set_xlabel("decay rate of Σ‖e_i‖ (1/s)")
    left.set_ylabel("runs")
    left.set_title(f"{len(rows)} runs, {failed} failed")
    if rates.size or certified_rate is not None:
        left.legend(fontsize="small")
    ranked = sorted((r for r in rows if r.get("decay_rate") is not None),
                    key=lambda r: r["decay_rate"])[:worst]
    if ranked:
        labels = [f"run {r['run']}" for r in ranked]
        right.barh(range(len(ranked)), [r["decay_rate"] for r in ranked],
                   color=["tab:red" if not r["passed"] else "tab:orange" for r in ranked])
        right.set_yticks(range(len(ranked)), labels, fontsize="small")
        right.invert_yaxis()
        right.set_xlabel("decay rate (1/s)")
        right.set_title(f"the {len(ranked)} slowest runs (red: failed)")
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.14, top=0.9, wspace=0.3)
    png = Path(path)
    svg = png.with_suffix(".svg")
    try:
        with atomic_open(svg, "w") as fh:
            fig.savefig(fh, format="svg")
        with atomic_open(png, "wb") as fh:
            fig.savefig(fh, dpi=dpi, format="png")
    finally:
        fig.clear()
    return png, svg
