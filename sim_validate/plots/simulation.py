"""Figures of one simulation result, saved as PNG files.

Conventions (those of :mod:`sim_validate.result`):

* Agent 0 is the leader, 1..N the followers; ``r``, ``v`` have shape (K, N + 1, m).
* A link ``(i, j)`` is follower i's observer of agent j (receiver first): ``j = 0`` is the
  leader (i is pinned), ``j = i`` is i's measurement of its own position.  Links are labelled
  ``"i←j"``.
* The tracking error of follower i is ``e_i = x_i - f_i - x_0`` (Definition 20 / (3.4)); its
  position and velocity parts are ``r_i - f_ir - r_0`` and ``v_i - f_iv - v_0``.

Every figure is a :class:`matplotlib.figure.Figure` drawn on its own
:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`: nothing is registered with
:mod:`matplotlib.pyplot`, so the functions are safe in threads and worker processes, leave the
global backend alone and leak no figures (a figure is freed when the function returns).
Matplotlib is imported inside the functions, so importing this module is cheap.

Every PNG is written atomically (:func:`synth.fileio.atomic_open`): an interrupted run leaves
no truncated figure.

Robustness: NaN (inactive links under switching, diverged runs) and ±inf are drawn as gaps;
values ``<= LOG_FLOOR`` on logarithmic axes (exact zeros) are clipped and drawn one decade
below the smallest other value, never lower than :data:`LOG_FLOOR`, with a note; long runs
are decimated to at most :data:`MAX_POINTS` points per line.

Examples
--------
>>> from synth.examples import load_example
>>> from sim_validate.model import Gains
>>> from sim_validate.scenario import Scenario, random_initial_state
>>> from sim_validate.signals import LeaderInput
>>> from sim_validate.simulate import simulate
>>> import tempfile
>>> r, v = random_initial_state(10, 1, 3)
>>> res = simulate(Scenario([load_example("thesis-fig-2.3")], Gains(13, 1.2, 1.0), 0.01, 0.1,
...                         1.0, 0.01, [0.0], [5.0], LeaderInput.zero(), r, v, seed=1))
>>> with tempfile.TemporaryDirectory() as out:
...     paths = write_all(res, out, prefix="run-")
...     sorted(p.name for p in paths) == sorted(
...         "run-" + name for name in ("positions.png", "velocities.png", "tracking_errors.png",
...                                    "estimation_errors.png", "sampling.png"))
True
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from synth.exceptions import InputError

from .figures import DPI, canvas_figure, save_png

if TYPE_CHECKING:
    from ..result import SimulationResult

__all__ = [
    "LOG_FLOOR",
    "MAX_POINTS",
    "FILE_NAMES",
    "plot_positions",
    "plot_velocities",
    "plot_tracking_errors",
    "plot_estimation_errors",
    "plot_sampling_raster",
    "plot_plane",
    "plot_distances",
    "write_all",
]

#: Values at or below this (zeros) are clipped on logarithmic axes, and drawn one decade below
#: the smallest larger value but never lower than this.
LOG_FLOOR = 1e-16
#: At most this many points are drawn per line (longer series are decimated).
MAX_POINTS = 4000
#: The file written by :func:`write_all` for each figure (before the prefix).
FILE_NAMES = {
    "positions": "positions.png",
    "velocities": "velocities.png",
    "tracking_errors": "tracking_errors.png",
    "estimation_errors": "estimation_errors.png",
    "sampling": "sampling.png",
    "plane": "plane.png",
    "distances": "distances.png",
}
#: Links drawn with a legend; more are drawn as thin lines without one.
_MAX_LEGEND_LINKS = 12
#: Followers named in a legend; with more, the legend names the leader only.
_MAX_LEGEND_FOLLOWERS = 12
#: Pairs drawn one by one in :func:`plot_distances`; with more, only the min/max band.
_MAX_PAIRS = 300
#: Default length of the window of :func:`plot_sampling_raster`, in seconds.
_RASTER_WINDOW = 2.0
#: Width of the right margin that holds a side legend, in inches.
_LEGEND_WIDTH = 1.6


# ---------------------------------------------------------------------- helpers
def _figure(nrows=1, figsize=(8.5, 5.0), sharex=True, legend=True, left=0.85):
    """A pyplot-free figure on an Agg canvas, its (nrows, 1) axes, and fixed margins.

    The margins are set in inches (``left``; the right one leaves room for a side legend when
    ``legend``), which is much cheaper than a layout engine for figures with many lines.
    """
    fig = canvas_figure(figsize)
    axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False)
    width, height = figsize
    right = (_LEGEND_WIDTH if legend else 0.25) / width
    fig.subplots_adjust(left=left / width, right=1.0 - right, bottom=0.55 / height,
                        top=1.0 - 0.5 / height, hspace=0.25 / max(height / nrows - 0.8, 0.5))
    return fig, axes


def _side_legend(fig, handles, labels, **kwargs):
    """A legend in the right margin left by :func:`_figure`, aligned with the top axes."""
    if not handles:
        return
    anchor = (fig.subplotpars.right + 0.01, fig.subplotpars.top)
    fig.legend(handles, labels, loc="upper left", bbox_to_anchor=anchor, fontsize="small",
               **kwargs)


def _decimate(K, max_points=MAX_POINTS):
    """Indices of at most ``max_points`` samples out of K, first and last included."""
    if K <= max_points:
        return np.arange(K)
    return np.unique(np.linspace(0, K - 1, max_points).round().astype(np.int64))


def _finite(a):
    """A float copy of ``a`` with ±inf replaced by NaN (drawn as gaps)."""
    a = np.array(a, dtype=float)
    a[~np.isfinite(a)] = np.nan
    return a


def _log_values(a):
    """``a`` made safe for a log axis, and the level at which its tiny values are drawn.

    Non-finite values become NaN (gaps).  Values ``<= LOG_FLOOR`` (exact zeros: a leader
    observer that is exact, a follower on its formation slot) are drawn one decade below the
    smallest larger value, and never below :data:`LOG_FLOOR`, so that a few zeros do not
    stretch the axis down to 1e-16.  Returns ``(values, level)`` with ``level = None`` when
    nothing was clipped.
    """
    a = _finite(a)
    with np.errstate(invalid="ignore"):
        tiny = a <= LOG_FLOOR
    if not tiny.any():
        return a, None
    above = a[np.isfinite(a) & ~tiny]
    level = LOG_FLOOR
    if above.size:
        level = max(LOG_FLOOR, 10.0 ** (math.floor(math.log10(float(above.min()))) - 1))
    a[tiny] = level
    return a, level


def _set_log(ax, values, level=None):
    """Use a log y-axis when ``values`` has finite data, else say that there is none.

    ``level`` (from :func:`_log_values`) is noted on the axes.  Minor ticks are dropped beyond
    four decades: there they are unreadable, and creating them costs more than drawing
    thousands of points.
    """
    from matplotlib.ticker import NullLocator

    finite = values[np.isfinite(values)]
    if finite.size == 0:
        ax.text(0.5, 0.5, "no finite data", transform=ax.transAxes, ha="center", va="center",
                color="0.4")
        return
    ax.set_yscale("log")
    if np.log10(finite.max()) - np.log10(finite.min()) > 4.0:
        ax.yaxis.set_minor_locator(NullLocator())
    if level is not None:
        ax.text(1.0, 1.005, f"values ≤ {LOG_FLOOR:.0e} drawn at {level:.0e}",
                transform=ax.transAxes, ha="right", va="bottom", fontsize="x-small", color="0.3")


def _follower_colours(N):
    """N distinguishable colours (tab10 up to 10, tab20 up to 20, then viridis)."""
    from matplotlib import colormaps

    if N <= 10:
        return [colormaps["tab10"](k) for k in range(N)]
    if N <= 20:
        return [colormaps["tab20"](k) for k in range(N)]
    return [colormaps["viridis"](x) for x in np.linspace(0.0, 0.95, N)]


def _title(result, what):
    """``what``, the scenario name when it has one, and the divergence instant if any."""
    parts = [what]
    name = getattr(getattr(result, "scenario", None), "name", None)
    if name and name != "scenario":
        parts.append(f"— {name}")
    if result.diverged_at is not None:
        parts.append(f"(diverged at t = {result.diverged_at:.4g} s)")
    return " ".join(parts)


def _agent_legend(fig, ax, N):
    """The legend of a figure of agent lines: "leader" first (if drawn), then "1".."N".

    With more than :data:`_MAX_LEGEND_FOLLOWERS` followers only the leader is named.
    """
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda n: labels[n] != "leader")
    handles, labels = [handles[n] for n in order], [labels[n] for n in order]
    title = None
    if N > _MAX_LEGEND_FOLLOWERS:
        keep = [n for n, lab in enumerate(labels) if not lab.isdigit()]
        handles, labels = [handles[n] for n in keep], [labels[n] for n in keep]
        title = f"followers 1..{N}"
    _side_legend(fig, handles, labels, title=title)


def _link_label(link):
    i, j = link
    return f"{i}←{j}"


def _last_finite_row(x):
    """The last index k with every entry of ``x[k]`` finite, or None."""
    K = x.shape[0]
    ok = np.flatnonzero(np.all(np.isfinite(x.reshape(K, -1)), axis=1)) if K else []
    return int(ok[-1]) if len(ok) else None


def _require_m2(result, name):
    if result.m != 2:
        raise InputError(f"{name} needs planar agents (m = 2), got m = {result.m}")


# ---------------------------------------------------------------------- agent states
def _plot_states(result, path, states, symbol, what, dpi):
    N, m = result.N, result.m
    idx = _decimate(result.t.size)
    t = result.t[idx]
    x = _finite(states[idx])
    fig, axes = _figure(m, figsize=(8.5, 2.0 + 2.2 * m))
    colours = _follower_colours(N)
    for c in range(m):
        ax = axes[c, 0]
        for i in range(1, N + 1):
            ax.plot(t, x[:, i, c], color=colours[i - 1], lw=1.0, label=str(i))
        ax.plot(t, x[:, 0, c], color="black", lw=2.5, label="leader", zorder=3)
        ax.set_ylabel(f"${symbol}$" if m == 1 else f"${symbol}_{{\\cdot,{c + 1}}}$")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    _agent_legend(fig, axes[0, 0], N)
    fig.suptitle(_title(result, what))
    return save_png(fig, path, dpi)


def plot_positions(result: SimulationResult, path: str | os.PathLike, *,
                   dpi: float = DPI) -> Path:
    """Every agent's position components ``r_i(t)`` against time.

    The leader is drawn thick and black, the followers in colour; the legend reads
    ``"leader", "1", ..., "N"``.  For m > 1 there is one subplot per component.

    Parameters
    ----------
    result : SimulationResult
    path : str or path-like
        The PNG file to write.
    dpi : float, optional
        Resolution (default 100).

    Returns
    -------
    Path
        ``path``.
    """
    return _plot_states(result, path, result.r, "r", "Positions", dpi)


def plot_velocities(result: SimulationResult, path: str | os.PathLike, *,
                    dpi: float = DPI) -> Path:
    """Every agent's velocity components ``v_i(t)`` against time (as :func:`plot_positions`).

    Parameters
    ----------
    result : SimulationResult
    path : str or path-like
    dpi : float, optional

    Returns
    -------
    Path
    """
    return _plot_states(result, path, result.v, "v", "Velocities", dpi)


# ---------------------------------------------------------------------- errors
def plot_tracking_errors(result: SimulationResult, path: str | os.PathLike, *,
                         dpi: float = DPI) -> Path:
    """Tracking errors per follower on a log axis, as in the thesis's Figs 2.9, 2.11, 2.13.

    Top: ``||r_i - f_ir - r_0||``; bottom: ``||v_i - f_iv - v_0||`` (the two parts of
    ``e_i = x_i - f_i - x_0``, Definition 20 / (3.4)), for i = 1..N.

    Parameters
    ----------
    result : SimulationResult
    path : str or path-like
    dpi : float, optional

    Returns
    -------
    Path

    Notes
    -----
    Zeros are drawn at :data:`LOG_FLOOR`; NaN and inf as gaps.
    """
    N = result.N
    idx = _decimate(result.t.size)
    t = result.t[idx]
    with np.errstate(invalid="ignore", over="ignore"):
        er = _log_values(result.tracking_errors("position")[idx])
        ev = _log_values(result.tracking_errors("velocity")[idx])
    fig, axes = _figure(2, figsize=(8.5, 6.5))
    colours = _follower_colours(N)
    for ax, (err, level), label in ((axes[0, 0], er, r"$\|r_i - f_{ir} - r_0\|$"),
                                    (axes[1, 0], ev, r"$\|v_i - f_{iv} - v_0\|$")):
        for i in range(N):
            ax.plot(t, err[:, i], color=colours[i], lw=1.0, label=str(i + 1))
        _set_log(ax, err, level)
        ax.set_ylabel(label)
        ax.grid(True, which="major", alpha=0.3)
    axes[1, 0].set_xlabel("t [s]")
    _agent_legend(fig, axes[0, 0], N)
    fig.suptitle(_title(result, "Tracking errors"))
    return save_png(fig, path, dpi)


def plot_estimation_errors(result: SimulationResult, path: str | os.PathLike, *,
                           dpi: float = DPI) -> Path:
    """Observer errors ``||x̂_ij - x_j||`` per link on a log axis.

    Each link ``(i, j)`` is labelled ``"i←j"``; with more than 12 links the lines are thin and
    there is no legend.  A link is a gap while it is inactive (NaN under switching).

    Parameters
    ----------
    result : SimulationResult
    path : str or path-like
    dpi : float, optional

    Returns
    -------
    Path
    """
    links = list(result.links)
    idx = _decimate(result.t.size)
    t = result.t[idx]
    with np.errstate(invalid="ignore", over="ignore"):
        err, level = _log_values(result.estimation_errors()[idx])
    many = len(links) > _MAX_LEGEND_LINKS
    fig, axes = _figure(1, figsize=(8.5, 4.5), legend=not many)
    ax = axes[0, 0]
    # one colour per link with a legend, else one per receiver
    colours = _follower_colours(result.N if many else len(links))
    for k, link in enumerate(links):
        colour = (colours[link[0] - 1] if 1 <= link[0] <= result.N else "0.5") if many \
            else colours[k]
        ax.plot(t, err[:, k], color=colour, lw=0.6 if many else 1.2,
                alpha=0.7 if many else 1.0, label=_link_label(link))
    _set_log(ax, err, level)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\|\hat x_{ij} - x_j\|$")
    ax.grid(True, which="major", alpha=0.3)
    if links and not many:
        _side_legend(fig, *ax.get_legend_handles_labels(), title="link i←j")
    what = "Estimation errors" + (f" ({len(links)} links, coloured by receiver)" if many else "")
    fig.suptitle(_title(result, what))
    return save_png(fig, path, dpi)


# ---------------------------------------------------------------------- sampling
def plot_sampling_raster(result: SimulationResult, path: str | os.PathLike,
                         t_max: float | None = None, *, dpi: float = DPI) -> Path:
    """The sampling instants ``t_k^{i,j}`` of every link, as in the thesis's Figs 2.7, 3.3.

    One row per link (labelled ``"i←j"``, first link on top), a tick at each sampling instant
    in ``[0, t_max]``; leader links are red, self-measurements grey, neighbour links blue.
    Under switching, each interval of the switching signal is shaded in its mode's colour and
    labelled ``σ = mode``.

    Parameters
    ----------
    result : SimulationResult
    path : str or path-like
    t_max : float, optional
        The end of the window; default ``min(duration, 2 s)`` so that ticks stay visible.
    dpi : float, optional

    Returns
    -------
    Path

    Raises
    ------
    InputError
        If the result has no schedule or ``t_max`` is not a positive number (a ``ValueError``).
    """
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    schedule = result.schedule
    if schedule is None:
        raise InputError("plot_sampling_raster: the result has no sampling schedule")
    duration = float(result.t[-1]) if result.t.size else 0.0
    if t_max is None:
        t_max = min(duration, _RASTER_WINDOW) if duration > 0 else _RASTER_WINDOW
    t_max = float(t_max)
    if not math.isfinite(t_max) or t_max <= 0:
        raise InputError(f"plot_sampling_raster: t_max must be a finite number > 0, got {t_max}")
    links = list(result.links)
    L = len(links)
    segments, colours = [], []
    kind_colour = {"leader": "tab:red", "self": "0.35", "neighbour": "tab:blue"}
    for row, (i, j) in enumerate(links):
        if (i, j) not in schedule:
            continue
        times = np.asarray(schedule.times((i, j)), dtype=float)
        times = times[(times >= 0) & (times <= t_max)]
        kind = "leader" if j == 0 else "self" if j == i else "neighbour"
        seg = np.empty((times.size, 2, 2))
        seg[:, :, 0] = times[:, None]
        seg[:, 0, 1], seg[:, 1, 1] = row - 0.38, row + 0.38
        segments.append(seg)
        colours.extend([kind_colour[kind]] * times.size)
    fig, axes = _figure(1, figsize=(9.0, min(2.0 + 0.22 * L, 30.0)), legend=True, left=1.0)
    ax = axes[0, 0]
    if segments:
        # matplotlib's stub wants a sequence of segments; an (n, 2, 2) array is one
        ax.add_collection(LineCollection(np.concatenate(segments),  # type: ignore[arg-type]
                                         colors=colours,
                                         linewidths=0.9))
    switching = getattr(result, "switching", None)
    if switching is not None:
        _shade_switching(ax, switching, t_max)
    ax.set_xlim(0.0, t_max)
    ax.set_ylim(max(L, 1) - 0.5, -0.5)
    ax.set_yticks(range(L), [_link_label(link) for link in links],
                  fontsize="small" if L <= 30 else "x-small")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("link i←j")
    ax.grid(True, axis="x", alpha=0.3)
    handles = [Line2D([], [], color=c, lw=1.5, label=lab) for lab, c in
               (("j = 0 (leader)", kind_colour["leader"]), ("j = i (own)", kind_colour["self"]),
                ("j a neighbour", kind_colour["neighbour"]))]
    _side_legend(fig, handles, [h.get_label() for h in handles])
    fig.suptitle(_title(result, f"Sampling instants, t ≤ {t_max:.4g} s"))
    return save_png(fig, path, dpi)


def _shade_switching(ax, switching, t_max):
    """Shade the intervals ``[t_l, t_{l+1})`` of a switching signal up to ``t_max``."""
    from matplotlib import colormaps

    palette = colormaps["Pastel2"]
    times = [float(x) for x in switching.times]
    modes = [int(x) for x in switching.modes]
    transform = ax.get_xaxis_transform()
    for seg, mode in enumerate(modes):
        start = times[seg]
        end = min(times[seg + 1], t_max) if seg + 1 < len(times) else t_max
        if start >= t_max:
            break
        ax.axvspan(start, end, color=palette(mode % palette.N), alpha=0.45, zorder=0, lw=0)
        if seg > 0:
            ax.axvline(start, color="0.3", lw=0.8, ls="--", zorder=1)
        if end - start >= 0.04 * t_max:
            ax.text(0.5 * (start + end), 1.005, f"σ = {mode}", transform=transform,
                    ha="center", va="bottom", fontsize="x-small", clip_on=False)


# ---------------------------------------------------------------------- planar figures
def plot_plane(result: SimulationResult, path: str | os.PathLike, *,
               dpi: float = DPI) -> Path:
    """Trajectories in the plane (m = 2) and the final formation.

    Draws each follower's path (coloured, hollow circle at the start, filled circle at the
    end, numbered), the leader's path (black, stars), and the formation polygon: the followers'
    positions at the last instant where all positions are finite, joined in the order 1..N
    and closed.

    Parameters
    ----------
    result : SimulationResult
    path : str or path-like
    dpi : float, optional

    Returns
    -------
    Path

    Raises
    ------
    InputError
        If ``result.m != 2`` (a ``ValueError``).
    """
    _require_m2(result, "plot_plane")
    N = result.N
    r = _finite(result.r)
    from matplotlib.lines import Line2D

    idx = _decimate(result.t.size)
    rd = r[idx]
    fig, axes = _figure(1, figsize=(8.5, 6.5), sharex=False)
    ax = axes[0, 0]
    colours = _follower_colours(N)
    for i in range(1, N + 1):
        ax.plot(rd[:, i, 0], rd[:, i, 1], color=colours[i - 1], lw=1.0, label=str(i))
    ax.plot(rd[:, 0, 0], rd[:, 0, 1], color="black", lw=2.0, zorder=3)
    if r.shape[0]:
        start = r[0]
        ax.scatter(start[1:, 0], start[1:, 1], s=30, facecolors="none",
                   edgecolors=colours, zorder=4)
        ax.scatter(start[0, 0], start[0, 1], s=120, marker="*", facecolors="none",
                   edgecolors="black", zorder=4)
    k = _last_finite_row(result.r)
    what = "Trajectories in the plane"
    if k is not None:
        final = r[k]
        ring = np.vstack([final[1:], final[1:2]])
        ax.plot(ring[:, 0], ring[:, 1], color="0.3", lw=1.2, ls="--", zorder=4)
        ax.scatter(final[1:, 0], final[1:, 1], s=40, c=colours, zorder=5)
        ax.scatter(final[0, 0], final[0, 1], s=150, marker="*", c="black", zorder=5)
        if N <= _MAX_LEGEND_FOLLOWERS:
            for i in range(1, N + 1):
                ax.annotate(str(i), final[i], xytext=(4, 4), textcoords="offset points",
                            fontsize="x-small")
        what += f", final at t = {result.t[k]:.4g} s"
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$r_{\\cdot,1}$")
    ax.set_ylabel("$r_{\\cdot,2}$")
    ax.grid(True, alpha=0.3)
    grey = "0.4"
    markers = [
        Line2D([], [], color="black", lw=2.0, marker="*", ms=9, label="leader"),
        Line2D([], [], ls="none", marker="o", mfc="none", mec=grey, label="start"),
        Line2D([], [], ls="none", marker="o", color=grey, label="final"),
        Line2D([], [], color="0.3", ls="--", lw=1.2, label="formation"),
    ]
    handles, labels = ax.get_legend_handles_labels()
    if N > _MAX_LEGEND_FOLLOWERS:
        handles, labels = [], []
    _side_legend(fig, [*markers, *handles], [h.get_label() for h in markers] + labels,
                 title=None if handles else f"followers 1..{N}")
    fig.suptitle(_title(result, what))
    return save_png(fig, path, dpi)


def _pair_distances(r, include_leader):
    """Yield ``(a, b, d)`` agent by agent: the agents ``b > a`` and ``d[:, n] = ||r_a - r_b[n]||``.

    ``d`` has shape (K, len(b)), non-finite values as NaN; one agent at a time keeps the memory
    at O(K N) rather than O(K N²).
    """
    first = 0 if include_leader else 1
    n_agents = r.shape[1]
    for a in range(first, n_agents - 1):
        with np.errstate(invalid="ignore", over="ignore"):
            d = np.linalg.norm(r[:, a + 1:, :] - r[:, a:a + 1, :], axis=2)
        d[~np.isfinite(d)] = np.nan
        yield a, np.arange(a + 1, n_agents), d


def plot_distances(result: SimulationResult, path: str | os.PathLike, *,
                   include_leader: bool = True, dpi: float = DPI) -> tuple[float, float]:
    """Pairwise inter-agent distances ``||r_a - r_b||`` over time, with the minimum marked.

    Every pair of agents (followers and, by default, the leader) is a thin line —
    follower-follower pairs blue, leader-follower pairs orange — the minimum over pairs at
    each instant is black, and the overall minimum is marked in red and named.  With more than
    300 pairs only the band between the minimum and the maximum over pairs is drawn.

    Parameters
    ----------
    result : SimulationResult
        Any dimension m (the figure is written by :func:`write_all` only for m = 2).
    path : str or path-like
    include_leader : bool, optional
        Include the leader-follower pairs (default True).
    dpi : float, optional

    Returns
    -------
    (float, float)
        The minimum distance over all pairs and output instants, and the first instant at
        which it is reached (computed on the full, undecimated output); ``(nan, nan)`` when
        no distance is finite.
    """
    K = result.t.size
    idx = _decimate(K)
    t = result.t
    rows = np.arange(K)
    d_min = np.full(K, np.inf)
    d_max = np.full(K, -np.inf)
    pair_a = np.zeros(K, dtype=np.int64)
    pair_b = np.zeros(K, dtype=np.int64)
    columns = []  # (decimated distances, is a leader pair)
    n_agents = result.N + 1
    n_pairs = (n_agents - (0 if include_leader else 1)) * (n_agents - (1 if include_leader
                                                                        else 2)) // 2
    draw_pairs = n_pairs <= _MAX_PAIRS
    for a, partners, d in _pair_distances(np.asarray(result.r, dtype=float), include_leader):
        masked = np.where(np.isnan(d), np.inf, d)
        col = np.argmin(masked, axis=1)
        best = masked[rows, col]
        better = best < d_min
        d_min[better] = best[better]
        pair_a[better], pair_b[better] = a, partners[col[better]]
        d_max = np.fmax(d_max, np.max(np.where(np.isnan(d), -np.inf, d), axis=1))
        if draw_pairs:
            columns.append((d[idx], a == 0))
    finite = np.isfinite(d_min)
    if finite.any():
        k = int(np.argmin(d_min))
        overall = (float(d_min[k]), float(t[k]))
    else:
        k, overall = None, (math.nan, math.nan)
    d_min[~finite] = np.nan
    d_max[~np.isfinite(d_max)] = np.nan

    fig, axes = _figure(1, figsize=(8.5, 4.5), legend=False)
    ax = axes[0, 0]
    td = t[idx]
    if draw_pairs:
        for d, leader_pair in columns:
            ax.plot(td, d, color="tab:orange" if leader_pair else "tab:blue",
                    lw=0.5, alpha=0.45)
    else:
        ax.fill_between(td, d_min[idx], d_max[idx], color="tab:blue", alpha=0.2, lw=0,
                        label="range over pairs")
    ax.plot(td, d_min[idx], color="black", lw=1.5, label="minimum over pairs")
    if k is not None:
        who = ["leader", *map(str, range(1, result.N + 1))]
        ax.plot([overall[1]], [overall[0]], "o", color="tab:red", ms=7, zorder=5,
                label=f"min {overall[0]:.4g} ({who[pair_a[k]]}–{who[pair_b[k]]}) "
                      f"at t = {overall[1]:.4g} s")
    else:
        ax.text(0.5, 0.5, "no finite data", transform=ax.transAxes, ha="center", va="center",
                color="0.4")
    if draw_pairs and columns:
        from matplotlib.lines import Line2D

        extra = [Line2D([], [], color="tab:blue", lw=1, label="follower–follower")]
        if include_leader:
            extra.append(Line2D([], [], color="tab:orange", lw=1, label="leader–follower"))
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(handles=[*extra, *handles], fontsize="small", loc="upper right")
    else:
        ax.legend(fontsize="small", loc="upper right")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\|r_a - r_b\|$")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    fig.suptitle(_title(result, "Inter-agent distances"))
    save_png(fig, path, dpi)
    return overall


# ---------------------------------------------------------------------- all at once
def write_all(result: SimulationResult, out_dir: str | os.PathLike, prefix: str = "", *,
              dpi: float = DPI) -> list[Path]:
    """Write every applicable figure of ``result`` into ``out_dir`` (created if needed).

    The files are :data:`FILE_NAMES` with ``prefix`` prepended: positions, velocities,
    tracking errors, estimation errors, sampling raster (when the result has a schedule), and
    for planar agents (m = 2) the plane and the distances.

    Parameters
    ----------
    result : SimulationResult
    out_dir : str or path-like
    prefix : str, optional
        Prepended to every file name, e.g. ``"run1-"``.
    dpi : float, optional

    Returns
    -------
    list of Path
        The files written, in the order above.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def target(key):
        return out / f"{prefix}{FILE_NAMES[key]}"

    written = [
        plot_positions(result, target("positions"), dpi=dpi),
        plot_velocities(result, target("velocities"), dpi=dpi),
        plot_tracking_errors(result, target("tracking_errors"), dpi=dpi),
        plot_estimation_errors(result, target("estimation_errors"), dpi=dpi),
    ]
    if result.schedule is not None:
        written.append(plot_sampling_raster(result, target("sampling"), dpi=dpi))
    if result.m == 2:
        written.append(plot_plane(result, target("plane"), dpi=dpi))
        plot_distances(result, target("distances"), dpi=dpi)
        written.append(target("distances"))
    return written
