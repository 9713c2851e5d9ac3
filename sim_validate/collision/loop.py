"""The repulsive loop (3.15), fast: exact where it is linear, DOP853 where it is not.

The repulsion makes the loop nonlinear, but only in the followers' accelerations: between two
sampling events the observers, and hence the formation law (3.7), evolve in closed form
whatever the followers do (see :mod:`sim_validate.exact`).  :func:`run_loop` therefore
propagates every inter-event interval exactly when no pair can come within ``R`` before the
next event (a bound from the current distances, relative speeds and a bound on the
accelerations, :meth:`~sim_validate.collision.pairs._Pairs.safe`), and otherwise integrates with
DOP853 only the deviation ``δ`` of the followers from the exact linear flow (``δ̈_i = u_i^r``,
``δ = δ̇ = 0`` at the interval start), the linear part staying in closed form
(:func:`sim_validate.exact.flow_coefficients`).  For the §3.3.3 square (60 s, about 5100
intervals) about 140 intervals need the integrator; the run takes about 2 s, against about
28 s for the reference path (:mod:`sim_validate.reference`), and agrees with it to about 3e-9
of the problem scale — the reference's own error: with its tolerances tightened to 1e-13 the
two agree to 4e-11 (``benchmarks/bench_collision.py``).

Every stretch of the run (an exact interval or an integrator step) is logged as a piece with
the states at both ends and a certified bound on each agent's acceleration over it — from the
closed form where the loop is linear, from a bootstrap on the repulsion (3.12) where it is not
(:meth:`~sim_validate.collision.pairs._Pairs.accel_bound`) — for the minimum-distance
certificate of :mod:`sim_validate.collision.report`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import DOP853

from ..exact import DIVERGENCE_FACTOR, flow_coefficients
from ..exceptions import DivergenceError
from ..model import LoopModel
from ..scenario import Scenario, problem_scale
from ..schedule import Schedule, event_arrays
from .pairs import _Pairs

__all__ = ["run_loop", "RepulsiveRun", "RTOL", "ATOL_FACTOR", "BOOTSTRAP_DEPTH"]

#: Relative tolerance of the DOP853 integration over the intervals where a pair may be within R.
RTOL = 1e-10
#: Absolute tolerance of that integration, relative to the scale of the problem (the integrated
#: quantity is the deviation from the exact linear flow, which starts at 0 on every interval).
ATOL_FACTOR = 1e-12
#: An integrator step is split at most this many times for the acceleration bootstrap.
BOOTSTRAP_DEPTH = 8


def _formation_fn(formation, N, m):
    """``(f(t) -> (f_r, f_v), sup ||ḟ_{i,v}||)``; the bound is None for callables."""
    if formation.kind in ("none", "constant"):
        fr = formation.offsets(0.0, N, m)[0]
        zero = np.zeros((N, m))
        return (lambda t: (fr, zero)), 0.0
    if formation.kind == "circular":
        formation.offsets(0.0, N, m)  # shape checks
        p = formation.params
        radius, rate, phases = p["radius"], p["rate"], p["phases"]

        def offsets(t):
            phi = rate * t + phases
            c, s = np.cos(phi), np.sin(phi)
            return radius * np.column_stack((c, s)), (radius * rate) * np.column_stack((-s, c))

        return offsets, radius * rate * rate  # ||ḟ_{i,v}|| = R ω²
    return (lambda t: formation.offsets(t, N, m)), None


def _leader_fn(leader_input, r0, v0, m):
    """``t -> (r_0(t), v_0(t))`` in closed form (the leader of (2.10))."""
    if leader_input.kind == "zero":
        return lambda t: (r0 + v0 * t, v0)
    if leader_input.kind == "constant":
        acc = np.asarray(leader_input(0.0, m), dtype=float)
        return lambda t: (r0 + v0 * t + (0.5 * t * t) * acc, v0 + t * acc)
    return lambda t: leader_input.trajectory(t, r0, v0)


class _Piece:
    """A stretch ``[t0, t1]`` of one inter-event interval with one acceleration bound."""

    __slots__ = ("t0", "t1", "interval", "dense", "A")

    def __init__(self, t0, t1, interval, dense, A):
        self.t0, self.t1, self.interval, self.dense, self.A = t0, t1, interval, dense, A


class RepulsiveRun:
    """The record of one run of :func:`run_loop`: intervals, pieces and diagnostics.

    Attributes
    ----------
    interval_t : ndarray, shape (n,)
        Start of every inter-event interval (the state is logged right after the resets).
    agent_state : ndarray, shape (n, 5, N, m)
        ``[r', v', R, V, P]`` of every follower (formation coordinates) at the interval starts.
    link_state : ndarray, shape (n, 3, L, m)
        ``[r̂', v̂', p]`` of every link at the interval starts.
    integrated : ndarray of bool, shape (n,)
        Intervals integrated numerically (some pair may have been within R).
    pieces : list
        Consecutive stretches covering ``[0, end]`` (one per exact interval, one or more per
        integrator step).
    pos, vel : ndarray, shape (n_pieces + 1, N + 1, m)
        True positions and velocities (leader first) at the piece boundaries.
    A : ndarray, shape (n_pieces, N + 1)
        A bound on every agent's acceleration over each piece.
    diverged_at : float or None
    end : float
        The last instant propagated (the duration, or the divergence).
    stats : dict
        Interval, step and right-hand-side counts.
    """

    interval_t: NDArray[np.float64]
    agent_state: NDArray[np.float64]
    link_state: NDArray[np.float64]
    integrated: NDArray[np.bool_]
    pieces: list[_Piece]
    pos: NDArray[np.float64]
    vel: NDArray[np.float64]
    A: NDArray[np.float64]
    diverged_at: float | None
    end: float
    stats: dict[str, Any]
    N: int
    m: int
    Nm: int
    theta: float
    a_gain: float
    b_gain: float
    pairs: _Pairs
    formation_fn: Any
    leader_fn: Any
    model: LoopModel
    scale: float
    certifiable: bool

    def __init__(self, **kw: Any) -> None:
        self.__dict__.update(kw)

    # ------------------------------------------------------------------ evaluation
    def state(self, piece: _Piece, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """True positions and velocities ``(N + 1, m)`` (leader first) at ``t`` in ``piece``."""
        k = piece.interval
        s = t - self.interval_t[k]
        C, _ = flow_coefficients(s, self.theta, self.a_gain, self.b_gain)
        S = self.agent_state[k]  # (5, N, m)
        lin = np.einsum("qc,cnm->qnm", C, S)
        rp, vp = lin[0], lin[1]
        if piece.dense is not None:
            delta = piece.dense(s)
            rp = rp + delta[:self.Nm].reshape(self.N, self.m)
            vp = vp + delta[self.Nm:].reshape(self.N, self.m)
        fr, fv = self.formation_fn(t)
        lr, lv = self.leader_fn(t)
        return np.vstack([lr[None], rp + fr]), np.vstack([lv[None], vp + fv])


class _Loop:
    """The fixed data of one run of :func:`run_loop`: sizes, gains, the formation and leader
    in closed form, the pairs, the breaks (events and switching instants) and the bounds."""

    def __init__(self, sc, model, schedule, R, r):
        N, m, L = sc.N, sc.m, model.n_links
        self.N, self.m, self.Nm = N, m, N * m
        g = sc.gains
        theta, lam, cbar = float(g.theta), float(g.lam), float(g.cbar)
        self.theta, self.th2 = theta, theta * theta
        self.a_gain, self.b_gain = cbar * lam * lam, 2.0 * cbar * lam
        self.model, self.send = model, model.senders
        self.W_modes = np.zeros((model.n_modes, N, L))
        for p in range(model.n_modes):
            self.W_modes[p, model.receivers - 1, np.arange(L)] = model.weights[p]
        self.formation_fn, f_acc = _formation_fn(sc.formation, N, m)
        self.certifiable = f_acc is not None
        self.f_bound = np.inf if f_acc is None else f_acc
        sc.leader_input.prepare(sc.duration, sc.leader_r0, sc.leader_v0)
        self.leader_fn = _leader_fn(sc.leader_input, sc.leader_r0, sc.leader_v0, m)
        self.delta0 = float(sc.leader_input.delta0)
        self.pairs = _Pairs(N + 1, R, r)
        self.repelled = np.r_[False, np.ones(N, dtype=bool)]
        times, self.links = event_arrays(model, schedule)
        self.switch_t = [] if sc.switching is None else [float(x) for x in sc.switching.times[1:]
                                                         if x < sc.duration]
        self.switch_modes = [] if sc.switching is None else [int(x) for x in
                                                             sc.switching.modes[1:]]
        self.mode0 = 0 if sc.switching is None else int(sc.switching.modes[0])
        self.breaks = np.unique(np.r_[times, self.switch_t, sc.duration]).tolist()
        self.first = np.searchsorted(times, self.breaks, side="left").tolist()
        self.last = np.searchsorted(times, self.breaks, side="right").tolist()
        self.scale = problem_scale(sc)
        self.atol = ATOL_FACTOR * self.scale
        self.limit = DIVERGENCE_FACTOR * self.scale
        self.c_R = cbar * lam * lam
        self.c_V = 2 * cbar * lam

    def linear_states(self, S, s):
        """``[r', v']`` of the followers (shape (2, N, m)) after ``s`` of exact flow from the
        interval-start state ``S`` (5, N, m)."""
        C, _ = flow_coefficients(s, self.theta, self.a_gain, self.b_gain)
        return np.einsum("qc,cnm->qnm", C, S)

    def true_states(self, t, agent):
        """True positions and velocities ``(N + 1, m)`` (leader first) at ``t`` from the
        followers' ``[r', v']`` in formation coordinates."""
        f_r, f_v = self.formation_fn(t)
        pos = np.empty((self.N + 1, self.m))
        vel = np.empty((self.N + 1, self.m))
        pos[0], vel[0] = self.leader_fn(t)
        pos[1:] = agent[0] + f_r
        vel[1:] = agent[1] + f_v
        return pos, vel


class _Record:
    """What :func:`run_loop` logs: per interval its start, the follower and link states and
    whether it was integrated; the pieces with their end states and acceleration bounds."""

    def __init__(self):
        self.interval_t, self.agent_log, self.link_log, self.integrated = [], [], [], []
        self.pieces, self.pos0s, self.vel0s, self.pos1s, self.vel1s, self.As = \
            [], [], [], [], [], []
        self.stats = {"intervals": 0, "integrated_intervals": 0, "steps": 0,
                      "rhs_evaluations": 0, "bootstrap_failures": 0}

    def add_piece(self, piece, pos0, vel0, pos1, vel1, A):
        self.pieces.append(piece)
        self.pos0s.append(pos0)
        self.vel0s.append(vel0)
        self.pos1s.append(pos1)
        self.vel1s.append(vel1)
        self.As.append(A)


def run_loop(sc: Scenario, model: LoopModel, schedule: Schedule, R: float, r: float,
             repulsion: bool = True) -> RepulsiveRun:
    """Propagate the loop (3.15) (``repulsion=True``) or (3.7) through all sampling events.

    Between two events the observers and the aggregates ``(R, V, P)`` of
    :mod:`sim_validate.exact` evolve in closed form whatever the followers do; only the
    followers' accelerations carry the repulsion.  On each interval:

    1. the followers' linear accelerations are bounded from the aggregates
       (``||ḟ_{i,v}|| + c̄(λ²(||R|| + h||V|| + (2θh + θ²h²/2)||P||) + 2λ(||V|| + θ²h||P||))``,
       from ``0 <= I_1(s) <= s`` and ``0 <= I_2(s) <= s²/2``), the leader's by δ0;
    2. if no pair can come within R before the next event
       (:meth:`~sim_validate.collision.pairs._Pairs.safe`) the interval is propagated exactly
       (:func:`sim_validate.exact.flow_coefficients`);
    3. otherwise the deviation ``δ`` from the exact linear flow, ``δ̈_i = u_i^r(r(t))``,
       ``δ(t_k) = δ̇(t_k) = 0``, is integrated by DOP853 (:data:`RTOL`, :data:`ATOL_FACTOR`
       times the problem scale), the linear part staying in closed form;
    4. the links are propagated exactly and the sampled predictors reset.

    Switching topologies (Assumption 27 at the switching instants) and packet loss are handled
    as in :mod:`sim_validate.reference`.

    Notes
    -----
    Tolerances: ``δ`` restarts from 0 on every interval and stays small (at most
    ``||u^r|| h²/2``, well under 1 mm here), so the error control is effectively absolute,
    ``ATOL_FACTOR · scale`` = 1e-12 of the problem scale (the reference path's absolute
    tolerance) on every step; ``RTOL = 1e-10`` only matters where ``δ`` grows.  With about 300
    steps in a 60 s run the accumulated error is of order 1e-10 of the scale, far below the
    1e-6 asked of the comparison with the reference; measured: tightening both tolerances by
    three orders of magnitude changes the trajectory by 3e-10 m (scale 10 m).  The gradient
    (3.12) has a kink at ``||r_ij|| = R`` (it is continuous, its derivative is not), which the
    step-size control absorbs by shorter steps.

    Returns
    -------
    RepulsiveRun
    """
    lp = _Loop(sc, model, schedule, R, r)
    rec = _Record()
    agent, X, pos, vel = _initial_state(sc, lp)
    mode = lp.mode0
    W = lp.W_modes[mode]
    A_all = np.empty(lp.N + 1)
    A_all[0] = lp.delta0
    h_hint = None
    t_now = 0.0
    diverged_at = None
    next_switch = 0
    for b, tb in enumerate(lp.breaks):
        if tb > t_now:
            agent, X, pos, vel, h_hint = _interval(lp, rec, agent, X, W, pos, vel, A_all, t_now,
                                                   tb, h_hint, repulsion)
            t_now = tb
            if not (np.all(np.isfinite(agent)) and np.abs(agent).max() < lp.limit):
                diverged_at = tb
                break
        if next_switch < len(lp.switch_t) and lp.switch_t[next_switch] == tb:
            old = mode
            mode = lp.switch_modes[next_switch]
            W = lp.W_modes[mode]
            X = _switch_links(lp, old, mode, X, pos, vel)
            next_switch += 1
        if lp.last[b] > lp.first[b]:
            X = _sample(lp, X, agent, pos, lp.links[lp.first[b]:lp.last[b]])
    return _finish(lp, rec, agent, X, W, t_now, diverged_at, repulsion)


def _initial_state(sc, lp):
    """``[r', v']`` of the followers and ``[r̂', v̂', p]`` of the links in formation
    coordinates, and the true positions and velocities, at ``t = 0``."""
    N, m, send = lp.N, lp.m, lp.send
    fr0, fv0 = lp.formation_fn(0.0)
    agent = np.empty((2, N, m))  # [r', v'] of the followers (formation coordinates)
    agent[0] = sc.r_init - fr0
    agent[1] = sc.v_init - fv0
    follower_links = send > 0
    X = np.zeros((3, lp.model.n_links, m))  # [r̂', v̂', p] of the links
    X[0] = sc.rhat_init
    X[1] = sc.vhat_init
    X[0, follower_links] -= fr0[send[follower_links] - 1]
    X[1, follower_links] -= fv0[send[follower_links] - 1]
    pos, vel = lp.true_states(0.0, agent)
    return agent, X, pos, vel


def _interval(lp, rec, agent, X, W, pos, vel, A_all, t_now, tb, h_hint, repulsion):
    """Propagate the inter-event interval ``[t_now, tb]``: exactly when no pair can come
    within R, else by :func:`_integrate_interval`; the links by the observer flow.

    Returns the followers' ``[r', v']``, the links' state, the true positions and velocities
    at ``tb`` and the integrator's step hint.
    """
    h = tb - t_now
    k = len(rec.interval_t)
    agg = np.einsum("nl,alm->anm", W, X)  # R, V, P of (exact.py), (3, N, m)
    S = np.concatenate((agent, agg))  # (5, N, m)
    rec.interval_t.append(t_now)
    rec.agent_log.append(S)
    rec.link_log.append(X)
    theta, th2 = lp.theta, lp.th2
    nR, nV, nP = np.sqrt(np.einsum("anm,anm->an", agg, agg))
    A_all[1:] = lp.f_bound + lp.c_R * (nR + h * nV + (2 * theta * h + 0.5 * th2 * h * h) * nP) \
        + lp.c_V * (nV + th2 * h * nP)
    C, (c_rv, c_rp, c_vp, q) = flow_coefficients(h, theta, lp.a_gain, lp.b_gain)
    lin = np.einsum("qc,cnm->qnm", C, S)
    rec.stats["intervals"] += 1
    if not repulsion or lp.pairs.safe(pos, vel, A_all, h):
        agent = lin
        pos1, vel1 = lp.true_states(tb, lin)
        rec.add_piece(_Piece(t_now, tb, k, None, None), pos, vel, pos1, vel1, A_all.copy())
        rec.integrated.append(False)
    else:
        rec.integrated.append(True)
        rec.stats["integrated_intervals"] += 1
        agent, pos1, vel1, h_hint = _integrate_interval(lp, rec, k, t_now, tb, S, lin, pos, vel,
                                                        A_all.copy(), h_hint)
    X = np.einsum("ab,blm->alm", np.array([[1.0, c_rv, c_rp], [0.0, 1.0, c_vp],
                                           [0.0, 0.0, q]]), X)
    return agent, X, pos1, vel1, h_hint


def _deviation_rhs(lp, S, t_a):
    """The right-hand side ``(δ, δ̇) -> (δ̇, u^r(r_lin + δ))`` of the deviation from the exact
    linear flow on the interval that starts at ``t_a`` in the state ``S``."""
    N, m, Nm = lp.N, lp.m, lp.Nm
    theta, a_gain, b_gain = lp.theta, lp.a_gain, lp.b_gain
    leader_fn, formation_fn, pairs = lp.leader_fn, lp.formation_fn, lp.pairs
    S5 = S.reshape(5, Nm)
    buffer = np.empty((N + 1, m))
    out = np.empty(2 * Nm)

    def rhs(s, y):
        Cs, _ = flow_coefficients(s, theta, a_gain, b_gain)
        buffer[0] = leader_fn(t_a + s)[0]
        buffer[1:] = (Cs[0] @ S5 + y[:Nm]).reshape(N, m) + formation_fn(t_a + s)[0]
        out[:Nm] = y[Nm:]
        out[Nm:] = pairs.accel(buffer)[1:].ravel()
        return out.copy()

    return rhs


def _integrate_interval(lp, rec, k, t_a, tb, S, lin, pos, vel, A_step, h_hint):
    """Integrate the deviation ``δ`` over the interval ``[t_a, tb]`` by DOP853 and log every
    step as pieces (:func:`_bootstrap_pieces`).

    ``lin`` is the exact linear flow at the interval end, ``pos, vel`` the true states at its
    start, ``A_step`` the linear acceleration bounds.  Returns the followers' ``[r', v']``, the
    true positions and velocities at the end and the last step size.
    """
    h = tb - t_a
    first_step = h if h_hint is None else min(h, h_hint)
    solver = DOP853(_deviation_rhs(lp, S, t_a), 0.0, np.zeros(2 * lp.Nm), h, rtol=RTOL,
                    atol=lp.atol, first_step=first_step)
    p_pos, p_vel = pos, vel
    while solver.status == "running":
        solver.step()
        if solver.status == "failed":
            raise DivergenceError(f"repulsive loop: integration failed at t = "
                                  f"{t_a + solver.t:g}")
        rec.stats["steps"] += 1
        dense = solver.dense_output()
        s1 = solver.t
        lin1 = (lin if s1 >= h else lp.linear_states(S, s1)) + solver.y.reshape(2, lp.N, lp.m)
        n_pos, n_vel = lp.true_states(tb if s1 >= h else t_a + s1, lin1)
        _bootstrap_pieces(lp, rec, A_step, t_a + solver.t_old, t_a + s1, p_pos, p_vel, n_pos,
                          n_vel, k, dense, t_a, S)
        p_pos, p_vel = n_pos, n_vel
    rec.stats["rhs_evaluations"] += solver.nfev
    return lin1, p_pos, p_vel, solver.h_abs


def _bootstrap_pieces(lp, rec, A_all, t0, t1, pos0, vel0, pos1, vel1, k, dense, t_a, S,
                      depth=0):
    """Append the pieces of one integrator step ``[t0, t1]``, split until the acceleration
    bootstrap of :meth:`~sim_validate.collision.pairs._Pairs.accel_bound` succeeds (or
    :data:`BOOTSTRAP_DEPTH`)."""
    finite = bool(np.all(np.isfinite(A_all)))
    A = lp.pairs.accel_bound(pos0, vel0, A_all, t1 - t0, lp.repelled) if finite else None
    if A is None and finite and depth < BOOTSTRAP_DEPTH and \
            t1 - t0 > 1e-12 * max(1.0, abs(t1)):
        tm = 0.5 * (t0 + t1)
        s = tm - t_a
        delta = dense(s)
        N, m, Nm = lp.N, lp.m, lp.Nm
        lin = lp.linear_states(S, s)
        f_r, f_v = lp.formation_fn(tm)
        l_r, l_v = lp.leader_fn(tm)
        pos_m = np.vstack([l_r[None], lin[0] + delta[:Nm].reshape(N, m) + f_r])
        vel_m = np.vstack([l_v[None], lin[1] + delta[Nm:].reshape(N, m) + f_v])
        _bootstrap_pieces(lp, rec, A_all, t0, tm, pos0, vel0, pos_m, vel_m, k, dense, t_a, S,
                          depth=depth + 1)
        _bootstrap_pieces(lp, rec, A_all, tm, t1, pos_m, vel_m, pos1, vel1, k, dense, t_a, S,
                          depth=depth + 1)
        return
    if A is None:
        rec.stats["bootstrap_failures"] += 1
        A = np.full(A_all.shape, np.inf)
    rec.add_piece(_Piece(t0, t1, k, dense, None), pos0, vel0, pos1, vel1, A)


def _switch_links(lp, old, mode, X, pos, vel):
    """The links' state after a switch from mode ``old`` to ``mode``: a link that becomes
    active starts from its sender's own estimate (Assumption 27), the leader's true state for
    a leader link, with ``p = 0``."""
    model, send = lp.model, lp.send
    X = X.copy()
    for kk in np.flatnonzero(model.active[mode] & ~model.active[old]):  # Assumption 27
        j = send[kk]
        if j == 0:
            X[0, kk], X[1, kk] = pos[0], vel[0]
        else:
            s_link = model.index[(j, j)]
            X[0, kk], X[1, kk] = X[0, s_link], X[1, s_link]
        X[2, kk] = 0.0
    return X


def _sample(lp, X, agent, pos, sampled):
    """Reset the predictors of the links ``sampled`` at an event: ``p = r̂' - r'_j``."""
    j = lp.send[sampled]
    X = X.copy()
    senders_now = np.where((j == 0)[:, None], pos[0], agent[0][np.maximum(j - 1, 0)])
    X[2, sampled] = X[0, sampled] - senders_now  # p = r̂' - r'_j, f_0 = 0
    return X


def _finish(lp, rec, agent, X, W, end, diverged_at, repulsion):
    """The :class:`RepulsiveRun` of the logs, with the final state for outputs at ``end``."""
    rec.interval_t.append(end)
    rec.agent_log.append(np.concatenate((agent, np.einsum("nl,alm->anm", W, X))))
    rec.link_log.append(X)
    rec.integrated.append(False)
    rec.stats["repulsive"] = bool(repulsion)
    return RepulsiveRun(
        interval_t=np.array(rec.interval_t), agent_state=np.array(rec.agent_log),
        link_state=np.array(rec.link_log), integrated=np.array(rec.integrated),
        pieces=rec.pieces, pos=np.array(rec.pos0s + rec.pos1s[-1:]),
        vel=np.array(rec.vel0s + rec.vel1s[-1:]), A=np.array(rec.As), diverged_at=diverged_at,
        end=end, stats=rec.stats, N=lp.N, m=lp.m, Nm=lp.Nm, theta=lp.theta, a_gain=lp.a_gain,
        b_gain=lp.b_gain, pairs=lp.pairs, formation_fn=lp.formation_fn, leader_fn=lp.leader_fn,
        model=lp.model, scale=lp.scale, certifiable=lp.certifiable)


# ===================================================================== outputs
def _outputs(run, sc, t_out):
    """States at the output instants from the run's logs (closed form + dense output)."""
    N, m = run.N, run.m
    model = run.model
    idx = np.clip(np.searchsorted(run.interval_t, t_out, side="right") - 1, 0,
                  run.interval_t.size - 1)
    s = t_out - run.interval_t[idx]
    C, (c_rv, c_rp, c_vp, q) = flow_coefficients(s, run.theta, run.a_gain, run.b_gain)
    lin = np.einsum("kqc,kcnm->kqnm", C, run.agent_state[idx])
    rp, vp = lin[:, 0].copy(), lin[:, 1].copy()
    if run.pieces:
        starts = np.array([p.t0 for p in run.pieces])
        for k in np.flatnonzero(run.integrated[idx]):
            piece = run.pieces[int(np.searchsorted(starts, t_out[k], side="right") - 1)]
            if piece.dense is not None:
                delta = piece.dense(s[k])
                rp[k] += delta[:run.Nm].reshape(N, m)
                vp[k] += delta[run.Nm:].reshape(N, m)
    LS = run.link_state[idx]  # (K, 3, L, m)
    c_rv, c_rp, c_vp, q = (x[:, None, None] for x in (c_rv, c_rp, c_vp, q))
    r_hat = LS[:, 0] + c_rv * LS[:, 1] + c_rp * LS[:, 2]
    v_hat = LS[:, 1] + c_vp * LS[:, 2]
    pred = q * LS[:, 2]
    fr, fv = sc.formation.offsets_many(t_out, N, m)
    K = t_out.size
    r = np.empty((K, N + 1, m))
    v = np.empty((K, N + 1, m))
    r[:, 1:] = rp + fr
    v[:, 1:] = vp + fv
    r[:, 0], v[:, 0] = sc.leader_input.trajectory(t_out, sc.leader_r0, sc.leader_v0)
    senders = model.senders
    followers = senders > 0
    r_hat[:, followers] += fr[:, senders[followers] - 1]
    v_hat[:, followers] += fv[:, senders[followers] - 1]
    if sc.switching is not None:
        inactive = ~model.active[sc.switching.mode_at(t_out)]
        r_hat[inactive] = np.nan
        v_hat[inactive] = np.nan
        pred[inactive] = np.nan
    return r, v, r_hat, v_hat, pred, fr, fv
