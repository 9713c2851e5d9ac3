"""Figures of a Chapter 4 robot run (:class:`sim_validate.robots.RobotResult`): the plane
with headings (Fig. 4.19), the formation errors (Fig. 4.20) and the inter-robot distances
(Fig. 4.29b)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .figures import canvas_figure, save_png

if TYPE_CHECKING:
    from ..robots import RobotResult

__all__ = ["plot_robot_plane", "plot_formation_errors", "plot_robot_distances",
           "write_robot_plots"]


def _figure(figsize):
    fig = canvas_figure(figsize)
    return fig, fig.add_subplot(1, 1, 1)


def _colours(N):
    from matplotlib import colormaps

    cmap = colormaps["tab10" if N <= 10 else "viridis"]
    return [cmap(k if N <= 10 else k / max(N - 1, 1)) for k in range(N)]


def _title(result, what):
    title = f"{what} — {result.scenario.name}"
    if result.diverged_at is not None:
        title += f" (diverged at t = {result.diverged_at:.4g} s)"
    return title


def plot_robot_plane(result: RobotResult, path: str | os.PathLike, *, arrows: int = 6,
                     dpi: float = 100) -> Path:
    """Trajectories in the plane with heading arrows at ``arrows`` instants, as Fig. 4.19.

    The leader is black, the followers coloured; arrows (unit length in the direction of
    ``φ``) are drawn at evenly spaced instants, and the final formation polygon is dashed.
    """
    fig, ax = _figure((7.5, 6.5))
    N = result.N
    colours = ["black", *_colours(N)]
    pos = result.positions
    for a in range(N + 1):
        ax.plot(pos[:, a, 0], pos[:, a, 1], color=colours[a], lw=2.0 if a == 0 else 1.0,
                label="leader" if a == 0 else f"robot {a}")
    if result.t.size:
        ks = np.unique(np.linspace(0, result.t.size - 1, max(arrows, 2)).round().astype(int))
        for a in range(N + 1):
            phi = result.headings[ks, a]
            ax.quiver(pos[ks, a, 0], pos[ks, a, 1], np.cos(phi), np.sin(phi), color=colours[a],
                      angles="xy", scale_units="xy", scale=1.5, width=0.004)
        final = pos[-1, 1:]
        ring = np.vstack([final, final[:1]])
        ax.plot(ring[:, 0], ring[:, 1], color="0.4", ls="--", lw=1.0, label="final formation")
        ax.scatter(pos[0, 1:, 0], pos[0, 1:, 1], s=30, facecolors="none", edgecolors=colours[1:])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    ax.set_title(_title(result, "Robot trajectories"), fontsize="medium")
    fig.tight_layout()
    return save_png(fig, path, dpi)


def plot_formation_errors(result: RobotResult, path: str | os.PathLike, *,
                          dpi: float = 100) -> Path:
    """The formation errors ``||r_i - f_i,r - r_0||`` against time (log axis), as Fig. 4.20."""
    fig, ax = _figure((8.0, 4.5))
    colours = _colours(result.N)
    floor = 1e-8
    for i in range(result.N):
        ax.plot(result.t, np.maximum(result.formation_errors[:, i], floor), color=colours[i],
                lw=1.0, label=f"robot {i + 1}")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\|r_i - f_{i,r} - r_0\|$ [m]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small", loc="upper right")
    ax.set_title(_title(result, "Formation errors"), fontsize="medium")
    fig.tight_layout()
    return save_png(fig, path, dpi)


def plot_robot_distances(result: RobotResult, path: str | os.PathLike, *,
                         dpi: float = 100) -> Path:
    """Inter-robot distances against time with ``2r`` and ``R`` marked, as Fig. 4.29b."""
    fig, ax = _figure((8.0, 4.5))
    who = ["0", *map(str, range(1, result.N + 1))]
    for c, (a, b) in enumerate(result.pairs):
        ax.plot(result.t, result.distances[:, c], lw=0.8, label=f"{who[a]}–{who[b]}")
    sc = result.scenario
    ax.axhline(2 * sc.r, color="tab:red", ls="--", lw=1.2, label=f"2r = {2 * sc.r:g} m")
    ax.axhline(sc.R, color="0.4", ls=":", lw=1.2, label=f"R = {sc.R:g} m")
    d_min, (a, b), t_min = result.min_distance()
    if math.isfinite(d_min):
        ax.plot([t_min], [d_min], "o", color="tab:red", ms=6,
                label=f"min {d_min:.3f} m ({who[a]}–{who[b]})")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\|r_a - r_b\|$ [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", loc="upper right", ncol=2)
    ax.set_title(_title(result, f"Inter-robot distances ({sc.collision})"), fontsize="medium")
    fig.tight_layout()
    return save_png(fig, path, dpi)


def write_robot_plots(result: RobotResult, out_dir: str | os.PathLike, prefix: str = "", *,
                      dpi: float = 100) -> list[Path]:
    """Write ``plane.png``, ``formation_errors.png`` and ``distances.png`` into ``out_dir``.

    Returns
    -------
    list of Path
        The files written (``prefix`` prepended to each name).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [plot_robot_plane(result, out / f"{prefix}plane.png", dpi=dpi),
            plot_formation_errors(result, out / f"{prefix}formation_errors.png", dpi=dpi),
            plot_robot_distances(result, out / f"{prefix}distances.png", dpi=dpi)]
