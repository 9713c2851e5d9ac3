"""Checks of §2.2 (Lemmas 14, 15, 16, 18): statuses, values, and that every kind can fail.

Tolerances: the checks compare floating-point sides with ``RTOL = 1e-12`` times the scale of
the instance; the trajectory check of Lemma 16 allows ``1 + 1e-9`` on its ratio.
"""

import math
from fractions import Fraction

import numpy as np
import pytest
import scipy.integrate as si
import scipy.linalg as sla
import sympy as sp
from scipy.interpolate import BarycentricInterpolator

import proofs_check.checks.lemmas as lemmas
from proofs_check.context import Context
from proofs_check.registry import CHECKS, REFUTED, UNDECIDED, VERIFIED

EQUALITY = 1e-9  # how close to 1 the worst ratio of an attained inequality must be

#: id -> (refs, kind, status, erratum, value range [lo, hi])
EXPECTED = {
    "L14-omega": (("Lemma 14",), "numeric", VERIFIED, None, (1e-8, 1.0)),
    "L15a": (("Lemma 15",), "numeric", VERIFIED, None, (1 - EQUALITY, 1 + EQUALITY)),
    "L15b": (("Lemma 15",), "numeric", VERIFIED, None, (1 - EQUALITY, 1 + EQUALITY)),
    "L15c": (("Lemma 15",), "numeric", VERIFIED, None, (1 - EQUALITY, 1 + EQUALITY)),
    "L15d": (("Lemma 15",), "numeric", VERIFIED, None, (1 - EQUALITY, 1 + EQUALITY)),
    "L15e": (("Lemma 15",), "numeric", VERIFIED, None, (0.0, 1e-12)),
    "L15f": (("Lemma 15",), "numeric", VERIFIED, None, (0.0, 1e-12)),
    "L15g": (("Lemma 15",), "numeric", VERIFIED, None, (1 - 1e-6, 1 + 1e-6)),
    "L15h": (("Lemma 15",), "numeric", VERIFIED, None, (1 - EQUALITY, 1 + EQUALITY)),
    "L15i": (("Lemma 15",), "numeric", VERIFIED, None, (1 - EQUALITY, 1 + EQUALITY)),
    "L15j": (("Lemma 15",), "numeric", VERIFIED, None, (0.0, 1e-12)),
    "L15j-proof": (("Lemma 15",), "symbolic", REFUTED, "E-L15-j", (1e-3, math.inf)),
    "L15k": (("Lemma 15",), "numeric", VERIFIED, None, (1 - EQUALITY, 1 + EQUALITY)),
    "L16-rho": (("Lemma 16", "(2.4)", "(2.5)", "(2.6)", "(2.7)"), "symbolic", VERIFIED, None,
                (0.0, 1e-15)),
    "L16-leibniz": (("Lemma 16", "(2.8)"), "symbolic", VERIFIED, None, (0.0, 1e-12)),
    "L16-proof-kappa": (("Lemma 16", "(2.6)", "(2.7)"), "symbolic", VERIFIED, None,
                        (1 - EQUALITY, 1 + EQUALITY)),
    "L16-comparison": (("Lemma 16", "(2.2)"), "symbolic", VERIFIED, None, (0.0, 0.0)),
    "L16-alpha": (("Lemma 16", "(2.2)"), "symbolic", REFUTED, "E-L16-alpha", (-math.inf, -1e-3)),
    "L16-dde": (("Lemma 16", "(2.1)", "(2.2)"), "trajectory", VERIFIED, None,
                (0.9, 1 + lemmas.DDE_RTOL)),
    "L18": (("Lemma 18",), "numeric", VERIFIED, None, (0.0, 0.0)),
}


@pytest.fixture
def context(tmp_path):
    return Context(evidence_dir=tmp_path, examples=30)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Every check of the module, run once with 30 random instances each."""
    ctx = Context(evidence_dir=tmp_path_factory.mktemp("evidence"), examples=30)
    return {cid: CHECKS[cid].run(ctx) for cid in EXPECTED}


def test_registered_ids_refs_and_kinds():
    mine = {cid: c for cid, c in CHECKS.items() if c.function.__module__ == lemmas.__name__}
    assert set(mine) == set(EXPECTED)
    for cid, (refs, kind, *_) in EXPECTED.items():
        assert mine[cid].refs == refs and mine[cid].kind == kind
        assert mine[cid].title  # the docstring's first line


@pytest.mark.parametrize("cid", sorted(EXPECTED))
def test_status_erratum_and_value(results, cid):
    _, _, status, erratum, (lo, hi) = EXPECTED[cid]
    result = results[cid]
    assert result.status == status, result.detail
    assert result.erratum == erratum
    assert isinstance(result.value, float) and math.isfinite(result.value)
    assert lo <= result.value <= hi, result.detail


def test_refutations_carry_counterexamples(results):
    detail = results["L15j-proof"].detail
    assert "n=1, m=2" in detail and "a (det B)^2" in detail
    assert "alpha" in results["L16-alpha"].evidence


# ------------------------------------------------------------------ the checks can fail: numeric
def _wrong_sides_15a(inst):
    """The false claim ``||A||_F <= ||A||_2`` (true only for rank <= 1)."""
    A = inst["A"]
    return [("||A||_F <= ||A||_2", np.linalg.norm(A, "fro"), np.linalg.norm(A, 2),
             np.linalg.norm(A, "fro"))]


def test_lemma15_inequality_check_can_fail(context, monkeypatch):
    form, sampler, _, _ = lemmas._LEMMA15["a"]
    monkeypatch.setitem(lemmas._LEMMA15, "a", (form, sampler, _wrong_sides_15a, "wrong (a)"))
    result = CHECKS["L15a"].run(context)
    assert result.status == REFUTED and result.value > 1
    assert result.evidence.endswith("L15a.npz")
    assert "A" in np.load(result.evidence)


def test_lemma15_identity_check_can_fail(context, monkeypatch):
    def frobenius_claim(inst):  # ||A ⊗ B||_2 = ||A||_F ||B||_F is false in general
        A, B = inst["A"], inst["B"]
        lhs = np.linalg.norm(np.kron(A, B), 2)
        rhs = np.linalg.norm(A, "fro") * np.linalg.norm(B, "fro")
        return [("wrong", abs(lhs - rhs) / max(rhs, 1e-300))]

    form, sampler, _, _ = lemmas._LEMMA15["f"]
    monkeypatch.setitem(lemmas._LEMMA15, "f", (form, sampler, frobenius_claim, "wrong (f)"))
    assert CHECKS["L15f"].run(context).status == REFUTED


def test_compare_conventions():
    # exact: dyadic inputs, so every ratio below is computed without rounding
    assert lemmas._compare(1.0, 2.0, 2.0) == (0.5, False)
    assert lemmas._compare(2.0, 1.0, 2.0) == (2.0, True)
    # non-positive right-hand side: additive form, <= 1 iff the claim holds
    assert lemmas._compare(-3.0, -1.0, 4.0) == (0.5, False)
    ratio, violated = lemmas._compare(1.0, -1.0, 4.0)
    assert ratio == 1.5 and violated
    assert lemmas._compare(0.0, 0.0, 0.0) == (1.0, False)
    assert lemmas._compare(1.0 + 1e-13, 1.0, 1.0)[1] is False  # within RTOL
    assert lemmas._compare(math.nan, 1.0, 1.0)[1] is True


def test_lemma15k_sides_detect_a_wrong_loewner_bound():
    """With B indefinite (outside the hypothesis) A ⊗ B <= λ_max(A) I ⊗ B fails."""
    inst = {"A": np.diag([1.0, 3.0]), "B": np.diag([1.0, -1.0]), "x": np.ones(4)}
    violated = [lemmas._compare(lhs, rhs, scale)[1]
                for _, lhs, rhs, scale in lemmas._sides_15k(inst)]
    assert violated[1]


def test_lemma14_can_fail(context, monkeypatch):
    import synth.omega

    class Fake:
        omega = None

    def identity_omega(W):  # Ω = I is not a certificate for non-symmetric W in general
        fake = Fake()
        fake.omega = np.ones(W.shape[0])
        return fake

    W = np.array([[1.0, -3.0], [0.0, 1.0]])  # an M-matrix with W + W^T indefinite
    monkeypatch.setattr(synth.omega, "omega_closed_form", identity_omega)
    ok, _, message = lemmas._lemma14_instance(W)
    assert ok is False and "not > 0" in message
    result = CHECKS["L14-omega"].run(context)
    assert result.status == UNDECIDED  # an existence claim is not refuted by a bad solver


def test_lemma14_negative_control_rejects_non_m_matrices():
    rng = np.random.default_rng(1)
    W = lemmas._not_m_matrix(rng, 4)
    assert np.all(np.diag(W) > 0) and np.all(W - np.diag(np.diag(W)) <= 0)
    ok, _, message = lemmas._lemma14_instance(W)
    assert ok is None and "not a nonsingular M-matrix" in message
    assert lemmas._lemma14_negative(W)
    assert lemmas._lemma14_exact_control() is True


@pytest.mark.parametrize("kind", ["dense", "sparse", "symmetric", "laplacian"])
def test_random_m_matrix_is_an_m_matrix(kind):
    rng = np.random.default_rng(7)
    for n in (1, 2, 9, 30):
        W = lemmas.random_m_matrix(rng, n, kind)
        assert np.all(np.diag(W) > 0) and np.all(W - np.diag(np.diag(W)) <= 0)
        assert np.all(np.linalg.eigvals(W).real > 0)
        assert np.all(np.linalg.solve(W, np.ones(n)) > 0)
        if kind == "symmetric":
            assert np.array_equal(W, W.T)


def test_random_m_matrix_unknown_kind():
    with pytest.raises(ValueError, match="unknown kind 'bogus'; valid: dense"):
        lemmas.random_m_matrix(np.random.default_rng(0), 3, "bogus")


def test_lemma18_can_fail(context, monkeypatch):
    from synth.graph import Network

    monkeypatch.setattr(Network, "has_spanning_tree", lambda self: True)
    result = CHECKS["L18"].run(context)
    assert result.status == REFUTED and result.value >= 1
    assert result.evidence.endswith("L18.npz")


def _poly_from_roots(real_roots, complex_pairs):
    """Exact coefficients of prod (x - r) prod (x^2 - 2 Re(z) x + |z|^2)."""
    coeffs = [Fraction(1)]
    factors = [[Fraction(1), -r] for r in real_roots]
    factors += [[Fraction(1), -2 * re, re * re + im * im] for re, im in complex_pairs]
    for factor in factors:
        out = [Fraction(0)] * (len(coeffs) + len(factor) - 1)
        for i, u in enumerate(coeffs):
            for j, v in enumerate(factor):
                out[i + j] += u * v
        coeffs = out
    return coeffs


def test_is_hurwitz_against_known_roots():
    """Polynomials built from exact roots (real parts 0.1..3 away from the axis)."""
    rng = np.random.default_rng(3)

    def real_part():
        return Fraction(int(rng.integers(1, 31)) * int(rng.choice([-1, 1])), 10)

    for _ in range(200):
        real_roots = [real_part() for _ in range(int(rng.integers(0, 4)))]
        pairs = [(real_part(), Fraction(int(rng.integers(1, 31)), 10))
                 for _ in range(int(rng.integers(0, 3)))]
        if not real_roots and not pairs:
            continue
        expected = all(r < 0 for r in real_roots) and all(re < 0 for re, _ in pairs)
        assert lemmas.is_hurwitz(_poly_from_roots(real_roots, pairs)) == expected
    assert lemmas.is_hurwitz([1, 2, 1]) and not lemmas.is_hurwitz([1, 0, 4])
    assert not lemmas.is_hurwitz([1, 1, 0])  # a root at 0
    assert not lemmas.is_hurwitz(_poly_from_roots([Fraction(-1)], [(Fraction(0), Fraction(1))]))
    with pytest.raises(ValueError, match="positive leading coefficient"):
        lemmas.is_hurwitz([-1, 1])


def test_exact_m_matrix_test_on_graphs():
    from synth.graph import Network

    chain = Network.from_edges(3, [[1, 2], [2, 3]], [1])
    assert lemmas._positive_stable_exact(chain.H)
    cut = Network.from_edges(3, [[1, 2], [3, 2]], [1])  # follower 3 unreachable
    assert not cut.has_spanning_tree() and not lemmas._positive_stable_exact(cut.H)
    cycle = Network.from_edges(3, [[1, 2], [2, 3], [3, 2]], [1], [2, 1, 3])
    assert lemmas._positive_stable_exact(cycle.H)
    with pytest.raises(ValueError, match="integer matrix"):
        lemmas._positive_stable_exact(np.array([[1.5]]))


# ------------------------------------------------------------------ the checks can fail: symbolic
def test_det_kron_formulas_on_the_counterexample():
    """n = 1, m = 2: det(2 ⊗ I_2) = 4 = (det A)^m (det B)^n, the printed form gives 2."""
    assert lemmas._exact_det_kron([[2]], [[1, 0], [0, 1]]) == (4, 4, 2)
    A, B = lemmas._integer_bases(np.random.default_rng(0), 2, 2)
    det_kron, first, printed = lemmas._exact_det_kron(A, B)
    assert det_kron == first == printed  # n = m: the typo is invisible


def test_varrho_conditions_are_tight():
    varrho = lemmas._varrho_exact()
    assert lemmas._varrho_conditions(varrho) == {"(2.6)": True, "(2.7)": True}
    just_above = lemmas._varrho_conditions(varrho * (1 + sp.Rational(1, 10**12)))
    assert just_above["(2.6)"] is False and just_above["(2.7)"] is True
    # (2.7) fails once sqrt(2) varrho passes the root 1.2564... of e^x = 1 + 2x
    assert lemmas._varrho_conditions(sp.Rational(1, 1))["(2.7)"] is False
    assert lemmas._varrho_conditions(sp.Rational(88, 100))["(2.7)"] is True


def test_lemma16_rho_can_fail(context, monkeypatch):
    import synth.lemma16

    monkeypatch.setattr(synth.lemma16, "largest_varrho", lambda: 0.2)
    result = CHECKS["L16-rho"].run(context)
    assert result.status == REFUTED and result.value > 0.05


def test_is_zero_is_three_valued():
    x, y = sp.symbols("x y", positive=True)
    assert lemmas._is_zero((x + y) ** 2 - x**2 - 2 * x * y - y**2) is True
    assert lemmas._is_zero(x**2 * y - x * y**2) is False
    assert lemmas._is_zero(sp.exp(x) * sp.exp(-x) - 1) is True


def test_leibniz_numeric_residual_detects_a_wrong_derivative():
    v2, dv2 = lemmas._LEIBNIZ_FUNCTIONS["exp(-mu/3)(1 + mu)"]
    assert lemmas._leibniz_residual_numeric(v2, dv2, 0.7, 0.4, 1.3) < 1e-13
    wrong = lemmas._leibniz_residual_numeric(v2, lambda z: 1.01 * dv2(z), 0.7, 0.4, 1.3)
    assert wrong > 1e-4


# ------------------------------------------------------------------ the checks can fail: trajectory
def test_lemma16_dde_can_fail(context, monkeypatch):
    """With W(v_0) halved, the bound is below v^2 at t = 0: the check must say so."""
    true_w0 = lemmas._w0
    monkeypatch.setattr(lemmas, "_w0", lambda *args: (0.5 * true_w0(*args)[0],
                                                     true_w0(*args)[1]))
    result = CHECKS["L16-dde"].run(context)
    assert result.status == REFUTED and result.value > 1
    data = np.load(result.evidence)
    assert np.any(data["v_squared"] > data["bound"])


def test_dde_bound_with_a_too_fast_rate_fails():
    params = {"a": 1.0, "b": 1.0, "c": 0.5, "k": 0.0, "k1": 0.0, "y0": 1.0, "u0": 0.0,
              "delta": 0.1}
    assert lemmas._dde_instance(params)["ratio"] <= 1
    assert lemmas._dde_instance(params, rate=2.0, T=10.0)["ratio"] > 1


def test_extremal_dde_matches_the_exact_first_interval():
    """On [0, δ] the delayed value is y0: (y, Y) solve a constant-coefficient linear ODE."""
    b, c, k, y0, delta = 2.0, 3.0, 0.5, 1.5, 0.4
    sol = lemmas.extremal_dde(b, c, k, y0, delta, T=delta)
    # z = (y, Y, 1): z' = M z
    M = np.array([[-b, c, k], [1.0, 0.0, -y0], [0.0, 0.0, 0.0]])
    z0 = np.array([y0, delta * y0, 1.0])
    for t, y in zip(sol["t"].ravel(), sol["y"].ravel()):
        assert y == pytest.approx((sla.expm(M * t) @ z0)[0], rel=1e-12, abs=1e-14)
    assert sol["quadrature_residual"] < 1e-12


def test_extremal_dde_satisfies_the_delay_equation():
    """Residual of y' = -b y + c ∫_{t-δ}^t y + k at interior points, with y' from the
    collocation polynomial and the integral by adaptive quadrature of the interpolant."""
    b, c, k, y0, delta = 1.0, 2.0, 0.3, 0.8, 0.5
    sol = lemmas.extremal_dde(b, c, k, y0, delta, T=4.0, nodes=16)
    h = sol["h"]

    def piece(s):
        n = min(int(s / h), sol["t"].shape[0] - 1)
        return BarycentricInterpolator(sol["t"][n], sol["y"][n])

    def y_at(s):
        return y0 if s <= 0 else float(piece(s)(s))

    for s in (0.7, 1.9, 3.3):
        breaks = [p for p in np.arange(-delta, s, h) if s - delta < p < s] + [0.0]
        integral = si.quad(y_at, s - delta, s, points=breaks, epsabs=1e-14, epsrel=1e-13)[0]
        dy = float(piece(s).derivative(s))
        assert dy == pytest.approx(-b * y_at(s) + c * integral + k, rel=1e-9, abs=1e-11)


def test_w0_closed_form():
    """W(v_0) of (2.8) for constant history equals the double integral by quadrature."""
    a, b, c, delta, y0, u0 = 2.0, 1.0, 0.3, 0.2, 0.7, 0.1
    w0, q = lemmas._w0(a, b, c, delta, y0, u0)
    double = si.dblquad(lambda mu, s: np.exp(q * (mu + s)) * y0, 0, delta, lambda s: -s,
                        lambda s: 0.0, epsabs=1e-14, epsrel=1e-14)[0]
    assert w0 == pytest.approx(u0 + y0 + c * double, rel=1e-12)
    assert lemmas._phi2(1e-3) == pytest.approx((math.expm1(1e-3) - 1e-3) / 1e-6, rel=1e-9)
