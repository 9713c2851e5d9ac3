"""Simulating robot runs: one, a batch of variants, and the collision modes compared with
their path deviations."""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np

from synth.exceptions import InputError

from ..collision import pairwise_distances
from ..exceptions import ScenarioError
from ..schedule import random_schedule
from .kinematics import _rk4, wrap_angle
from .loop import _Loop, _output_times
from .result import RobotResult
from .scenario import RobotScenario, _choice
from .settings import _DIVERGENCE_FACTOR, _DOP853_TOL, COLLISION_MODES

__all__ = ["simulate_robots", "simulate_robot_batch", "compare_collision_modes", "path_deviation",
           "extra_path_length"]


def simulate_robots(scenario: RobotScenario, baseline: RobotResult | None = None) -> RobotResult:
    """Simulate the unicycle fleet of ``scenario`` under the scheme of Figure 4.16.

    Parameters
    ----------
    scenario : RobotScenario
    baseline : RobotResult, optional
        A run on the same output grid (typically the same scenario with ``collision =
        "none"``); the result then carries ``path_deviation`` against it.

    Returns
    -------
    RobotResult
        A diverged run (non-finite states, or states beyond 1e8 times the scale of the
        problem) is returned up to the last output instant before the divergence, with
        ``diverged_at`` and the message ``"diverged at t = ..."``; divergence never raises.

    Raises
    ------
    ScenarioError
        If ``scenario`` is not a :class:`RobotScenario`.

    Notes
    -----
    The sampling schedule is :func:`~sim_validate.schedule.random_schedule` over the links
    of the graph (intervals uniform on (τ_m, τ_M), seeded by ``scenario.seed``).  The loop is
    integrated from breakpoint to breakpoint (the union of the sampling instants and the
    output instants): RK4 steps of at most ``max_step`` (``method="rk4"``) or
    ``solve_ivp(method="DOP853", rtol=1e-10)`` (``"dop853"``).  At a sampling instant the
    predictors of the sampled links restart from the true sampled position; at every
    breakpoint the Remark-44 memory of ``φ̂`` is updated.  See :func:`simulate_robot_batch`
    to run several variants of one scenario at once.

    Examples
    --------
    >>> from sim_validate.signals import Formation
    >>> sc = RobotScenario("thesis-sec-4.7", [[0.0, 0.5], [0.0, 1.0]], [0.0, 0.0],
    ...                    leader_position=[1.0, 0.0], motion="x-only",
    ...                    formation=Formation.constant([[0.0, 0.5], [0.0, 1.0]]),
    ...                    duration=2.0)
    >>> res = simulate_robots(sc)
    >>> bool(res.success and res.max_speed <= sc.v_max and res.formation_errors[-1, 0] < 1)
    True
    """
    result = simulate_robot_batch([scenario])[0]
    if baseline is not None:
        result.path_deviation = _cumulative_deviation(result, baseline)
    return result


def simulate_robot_batch(scenarios: Iterable[RobotScenario]) -> list[RobotResult]:
    """Simulate several scenarios that share one sampling schedule, in one vectorised loop.

    The scenarios must have the same graph and the same ``tau_m, tau_M, seed, duration,
    output_dt, method, max_step`` (hence the same sampling instants); everything else may
    differ — typically the collision mode (none / APF / cone), the leader or the formation.
    Each member is integrated exactly as by :func:`simulate_robots` (the rows of the state
    matrix do not interact); the batch only shares numpy's per-call overhead, so B runs cost
    far less than B times one run.  A member that diverges is frozen at its last good state
    and its result ends there; the others go on.

    Parameters
    ----------
    scenarios : sequence of RobotScenario

    Returns
    -------
    list of RobotResult
        One per scenario, in order; ``seconds`` is the batch's wall-clock time divided by B.

    Raises
    ------
    ScenarioError
        No scenario, an element that is not a :class:`RobotScenario`, or scenarios that do not
        share the graph or one of the fields above (the message names it).
    """
    scenarios = _checked_batch(scenarios)
    start_clock = time.perf_counter()
    loop = _Loop(scenarios)
    sc0 = scenarios[0]
    schedule, ev_link, breaks, starts, ends, is_output = _robot_events(loop, sc0)
    scale = np.array([max(1.0, float(np.abs(sc.initial_positions).max()),
                          float(np.abs(sc.leader_position).max()), sc.R,
                          sc.v_max * sc.duration) for sc in scenarios])
    limit = _DIVERGENCE_FACTOR * scale
    advance = _advancer(loop, sc0, float(scale.min()))
    Y = loop.initial_state()
    records = []
    diverged_at = [None] * loop.B
    approach = _Approach(loop, scenarios, Y)
    t_now = 0.0
    for b, tb in enumerate(breaks):
        tb = float(tb)
        if tb > t_now:
            t_prev = t_now
            Y = _freeze_diverged(loop, Y, advance(t_now, tb, Y), limit, tb, diverged_at)
            t_now = tb
            if not loop.alive.any():
                break
            approach.update(loop, tb, tb - t_prev, Y)
        if ends[b] > starts[b]:
            Y = loop.reset(tb, Y, ev_link[starts[b]:ends[b]])
            loop.update_hold(Y, ev_link[starts[b]:ends[b]])
        if is_output[b]:
            _, aux = loop.evaluate(tb, Y, full=True)
            records.append((tb, Y.copy(), aux, loop.alive.copy()))
    seconds = (time.perf_counter() - start_clock) / loop.B
    results = []
    for k, sc in enumerate(scenarios):
        result = _collect(sc, loop, k, [rec for rec in records if rec[3][k]], schedule,
                          diverged_at[k])
        result.seconds = seconds
        approach.store(result, loop, k)
        results.append(result)
    return results


def _checked_batch(scenarios: Iterable[RobotScenario]) -> list[RobotScenario]:
    """``scenarios`` as a list; an error when it is empty or holds a non-scenario."""
    scenarios = list(scenarios)
    if not scenarios:
        raise ScenarioError("no scenario to simulate")
    for sc in scenarios:
        if not isinstance(sc, RobotScenario):
            raise ScenarioError(f"expected a RobotScenario, got {type(sc).__name__}")
    return scenarios


class _Approach:
    """The closest approach of each member at the breakpoints, and its lower bound between
    them (:func:`_distance_lower_bound`)."""

    def __init__(self, loop, scenarios, Y):
        self.closest_d, self.closest_k = loop.closest(0.0, Y)
        self.closest_t = np.zeros(loop.B)
        self.V_pair, self.A_pair = loop.pair_motion_bounds(scenarios)
        self.d_prev = loop.distances(0.0, Y)
        self.lower = self.closest_d.copy()

    def update(self, loop, tb, dt, Y):
        """Take the distances at breakpoint ``tb``, ``dt`` after the previous one."""
        d_all = loop.distances(tb, Y)
        self.lower = np.where(loop.alive, np.minimum(
            self.lower, _distance_lower_bound(self.d_prev, d_all, dt, self.V_pair,
                                              self.A_pair)), self.lower)
        self.d_prev = d_all
        k = np.argmin(d_all, axis=1)
        d = d_all[np.arange(loop.B), k]
        closer = loop.alive & (d < self.closest_d)
        if closer.any():
            self.closest_d = np.where(closer, d, self.closest_d)
            self.closest_k = np.where(closer, k, self.closest_k)
            self.closest_t = np.where(closer, tb, self.closest_t)

    def store(self, result, loop, k):
        """Set member ``k``'s ``closest_approach`` and its lower bound on ``result``."""
        result.closest_approach = (float(self.closest_d[k]), loop.pairs[int(self.closest_k[k])],
                                   float(self.closest_t[k]))
        result.closest_approach_lower_bound = (float(self.lower[k]) if np.isfinite(self.lower[k])
                                               else None)


def _freeze_diverged(loop, Y, Y_new, limit, tb, diverged_at):
    """``Y_new``, where the members that diverged at ``tb`` (a non-finite state or one beyond
    ``limit``) are frozen at their last good state ``Y``, marked dead and their time
    recorded in ``diverged_at``."""
    bad = loop.alive & ~(np.isfinite(Y_new).all(axis=1) & (np.abs(Y_new).max(axis=1) <= limit))
    if bad.any():
        for k in np.flatnonzero(bad):
            diverged_at[k] = tb
        Y_new[bad] = Y[bad]  # frozen at the last good state
        loop.alive &= ~bad
    return Y_new


def _robot_events(loop, sc):
    """The batch's sampling schedule and the instants the integration stops at.

    Returns ``(schedule, ev_link, breaks, starts, ends, is_output)``: the link of each
    sample up to the duration, the sorted union of sampling and output instants, for each of
    those the range ``starts[b]:ends[b]`` of its samples, and whether it is an output instant.
    """
    schedule = random_schedule(loop.links, sc.tau_m, sc.tau_M, sc.duration, sc.seed)
    ev_t, ev_i, ev_j = schedule.events()
    keep = ev_t <= sc.duration
    ev_t = ev_t[keep]
    ev_link = np.array([loop.index[(int(i), int(j))] for i, j in zip(ev_i[keep], ev_j[keep])],
                       dtype=np.int64)
    t_out = _output_times(sc.duration, sc.output_dt)
    breaks = np.unique(np.r_[ev_t, t_out])
    starts = np.searchsorted(ev_t, breaks, side="left")
    ends = np.searchsorted(ev_t, breaks, side="right")
    is_output = np.zeros(breaks.size, dtype=bool)
    is_output[np.searchsorted(breaks, t_out)] = True
    return schedule, ev_link, breaks, starts, ends, is_output


def _advancer(loop, sc, scale):
    """``advance(t0, t1, Y)``: the batch's state integrated over ``[t0, t1]`` (no sample
    inside), with the scenario's method: DOP853 to :data:`_DOP853_TOL` (absolute tolerance
    relative to ``scale``; NaN on failure) or fixed-step RK4 of at most ``max_step``."""
    shape = (loop.B, loop.size)
    if sc.method == "dop853":
        from scipy.integrate import solve_ivp

        atol = _DOP853_TOL * scale

        def flat(t, y):
            return loop.evaluate(t, y.reshape(shape)).ravel()

        def advance(t0, t1, Y):
            with np.errstate(all="ignore"):
                sol = solve_ivp(flat, (t0, t1), Y.ravel(), method="DOP853", rtol=_DOP853_TOL,
                                atol=atol)
            if not sol.success:
                return np.full(shape, np.nan)
            return loop.project(sol.y[:, -1].reshape(shape).copy())
    else:
        def advance(t0, t1, Y):
            with np.errstate(all="ignore"):
                return _rk4(loop.evaluate, t0, t1, Y, sc.max_step, loop.project)
    return advance


def _distance_lower_bound(d0, d1, h, V, A):
    """A lower bound of ``min ||r_a(t) - r_b(t)||`` over ``[t0, t0 + h]`` per member, from the
    end distances ``d0, d1`` (B, P) and the bounds ``V, A`` of the relative speed and
    acceleration (B, P).

    ``g = ||r_ab||²`` has ``|g''| = |2 ||ṙ_ab||² + 2 r_ab · r̈_ab| <= 2 V² + 2 d_max A`` with
    ``d_max = (d0 + d1 + V h) / 2`` the largest distance the speed bound allows on the
    interval; at an interior minimum ``g'(t*) = 0``, so ``min(g(t0), g(t1)) <= g(t*) + G h²/8``
    (Taylor from the nearer end).  Returns ``sqrt(max(0, min(d0², d1²) - G h²/8))`` minimised
    over the pairs, shape (B,); ``nan`` for a member whose bounds are infinite (no bound).
    """
    with np.errstate(invalid="ignore"):
        G = 2.0 * V**2 + (d0 + d1 + V * h) * A
        g = np.minimum(d0, d1) ** 2 - G * h * h / 8.0
        bound = np.sqrt(np.maximum(g, 0.0))
    bound = np.where(np.isfinite(G), bound, np.nan)
    return np.min(bound, axis=1)


def _planar(z):
    """Complex array ``(..., n)`` as real ``(..., n, 2)``."""
    return np.stack([z.real, z.imag], axis=-1)


def _collect(sc, loop, member, records, schedule, diverged_at):
    """The :class:`RobotResult` of batch member ``member`` from the output records."""
    N, L, nc = loop.N, loop.L, loop.nc
    K = len(records)
    t = np.array([rec[0] for rec in records])
    ys = np.array([rec[1][member] for rec in records]).reshape(K, loop.size)
    aux = [rec[2] for rec in records]

    def stack(key, shape, dtype=float):
        return np.array([a[key][member] for a in aux], dtype=dtype).reshape((K,) + shape)

    c = np.ascontiguousarray(ys[:, :2 * nc]).view(np.complex128)
    pos = _planar(c[:, :N])
    r0 = _planar(stack("r0", (), complex))
    positions = np.concatenate([r0[:, None, :], pos], axis=1)
    real = ys[:, 2 * nc:]
    headings = np.empty((K, N + 1))
    headings[:, 0] = wrap_angle(sc.leader_heading)
    headings[:, 1:] = wrap_angle(real[:, :N])
    speeds = np.empty((K, N + 1))
    speeds[:, 0] = sc.leader_speed
    speeds[:, 1:] = stack("v", (N,))
    turn_rates = np.zeros((K, N + 1))
    turn_rates[:, 1:] = stack("omega", (N,))
    f_r = _planar(stack("f_r", (N,), complex))
    errors = np.linalg.norm(pos - f_r - r0[:, None, :], axis=2)
    distances, pairs = pairwise_distances(positions.reshape(K, N + 1, 2))
    if diverged_at is not None:
        message = f"diverged at t = {diverged_at:.6g} s"
    else:
        message = f"completed {sc.duration:g} s"
    return RobotResult(
        t=t, positions=positions, headings=headings, speeds=speeds, turn_rates=turn_rates,
        accelerations=_planar(stack("u", (N,), complex)),
        repulsion=_planar(stack("u_r", (N,), complex)),
        desired_velocities=_planar(c[:, N:2 * N]),
        desired_headings=wrap_angle(stack("phi_d", (N,))),
        heading_estimates=wrap_angle(stack("phi_hat", (N,))),
        heading_errors=stack("e_phi", (N,)), links=list(loop.links),
        r_hat=_planar(c[:, 2 * N:2 * N + L]), v_hat=_planar(c[:, 2 * N + L:2 * N + 2 * L]),
        formation_offsets=f_r, formation_errors=errors, distances=distances, pairs=pairs,
        path_lengths=real[:, 2 * N:].copy(), diverged_at=diverged_at, message=message,
        schedule=schedule, scenario=sc)


# ---------------------------------------------------------------------- path deviation
def _common_grid(result, baseline):
    K = min(result.t.size, baseline.t.size)
    if K == 0 or not np.allclose(result.t[:K], baseline.t[:K], rtol=0, atol=1e-9):
        raise InputError("the run and its baseline must share the output instants")
    return K


def _cumulative_deviation(result, baseline):
    K = _common_grid(result, baseline)
    gap = np.linalg.norm(result.positions[:K, 1:] - baseline.positions[:K, 1:], axis=2)
    dt = np.diff(result.t[:K])[:, None]
    out = np.zeros((result.t.size, result.N))
    out[1:K] = np.cumsum(0.5 * (gap[1:] + gap[:-1]) * dt, axis=0)
    out[K:] = np.nan
    return out


def path_deviation(result: RobotResult, baseline: RobotResult) -> np.ndarray:
    """The deviation caused by the repulsion: ``D_i = ∫_0^T ||r_i(t) - r_i^base(t)|| dt``.

    ``baseline`` is the same scenario without repulsion (same seed, hence the same sampling
    instants, same output grid); the integral is the trapezoidal rule on the output instants
    (with the default ``output_dt = 0.1`` s its error is far below the deviations measured).
    The total deviation of the fleet is ``D_i.sum()``.

    Parameters
    ----------
    result, baseline : RobotResult

    Returns
    -------
    ndarray, shape (N,)
        ``D_i`` in m·s for followers 1..N.

    Raises
    ------
    InputError
        When the two runs do not share their output instants (a ``ValueError``).
    """
    K = _common_grid(result, baseline)
    return _cumulative_deviation(result, baseline)[K - 1]


def extra_path_length(result: RobotResult, baseline: RobotResult) -> np.ndarray:
    """``L_i - L_i^base``: the extra distance travelled by each follower (m), shape (N,)."""
    K = _common_grid(result, baseline)
    return result.path_lengths[K - 1] - baseline.path_lengths[K - 1]


def compare_collision_modes(scenario: RobotScenario,
                            modes: tuple[str, ...] = ("apf", "cone")) -> dict:
    """Run ``scenario`` without repulsion and with each of ``modes``; measure the deviation.

    The runs share the sampling schedule (same seed) and are simulated as one batch
    (:func:`simulate_robot_batch`).

    Returns
    -------
    dict
        ``{"none": RobotResult, mode: RobotResult, ...}``; each repulsion run carries
        ``path_deviation`` against the ``"none"`` run (see :func:`path_deviation`).
    """
    chosen = [_choice(mode, COLLISION_MODES, "collision mode") for mode in modes]
    names = ["none", *dict.fromkeys(m for m in chosen if m != "none")]
    results = simulate_robot_batch([scenario.replace(collision=m) for m in names])
    runs = dict(zip(names, results))
    for mode in names[1:]:
        runs[mode].path_deviation = _cumulative_deviation(runs[mode], runs["none"])
    return runs
