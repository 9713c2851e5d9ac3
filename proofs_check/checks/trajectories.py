"""Falsification of the proof's differential inequalities along simulated closed loops.

Three runs of the default example (Figure 2.3 graph, sinusoidal leader input
``u0 = 0.0625 sin(0.25 t)``, random asynchronous sampling, random initial states):

``certified``
    the gains Theorem 24 certifies at ``τ_M = 0.1 s`` (``synth gains``, corrected formulas);
``certified-fast``
    the gains it certifies at ``τ_M = 1e-4 s`` (θ of order 5, so the observer terms are
    exercised);
``thesis``
    the gains the thesis simulates with, ``(θ, λ, c̄) = (13, 1.2, 1)`` — outside the
    hypotheses (2.20)–(2.22), so a failure there refutes nothing; it is reported for
    information.

Along each run the Lyapunov functions of (A.4)–(A.6) and their exact derivatives are
evaluated by :func:`sim_validate.lyapunov.lyapunov_series`, the delay integrals by the
trapezoidal rule on a grid of ``τ_M/100`` (relative error far below the tolerance ``1e-6`` used
here), and each claimed inequality ``L <= R`` is checked at every output instant; the worst ratio
is reported with :func:`proofs_check.checks.numeric.ratio`.  A failure on a certified run is a
refutation and its trajectory is saved as evidence.
"""

import math
from typing import Any

import numpy as np

from ..context import Context
from ..registration import REFUTED, VERIFIED, CheckResult, check

__all__ = ["RUNS", "run_series"]

#: Relative tolerance of the trajectory checks (the delay integrals are approximated).
TOLERANCE = 1e-6

RUNS: dict[str, dict[str, Any]] = {
    "certified": {"tau_M": 0.1, "tau_m": 0.01, "duration": 2.0, "output_dt": 1e-3},
    "certified-fast": {"tau_M": 1e-4, "tau_m": 5e-5, "duration": 0.03, "output_dt": 1e-6},
    "thesis": {"tau_M": 0.1, "tau_m": 0.01, "duration": 2.0, "output_dt": 1e-3,
               "gains": (13.0, 1.2, 1.0)},
}


def _delay(t, f, window):
    """∫_{t-window}^t f (trapezoid, zero history) for every column of f."""
    from sim_validate.lyapunov import delay_integral

    f = np.atleast_2d(f.T).T
    return np.stack([delay_integral(t, f[:, k], window) for k in range(f.shape[1])], axis=1)


def run_series(ctx: Context, name: str) -> dict[str, Any]:
    """Simulate run ``name`` of :data:`RUNS` and evaluate everything the checks need (cached)."""
    key = ("series", name)
    if key in ctx._simulations:
        return ctx._simulations[key]
    from sim_validate.lyapunov import lyapunov_series
    from sim_validate.model import Gains
    from sim_validate.scenario import Scenario, random_initial_state
    from sim_validate.signals import LeaderInput
    from synth.formulas import get_formula_set

    spec = RUNS[name]
    thm = ctx.theorem24("corrected", tau_M=spec["tau_M"])
    if "gains" in spec:
        theta, lam, cbar = spec["gains"]
    else:
        g = thm.gains
        theta, lam, cbar = g["theta"], g["lambda"], g["cbar"]
    net = ctx.network
    r, v = random_initial_state(net.N, 1, 3)
    sc = Scenario([net], Gains(theta, lam, cbar), spec["tau_m"], spec["tau_M"],
                  spec["duration"], spec["output_dt"], np.zeros(1), np.ones(1),
                  LeaderInput.sinusoid(0.0625, 0.25), r, v, seed=1)
    res = ctx.simulate(("run", name), sc)
    S = lyapunov_series(res, thm.omega.omega)
    # constants at the run's gains (k1, k4, k5 depend on cbar)
    base = {k: thm.values[k] for k in ("N", "h_max", "H_norm", "lambda_min_P", "lambda_max_P",
                                       "lambda_min_Q", "lambda_max_Q", "K_o_norm", "K_c_norm",
                                       "omega_max", "omega_min", "rho", "tau_M")}
    base.update(cbar=cbar, theta=theta, lam=lam, delta0=0.0625)
    consts = {}
    for fs in ("thesis", "corrected"):
        consts[fs] = get_formula_set(fs).evaluate(
            ("k1", "k2", "k2_bar", "k3", "k3_bar", "k4", "k4_bar", "k5", "k5_bar", "k6",
             "k6_bar", "lemma16_c", "lemma16_k", "l1_lambda", "epsilon_star", "cbar_min",
             "theta_max"), base)
    admissible = (cbar >= consts["corrected"]["cbar_min"]
                  and theta < consts["corrected"]["theta_max"]
                  and lam < consts["corrected"]["epsilon_star"] * theta)
    out = {"name": name, "result": res, "series": S, "consts": consts, "gains": (theta, lam, cbar),
           "admissible": admissible, "tau_M": spec["tau_M"], "theorem": thm,
           "link_delay": _delay(res.t, np.sqrt(np.maximum(S.Vo_links, 0.0)), spec["tau_M"])}
    ctx._simulations[key] = out
    return out


def ratios(L, R):
    """Vectorised :func:`proofs_check.checks.numeric.ratio`; ``L > R`` within
    ``TOLERANCE (|L| + |R|)`` counts as equality (ratio 1), and NaN marks instants where either
    side is not finite."""
    L = np.asarray(L, dtype=float)
    R = np.asarray(R, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(R > 0, L / R, np.where(L < 0, R / L, np.where(L <= 0, 1.0, np.inf)))
        # within the tolerance of equality: count as equality (ratio 1)
        near = (L > R) & (L - R <= TOLERANCE * (np.abs(L) + np.abs(R)))
    out = np.where(near, 1.0, out)
    out[~(np.isfinite(L) & np.isfinite(R))] = np.nan
    return out


def _worst(L, R):
    r = ratios(L, R)
    if not np.isfinite(np.nan_to_num(r, nan=-np.inf)).any() and not np.isinf(r).any():
        return -math.inf, 0
    flat = np.nan_to_num(r.ravel(), nan=-np.inf)
    at = int(np.argmax(flat))
    return float(flat[at]), at


def _verdict(ctx, check_id, refs, evaluate, erratum=None, formulas="corrected"):
    """Evaluate ``evaluate(run) -> (L, R, t)`` on every run; refute on certified runs only."""
    lines, refuted, worst_certified = [], None, -math.inf
    for name in RUNS:
        run = run_series(ctx, name)
        L, R = evaluate(run, formulas)
        worst, at = _worst(L, R)
        t = run["result"].t
        t_at = t[np.unravel_index(at, np.shape(L))[0]] if np.ndim(L) > 1 else t[at]
        tag = "certified" if run["admissible"] else "outside the hypotheses"
        lines.append(f"{name} ({tag}): worst {worst:.4g} at t = {t_at:.4g}")
        if run["admissible"]:
            worst_certified = max(worst_certified, worst)
            if worst > 1 and refuted is None:
                refuted = (name, worst, t_at)
    detail = "; ".join(lines)
    if refuted is not None:
        name, worst, t_at = refuted
        run = run_series(ctx, name)
        path = ctx.save_evidence(f"{check_id}-{name}", t=run["result"].t, Vc=run["series"].Vc,
                                 Vo=run["series"].Vo, r=run["result"].r,
                                 r_hat=run["result"].r_hat, gains=np.array(run["gains"]))
        return CheckResult(REFUTED, f"{refs} violated on a certified run ({name}, t = "
                           f"{t_at:.4g}): {detail}", float(worst), erratum, path)
    return CheckResult(VERIFIED, f"{refs} held along the certified runs ({detail})",
                       float(worst_certified))


@check("traj-A.16", ("(A.16)",), "trajectory")
def _A16(ctx):
    """(A.16) along the closed loop."""
    def ev(run, formulas):
        S, c = run["series"], run["consts"][formulas]
        theta, lam, _ = run["gains"]
        R = (-lam * S.Vc + 2 * c["k1"] * lam * (lam * theta) * np.sqrt(S.Vc * S.Vo)
             + 2 * c["k2_bar"] * lam * 0.0625 * np.sqrt(S.Vc))
        return S.dVc, R
    return _verdict(ctx, "traj-A.16", "(A.16)", ev)


@check("traj-A.26", ("(A.26)", "(A.27)"), "trajectory")
def _A26(ctx):
    """(A.26)-(A.27) link by link (first lines, with ∫√V_o(x̄_ij))."""
    def ev(run, formulas):
        S, c = run["series"], run["consts"][formulas]
        theta, lam, _ = run["gains"]
        links = run["result"].links
        Vl = np.maximum(S.Vo_links, 0.0)
        sq = np.sqrt(Vl)
        R = np.empty_like(Vl)
        for k, (i, j) in enumerate(links):
            base = (-theta * Vl[:, k]
                    + 2 * theta**2 * c["k3_bar"] * sq[:, k] * run["link_delay"][:, k])
            if j == 0:
                R[:, k] = base + 2 * c["k6_bar"] / theta * 0.0625 * sq[:, k]
            else:
                own = sum(sq[:, q] for q, (a, _) in enumerate(links) if a == j)
                R[:, k] = (base + 2 * c["k4_bar"] / theta * sq[:, k] * np.sqrt(S.Vc)
                           + 2 * c["k5_bar"] / theta * (lam * theta) * sq[:, k] * own)
        return S.dVo_links, R
    return _verdict(ctx, "traj-A.26", "(A.26)-(A.27)", ev)


@check("traj-A.30", ("(A.30)", "(A.31)"), "trajectory")
def _A30(ctx):
    """(A.30)-(A.31) for V̄_o along the closed loop."""
    def ev(run, formulas):
        S, c = run["series"], run["consts"][formulas]
        theta, lam, _ = run["gains"]
        R = (-theta * S.Vo + 2 * theta**2 * c["k3"] * np.sqrt(S.Vo) * S.delay_integral
             + 2 * lam * c["k5"] * S.Vo + 2 * c["k4"] / theta * np.sqrt(S.Vo * S.Vc)
             + 2 * c["k6"] / theta * 0.0625 * np.sqrt(S.Vo))
        return S.dVo, R
    return _verdict(ctx, "traj-A.30", "(A.30)-(A.31)", ev)


def _lemma16_terms(run, formulas):
    S, c = run["series"], run["consts"][formulas]
    theta, lam, _ = run["gains"]
    eps = lam / theta
    w = eps**1.5 * theta**2
    v1sq, v2sq = np.sqrt(S.Vc), w * np.sqrt(S.Vo)
    dv = S.dVc / (2 * np.sqrt(S.Vc)) + w * S.dVo / (2 * np.sqrt(S.Vo))
    integral = w * S.delay_integral  # ∫ v2^2 over [t - tau_M, t]
    a, b = lam / 4, theta / 4
    return v1sq, v2sq, dv, integral, a, b, c["lemma16_c"], c["lemma16_k"]


@check("traj-2.1", ("(2.1)", "Lemma 16", "Step 5 of Appendix A"), "trajectory")
def _hypothesis(ctx):
    """Lemma 16's hypothesis (2.1) with Step 5's a, b, c, k (corrected (A.39), (A.40))."""
    def ev(run, formulas):
        v1sq, v2sq, dv, integral, a, b, c, k = _lemma16_terms(run, formulas)
        return dv, -a * v1sq - b * v2sq + c * integral + k
    return _verdict(ctx, "traj-2.1", "(2.1) with c = k3 theta^2, k = (k2_bar + sqrt(eps) k6) "
                    "eps theta delta0", ev)


@check("traj-2.1-printed", ("(2.1)", "(A.39)", "(A.40)"), "trajectory")
def _hypothesis_printed(ctx):
    """Lemma 16's hypothesis (2.1) with c and k exactly as printed in (A.39)-(A.40)."""
    def ev(run, formulas):
        v1sq, v2sq, dv, integral, a, b, c, k = _lemma16_terms(run, "thesis")
        return dv, -a * v1sq - b * v2sq + c * integral + k
    return _verdict(ctx, "traj-2.1-printed", "(2.1) with the printed c of (A.39)", ev,
                    erratum="E-A.39", formulas="thesis")


@check("traj-2.2", ("(2.2)", "(A.44)", "Lemma 16"), "trajectory")
def _conclusion(ctx):
    """Lemma 16's conclusion (2.2) / (A.44) along the closed loop."""
    def ev(run, formulas):
        v1sq, v2sq, _, _, a, b, c, k = _lemma16_terms(run, formulas)
        sigma = min(a, b) / 2
        t = run["result"].t
        W0 = v1sq[0] + v2sq[0]
        decay = np.exp(-sigma * t)
        return v1sq + v2sq, W0 * decay + (k / sigma) * (1 - decay)
    return _verdict(ctx, "traj-2.2", "(2.2) / (A.44)", ev)


@check("traj-2.23", ("(2.23)", "Theorem 24"), "trajectory")
def _bound(ctx):
    """The bound (2.23) with the corrected formulas (E-A.45, E-step5-k)."""
    from sim_validate.lyapunov import bound_2_23

    def ev(run, formulas):
        check = bound_2_23(run["result"], ctx.theorem24(formulas, tau_M=run["tau_M"]))
        return check.observed, check.claimed
    return _verdict(ctx, "traj-2.23", "(2.23) corrected", ev)


@check("traj-2.23-printed", ("(2.23)", "(A.45)", "Theorem 24"), "trajectory")
def _bound_printed(ctx):
    """The bound (2.23) exactly as printed (formula set 'thesis')."""
    from sim_validate.lyapunov import bound_2_23

    def ev(run, formulas):
        check = bound_2_23(run["result"], ctx.theorem24("thesis", tau_M=run["tau_M"]))
        return check.observed, check.claimed
    return _verdict(ctx, "traj-2.23-printed", "(2.23) as printed", ev, erratum="E-A.45",
                    formulas="thesis")
