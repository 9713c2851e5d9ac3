"""Constants of Appendix A, Theorem 24 and Theorem 29: independent recomputation and tightness.

Every constant of the default example is recomputed here from its defining formula in the
thesis, written out afresh with numpy from Ω (the only input that depends on the solver), so
that a slip in :mod:`synth.formulas` cannot be copied into the test.
"""

import math

import numpy as np
import pytest

from synth.examples import resolve_graphs
from synth.exceptions import CertificateError, GraphError, InputError
from synth.graph import Network
from synth.theorem24 import theorem24
from synth.theorem29 import theorem29

SQ5 = math.sqrt(5)
LMIN, LMAX = (3 - SQ5) / 2, (3 + SQ5) / 2  # eigenvalues of P = [[1,-1],[-1,2]] and Q
REL = 1e-12  # the package and this test evaluate the same closed forms in double precision


def test_every_constant_of_the_default_example(fig23, fig23_result):
    r = fig23_result
    v = r.values
    H = fig23.H
    N = 10
    w = np.asarray(r.omega.omega)
    M = H.T @ np.diag(w) + np.diag(w) @ H
    rho = np.linalg.eigvalsh(M)[0]  # (2.15)
    wmax, wmin = w.max(), w.min()  # (2.13), (2.14)
    hmax = np.abs(H).max()  # (2.16)
    Hn = np.linalg.svd(H, compute_uv=False)[0]
    cbar = v["cbar"]
    Kc = Ko = SQ5
    assert v["rho"] == pytest.approx(rho, rel=1e-10)
    assert v["h_max"] == hmax == 2
    expected = {
        "k1": cbar * math.sqrt(N + 1) * math.sqrt(wmax) * math.sqrt(LMAX / LMIN) * max(1, Hn) * Kc,
        "k2_bar": math.sqrt(N) * math.sqrt(wmax) * math.sqrt(LMAX),
        "k3_bar": math.sqrt(LMAX / LMIN) * Ko,
        "k4_bar": cbar * Kc * hmax * math.sqrt(N) * math.sqrt(LMAX)
        / (math.sqrt(LMIN) * math.sqrt(wmin)),
        "k5_bar": cbar * Kc * hmax * math.sqrt(LMAX) / math.sqrt(LMIN),
        "k6_bar": math.sqrt(LMAX),
    }
    expected["k3"] = expected["k3_bar"] * math.sqrt(N) * math.sqrt(N + 1)  # (A.32)
    expected["k4"] = expected["k4_bar"] * N  # (A.33)
    expected["k5"] = expected["k5_bar"] * N * math.sqrt(N + 1)  # (A.34)
    expected["k6"] = expected["k6_bar"] * math.sqrt(N)  # (A.35)
    expected["k2"] = max(expected["k2_bar"], expected["k6"])  # (A.36)
    expected["l1"] = math.sqrt(LMIN) * math.sqrt(wmin) / math.sqrt(N)  # (A.46)
    expected["l2"] = math.sqrt(LMIN) / (math.sqrt(N) * math.sqrt(N + 1))  # (A.49)
    for name, value in expected.items():
        assert v[name] == pytest.approx(value, rel=1e-9), name
    k1, k4, k5 = expected["k1"], expected["k4"], expected["k5"]
    eps = min(1, 1 / (4 * k4) ** 2, 1 / (8 * k1) ** 2, 1 / (8 * k5))  # Step 5
    assert v["epsilon_star"] == pytest.approx(eps, rel=1e-9)
    varrho = (2 - math.sqrt(2)) / 4
    assert v["varrho"] == pytest.approx(varrho, rel=1e-15)
    assert v["varrho_bar"] == pytest.approx(varrho / (4 * expected["k3"]), rel=REL)  # (A.43)
    # (A.52) corrected (erratum E-step5-k): 8 (k2_bar + sqrt(eps) k6) / l1 at the gains
    eps_gain = v["lam"] / v["theta"]
    beta = 8 * (expected["k2_bar"] + math.sqrt(eps_gain) * expected["k6"]) / expected["l1"]
    assert v["beta"] == pytest.approx(beta, rel=1e-9)
    assert v["cbar_min"] == pytest.approx(wmax / rho, rel=1e-9)  # (2.22)


def test_closed_forms_of_the_graph_independent_constants(fig23_result):
    v = fig23_result.values
    # k3_bar = sqrt(lmax/lmin) sqrt 5 = (3 + sqrt 5)/2 sqrt 5, since lmax/lmin = ((3+sqrt5)/2)^2
    assert v["k3_bar"] == pytest.approx((3 + SQ5) / 2 * SQ5, rel=REL)
    # theta_max = varrho / (4 k3 tau_M) = 5.963e-3 ("about 6e-3" in the issue)
    theta_max = (2 - math.sqrt(2)) / 4 / (4 * (3 + SQ5) / 2 * SQ5 * math.sqrt(110) * 0.1)
    assert v["theta_max"] == pytest.approx(theta_max, rel=REL)
    assert 5.9e-3 < v["theta_max"] < 6.0e-3
    assert v["lambda_max"] < 1e-9  # "lambda below about 1e-10"


def test_optimal_scale_balances_k1_and_k4(fig23_result):
    v = fig23_result.values
    # k1 ~ sqrt(scale), k4 ~ 1/sqrt(scale): 1/(4 k4)^2 = 1/(8 k1)^2 at the optimum, i.e.
    # k4 = 2 k1, while the k5 and 1 terms do not bind (1/(8 k5) ~ 7e-5 >> eps*)
    assert v["k4"] / v["k1"] == pytest.approx(2.0, rel=1e-4)
    assert 1 / (8 * v["k5"]) > 100 * v["epsilon_star"]
    assert v["epsilon_star"] == pytest.approx(1 / (8 * v["k1"]) ** 2, rel=2e-4)


def test_bounds_and_guarantees_are_consistent(fig23_result):
    r = fig23_result
    v, g = r.values, r.gains
    assert 0 < g["theta"] < v["theta_max"]
    assert 0 < g["lambda"] < v["epsilon_star"] * g["theta"]
    assert g["cbar"] >= v["cbar_min"]
    assert r.is_admissible(g["theta"], g["lambda"], g["cbar"])
    assert r.guarantees["decay_rate"] == pytest.approx(g["lambda"] / 8, rel=REL)  # (2.23)
    # corrected (2.23) (erratum E-A.45): beta delta0 / (lambda min(1, lambda))
    assert r.guarantees["ultimate_bound"] == pytest.approx(
        v["beta"] * 0.0625 / (g["lambda"] * min(1.0, g["lambda"])), rel=REL)
    assert v["lambda_max"] == pytest.approx(v["epsilon_star"] * v["theta_max"], rel=REL)


def test_thesis_formula_set_as_printed(fig23):
    """``formulas="thesis"``: (A.52) beta = 8 k2 / l1 and (2.23) beta delta0 / lambda."""
    r = theorem24(fig23, 0.1, delta0=0.0625, formulas="thesis", omega_method="lmi")
    v = r.values
    assert r.formulas == "thesis"
    assert v["beta"] == pytest.approx(8 * v["k2"] / v["l1"], rel=REL)
    assert v["ultimate_bound"] == pytest.approx(v["beta"] * 0.0625 / v["lam"], rel=REL)
    assert v["lemma16_c"] == pytest.approx(v["k3"] * (v["lam"] / v["theta"]) ** 1.5
                                           * v["theta"] ** 4, rel=REL)
    assert r.formula_differences() == []  # nothing to compare against itself
    corrected = theorem24(fig23, 0.1, delta0=0.0625, omega_method="lmi")
    # the region does not change: only beta, the ultimate bound and Lemma 16's c and k do
    for name in ("theta_max", "lambda_max", "cbar_min", "epsilon_star", "k1", "k4"):
        assert corrected.values[name] == pytest.approx(v[name], rel=1e-12), name
    assert corrected.values["ultimate_bound"] / v["ultimate_bound"] == pytest.approx(
        1 / v["lam"], rel=1e-3)


def test_region_is_tight(fig23_result):
    r = fig23_result
    v = r.values
    theta, cbar = v["theta_max"], v["cbar"]
    eps = v["epsilon_star"]
    assert r.is_admissible(theta * (1 - 1e-9), eps * theta * 0.5, cbar)
    assert not r.is_admissible(theta * (1 + 1e-9), eps * theta * 0.5, cbar)
    t = 0.5 * theta
    assert r.is_admissible(t, eps * t * (1 - 1e-9), cbar)
    assert not r.is_admissible(t, eps * t * (1 + 1e-9), cbar)
    assert not r.is_admissible(t, eps * t * 0.5, v["cbar_min"] * (1 - 1e-9))
    # a larger cbar is allowed by (2.22) but shrinks epsilon* (k1, k4, k5 grow with cbar)
    assert not r.is_admissible(t, eps * t * 0.9, 2 * cbar)
    assert r.is_admissible(t, eps * t * 0.2, 2 * cbar)


def test_thesis_gains_are_outside_the_certified_region(fig23_result):
    for theta, lam in [(13, 1.2), (8, 0.8)]:
        assert not fig23_result.is_admissible(theta, lam, 1.0)


@pytest.mark.parametrize("m", [2, 3])
def test_constants_do_not_depend_on_dimension(fig23, fig23_result, m):
    other = theorem24(fig23, 0.1, tau_m=0.01, delta0=0.0625, dimension=m)
    for name in ("k1", "k3", "k4", "k5", "epsilon_star", "theta_max", "beta"):
        assert other.values[name] == pytest.approx(fig23_result.values[name], rel=1e-6), name
    assert other.matrices.P.shape == (2 * m, 2 * m)


def test_theta_max_scales_with_one_over_tau_M(fig23, fig23_result):
    other = theorem24(fig23, 0.2, omega_method="lmi")
    assert other.values["theta_max"] == pytest.approx(fig23_result.values["theta_max"] / 2,
                                                      rel=REL)


def test_formula_set_selection(fig23):
    with pytest.raises(InputError, match="unknown formula set 'nope' .*valid: .*thesis"):
        theorem24(fig23, 0.1, formulas="nope")


@pytest.mark.parametrize("kwargs, message", [
    ({"tau_M": 0.0}, "tau_M must be > 0"),
    ({"tau_M": -1.0}, "tau_M must be > 0"),
    ({"tau_M": float("nan")}, "tau_M must be finite"),
    ({"tau_M": 0.1, "tau_m": -0.01}, "tau_m must be >= 0"),
    ({"tau_M": 0.1, "tau_m": 0.1}, "tau_m must be < tau_M"),
    ({"tau_M": 0.1, "delta0": -1.0}, "delta0 must be >= 0"),
    ({"tau_M": 0.1, "delta0": float("inf")}, "delta0 must be finite"),
    ({"tau_M": 0.1, "dimension": 0}, "dimension must be a positive integer"),
])
def test_bad_numbers(fig23, kwargs, message):
    tau_M = kwargs.pop("tau_M")
    with pytest.raises(InputError, match=message):
        theorem24(fig23, tau_M, **kwargs)


def test_cbar_below_bound_is_not_certified(fig23):
    with pytest.raises(CertificateError, match="below cbar_min"):
        theorem24(fig23, 0.1, cbar=1.0)


def test_no_spanning_tree(fig23):
    net = Network.from_edges(3, [[1, 2]], [1], source="t.json")
    with pytest.raises(GraphError, match="t.json: .*cannot reach follower 3"):
        theorem24(net, 0.1)


# ------------------------------------------------------------------------------ Theorem 29
@pytest.fixture(scope="module")
def switching():
    nets = [n for n, _ in resolve_graphs("thesis-fig-2.16")]
    return theorem29(nets, 0.2, tau_m=0.01)


def test_theorem29_values(switching):
    r = switching
    v = r.values
    omegas = [o.omega for o in r.omegas]
    rhos = []
    for net, w in zip(r.networks, omegas):
        M = net.H.T @ np.diag(w) + np.diag(w) @ net.H
        rhos.append(np.linalg.eigvalsh(M)[0])
    # relative scales fixed by rho^p equal (theorem29 module notes)
    assert np.allclose(rhos, rhos[0], rtol=1e-8)
    # (2.33)
    assert v["cbar_min_switching"] == pytest.approx(max(w.max() for w in omegas) / min(rhos),
                                                    rel=1e-8)
    # (B.4): brute force over p, q, i
    beta_bar = max(1.0, max((p / q).max() for p in omegas for q in omegas))
    assert v["beta_bar"] == pytest.approx(beta_bar, rel=REL)
    assert v["beta_switch"] == pytest.approx(math.sqrt(beta_bar), rel=REL)
    # Lemma 16 at the gains, (A.37)-(A.39), and K of (B.3)
    theta, lam = r.gains["theta"], r.gains["lambda"]
    k3 = r.per_graph[0]["k3"]
    c = k3 * theta**2  # corrected (A.39), erratum E-A.39
    nu = min(lam / 4, theta / 4) / math.sqrt(2)
    kappa = 1 - 2 * c * 0.2 / (theta / 4)
    K = 2 * max(1, c * 0.2**2 * math.exp(nu * kappa * 0.2))
    assert v["K_switch"] == pytest.approx(K, rel=REL)
    # corrected (2.34) (errata E-B.3, E-B.9, E-B.13), N = 4 followers
    threshold = 8 * math.log(2 * K * max(math.sqrt(beta_bar), 2.0)) / lam + 0.2
    assert v["adt_threshold"] == pytest.approx(threshold, rel=REL)
    assert v["dwell_time_min"] == 0.2
    # the common gains satisfy every graph's conditions
    assert r.gains["cbar"] >= v["cbar_min_switching"]
    assert theta < v["theta_max"]
    assert all(lam < g["epsilon_star"] * theta for g in r.per_graph)
    assert v["epsilon_star"] == min(g["epsilon_star"] for g in r.per_graph)  # same floats


def test_theorem29_thesis_threshold_as_printed():
    nets = [n for n, _ in resolve_graphs("thesis-fig-2.16")]
    r = theorem29(nets, 0.2, formulas="thesis", omega_method="lmi")
    v = r.values
    c = v["k3"] * (v["lam"] / v["theta"]) ** 1.5 * v["theta"] ** 4
    assert v["lemma16_c"] == pytest.approx(c, rel=REL)
    assert v["adt_threshold"] == pytest.approx(
        (8 * math.log(v["beta_switch"] * v["K_switch"]) - 1) / v["lam"], rel=REL)
    assert v["dwell_time_min"] == 0.0


def test_theorem29_input_errors():
    g1, g2 = (n for n, _ in resolve_graphs("thesis-fig-2.16")[:2])
    with pytest.raises(InputError, match="at least two graphs"):
        theorem29([g1], 0.2)
    other = resolve_graphs("thesis-fig-2.3")[0][0]
    with pytest.raises(InputError,
                       match="same followers .*thesis-fig-2.16-g1: 4.*thesis-fig-2.3: 10"):
        theorem29([g1, other], 0.2)
    bad = Network.from_edges(4, [[1, 2]], [1], source="bad.json")
    with pytest.raises(GraphError, match="bad.json: .*cannot reach followers 3, 4"):
        theorem29([g1, g2, bad], 0.2)


def test_theorem29_notes_remark_30():
    nets = [n for n, _ in resolve_graphs("thesis-fig-2.16")]
    r = theorem29(nets, 0.2, delta0=0.1, omega_method="lmi")
    assert r.guarantees["ultimate_bound"] is None
    assert any("Remark 30" in n for n in r.notes)
