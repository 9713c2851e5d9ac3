"""Collision avoidance by an artificial potential: (3.11)–(3.15) of §3.3.2–§3.3.3.

Agents are indexed ``0..N`` with the leader at index 0, as in the rest of :mod:`sim_validate`;
``r_ij = r_i - r_j`` is the true relative position of agents i and j and ``r`` the radius of
the safety disc around each agent (two agents touch at ``2r``; the thesis requires ``R > 2r``).

One module per concept:

* :mod:`~sim_validate.collision.potential_field` — the potential (3.11), its gradient
  (3.12)–(3.13), the repulsion (3.14) and the potential part of ``V2`` (Appendix D);
* :mod:`~sim_validate.collision.square` — the scenario of §3.3.3.1, read from its scenario
  file (the data's only source);
* :mod:`~sim_validate.collision.pairs` — the pairs of agents and the bounds on them;
* :mod:`~sim_validate.collision.loop` — the repulsive loop (3.15), exact where it is linear,
  DOP853 where a pair may be within ``R``
  (:func:`~sim_validate.collision.loop.run_loop`);
* :mod:`~sim_validate.collision.report` — the certified minimum distance
  (:func:`~sim_validate.collision.report.min_distance_report`) and the collision report of a
  simulation.

Every public name of these modules is importable from :mod:`sim_validate.collision`, and so
are ``THESIS_R``, ``THESIS_r`` (the detection and safety radii of §3.3.3, m),
``SQUARE_INITIAL`` (the initial states ``[x, y, vx, vy]`` of followers 1..4) and
``SQUARE_OFFSETS`` (the square formation offsets of §3.3.3.1), read from the scenario file of
:data:`~sim_validate.collision.square.SQUARE_SCENARIO` on first use
(:func:`~sim_validate.collision.square.square_data`).
"""

from typing import Any

from ..scenario import CollisionSettings, assumption_40_of, check_radii
from .loop import ATOL_FACTOR, BOOTSTRAP_DEPTH, RTOL, RepulsiveRun, run_loop
from .potential_field import (
    ExtraAcceleration,
    gradient,
    make_repulsion,
    pairwise_distances,
    potential,
    repulsion,
    total_potential,
)
from .report import (
    CERT_RTOL,
    MAX_CANDIDATES,
    MAX_DEPTH,
    attach_report,
    collision_report_exact,
    collision_report_samples,
    min_distance_report,
    simulate_repulsive,
)
from .square import SQUARE_DATA, SQUARE_SCENARIO, square_data, square_scenario

__all__ = ["check_radii", "potential", "gradient", "repulsion", "make_repulsion",
           "ExtraAcceleration", "pairwise_distances", "total_potential", "square_scenario",
           "square_data", "SQUARE_SCENARIO", "SQUARE_DATA",
           # read from SQUARE_SCENARIO on first use (module __getattr__)
           "THESIS_R", "THESIS_r", "SQUARE_INITIAL", "SQUARE_OFFSETS",  # noqa: F822
           "CollisionSettings", "assumption_40_of",
           "run_loop", "RepulsiveRun", "simulate_repulsive", "min_distance_report",
           "collision_report_exact", "collision_report_samples", "attach_report", "RTOL",
           "ATOL_FACTOR", "BOOTSTRAP_DEPTH", "CERT_RTOL", "MAX_DEPTH", "MAX_CANDIDATES"]


def __getattr__(name: str) -> Any:
    if name in SQUARE_DATA:
        return square_data(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
