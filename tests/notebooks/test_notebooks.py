"""Execute the notebooks and assert their conclusions on the values they compute.

Every notebook keeps its conclusions in a dict ``results`` (numbers and booleans, by name). The
test runs the notebook top to bottom with nbclient (a cell that raises fails the test), then one
extra cell that prints ``results`` as JSON after :data:`MARKER`, and checks each conclusion of
:data:`CONCLUSIONS` against those numbers: with the tolerance stated next to it, against the
thesis or a published value, a closed form, or a recomputation here where that is cheap.
"""

import json
import math
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient
from periodic_helpers import A_BENCH, B_BENCH, K_BENCH, periodic_limit, zoh_radius

NOTEBOOKS = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("*.ipynb"))

#: Prefix of the line carrying the notebook's ``results`` as JSON.
MARKER = "NOTEBOOK-RESULTS-JSON:"
_DUMP = ("import json as _json\n"
         f"print({MARKER!r} + _json.dumps(results, default=lambda x: x.tolist()))")

#: √5 − 1: λ√λmin(Q)/(λ²√Q11) at λ = 1/2 (E-A.45, Q = [[1, 1], [1, 2]]) and
#: √λmin(P)/(θ√P11) at θ = 1/2 (E-A.47, P = [[1, -1], [-1, 2]]); λmin = (3 − √5)/2 for both.
GOLDEN = math.sqrt(5) - 1


def run_notebook(path, tmp_path):
    """Execute ``path`` plus the dump cell; return the notebook's ``results``."""
    nb = nbformat.read(path, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(_DUMP))
    client = NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()   # raises CellExecutionError if any cell raises
    text = "".join(o.get("text", "") for o in nb.cells[-1].outputs)
    lines = [line for line in text.splitlines() if line.startswith(MARKER)]
    assert len(lines) == 1, f"{path.name}: no results line in {text[:200]!r}"
    return json.loads(lines[0][len(MARKER):])


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_conclusions(path, tmp_path):
    prefix = path.name[:3]
    assert prefix in CONCLUSIONS, f"{path.name}: no conclusions listed for it in this test"
    results = run_notebook(path, tmp_path)
    failures = []
    for conclusion, verify in CONCLUSIONS[prefix].items():
        try:
            verify(results)
        except (AssertionError, KeyError, TypeError) as exc:
            failures.append(f"{conclusion}: {type(exc).__name__} {exc}")
    assert not failures, f"{path.name}:\n" + "\n".join(failures)


# ------------------------------------------------------------------------------------ helpers
def close(value, expected, rel=1e-12, abs=0.0):
    assert math.isclose(value, expected, rel_tol=rel, abs_tol=abs), \
        f"{value!r} != {expected!r} (rel {rel:g}, abs {abs:g})"


def below(value, bound):
    assert value < bound, f"{value!r} is not below {bound!r}"


def at_most(value, bound):
    assert value <= bound, f"{value!r} exceeds {bound!r}"


def is_(value, expected):
    assert value is expected, f"{value!r} is not {expected!r}"


def ordered(values):
    assert all(a < b for a, b in zip(values, values[1:])), f"not increasing: {values}"


# ----------------------------------------------------------------------- independent recomputation
def periodic_limit_benchmark():
    """First unstable period of the ZOH benchmark, bisected to 1e-9 s (5e-10 relative at the
    limit's 1.73 s): the upper end of :func:`periodic_helpers.periodic_limit`'s bracket."""
    return periodic_limit(zoh_radius(A_BENCH, B_BENCH, K_BENCH), 3.0, 300, rtol=5e-10)[1]


def _within_one_step(excess, step):
    at_most(-1e-9, excess)
    at_most(excess, step + 1e-9)


def beta_printed(k2b, k6, l1):
    """β = 8 k2/l1, k2 = max(k̄2, k6) of (A.36), (A.52)."""
    return 8 * max(k2b, k6) / l1


def beta_corrected(k2b, k6, l1, lam, theta):
    """β = 8 (k̄2 + √ε k6)/l1, ε = λ/θ (E-step5-k)."""
    return 8 * (k2b + math.sqrt(lam / theta) * k6) / l1


def adt_corrected(beta, K, lam, N, tau_M):
    """τ_a > (8/λ) ln(2K max(β, √N)) + τ_M (E-B.3, E-B.9, E-B.13)."""
    return 8 / lam * math.log(2 * K * max(beta, math.sqrt(N))) + tau_M


#: Per notebook (by the number of its name): each conclusion it states, and the assertion on
#: its computed values.
CONCLUSIONS = {
    "01-": {
        "no check undecided": lambda r: close(r["undecided"], 0),
        "every refutation is explained by a registered erratum": lambda r: (
            close(r["refuted_without_erratum"], 0), below(0, r["refuted"])),
        # λ = 1/2, e = (1, 0): the two sides of (A.45) are (√5 − 1)/4 and 1/4
        "(A.45) refuted, ratio sqrt(5) - 1 (E-A.45)": lambda r: (
            is_(r["A.45 refuted"], True), is_(r["A.45 erratum"], True),
            close(r["A.45 ratio"], GOLDEN, rel=1e-12)),
        "(2.23) as printed refuted (T24-conclusion, traj-2.23-printed)": lambda r: (
            is_(r["T24-conclusion refuted"], True), is_(r["T24-conclusion erratum"], True),
            is_(r["traj-2.23-printed refuted"], True)),
        "the region is unchanged by the corrections": lambda r: [
            close(r[f"{k} corrected"], r[f"{k} printed"], rel=1e-12)
            for k in ("theta_max", "lambda_max", "cbar_min", "epsilon_star", "lam", "theta")],
        # the ultimate bound beta delta0 / lambda, and beta delta0 / lambda^2 for lambda < 1
        "the ultimate bound (2.23) changes by beta_c / beta_p / lambda": lambda r: (
            below(r["lam corrected"], 1),
            close(r["beta printed"], beta_printed(r["k2_bar printed"], r["k6 printed"],
                                                   r["l1 printed"]), rel=1e-12),
            close(r["beta corrected"], beta_corrected(
                r["k2_bar corrected"], r["k6 corrected"], r["l1 corrected"],
                r["lam corrected"], r["theta corrected"]), rel=1e-12),
            close(r["ultimate_bound printed"],
                  r["beta printed"] * r["delta0 printed"] / r["lam printed"], rel=1e-12),
            close(r["ultimate_bound corrected"],
                  r["beta corrected"] * r["delta0 corrected"] / r["lam corrected"] ** 2,
                  rel=1e-12)),
        "the thesis's gains are not certified": lambda r: [
            (is_(r[f"{g} certified"], False), below(1e3, r[f"{g} theta / theta_max"]))
            for g in ("(13, 1.2, 1)", "(8, 0.8, 1)")],
    },
    "02-": {
        # the introduction: "only for theta < 6e-3 and lambda < 2.5e-10" (to the digits printed)
        "Theorem 24's region on the default example": lambda r: (
            close(r["theta_max"], 6e-3, rel=0.01), close(r["lambda_max"], 2.5e-10, rel=0.02)),
        "the thesis's gains lie outside it": lambda r: (
            is_(r["(13, 1.2, 1) in Theorem 24"], False),
            is_(r["(8, 0.8, 1) in Theorem 24"], False)),
        "each row of E is -B^T on one observer error": lambda r: (
            is_(r["F = 0"], True), is_(r["E rows are -B^T"], True)),
        # the grid's first unstable h lies within one grid step above the exact limit (bisected
        # here to 1e-9)
        "the exact periodic limit": lambda r: _within_one_step(
            r["periodic_limit"] - periodic_limit_benchmark(), r["grid_step"]),
        "in order of conservatism, all below the periodic limit": lambda r: ordered(
            [r["tau_M jensen"], r["tau_M wirtinger"], r["tau_M looped"], r["tau_M clock"],
             r["periodic_limit"]]),
        # Fridman et al. (2004): 0.869 s; the bisection stops at a relative 1e-3
        "jensen reproduces the published 0.869 s": lambda r: close(r["tau_M jensen"], 0.869,
                                                                   abs=0.005),
        "the Wirtinger certificate at 1.2 s, re-verified by hand": lambda r: (
            is_(r["wirtinger at 1.2 certified"], True), below(0, r["wirtinger min eig P"]),
            at_most(0, r["wirtinger min eig W"]),
            below(r["wirtinger lambda_max(Phi) / norm"], -1e-9)),
        "certified at tau_M = 0.1 s (both gains)": lambda r: [
            (is_(r[f"{g} certified"], True), at_most(0.1, r[f"{g} largest tau_M"]),
             below(0, r[f"{g} decay rate"])) for g in ("(8.0, 0.8, 1.0)", "(13.0, 1.2, 1.0)")],
        "simulated decay rate >= certified": lambda r: at_most(r["certified decay rate"],
                                                               r["simulated decay rate"]),
    },
    "03-": {
        "the rewrite reproduces the loop": lambda r: (
            is_(r["W S = H"], True), below(r["invariant residual"], 1e-12),
            below(r["intertwine residual"], 1e-13), is_(r["T Pi onto"], True),
            below(0, r["resets"]), below(r["rewrite mismatch"], 1e-9)),
        "the modal reduction is exact": lambda r: (
            below(r["mode error"], 1e-10), below(r["network transfer error"], 1e-8)),
        "the certificate proves dV/dt < 0 between resets": lambda r: (
            is_(r["condition 1"], True), is_(r["condition 2"], True), is_(r["condition 3"], True),
            below(r["rounding bound"], r["smallest mode margin"]),
            below(r["link LMI lambda_max / norm"], -1e-9), is_(r["verify_block agrees"], True),
            is_(r["certified"], True), below(0, r["V min eig"]),
            below(r["dV/dt lambda_max / norm"], 0)),
        "tampered certificates rejected": lambda r: (
            close(r["tampered accepted"], 0), close(r["tampered cases"], 7)),
        "per-follower Lyapunov structure infeasible in continuous time": lambda r: (
            is_(r["block-diagonal infeasible"], True),
            below(r["dual rounding bound"], r["dual block min eig"]),
            is_(r["full P feasible"], True)),
        "certified below the periodic limit": lambda r: (
            close(r["periodic limit reduced"], r["periodic limit whole loop"], rel=0),
            is_(r["largest tau_M certified"], True),
            below(r["largest certified tau_M"], r["periodic limit reduced"])),
        # both boundaries are bisected to 1e-6 in cbar; they are the same point in theory
        "every mode is Hurwitz exactly when the continuous-time loop is": lambda r: (
            below(r["spectra mismatch"], 1e-6), is_(r["Hurwitz agree"], True),
            close(r["Hurwitz outcomes"], 2),
            close(r["boundary loop"], r["boundary modes"], rel=0, abs=2e-6)),
        "kappa = 1": lambda r: close(r["kappa"], 1.0, rel=0, abs=1e-12),
        "the dense certificate proves dV/dt < 0 between resets": lambda r: (
            is_(r["dense certified"], True), is_(r["dense V positive definite"], True),
            below(r["dense dV/dt lambda_max / norm"], 0)),
        "the phase terms are needed at this tau_M": lambda r: (
            is_(r["dense certified"], True), is_(r["no phase certified"], False),
            is_(r["modal certified"], False)),
        # section 8: P(Z) assembled in numpy from Z agrees with the certificate's P to rounding
        # (the same sum, computed twice), P(Z) > 0 and the network LMI < 0 by hand; the
        # largest certified tau_M is below the exact synchronous periodic limit
        "the polynomial form certifies where the modal form fails": lambda r: (
            is_(r["poly modal certified"], False), is_(r["poly certified"], True),
            below(r["poly assembled"], 1e-12), below(0, r["poly P min eig"]),
            below(r["poly LMI lambda_max / norm"], 0),
            at_most(0.05, r["poly largest tau_M"]),
            below(r["poly largest tau_M"], r["poly periodic limit"])),
    },
    "04-": {
        "both Theorem 29 thresholds recomputed from beta, K and lambda": lambda r: (
            close(r["adt printed"], (8 * math.log(r["beta"] * r["K"]) - 1) / r["lambda"]),
            close(r["adt corrected"], adt_corrected(r["beta"], r["K"], r["lambda"], r["N"],
                                                    r["tau_M"]))),
        # §6: "corrected, it holds but asks for tau_a ≈ 9e8 s ... lambda ≈ 2e-8"
        "the corrected Theorem 29 asks for about 9e8 s at lambda about 2e-8": lambda r: (
            close(r["adt corrected"], 9e8, rel=0.06), close(r["lambda"], 2e-8, rel=0.15),
            is_(r["established printed"], False), is_(r["established corrected"], True)),
        "the thesis's gains (10, 0.7, 1.6) lie outside Theorem 29's region": lambda r: is_(
            r["gains"][0] > r["theta_max"] or r["gains"][1] > r["lambda_max"], True),
        # lambda_max(J_o^T J_o) of a 0/1 copy map is the largest column count: an integer
        "V_o jumps at a switching (E-B.9), by at most N": lambda r: (
            below(1, r["largest V_o jump"]), at_most(r["largest V_o jump"], r["N"]),
            close(r["largest V_o jump"], round(r["largest V_o jump"]), rel=0, abs=1e-9)),
        "each row of J_pq copies one entry of xi_p (or is 0 for a new leader link)": lambda r:
            is_(r["J rows copy one entry"], True),
        # §2 and §6: tau_a* ≈ 3.9 s (the search over alpha finds 3.94 s, alpha = 0.25 is fixed)
        "the certified threshold is below 10 s": lambda r: (
            is_(r["certified"], True), close(r["tau_a*"], 3.9, abs=0.1), below(r["tau_a*"], 10)),
        "the certified threshold is at least 10^7 times below the corrected Theorem 29":
            lambda r: at_most(1e7, r["adt corrected"] / r["tau_a*"]),
        "mu is the generalised eigenvalue of the jump": lambda r: at_most(r["mu relative gap"],
                                                                         1e-8),
        "tau_a* = ln(mu) / (2 alpha), mu the largest mu_pq": lambda r: (
            close(r["mu"], r["largest mu_pq"], rel=0),
            close(r["tau_a*"], math.log(r["mu"]) / (2 * r["alpha"]))),
        # §6: "rate alpha - ln(mu)/(2 tau_a) ... 0.15 1/s at tau_a = 10 s"
        "the certified decay rate at tau_a = 10 s": lambda r: (
            close(r["decay rate at 10 s"], r["alpha"] - math.log(r["mu"]) / 20, rel=1e-9),
            close(r["decay rate at 10 s"], 0.15, abs=0.01)),
        "new links start from the sender's self-estimate": lambda r: (
            below(0, r["new links"]), at_most(r["copy error"], 1e-12)),
        "new links are sampled at their activation (z = 0)": lambda r: at_most(r["sample error"],
                                                                              1e-12),
        "the state jumps by J_pq": lambda r: at_most(r["jump error"], 1e-12 * r["state scale"]),
        "every run stays inside the certified envelope": lambda r: (
            close(r["passed above"], r["runs above"]), below(0, r["runs above"]),
            at_most(r["ENVELOPE_RTOL"], 1e-9),
            at_most(r["worst rho above"], 1 + r["ENVELOPE_RTOL"]),
            at_most(r["worst rho above"], 5e-3)),      # §6: "rho <= 5e-3"
        # §5 and §6: kappa ≈ 2e6, certified rate ≈ 0.012 1/s, the runs decay at about 0.4 1/s.
        # kappa (and rho above) belong to one solution of the LMIs, which the solver's path picks:
        # 2.0e6 on one machine, 1.85e6 on another with the same packages, hence rel 0.15
        "the envelope's constants and rates, as the text states them": lambda r: (
            close(r["kappa"], 2e6, rel=0.15), close(r["certified rate above"], 0.012, abs=5e-4),
            close(r["certified rate above"],
                  r["alpha"] - math.log(r["mu"]) / (2 * 1.05 * r["tau_a*"]), rel=1e-6),
            close(r["slowest measured rate above"], 0.4, abs=0.1)),
        "run 0 reproduced": lambda r: close(r["run 0 worst rho"],
                                            r["run 0 worst rho (validate_switching)"], rel=1e-9),
        "the reconstructed envelope is envelope_ratios'": lambda r: at_most(
            r["envelope reconstruction error"], 1e-9),
        "the average dwell time bound lies above the run's envelope": lambda r: at_most(
            1 - 1e-9, r["adt bound / envelope"]),
        "the envelope holds below the threshold too": lambda r: (
            below(0, r["runs below"]), at_most(r["worst rho below"], 1 + r["ENVELOPE_RTOL"]),
            at_most(r["worst rho below"], 5e-3),      # §6: "rho <= 5e-3", these runs too
            below(0, r["envelope growth run 0 below"])),
    },
    "05-": {
        "the reduction holds": lambda r: (below(0, r["reduction checks"]),
                                          close(r["reduction verified"], r["reduction checks"])),
        "Theorem 42's conclusion is refuted by the registry": lambda r: (
            is_(r["D.11 conclusion refuted"], True), below(0, r["D.11 largest potential"])),
        "the simulation stays inside the certified tube": lambda r: (
            is_(r["tube certified"], True), at_most(r["largest excess over the radius"], 1e-9),
            at_most(r["certified minimum distance"] - 1e-9, r["simulated minimum distance"])),
        # the same random draw scaled by the deviation: V(0) is quadratic, the radius linear
        "radius proportional to the initial deviation": lambda r: [
            close(rad / r["largest radii"][0], dev / r["deviations"][0], rel=1e-9)
            for dev, rad in zip(r["deviations"], r["largest radii"])],
        # §4: "The four '-no-repulsion' twins do collide in simulation; none may be certified."
        "no colliding scenario is certified": lambda r: (
            close(r["colliding scenarios"], 4), close(r["colliding scenarios certified"], 0)),
    },
    "06-": {
        "P and Q of (A.2), (A.3) are exact and synth's": lambda r: is_(r["P and Q exact"], True),
        # λ = 1/2, e = (1, 0): λ√λmin(Q) = (√5 − 1)/4 against λ²√Q11 = 1/4
        "E-A.45: (A.45) fails at lambda = 1/2, e = (1, 0)": lambda r: (
            close(r["E-A.45 lhs"], GOLDEN / 4), close(r["E-A.45 rhs"], 0.25),
            close(r["E-A.45 ratio"], GOLDEN), is_(r["E-A.45 refuted"], True),
            close(r["E-A.45 check ratio"], GOLDEN)),
        "E-A.45: the corrected min(lambda, lambda^2) bound holds": lambda r: at_most(
            r["E-A.45 corrected worst ratio"], 1 + 1e-12),
        # e_i = (1, 0) for every follower: λ l1 N / sqrt(λ⁴ Q11 Σω) = l1 N / (λ √Σω), Q11 = 1
        "E-A.45: the printed (A.45) is off by about 1/lambda on the default example": lambda r: (
            close(r["E-A.45 default example ratio"],
                  r["E-A.45 default example l1"] * r["E-A.45 default example N"]
                  / (r["lam_24"] * math.sqrt(r["E-A.45 default example sum omega"])), rel=1e-9),
            below(1e8, r["E-A.45 default example ratio"])),
        "E-A.45: (2.23) as printed fails along a certified run": lambda r: (
            is_(r["traj-2.23-printed refuted"], True), below(1, r["traj-2.23-printed worst"])),
        # lambda < 1: min(lambda, lambda^2) l1 = lambda (lambda l1); the bound gains 1/lambda
        "E-A.45: synth's l1_lambda and ultimate bound": lambda r: (
            below(r["lam_24"], 1),
            close(r["l1_lambda corrected"] / r["l1_lambda thesis"], r["lam_24"], rel=1e-12),
            close(r["ultimate_bound thesis"], r["beta thesis"] * r["delta0"] / r["lam_24"]),
            close(r["ultimate_bound corrected"],
                  r["beta corrected"] * r["delta0"] / r["lam_24"] ** 2)),
        "Theorem 24 established with the corrected formulas only": lambda r: (
            is_(r["Theorem 24 established thesis"], False),
            is_(r["Theorem 24 established corrected"], True)),
        # k2_bar = k6 = 1, eps = 1/4: (1/4 + 1/8) / (1/4) = 3/2 exactly
        "E-step5-k: the sum exceeds the max": lambda r: (
            close(r["E-step5-k ratio"], 1.5, rel=0), close(r["E-step5-k check ratio"], 1.5),
            is_(r["E-step5-k refuted"], True), is_(r["E-step5-k corrected within 2 k2"], True)),
        "E-step5-k: synth's beta and k on the default example": lambda r: (
            close(r["beta thesis"], beta_printed(r["k2_bar"], r["k6"], r["l1"])),
            close(r["beta corrected"], beta_corrected(r["k2_bar"], r["k6"], r["l1"],
                                                      r["lam_24"], r["theta_24"])),
            close(r["lemma16_k thesis"], max(r["k2_bar"], r["k6"]) * r["lam_24"] * r["delta0"]),
            close(r["lemma16_k corrected"],
                  (r["k2_bar"] + math.sqrt(r["lam_24"] / r["theta_24"]) * r["k6"])
                  * r["lam_24"] * r["delta0"]),
            below(r["beta thesis"], r["beta corrected"])),
        # theta = 1/2, x~ = (1, 0): √λmin(P)/θ = √5 − 1 against √P11 = 1
        "E-A.47: (A.47) fails at theta = 1/2, x~ = (1, 0)": lambda r: (
            close(r["E-A.47 ratio"], GOLDEN), close(r["E-A.47 check ratio"], GOLDEN),
            is_(r["E-A.47 refuted"], True),
            at_most(r["E-A.47 corrected worst ratio"], 1 + 1e-12)),
        "E-A.47: no synth quantity depends on l2, every certified theta < 1": lambda r: (
            close(r["E-A.47 synth quantities from l2"], 0), below(r["theta_max_24"], 1)),
        # (e^{-σT} + e^{-σ(T-τ)}) / (e^{στ} e^{-σT}) = 1 + e^{-στ}, σ = λ/8
        "E-B.3: the printed (B.3) misses a factor": lambda r: (
            close(r["E-B.3 ratio"], 1 + math.exp(-r["E-B.3 lambda"] * r["E-B.3 tau_M"] / 8)),
            close(r["E-B.3 lhs"], math.exp(-3 / 8) + math.exp(-2.8 / 8)),
            close(r["E-B.3 rhs"], math.exp(0.2 / 8 - 3 / 8)),
            is_(r["E-B.3 refuted"], True), close(r["E-B.3 check ratio"], r["E-B.3 ratio"],
                                                 rel=1e-9)),
        # with the history term the bound on the left is largest at d = tau_M: (1 + e^{-στ})/2
        "E-B.3: the window before t0, and the factor-2 bound for short dwell times": lambda r: (
            close(r["E-B.3 window before t0 at half tau_M"], 0.1, rel=1e-9),
            close(r["E-B.3 short dwell worst ratio"], r["E-B.3 ratio"] / 2),
            at_most(r["E-B.3 short dwell worst ratio"], 1)),
        "E-B.3: synth's corrected Theorem 29 asks for dwell times >= tau_M": lambda r: (
            close(r["dwell_time_min thesis"], 0), close(r["dwell_time_min corrected"],
                                                        r["tau_M_29"]),
            close(r["tau_M_29"], 0.2)),
        "Theorem 29 established with the corrected formulas only": lambda r: (
            is_(r["Theorem 29 established thesis"], False),
            is_(r["Theorem 29 established corrected"], True)),
        # the registry evaluates V_o 1e-7 s after the switching, the notebook at it
        "E-B.9: V_o jumps at a switching, by at most N": lambda r: (
            close(r["E-B.9 jump"], r["E-B.9 Vo after"] / r["E-B.9 Vo before"]),
            below(1 + 1e-3, r["E-B.9 jump"]), at_most(r["E-B.9 jump"], r["E-B.9 N"]),
            below(0, r["E-B.9 new links"]),
            at_most(r["E-B.9 copy error"], 1e-12 * r["E-B.9 Vo after"]),
            is_(r["E-B.9 refuted"], True), close(r["E-B.9 check jump"], r["E-B.9 jump"], rel=1e-4),
            is_(r["E-B.9 corrected bound verified"], True),
            at_most(r["E-B.9 corrected bound worst"], 1 + 1e-12)),
        # at tau_a = (2.34) (1 + 1e-6): lambda/8 - (ln(beta K) + lambda tau_M/8) / tau_a < 0
        "E-B.13: the chain grows at an average dwell time the printed (2.34) admits": lambda r: (
            close(r["E-B.13 printed threshold"],
                  (8 * math.log(r["beta_29"] * r["K_29"]) - 1) / r["lam_29"]),
            close(r["E-B.13 tau_a"], r["E-B.13 printed threshold"] * (1 + 1e-6)),
            close(r["E-B.13 chain rate"], r["lam_29"] / 8 - (
                math.log(r["beta_29"] * r["K_29"]) + r["lam_29"] * r["tau_M_29"] / 8)
                / r["E-B.13 tau_a"], rel=1e-6),
            below(r["E-B.13 chain rate"], 0),
            is_(r["E-B.13 refuted"], True), is_(r["T29-corrected verified"], True)),
        "E-B.3, E-B.9, E-B.13: synth's threshold, erratum by erratum": lambda r: (
            close(r["adt thesis"], r["E-B.13 printed threshold"]),
            close(r["adt corrected"], adt_corrected(r["beta_29"], r["K_29"], r["lam_29"],
                                                    r["N_29"], r["tau_M_29"])),
            ordered(r["adt stages"]), close(r["adt stages"][-1], r["adt corrected"]),
            below(r["beta_29"], math.sqrt(r["N_29"]))),
        "E-D.11: V2 - V1 is the potential, positive along the repulsive run": lambda r: (
            close(r["E-D.11 potential at 0"], 0), below(0, r["E-D.11 max potential"]),
            below(r["E-D.11 closest approach"], r["R"]),
            below(0, r["E-D.11 V2 minus V1 without repulsion"]),
            is_(r["E-D.11 refuted"], True),
            close(r["E-D.11 check potential"], r["E-D.11 max potential"], rel=1e-9)),
        "Theorem 42 not established with either formula set": lambda r: (
            is_(r["Theorem 42 established thesis"], False),
            is_(r["Theorem 42 established corrected"], False)),
        "every logic and constant erratum of the registry is covered": lambda r: (
            below(0, r["severe errata"]), close(r["severe errata not covered"], 0)),
    },
}
