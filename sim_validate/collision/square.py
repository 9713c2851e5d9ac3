"""The square scenario of §3.3.3.1, read from its scenario file (the data's only source).

:data:`SQUARE_SCENARIO` names the embedded scenario that holds the data of §3.3.3.1 — graph,
gains, sampling bounds, initial states, square offsets and the radii ``R``, ``r``;
:func:`square_scenario` and the attributes ``THESIS_R``, ``THESIS_r``, ``SQUARE_INITIAL`` and
``SQUARE_OFFSETS`` of :mod:`sim_validate.collision` (:func:`square_data`) are read from it.
"""

import functools
from typing import Any

from synth.graph import parse_text

from ..inheritance import embedded_text
from ..scenario import Scenario, check_radii, parse_scenario
from ..signals import LeaderInput

__all__ = ["SQUARE_SCENARIO", "SQUARE_DATA", "square_data", "square_scenario"]

#: The embedded scenario that holds the data of §3.3.3.1 — graph, gains, sampling bounds,
#: initial states, square offsets and the radii ``R``, ``r`` — their only source.
SQUARE_SCENARIO = "thesis-fig-3.20-square-static"

#: The names of :func:`square_data`: ``THESIS_R``, ``THESIS_r``, the detection and safety
#: radii of §3.3.3 (m); ``SQUARE_INITIAL``, the initial states ``[x, y, vx, vy]`` of followers
#: 1..4; ``SQUARE_OFFSETS``, the square formation offsets f_{i,r} of §3.3.3.1.
SQUARE_DATA = ("THESIS_R", "THESIS_r", "SQUARE_INITIAL", "SQUARE_OFFSETS")


@functools.lru_cache(maxsize=1)
def _square_file():
    """The mapping in the scenario file of :data:`SQUARE_SCENARIO` (read once)."""
    return parse_text(embedded_text(SQUARE_SCENARIO), f"{SQUARE_SCENARIO}.yaml")


@functools.lru_cache(maxsize=1)
def _square_data():
    data = _square_file()
    R, r = check_radii(data["collision"]["R"], data["collision"]["r"])
    initial = data["initial"]
    return {"THESIS_R": R, "THESIS_r": r,
            "SQUARE_INITIAL": tuple(tuple(float(x) for x in (*ri, *vi))
                                    for ri, vi in zip(initial["r"], initial["v"])),
            "SQUARE_OFFSETS": tuple(tuple(float(x) for x in row)
                                    for row in data["formation"]["offsets"])}


def square_data(name: str) -> Any:
    """One of the §3.3.3.1 data of :data:`SQUARE_DATA`, from the file of
    :data:`SQUARE_SCENARIO` (read on first use).

    Examples
    --------
    >>> square_data("THESIS_R"), square_data("THESIS_r")
    (2.0, 0.25)
    >>> square_data("SQUARE_OFFSETS")[0]
    (6.0, 6.0)
    """
    return _square_data()[name]


def square_scenario(duration: float = 15.0, seed: int = 2, output_dt: float = 0.01,
                    leader_input: LeaderInput | None = None) -> Scenario:
    """The collision-avoidance scenario of §3.3.3.1: four followers forming a square.

    The data are those of the embedded scenario :data:`SQUARE_SCENARIO` (their only source):
    graph ``thesis-fig-3.18`` (0→1, 1→2, 2→3, 2→4, 3→4), θ = 10, λ = 0.6, c̄ = 1,
    τ_m = 0.01 s, τ_M = 0.2 s, m = 2, the initial states ``SQUARE_INITIAL``, the offsets
    ``SQUARE_OFFSETS`` (:func:`square_data`), the leader stationary at the origin (or driven by
    ``leader_input``).  The observers start from zero estimates (the thesis does not say).
    The scenario's ``collision`` section is dropped: the law is chosen when simulating.
    Simulate it with ``method="ode"`` and ``extra_acceleration=make_repulsion(THESIS_R,
    THESIS_r)`` for the control law (3.15), or with the default ``method="exact"`` for (3.7).

    Parameters
    ----------
    duration : float
        Simulated time (s); the thesis's figures run longer, the transient in which agents
        come close is over after about 10 s.
    seed : int
        Seed of the random sampling schedule.
    output_dt : float
        Output step (s).
    leader_input : LeaderInput, optional
        Default :meth:`LeaderInput.zero`; the second case of §3.3.3.1 is
        ``LeaderInput.constant([0.03, 0.02])``.

    Returns
    -------
    Scenario
    """
    sc = parse_scenario(_square_file(), source=f"scenario {SQUARE_SCENARIO}",
                        name=SQUARE_SCENARIO, seed=int(seed))
    return sc.with_changes(duration=float(duration), output_dt=float(output_dt),
                           leader_input=leader_input if leader_input is not None
                           else LeaderInput.zero(),
                           collision=None, name="thesis-sec-3.3.3-square",
                           description="Square formation with collision avoidance, §3.3.3.1",
                           thesis={})
