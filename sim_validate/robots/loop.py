"""The closed loop of the robots, vectorised over a batch of scenario variants."""

from __future__ import annotations

import math

import numpy as np

from ..collision import gradient
from ..exceptions import ScenarioError
from ..model import links_and_weights
from .kinematics import _cone_gate
from .settings import _CLAMP_START

__all__ = []   # the batch loop of simulate_robot_batch: internal

#: Scenario fields that the members of a batch must share (one schedule, one time grid).
_SHARED_FIELDS = ("tau_m", "tau_M", "seed", "duration", "output_dt", "method", "max_step")


def _column(values, dtype=float):
    """Per-member parameters as a (B, 1) column, broadcasting against (B, N) arrays."""
    return np.array(values, dtype=dtype).reshape(-1, 1)


class _Loop:
    """Right-hand side, resets and outputs of the robot closed loop, for a batch of B runs.

    The members share the graph, the sampling schedule and the time grid and may differ in
    everything else (gains, limits, formation, leader, initial state, collision mode...);
    they are integrated together, one row of the state matrix each, which amortises the cost
    of numpy's per-call overhead over the batch.

    Planar vectors are complex numbers ``x + i y`` (a heading is ``e^{iφ}``, a cross product
    ``Im(conj(a) b)``, a wrapped angle difference ``arg(a conj(b))``).  A state row is real:
    the complex block ``[r_i, v_d,i, r̂_l, v̂_l, p_l]`` stored as (real, imag) pairs, then the
    real block ``[φ_i, I_i, s_i]`` (heading, PID integral term, path length).
    """

    def __init__(self, scenarios):
        self.scenarios = scs = list(scenarios)
        self.B = len(scs)
        self.N = scs[0].N
        weights = self._check_batch(scs)
        self._init_links(weights)
        self._init_gains(scs)
        self._init_limits(scs)
        self._init_formation(scs)
        self._init_collision(scs)
        N, L = self.N, self.L
        self.nc = 2 * N + 3 * L
        self.size = 2 * self.nc + 3 * N
        self.pairs = [(a, b) for a in range(N + 1) for b in range(a + 1, N + 1)]
        self.pair_a = np.array([a for a, _ in self.pairs])
        self.pair_b = np.array([b for _, b in self.pairs])
        # Remark 44: the headings computed at the last own sample, φ_d and φ̂
        self.hold_d = np.array([s.initial_headings for s in scs])
        self.hold_hat = self.hold_d.copy()
        self.own_of_link = {int(k): i for i, k in enumerate(self.own)}
        self.alive = np.ones(self.B, bool)

    @staticmethod
    def _check_batch(scs):
        """The link weights of the batch's graph; an error when the members do not share the
        graph and the fields of ``_SHARED_FIELDS``."""
        sc0 = scs[0]
        weights = links_and_weights(sc0.graph)
        for sc in scs[1:]:
            if sc.N != sc0.N or links_and_weights(sc.graph) != weights:
                raise ScenarioError(f"batch: scenario {sc.name!r} has another graph than "
                                    f"{sc0.name!r}")
            for name in _SHARED_FIELDS:
                if getattr(sc, name) != getattr(sc0, name):
                    raise ScenarioError(f"batch: scenario {sc.name!r} has {name} = "
                                        f"{getattr(sc, name)!r}, {sc0.name!r} has "
                                        f"{getattr(sc0, name)!r} (must be shared)")
        return weights

    def _init_links(self, weights):
        """The links, their senders and the weight matrices of (3.7)."""
        N = self.N
        self.links = sorted(weights)
        L = self.L = len(self.links)
        self.index = {link: k for k, link in enumerate(self.links)}
        self.send = np.array([j for _, j in self.links])
        # u_i - ḟ_i,v = -c̄ Σ_l W[i, l] (λ² (r̂_l - f_j,r) + 2λ (v̂_l - f_j,v))   (3.7)
        W = np.zeros((N, L))
        G = np.zeros((L, N))  # G[l, j - 1] = 1: link l observes follower j
        for k, (i, j) in enumerate(self.links):
            W[i - 1, k] = weights[(i, j)]
            if j > 0:
                G[k, j - 1] = 1.0
        self.Wt, self.WGt, self.Gt = W.T.copy(), (W @ G).T.copy(), G.T.copy()
        self.own = np.array([self.index[(i, i)] for i in range(1, N + 1)])

    def _init_gains(self, scs):
        """The gains of (3.5)-(3.7) per member, and the observer matrix when they are shared."""
        L = self.L
        theta = _column([s.gains.theta for s in scs])
        lam = _column([s.gains.lam for s in scs])
        cbar = _column([s.gains.cbar for s in scs])
        self.theta2, self.theta_sq = 2.0 * theta, theta**2
        self.k_r, self.k_v = cbar * lam**2, 2.0 * cbar * lam  # c̄λ², 2c̄λ of (3.7)
        self.shared_gains = len({(s.gains.theta, s.gains.lam, s.gains.cbar) for s in scs}) == 1
        if self.shared_gains:
            k_r, k_v, th = float(self.k_r[0, 0]), float(self.k_v[0, 0]), float(theta[0, 0])
            # -c̄ Σ_l W_il (λ² r̂_l + 2λ v̂_l) = -[r̂, v̂] @ M
            self.M = np.vstack([k_r * self.Wt, k_v * self.Wt])
            # the observer block [r̂, v̂, p] evolves as [r̂, v̂, p] @ A (+ G ḟ_v on v̂)
            A = np.zeros((3 * L, 3 * L))
            ks = np.arange(L)
            A[L + ks, ks] = 1.0  # (3.5): d r̂ = v̂ - 2θ p
            A[2 * L + ks, ks] = -2.0 * th
            A[2 * L + ks, L + ks] = -th * th  # (3.6): d v̂ = ḟ_v - θ² p
            A[2 * L + ks, 2 * L + ks] = -2.0 * th  # d p = -2θ p
            self.A_obs = A

    def _init_limits(self, scs):
        """PID gains, limits, leader motion and the per-member switches of the heading loop."""
        pid = np.array([s.pid for s in scs])
        self.KP, self.KI, self.KD = (_column(pid[:, k]) for k in range(3))
        Tt = [math.sqrt(kd / ki) if ki > 0 and kd > 0 else (kp / ki if ki > 0 else 1.0)
              for kp, ki, kd in pid]  # T_t = sqrt(T_i T_d), T_i = K_P/K_I, T_d = K_D/K_P
        self.inv_Tt = 1.0 / _column(Tt)
        self.v_max = _column([s.v_max for s in scs])
        self.omega_max = _column([s.omega_max for s in scs])
        self.a_max = _column([s.a_max for s in scs])
        self.any_a_max = bool(np.isfinite(self.a_max).any())
        self.eps = _column([s.speed_eps for s in scs])
        self.r0 = _column([complex(*s.leader_position) for s in scs], complex)
        self.v0 = _column([complex(*s.leader_velocity) for s in scs], complex)
        self.x_only = _column([s.motion == "x-only" for s in scs], bool)
        self.any_x_only = bool(self.x_only.any())
        self.all_x_only = bool(self.x_only.all())
        self.observer = _column([s.heading_estimate == "observer" for s in scs], bool)
        self.norm = _column([s.speed_law == "norm" for s in scs], bool)
        self.clamp = _column([s.clamp_desired_velocity for s in scs], bool)
        self.all_norm = bool(self.norm.all())
        self.any_observer = bool(self.observer.any())
        self.all_observer = bool(self.observer.all())
        self.any_clamp = bool(self.clamp.any())

    def _init_formation(self, scs):
        """The formation offsets, in closed form when every member's formation has one."""
        # formations: f_r = base e^{i w t} covers "none", "constant" and "circular"
        self.closed_form = all(s.formation.kind in ("none", "constant", "circular")
                               for s in scs)
        base = np.zeros((self.B, self.N), complex)
        rate = np.zeros((self.B, 1))
        for b, s in enumerate(scs):
            form = s.formation
            if form.kind == "constant":
                off = form.params["offsets"]
                base[b] = off[:, 0] + 1j * off[:, 1]
            elif form.kind == "circular":
                base[b] = form.params["radius"] * np.exp(1j * form.params["phases"])
                rate[b] = form.params["rate"]
        self.f_base, self.f_rate = base, rate
        self.f_static = self.closed_form and not rate.any()
        # formation terms of (3.7): c̄ Σ_j a_ij (λ² f_j,r + 2λ f_j,v) = (c̄λ² f_r + 2c̄λ f_v) @ WG^T
        self.f_term = (self.k_r * base) @ self.WGt  # constant offsets
        self.f_coef = self.k_r + 1j * rate * self.k_v  # circular: f_v = i w f_r

    def _init_collision(self, scs):
        """The collision avoidance of each member: mode, radii and the pairs it may use."""
        B, N = self.B, self.N
        self.repel = np.array([s.collision != "none" for s in scs])
        self.any_repel = bool(self.repel.any())
        self.cone = np.array([s.collision == "cone" for s in scs])
        self.any_cone = bool(self.cone.any())
        self.radii = [(s.R, s.r) for s in scs]
        self.same_radii = len(set(self.radii)) == 1
        self.R_sq = np.array([R * R for R, _ in self.radii]).reshape(B, 1, 1)
        self.r_col = np.array([r for _, r in self.radii]).reshape(B, 1, 1)
        pairs = np.ones((B, N, N + 1), bool)  # which (i, j) the repulsion may use
        pairs[:, np.arange(N), np.arange(1, N + 1)] = False  # j ≠ i
        for b, s in enumerate(scs):
            pairs[b, :, 0] = s.leader_obstacle
            if s.collision == "none":
                pairs[b] = False
        self.pair_mask = pairs

    # ------------------------------------------------------------------ state
    def parts(self, Y):
        """Views ``pos, vd, rh, vh, p`` (complex) and ``phi, integ, path`` (real) of ``Y``."""
        N, L, nc = self.N, self.L, self.nc
        c = Y[:, :2 * nc].view(np.complex128)
        re = Y[:, 2 * nc:]
        return (c[:, :N], c[:, N:2 * N], c[:, 2 * N:2 * N + L], c[:, 2 * N + L:2 * N + 2 * L],
                c[:, 2 * N + 2 * L:], re[:, :N], re[:, N:2 * N], re[:, 2 * N:])

    def initial_state(self):
        Y = np.zeros((self.B, self.size))
        pos, vd, rh, _, _, phi, _, _ = self.parts(Y)
        for b, sc in enumerate(self.scenarios):
            pos[b] = sc.initial_positions[:, 0] + 1j * sc.initial_positions[:, 1]
            phi[b] = sc.initial_headings
            vd[b] = sc.initial_speeds * np.exp(1j * sc.initial_headings)
            if sc.observer_init == "sample":
                rh[b] = np.r_[self.r0[b], pos[b]][self.send]
        return Y

    def formation(self, t):
        """``f_r``, ``ḟ_v`` (None when zero) and the formation term of (3.7) at ``t``."""
        if self.f_static:
            return self.f_base, None, self.f_term
        if self.closed_form:
            w = self.f_rate
            fr = self.f_base * np.exp(1j * w * t)
            return fr, -(w * w) * fr, (fr * self.f_coef) @ self.WGt
        out = []
        for sc in self.scenarios:
            fr, fv = sc.formation.offsets(t, self.N, 2)
            fa = sc.formation.acceleration(t, self.N, 2)
            out.append([a[:, 0] + 1j * a[:, 1] for a in (fr, fv, fa)])
        fr, fv, fa = (np.array([o[k] for o in out]) for k in range(3))
        return fr, fa, (self.k_r * fr + self.k_v * fv) @ self.WGt

    # ------------------------------------------------------------------ pieces
    def repulsion(self, r0, pos, vel):
        """``u_i^r`` of (3.14) (B, N), gated by the velocity cone for the ``"cone"`` runs."""
        pos_all = np.concatenate([r0, pos], axis=1)
        diff = pos[:, :, None] - pos_all[:, None, :]  # r_ij = r_i - r_j, (B, N, N + 1)
        near = self.pair_mask & (diff.real**2 + diff.imag**2 < self.R_sq)
        if not near.any():
            return np.zeros_like(pos)
        planar = np.stack([diff.real, diff.imag], axis=-1)
        if self.same_radii:
            grad = gradient(planar, *self.radii[0])  # (3.12); 0 outside 2r < d < R
        else:
            grad = np.array([gradient(planar[b], R, r) for b, (R, r) in enumerate(self.radii)])
        grad = grad[..., 0] + 1j * grad[..., 1]
        if self.any_cone:
            vel_all = np.concatenate([self.v0, vel], axis=1)
            rel_v = vel_all[:, None, :] - vel[:, :, None]  # v_j - v_i
            near &= _cone_gate(diff, rel_v, self.r_col) | ~self.cone[:, None, None]
        return -np.where(near, grad, 0.0).sum(axis=2)  # (3.14), Algorithm 3

    def evaluate(self, t, Y, full=False):
        """``Ẏ`` (and, with ``full``, a dict of the signals at ``(t, Y)``)."""
        pos, vd, rh, vh, p, phi, integ, _ = self.parts(Y)
        fr, fa, f_term = self.formation(t)
        obs = Y[:, 4 * self.N:2 * self.nc].view(np.complex128)  # [r̂, v̂, p]
        u_f = self._formation_law(obs, rh, vh, fa, f_term)
        speed_d = np.abs(vd)
        heading = np.exp(1j * phi)
        v = self._speed(vd, speed_d, heading)
        vel = v * heading
        r0 = self.r0 + t * self.v0
        u_r = self.repulsion(r0, pos, vel) if self.any_repel else None
        u = self._input(u_f, u_r)
        vd_dot = self._clamped_rate(vd, speed_d, u)
        zd, direction, e, omega, integ_dot = self._heading_loop(vd, vd_dot, vh, p, integ,
                                                                heading, fa)
        if self.any_x_only:
            omega = np.where(self.x_only, 0.0, omega)
            integ_dot = np.where(self.x_only, 0.0, integ_dot)
            e = np.where(self.x_only, 0.0, e)
        dY = self._derivative(Y, obs, vh, p, vel, vd_dot, v, omega, integ_dot, fa)
        if not full:
            return dY
        phi_hat = np.angle(direction)
        phi_d = np.angle(zd)
        return dY, {"u": u, "u_r": np.zeros_like(u) if u_r is None else u_r, "v": v,
                    "omega": omega, "phi_d": phi_d, "phi_hat": phi_hat, "e_phi": e,
                    "f_r": np.broadcast_to(fr, u.shape), "r0": r0[:, 0]}

    def _formation_law(self, obs, rh, vh, fa, f_term):
        """``u_i^f`` of the formation law (3.7), in the weighted-link form of
        :mod:`sim_validate.model` (plus the offsets' acceleration ``ḟ_v`` when there is one)."""
        if self.shared_gains:
            u_f = f_term - obs[:, :2 * self.L] @ self.M
        else:
            u_f = f_term - (self.k_r * rh + self.k_v * vh) @ self.Wt
        if fa is not None:
            u_f = u_f + fa
        return u_f

    def _speed(self, vd, speed_d, heading):
        """The robots' speed ``v`` of (4.6) (projection or norm law; signed along x for the
        ``"x-only"`` runs of §4.7), saturated at ``v_max``."""
        if self.all_norm:
            v = np.minimum(speed_d, self.v_max)  # (4.6)
        else:
            projected = np.minimum(np.maximum((vd * heading.conj()).real, 0.0), self.v_max)
            v = np.where(self.norm, np.minimum(speed_d, self.v_max), projected)
        if self.any_x_only:  # §4.7: heading 0, signed speed along x
            v = np.where(self.x_only, np.minimum(np.maximum(vd.real, -self.v_max),
                                                 self.v_max), v)
        return v

    def _input(self, u_f, u_r):
        """``u_i = u_i^f + u_i^r`` of (3.15) (along x for ``"x-only"``), ``||u_i|| <= a_max``."""
        u = u_f if u_r is None else u_f + u_r  # (3.15)
        if self.any_x_only:
            u = np.where(self.x_only, u.real + 0j, u)
        if self.any_a_max:  # ||u_i|| <= a_max
            u_abs = np.abs(u)
            u = u * np.minimum(1.0, self.a_max / np.where(u_abs > 0, u_abs, 1.0))
        return u

    def _clamped_rate(self, vd, speed_d, u):
        """``v̇_d``: ``u`` less the anti-windup part that increases ``||v_d||`` near ``v_max``."""
        vd_dot = u
        if self.any_clamp:  # anti-windup of the velocity integrator
            ramp = self.clamp * np.minimum(np.maximum(
                (speed_d - _CLAMP_START * self.v_max) / ((1.0 - _CLAMP_START) * self.v_max),
                0.0), 1.0)
            if ramp.any():
                radial = np.maximum((vd.conj() * u).real, 0.0)
                vd_dot = u - ramp * radial / np.where(ramp > 0, speed_d, 1.0) ** 2 * vd
        return vd_dot

    def _heading_loop(self, vd, vd_dot, vh, p, integ, heading, fa):
        """The heading loop of §4.9: ``z_d``, the estimated heading's direction, the wrapped
        error ``e_φ``, ``ω`` and ``İ`` (back-calculation anti-windup)."""
        # Remark 44: φ_d = arg(v_d + ε e^{iφ_d,last}) is the heading of v_d (4.5) when
        # ||v_d|| >> ε and the last desired heading when v_d = 0
        zd = vd + self.eps * np.exp(1j * self.hold_d)
        zd_abs = np.abs(zd)
        zd_abs = np.where(zd_abs > 0, zd_abs, 1.0)
        phi_d_dot = (zd.conj() * vd_dot).imag / zd_abs**2  # d/dt arg(z_d)
        if self.any_observer:
            direction, e, omega, command = self._observer_heading(zd, phi_d_dot, vh, p, integ,
                                                                  fa)
        if not self.all_observer:
            true = self._true_heading(zd, phi_d_dot, integ, heading)
            if self.any_observer:
                sel = self.observer
                direction, e, omega, command = (np.where(sel, a, b) for a, b in zip(
                    (direction, e, omega, command), true))
            else:
                direction, e, omega, command = true
        integ_dot = self.KI * e + (omega - command) * self.inv_Tt  # back-calculation
        return zd, direction, e, omega, integ_dot

    def _observer_heading(self, zd, phi_d_dot, vh, p, integ, fa):
        """The PID of §4.9 on the heading ``φ̂`` of the estimated own velocity ``v̂_ii``:
        ``(direction e^{iφ̂}, e_φ, ω, the unsaturated command)``."""
        KP, KD, w_max = self.KP, self.KD, self.omega_max
        # φ̂ = arg(v̂_ii + ε e^{iφ̂_last}): the heading of v̂_ii, the last φ̂ at v̂_ii = 0
        vo = vh[:, self.own] + self.eps * np.exp(1j * self.hold_hat)
        vo_dot = -self.theta_sq * p[:, self.own]  # (3.6) on the own link
        if fa is not None:
            vo_dot = vo_dot + fa
        so = np.abs(vo)
        so = np.where(so > 0, so, 1.0)
        direction = vo / so
        phi_hat_dot = (vo.conj() * vo_dot).imag / so**2
        z = zd * direction.conj()
        e = np.arctan2(z.imag, z.real)  # wrapped φ_d - φ̂
        command = KP * e + integ + KD * (phi_d_dot - phi_hat_dot)
        omega = np.minimum(np.maximum(command, -w_max), w_max)
        return direction, e, omega, command

    def _true_heading(self, zd, phi_d_dot, integ, heading):
        """The PID of §4.9 on the true heading ``φ`` (an algebraic loop, solved in closed
        form): ``(direction e^{iφ}, e_φ, ω, the unsaturated command)``."""
        KP, KD, w_max = self.KP, self.KD, self.omega_max
        z = zd * heading.conj()
        e_t = np.arctan2(z.imag, z.real)
        # ω = sat(K_P e + I + K_D (φ̇_d - ω)) has the unique solution sat(ω*)
        omega_t = np.minimum(np.maximum((KP * e_t + integ + KD * phi_d_dot) / (1.0 + KD),
                                        -w_max), w_max)
        command_t = KP * e_t + integ + KD * (phi_d_dot - omega_t)
        return heading, e_t, omega_t, command_t

    def _derivative(self, Y, obs, vh, p, vel, vd_dot, v, omega, integ_dot, fa):
        """``Ẏ``: the robots (4.4), ``v̇_d``, the observers (3.5)-(3.6) with the predictor
        ``p = e^{-2θ(t - t_k)} (r̂(t_k) - r_j(t_k))``, ``φ̇ = ω``, ``İ`` and the path length."""
        N, L = self.N, self.L
        dY = np.empty_like(Y)
        dc = dY[:, :2 * self.nc].view(np.complex128)
        dc[:, :N] = vel  # (4.4)
        dc[:, N:2 * N] = vd_dot
        if self.shared_gains:
            dc[:, 2 * N:] = obs @ self.A_obs  # (3.5)-(3.6) and ṗ = -2θ p
        else:
            dc[:, 2 * N:2 * N + L] = vh - self.theta2 * p  # (3.5)
            dc[:, 2 * N + L:2 * N + 2 * L] = -self.theta_sq * p  # (3.6)
            dc[:, 2 * N + 2 * L:] = -self.theta2 * p
        if fa is not None:
            dc[:, 2 * N + L:2 * N + 2 * L] += fa @ self.Gt  # the feed-forward ḟ_j,v of (3.6)
        dr = dY[:, 2 * self.nc:]
        dr[:, :N] = omega
        dr[:, N:2 * N] = integ_dot
        dr[:, 2 * N:] = np.abs(v)
        if not self.alive.all():
            dY[~self.alive] = 0.0
        return dY

    def project(self, Y):
        """``v_d <- v_d min(1, v_max/||v_d||)`` for the runs with ``clamp_desired_velocity``.

        The clamped flow keeps ``||v_d|| <= v_max``; a single step with a very large ``u``
        (the repulsion near ``||r_ij|| = 2r``) could still overshoot, so the bound is enforced
        after every step.
        """
        if not self.any_clamp:
            return Y
        vd = self.parts(Y)[1]
        speed = np.abs(vd)
        over = self.clamp & (speed > self.v_max)
        if over.any():
            vd *= np.where(over, self.v_max / np.where(over, speed, 1.0), 1.0)
        return Y

    def reset(self, t, Y, link_indices):
        """Predictor restarts ``p_l = r̂_l - r_j(t_k)`` (true sampled positions)."""
        Y = Y.copy()
        pos, _, rh, _, p, _, _, _ = self.parts(Y)
        pos_all = np.concatenate([self.r0 + t * self.v0, pos], axis=1)
        p[:, link_indices] = rh[:, link_indices] - pos_all[:, self.send[link_indices]]
        return Y

    def distances(self, t, Y):
        """``||r_a - r_b||`` for every pair of agents, shape (B, P)."""
        pos_all = np.concatenate([self.r0 + t * self.v0, self.parts(Y)[0]], axis=1)
        return np.abs(pos_all[:, self.pair_a] - pos_all[:, self.pair_b])

    def closest(self, t, Y):
        """The smallest distance over the pairs of agents and its pair index, per member."""
        d = self.distances(t, Y)
        k = np.argmin(d, axis=1)
        return d[np.arange(self.B), k], k

    def pair_motion_bounds(self, scenarios):
        """Bounds ``(V, A)`` of ``||ṙ_a - ṙ_b||`` and ``||r̈_a - r̈_b||`` per member and pair,
        shape (B, P) each, from the limits of each scenario (``inf`` where there is none).

        A robot's velocity is ``v e_φ`` with ``|v| <= v_max``, ``|φ̇| = |ω| <= ω_max``; its
        acceleration ``v̇ e_φ + v ω e_φ⊥`` has ``|v ω| <= v_max ω_max`` and ``|v̇|`` bounded by
        ``|u| <= a_max`` (``law="norm"``: ``v = min(||v_d||, v_max)``; ``"x-only"``: ``ω = 0``)
        plus ``||v_d|| ω_max <= v_max ω_max`` for the projection law (``v_d · e_φ``), which
        needs the anti-windup clamp ``||v_d|| <= v_max``; ``||v̇_d|| <= ||u||`` (the clamp
        only removes a radial part).  The leader moves at constant velocity.
        """
        V_robot, A_robot, v_leader = [], [], []
        for sc in scenarios:
            turn = 0.0 if sc.motion == "x-only" else sc.v_max * sc.omega_max
            if sc.speed_law == "projection" and sc.motion != "x-only":
                v_dot = sc.a_max + turn if sc.clamp_desired_velocity else math.inf
            else:
                v_dot = sc.a_max
            V_robot.append(sc.v_max)
            A_robot.append(math.hypot(v_dot, turn))
            v_leader.append(sc.leader_speed)
        V_robot, A_robot, v_leader = (_column(x) for x in (V_robot, A_robot, v_leader))
        with_leader = (self.pair_a == 0)[None, :]
        V = np.where(with_leader, V_robot + v_leader, 2.0 * V_robot)
        A = np.where(with_leader, A_robot, 2.0 * A_robot)
        return V, A

    def update_hold(self, Y, link_indices):
        """Remark 44: at a sample of its own position, follower i stores ``φ_d`` and ``φ̂``."""
        followers = [self.own_of_link[int(k)] for k in link_indices if int(k) in self.own_of_link]
        if not followers:
            return
        _, vd, _, vh, _, _, _, _ = self.parts(Y)
        i = np.array(followers)
        zd = vd[:, i] + self.eps * np.exp(1j * self.hold_d[:, i])
        self.hold_d[:, i] = np.where(np.abs(zd) > 0, np.angle(zd), self.hold_d[:, i])
        vo = vh[:, self.own[i]] + self.eps * np.exp(1j * self.hold_hat[:, i])
        self.hold_hat[:, i] = np.where(np.abs(vo) > 0, np.angle(vo), self.hold_hat[:, i])


def _output_times(duration, dt):
    n = int(math.floor(duration / dt + 1e-9))
    t = np.minimum(np.arange(n + 1) * dt, duration)
    if duration - t[-1] > 1e-9 * dt:
        t = np.r_[t, duration]
    return t
