r"""The stability map of ``synth sweep``: certified region, periodic limit and simulated failures.

One panel per combination of the swept axes that are not on the map (at most
:data:`MAX_PANELS`), each a grid of cells over the map's two axes (:mod:`synth.sweep`):

* a certified cell is coloured by its certified decay rate (one colour scale for every panel);
* a cell that is not certified is light grey, hatched ``///``; one where τ_M reaches the
  synchronous periodic limit of its gains (no certificate can exist there) darker grey,
  hatched ``xx``;
* the periodic-limit boundary: with τ_M on the map, the curve ``τ_M = h*(gains)`` across the
  gain axis (a solid red line; :func:`synth.sweep.network_periodic_limit`); with two gains on
  the map, the border (along cell edges, not interpolated) of the cells where the panel's τ_M
  reaches ``h*``;
* with τ_M on the map and the quantities computed: the largest certified τ_M of the gains
  (dashed) and the smallest destabilising τ_M the attack found (dotted);
* points where a simulated run did not converge (its final error above 10⁻³ of its peak):
  red crosses; a certified point whose runs contradict its claim (a run diverged or decayed
  slower than allowed, ``validation_passed`` false): a large magenta star.

A :class:`matplotlib.figure.Figure` on its own
:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg` (nothing goes through
:mod:`matplotlib.pyplot`), written as PNG and SVG through :func:`synth.fileio.atomic_open`;
the SVG carries no date and fixed element ids, so the same rows give the same bytes.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .fileio import atomic_open

__all__ = ["plot_stability_map", "MAP_STEM", "MAX_PANELS", "LABELS", "SYMBOLS"]

#: File stem of the map (``stability-map.png`` and ``stability-map.svg``).
MAP_STEM = "stability-map"
#: Largest number of panels drawn (the first ones in grid order; the title says so).
MAX_PANELS = 16
#: Resolution of the PNG (dots per inch), and the most grid values an axis labels one by one.
_DPI = 150
_MAX_TICKS = 10
#: The axes' symbols (mathtext) and labels with units: θ and λ enter ``L_θ = [2θ, θ²]`` and
#: ``K = [λ², 2λ]``, so both are in 1/s; c̄ has no unit.
SYMBOLS = {"theta": r"$\theta$", "lambda": r"$\lambda$", "cbar": r"$\bar c$",
           "tau_M": r"$\tau_M$"}
LABELS = {"theta": r"observer gain $\theta$ (1/s)", "lambda": r"controller gain $\lambda$ (1/s)",
          "cbar": r"coupling gain $\bar c$", "tau_M": r"largest sampling interval $\tau_M$ (s)"}
_UNITS = {"theta": " 1/s", "lambda": " 1/s", "cbar": "", "tau_M": " s"}
_AXES = ("theta", "lambda", "cbar", "tau_M")
#: Colours: the periodic limit, not certified, not certifiable.
_LIMIT, _GREY, _DARK = "#c0143c", "0.90", "0.70"


def _edges(values, log):
    """Cell edges around sorted ``values``: midpoints (in log space on a log axis), the outer
    ones half a step out (not below 0 on a linear axis); one value gets a cell of ±10 %."""
    v = np.log(values) if log else np.asarray(values, dtype=float)
    if v.size == 1:
        half = 0.1 if log else 0.1 * abs(v[0]) or 0.1
        e = np.array([v[0] - half, v[0] + half])
    else:
        mid = (v[1:] + v[:-1]) / 2
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    if log:
        return np.exp(e)
    return np.maximum(e, 0.0)  # every swept quantity is positive: no cell below 0


def _value(symbol_axis, value):
    return f"{SYMBOLS[symbol_axis]} = {value:g}{_UNITS[symbol_axis]}"


def _panels(points, x, y):
    """``[(fixed, rows)]``: the rows of each combination of the other varying axes."""
    others = [a for a in _AXES if a not in (x, y) and len({r[a] for r in points}) > 1]
    values = [sorted({r[a] for r in points}) for a in others]
    out = []
    for combo in itertools.product(*values):
        fixed = dict(zip(others, combo))
        rows = [r for r in points if all(r[a] == v for a, v in fixed.items())]
        if rows:
            out.append((fixed, rows))
    return out


def _gain_curve(rows, axis, column):
    """``(gain values, column)`` along a gain axis, one value per gain (rows share them)."""
    by_gain = {}
    for r in rows:
        if r[column] is not None:
            by_gain[r[axis]] = r[column]
    xs = sorted(by_gain)
    return np.array(xs), np.array([by_gain[v] for v in xs])


def _draw_panel(ax, rows, x, y, log_axes, norm, boundary, fixed):
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    xs = sorted({r[x] for r in rows})
    ys = sorted({r[y] for r in rows})
    xe, ye = _edges(xs, x in log_axes), _edges(ys, y in log_axes)
    C = np.full((len(ys), len(xs)), np.nan)
    ratio = np.full((len(ys), len(xs)), np.nan)
    grey, dark = [], []
    for r in rows:
        i, j = ys.index(r[y]), xs.index(r[x])
        if r["periodic_ratio"] is not None:
            ratio[i, j] = r["periodic_ratio"]
        if r["certified"]:
            C[i, j] = r["decay_rate"] or 0.0
            continue
        cell = Rectangle((xe[j], ye[i]), xe[j + 1] - xe[j], ye[i + 1] - ye[i])
        beyond = r["periodic_ratio"] is not None and r["periodic_ratio"] >= 1
        (dark if beyond else grey).append(cell)
    fine = len(xs) <= 40 and len(ys) <= 40  # cell borders only where cells are visible
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(C), cmap="viridis", norm=norm,
                         edgecolors="white" if fine else "face", linewidth=0.4 if fine else 0)
    for cells, colour, hatch in ((grey, _GREY, "///"), (dark, _DARK, "xx")):
        if cells:
            ax.add_collection(PatchCollection(cells, facecolor=colour, edgecolor="0.5",
                                              hatch=hatch, linewidth=0.0))
    if x in log_axes:
        ax.set_xscale("log")
    if y in log_axes:
        ax.set_yscale("log")
    _ticks(ax.xaxis, xs, x in log_axes)
    _ticks(ax.yaxis, ys, y in log_axes)
    _draw_limits(ax, rows, x, y, xe, ye, ratio, xs, ys, boundary, fixed)
    _draw_failures(ax, rows, x, y)
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    return mesh


def _draw_limits(ax, rows, x, y, xe, ye, ratio, xs, ys, boundary, fixed):
    """The periodic-limit boundary, and the certified and attack limits when known."""
    if "tau_M" not in (x, y):
        _outline(ax, ratio >= 1, xe, ye)  # NaN compares False: not beyond
        return
    axis = x if y == "tau_M" else y
    curve = next((c for c in boundary if c["axis"] == axis and all(
        c["fixed"].get(a) == v for a, v in fixed.items())), None)
    if curve is not None:
        gv = np.array(curve["values"], dtype=float)
        hv = np.array([np.nan if h is None else h for h in curve["periodic_limit"]])
    else:
        gv, hv = _gain_curve(rows, axis, "periodic_limit")
    span = (xe[0], xe[-1]) if axis == x else (ye[0], ye[-1])
    styles = ((gv, hv, dict(color=_LIMIT, lw=2.2, ls="-")),
              # computed at the grid's gains only: markers there, straight lines between
              (*_gain_curve(rows, axis, "tau_M_max"),
               dict(color="black", lw=1.6, ls="--", marker="o", markersize=3.5)),
              (*_gain_curve(rows, axis, "attack_tau"),
               dict(color="#ff8c00", lw=1.8, ls=":", marker="s", markersize=3.5)))
    for g, h, style in styles:
        if g.size == 0:
            continue
        if g.size == 1:  # one gain value: a straight line across the panel
            g, h = np.array(span), np.array([h[0], h[0]])
            style = {k: v for k, v in style.items() if not k.startswith("marker")}
        if axis == x:
            ax.plot(g, h, zorder=4, **style)
        else:
            ax.plot(h, g, zorder=4, **style)


def _outline(ax, mask, xe, ye):
    """The border of the cells where ``mask`` holds, along cell edges (not the frame): the
    region where the panel's τ_M reaches the periodic limit, without interpolation."""
    from matplotlib.collections import LineCollection

    ny, nx = mask.shape
    segments = []
    for i, j in zip(*np.nonzero(mask)):
        if j > 0 and not mask[i, j - 1]:
            segments.append([(xe[j], ye[i]), (xe[j], ye[i + 1])])
        if j < nx - 1 and not mask[i, j + 1]:
            segments.append([(xe[j + 1], ye[i]), (xe[j + 1], ye[i + 1])])
        if i > 0 and not mask[i - 1, j]:
            segments.append([(xe[j], ye[i]), (xe[j + 1], ye[i])])
        if i < ny - 1 and not mask[i + 1, j]:
            segments.append([(xe[j], ye[i + 1]), (xe[j + 1], ye[i + 1])])
    if segments:
        ax.add_collection(LineCollection(segments, colors=_LIMIT, linewidths=2.2, zorder=4,
                                         capstyle="projecting"))


def _ticks(axis, values, log):
    """Ticks at the grid's values when there are few of them; plain numbers on a log axis."""
    from matplotlib.ticker import FuncFormatter, NullLocator

    if len(values) <= _MAX_TICKS:
        axis.set_ticks(values, labels=[f"{v:.3g}" for v in values])
        axis.set_minor_locator(NullLocator())
    elif log:
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))


def _draw_failures(ax, rows, x, y):
    contra = [r for r in rows if r["validation_passed"] is False]
    # a certified point whose runs decay at least as fast as certified is not a failure even
    # if a slow run did not reach 1e-3 of its peak within the capped duration
    plain = [r for r in rows if r["failed_runs"] and r["validation_passed"] is not False
             and not (r["certified"] and r["validation_passed"])]
    if plain:
        ax.scatter([r[x] for r in plain], [r[y] for r in plain], marker="x", s=28,
                   c="#d62728", linewidths=1.4, zorder=5)
    if contra:
        ax.scatter([r[x] for r in contra], [r[y] for r in contra], marker="*", s=160,
                   c="magenta", edgecolors="black", linewidths=0.6, zorder=6)


def _legend_handles(points, tau_on_map, runs):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = []
    if any(not r["certified"] and not (r["periodic_ratio"] or 0) >= 1 for r in points):
        handles.append(Patch(facecolor=_GREY, edgecolor="0.5", hatch="///",
                             label="not certified"))
    if any((r["periodic_ratio"] or 0) >= 1 for r in points):
        handles.append(Patch(facecolor=_DARK, edgecolor="0.5", hatch="xx",
                             label=r"not certifiable: $\tau_M \geq$ periodic limit"))
    handles.append(Line2D([], [], color=_LIMIT, lw=2.2,
                          label=r"synchronous periodic limit $h^*$" if tau_on_map
                          else r"$\tau_M = h^*$: border of the region beyond the synchronous "
                          "periodic limit"))
    if tau_on_map and any(r["tau_M_max"] is not None for r in points):
        handles.append(Line2D([], [], color="black", lw=1.6, ls="--", marker="o",
                              markersize=3.5, label=r"largest certified $\tau_M$"))
    if tau_on_map and any(r["attack_tau"] is not None for r in points):
        handles.append(Line2D([], [], color="#ff8c00", lw=1.8, ls=":", marker="s",
                              markersize=3.5,
                              label=r"smallest destabilising $\tau_M$ found (attack)"))
    if runs:
        handles.append(Line2D([], [], ls="", marker="x", color="#d62728", markersize=7,
                              label=f"simulated failure: a run of {runs} did not converge"))
        if any(r["validation_passed"] is False for r in points):
            handles.append(Line2D([], [], ls="", marker="*", color="magenta",
                                  markeredgecolor="black", markersize=12,
                                  label="simulation contradicts the certificate"))
    return handles


def plot_stability_map(points: Sequence[Mapping[str, Any]], path: str | Path, *, x: str, y: str,
                       log_axes: Sequence[str] = (), title: str = "",
                       fixed: Mapping[str, Any] | None = None, tau_m: float | None = None,
                       method: str | None = None, boundary: Sequence[Mapping[str, Any]] = (),
                       runs: int = 0, dpi: int = _DPI) -> tuple[Path, Path]:
    """Draw the stability map of a sweep (see the module docstring).

    Parameters
    ----------
    points : sequence of dict
        Rows of :data:`synth.sweep.POINT_COLUMNS`.
    path : path
        The PNG file; the SVG is written beside it (same stem).
    x, y : str
        The map's axes (names of :data:`synth.sweep.AXES`).
    log_axes : sequence of str
        Axes drawn on a logarithmic scale.
    title : str
        First line of the title; the second names the fixed values, τ_m and the method.
    fixed : dict, optional
        Axis -> value of the axes that are not swept (for the title).
    boundary : sequence of dict
        Periodic-limit curves (:func:`synth.sweep._boundary`); without them the curve joins
        the rows' own periodic limits.
    runs : int
        Simulated runs per point (0: no validation; no failure markers in the legend).

    Returns
    -------
    tuple of Path
        The PNG and SVG files.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    points = list(points)
    panels = _panels(points, x, y)
    shown = panels[:MAX_PANELS]
    ncols = 1 if len(shown) == 1 else min(4, math.ceil(math.sqrt(len(shown))))
    nrows = math.ceil(len(shown) / ncols)
    rates = [r["decay_rate"] or 0.0 for r in points if r["certified"]]
    norm = Normalize(vmin=0.0, vmax=max(rates) if rates and max(rates) > 0 else 1.0)
    width = 8.6 if ncols == 1 else 3.9 * ncols + 1.6
    height = 6.4 if nrows == 1 and ncols == 1 else 3.3 * nrows + 2.0
    with matplotlib.rc_context({"svg.hashsalt": MAP_STEM, "hatch.linewidth": 0.6}):
        fig = Figure(figsize=(width, height), layout="constrained")
        FigureCanvasAgg(fig)
        grid = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
        mesh = None
        for ax, (panel_fixed, rows) in zip(grid.flat, shown):
            mesh = _draw_panel(ax, rows, x, y, log_axes, norm, boundary, panel_fixed)
            if panel_fixed:
                ax.set_title(", ".join(_value(a, v) for a, v in panel_fixed.items()),
                             fontsize="medium")
        for ax in list(grid.flat)[len(shown):]:
            ax.set_visible(False)
        for ax in grid[-1, :]:
            ax.set_xlabel(LABELS[x])
        for ax in grid[:, 0]:
            ax.set_ylabel(LABELS[y])
        assert mesh is not None   # the map has at least one panel
        fig.colorbar(mesh, ax=grid, label="certified decay rate (1/s)", shrink=0.9)
        notes = [_value(a, v) for a, v in (fixed or {}).items()]
        if tau_m is not None:
            notes.append(_value("tau_M", tau_m).replace(r"\tau_M", r"\tau_m"))
        if method is not None:
            notes.append(f"method {method}")
        if runs:
            notes.append(f"{runs} simulated asynchronous runs per point")
        if len(panels) > len(shown):
            notes.append(f"the first {len(shown)} of {len(panels)} panels")
        fig.suptitle(title + ("\n" + ", ".join(notes) if notes else ""), fontsize="large")
        handles = _legend_handles(points, "tau_M" in (x, y), runs)
        fig.legend(handles=handles, loc="outside lower center", ncols=min(3, len(handles)),
                   fontsize="small", frameon=False)
        png = Path(path)
        svg = png.with_suffix(".svg")
        try:
            with atomic_open(svg, "w") as fh:
                fig.savefig(fh, format="svg", metadata={"Date": None})
            with atomic_open(png, "wb") as fh:
                fig.savefig(fh, dpi=dpi, format="png")
        finally:
            fig.clear()
    return png, svg
