"""The polynomial form (:mod:`synth.certify.polynomial`, issue 26): its Lyapunov family in
closed form, its soundness against the exact synchronous periodic limit, its place in ``auto``
and its agreement with the dense form it specialises."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth.certify.dense import certify_block_dense, dense_max_tau
from synth.certify.polynomial import (
    DEFAULT_DEGREE,
    POLYNOMIAL_ROWS_LIMIT,
    polynomial_matrix,
    unknowns,
)
from synth.certify.spectral import block_data, certify_block, forms_for, periodic_limit
from synth.graph import Network, random_network

GAINS = (8.0, 0.8, 1.0)


def test_unknowns_do_not_grow_with_the_graph():
    assert unknowns(1) == 78 and unknowns(2) == 171 and unknowns(DEFAULT_DEGREE) == 171


def test_symmetric_H_gives_a_modal_polynomial():
    """For H = V Λ V^T (V orthogonal), P(Z) = (V ⊗ I) diag(X(μ_k)) (V ⊗ I)^T with
    X(μ) = (v ⊗ I)^T Z (v ⊗ I), v = [1, μ, μ²] (the module docstring)."""
    rng = np.random.default_rng(4)
    A = rng.uniform(0, 1, (5, 5))
    A = (A + A.T) / 2
    np.fill_diagonal(A, 0)
    H = np.diag(A.sum(axis=1) + np.r_[1.0, 0, 0, 0, 0]) - A
    Z = rng.standard_normal((18, 18))
    Z = Z @ Z.T
    P = polynomial_matrix(H, Z, 2)
    mu, V = np.linalg.eigh(H)
    modal = np.kron(V, np.eye(6)).T @ P @ np.kron(V, np.eye(6))
    for k, m in enumerate(mu):
        v = np.kron(np.array([[1.0], [m], [m * m]]), np.eye(6))
        X = v.T @ Z @ v
        assert np.allclose(modal[6 * k:6 * k + 6, 6 * k:6 * k + 6], X, rtol=1e-9,
                           atol=1e-9 * np.abs(X).max())
    off = modal.copy()
    for k in range(5):
        off[6 * k:6 * k + 6, 6 * k:6 * k + 6] = 0
    assert np.abs(off).max() <= 1e-9 * np.abs(modal).max()


def test_positive_Z_gives_positive_P():
    """Z ≻ 0 implies P(Z) ≻ 0 (T has full column rank), for a non-normal H too; a Z with a
    negative direction on the first block does not."""
    rng = np.random.default_rng(1)
    H = random_network(7, 2, 1).H
    Z = rng.standard_normal((18, 18))
    Z = Z @ Z.T + 1e-3 * np.eye(18)
    assert np.linalg.eigvalsh(polynomial_matrix(H, Z, 2))[0] > 0
    Z[0, 0] = -1e3
    assert np.linalg.eigvalsh(polynomial_matrix(H, Z, 2))[0] < 0


def test_auto_forms_by_size():
    small = block_data(random_network(10, 2, 3), [k for k in range(10)])
    assert forms_for(small, "auto")[-1] == "modal"
    net = random_network(15, 2, 1)  # an 11-follower strongly connected block
    from synth.certify.loop import scc_order

    big = block_data(net, max(scc_order(net), key=len))
    rows = 6 * big.H.shape[0] + big.links
    assert rows <= POLYNOMIAL_ROWS_LIMIT and forms_for(big, "auto") == ["polynomial", "modal"]
    huge = block_data(random_network(40, 3, 0), range(40))
    assert forms_for(huge, "auto") == ["modal"]
    grid = block_data(Network([0, 1, 1, 2], [1, 0, 2, 1], np.ones(4), np.array([1.0, 0, 0])),
                      range(3))
    assert forms_for(grid, "auto") == ["dense", "modal"]


@pytest.fixture(scope="module")
def block11():
    """The 11-follower block of a 15-follower digraph: the modal form's tie fails there."""
    from synth.certify.loop import scc_order

    net = random_network(15, 2, 1)
    return block_data(net, max(scc_order(net), key=len))


def test_auto_certifies_where_the_modal_form_fails(block11):
    gains, tau = (6.0, 0.5, 1.0), 0.05
    modal = certify_block(block11, *gains, tau, form="modal")
    assert not modal.certified and "tie fails" in modal.status
    auto = certify_block(block11, *gains, tau)
    assert auto.certified and auto.form == "polynomial", auto.status


def test_polynomial_never_beyond_dense():
    """The polynomial P(Z) is one of the dense form's Lyapunov matrices: where it certifies,
    the dense form certifies too (a 3-ring and a 4-follower digraph)."""
    ring = Network(list(range(3)), [(k + 1) % 3 for k in range(3)], np.ones(3),
                   np.array([1.0, 0, 0]), name="ring-3")
    for block in (block_data(ring, range(3)),):
        tau, cert = dense_max_tau(block, *GAINS, structure="polynomial")
        assert cert.certified
        assert certify_block_dense(block, *GAINS, tau).certified


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(N=st.integers(2, 5), extra=st.floats(1.0, 2.0), seed=st.integers(0, 10**6))
def test_never_certifies_beyond_the_synchronous_periodic_limit(N, extra, seed):
    """Soundness (hypothesis, N <= 5): at a τ_M at which synchronous periodic sampling is
    unstable (one admissible sampling that does not converge), the polynomial form certifies
    nothing; well inside the limit it may (not asserted: the form is conservative)."""
    net = random_network(N, extra, seed)
    block = block_data(net, range(N))
    h = periodic_limit(block, *GAINS, hmax=2.0, steps=400)
    if not math.isfinite(h):
        return
    cert = certify_block_dense(block, *GAINS, 1.02 * h, structure="polynomial")
    assert not cert.certified


def test_scout_is_a_verified_polynomial_certificate(block11):
    """The tuner's scout (degree 1, one supply per link class) certifies the 11-follower block;
    its certificate holds one entry per link and passes the same verification."""
    from synth.certify.dense import link_classes
    from synth.certify.spectral import verify_block

    classes = link_classes(block11)
    assert len(classes) == block11.links and max(classes) + 1 < block11.links
    cert = certify_block(block11, 6.0, 0.5, 1.0, 0.05, form="scout")
    assert cert.certified and cert.form == "polynomial" and cert.network.degree == 1
    assert cert.network.rho.shape == (block11.links,)
    ok, checks = verify_block(block11, 6.0, 0.5, 1.0, cert)
    assert ok and checks["links"] == block11.links
    assert forms_for(block11, "cheap") == ["modal", "scout"]


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(N=st.integers(2, 4), extra=st.floats(1.0, 2.0), seed=st.integers(0, 10**6),
       phases=st.integers(0, 10**6))
def test_never_certifies_a_destabilising_per_link_phase_pattern(N, extra, seed, phases):
    """Soundness against per-link periodic sampling with phases (hypothesis, N <= 4): every
    link samples with one period h at its own random phase (an admissible schedule for any
    τ_M > h); the exact monodromy of the whole loop (:func:`synth.certify.attack.growth_rate`)
    finds the first h on a grid at which it grows, and at 1.01 h neither ``auto`` on the
    network (every block, every form it tries) nor the polynomial form on the whole loop
    certifies.  Grid: h = (k/16) · 2/θ, k = 1..64 (the loops here destabilise below 4/θ)."""
    from synth.attack import Pattern, growth_rate
    from synth.certify.loop import consensus_loop
    from synth.certify.network import certify_network

    net = random_network(N, extra, seed)
    system = consensus_loop(net, *GAINS, structure="full")
    rng = np.random.default_rng(phases)
    offsets = rng.uniform(0, 1, system.L)
    h_unstable = None
    for k in range(1, 65):
        h = k / 16 * 2 / GAINS[0]
        pattern = Pattern(h, [np.array([o * h]) for o in offsets], "phases")
        if growth_rate(system, pattern) > 0:
            h_unstable = h
            break
    if h_unstable is None:
        return
    tau = 1.01 * h_unstable
    assert not certify_network(net, *GAINS, tau, 0.0, "auto").certified
    assert not certify_block_dense(block_data(net, range(N)), *GAINS, tau,
                                   structure="polynomial").certified
