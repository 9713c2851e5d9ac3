"""Simulate a scenario: build the sampling events, propagate exactly (or by ODE), assemble.

:func:`simulate` is the entry point.  The semantics are those of :mod:`sim_validate.model`;
``method="exact"`` uses :mod:`sim_validate.exact` (the default, valid whenever the loop is
linear), ``method="ode"`` the restarted ``solve_ivp`` integrator of
:mod:`sim_validate.reference`, which also accepts a nonlinear extra acceleration.  A scenario
with a ``collision`` section and the repulsion on (the nonlinear law (3.15)) is simulated by
:func:`sim_validate.collision.simulate_repulsive` (exact where linear, DOP853 where a pair may
be within R).
"""

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from synth.exceptions import InputError

from .exact import DIVERGENCE_FACTOR, _agent_flow, _link_flow, reconstruct, run_exact
from .exceptions import ScheduleError
from .model import LoopModel
from .result import SimulationResult
from .scenario import Scenario, problem_scale
from .schedule import Schedule, event_arrays, random_schedule, with_packet_loss
from .switching import SwitchingSignal

__all__ = ["simulate", "build_schedule", "output_times", "event_arrays"]


def output_times(duration: float, output_dt: float) -> NDArray[np.floating[Any]]:
    """The output instants ``0, dt, 2 dt, ... <= duration`` (the duration itself included)."""
    n = int(np.floor(duration / output_dt + 1e-9))
    t = np.arange(n + 1) * output_dt
    if duration - t[-1] > 1e-9 * output_dt:
        t = np.r_[t, duration]
    return t


def _active_periods(model, switching, duration):
    """For each link, the list of ``[start, end)`` periods during which it is active."""
    if switching is None:
        return {link: [(0.0, duration)] for link in model.links}
    times = [float(x) for x in switching.times] + [duration]
    modes = [int(x) for x in switching.modes]
    periods = {link: [] for link in model.links}
    for seg in range(len(modes)):
        start, end = times[seg], min(times[seg + 1], duration)
        if start >= duration:
            break
        for k, link in enumerate(model.links):
            if model.active[modes[seg], k]:
                spans = periods[link]
                if spans and abs(spans[-1][1] - start) == 0.0:
                    spans[-1] = (spans[-1][0], end)  # stays active across the switching
                else:
                    spans.append((start, end))
    return periods


def build_schedule(model: LoopModel, tau_m: float, tau_M: float, duration: float, seed: int,
                   switching: SwitchingSignal | None = None,
                   recorded: Schedule | None = None) -> Schedule:
    """The sampling instants of every link.

    Without switching: the recorded schedule (validated against the links and the bounds) or a
    random one (:func:`sim_validate.schedule.random_schedule`).  With switching, every active
    period of a link is sampled from its start (the first instant is the activation instant,
    see :mod:`sim_validate.model`): random schedules draw each period independently; a recorded
    schedule is restricted to the active periods and gets the activation instants added.
    """
    if switching is None:
        if recorded is not None:
            recorded.validate(model.links, tau_m, tau_M, duration=duration)
            return recorded.restricted(duration)
        return random_schedule(model.links, tau_m, tau_M, duration, seed).restricted(duration)
    periods = _active_periods(model, switching, duration)
    rng = np.random.default_rng(seed)
    instants = {}
    for link in model.links:
        parts = []
        for a, b in periods[link]:
            if recorded is not None and link in recorded.links:
                times = recorded.times(link)
                inside = times[(times > a) & (times < b)]
                seq = np.r_[a, inside]
                gaps = np.diff(np.r_[seq, b])
                if np.any(np.diff(seq) <= tau_m) or np.any(gaps[:-1] >= tau_M) or (
                        b < duration and gaps[-1] >= tau_M) or (b >= duration and
                                                                gaps[-1] >= tau_M):
                    bad = float(seq[np.argmax(np.r_[np.diff(seq) <= tau_m, False]
                                              | (gaps >= tau_M))])
                    raise ScheduleError(f"link {link}: recorded samples in the active period "
                                        f"[{a:g}, {b:g}) violate ({tau_m:g}, {tau_M:g}) near "
                                        f"t = {bad:g}")
                parts.append(seq)
            elif recorded is not None:
                raise ScheduleError(f"missing link {link} in the recorded schedule")
            else:
                span = random_schedule([link], tau_m, tau_M, b - a, rng).times(link)
                parts.append(a + span[a + span < b] if b < duration else a + span)
        instants[link] = np.concatenate(parts) if parts else np.zeros(0)
    return Schedule(instants, horizon=duration).restricted(duration)


def _segments(model, switching, times, duration):
    if switching is None:
        return [(0.0, 0, 0, times.size)]
    starts = [float(x) for x in switching.times if x < duration]
    modes = [int(x) for x in switching.modes[:len(starts)]]
    bounds = np.searchsorted(times, starts, side="left").tolist() + [times.size]
    return [(starts[k], modes[k], bounds[k], bounds[k + 1]) for k in range(len(starts))]


def simulate(scenario: Scenario, method: str = "exact",
             extra_acceleration: Callable[[float, NDArray[np.float64], NDArray[np.float64]],
                                          ArrayLike] | None = None,
             times: ArrayLike | None = None) -> SimulationResult:
    """Simulate ``scenario`` and return a :class:`~sim_validate.result.SimulationResult`.

    Parameters
    ----------
    scenario : Scenario
        See :mod:`sim_validate.scenario`.
    method : {"exact", "ode"}
        ``"exact"`` (default) propagates the linear loop exactly; ``"ode"`` integrates it with
        ``solve_ivp`` restarted at every event (and is required for ``extra_acceleration``).
    extra_acceleration : callable, optional
        ``extra(t, r, v) -> (N, m)`` added to every follower's input (nonlinear extensions such
        as collision avoidance); ``r, v`` have shape (N + 1, m), index 0 the leader.
    times : array_like, optional
        Output instants to use instead of the multiples of ``output_dt`` (sorted, within
        ``[0, duration]``).

    Divergence (non-finite states or states beyond ``1e10`` times the scale of the problem)
    stops the run; the result then reports ``diverged_at`` and holds the trajectory up to it.

    A scenario with a ``collision`` section and ``repulsion: true`` is the nonlinear loop
    (3.15): ``method="exact"`` then runs :func:`sim_validate.collision.simulate_repulsive`
    (exact where no pair can be within R, DOP853 elsewhere; ``result.method`` is
    ``"exact+dop853"``) and ``method="ode"`` the reference integrator with the repulsion.
    Every scenario with a ``collision`` section gets the inter-agent distance report
    (``min_distance``, ``min_distance_pair``, ``min_distance_time``,
    ``min_distance_lower_bound``, and ``extra["collision"]``) in ``result.extra``.
    """
    if method not in ("exact", "ode"):
        raise InputError(f"unknown method {method!r} (valid: exact, ode)")
    if extra_acceleration is not None and method == "exact":
        raise InputError("a nonlinear extra acceleration needs method='ode'")
    start_clock = time.perf_counter()
    requested = times
    sc = scenario
    model = LoopModel(sc.networks, sc.gains)
    schedule = build_schedule(model, sc.tau_m, sc.tau_M, sc.duration, sc.seed, sc.switching,
                              sc.schedule)
    violations: list[Any] = []
    if sc.packet_loss > 0:
        schedule, violations = with_packet_loss(schedule, sc.packet_loss, sc.seed, sc.tau_M)
    times, links = event_arrays(model, schedule)
    t_out = _output_instants(sc, requested)
    collision = getattr(sc, "collision", None)
    result = _propagate(sc, model, schedule, times, links, t_out, method, extra_acceleration)
    if collision is not None and "collision" not in result.extra:
        _collision_report(result, sc, model, schedule, method)
    result.schedule = schedule
    result.packet_loss_violations = violations
    result.scenario = sc
    result.model = model
    result.switching = sc.switching
    result.seconds = time.perf_counter() - start_clock
    return result


def _output_instants(sc, requested):
    """The output instants: multiples of ``output_dt``, or the ``times`` asked for."""
    if requested is None:
        return output_times(sc.duration, sc.output_dt)
    t_out = np.asarray(requested, dtype=float)
    if t_out.ndim != 1 or t_out.size == 0 or np.any(np.diff(t_out) < 0) or \
            t_out[0] < 0 or t_out[-1] > sc.duration:
        raise InputError("times must be a sorted, non-empty array within [0, duration]")
    return t_out


def _propagate(sc, model, schedule, times, links, t_out, method, extra_acceleration):
    """The run of ``simulate``: the reference integrator (``"ode"``), the repulsive loop
    (3.15) of a collision section with ``repulsion: true``, or the exact propagation."""
    collision = getattr(sc, "collision", None)
    repulsive = collision is not None and collision.repulsion
    if method == "ode":
        from .reference import simulate_reference

        extra = extra_acceleration
        if repulsive:  # (3.15): the repulsion (3.14) on top of any user extra
            from .collision import make_repulsion

            extra = _combined(make_repulsion(collision.R, collision.r), extra_acceleration)
        return simulate_reference(sc, model, schedule, t_out, extra)
    if repulsive:
        from .collision import simulate_repulsive

        return simulate_repulsive(sc, model, schedule, t_out)
    return _simulate_exact(sc, model, times, links, t_out)


def _collision_report(result, sc, model, schedule, method):
    """The inter-agent distance report of a scenario with a collision section."""
    from .collision import collision_report_exact, collision_report_samples

    if method == "ode":
        collision_report_samples(result, sc)
    else:
        collision_report_exact(result, sc, model, schedule)


def _combined(first, second):
    """``extra(t, r, v)`` adding two extra accelerations (``second`` may be None)."""
    if second is None:
        return first
    return lambda t, r, v: np.asarray(first(t, r, v)) + np.asarray(second(t, r, v))


def _simulate_exact(sc, model, times, links, t_out):
    N, m, L = sc.N, sc.m, model.n_links
    sc.leader_input.prepare(sc.duration, sc.leader_r0, sc.leader_v0)
    leader_r_events, _ = sc.leader_input.trajectory(times, sc.leader_r0, sc.leader_v0)
    segments = _segments(model, sc.switching, times, sc.duration)
    switch_times = np.array([s[0] for s in segments])
    leader_sw_r, leader_sw_v = sc.leader_input.trajectory(switch_times, sc.leader_r0,
                                                          sc.leader_v0)
    fr0, fv0 = sc.formation.offsets(0.0, N, m)
    agent0_r = sc.r_init - fr0
    agent0_v = sc.v_init - fv0
    senders = model.senders
    f_sender_r = np.zeros((L, m))
    f_sender_v = np.zeros((L, m))
    followers = senders > 0
    f_sender_r[followers] = fr0[senders[followers] - 1]
    f_sender_v[followers] = fv0[senders[followers] - 1]
    link0_r = sc.rhat_init - f_sender_r
    link0_v = sc.vhat_init - f_sender_v
    limit = DIVERGENCE_FACTOR * problem_scale(sc)
    logs = []
    diverged_at = None
    for c in range(m):
        log = run_exact(model, times, links, segments, leader_r_events[:, c],
                        np.stack([agent0_r[:, c], agent0_v[:, c]], axis=1),
                        np.stack([link0_r[:, c], link0_v[:, c]], axis=1), limit,
                        leader_switch=list(zip(leader_sw_r[:, c], leader_sw_v[:, c])))
        logs.append(log)
        if log.diverged_at is not None:
            diverged_at = log.diverged_at if diverged_at is None else min(diverged_at,
                                                                            log.diverged_at)
    if diverged_at is not None:
        t_out = t_out[t_out <= diverged_at]
        if t_out.size == 0:
            t_out = np.zeros(1)
    K = t_out.size
    theta = sc.gains.theta
    flow_agent = _agent_flow_for(sc.gains)
    r = np.empty((K, N + 1, m))
    v = np.empty((K, N + 1, m))
    r_hat = np.empty((K, L, m))
    v_hat = np.empty((K, L, m))
    pred = np.empty((K, L, m))
    for c, log in enumerate(logs):
        for i in range(N):
            st = reconstruct(t_out, log.agent_t[i], log.agent_state[i], flow_agent)
            r[:, i + 1, c] = st[:, 0]
            v[:, i + 1, c] = st[:, 1]
        for k in range(L):
            st = reconstruct(t_out, log.link_t[k], log.link_state[k],
                             lambda s0, s: _link_flow(s0, s, theta))
            r_hat[:, k, c] = st[:, 0]
            v_hat[:, k, c] = st[:, 1]
            pred[:, k, c] = st[:, 2]
    fr, fv = sc.formation.offsets_many(t_out, N, m)
    r[:, 1:, :] += fr
    v[:, 1:, :] += fv
    lr, lv = sc.leader_input.trajectory(t_out, sc.leader_r0, sc.leader_v0)
    r[:, 0, :] = lr
    v[:, 0, :] = lv
    # estimates back to original coordinates: x̂_ij = x̂'_ij + f_j
    r_hat[:, followers, :] += fr[:, senders[followers] - 1, :]
    v_hat[:, followers, :] += fv[:, senders[followers] - 1, :]
    if sc.switching is not None:
        modes = sc.switching.mode_at(t_out)
        inactive = ~model.active[modes]
        r_hat[inactive] = np.nan
        v_hat[inactive] = np.nan
        pred[inactive] = np.nan
    u0 = sc.leader_input.values(t_out, m)
    return SimulationResult(t_out, r, v, list(model.links), r_hat, v_hat, pred, fr, fv, u0,
                            None, diverged_at, "exact")


def _agent_flow_for(gains):
    theta, lam, cbar = float(gains.theta), float(gains.lam), float(gains.cbar)
    return lambda state, s: _agent_flow(state, s, theta, lam, cbar)
