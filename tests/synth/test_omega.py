"""Ω of Lemma 14: every method verified, on the thesis graphs and random digraphs."""

import numpy as np
import pytest
import scipy.sparse as sps
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth import omega as omega_module
from synth.constants import epsilon_star_objective, matrix_inputs, network_inputs
from synth.examples import EXAMPLES, load_example
from synth.exceptions import SolverError, VerificationError
from synth.graph import Network
from synth.omega import (
    omega_closed_form,
    omega_lmi,
    optimize_scale,
    select_omega,
    verify_omega,
)
from synth.riccati import observer_controller_matrices


def _independent_rho(H, omega):
    M = H.T @ np.diag(omega) + np.diag(omega) @ H
    return np.linalg.eigvalsh((M + M.T) / 2)[0]


@pytest.mark.parametrize("name", sorted(EXAMPLES))
@pytest.mark.parametrize("method", [omega_lmi, omega_closed_form])
def test_plain_methods_on_thesis_graphs(name, method):
    net = load_example(name)
    result = method(net.H)
    assert np.all(result.omega > 0)
    rho = _independent_rho(net.H, result.omega)
    assert rho > 0
    assert result.rho == pytest.approx(rho, rel=1e-10)
    # exact: omega_max, omega_min are np.max / np.min of this very array
    assert result.omega_max == result.omega.max() and result.omega_min == result.omega.min()


def test_lmi_normalisation(fig23):
    result = omega_lmi(fig23.H)
    # the plain LMI asks omega >= 1 and H^T Omega + Omega H >= I (interior-point tolerance)
    assert result.omega_min >= 1 - 1e-7
    assert result.rho >= 1 - 1e-7


def test_closed_form_is_y_over_x(fig23):
    H = fig23.H
    x = np.linalg.solve(H, np.ones(10))
    y = np.linalg.solve(H.T, np.ones(10))
    result = omega_closed_form(H)
    assert np.allclose(result.omega, y / x, rtol=1e-12)
    # an eigenvalue against a Gershgorin bound: different paths, and the bound is attained
    # (N = 1: rho = 2h = bound), so allow the relative 1e-9 that omega_closed_form itself uses
    assert result.rho >= result.details["rho_lower_bound"] * (1 - 1e-9)


def _objective(net):
    fixed = dict(network_inputs(net), **matrix_inputs(observer_controller_matrices(1)), tau_M=0.1)
    return epsilon_star_objective(fixed)


def test_optimisation_beats_plain_and_scales_balance(fig23):
    objective = _objective(fig23)
    result = select_omega(fig23.H, "lmi-optimized", objective)
    assert result.method == "lmi-optimized"
    plain = omega_lmi(fig23.H)
    assert result.baseline["objective"] == pytest.approx(objective(plain.omega, plain.rho))
    assert result.gain > 2  # measured 2.40 on this graph
    # verified independently at the final scale
    assert result.rho == pytest.approx(_independent_rho(fig23.H, result.omega), rel=1e-9)
    # at the optimum scale no scale does better (a log-grid sweep of 1e-3..1e3)
    best = max(objective(result.omega * s, result.rho * s) for s in np.logspace(-3, 3, 241))
    assert result.objective >= best * (1 - 1e-6)


def test_auto_picks_by_size(fig23):
    assert select_omega(fig23.H, "auto", _objective(fig23)).method == "lmi-optimized"
    chain = Network.from_edges(60, [[i, i + 1] for i in range(1, 60)], [1])
    assert select_omega(chain.H, "auto", _objective(chain)).method == "closed-form"


def test_unknown_method(fig23):
    with pytest.raises(ValueError, match="unknown Omega method 'nope' .*valid: auto, lmi"):
        select_omega(fig23.H, "nope")


def _chain(N):
    return Network.from_edges(N, [[i, i + 1] for i in range(1, N)], [1])


def test_verify_rejects_bad_omega(fig23):
    with pytest.raises(VerificationError, match="finite and > 0"):
        verify_omega(fig23.H, np.r_[np.ones(9), -1.0])
    # chain 0->1->2: the 2x2 minor of H^T Omega + Omega H is 4 w1 w2 - w2^2 < 0 for w2 > 4 w1
    with pytest.raises(VerificationError, match="not above the verification margin"):
        verify_omega(_chain(2).H, np.array([1.0, 10.0]))
    assert verify_omega(_chain(2).H, np.array([1.0, 3.0]))[0] > 0


def test_verify_sparse_path_agrees_with_dense(monkeypatch):
    rng = np.random.default_rng(7)
    net = _random_network(rng, 80, extra=160)
    result = omega_closed_form(net.H)
    dense = verify_omega(net.H, result.omega)
    monkeypatch.setattr(omega_module, "DENSE_LIMIT", 10)
    sparse = verify_omega(net.H_sparse, result.omega)
    assert sparse[0] == pytest.approx(dense[0], rel=1e-8)
    # the same 2x2 minor argument on a long chain: indefinite, caught by the LDL^T pivots
    bad = np.r_[np.ones(79), 100.0]
    with pytest.raises(VerificationError, match="not positive definite"):
        verify_omega(_chain(80).H_sparse, bad)


def test_inaccurate_solver_status_is_not_success(fig23, monkeypatch):
    import cvxpy as cp

    monkeypatch.setattr(omega_module, "_solve", lambda problem, what: cp.OPTIMAL_INACCURATE)
    with pytest.raises(SolverError, match="status 'optimal_inaccurate' \\(need 'optimal'\\)"):
        omega_lmi(fig23.H)
    with pytest.raises(SolverError, match="no SDP returned 'optimal'"):
        omega_module.omega_lmi_optimized(fig23.H, _objective(fig23))


def test_solver_failure_is_reported(fig23, monkeypatch):
    import cvxpy as cp

    def boom(self, *args, **kwargs):
        raise cp.error.SolverError("simulated failure")

    monkeypatch.setattr(cp.Problem, "solve", boom)
    with pytest.raises(SolverError, match="Clarabel failed: simulated failure"):
        omega_lmi(fig23.H)


def test_optimize_scale_closed_form():
    # objective min(s, 1/s): maximised at s = 1
    s, value = optimize_scale(lambda w, r: min(r, 1 / r), np.ones(2), 1.0)
    assert s == pytest.approx(1.0, rel=1e-6) and value == pytest.approx(1.0, rel=1e-6)


# ------------------------------------------------------------------------- random digraphs
def _random_network(rng, N, extra):
    """A random digraph with a spanning tree rooted at the leader plus ``extra`` edges."""
    order = rng.permutation(N)
    edges = set()
    for k in range(1, N):
        edges.add((int(order[rng.integers(0, k)]) + 1, int(order[k]) + 1))
    for _ in range(extra):
        j, i = rng.integers(1, N + 1, size=2)
        if i != j:
            edges.add((int(j), int(i)))
    return Network.from_edges(N, sorted(map(list, edges)), [int(order[0]) + 1])


@st.composite
def digraphs(draw, spanning=True):
    N = draw(st.integers(2, 8))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    if spanning:
        return _random_network(rng, N, extra=draw(st.integers(0, 2 * N)))
    # without a spanning tree: a follower set the leader cannot reach
    cut = draw(st.integers(1, N - 1))
    edges = [[i, i + 1] for i in range(1, cut)]
    edges += [[i, i + 1] for i in range(cut + 1, N)]
    edges += [[j, i] for j in range(cut + 1, N + 1) for i in range(1, cut + 1)
              if rng.random() < 0.3]  # edges from the unreached part back into the reached one
    return Network.from_edges(N, edges, [1])


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(digraphs())
def test_random_digraphs_with_spanning_tree(net):
    assert net.has_spanning_tree() and net.is_nonsingular_M_matrix()
    for method in (omega_lmi, omega_closed_form):
        result = method(net.H)
        assert _independent_rho(net.H, result.omega) > 0
    assert (omega_closed_form(net.H).rho
            >= omega_closed_form(net.H).details["rho_lower_bound"] * (1 - 1e-9))


@settings(max_examples=30, deadline=None)
@given(digraphs(spanning=False))
def test_random_digraphs_without_spanning_tree(net):
    assert not net.has_spanning_tree()
    assert net.unreachable_followers()
    assert not net.is_nonsingular_M_matrix()  # Lemma 18
    with pytest.raises(VerificationError):
        omega_closed_form(net.H)


def test_large_sparse_closed_form():
    rng = np.random.default_rng(3)
    net = _random_network(rng, 3000, extra=6000)
    result = omega_closed_form(net.H_sparse)
    assert result.rho > 0 and result.rho >= result.details["rho_lower_bound"] * (1 - 1e-9)
    # an independent check of positive definiteness at this size: dense eigvalsh
    M = (sps.diags(result.omega) @ net.H_sparse).toarray()
    assert np.linalg.eigvalsh(M + M.T)[0] == pytest.approx(result.rho, rel=1e-6)
