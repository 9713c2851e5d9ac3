"""A Chapter 4 robot run as data: :class:`RobotScenario`, validated on construction."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from synth import validation
from synth.exceptions import InputError
from synth.graph import Network

from ..collision import check_radii
from ..exceptions import ScenarioError
from ..model import Gains
from ..signals import Formation
from .settings import (
    A_MAX,
    COLLISION_MODES,
    HEADING_ESTIMATES,
    METHODS,
    MOTIONS,
    OBSERVER_INITS,
    OMEGA_MAX,
    PID_GAINS,
    SPEED_EPS,
    SPEED_LAWS,
    V_MAX,
)

__all__ = ["RobotScenario"]


def _number(value, name, kind="real"):
    helper = {"real": validation.real_number, "positive": validation.positive_number,
              "nonnegative": validation.nonnegative_number}[kind]
    try:
        return helper(value, name)
    except InputError as exc:
        raise ScenarioError(str(exc)) from None


def _array(value, shape, name):
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be numbers, got {value!r}") from None
    if arr.shape != shape:
        raise ScenarioError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _choice(value, valid, name):
    if not isinstance(value, str) or value not in valid:
        raise ScenarioError(f"unknown {name} {value!r} (valid: {', '.join(valid)})")
    return value


@dataclass(frozen=True, eq=False)
class RobotScenario:
    """A multi-robot run of Chapter 4: graph, gains, robots, formation, collision avoidance.

    Parameters
    ----------
    graph : synth.graph.Network or str
        The communication graph, or the name of an embedded example
        (:func:`synth.examples.load_example`), e.g. ``"thesis-sec-4.10"``.
    initial_positions : array_like, shape (N, 2)
        ``r_i(0)`` of followers 1..N (m).
    initial_headings : array_like, shape (N,)
        ``φ_i(0)`` (rad).
    gains : Gains
        θ, λ, c̄ of (3.5)–(3.7); default the §4.10 values θ = 5, λ = 0.4, c̄ = 1.
    pid : (float, float, float)
        ``(K_P, K_I, K_D)`` of the heading loop, default :data:`PID_GAINS` = (1.6, 0.3, 0.6);
        ``K_P > 0``, ``K_I, K_D >= 0``.
    tau_m, tau_M : float
        Sampling bounds (2.12), ``0 <= tau_m < tau_M``; the thesis gives none for the robots,
        default 0.01 s and 0.1 s.
    seed : int
        Seed of the random sampling schedule (:func:`~sim_validate.schedule.random_schedule`).
    leader_position : array_like, shape (2,)
        ``r_0(0)``.
    leader_speed : float
        ``v_0 >= 0`` (m/s), constant; 0 for a stationary leader.
    leader_heading : float
        ``φ_0`` (rad), constant.
    initial_speeds : array_like, shape (N,), optional
        ``v_i(0)`` with ``|v_i(0)| <= v_max`` (default 0: robots at rest); the robot moves
        along its heading, and ``v_d,i(0) = v_i(0) [cos φ_i(0), sin φ_i(0)]``.
    formation : Formation
        Offsets ``f_i`` (:class:`~sim_validate.signals.Formation`: ``none``, ``constant`` or
        ``circular``), planar.
    collision : {"none", "apf", "cone"}
        Repulsion (3.14): off, whenever a robot is within ``R`` (plain APF), or only when the
        velocity cone predicts a collision (Algorithm 3).
    R, r : float
        Detection radius and protection radius, ``R > 2r > 0`` (checked even when
        ``collision = "none"``, by :func:`~sim_validate.collision.check_radii`).
    leader_obstacle : bool
        Whether the followers are repelled by the leader too (the ``j = 0`` term of (3.14)).
    v_max, omega_max : float
        Limits ``|v| <= v_max`` (m/s), ``|ω| <= ω_max`` (rad/s).
    a_max : float
        Limit ``||u_i|| <= a_max`` (m/s²) of the desired acceleration, default :data:`A_MAX`;
        ``inf`` for none.
    motion : {"planar", "x-only"}
        ``"x-only"`` is §4.7: every robot keeps its y and a heading of 0, moves along x with
        the signed speed ``v = sat(v_d,x)`` and ``ω = 0``, so that it is the double integrator
        (4.1) ``ṙ_x = v``, ``v̇ = u_x`` while ``|v| < v_max``; ``u_y`` is set to zero.  Needs
        all headings (leader's included) equal to 0.
    heading_estimate : {"observer", "true"}
        Source of ``φ̂`` in the PID: the heading of the estimated velocity ``v̂_ii`` (§4.9) or
        the true heading.
    speed_law : {"norm", "projection"}
        See :func:`desired_speed`; default ``"projection"`` (see the module notes).
    clamp_desired_velocity : bool
        Anti-windup of ``v_d`` at ``||v_d|| = v_max`` (see the module notes).
    observer_init : {"sample", "zero"}
        ``r̂_ij(0) = r_j(0)`` (the first sample, at t = 0) and ``v̂_ij(0) = 0``, or all zero.
    duration, output_dt : float
        Simulated time and output step (s).
    method : {"rk4", "dop853"}
        Integration method of :func:`simulate_robots`.
    max_step : float
        Largest RK4 step (s).
    speed_eps : float
        The speed ``ε`` (m/s) of the Remark 44 regularisation (see the module notes).
    name, description : str

    Raises
    ------
    ScenarioError
        A one-line message naming the offending value: shapes, non-finite numbers, an unknown
        example or mode, ``R <= 2r`` or a radius ``<= 0``, ``tau_m >= tau_M``, an initial speed
        above ``v_max``, nonzero headings with ``motion = "x-only"``.
    """

    graph: Network | str
    initial_positions: ArrayLike
    initial_headings: ArrayLike
    gains: Gains = field(default_factory=lambda: Gains(5.0, 0.4, 1.0))
    pid: tuple = PID_GAINS
    tau_m: float = 0.01
    tau_M: float = 0.1
    seed: int = 0
    leader_position: ArrayLike = (0.0, 0.0)
    leader_speed: float = 0.0
    leader_heading: float = 0.0
    initial_speeds: ArrayLike | None = None
    formation: Formation = field(default_factory=Formation.none)
    collision: str = "none"
    R: float = 3.0
    r: float = 0.5
    leader_obstacle: bool = True
    v_max: float = V_MAX
    omega_max: float = OMEGA_MAX
    a_max: float = A_MAX
    motion: str = "planar"
    heading_estimate: str = "observer"
    speed_law: str = "projection"
    clamp_desired_velocity: bool = True
    observer_init: str = "sample"
    duration: float = 60.0
    output_dt: float = 0.1
    method: str = "rk4"
    max_step: float = 0.01
    speed_eps: float = SPEED_EPS
    name: str = "robots"
    description: str = ""

    def __post_init__(self) -> None:
        N = self._check_graph()
        self._put("initial_positions", _array(self.initial_positions, (N, 2),
                                              f"initial_positions ({N} followers)"))
        self._put("initial_headings", _array(self.initial_headings, (N,),
                                             f"initial_headings ({N} followers)"))
        self._check_controller()
        self._check_sampling()
        self._check_leader_and_limits()
        self._check_initial_speeds(N)
        self._check_formation_and_collision(N)
        self._check_options()
        self.formation.check_consistency(N, 2, self.duration)  # (3.3) for callables
        if self.motion == "x-only":
            self._check_x_only()

    def _put(self, name, value):
        object.__setattr__(self, name, value)

    def _check_graph(self):
        """Resolve an example name to its :class:`~synth.graph.Network`; the number N."""
        graph = self.graph
        if isinstance(graph, str):
            from synth.examples import load_example

            try:
                graph = load_example(graph)
            except InputError as exc:
                raise ScenarioError(f"graph: {exc}") from None
        elif not isinstance(graph, Network):
            raise ScenarioError(f"graph must be a synth.graph.Network or an example name, got "
                                f"{type(graph).__name__}")
        self._put("graph", graph)
        return graph.N

    def _check_controller(self):
        if not isinstance(self.gains, Gains):
            raise ScenarioError(f"gains must be a sim_validate.model.Gains, got {self.gains!r}")
        if not isinstance(self.pid, (tuple, list)) or len(self.pid) != 3:
            raise ScenarioError(f"pid must be (P, I, D), got {self.pid!r}")
        pid = (_number(self.pid[0], "PID gain P", "positive"),
               _number(self.pid[1], "PID gain I", "nonnegative"),
               _number(self.pid[2], "PID gain D", "nonnegative"))
        self._put("pid", pid)

    def _check_sampling(self):
        try:
            tau_m, tau_M = validation.sampling_bounds(self.tau_m, self.tau_M)
        except InputError as exc:
            raise ScenarioError(str(exc)) from None
        self._put("tau_m", tau_m)
        self._put("tau_M", tau_M)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (numbers.Integral,)) \
                or self.seed < 0:
            raise ScenarioError(f"seed must be an integer >= 0, got {self.seed!r}")
        self._put("seed", int(self.seed))

    def _check_leader_and_limits(self):
        put = self._put
        put("leader_position", _array(self.leader_position, (2,), "leader_position"))
        put("leader_speed", _number(self.leader_speed, "leader_speed", "nonnegative"))
        put("leader_heading", _number(self.leader_heading, "leader_heading"))
        put("v_max", _number(self.v_max, "v_max", "positive"))
        put("omega_max", _number(self.omega_max, "omega_max", "positive"))
        a_max = self.a_max
        if not (isinstance(a_max, (int, float, np.floating)) and not isinstance(a_max, bool)
                and a_max > 0 and not math.isnan(a_max)):
            raise ScenarioError(f"a_max must be a number > 0 (inf for no limit), got {a_max!r}")
        put("a_max", float(a_max))

    def _check_initial_speeds(self, N):
        speeds = np.zeros(N) if self.initial_speeds is None else _array(
            self.initial_speeds, (N,), f"initial_speeds ({N} followers)")
        too_fast = np.flatnonzero(np.abs(speeds) > self.v_max)
        if too_fast.size:
            i = int(too_fast[0])
            raise ScenarioError(f"initial speed of robot {i + 1} is {speeds[i]:g} m/s, above "
                                f"v_max = {self.v_max:g} m/s")
        self._put("initial_speeds", speeds)

    def _check_formation_and_collision(self, N):
        if not isinstance(self.formation, Formation):
            raise ScenarioError(f"formation must be a sim_validate.signals.Formation, got "
                                f"{type(self.formation).__name__}")
        self.formation.offsets(0.0, N, 2)  # raises ScenarioError on a shape mismatch
        _choice(self.collision, COLLISION_MODES, "collision mode")
        R, r = check_radii(self.R, self.r)
        self._put("R", R)
        self._put("r", r)
        self._put("leader_obstacle", bool(self.leader_obstacle))

    def _check_options(self):
        put = self._put
        _choice(self.motion, MOTIONS, "motion")
        _choice(self.heading_estimate, HEADING_ESTIMATES, "heading estimate")
        _choice(self.speed_law, SPEED_LAWS, "speed law")
        _choice(self.observer_init, OBSERVER_INITS, "observer init")
        if self.method not in METHODS:
            raise InputError(f"unknown method {self.method!r} (valid: {', '.join(METHODS)})")
        put("clamp_desired_velocity", bool(self.clamp_desired_velocity))
        put("duration", _number(self.duration, "duration", "positive"))
        put("output_dt", _number(self.output_dt, "output_dt", "positive"))
        put("max_step", _number(self.max_step, "max_step", "positive"))
        put("speed_eps", _number(self.speed_eps, "speed_eps", "positive"))

    def _check_x_only(self):
        bad = np.flatnonzero(self.initial_headings != 0)
        if bad.size:
            raise ScenarioError(f"motion 'x-only' needs heading 0, robot {int(bad[0]) + 1} "
                                f"has {self.initial_headings[bad[0]]:g} rad")
        if self.leader_heading != 0:
            raise ScenarioError(f"motion 'x-only' needs leader heading 0, got "
                                f"{self.leader_heading:g} rad")

    @property
    def N(self) -> int:
        """The number of follower robots."""
        return int(cast(Network, self.graph).N)  # a Network after __post_init__

    @property
    def leader_velocity(self) -> np.ndarray:
        """``v_0 [cos φ_0, sin φ_0]``."""
        return self.leader_speed * np.array([math.cos(self.leader_heading),
                                             math.sin(self.leader_heading)])

    def leader_state(self, t: ArrayLike) -> np.ndarray:
        """The leader's position ``r_0(t) = r_0(0) + v_0 t`` (shape (..., 2))."""
        t = np.asarray(t, dtype=float)
        return self.leader_position + t[..., None] * self.leader_velocity

    def replace(self, **changes: Any) -> RobotScenario:
        """A copy with some fields changed (validated again)."""
        import dataclasses

        return dataclasses.replace(self, **changes)
