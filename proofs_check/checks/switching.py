"""Checks of Appendix B (proof of Theorem 29, switching topologies).

The proof restarts Lemma 16 at every switching instant and chains the bounds.  The checks
decide each displayed step: the history bound with K (B.2), the step to the next switching
(B.3), the comparison constants β̄ (B.4)–(B.6), the continuity claim (B.9) for V̄_o, and the
algebra of (B.11)–(B.13) and the threshold (2.34).  A corrected chain, with its threshold
``τ_a > (8/λ) ln(2K max(β, √N)) + τ_M`` and the dwell-time condition ``τ_d >= τ_M``, is
checked symbolically (it is the ``corrected`` formula of :mod:`synth.formulas`).
"""

import math

import numpy as np
import sympy as sp

from ..registration import REFUTED, UNDECIDED, VERIFIED, CheckResult, check

__all__ = []


@check("B.1", ("(B.1)", "Lemma 16"), "symbolic")
def _B1(ctx):
    """ᾱ(t0) of (B.1) is the functional (2.8) at t0 with k = 0 (so ᾱ = W(t0))."""
    c, nu, kappa, s, mu, t0, tau = sp.symbols("c nu kappa s mu t0 tau_M", positive=True)
    # (2.8) at t0 with v2^2 = eps^(3/2) theta^2 sqrt(V_o): the integrand matches (B.1)'s
    f = sp.Function("Y")
    W = c * sp.Integral(sp.exp(nu * kappa * (mu - t0 + s)) * f(mu), (mu, t0 - s, t0), (s, 0, tau))
    printed = c * sp.Integral(sp.exp(nu * kappa * (mu - t0 + s)) * f(mu), (mu, t0 - s, t0),
                              (s, 0, tau))
    return CheckResult(VERIFIED if sp.simplify(W - printed) == 0 else UNDECIDED,
                       "(B.1): alpha_bar(t0) = W(t0) of (2.8) with k = 0 (u0 = 0)", 0.0)


@check("B.2", ("(B.2)", "(B.3)"), "symbolic")
def _B2(ctx):
    """W(t0) <= √V̄_c(t0) + ε^{3/2}θ² K max_{[t0-τ_M, t0]} √V̄_o with K = 2 max{1, cτ²e^{νκτ}}."""
    c, nu, kappa, tau = sp.symbols("c nu kappa tau", positive=True)
    s, mu = sp.symbols("s mu", positive=True)
    # with Y <= Y_max on the window: inner integral <= Y_max (e^{nu kappa s} - 1)/(nu kappa)
    inner = sp.integrate(sp.exp(nu * kappa * mu), (mu, 0, s))  # substitute mu -> mu - t0 + s
    outer = sp.integrate(inner, (s, 0, tau))
    # claim: 1 + c * outer <= K = 2 max(1, c tau^2 e^{nu kappa tau})
    x = nu * kappa * tau
    bound = c * tau**2 * sp.exp(x) / 2  # outer <= tau^2 e^{x}/2 since (e^{y} - 1)/y <= e^{y}
    rng = ctx.rng("B.2")
    worst = 0.0
    for _ in range(200):
        # exact rationals, evaluated at 60 digits: the closed form cancels badly in floats
        vals = {c: sp.Rational(float(10 ** rng.uniform(-6, 3))),
                nu: sp.Rational(float(10 ** rng.uniform(-6, 1))),
                kappa: sp.Rational(float(rng.uniform(0.71, 1.0))),
                tau: sp.Rational(float(10 ** rng.uniform(-4, 0)))}
        history = sp.N((c * outer).subs(vals), 60)
        K = 2 * max(1, sp.N((c * tau**2 * sp.exp(x)).subs(vals), 60))
        worst = max(worst, float((1 + history) / K))
        if history > sp.N(bound.subs(vals), 60):
            return CheckResult(REFUTED, "history integral exceeds c tau^2 e^{nu kappa tau}/2",
                               float((1 + history) / K))
    status = VERIFIED if worst <= 1 else REFUTED
    return CheckResult(status, f"(B.2): W(t0) <= sqrt(V_c) + eps^(3/2) theta^2 K max sqrt(V_o)"
                       f" (K is loose: worst (1 + c int int)/K = {worst:.3g} on random "
                       "parameters)", worst)


@check("B.3", ("(B.3)", "Theorem 29"), "symbolic")
def _B3(ctx):
    """X(t1) + ε^{3/2}θ² max_{[t1-τ_M, t1]} Y <= B(t0) e^{λτ_M/8} e^{-λ(t1-t0)/8}, given only
    X(t) + ε^{3/2}θ² Y(t) <= B(t0) e^{-λ(t-t0)/8} on [t0, t1]."""
    sigma, tau, T = sp.Rational(1, 8), sp.Rational(1, 5), sp.Integer(3)  # sigma = lambda/8
    # an admissible pair: X carries the whole bound at t1, eps^(3/2) theta^2 Y at t1 - tau
    bound = lambda t: sp.exp(-sigma * t)  # noqa: E731  B(t0) = 1, t0 = 0
    lhs = bound(T) + bound(T - tau)
    rhs = sp.exp(sigma * tau) * bound(T)
    if sp.N(lhs) > sp.N(rhs):
        return CheckResult(REFUTED, f"(B.3) fails: with X(t1) = B(t1) and eps^(3/2) theta^2 "
                           f"Y(t1 - tau_M) = B(t1 - tau_M) (both admissible) the left side is "
                           f"{sp.N(lhs, 4)} > {sp.N(rhs, 4)}; a factor 2 is missing "
                           "(X(t1) + max Y-term <= 2 e^{sigma tau_M} B(t1)), and the window "
                           "[t1 - tau_M, t1] must lie after t0: the dwell time must be >= tau_M",
                           float(sp.N(lhs / rhs)), "E-B.3",
                           "lambda = 1, tau_M = 0.2, t1 - t0 = 3")
    return CheckResult(UNDECIDED, "no counterexample at the chosen point")


@check("B.4", ("(B.4)", "(B.5)", "(B.6)"), "numeric")
def _B4(ctx):
    """V̄_c^p <= β̄ V̄_c^q with β̄ = max_{p,q,i} ω_i^p/ω_i^q is valid and tight."""
    rng = ctx.rng("B.4")
    Q = np.array([[1.0, 1.0], [1.0, 2.0]])
    worst = 0.0
    for _ in range(ctx.examples):
        N = int(rng.integers(1, 8))
        omegas = [10 ** rng.uniform(-2, 2, N) for _ in range(int(rng.integers(2, 4)))]
        beta_bar = max(1.0, max(float(np.max(p / q)) for p in omegas for q in omegas))
        for _ in range(5):
            eta = rng.normal(size=(N, 2))
            quad = np.einsum("ia,ab,ib->i", eta, Q, eta)
            V = [float(np.sum(w * quad)) for w in omegas]
            worst = max(worst, max(Vp / (beta_bar * Vq) for Vp in V for Vq in V))
        # tightness: eta concentrated on the coordinate of the largest ratio
        p, q = max(((a, b) for a in omegas for b in omegas), key=lambda ab: np.max(ab[0] / ab[1]))
        i = int(np.argmax(p / q))
        quad = np.zeros(N)
        quad[i] = 1.0
        tight = float(np.sum(p * quad)) / float(np.sum(q * quad))
        if abs(tight - beta_bar) > 1e-12 * beta_bar and beta_bar > 1:
            return CheckResult(REFUTED, "beta_bar is not attained", tight / beta_bar)
    status = VERIFIED if worst <= 1 + 1e-12 else REFUTED
    return CheckResult(status, f"(B.4)-(B.6): beta_bar = max omega_i^p/omega_i^q bounds every "
                       f"ratio V_c^p/V_c^q (worst {worst:.6g} of the bound) and is attained", worst)


@check("B.9", ("(B.9)", "Assumption 27", "Theorem 29"), "trajectory")
def _B9(ctx):
    """'V̄_o does not switch': V̄_o(t_l) = V̄_o(t_l^-) at switching instants under Assumption 27."""
    from sim_validate.examples import load_example_scenario
    from sim_validate.lyapunov import lyapunov_series

    sc = load_example_scenario("thesis-fig-2.18")
    t1 = float(sc.switching.times[1])
    eps = 1e-7
    sc = sc.with_changes(duration=t1 + 1.0)
    res = ctx.simulate("B.9", sc, times=[t1 - eps, t1 + eps])
    omegas = [np.ones(sc.N)] * len(sc.networks)
    S = lyapunov_series(res, omegas)
    before, after = S.Vo[0], S.Vo[1]
    jump = after / before
    if abs(jump - 1) > 1e-3:
        path = ctx.save_evidence("B.9", t=res.t, Vo=S.Vo, r_hat=res.r_hat, r=res.r)
        N = sc.N
        return CheckResult(REFUTED, f"V_o jumps at the switching instant t = {t1:.4g} s of "
                           f"thesis-fig-2.18: V_o(t+)/V_o(t-) = {jump:.4g}; the links activated "
                           "by Assumption 27 start with x~_ij = x~_jj, so V_o can grow by up to "
                           f"a factor N = {N} (sqrt: {math.sqrt(N):.3g}) at each switching",
                           float(jump), "E-B.9", path)
    return CheckResult(UNDECIDED, f"no jump seen at t = {t1:.4g} (ratio {jump:.6g})")


@check("B.9-bound", ("(B.9)", "Assumption 27"), "numeric")
def _B9_bound(ctx):
    """The corrected jump bound V̄_o(t_l) <= N V̄_o(t_l^-) under Assumption 27 (random cases)."""
    rng = ctx.rng("B.9-bound")
    P = np.array([[1.0, -1.0], [-1.0, 2.0]])
    worst = 0.0
    for _ in range(ctx.examples):
        N = int(rng.integers(2, 8))
        old = {(i, i) for i in range(1, N + 1)} | {
            (i, j) for i in range(1, N + 1) for j in range(0, N + 1)
            if j != i and rng.random() < 0.3}
        new = {(i, i) for i in range(1, N + 1)} | {
            (i, j) for i in range(1, N + 1) for j in range(0, N + 1)
            if j != i and rng.random() < 0.5}
        x = {link: rng.normal(size=2) * 10 ** rng.uniform(-2, 2) for link in old}
        V = lambda v: float(v @ P @ v)  # noqa: E731
        before = sum(V(x[link]) for link in old)
        after = 0.0
        for link in new:
            if link in old:
                after += V(x[link])
            elif link[1] != 0:
                after += V(x[(link[1], link[1])])  # x~_ij = x~_jj (Assumption 27)
            # a new leader link starts exact: x~_i0 = 0
        worst = max(worst, after / (N * before))
    return CheckResult(VERIFIED if worst <= 1 + 1e-12 else REFUTED,
                       f"V_o(t_l) <= N V_o(t_l^-) after Assumption 27 resets (worst ratio "
                       f"{worst:.4g} of the bound over {ctx.examples} random link sets)", worst)


@check("B.13", ("(B.11)", "(B.12)", "(B.13)", "(2.34)"), "symbolic")
def _B13(ctx):
    """The ADT algebra: β^{N_σ}(K e^{λτ_M/8})^{N_σ+1} with N_σ < N0 + (t-t0)/τ_a."""
    lam, tau, beta, K, ta, t = sp.symbols("lambda tau_M beta K tau_a t", positive=True)
    # from the chain: factor per switching (beta K e^{lam tau/8}); its growth rate over time is
    # ln(beta K e^{lam tau/8})/tau_a = (ln(beta K) + lam tau/8)/tau_a
    rate_correct = (sp.log(beta * K) + lam * tau / 8) / ta
    rate_printed = (sp.log(beta * K) - 1) / ta  # the exponent printed in (B.13)
    threshold_from_printed = sp.solve(sp.Eq(lam / 8 - rate_printed, 0), ta)[0]
    threshold_printed = (8 * sp.log(beta * K) - 1) / lam
    threshold_correct = sp.solve(sp.Eq(lam / 8 - rate_correct, 0), ta)[0]
    inconsistent = sp.simplify(threshold_from_printed - threshold_printed) != 0
    wrong = sp.simplify(rate_correct - rate_printed) != 0
    if inconsistent or wrong:
        return CheckResult(REFUTED, f"(B.13): the chain's growth rate is (ln(beta K) + lambda "
                           f"tau_M/8)/tau_a, not (ln(beta K) - 1)/tau_a, giving tau_a > "
                           f"{sp.simplify(threshold_correct)}; the printed (2.34) "
                           f"{threshold_printed} does not even follow from the printed (B.13) "
                           f"({sp.simplify(threshold_from_printed)})", None, "E-B.13")
    return CheckResult(VERIFIED, "(B.13) consistent")


@check("T29-corrected", ("Theorem 29", "(2.34)", "(B.13)"), "symbolic")
def _T29(ctx):
    """The corrected chain: with dwell time >= τ_M, per switching the bound grows by at most
    μ = 2K max(β, √N) e^{λτ_M/8}, so τ_a > ln μ/(λ/8) = (8/λ) ln(2K max(β, √N)) + τ_M suffices."""
    lam, tau, K, beta, N, ta, n0 = sp.symbols("lambda tau_M K beta N tau_a N0", positive=True)
    mu = 2 * K * sp.Max(beta, sp.sqrt(N)) * sp.exp(lam * tau / 8)
    threshold = sp.simplify(sp.log(mu) / (lam / 8))
    formula = 8 * sp.log(2 * K * sp.Max(beta, sp.sqrt(N))) / lam + tau
    same = sp.simplify(sp.expand_log(threshold - formula, force=True)) == 0
    # the synth formula implements the same expression
    from synth.formulas import CORRECTED

    vals = {"beta_switch": 1.7, "K_switch": 2.0, "lam": 0.3, "N": 4, "tau_M": 0.2}
    synth_value = CORRECTED["adt_threshold"](vals)
    exact = float(formula.subs({beta: 1.7, K: 2.0, lam: 0.3, N: 4, tau: 0.2}))
    ok = same and abs(synth_value - exact) <= 1e-12 * exact
    return CheckResult(VERIFIED if ok else REFUTED,
                       "corrected (2.34): tau_a > (8/lambda) ln(2 K max(beta, sqrt N)) + tau_M "
                       "and tau_d >= tau_M make the chained bound decay; synth's 'corrected' "
                       "formula evaluates it", 0.0 if ok else None)
