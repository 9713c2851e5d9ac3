"""Checks of §3.3 (collision avoidance, (3.11)–(3.16), Theorem 42 / Appendix D) and of the
formation reduction of Appendix C (Theorem 36).

Conventions are those of :mod:`sim_validate.collision`: agents ``0..N``, the leader at 0,
``r_ij = r_i - r_j``, ``q_ij`` the potential (3.11) with detection radius ``R`` and safety
radius ``r``; gradients ``∂q_ij/∂r_i`` are handled as vectors.  Symbolic checks use a *generic*
radial potential ``q_ij = Q(||r_i - r_j||²)`` (``Q`` an undefined sympy function) wherever the
thesis's argument only uses that ``q_ij`` depends on the distance, so that the identities are
decided for every such potential at once, and the printed formula (3.11) where its form matters.

The trajectory checks simulate the §3.3.3.1 square scenario
(:func:`sim_validate.collision.square_scenario`) with the law (3.15), i.e.
``method="ode"`` with :func:`sim_validate.collision.make_repulsion`; the simulation is cached on
the :class:`~proofs_check.context.Context`.
"""

import itertools

import numpy as np
import sympy as sp

from ..registration import REFUTED, UNDECIDED, VERIFIED, CheckResult, check

__all__ = ["SQUARE_DURATION", "SQUARE_OUTPUT_DT", "SQUARE_SEED", "INTEGRAL_RTOL",
           "REDUCTION_RTOL"]

#: Simulated time of the square scenario (s): the close encounters happen before 2 s.
SQUARE_DURATION = 10.0
#: Output step of the square scenario (s), fine enough for the quadrature of (D.7).
SQUARE_OUTPUT_DT = 0.002
#: Sampling seed of the square scenario.
SQUARE_SEED = 2
#: Tolerance of ``V2(t) - V2(0) = ∫ (D.7)``, relative to the variation of ``V2``
#: (trapezoidal quadrature at :data:`SQUARE_OUTPUT_DT`; measured ≈ 1.5e-5).
INTEGRAL_RTOL = 1e-3
#: Agreement required between the exact (reduced) and ODE (original coordinates) simulations.
REDUCTION_RTOL = 1e-8


# ----------------------------------------------------------------------------- sympy helpers
def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _grad(expr, xs):
    return [sp.diff(expr, x) for x in xs]


def _witness(expr, seed=0):
    """``expr`` at a random rational point (undefined functions replaced by ``exp``), or None."""
    from sympy.core.function import AppliedUndef

    e = expr
    y = sp.Dummy("y")
    # sorted: a set of sympy functions iterates in hash (PYTHONHASHSEED) order
    for func in sorted({a.func for a in e.atoms(AppliedUndef)}, key=str):
        e = e.replace(func, sp.Lambda(y, sp.exp(y)))
    e = e.doit()
    rng = np.random.default_rng(seed)
    values = {}
    for sym in sorted(e.free_symbols, key=str):
        num = int(rng.integers(1, 50))
        values[sym] = sp.Rational(num if sym.is_positive else num - 25, int(rng.integers(1, 9)))
    try:
        value = complex(e.subs(values).evalf(30))
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    return value if np.isfinite(value) else None


def _zero(expr):
    """``True`` if ``expr`` is identically zero, ``False`` if shown non-zero, else ``None``.

    Non-zero is shown by a witness: the value at a random rational point (undefined functions
    replaced by ``exp``) whose magnitude exceeds 1e-20 at 30 significant digits.
    """
    from sympy.core.function import AppliedUndef

    e = sp.sympify(expr)
    if e.atoms(sp.Subs, sp.Derivative, AppliedUndef):
        e = sp.expand(e)  # generic potentials: the Subs(...) terms cancel after expansion
        if e == 0:
            return True
    elif sp.cancel(e) == 0:  # rational functions
        return True
    for seed in range(3):
        value = _witness(e, seed)
        if value is not None and abs(value) > 1e-20:
            return False
    if sp.simplify(e) == 0:
        return True
    return None


def _all_zero(exprs):
    """Three-valued conjunction of :func:`_zero` over ``exprs``."""
    verdicts = [_zero(e) for e in exprs]
    if all(v is True for v in verdicts):
        return True
    if any(v is False for v in verdicts):
        return False
    return None


class _Agents:
    """Symbolic positions ``r_k`` and velocities ``v_k`` (k = 0..N) in R^m."""

    def __init__(self, N, m):
        self.N, self.m = N, m
        self.x = [[sp.Symbol(f"r{k}_{c}", real=True) for c in range(m)] for k in range(N + 1)]
        self.v = [[sp.Symbol(f"v{k}_{c}", real=True) for c in range(m)] for k in range(N + 1)]
        self.Q = sp.Function("Q")

    def s(self, i, j):
        """``||r_i - r_j||²`` expanded (the same polynomial for (i, j) and (j, i))."""
        return sp.expand(sum((a - b) ** 2 for a, b in zip(self.x[i], self.x[j])))

    def q(self, i, j):
        """A generic radial potential ``q_ij = Q(||r_ij||²)``."""
        return self.Q(self.s(i, j))

    def gradients(self):
        """``g[i, j] = ∂q_ij/∂r_i`` and ``h[i, j] = ∂q_ij/∂r_j`` for all i, j = 0..N."""
        n = range(self.N + 1)
        g = {(i, j): _grad(self.q(i, j), self.x[i]) for i in n for j in n}
        h = {(i, j): _grad(self.q(i, j), self.x[j]) for i in n for j in n}
        return g, h


def _region_potential(m=2):
    """``(x_i, x_j, R, r, s, q)`` with q the branch of (3.11) on ``2r < ||r_ij|| < R``."""
    R, r = sp.symbols("R r", positive=True)
    xi = sp.symbols(f"a0:{m}", real=True)
    xj = sp.symbols(f"b0:{m}", real=True)
    s = sum((a - b) ** 2 for a, b in zip(xi, xj))
    frac = (s - R**2) / (s - 4 * r**2)
    # on 2r < d < R the fraction is negative, so min{0, frac} = frac
    return xi, xj, R, r, s, frac**2


# ----------------------------------------------------------------------------- (3.11)-(3.16)
@check("collision.gradient-3.12", ("(3.12)", "(3.11)"), "symbolic")
def gradient_3_12(context):
    """(3.12) is the gradient of (3.11) on 2r < ||r_ij|| < R (and 0 elsewhere)."""
    from sim_validate.collision import gradient

    xi, xj, R, r, s, q = _region_potential(m=3)
    printed = [4 * (s - R**2) * (R**2 - 4 * r**2) / (s - 4 * r**2) ** 3 * (a - b)
               for a, b in zip(xi, xj)]
    residuals = [sp.diff(q, a) - p for a, p in zip(xi, printed)]
    verdict = _all_zero(residuals)
    # the implementation against the sympy derivative, at random points of the region
    rng = context.rng("collision.gradient-3.12")
    d_sym = sp.Symbol("d", positive=True)
    worst = 0.0
    fn = sp.lambdify((*xi, *xj, R, r), [sp.diff(q, a) for a in xi], "numpy")
    for _ in range(context.examples):
        r_val = rng.uniform(0.05, 1.0)
        R_val = 2 * r_val * rng.uniform(1.05, 4.0)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        dist = rng.uniform(2 * r_val, R_val)
        rel = dist * direction
        base = rng.normal(size=3)
        expect = np.array(fn(*(base + rel), *base, R_val, r_val), dtype=float)
        got = gradient(rel, R_val, r_val)
        worst = max(worst, float(np.abs(got - expect).max() / max(1.0, np.abs(expect).max())))
    # smoothness at d = R: the first derivative vanishes from both sides, the second does not
    qd = ((d_sym**2 - R**2) / (d_sym**2 - 4 * r**2)) ** 2
    first_at_R = sp.factor(sp.diff(qd, d_sym).subs(d_sym, R))
    second_at_R = sp.factor(sp.diff(qd, d_sym, 2).subs(d_sym, R))
    note = (f"at ||r_ij|| = R the gradient is continuous (one-sided derivative {first_at_R}) "
            f"but the second derivative jumps from 0 to {second_at_R}, so q_ij is C^1, not "
            "C^2 as the §3.3.1 wish-list asks; the printed case 2r <= ||r_ij|| includes the "
            "singular distance 2r, where no gradient exists")
    if verdict is True and worst < 1e-9:
        return CheckResult(VERIFIED, "sympy: d(3.11)/dr_i - (3.12) = 0 on 2r < ||r_ij|| < R "
                           f"(m = 3); sim_validate.collision.gradient matches it at "
                           f"{context.examples} random points (worst relative error "
                           f"{worst:.1e}); {note}", value=worst)
    if verdict is False or worst >= 1e-9:
        return CheckResult(REFUTED, f"(3.12) differs from the derivative of (3.11) (sympy "
                           f"verdict {verdict}, worst numeric error {worst:.1e})", value=worst)
    return CheckResult(UNDECIDED, "sympy could not simplify d(3.11)/dr_i - (3.12) to 0",
                       value=worst)


@check("collision.singularity-3.11", ("(3.11)", "Appendix D", "Theorem 42"), "symbolic")
def singularity_3_11(context):
    """'q_ij tends to infinity if the inter-agent distance tends to r' (§3.3.2, Appendix D)."""
    from sim_validate.collision import THESIS_R, THESIS_r, gradient, potential

    d, r, k = sp.symbols("d r k", positive=True)
    R = 2 * r * (1 + k)  # any R > 2r
    frac = (d**2 - R**2) / (d**2 - 4 * r**2)
    q = sp.Min(0, frac) ** 2
    # at d = r the fraction is (R² - r²) / (3 r²) > 0, so q_ij(r) = min{0, ·}² = 0
    at_r = sp.simplify(frac.subs(d, r))
    positive_at_r = sp.simplify(at_r - (R**2 - r**2) / (3 * r**2)) == 0 and bool(
        sp.expand(R**2 - r**2).is_positive)
    # on 0 < d < 2r: d = 2r u with 0 < u < 1, u = 1/(1 + w); numerator and denominator < 0
    w = sp.Symbol("w", positive=True)
    num, den = (sp.expand(x) for x in sp.fraction(sp.cancel(frac.subs(d, 2 * r / (1 + w)))))
    inside_zero = bool((num.is_negative and den.is_negative)
                       or (num.is_positive and den.is_positive))
    eps = sp.Symbol("e", positive=True)
    lim_2r = sp.limit(frac.subs(d, 2 * r + eps), eps, 0, "+")
    # exact counterexample with the thesis's radii (rational arithmetic)
    Rt, rt = sp.Rational(THESIS_R), sp.Rational(THESIS_r)
    q_thesis_at_r = q.subs({r: rt, k: Rt / (2 * rt) - 1}).subs(d, rt)
    # the denominator d² - 4r² = -3r² ≠ 0 at d = r, so q_ij is continuous there and its limit
    # as d -> r is q_ij(r)
    den_at_r = sp.simplify((d**2 - 4 * r**2).subs(d, r))
    lim_thesis_r = q_thesis_at_r if den_at_r.is_nonzero else sp.nan
    grad_at_r = float(np.linalg.norm(gradient([THESIS_r, 0.0], THESIS_R, THESIS_r)))
    q_num_inside = float(potential([0.9 * 2 * THESIS_r, 0.0], THESIS_R, THESIS_r))
    evidence = (f"R = {THESIS_R:g}, r = {THESIS_r:g}: q(r) = {q_thesis_at_r}, "
                f"lim_(d->r) q = {lim_thesis_r}, lim_(d->2r+) of the fraction = {lim_2r}, "
                f"q(0.9*2r) = {q_num_inside:g}, |dq/dr_i|(r) = {grad_at_r:g}")
    decided = (q_thesis_at_r == 0 and lim_thesis_r == 0 and lim_2r == -sp.oo
               and positive_at_r)
    if decided:
        return CheckResult(
            REFUTED,
            "the singularity of (3.11) is at ||r_ij|| = 2r (the fraction -> -inf, q -> +inf), "
            "not at r: for every R > 2r, q_ij = 0 and dq_ij/dr_i = 0 at ||r_ij|| = r"
            f"{' and on the whole disc ||r_ij|| < 2r' if inside_zero else ''} (numerator and "
            "denominator both negative), so the claims 'q_ij -> inf as ||r_ij|| -> r' (§3.3.2) "
            "and 'lim_(||r_ij||->r) q_ij = lim dq_ij/dr_i = inf' (Appendix D) are false. "
            "Severity: moderate — 2r is where safety discs of radius r touch, so the barrier "
            "sits at contact, but it is one-sided: a pair that gets closer than 2r (a sampled "
            "or discretised implementation stepping across the barrier) feels no repulsion at "
            "all, and the collision argument of Theorem 42 must be made at 2r",
            value=float(q_thesis_at_r), erratum="E-3.11", evidence=evidence)
    return CheckResult(UNDECIDED, f"could not decide the limits of (3.11): {evidence}")


@check("collision.symmetry-3.13", "(3.13)", "symbolic")
def symmetry_3_13(context):
    """(3.13): ∂q_ij/∂r_i = -∂q_ij/∂r_j = ∂q_ji/∂r_i = -∂q_ji/∂r_j."""
    agents = _Agents(1, 3)
    g, h = agents.gradients()
    generic = [a + b for a, b in zip(g[1, 0], h[1, 0])]          # dq_ij/dr_i + dq_ij/dr_j
    generic += [a - b for a, b in zip(g[1, 0], h[0, 1])]         # dq_ij/dr_i - dq_ji/dr_i
    generic += [a + b for a, b in zip(g[1, 0], g[0, 1])]         # dq_ij/dr_i + dq_ji/dr_j
    xi, xj, R, r, s, q = _region_potential(m=3)
    swap = dict(zip(xi, xj)) | dict(zip(xj, xi))
    q_ji = q.subs(swap, simultaneous=True)
    concrete = [sp.diff(q, a) + sp.diff(q, b) for a, b in zip(xi, xj)]
    concrete += [sp.diff(q, a) - sp.diff(q_ji, a) for a in xi]
    concrete += [sp.diff(q, a) + sp.diff(q_ji, b) for a, b in zip(xi, xj)]
    verdict = _all_zero(generic + concrete)
    if verdict is True:
        return CheckResult(VERIFIED, "sympy: the three equalities of (3.13) hold identically "
                           "for every radial potential q_ij = Q(||r_i - r_j||²) (m = 3) and for "
                           "the branch of (3.11) on 2r < ||r_ij|| < R (elsewhere all four are 0)",
                           value=0.0)
    if verdict is False:
        return CheckResult(REFUTED, "an equality of (3.13) fails", value=1.0)
    return CheckResult(UNDECIDED, "sympy could not decide (3.13)")


def _lemma41_lines(agents, g, h):
    """The five displayed lines of the proof of Lemma 41 (sums over followers 1..N)."""
    F = range(1, agents.N + 1)
    v = agents.v
    half = sp.Rational(1, 2)
    first = sum(_dot(g[i, j], v[i]) for i in F for j in F)
    return [
        half * sum(_dot(g[i, j], v[i]) + _dot(h[i, j], v[j]) for i in F for j in F),
        half * first + half * sum(_dot(h[i, j], v[j]) for i in F for j in F),
        half * first - half * sum(_dot(g[i, j], v[j]) for i in F for j in F),
        half * first + half * sum(_dot(g[i, j], v[i]) for j in F for i in F),
        first,
    ]


@check("collision.lemma41", ("Lemma 41", "(3.16)", "(3.13)"), "symbolic")
def lemma41(context):
    """Lemma 41 (3.16) and each displayed line of its proof, N = 2..4, symbolic vectors."""
    failures, undecided = [], []
    for N in (2, 3, 4):
        agents = _Agents(N, 2)
        g, h = agents.gradients()
        lines = _lemma41_lines(agents, g, h)
        for k in range(len(lines) - 1):
            verdict = _zero(lines[k] - lines[k + 1])
            if verdict is False:
                failures.append(f"N = {N}: line {k + 1} -> {k + 2}")
            elif verdict is None:
                undecided.append(f"N = {N}: line {k + 1} -> {k + 2}")
    # which hypothesis the step from line 3 to line 4 really uses: a family with only
    # dq_ij/dr_j = -dq_ij/dr_i (no q_ij = q_ji) breaks it
    N = 2
    agents = _Agents(N, 2)
    G = {(i, j): [sp.Symbol(f"G{i}{j}_{c}", real=True) for c in range(2)]
         for i in range(N + 1) for j in range(N + 1)}
    H = {key: [-x for x in value] for key, value in G.items()}
    lines = _lemma41_lines(agents, G, H)
    step_needs_symmetry = _zero(lines[2] - lines[3]) is False
    if failures:
        return CheckResult(REFUTED, "Lemma 41: " + "; ".join(failures), value=1.0)
    if undecided:
        return CheckResult(UNDECIDED, "Lemma 41: sympy could not decide " + "; ".join(undecided))
    gap = (" The step from the third to the fourth line (an index swap written without "
           "renaming) needs dq_ji/dr_j = -dq_ij/dr_i, i.e. the outer equalities of (3.13) "
           "(q_ij = q_ji), not only the quoted dq_ij/dr_i = -dq_ij/dr_j: with a family that "
           "has only the latter the step fails" if step_needs_symmetry else "")
    return CheckResult(VERIFIED, "sympy: (3.16) and every line of its proof hold identically "
                       "for N = 2, 3, 4 (m = 2) and every radial potential (q_ii = Q(0) "
                       "contributes nothing; for (3.11) q_ii = 0)." + gap, value=0.0)


# ----------------------------------------------------------------------------- Appendix C
def _appendix_c_matrices(theta, lam):
    A = sp.Matrix([[0, 1], [0, 0]])
    B = sp.Matrix([[0], [1]])
    C = sp.Matrix([[1, 0]])
    Ko = sp.Matrix([[2], [1]])
    Kc = sp.Matrix([[1, 2]])
    Delta = sp.diag(1, 1 / theta)
    Gamma = sp.diag(lam**2, lam)
    return A, B, C, Ko, Kc, Delta, Gamma


def _appendix_c_link():
    """One observer link (i, j), m = 1: the derived and the printed error dynamics."""
    theta, lam = sp.symbols("theta lambda", positive=True)
    A, B, C, Ko, Kc, Delta, Gamma = _appendix_c_matrices(theta, lam)
    rj, vj, rh, vh, fjr, fjv = sp.symbols("r_j v_j rhat_ij vhat_ij f_jr f_jv", real=True)
    dfiv, dfjv, ut, p = sp.symbols("fdot_iv fdot_jv utilde_j p", real=True)
    u_j = dfjv + ut  # u_j = ḟ_{j,v} + ũ_j
    # observer (3.5)-(3.6) (p = e^{-2θ(t-t_k)} (r̂_ij(t_k) - r_j(t_k))) and agent j (2.9)
    d_xhat = sp.Matrix([vh - 2 * theta * p, dfjv - theta**2 * p])
    d_xj = sp.Matrix([vj, u_j])
    xt = sp.Matrix([rh - rj, vh - vj])
    d_xt = d_xhat - d_xj
    return dict(theta=theta, lam=lam, A=A, B=B, C=C, Ko=Ko, Kc=Kc, Delta=Delta, Gamma=Gamma,
                rj=rj, vj=vj, rh=rh, vh=vh, fjr=fjr, fjv=fjv, dfiv=dfiv, dfjv=dfjv, ut=ut,
                p=p, u_j=u_j, d_xhat=d_xhat, xt=xt, d_xt=d_xt)


@check("formation.C-reduction", ("Appendix C", "(3.5)", "(3.6)", "(3.7)", "(C.1)", "(C.3)",
                                 "Theorem 36"), "symbolic")
def appendix_c_reduction(context):
    """With (3.6) as printed (ḟ_{j,v}), the formation loop reduces to the consensus loop."""
    L = _appendix_c_link()
    theta, A, B, C, Ko, Delta = L["theta"], L["A"], L["B"], L["C"], L["Ko"], L["Delta"]
    p, xt, d_xt = L["p"], L["xt"], L["d_xt"]
    residuals = []
    # 1. consensus error equation of Chapter 2 (observer (2.18)-(2.19), agent input ũ_j)
    consensus = sp.Matrix([xt[1] - 2 * theta * p, -L["ut"] - theta**2 * p])
    residuals += list(d_xt - consensus)
    # 2. the matrix display before (C.1), with z = e^{..} C x̃(κ) - C x̃(t) = p - C x̃
    z = p - (C * xt)[0]
    display = ((A - theta * Delta.inv() * Ko * C) * xt - theta * Delta.inv() * Ko * z
               - B * L["u_j"] + B * L["dfjv"])
    residuals += list(d_xt - display)
    # 3. (C.2) with the corrected sign and index: + (1/θ) B ḟ_{j,v}
    corrected = (theta * (A - Ko * C) * (Delta * xt) - theta * Ko * z - B * L["u_j"] / theta
                 + B * L["dfjv"] / theta)
    residuals += list(Delta * d_xt - corrected)
    # 4. formation coordinates x̂' = x̂ - f_j: the observer becomes (2.18)-(2.19)
    d_fj = sp.Matrix([L["fjv"], L["dfjv"]])  # ḟ_{j,r} = f_{j,v} (3.3)
    primed = sp.Matrix([(L["vh"] - L["fjv"]) - 2 * theta * p, -theta**2 * p])
    residuals += list(L["d_xhat"] - d_fj - primed)
    # 5. (3.7) = the unnumbered display of u_i = (C.3), for follower i with one neighbour j and
    #    the leader (H_ii = a + b, H_ij = -a), and (C.1)
    lam, Kc, Gamma = L["lam"], L["Kc"], L["Gamma"]
    a, b, cbar = sp.symbols("a b cbar", positive=True)
    xs = {name: sp.Matrix(sp.symbols(f"{name}_r {name}_v", real=True))
          for name in ("x_i", "x_j", "x_0", "f_i", "f_j", "xh_ii", "xh_ij", "xh_i0")}
    dfiv, u0 = L["dfiv"], sp.Symbol("u_0", real=True)
    K37 = sp.Matrix([[lam**2, 2 * lam]])
    u37 = dfiv - cbar * (K37 * (a * (xs["xh_ii"] - xs["f_i"] - xs["xh_ij"] + xs["f_j"])
                                + b * (xs["xh_ii"] - xs["f_i"] - xs["xh_i0"])))[0]
    e = {k: xs[f"x_{k}"] - (xs[f"f_{k}"] if k != "0" else 0) - xs["x_0"] for k in ("i", "j")}
    xt_ = {k: xs[f"xh_i{k}"] - xs[f"x_{k}"] for k in ("i", "j", "0")}
    H = {"i": a + b, "j": -a}
    u_display = (-cbar * (Kc * Gamma * sum((H[k] * e[k] for k in H), sp.zeros(2, 1)))[0]
                 - cbar * (Kc * Gamma * sum((H[k] * xt_[k] for k in H), sp.zeros(2, 1)))[0]
                 + b * cbar * (Kc * Gamma * xt_["0"])[0] + dfiv)
    u_c3 = (-cbar * (Kc * sum((H[k] * Gamma * e[k] for k in H), sp.zeros(2, 1)))[0]
            - cbar * (Kc * Gamma * Delta.inv()
                      * sum((H[k] * Delta * xt_[k] for k in H), sp.zeros(2, 1)))[0]
            + b * cbar * (Kc * Gamma * Delta.inv() * Delta * xt_["0"])[0] + dfiv)
    residuals += [u37 - u_display, u37 - u_c3]
    ui = sp.Symbol("u_i", real=True)
    d_ei = (A * xs["x_i"] + B * ui) - (A * xs["f_i"] + B * dfiv) - (A * xs["x_0"] + B * u0)
    c1 = lam * A * (Gamma * e["i"]) + lam * B * ui - lam * B * u0 - lam * B * dfiv
    residuals += list(Gamma * d_ei - c1)
    verdict = _all_zero(residuals)
    if verdict is True:
        return CheckResult(VERIFIED, "sympy (m = 1, one link): with (3.5)-(3.6) as printed "
                           "(ḟ_{j,v}) the error x̃_ij = x̂_ij - x_j obeys the consensus error "
                           "equation once u_j = ḟ_{j,v} + ũ_j; the estimation-error display "
                           "before (C.1), the "
                           "corrected (C.2), the formation coordinates x̂'_ij = x̂_ij - f_j "
                           "((2.18)-(2.19)), the u_i display, (C.3) and (C.1) all hold (the "
                           "tracking-error display ė_i = ... prints 'B f_{i,v}' for "
                           "B ḟ_{i,v})", value=0.0)
    if verdict is False:
        return CheckResult(REFUTED, "the formation reduction of Appendix C fails", value=1.0)
    return CheckResult(UNDECIDED, "sympy could not decide the Appendix C reduction")


@check("formation.C.2-printed", ("(C.2)", "Appendix C", "(3.6)"), "symbolic")
def appendix_c_printed(context):
    """(C.2) '- (1/θ) B ḟ_{i,v}' and the Appendix C observer display 'B ḟ_{i,v}' as printed."""
    from sim_validate.examples import load_example_scenario

    L = _appendix_c_link()
    theta, A, B, C, Ko, Delta = L["theta"], L["A"], L["B"], L["C"], L["Ko"], L["Delta"]
    p, xt, d_xt = L["p"], L["xt"], L["d_xt"]
    z = p - (C * xt)[0]
    printed_c2 = (theta * (A - Ko * C) * (Delta * xt) - theta * Ko * z - B * L["u_j"] / theta
                  - B * L["dfiv"] / theta)
    res_c2 = sp.simplify(Delta * d_xt - printed_c2)
    printed_obs = A * sp.Matrix([L["rh"], L["vh"]]) + B * L["dfiv"] - theta * Delta.inv() * Ko * p
    res_obs = sp.simplify(L["d_xhat"] - printed_obs)
    expect_c2 = B * (L["dfiv"] + L["dfjv"]) / theta
    expect_obs = B * (L["dfjv"] - L["dfiv"])
    shapes_ok = (_all_zero(list(res_c2 - expect_c2)) is True
                 and _all_zero(list(res_obs - expect_obs)) is True)
    # size of the spurious term on the embedded circular formation (Fig. 3.10), link (2, 1)
    sc = load_example_scenario("thesis-fig-3.10")
    acc = sc.formation.acceleration(0.0, sc.N, sc.m)
    size = float(np.linalg.norm(acc[1] + acc[0]) / sc.gains.theta)
    if shapes_ok:
        return CheckResult(
            REFUTED,
            f"derived: Δ_θ x̃̇_ij - (printed C.2) = (1/θ) B (ḟ_{{i,v}} + ḟ_{{j,v}}) ≠ 0, and the "
            "observer display gives x̂̇_ij - (3.5)-(3.6) = B (ḟ_{i,v} - ḟ_{j,v}); the correct "
            "term is '+ (1/θ) B ḟ_{j,v}' (and B ḟ_{j,v} in the observer display), as (3.6) and "
            "the estimation-error display before (C.1) have it. Typo: harmless for fixed "
            "formations (ḟ_v = 0) and self links (j = i); on Fig. 3.10's circle the printed "
            f"(C.2) would carry a spurious forcing of size {size:.3g} on link (2, 1) at t = 0",
            value=size, erratum="E-C.2",
            evidence=f"C.2 residual {list(res_c2)}, observer residual {list(res_obs)}")
    return CheckResult(UNDECIDED, f"unexpected residuals: (C.2) {list(res_c2)}, observer "
                       f"{list(res_obs)}")


@check("formation.C-reduction-numeric", ("Appendix C", "Theorem 36", "(3.5)", "(3.6)", "(3.7)"),
       "trajectory")
def appendix_c_numeric(context):
    """The exact simulator (which relies on the reduction) agrees with the original loop."""
    from sim_validate.examples import load_example_scenario

    sc = load_example_scenario("thesis-fig-3.10").with_changes(duration=2.0)
    exact = context.simulate(("collision", "fig-3.10-2s", "exact"), sc, method="exact")
    ode = context.simulate(("collision", "fig-3.10-2s", "ode"), sc, method="ode")
    worst = 0.0
    for name in ("r", "v", "r_hat", "v_hat"):
        a, b = getattr(exact, name), getattr(ode, name)
        worst = max(worst, float(np.abs(a - b).max() / max(1.0, np.abs(b).max())))
    if worst <= REDUCTION_RTOL:
        return CheckResult(VERIFIED, "fig-3.10 (circular formation, ḟ_v ≠ 0) over 2 s: the exact "
                           "propagation in the coordinates x - f, x̂ - f_j agrees with solve_ivp "
                           f"on (3.5)-(3.7) in the original coordinates to {worst:.1e} "
                           f"(relative; required {REDUCTION_RTOL:g})", value=worst)
    path = context.save_evidence("formation-C-reduction", t=exact.t, r_exact=exact.r,
                                 r_ode=ode.r, v_exact=exact.v, v_ode=ode.v)
    return CheckResult(UNDECIDED, f"exact and ODE simulations differ by {worst:.1e} (relative): "
                       "a simulator discrepancy, not decided here (the algebra is checked by "
                       "formation.C-reduction)", value=worst, evidence=path)


# ----------------------------------------------------------------------------- Appendix D
def _d_lines(N, m=2):
    """Symbolic (D.8)-(D.11) for a generic radial potential, fixed formation."""
    ag = _Agents(N, m)
    g, h = ag.gradients()
    x, v = ag.x, ag.v
    F = range(1, N + 1)
    vec = lambda name, i: [sp.Symbol(f"{name}{i}_{c}", real=True) for c in range(m)]  # noqa: E731
    xi = {i: vec("xi", i) for i in F}          # ξ_i = r_i - f_ir - r_0 (free: f_ir is)
    uf = {i: vec("uf", i) for i in F}          # formation law (3.7)
    u0 = vec("u0_", 0)
    zeta = {i: [a - b for a, b in zip(v[i], v[0])] for i in F}  # (D.2)
    ur = {i: [-sum(g[i, j][c] for j in range(N + 1) if j != i) for c in range(m)]
          for i in F}  # (3.14)
    half = sp.Rational(1, 2)
    P = half * sum(ag.q(i, j) for i in F for j in F if j != i) + sum(ag.q(i, 0) for i in F)
    dP = sum(_dot(_grad(P, x[k]), v[k]) for k in range(N + 1))  # chain rule along the motion
    dxi = zeta  # ξ̇_i = v_i - v_0 for a fixed formation
    dzeta = {i: [uf[i][c] + ur[i][c] - u0[c] for c in range(m)] for i in F}  # (3.15)
    kin = sum(_dot(xi[i], dxi[i]) + _dot(zeta[i], dzeta[i]) for i in F)
    V1dot = sum(_dot(xi[i], dxi[i]) + _dot(zeta[i], [uf[i][c] - u0[c] for c in range(m)])
                for i in F)  # the expression (D.7), evaluated along the repulsive loop
    pair = half * sum(_dot(g[i, j], v[i]) + _dot(h[i, j], v[j]) for i in F for j in F)
    leader = sum(_dot(g[i, 0], v[i]) + _dot(h[i, 0], v[0]) for i in F)
    sum_g0 = lambda i: [sum(g[i, j][c] for j in range(N + 1)) for c in range(m)]  # noqa: E731
    dv = {i: [a - b for a, b in zip(v[i], v[0])] for i in F}
    gg = sum(_dot(g[i, j], v[i]) for i in F for j in F)
    g_leader = sum(_dot(g[i, 0], dv[i]) for i in F)
    total_g = [sum(g[i, j][c] for i in F for j in F) for c in range(m)]
    lines = {
        "V2dot": kin + dP,
        "D.8a": kin + pair + leader,
        "D.8b": kin + pair,
        "D.9a": V1dot + sum(_dot(zeta[i], ur[i]) for i in F) + pair + leader,
        "D.9b": V1dot - sum(_dot(dv[i], sum_g0(i)) for i in F) + gg + g_leader,
        "D.10a": (V1dot - sum(_dot(v[i], g[i, j]) for i in F for j in F)
                  + _dot(v[0], total_g) - sum(_dot(dv[i], g[i, 0]) for i in F) + gg + g_leader),
        "D.10b": V1dot + _dot(v[0], total_g),
        "D.11": V1dot,
    }
    dropped = sum(_dot(g[i, 0], dv[i]) for i in F)  # = leader, with dq_i0/dr_0 = -dq_i0/dr_i
    return lines, total_g, dropped


@check("collision.D.8-D.11-algebra", ("(D.8)", "(D.9)", "(D.10)", "(D.11)", "Lemma 41",
                                      "Theorem 42"), "symbolic")
def appendix_d_algebra(context):
    """V̇2 = (D.7 expression) along the repulsive loop: (D.8)-(D.11) line by line."""
    steps = [("V2dot", "D.8a"), ("D.8a", "D.9a"), ("D.9a", "D.9b"), ("D.9b", "D.10a"),
             ("D.10a", "D.10b"), ("D.10b", "D.11")]
    failures, undecided = [], []
    for N in (2, 3):
        lines, total_g, _ = _d_lines(N)
        for a, b in steps:
            verdict = _zero(lines[a] - lines[b])
            if verdict is False:
                failures.append(f"N = {N}: {a} -> {b}")
            elif verdict is None:
                undecided.append(f"N = {N}: {a} -> {b}")
        if _all_zero(total_g) is not True:
            failures.append(f"N = {N}: sum_ij dq_ij/dr_i != 0")
    if failures:
        return CheckResult(REFUTED, "Appendix D algebra: " + "; ".join(failures), value=1.0)
    if undecided:
        return CheckResult(UNDECIDED, "sympy could not decide " + "; ".join(undecided))
    return CheckResult(VERIFIED, "sympy, N = 2, 3, m = 2, generic radial potential, fixed "
                       "formation: the true dV2/dt equals the first line of (D.8) and then "
                       "(D.9), (D.9) second line, (D.10) (both lines, with the leader terms "
                       "q_i0 and dq_i0/dr_0 = -dq_i0/dr_i), sum_(i,j>=1) dq_ij/dr_i = 0 and "
                       "(D.11): dV2/dt = sum_i[ξ_iᵀξ̇_i + ζ_iᵀ(u_i^f - u0)], the (D.7) "
                       "expression evaluated along the loop WITH repulsion (not dV1/dt there, "
                       "which adds sum_i ζ_iᵀu_i^r). (D.10)'s 'by applying Lemma 41' only splits "
                       "off j = 0; Lemma 41 was used in (D.9)", value=0.0)


@check("collision.D.8-leader-terms", ("(D.8)", "Appendix D"), "symbolic")
def appendix_d8_leader(context):
    """The second line of (D.8) drops the leader terms Σ(∂q_i0/∂r_i v_i + ∂q_i0/∂r_0 v_0)."""
    lines, _, dropped_terms = _d_lines(2)
    differs = _zero(lines["V2dot"] - lines["D.8b"])  # the true dV2/dt against line 2
    explained = _zero(lines["V2dot"] - lines["D.8b"] - dropped_terms)
    # the dropped terms are Σ_i ∂q_i0/∂r_i (v_i - v_0): evaluate at a configuration of (3.11)
    from sim_validate.collision import THESIS_R, THESIS_r, gradient

    r_i, v_i, v_0 = np.array([1.0, 0.0]), np.array([-1.0, 0.5]), np.array([0.2, 0.0])
    size = float(gradient(r_i, THESIS_R, THESIS_r) @ (v_i - v_0))
    if differs is False and explained is True:
        return CheckResult(REFUTED, "as extracted, (D.8)'s second line equals dV2/dt (its first "
                           "line) minus sum_i (dq_i0/dr_i v_i + dq_i0/dr_0 v_0) = sum_i dq_i0/dr_i "
                           "(v_i - v_0), which is non-zero whenever a follower is within R of "
                           f"the leader (e.g. {size:.3g} for ||r_i0|| = 1 m, R = 2, r = 0.25); "
                           "(D.9) restores the terms, so the slip is harmless (possibly lost in "
                           "extraction)", value=size, erratum="E-D.8")
    if differs is True:
        return CheckResult(VERIFIED, "(D.8)'s two lines agree", value=0.0)
    return CheckResult(UNDECIDED, f"sympy could not decide (D.8) (differs: {differs}, "
                       f"explained by the leader terms: {explained})")


def _square_repulsive(context):
    """The §3.3.3.1 square scenario under (3.15), cached on the context."""
    from sim_validate.collision import THESIS_R, THESIS_r, make_repulsion, square_scenario

    sc = square_scenario(SQUARE_DURATION, SQUARE_SEED, output_dt=SQUARE_OUTPUT_DT)
    key = ("collision", "square", SQUARE_DURATION, SQUARE_SEED, SQUARE_OUTPUT_DT)
    result = context.simulate(key + ("repulsion",), sc, method="ode",
                              extra_acceleration=make_repulsion(THESIS_R, THESIS_r))
    return sc, result


def _formation_law(result, sc):
    """``u_i^f`` of (3.7) from the simulated estimates, shape (K, N, m)."""
    net, g = sc.network, sc.gains
    K, N, m = result.r.shape[0], sc.N, sc.m
    index = {link: k for k, link in enumerate(result.links)}
    fr, fv, rh, vh = result.f_r, result.f_v, result.r_hat, result.v_hat
    fa = np.array([sc.formation.acceleration(t, N, m) for t in result.t])
    uf = np.empty((K, N, m))
    for i in range(1, N + 1):
        own_r = rh[:, index[(i, i)]] - fr[:, i - 1]
        own_v = vh[:, index[(i, i)]] - fv[:, i - 1]
        rho, nu = np.zeros((K, m)), np.zeros((K, m))
        for j, receiver, a in net.edges:
            if receiver == i:
                rho += a * (own_r - rh[:, index[(i, j)]] + fr[:, j - 1])
                nu += a * (own_v - vh[:, index[(i, j)]] + fv[:, j - 1])
        b = float(net.pinning[i - 1])
        if b > 0:
            rho += b * (own_r - rh[:, index[(i, 0)]])
            nu += b * (own_v - vh[:, index[(i, 0)]])
        uf[:, i - 1] = fa[:, i - 1] - g.cbar * g.lam**2 * rho - 2 * g.cbar * g.lam * nu
    return uf


def _lyapunov_terms(result, sc):
    """``V1`` (D.3), the potential part ``P`` of ``V2``, and the (D.7) expression."""
    from sim_validate.collision import THESIS_R, THESIS_r, total_potential

    xi = result.r[:, 1:] - result.f_r - result.r[:, :1]  # (D.1)
    zeta = result.v[:, 1:] - result.v[:, :1]  # (D.2)
    V1 = 0.5 * (np.sum(xi**2, axis=(1, 2)) + np.sum(zeta**2, axis=(1, 2)))  # (D.3)
    P = total_potential(result.r, THESIS_R, THESIS_r)
    uf = _formation_law(result, sc)
    d7 = np.sum(xi * zeta, axis=(1, 2)) + np.sum(zeta * (uf - result.u0[:, None, :]),
                                                 axis=(1, 2))  # (D.7)
    return V1, P, d7, zeta


@check("collision.D.11-identity-trajectory", ("(D.11)", "(D.7)", "(D.9)", "(3.14)"),
       "trajectory")
def appendix_d_identity_trajectory(context):
    """Along the repulsive loop, V2(t) - V2(0) = ∫(D.7 expression), pointwise and integrated."""
    from scipy.integrate import cumulative_trapezoid

    from sim_validate.collision import THESIS_R, THESIS_r, gradient, repulsion

    sc, res = _square_repulsive(context)
    V1, P, d7, zeta = _lyapunov_terms(res, sc)
    V2 = V1 + P
    integral = cumulative_trapezoid(d7, res.t, initial=0.0)
    err2 = float(np.abs(V2 - V2[0] - integral).max())
    scale = float(np.abs(V2 - V2[0]).max())
    gap1 = float(np.abs(V1 - V1[0] - integral).max())
    # pointwise: Σ ζ_iᵀ u_i^r + dP/dt = 0 (the content of (D.9)-(D.11))
    ur = np.array([repulsion(pos, THESIS_R, THESIS_r) for pos in res.r])
    dP = np.zeros(res.t.size)
    for i, j in itertools.combinations(range(sc.N + 1), 2):
        grad = gradient(res.r[:, i] - res.r[:, j], THESIS_R, THESIS_r)
        dP += np.sum(grad * (res.v[:, i] - res.v[:, j]), axis=1)
    pointwise = float(np.abs(dP + np.sum(zeta * ur, axis=(1, 2))).max()
                      / max(1.0, np.abs(dP).max()))
    rel = err2 / max(scale, 1e-300)
    if rel <= INTEGRAL_RTOL and pointwise <= 1e-10:
        return CheckResult(VERIFIED, f"square scenario with (3.15), {SQUARE_DURATION:g} s: "
                           f"max|V2(t) - V2(0) - ∫(D.7)| = {err2:.2e} ({rel:.1e} of the "
                           f"variation {scale:.3g}; trapezoid at {SQUARE_OUTPUT_DT:g} s), "
                           f"pointwise |Σζᵀu^r + dP/dt| ≤ {pointwise:.1e} (relative); whereas "
                           f"V1(t) - V1(0) - ∫(D.7) reaches {gap1:.3g} (= -P(t)): the identity "
                           "(D.11) is right for V2, not for V1", value=rel)
    return CheckResult(REFUTED if rel > 100 * INTEGRAL_RTOL else UNDECIDED,
                       f"V2(t) - V2(0) - ∫(D.7) reaches {err2:.3g} ({rel:.1e} relative), "
                       f"pointwise residual {pointwise:.1e}", value=rel)


@check("collision.D.11-conclusion", ("(D.11)", "(D.5)", "(D.6)", "Theorem 42", "Appendix D",
                                     "(C.7)"), "trajectory")
def appendix_d_conclusion(context):
    """'V2 = V1 ≤ ½(αe^{-λt/γ} + βδ0/λ)²' does not follow from (D.11): V2 - V1 = P > 0."""
    from sim_validate.collision import pairwise_distances

    sc, res = _square_repulsive(context)
    V1, P, d7, _ = _lyapunov_terms(res, sc)
    V2 = V1 + P
    plain = context.simulate(("collision", "square", SQUARE_DURATION, SQUARE_SEED,
                              SQUARE_OUTPUT_DT, "plain"), sc, method="exact")
    V1_plain = 0.5 * np.sum(plain.tracking_errors() ** 2, axis=1)
    distances, pairs = pairwise_distances(res.r)
    k = int(np.argmax(P))
    positive = P > 0
    if not positive.any():
        return CheckResult(UNDECIDED, "no pair came within R on this trajectory: V2 = V1 here, "
                           "the inference is not falsified by it", value=0.0)
    path = context.save_evidence("collision-D.11-conclusion", t=res.t, r=res.r, v=res.v,
                                 V1=V1, V2=V2, P=P, d7=d7, distances=distances,
                                 pairs=np.array(pairs), V1_without_repulsion=V1_plain)
    return CheckResult(
        REFUTED,
        f"square scenario with (3.15): V2 - V1 = P reaches {P[k]:.3g} at t = {res.t[k]:.3g} s "
        f"(P > 0 on {positive.mean():.0%} of the instants; closest approach "
        f"{distances.min():.3g} m), so 'V2 = V1' is false although V1(0) = V2(0) "
        f"(P(0) = {P[0]:g}, Assumption 40). (D.11) is "
        "an identity between dV2/dt and the (D.7) expression along the repulsive loop, not "
        "dV1/dt there, so it cannot be integrated to V2 = V1; and (D.5)-(D.6) come from (C.7), "
        "proved for the loop without repulsion — V1 along it differs from V1 along the "
        f"repulsive loop by up to {np.abs(V1 - V1_plain).max():.3g}. The practical-formation "
        "conclusion of Theorem 42 (and the boundedness of V2 that collision avoidance needs) "
        "is not proved",
        value=float(P[k]), erratum="E-D.11", evidence=path)


@check("collision.assumption40", "Assumption 40", "numeric")
def assumption40(context):
    """The §3.3.3 initial positions and the square formation satisfy Assumption 40."""
    from sim_validate.collision import SQUARE_INITIAL, SQUARE_OFFSETS, THESIS_R

    initial = np.vstack([np.zeros(2), np.array(SQUARE_INITIAL)[:, :2]])
    desired = np.vstack([np.zeros(2), np.array(SQUARE_OFFSETS)])
    pairs = list(itertools.combinations(range(5), 2))
    d0 = {p: float(np.linalg.norm(initial[p[0]] - initial[p[1]])) for p in pairs}
    df = {p: float(np.linalg.norm(desired[p[0]] - desired[p[1]])) for p in pairs}
    p0, pf = min(d0, key=d0.get), min(df, key=df.get)
    ok = d0[p0] > THESIS_R and df[pf] > THESIS_R
    detail = (f"minimum initial distance {d0[p0]:.4g} m (agents {p0[0]}, {p0[1]}; leader at the "
              f"origin included), minimum distance in the desired square {df[pf]:.4g} m "
              f"(agents {pf[0]}, {pf[1]}), R = {THESIS_R:g} m")
    return CheckResult(VERIFIED if ok else REFUTED, detail, value=d0[p0])
