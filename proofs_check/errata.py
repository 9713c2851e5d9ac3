"""The errata registry: every step of the thesis that a check refutes or that needs correcting.

Each :class:`Erratum` records the thesis references, what the thesis states, the corrected
statement, the checks that prove it (:mod:`proofs_check.registry` ids), the checks that verify
the corrected statement (``corrected_by``) and any hypothesis the correction adds
(``condition``), its severity —
``typo`` (a slip with no effect on any conclusion), ``constant`` (a constant or inequality is
wrong but the argument survives with a corrected value) or ``logic`` (a step or an inference
is false) — and its consequence for :mod:`synth`, computed on the default example
(Figure 2.3, ``τ_M = 0.1 s``, ``δ0 = 0.0625``) by comparing the ``thesis`` and ``corrected``
formula sets on the same Ω and gains.
"""

from dataclasses import dataclass, field
from typing import Any

from synth.exceptions import InternalError

__all__ = ["Erratum", "ERRATA", "errata_by_id", "consequences", "SEVERITIES"]

SEVERITIES = ("typo", "constant", "logic")


@dataclass(frozen=True)
class Erratum:
    """One erratum (see the module docstring)."""

    id: str
    refs: tuple
    thesis: str
    corrected: str
    evidence: tuple
    severity: str
    synth: tuple = field(default_factory=tuple)  # synth quantities whose formula it changes
    note: str = ""
    guarantee: str = ""  # the theorem whose guarantee it decides (synth.guarantees)
    #: ids of the checks that verify the *corrected* statement; empty when no correction is
    #: known (the step stays refuted and every theorem whose proof uses it is not established)
    corrected_by: tuple = ()
    #: a hypothesis the correction adds to the theorem ("" when none)
    condition: str = ""

    def __post_init__(self) -> None:
        if self.severity not in SEVERITIES:
            raise InternalError(f"{self.id}: unknown severity {self.severity!r}")


ERRATA = [
    Erratum("E-2.22", ("(2.22)", "Theorem 24"),
            "cbar >= omega_max / a",
            "cbar >= omega_max / rho, the condition (A.8) needs (and (2.33) states)",
            ("A.8", "A.8-inequality"), "typo",
            note="an extraction or typesetting slip; synth has always used omega_max/rho",
            corrected_by=("A.8", "A.8-inequality")),
    Erratum("E-A.14", ("(A.14)", "(A.15)"),
            "the bound of the leader-input term is written 2 k2 lambda delta0 sqrt(V_c)",
            "2 k2_bar lambda delta0 sqrt(V_c), with k2_bar of (A.15)",
            ("A.14",), "typo",
            corrected_by=("A.14",)),
    Erratum("E-A.21", ("(A.21)", "(A.22)"),
            "sum_k ||e_bar_k|| <= sqrt(N) / (lambda_min(Q) sqrt(omega_min)) sqrt(V_c)",
            "sqrt(N) / (sqrt(lambda_min(Q)) sqrt(omega_min)) sqrt(V_c), as k4_bar of (A.22) uses",
            ("A.21",), "typo",
            corrected_by=("A.21",)),
    Erratum("E-A.29", ("(A.29)", "(A.30)"),
            "(A.30) follows 'by Lemma 15 e)'",
            "by Lemma 15 c) (sums of square roots), which gives the counting factors of "
            "(A.32)-(A.35)",
            ("A.30",), "typo",
            corrected_by=("A.30",)),
    Erratum("E-A.35", ("(A.35)",), "k6 = k6 sqrt(N)", "k6 = k6_bar sqrt(N)", ("A.30",), "typo",
            corrected_by=("A.30",)),
    Erratum("E-A.39", ("(A.39)", "(A.42)", "(B.3)"),
            "c = k3 eps^(3/2) theta^4",
            "c = k3 theta^2: with v2^2 = eps^(3/2) theta^2 sqrt(V_o) the delay term "
            "k3 eps^(3/2) theta^4 int sqrt(V_o) is c int v2^2 with c = k3 theta^2; (A.42) already "
            "uses b/c = 1/(4 theta k3)",
            ("A.39", "A.42", "traj-2.1"), "typo", ("lemma16_c",),
            corrected_by=("A.39-corrected", "A.42")),
    Erratum("E-step5-k", ("Step 5 of Appendix A", "(A.36)", "(A.40)", "(A.52)"),
            "k2_bar eps theta delta0 + k6 eps^(3/2) theta delta0 <= k2 eps theta delta0 with "
            "k2 = max(k2_bar, k6), hence k = k2 eps theta delta0 and beta = 8 k2 / l1",
            "k = (k2_bar + sqrt(eps) k6) eps theta delta0 (<= 2 k2 eps theta delta0) and "
            "beta = 8 (k2_bar + sqrt(eps) k6) / l1",
            ("A-step5-k", "traj-2.1"), "constant", ("beta", "lemma16_k"),
            corrected_by=("A-step5-k-corrected", "traj-2.1")),
    Erratum("E-A.45", ("(A.45)", "(A.50)", "(2.23)", "Theorem 24"),
            "lambda sqrt(lambda_min(Q)) ||e_i|| <= sqrt(e_bar_i^T Q e_bar_i) 'since lambda > 0'",
            "min(lambda, lambda^2) sqrt(lambda_min(Q)) ||e_i|| <= sqrt(e_bar_i^T Q e_bar_i) "
            "(Gamma_lambda = diag(lambda^2, lambda)); so sum ||e_i|| <= (alpha_bar e^(-lambda t/8)"
            " + k/sigma) / (min(lambda, lambda^2) l1): for lambda < 1 — every gain Theorem 24 "
            "certifies on the default example — (2.23) needs an extra factor 1/lambda",
            ("A.45", "T24-conclusion", "traj-2.23-printed", "traj-2.23"), "logic",
            ("ultimate_bound", "l1_lambda"), guarantee="Theorem 24",
            corrected_by=("A.45-corrected", "T24-conclusion-corrected", "traj-2.23")),
    Erratum("E-A.47", ("(A.47)", "(A.48)", "(A.49)"),
            "sqrt(lambda_min(P)) ||x~_ij|| / theta <= sqrt(x_bar^T P x_bar)",
            "min(1, 1/theta) sqrt(lambda_min(P)) ||x~_ij|| <= sqrt(x_bar^T P x_bar), so "
            "sqrt(V_o) >= l2 min(1, 1/theta) sum ||x~_ij||; wrong for theta < 1",
            ("A.47",), "constant",
            note="(A.48) bounds the observer errors only; it is not used in (2.23)",
            corrected_by=("A.47-corrected",)),
    Erratum("E-B.3", ("(B.3)", "Theorem 29"),
            "sqrt(V_c(t1)) + eps^(3/2) theta^2 max_[t1 - tau_M, t1] sqrt(V_o) <= (...) "
            "e^(lambda tau_M/8) e^(-lambda (t1 - t0)/8)",
            "the sum of the two terms is bounded by twice that, and only when the window "
            "[t1 - tau_M, t1] lies after t0, i.e. every dwell time is at least tau_M (a "
            "condition Theorem 29 does not state)",
            ("B.3", "T29-corrected"), "logic", ("adt_threshold", "dwell_time_min"),
            guarantee="Theorem 29",
            corrected_by=("T29-corrected",),
            condition="every dwell time is at least tau_M"),
    Erratum("E-B.9", ("(B.9)", "(B.10)", "Assumption 27"),
            "V_o does not switch: V_o(t_l) = V_o(t_l^-)",
            "the link set changes and Assumption 27 starts every new link with "
            "x~_ij(t_l) = x~_jj(t_l): V_o(t_l) <= N V_o(t_l^-), a factor sqrt(N) on sqrt(V_o)",
            ("B.9", "B.9-bound"), "logic", ("adt_threshold",),
            corrected_by=("B.9-bound", "T29-corrected")),
    Erratum("E-B.13", ("(B.11)", "(B.12)", "(B.13)", "(2.34)"),
            "tau_a > (8 ln(beta K) - 1) / lambda",
            "the chain grows by beta K e^(lambda tau_M/8) per switching, so tau_a > "
            "(8/lambda) ln(beta K) + tau_M; with E-B.3 and E-B.9: tau_a > (8/lambda) "
            "ln(2 K max(beta, sqrt N)) + tau_M",
            ("B.13", "T29-corrected"), "constant", ("adt_threshold",),
            corrected_by=("T29-corrected",)),
    Erratum("E-L15-j", ("Lemma 15",),
            "proof of (j): det(A ⊗ B) = (det A)^m (det B)^n, then '= (det A)^n (det B)^m'",
            "(det A)^m (det B)^n for A n x n, B m x m; the claim (j) itself holds",
            ("L15j-proof", "L15j"), "typo",
            corrected_by=("L15j",)),
    Erratum("E-L16-alpha", ("Lemma 16", "(2.2)"),
            "there exists alpha_bar >= 0 ..., with alpha_bar = W(v_0) - k/sigma",
            "alpha_bar = max(W(v_0) - k/sigma, 0): W(v_0) - k/sigma can be negative (the bound "
            "(2.2) then holds a fortiori)",
            ("L16-alpha", "L16-comparison"), "typo",
            corrected_by=("L16-comparison",)),
    Erratum("E-3.11", ("(3.11)", "(3.12)", "Appendix D", "Theorem 42"),
            "q_ij tends to infinity as the inter-agent distance tends to r; lim_(||r_ij|| -> r) "
            "q_ij = inf",
            "the singularity of (3.11) is at ||r_ij|| = 2r (from above); q_ij = 0 at r and on the "
            "whole disc ||r_ij|| < 2r, so a pair that gets closer than 2r feels no repulsion",
            ("collision.singularity-3.11", "collision.gradient-3.12"), "typo",
            note="synth and sim-validate use R > 2r and report distances against 2r",
            corrected_by=("collision.gradient-3.12",)),
    Erratum("E-C.2", ("(C.2)", "Appendix C", "(3.6)"),
            "x_bar' = ... - B u_j/theta - B f'_{i,v}/theta, and the observer of Appendix C is "
            "driven by B f'_{i,v}",
            "+ B f'_{j,v}/theta, the feed-forward of (3.6) (the observer of agent j's state uses "
            "j's formation velocity); with it the formation loop reduces exactly to the "
            "consensus loop",
            ("formation.C.2-printed", "formation.C-reduction", "formation.C-reduction-numeric"),
            "typo", note="the simulator implements (3.6)",
            corrected_by=("formation.C-reduction", "formation.C-reduction-numeric")),
    Erratum("E-D.8", ("(D.8)", "Appendix D"),
            "the second line of (D.8) writes dV2/dt without the leader terms",
            "dV2/dt also contains sum_i dq_i0/dr_i (v_i - v_0), which (D.9) restores",
            ("collision.D.8-leader-terms", "collision.D.8-D.11-algebra"), "typo",
            corrected_by=("collision.D.8-D.11-algebra",)),
    Erratum("E-D.11", ("(D.5)", "(D.11)", "Theorem 42", "Appendix D"),
            "V2' = V1' implies V2 = V1 <= (alpha e^(-lambda t/gamma) + beta delta0/lambda)^2/2 "
            "along the loop with repulsion (3.15), hence no collision",
            "the derivative identity holds, but (D.5) is the bound (C.7) of the loop WITHOUT "
            "repulsion, and V2 - V1 is the potential, which is positive whenever agents come "
            "within R: the conclusion of Theorem 42 does not follow",
            ("collision.D.11-conclusion", "collision.D.11-identity-trajectory"), "logic",
            note="only simulations support collision avoidance", guarantee="Theorem 42"),
]


def errata_by_id() -> dict[str, Erratum]:
    """``{id: Erratum}`` including the errata other modules register (see :func:`register`)."""
    return {e.id: e for e in ERRATA}


def register(erratum: Erratum) -> Erratum:
    """Add an erratum (used by the modules that check §3.3 and Appendices C-D, and Lemmas)."""
    if erratum.id in errata_by_id():
        raise InternalError(f"duplicate erratum {erratum.id}")
    ERRATA.append(erratum)
    return erratum


def _fmt(x):
    return f"{x:.6g}"


def _change(new, old):
    if not old:
        return ""
    r = new / old
    if abs(r - 1) < 0.01:
        return f" ({(r - 1) * 100:+.3g} %)"
    return f" (x{r:.3g})"


def consequences(ctx: Any) -> dict[str, str]:
    """``{erratum id: consequence text}`` on the default example (computed, not typed in)."""
    t24 = ctx.theorem24("corrected")
    diffs = {d["name"]: d for d in t24.formula_differences("thesis")}
    from synth.examples import resolve_graphs
    from synth.theorem29 import theorem29

    key = ("t29", "fig-2.16")
    if key not in ctx._simulations:
        nets = [n for n, _ in resolve_graphs("thesis-fig-2.16")]
        ctx._simulations[key] = theorem29(nets, 0.2)
    t29 = ctx._simulations[key]
    diffs29 = {d["name"]: d for d in t29.formula_differences("thesis")}
    out = {}
    for e in ERRATA:
        parts = []
        for name in e.synth:
            d = diffs.get(name) or diffs29.get(name)
            if d is None:
                continue
            where = "Theorem 24, default example" if name in diffs else \
                "Theorem 29, switching set thesis-fig-2.16"
            change = _change(d["value"], d["other_value"])
            parts.append(f"{name} {' '.join(d['refs'])} ({where}): thesis {_fmt(d['other_value'])}"
                         f" -> corrected {_fmt(d['value'])}{change}")
        if e.guarantee:
            from synth.guarantees import guarantee

            thesis_g = guarantee(e.guarantee, "thesis")
            corrected_g = guarantee(e.guarantee, "corrected")

            def status(g):
                return "established" if g.established else g.status.value.replace(
                    "not ", "NOT ")
            parts.append(f"{e.guarantee}: {status(thesis_g)} as printed, "
                         f"{status(corrected_g)} with the corrected formulas "
                         "(synth.guarantees)")
        if parts:
            out[e.id] = "; ".join(parts)
        elif e.synth:
            out[e.id] = "changes " + ", ".join(e.synth) + " (no numeric change on the examples)"
        else:
            out[e.id] = ("none: no quantity synth computes depends on it"
                         + (f" ({e.note})" if e.note else ""))
    return out
