"""The general ODE path: ``solve_ivp`` on the closed loop in its original coordinates.

The right-hand side is written directly from the thesis's equations — the followers (2.9),
the leader (2.10), the observers (3.5)–(3.6) (which reduce to (2.18)–(2.19) without a
formation) with the predictor state ``ṗ_ij = -2θ p_ij``, and the control law (3.7) (which
reduces to (2.17) / (2.30)) — with none of the algebra of :mod:`sim_validate.exact`, so it is an
independent check of the exact propagation.  Integration is restarted at every sampling event
(the predictor reset ``p_ij = r̂_ij - r_j``) and at every switching instant (Assumption 27), and
the output instants are read off the integrator's steps with ``t_eval``.  An optional extra
acceleration ``extra(t, r, v)`` makes the loop nonlinear (collision avoidance, robots); this
path is then the only one that applies.
"""

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from .exceptions import DivergenceError
from .model import LoopModel
from .result import SimulationResult
from .scenario import Scenario
from .schedule import Schedule

__all__ = ["simulate_reference", "RTOL", "ATOL_FACTOR"]

#: Relative tolerance of the reference integration (DOP853).
RTOL = 1e-12
#: Absolute tolerance, relative to the scale of the problem.
ATOL_FACTOR = 1e-12


class _Loop:
    """Right-hand side and resets of the closed loop for one topology at a time."""

    def __init__(self, sc, model, extra):
        self.sc = sc
        self.model = model
        self.extra = extra
        self.N, self.m, self.L = sc.N, sc.m, model.n_links
        self.recv = model.receivers - 1
        self.send = model.senders
        self.self_link = np.array([model.index[(i, i)] for i in range(1, self.N + 1)])
        self.is_leader_link = self.send == 0
        self.is_neighbour_link = (self.send > 0) & (self.send != model.receivers)
        g = sc.gains
        self.theta, self.lam, self.cbar = float(g.theta), float(g.lam), float(g.cbar)
        self.set_mode(0)

    def set_mode(self, mode):
        """Edge weights ``a_ij`` / ``b_i`` of topology ``mode`` on the links."""
        w = self.model.weights[mode]
        self.mode = mode
        # w = -a_ij on neighbour links and -b_i on leader links
        self.coupling = np.where(self.is_neighbour_link | self.is_leader_link, -w, 0.0)

    def split(self, y):
        N, m, L = self.N, self.m, self.L
        k = 0
        r = y[k:k + N * m].reshape(N, m)
        k += N * m
        v = y[k:k + N * m].reshape(N, m)
        k += N * m
        r0 = y[k:k + m]
        k += m
        v0 = y[k:k + m]
        k += m
        rh = y[k:k + L * m].reshape(L, m)
        k += L * m
        vh = y[k:k + L * m].reshape(L, m)
        k += L * m
        p = y[k:k + L * m].reshape(L, m)
        return r, v, r0, v0, rh, vh, p

    def pack(self, r, v, r0, v0, rh, vh, p):
        return np.concatenate([r.ravel(), v.ravel(), r0, v0, rh.ravel(), vh.ravel(), p.ravel()])

    def rhs(self, t, y):
        sc, N, m = self.sc, self.N, self.m
        r, v, r0, v0, rh, vh, p = self.split(y)
        fr, fv = sc.formation.offsets(t, N, m)
        fa = sc.formation.acceleration(t, N, m)
        th, lam, cbar = self.theta, self.lam, self.cbar
        # control law (3.7): relative estimates of each link against the self estimate
        i = self.recv
        own_r = rh[self.self_link][i] - fr[i]
        own_v = vh[self.self_link][i] - fv[i]
        j = self.send
        other_fr = np.where(self.is_leader_link[:, None], 0.0, fr[np.maximum(j - 1, 0)])
        other_fv = np.where(self.is_leader_link[:, None], 0.0, fv[np.maximum(j - 1, 0)])
        c = self.coupling[:, None]
        rho_terms = c * (own_r - (rh - other_fr))
        nu_terms = c * (own_v - (vh - other_fv))
        rho = np.zeros((N, m))
        nu = np.zeros((N, m))
        np.add.at(rho, i, rho_terms)
        np.add.at(nu, i, nu_terms)
        u = fa - cbar * lam**2 * rho - 2 * cbar * lam * nu
        if self.extra is not None:
            r_all = np.vstack([r0[None, :], r])
            v_all = np.vstack([v0[None, :], v])
            u = u + np.asarray(self.extra(t, r_all, v_all), dtype=float).reshape(N, m)
        u0 = sc.leader_input(t, m)
        # observers (3.5)-(3.6) with the predictor p = exp(-2θ(t - t_k)) (r̂(t_k) - r_j(t_k))
        ff = np.where(self.is_leader_link[:, None], 0.0, fa[np.maximum(j - 1, 0)])
        drh = vh - 2 * th * p
        dvh = ff - th**2 * p
        dp = -2 * th * p
        return self.pack(v, u, v0, u0, drh, dvh, dp)

    def reset(self, y, link_indices):
        """Predictor restarts ``p_l = r̂_l - r_j`` for the sampled links."""
        r, v, r0, v0, rh, vh, p = (a.copy() for a in self.split(y))
        for k in link_indices:
            j = self.send[k]
            rj = r0 if j == 0 else r[j - 1]
            p[k] = rh[k] - rj
        return self.pack(r, v, r0, v0, rh, vh, p)

    def activate(self, y, link_indices):
        """Assumption 27 for newly active links: ``x̂_ij = x̂_jj`` (the leader: its state)."""
        r, v, r0, v0, rh, vh, p = (a.copy() for a in self.split(y))
        for k in link_indices:
            j = self.send[k]
            if j == 0:
                rh[k], vh[k] = r0, v0
            else:
                s = self.model.index[(j, j)]
                rh[k], vh[k] = rh[s], vh[s]
            p[k] = 0.0
        return self.pack(r, v, r0, v0, rh, vh, p)


def simulate_reference(
    sc: Scenario, model: LoopModel, schedule: Schedule, t_out: NDArray[np.float64],
    extra: Callable[[float, NDArray[np.float64], NDArray[np.float64]], ArrayLike] | None = None,
) -> SimulationResult:
    """Integrate ``sc`` with ``solve_ivp`` (DOP853, ``rtol = 1e-12``), restarted at events.

    Returns
    -------
    SimulationResult
        With ``method = "ode"``.
    """
    from .scenario import problem_scale
    from .schedule import event_arrays

    loop = _Loop(sc, model, extra)
    m, L = sc.m, model.n_links
    times, links = event_arrays(model, schedule)
    scale = problem_scale(sc)
    atol = ATOL_FACTOR * scale
    limit = 1e10 * scale
    y = loop.pack(sc.r_init, sc.v_init, sc.leader_r0, sc.leader_v0, sc.rhat_init, sc.vhat_init,
                  np.zeros((L, m)))
    # breakpoints: distinct event times and switching instants
    switch_t, switch_modes = _switchings(sc, loop)
    breaks = np.unique(np.r_[times, switch_t, sc.duration])
    starts = np.searchsorted(times, breaks, side="left")
    ends = np.searchsorted(times, breaks, side="right")
    out = np.full((t_out.size, y.size), np.nan)
    t_now = 0.0
    diverged_at = None
    next_switch = 0
    for b, tb in enumerate(breaks):
        if tb > t_now:
            mask = (t_out >= t_now) & (t_out <= tb)
            t_eval = np.unique(np.r_[t_out[mask], tb])
            sol = solve_ivp(loop.rhs, (t_now, tb), y, method="DOP853", rtol=RTOL, atol=atol,
                            t_eval=t_eval)
            if not sol.success:
                raise DivergenceError(f"reference integration failed at t = {t_now:g}: "
                                      f"{sol.message}")
            if mask.any():
                out[mask] = sol.y[:, np.searchsorted(t_eval, t_out[mask])].T
            y = sol.y[:, -1]
            t_now = tb
            if not np.all(np.isfinite(y)) or np.abs(y).max() > limit:
                diverged_at = tb
                break
        if next_switch < len(switch_t) and switch_t[next_switch] == tb:
            old = model.active[loop.mode]
            loop.set_mode(switch_modes[next_switch])
            new = model.active[loop.mode]
            y = loop.activate(y, np.flatnonzero(new & ~old))
            next_switch += 1
        if ends[b] > starts[b]:
            y = loop.reset(y, links[starts[b]:ends[b]])
    return _result(sc, model, loop, schedule, t_out, out, diverged_at)


def _switchings(sc, loop):
    """The switching instants before the end and their modes; ``loop`` starts in σ(0)."""
    switch_t = [] if sc.switching is None else [float(x) for x in sc.switching.times[1:]
                                                if x < sc.duration]
    switch_modes = [] if sc.switching is None else [int(x) for x in sc.switching.modes[1:]]
    if sc.switching is not None:
        loop.set_mode(int(sc.switching.modes[0]))
    return switch_t, switch_modes


def _result(sc, model, loop, schedule, t_out, out, diverged_at):
    """The :class:`SimulationResult` of the integrated states ``out`` at ``t_out`` (the rows
    up to a divergence; observers of inactive links NaN)."""
    N, m, L = sc.N, sc.m, model.n_links
    keep = ~np.isnan(out).any(axis=1) if diverged_at is not None else np.ones(t_out.size, bool)
    t_kept = t_out[keep]
    r_all, v_all, rhs_, vhs, ps = [], [], [], [], []
    for row in out[keep]:
        r, v, r0, v0, rh, vh, p = loop.split(row)
        r_all.append(np.vstack([r0[None], r]))
        v_all.append(np.vstack([v0[None], v]))
        rhs_.append(rh)
        vhs.append(vh)
        ps.append(p)
    K = t_kept.size
    r_arr = np.array(r_all).reshape(K, N + 1, m)
    v_arr = np.array(v_all).reshape(K, N + 1, m)
    rh_arr = np.array(rhs_).reshape(K, L, m)
    vh_arr = np.array(vhs).reshape(K, L, m)
    p_arr = np.array(ps).reshape(K, L, m)
    fr, fv = sc.formation.offsets_many(t_kept, N, m)
    if sc.switching is not None:
        inactive = ~model.active[sc.switching.mode_at(t_kept)]
        rh_arr[inactive] = np.nan
        vh_arr[inactive] = np.nan
        p_arr[inactive] = np.nan
    u0 = sc.leader_input.values(t_kept, m)
    return SimulationResult(t_kept, r_arr, v_arr, list(model.links), rh_arr, vh_arr, p_arr, fr,
                            fv, u0, schedule, diverged_at, "ode")

