"""The robot runs of Chapter 4 as named :class:`~sim_validate.robots.RobotScenario` objects.

Data are those of the thesis (``shared/thesis-examples.md``, "Chapter 4 — robots"); where the
thesis is silent the choice is stated below and in each description.

Common choices
--------------
* Sampling: the thesis gives no bounds for the robots (Gazebo's odometry, thinned at random by
  extra ROS nodes, Figure 4.18); ``tau_m = 0.01 s``, ``tau_M = 0.1 s`` are used, with the
  random schedule of :func:`~sim_validate.schedule.random_schedule` (seed 0 unless given).
* Limits: ``v_max = 1 m/s`` ("limited to about 1 m/s"), ``ω_max = 2 rad/s`` (not given),
  PID gains ``(K_P, K_I, K_D) = (1.6, 0.3, 0.6)`` (§4.10, §4.11).
* Robots start at rest; the observers start from the first sample, ``r̂_ij(0) = r_j(0)``,
  ``v̂_ij(0) = 0``.
* Duration 60 s (the thesis's figures give no time axis that survived extraction; 60 s covers
  the transient of every run, see the tests).

Followers are numbered as in the thesis; the offsets below are listed in that order.

§4.7 — consensus along x (``thesis-sec-4.7``, ``thesis-sec-4.7-ramp``)
----------------------------------------------------------------------
Graph 0 → 1 → 2 (``thesis-sec-4.7``).  The thesis restricts the robots to the x axis "with some
fixed offset in their y-positions" and treats them as double integrators (4.1).  Here
``motion = "x-only"``: every robot keeps its y and a heading of 0, moves along x with the signed
speed ``v = sat(v_d,x)`` and ``ω = 0``, which is (4.1) while ``|v| < v_max``.  The lanes are
y = 0 (leader), 1 m and 2 m (follower 1, 2) — not given by the thesis — and the formation
offsets are the lane offsets ``f_i = (0, y_i - y_0)``, so that the formation error is the
x-consensus error.  The thesis gives no gains or initial positions for this experiment: the
§4.10 gains θ = 5, λ = 0.4, c̄ = 1 are used, the followers start at x = -1 m and -2 m, the
leader stands at x = 1 m (the "step" of Figure 4.12) or starts at x = 0 and moves at 0.1 m/s
(the "ramp" of Figure 4.13).

§4.10 — formation tracking (``thesis-sec-4.10-*``)
--------------------------------------------------
Graph 3 → 1 → 2 → 3, leader → 1 (``thesis-sec-4.10``), θ = 5, λ = 0.4, c̄ = 1.  Initial
positions (−3, 3), (−5, 0), (3, −3.5), headings 45°, −45°, 0°; leader at the origin, heading 0.
Triangle offsets ``(0, 3), (−3, −3), (3, −3)``; circle of radius 3 m, rate 0.1 rad/s, phases
``2π(i − 1)/3`` (velocity offsets of size 0.3 m/s).  Moving leader: 0.15 m/s at 20°.  No
collision avoidance.

§4.11 — formation with collision avoidance (``thesis-sec-4.11-*``)
------------------------------------------------------------------
Graph leader → 1, 1 → 2, 2 → 3, 2 → 4, 3 → 4 (``thesis-sec-4.11``: only "follower 4 receives
from 2 and 3" survives of Figure 4.28, the rest as in Figure 3.18), θ = 5, λ = 0.35, c̄ = 1,
R = 3 m, r = 0.5 m.  Initial positions (1, −5), (−5, 0), (3, 5), (−5, 6), headings 40°, −45°,
15°, −25°; leader at the origin.  Square offsets, followers 1..4:
``(4, 4), (4, −4), (−4, 4), (−4, −4)``; circle of radius 4 m, rate 0.1 rad/s, phases
``2π(i − 1)/4``.  Moving leader (``-moving``): 0.15 m/s at 30°.  Repulsion gated by the velocity
cone (Algorithm 3); each scenario has an ``-apf`` twin with plain APF repulsion for comparison.
The followers are also repelled by the leader (the ``j = 0`` term of (3.14)).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ScenarioError
from ..model import Gains
from ..signals import Formation
from .scenario import RobotScenario

__all__ = [
    "RobotScenarioSpec",
    "ROBOT_SCENARIOS",
    "robot_scenario_names",
    "load_robot_scenario",
    "describe_robot_scenario",
    "robot_scenario_text",
    "SEC_4_7_LANES",
    "SEC_4_10_POSITIONS",
    "SEC_4_10_HEADINGS_DEG",
    "TRIANGLE_OFFSETS",
    "SEC_4_11_POSITIONS",
    "SEC_4_11_HEADINGS_DEG",
    "SQUARE_OFFSETS",
    "TAU_m",
    "TAU_M",
    "DURATION",
]

#: Sampling bounds used for the robots (the thesis gives none).
TAU_m, TAU_M = 0.01, 0.1
#: Default simulated time (s).
DURATION = 60.0
#: §4.7: lanes y of the leader and followers 1, 2 (m; not given by the thesis).
SEC_4_7_LANES = (0.0, 1.0, 2.0)
#: §4.7: initial x of followers 1, 2 (m; not given by the thesis).
SEC_4_7_START_X = (-1.0, -2.0)
#: §4.10: initial positions of followers 1..3.
SEC_4_10_POSITIONS = ((-3.0, 3.0), (-5.0, 0.0), (3.0, -3.5))
#: §4.10: initial headings of followers 1..3 (degrees).
SEC_4_10_HEADINGS_DEG = (45.0, -45.0, 0.0)
#: §4.10.1: triangle offsets f_{i,r} of followers 1..3.
TRIANGLE_OFFSETS = ((0.0, 3.0), (-3.0, -3.0), (3.0, -3.0))
#: §4.11.2: initial positions of followers 1..4.
SEC_4_11_POSITIONS = ((1.0, -5.0), (-5.0, 0.0), (3.0, 5.0), (-5.0, 6.0))
#: §4.11.2: initial headings of followers 1..4 (degrees).
SEC_4_11_HEADINGS_DEG = (40.0, -45.0, 15.0, -25.0)
#: §4.11.2.1: square offsets f_{i,r} of followers 1..4.
SQUARE_OFFSETS = ((4.0, 4.0), (4.0, -4.0), (-4.0, 4.0), (-4.0, -4.0))


@dataclass(frozen=True)
class RobotScenarioSpec:
    """An embedded scenario: where it comes from, what it shows, how to build it."""

    name: str
    source: str
    description: str
    build: Callable[..., RobotScenario]


def _circle(radius, rate, n):
    return Formation.circular(radius, rate, 2.0 * np.pi * np.arange(n) / n)  # phases 2π(i-1)/n


def _builder(name, description, **fields):
    """A function ``build(**overrides)`` making the scenario, overrides taking precedence."""
    def build(**overrides):
        kwargs = {"tau_m": TAU_m, "tau_M": TAU_M, "duration": DURATION, "name": name,
                  "description": description, **fields}
        kwargs = {key: (value() if callable(value) else value) for key, value in kwargs.items()}
        return RobotScenario(**{**kwargs, **overrides})
    return build


def _sec_4_7(name, description, ramp):
    lanes = SEC_4_7_LANES
    offsets = [[0.0, lanes[1] - lanes[0]], [0.0, lanes[2] - lanes[0]]]
    start = [[SEC_4_7_START_X[0], lanes[1]], [SEC_4_7_START_X[1], lanes[2]]]
    leader = dict(leader_position=[0.0, lanes[0]], leader_speed=0.1) if ramp else dict(
        leader_position=[1.0, lanes[0]])
    return _builder(name, description, graph="thesis-sec-4.7", initial_positions=start,
                    initial_headings=[0.0, 0.0], gains=Gains(5.0, 0.4, 1.0),
                    formation=lambda: Formation.constant(offsets), motion="x-only", **leader)


def _sec_4_10(name, description, formation, moving):
    leader = dict(leader_speed=0.15, leader_heading=math.radians(20.0)) if moving else {}
    return _builder(name, description, graph="thesis-sec-4.10",
                    initial_positions=SEC_4_10_POSITIONS,
                    initial_headings=np.radians(SEC_4_10_HEADINGS_DEG),
                    gains=Gains(5.0, 0.4, 1.0), formation=formation, **leader)


def _sec_4_11(name, description, formation, moving, collision):
    leader = dict(leader_speed=0.15, leader_heading=math.radians(30.0)) if moving else {}
    return _builder(name, description, graph="thesis-sec-4.11",
                    initial_positions=SEC_4_11_POSITIONS,
                    initial_headings=np.radians(SEC_4_11_HEADINGS_DEG),
                    gains=Gains(5.0, 0.35, 1.0), formation=formation, collision=collision,
                    R=3.0, r=0.5, **leader)


def _registry():
    specs = [
        RobotScenarioSpec(
            "thesis-sec-4.7", "§4.7, Figure 4.12",
            "1-D consensus of two robots (0→1→2) on a stationary leader (step), motion along x",
            _sec_4_7("thesis-sec-4.7", "§4.7 consensus along x, step leader position", False)),
        RobotScenarioSpec(
            "thesis-sec-4.7-ramp", "§4.7, Figure 4.13",
            "1-D consensus of two robots on a leader moving along x at 0.1 m/s (ramp)",
            _sec_4_7("thesis-sec-4.7-ramp", "§4.7 consensus along x, ramp leader position",
                     True)),
    ]
    for shape, formation, figs in (
            ("triangle", lambda: Formation.constant(TRIANGLE_OFFSETS), ("4.19", "4.21")),
            ("circle", lambda: _circle(3.0, 0.1, 3), ("4.23", "4.25"))):
        for moving, fig in ((False, figs[0]), (True, figs[1])):
            name = f"thesis-sec-4.10-{shape}-{'moving' if moving else 'static'}"
            what = ("fixed triangle" if shape == "triangle" else
                    "rotating circle (3 m, 0.1 rad/s)")
            lead = "leader moving at 0.15 m/s, 20°" if moving else "stationary leader"
            desc = f"§4.10 formation of three robots: {what}, {lead}"
            specs.append(RobotScenarioSpec(name, f"§4.10, Figure {fig}", desc,
                                           _sec_4_10(name, desc, formation, moving)))
    for shape, formation, figs in (
            ("square", lambda: Formation.constant(SQUARE_OFFSETS), ("4.29", "4.31")),
            ("circle", lambda: _circle(4.0, 0.1, 4), ("4.33", "4.35"))):
        for moving, fig in ((False, figs[0]), (True, figs[1])):
            for collision in ("cone", "apf"):
                name = f"thesis-sec-4.11-{shape}" + ("-moving" if moving else "") + (
                    "-apf" if collision == "apf" else "")
                what = ("fixed square" if shape == "square" else
                        "rotating circle (4 m, 0.1 rad/s)")
                lead = "leader moving at 0.15 m/s, 30°" if moving else "stationary leader"
                how = ("velocity-cone-gated repulsion" if collision == "cone" else
                       "plain APF repulsion (comparison)")
                desc = f"§4.11 formation of four robots: {what}, {lead}, {how}"
                specs.append(RobotScenarioSpec(name, f"§4.11, Figure {fig}", desc,
                                               _sec_4_11(name, desc, formation, moving,
                                                         collision)))
    return {spec.name: spec for spec in specs}


#: The embedded scenarios by name.
ROBOT_SCENARIOS = _registry()


def robot_scenario_names() -> list[str]:
    """The names accepted by :func:`load_robot_scenario`, in the thesis's order.

    Examples
    --------
    >>> names = robot_scenario_names()
    >>> names[0], "thesis-sec-4.11-circle-moving-apf" in names, len(names)
    ('thesis-sec-4.7', True, 14)
    """
    return list(ROBOT_SCENARIOS)


def _spec(name):
    if not isinstance(name, str) or name not in ROBOT_SCENARIOS:
        raise ScenarioError(f"unknown robot scenario {name!r} (valid: "
                            f"{', '.join(ROBOT_SCENARIOS)})")
    return ROBOT_SCENARIOS[name]


def describe_robot_scenario(name: str) -> str:
    """A one-line description of scenario ``name`` with its source in the thesis."""
    spec = _spec(name)
    return f"{spec.description} ({spec.source})"


def load_robot_scenario(name: str, /, seed: int | None = None,
                        **overrides: Any) -> RobotScenario:
    """Build the embedded scenario ``name``.

    Parameters
    ----------
    name : str
        One of :func:`robot_scenario_names`.
    seed : int, optional
        Seed of the sampling schedule (default 0).
    **overrides
        Any other :class:`~sim_validate.robots.RobotScenario` field (``duration``,
        ``output_dt``, ``collision``, ``speed_law``...), validated as usual.

    Raises
    ------
    ScenarioError
        An unknown name (the message lists the valid ones) or an invalid override.

    Examples
    --------
    >>> sc = load_robot_scenario("thesis-sec-4.11-square", seed=3, duration=5.0)
    >>> sc.N, sc.collision, sc.seed, sc.R, sc.r
    (4, 'cone', 3, 3.0, 0.5)
    """
    spec = _spec(name)
    if seed is not None:
        overrides["seed"] = seed
    try:
        return spec.build(**overrides)
    except TypeError as exc:
        raise ScenarioError(f"robot scenario {name!r}: {exc}") from None


def robot_scenario_text(name: str) -> str:
    """A readable listing of embedded scenario ``name``: its source and every field.

    Examples
    --------
    >>> print(robot_scenario_text("thesis-sec-4.7").splitlines()[0])
    name: thesis-sec-4.7
    """
    import dataclasses

    spec = _spec(name)
    sc = spec.build()
    lines = [f"name: {spec.name}", f"source: {spec.source}", f"description: {spec.description}"]
    for f in dataclasses.fields(sc):
        if f.name in ("name", "description"):
            continue
        value = getattr(sc, f.name)
        if f.name == "graph":
            value = value.name
        elif f.name == "gains":
            value = value.as_dict()
        elif f.name == "formation":
            value = value.describe()
        elif isinstance(value, np.ndarray):
            value = value.tolist()
        elif isinstance(value, tuple):
            value = list(value)
        lines.append(f"{f.name}: {value}")
    return "\n".join(lines) + "\n"
