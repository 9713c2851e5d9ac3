"""Numeric checks of the inequalities of Appendix A, Step 4, over random instances.

An *instance* is a random network with a spanning tree rooted at the leader (2 to 8
followers, random extra edges and weights), a verified Ω at a random scale, gains satisfying
(2.22) and ``λ = εθ`` with ``ε in (0, 1)``, random tracking errors ``ē_i``, random observer
errors ``x̄_ij`` on every link, a random leader input with ``||u_0|| <= δ0`` and random
sample-hold errors ``z_ij``.  For each displayed inequality ``L <= R`` the check evaluates both
sides exactly as printed and reports the worst ratio ``L/R`` over the instances (``<= 1``: the
inequality held every time; the tolerance is ``1e-9``, far above rounding).  ``m = 1`` suffices:
every matrix of the proof is ``X ⊗ I_m`` and the inequalities hold componentwise summed.
"""

import math
from typing import Any

import numpy as np

from ..registration import REFUTED, VERIFIED, CheckResult, check

__all__ = ["random_instance", "Instance", "TOLERANCE", "ratio"]

#: Relative slack allowed for rounding in ``L <= R``.
TOLERANCE = 1e-9


def _matrices():
    """``A, B, C`` (2.9)-(2.10) and ``P, Q, K_o, K_c`` of (A.2)-(A.3) from :mod:`synth.riccati`
    (m = 1), with the eigenvalues and norms the constants of Appendix A use."""
    from synth.riccati import double_integrator, observer_controller_matrices

    mats = observer_controller_matrices(1)
    return (*double_integrator(1), mats.P, mats.Q, mats.K_o, mats.K_c, mats.eigen_summary())


# the step inequalities are evaluated with the matrices synth uses (not a copy of them)
A, B, C, P, Q, K_o, K_c, _EIGEN = _matrices()
LMIN_P, LMAX_P = _EIGEN["lambda_min_P"], _EIGEN["lambda_max_P"]
LMIN_Q, LMAX_Q = _EIGEN["lambda_min_Q"], _EIGEN["lambda_max_Q"]
K_O_NORM, K_C_NORM = _EIGEN["K_o_norm"], _EIGEN["K_c_norm"]


def _network(rng, N):
    from synth.graph import Network

    order = rng.permutation(N)
    edges = {}
    for k in range(1, N):
        edges[(int(order[rng.integers(0, k)]) + 1, int(order[k]) + 1)] = 1.0
    for _ in range(int(rng.integers(0, 2 * N + 1))):
        j, i = (int(x) for x in rng.integers(1, N + 1, size=2))
        if i != j:
            edges[(j, i)] = 1.0
    weights = [float(rng.choice([1.0, rng.uniform(0.2, 3.0)])) for _ in edges]
    pinned = {int(order[0]) + 1} | {int(x) + 1 for x in np.flatnonzero(rng.random(N) < 0.3)}
    return Network.from_edges(N, [list(e) for e in edges], sorted(pinned), weights)


class Instance:
    """A random instance of the quantities of Step 4 (see the module docstring)."""

    def __init__(self, rng: np.random.Generator) -> None:
        from sim_validate.model import links_and_weights
        from synth.omega import omega_closed_form

        N = int(rng.integers(2, 9))
        self.net = net = _network(rng, N)
        self.N = N
        H = net.H
        self.H = H
        self.b = net.pinning
        om = omega_closed_form(H).scaled(float(10 ** rng.uniform(-2, 2)))
        self.omega = om.omega
        self.rho = om.rho
        self.wmax, self.wmin = om.omega_max, om.omega_min
        self.hmax = float(np.abs(H).max())
        self.Hn = float(np.linalg.norm(H, 2))
        self.cbar = self.wmax / self.rho * float(1 + rng.exponential(0.5))  # (2.22)
        self.theta = float(10 ** rng.uniform(-2, 2))
        self.eps = float(rng.uniform(0.01, 1.0))
        self.lam = self.eps * self.theta
        self.delta0 = float(rng.exponential(1.0))
        self.links = sorted(links_and_weights(net))  # (i, j) incl. (i, i) and (i, 0)
        scale = float(10 ** rng.uniform(-3, 3))
        self.eb = rng.normal(size=(N, 2)) * scale * rng.random((N, 1))
        self.xb = {link: rng.normal(size=2) * float(10 ** rng.uniform(-3, 3))
                   for link in self.links}
        u0 = rng.normal(size=1)
        self.u0 = u0 / max(float(np.linalg.norm(u0)), 1e-300) * self.delta0 * rng.random()
        self.z = {link: float(rng.normal() * 10 ** rng.uniform(-3, 3)) for link in self.links}
        self.GD = np.diag([self.lam**2, self.lam * self.theta])  # Γ_λ Δ_θ^-1

    # ---- the quantities of Step 4
    def Vc(self) -> float:
        return float(sum(w * e @ Q @ e for w, e in zip(self.omega, self.eb)))  # (A.4)

    def Vo_link(self, link: tuple[int, int]) -> float:
        x = self.xb[link]
        return float(x @ P @ x)  # (A.5)

    def Vo(self) -> float:
        return float(sum(self.Vo_link(link) for link in self.links))  # (A.6), s_ij = 1 on links

    def u(self, j: int) -> float:
        """Follower j's input (2.17), written in the coordinates of Step 2 (j = 1..N):
        ``u_j = -c̄ K_c (Σ_k h_jk (ē_k + Γ_λΔ_θ^{-1} x̄_jk) - b_j Γ_λΔ_θ^{-1} x̄_j0)``.

        A deliberate second implementation of the control law, in the scaled coordinates the
        proof uses (the first is :func:`synth.certify.loop.consensus_loop`); the test
        ``tests/proofs_check/test_numeric.py`` ties the two (relative 1e-12)."""
        H = self.H
        acc = np.zeros(2)
        for k in range(1, self.N + 1):
            if H[j - 1, k - 1] != 0:
                acc += H[j - 1, k - 1] * (self.eb[k - 1] + self.GD @ self.xb[(j, k)])
        if self.b[j - 1] > 0:
            acc -= self.b[j - 1] * (self.GD @ self.xb[(j, 0)])
        return -self.cbar * float((K_c @ acc)[0])

    def constants(self) -> dict[str, Any]:
        """k1, k̄2, ..., k6 of Step 4, evaluated by the formulas ``synth`` prints (formula set
        ``thesis``, :mod:`synth.formulas`) on this instance, so that every Step-4 check
        exercises them."""
        from synth.formulas import get_formula_set

        formulas = get_formula_set("thesis")
        values = {"cbar": self.cbar, "N": self.N, "omega_max": self.wmax,
                  "omega_min": self.wmin, "H_norm": self.Hn, "h_max": self.hmax,
                  "lambda_min_P": LMIN_P, "lambda_max_P": LMAX_P, "lambda_min_Q": LMIN_Q,
                  "lambda_max_Q": LMAX_Q, "K_o_norm": K_O_NORM, "K_c_norm": K_C_NORM}
        for name in ("k1", "k2_bar", "k3_bar", "k4_bar", "k5_bar", "k6_bar", "k3", "k4", "k5",
                     "k6"):
            values[name] = formulas[name](values)
        return {name: values[name] for name in ("k1", "k2_bar", "k3_bar", "k4_bar", "k5_bar",
                                                "k6_bar", "k3", "k4", "k5", "k6")}


def random_instance(rng: np.random.Generator) -> Instance:
    """A fresh :class:`Instance`."""
    return Instance(rng)


def ratio(lhs: float, rhs: float) -> float:
    """How close ``lhs <= rhs`` is to failing: ``lhs/rhs`` for ``rhs > 0``, ``rhs/lhs`` when
    both are negative (so ``-2 <= -1`` gives 0.5), 1 for ``0 <= 0`` and ``inf`` when
    ``lhs > 0 >= rhs``.  Values above 1 are violations."""
    if rhs > 0:
        return lhs / rhs
    if lhs < 0:
        return rhs / lhs
    if lhs <= TOLERANCE * abs(rhs) and rhs == 0:
        return 1.0 if lhs == 0 else 0.0
    return math.inf


def _run(ctx, name, evaluate, refs, erratum=None):
    rng = ctx.rng(name)
    worst, worst_case = -math.inf, None
    for k in range(ctx.examples):
        inst = Instance(rng)
        for lhs, rhs in evaluate(inst):
            r = ratio(lhs, rhs)
            if r > worst:
                worst, worst_case = r, (k, inst.N, lhs, rhs)
    if worst <= 1 + TOLERANCE:
        return CheckResult(VERIFIED, f"{refs}: held on {ctx.examples} random instances, worst "
                           f"ratio lhs/rhs = {worst:.6g}", float(worst))
    k, N, lhs, rhs = worst_case
    return CheckResult(REFUTED, f"{refs}: violated, worst ratio {worst:.6g} (instance {k}, "
                       f"N = {N}: {lhs:.6g} > {rhs:.6g})", float(worst), erratum,
                       f"instance {k} of seed {ctx.seed}")


# ----------------------------------------------------------------------- Step 4.1, (A.7)-(A.16)
def _eta_c_dot_terms(inst):
    """The four parts of η̇^c (Step 3): drift+consensus, observer terms, leader term, u0."""
    N, lam, cb = inst.N, inst.lam, inst.cbar
    H, b = inst.H, inst.b
    BK = B @ K_c
    drift = np.array([lam * A @ inst.eb[i] - cb * lam * sum(H[i, k] * BK @ inst.eb[k]
                                                           for k in range(N))
                      for i in range(N)])
    obs = np.array([-cb * lam * sum(H[i, k] * (BK @ inst.GD @ inst.xb[(i + 1, k + 1)])
                                    for k in range(N) if H[i, k] != 0) for i in range(N)])
    leader = np.array([cb * lam * b[i] * (BK @ inst.GD @ inst.xb[(i + 1, 0)])
                       if b[i] > 0 else np.zeros(2) for i in range(N)])
    inp = np.array([-lam * (B @ inst.u0) for _ in range(N)])
    return drift, obs, leader, inp


def _quad(inst, parts):
    """2 η^T (Ω ⊗ Q) (part) summed over followers."""
    return float(2 * sum(w * inst.eb[i] @ Q @ parts[i] for i, w in enumerate(inst.omega)))


@check("A.8-inequality", ("(A.7)", "(A.8)"), "numeric")
def _A8(ctx):
    """The consensus part of V̄̇_c is <= -λ V̄_c when c̄ >= ω_max/ρ."""
    def ev(inst):
        drift, _, _, _ = _eta_c_dot_terms(inst)
        yield _quad(inst, drift), -inst.lam * inst.Vc()
    return _run(ctx, "A.8", ev, "(A.8)")


@check("A.11", ("(A.9)", "(A.10)", "(A.11)"), "numeric")
def _A11(ctx):
    """The leader-observer term of (A.7) against (A.11)."""
    def ev(inst):
        _, _, leader, _ = _eta_c_dot_terms(inst)
        vo0 = sum(inst.Vo_link(link) for link in inst.links if link[1] == 0)
        rhs = (2 * inst.cbar * inst.lam * inst.lam * inst.theta * math.sqrt(inst.wmax)
               * math.sqrt(LMAX_Q / LMIN_P) * K_C_NORM * math.sqrt(inst.Vc())
               * math.sqrt(vo0))
        yield _quad(inst, leader), rhs
    return _run(ctx, "A.11", ev, "(A.11)")


@check("A.12", ("(A.12)",), "numeric")
def _A12(ctx):
    """The follower-observer term of (A.7) against (A.12)."""
    def ev(inst):
        _, obs, _, _ = _eta_c_dot_terms(inst)
        per = sum(math.sqrt(sum(inst.Vo_link(link) for link in inst.links
                                if link[0] == i and link[1] >= 1)) for i in range(1, inst.N + 1))
        rhs = (2 * inst.cbar * inst.lam * math.sqrt(inst.wmax) * math.sqrt(LMAX_Q / LMIN_P)
               * inst.Hn * K_C_NORM * inst.lam * inst.theta * math.sqrt(inst.Vc()) * per)
        yield _quad(inst, obs), rhs
    return _run(ctx, "A.12", ev, "(A.12)")


@check("A.13", ("(A.13)",), "numeric")
def _A13(ctx):
    """(A.11) + (A.12) <= 2 k1 λ ‖Γ_λΔ_θ^-1‖ √V̄_c √V̄_o (Lemma 15(c) over N + 1 terms)."""
    def ev(inst):
        _, obs, leader, _ = _eta_c_dot_terms(inst)
        k1 = inst.constants()["k1"]
        rhs = 2 * k1 * inst.lam * inst.lam * inst.theta * math.sqrt(inst.Vc() * inst.Vo())
        yield _quad(inst, obs) + _quad(inst, leader), rhs
    return _run(ctx, "A.13", ev, "(A.13)")


@check("A.14", ("(A.14)", "(A.15)"), "numeric")
def _A14(ctx):
    """The leader-input term of (A.7) is <= 2 k̄2 λ δ0 √V̄_c."""
    def ev(inst):
        _, _, _, inp = _eta_c_dot_terms(inst)
        k2b = inst.constants()["k2_bar"]
        yield _quad(inst, inp), 2 * k2b * inst.lam * inst.delta0 * math.sqrt(inst.Vc())
    return _run(ctx, "A.14", ev, "(A.14)")


@check("A.16", ("(A.16)",), "numeric")
def _A16(ctx):
    """V̄̇_c <= -λV̄_c + 2k1λ‖Γ_λΔ_θ^-1‖√V̄_c√V̄_o + 2k̄2λδ0√V̄_c (instantaneous, random states)."""
    def ev(inst):
        total = sum(_quad(inst, part) for part in _eta_c_dot_terms(inst))
        c = inst.constants()
        Vc, Vo = inst.Vc(), inst.Vo()
        rhs = (-inst.lam * Vc + 2 * c["k1"] * inst.lam * inst.lam * inst.theta
               * math.sqrt(Vc * Vo) + 2 * c["k2_bar"] * inst.lam * inst.delta0 * math.sqrt(Vc))
        yield total, rhs
    return _run(ctx, "A.16", ev, "(A.16)")


# ------------------------------------------------------------------ Step 4.2, (A.17)-(A.27)
def _link_terms(inst, link):
    """The three parts of V̇_o(x̄_ij) in (A.17): drift, z term, input term."""
    th = inst.theta
    x = inst.xb[link]
    drift = th * x @ ((A - K_o @ C).T @ P + P @ (A - K_o @ C)) @ x
    zterm = -2 * th * x @ P @ K_o[:, 0] * inst.z[link]
    uj = float(inst.u0[0]) if link[1] == 0 else inst.u(link[1])
    inp = -(2 / th) * x @ P @ B[:, 0] * uj
    return float(drift), float(zterm), float(inp)


@check("A.19", ("(A.19)",), "numeric")
def _A19(ctx):
    """-2θ x̄^T P K_o z <= 2θ √λmax(P) ‖K_o‖ √V_o ‖z‖."""
    def ev(inst):
        for link in inst.links:
            _, zterm, _ = _link_terms(inst, link)
            yield zterm, (2 * inst.theta * math.sqrt(LMAX_P) * K_O_NORM
                          * math.sqrt(inst.Vo_link(link)) * abs(inst.z[link]))
    return _run(ctx, "A.19", ev, "(A.19)")


@check("A.21", ("(A.21)", "(A.22)", "(A.23)"), "numeric")
def _A21(ctx):
    """-(2/θ) x̄_ij^T P B u_j <= (2/θ)(k̄4 √V̄_c + k̄5 ‖Γ_λΔ_θ^-1‖ Σ_k s_jk √V_o(x̄_jk)) √V_o."""
    def ev(inst):
        c = inst.constants()
        for link in inst.links:
            if link[1] == 0:
                continue
            _, _, inp = _link_terms(inst, link)
            j = link[1]
            own = sum(math.sqrt(inst.Vo_link(lk)) for lk in inst.links if lk[0] == j)
            rhs = (2 / inst.theta) * math.sqrt(inst.Vo_link(link)) * (
                c["k4_bar"] * math.sqrt(inst.Vc()) + c["k5_bar"] * inst.lam * inst.theta * own)
            yield inp, rhs
    return _run(ctx, "A.21", ev, "(A.21)")


@check("A.24", ("(A.24)", "(A.25)"), "numeric")
def _A24(ctx):
    """-(2/θ) x̄_i0^T P B u_0 <= (2/θ) δ0 k̄6 √V_o(x̄_i0)."""
    def ev(inst):
        for link in inst.links:
            if link[1] == 0:
                _, _, inp = _link_terms(inst, link)
                yield inp, (2 / inst.theta) * inst.delta0 * math.sqrt(LMAX_P) * math.sqrt(
                    inst.Vo_link(link))
    return _run(ctx, "A.24", ev, "(A.24)")


@check("A.30", ("(A.26)", "(A.27)", "(A.29)", "(A.30)", "(A.31)", "(A.32)", "(A.33)", "(A.34)",
                "(A.35)"), "numeric")
def _A30(ctx):
    """The aggregate (A.30)-(A.31) with the counting constants k3..k6 of (A.32)-(A.35).

    The z terms are bounded through (A.20) by the delay integral; here each link gets a random
    integral ``I_ij <= I`` with ``|z_ij| <= θ ∫ ‖x̄_ij‖ <= θ I_ij / √λmin(P)`` (the bound the
    proof uses), and the aggregate must be dominated by the right-hand side with ``I``.
    """
    def ev(inst):
        c = inst.constants()
        th, lam = inst.theta, inst.lam
        Vc, Vo = inst.Vc(), inst.Vo()
        rng = np.random.default_rng(inst.N * 7919 + len(inst.links))
        Idel = float(rng.exponential(1.0)) * math.sqrt(Vo) * 0.1
        total = 0.0
        for link in inst.links:
            drift, _, inp = _link_terms(inst, link)
            Iij = Idel * float(rng.random())
            z = th * Iij / math.sqrt(LMIN_P) * float(rng.choice([-1.0, 1.0]))
            zterm = -2 * th * inst.xb[link] @ P @ K_o[:, 0] * z
            total += drift + float(zterm) + inp
        rhs = (-th * Vo + 2 * th**2 * c["k3"] * math.sqrt(Vo) * Idel + 2 * lam * c["k5"] * Vo
               + 2 * c["k4"] / th * math.sqrt(Vo * Vc) + 2 * c["k6"] / th * inst.delta0
               * math.sqrt(Vo))
        yield total, rhs
    return _run(ctx, "A.30", ev, "(A.30)-(A.31)")
