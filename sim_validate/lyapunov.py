"""The Lyapunov functions of Appendix A along simulated trajectories, and the bound (2.23).

For a simulated run this module evaluates, at every output instant,

* ``V̄_c = η_c^T (Ω ⊗ Q) η_c`` (A.4) with ``η_c = [ē_1; ...; ē_N]``, ``ē_i = Γ_λ e_i``,
  ``e_i = x_i - f_i - x_0`` and ``Γ_λ = diag(λ² I_m, λ I_m)``;
* ``V_o(x̄_ij) = x̄_ij^T P x̄_ij`` (A.5) with ``x̄_ij = Δ_θ x̃_ij``, ``x̃_ij = x̂_ij - x_j``,
  ``Δ_θ = diag(I_m, I_m/θ)``, and ``V̄_o = Σ s_ij V_o(x̄_ij)`` (A.6) over the active links —
  the own-measurement links ``(i, i)`` included (``s_ii = 1``: follower i receives its own
  position, and the control law uses ``x̂_ii``);
* their time derivatives, computed exactly from the closed-loop right-hand side at that instant
  (right derivatives at sampling instants, where the predictor jumps):
  ``d/dt V̄_c = 2 Σ_i ω_i ē_i^T Q Γ_λ ė_i`` with ``ė_i = [v_i - f_iv - v_0; u_i - ḟ_iv - u_0]``
  and ``d/dt V_o = 2 x̄^T P Δ_θ x̃̇`` with ``x̃̇_ij = [v̂_ij - 2θ p_ij - v_j; -θ² p_ij - ũ_j]``,
  ``ũ_j = u_j - ḟ_{j,v}`` (``u_0`` for the leader);
* the delay term ``∫_{t-τ_M}^t sqrt(V̄_o(s)) ds`` of (A.30), by the trapezoidal rule on the
  output grid (exact up to ``O(dt²)``; use a fine ``output_dt`` when it matters), with
  ``V̄_o = 0`` before ``t = 0``.

:func:`bound_2_23` compares ``Σ ||e_i(t)||`` with the right-hand side of (2.23) built from the
constants a :class:`synth.theorem24.Theorem24Result` reports.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from synth.riccati import observer_controller_matrices
from synth.theorem24 import Theorem24Result, gain_quantities

from .model import Gains
from .result import SimulationResult

__all__ = ["LyapunovSeries", "lyapunov_series", "bound_2_23", "bound_constants", "BoundCheck",
           "control_inputs", "delay_integral"]


def control_inputs(result: SimulationResult) -> NDArray[np.float64]:
    """``ũ_i = u_i - ḟ_{i,v}`` of every follower at the output instants, shape (K, N, m).

    From (3.7): ``ũ_i = -c̄ Σ_l w_l (λ² (r̂_l - f_{j,r}) + 2 λ (v̂_l - f_{j,v}))`` over the links
    ``l = (i, j)`` with their current weights (``f_0 = 0``).

    A deliberate second implementation of the control law, vectorised over the output
    instants of a result (the certified loop's is :func:`synth.certify.loop.consensus_loop`);
    ``tests/test_one_model.py`` ties the two (relative 1e-12).
    """
    model = result.model
    g = model.gains
    K, N, m = result.t.size, result.N, result.m
    senders = model.senders
    fr = np.zeros((K, model.n_links, m))
    fv = np.zeros((K, model.n_links, m))
    fol = senders > 0
    fr[:, fol] = result.f_r[:, senders[fol] - 1]
    fv[:, fol] = result.f_v[:, senders[fol] - 1]
    if result.switching is None:
        w = np.broadcast_to(model.weights[0], (K, model.n_links))
    else:
        w = model.weights[result.switching.mode_at(result.t)]
    rel_r = np.nan_to_num(result.r_hat - fr)
    rel_v = np.nan_to_num(result.v_hat - fv)
    terms = w[:, :, None] * (g.lam**2 * rel_r + 2 * g.lam * rel_v)
    u = np.zeros((K, N, m))
    np.add.at(u, (slice(None), model.receivers - 1), terms)  # type: ignore[arg-type]  # stub
    return -g.cbar * u


@dataclass
class LyapunovSeries:
    """``V̄_c``, ``V̄_o``, their derivatives and the delay integral at the output instants."""

    t: np.ndarray
    Vc: np.ndarray
    Vo: np.ndarray
    dVc: np.ndarray
    dVo: np.ndarray
    Vo_links: np.ndarray
    dVo_links: np.ndarray
    delay_integral: np.ndarray
    tau_M: float

    @property
    def sqrt_Vc(self) -> NDArray[np.float64]:
        """``sqrt(V̄_c)``."""
        return np.sqrt(self.Vc)

    @property
    def sqrt_Vo(self) -> NDArray[np.float64]:
        """``sqrt(V̄_o)``."""
        return np.sqrt(self.Vo)


def lyapunov_series(result: SimulationResult, omega: NDArray[np.float64] | Sequence[ArrayLike],
                    tau_M: float | None = None) -> LyapunovSeries:
    """Evaluate (A.4)–(A.6) and their derivatives along ``result``.

    Parameters
    ----------
    result : SimulationResult
    omega : array_like, shape (N,) or list of such (one per topology of a switching set)
        The diagonal of Ω (of Ω^σ for switching: V̄_c^σ(t) of (B.7)).
    tau_M : float, optional
        Window of the delay integral (default: the scenario's τ_M).

    Returns
    -------
    LyapunovSeries
    """
    model = result.model
    g = model.gains
    theta, lam = float(g.theta), float(g.lam)
    mats = observer_controller_matrices(1)
    P, Q = mats.P, mats.Q
    K, N = result.t.size, result.N
    tau_M = result.scenario.tau_M if tau_M is None else tau_M
    # tracking errors e_i and their derivatives
    er = result.r[:, 1:] - result.f_r - result.r[:, :1]
    ev = result.v[:, 1:] - result.f_v - result.v[:, :1]
    u = control_inputs(result)
    u0 = result.u0[:, None, :]
    der = ev
    dev = u - u0
    eb_r, eb_v = lam**2 * er, lam * ev  # Γ_λ e
    deb_r, deb_v = lam**2 * der, lam * dev
    if result.switching is None:
        w = np.broadcast_to(np.asarray(omega, dtype=float), (K, N))
    else:
        table = np.array([np.asarray(o, dtype=float) for o in omega])
        w = table[result.switching.mode_at(result.t)]
    quad = P_quad(Q, eb_r, eb_v, eb_r, eb_v)
    Vc = np.sum(w * quad, axis=1)
    dVc = 2 * np.sum(w * P_quad(Q, eb_r, eb_v, deb_r, deb_v), axis=1)
    # observer errors
    senders = model.senders
    xr = result.r_hat - result.r[:, senders]
    xv = result.v_hat - result.v[:, senders]
    u_all = np.concatenate([result.u0[:, None, :], u], axis=1)  # index 0: leader
    dxr = result.v_hat - 2 * theta * result.predictor - result.v[:, senders]
    dxv = -theta**2 * result.predictor - u_all[:, senders]
    xb_r, xb_v = xr, xv / theta
    dxb_r, dxb_v = dxr, dxv / theta
    Vo_links = P_quad(P, xb_r, xb_v, xb_r, xb_v)
    dVo_links = 2 * P_quad(P, xb_r, xb_v, dxb_r, dxb_v)
    Vo = np.nansum(Vo_links, axis=1)
    dVo = np.nansum(dVo_links, axis=1)
    delay = delay_integral(result.t, np.sqrt(np.maximum(Vo, 0.0)), tau_M)
    return LyapunovSeries(result.t, Vc, Vo, dVc, dVo, Vo_links, dVo_links, delay, tau_M)


def P_quad(M, ar, av, br, bv):
    """``Σ_c [a_r; a_v]^T M [b_r; b_v]`` over the spatial components (M is 2 x 2)."""
    return np.sum(M[0, 0] * ar * br + M[0, 1] * ar * bv + M[1, 0] * av * br + M[1, 1] * av * bv,
                  axis=-1)


def delay_integral(t: NDArray[np.float64], f: NDArray[np.float64],
                   window: float) -> NDArray[np.float64]:
    """``∫_{t - window}^t f`` on the grid ``t`` (trapezoid, linear interpolation at the left
    end, ``f = 0`` before the first instant).

    Used by :func:`lyapunov_series` (the integral of √V_o over the last τ_M) and by
    :mod:`proofs_check.checks.trajectories`.
    """
    F = np.concatenate([[0.0], np.cumsum(np.diff(t) * (f[1:] + f[:-1]) / 2)])
    left = t - window
    F_left = np.interp(left, t, F, left=0.0)
    return F - F_left


@dataclass
class BoundCheck:
    """Observed ``Σ ||e_i||`` against the right-hand side of (2.23).

    Attributes
    ----------
    applies : bool
        Whether the gains are inside the region that Theorem 24 certifies (if not, the bound is
        evaluated anyway, for falsification, but claims nothing).
    worst_ratio : float
        ``max_t observed / claimed``; above 1 the bound is violated.
    worst_time : float
    claimed, observed : ndarray
    alpha : float
        α of (2.23) for this run's initial state, ``(W_0 - k/σ)/(λ l_1)`` (A.51).
    """

    applies: bool
    worst_ratio: float
    worst_time: float
    claimed: np.ndarray
    observed: np.ndarray
    alpha: float = float("nan")

    def as_dict(self) -> dict[str, Any]:
        """The check as a JSON-ready dict."""
        return {"applies": self.applies, "worst_ratio": self.worst_ratio,
                "worst_time": self.worst_time, "holds": bool(self.worst_ratio <= 1.0),
                "alpha": self.alpha}


def bound_constants(theorem: Theorem24Result, gains: Gains) -> dict[str, Any]:
    """What :func:`bound_2_23` needs from a Theorem24Result, as a small picklable dict.

    ``omega`` (Ω of the certificate), ``k2`` (A.36), ``l1`` (A.46) and ``applies`` (whether the
    gains satisfy (2.20)–(2.22) with the certificate's constants).
    """
    omega: Any = theorem.omega  # a synth.omega result (typed ``object`` there)
    return {"omega": np.asarray(omega.omega, dtype=float),
            "base": theorem.gain_independent_values, "formulas": theorem.formulas,
            "applies": bool(theorem.is_admissible(float(gains.theta), float(gains.lam),
                                                  float(gains.cbar)))}


def bound_2_23(result: SimulationResult,
               theorem: Theorem24Result | dict[str, Any]) -> BoundCheck:
    """Check (2.23) along ``result`` with the constants of ``theorem``.

    ``theorem`` is a :class:`synth.theorem24.Theorem24Result` or the dict of
    :func:`bound_constants`; its formula set supplies ``k`` of (A.40) and the factor of (A.45)
    (``λ l_1`` as printed, ``min(λ, λ²) l_1`` corrected).  The right-hand side is the
    comparison-lemma bound of Lemma 16 carried through (A.44)–(A.52): with ``ε = λ/θ``,
    ``σ = λ/8``, ``k = k_2 ε θ δ0`` (A.40, as printed) and
    ``W_0 = sqrt(V̄_c(0)) + ε^{3/2} θ² sqrt(V̄_o(0))`` (the functional (2.8) at ``t = 0``, no
    history),

    .. math::  Σ ||e_i(t)|| <= \\frac{W_0 e^{-σ t} + (k/σ)(1 - e^{-σ t})}{λ l_1}
               = α e^{-λ t/8} + β δ_0 / λ,

    i.e. ``α = (W_0 - k/σ)/(λ l_1)`` (A.51) and ``β = 8 k_2 / l_1`` (A.52).
    """
    sc = result.scenario
    g = sc.gains
    consts = theorem if isinstance(theorem, dict) else bound_constants(theorem, g)
    theta, lam = float(g.theta), float(g.lam)
    series = lyapunov_series(result, consts["omega"])
    at = gain_quantities(consts["formulas"], consts["base"], theta, lam, sc.delta0)
    eps = lam / theta
    sigma = lam / 8.0
    k = at["lemma16_k"]  # (A.40)
    W0 = np.sqrt(series.Vc[0]) + eps**1.5 * theta**2 * np.sqrt(series.Vo[0])
    decay = np.exp(-sigma * result.t)
    claimed = (W0 * decay + (k / sigma) * (1 - decay)) / at["l1_lambda"]  # (A.44)-(A.45)
    observed = result.total_tracking_error()
    ratio = observed / claimed
    worst = int(np.nanargmax(ratio))
    alpha = (W0 - k / sigma) / at["l1_lambda"]  # (A.51)
    return BoundCheck(consts["applies"], float(ratio[worst]), float(result.t[worst]), claimed,
                      observed, float(alpha))
