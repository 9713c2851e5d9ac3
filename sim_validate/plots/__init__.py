"""Figures of the toolkit's results, saved as PNG (and SVG) files, without pyplot.

=====================  ===================================================================
module                 figures
=====================  ===================================================================
``simulation``         one simulation run: states, errors, sampling raster, plane, distances
``validation``         a validation campaign: decay-rate histogram and the slowest runs
``robots``             a Chapter 4 robot run: plane with headings, formation errors, distances
``figures``            what they share: a canvas of their own and the atomic PNG writer
=====================  ===================================================================

Every public name of the submodules is available here (``from sim_validate.plots import
write_all``).
"""

from .figures import DPI, canvas_figure, save_png
from .robots import plot_formation_errors, plot_robot_distances, plot_robot_plane, write_robot_plots
from .simulation import (
                     FILE_NAMES,
                     LOG_FLOOR,
                     MAX_POINTS,
                     plot_distances,
                     plot_estimation_errors,
                     plot_plane,
                     plot_positions,
                     plot_sampling_raster,
                     plot_tracking_errors,
                     plot_velocities,
                     write_all,
)
from .validation import plot_validation_summary

__all__ = ["DPI", "canvas_figure", "save_png", "plot_formation_errors", "plot_robot_distances",
           "plot_robot_plane", "write_robot_plots", "FILE_NAMES", "LOG_FLOOR", "MAX_POINTS",
           "plot_distances", "plot_estimation_errors", "plot_plane", "plot_positions",
           "plot_sampling_raster", "plot_tracking_errors", "plot_velocities", "write_all",
           "plot_validation_summary"]
