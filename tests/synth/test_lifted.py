"""The lifted certificate (synth.certify.lifted): a quadratic Lyapunov function of the sampled
state, every interval of [τ_m, τ_M] covered by a rigorous remainder bound.

Reference values: the exact periodic limit of the standard benchmark, 1.729414 s (bisection on
the spectral radius of the monodromy, computed here); the issue's target 1.7285 s.  Soundness:
no certificate beyond the exact periodic limit of random loops, nor beyond the smallest
destabilising interval synth attack finds; tampered matrices are rejected.
"""

import math

import numpy as np
import pytest
from periodic_helpers import A_BENCH, B_BENCH, K_BENCH, periodic_limit, zoh_radius

from synth.attack import attack
from synth.certify.lifted import certify_lifted, max_tau_lifted, verify_lifted
from synth.certify.loop import zoh_loop

BENCH = zoh_loop(A_BENCH, B_BENCH, K_BENCH)
BENCH_RADIUS = zoh_radius(A_BENCH, B_BENCH, K_BENCH)


def _periodic_limit(A, B, K, hmax=6.0, steps=600):
    """The last stable period below the exact periodic limit (grid, then bisection to 1e-9
    relative): the largest interval a sound certificate may reach."""
    return periodic_limit(zoh_radius(A, B, K), hmax, steps, rtol=1e-9)[0]


def test_benchmark_target():
    exact = _periodic_limit(A_BENCH, B_BENCH, K_BENCH, 3.0, 300)
    assert exact == pytest.approx(1.729414, rel=1e-6)
    tau, cert = max_tau_lifted(BENCH, hi=1.7)
    assert 1.7285 <= tau < exact  # the target, and sound
    assert cert.certified and cert.values["decay_rate"] > 0


def test_certified_decay_rate_bounds_periodic_sampling():
    cert = certify_lifted(BENCH, 1.5)
    rate = cert.values["decay_rate"]
    for h in np.linspace(0.05, 1.5, 30):
        assert -math.log(BENCH_RADIUS(h)) / h >= rate * (1 - 1e-9)


def test_tampered_and_impossible_certificates_are_rejected():
    cert = certify_lifted(BENCH, 1.6)
    P = cert.values["P"]
    assert verify_lifted(BENCH, P, 1.6)[0]
    assert not verify_lifted(BENCH, -P, 1.6)[0]
    assert not verify_lifted(BENCH, P + np.array([[0.0, 5.0], [5.0, 0.0]]) * np.abs(P).max(),
                             1.6)[0]
    # beyond the exact periodic limit Φ(h) has spectral radius > 1: no P can pass
    assert not verify_lifted(BENCH, P, 1.7295)[0]
    assert not certify_lifted(BENCH, 1.7295).certified


@pytest.mark.parametrize("seed", range(6))
def test_random_loops_never_beyond_the_exact_limit_or_an_attack(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 4))
    while True:
        A = rng.normal(size=(n, n))
        B = rng.normal(size=(n, 1))
        K = rng.normal(size=(1, n))
        if np.linalg.eigvals(A + B @ K).real.max() < -0.1:
            break
    system = zoh_loop(A, B, K)
    tau, cert = max_tau_lifted(system, rel_tol=1e-3)
    exact = _periodic_limit(A, B, K)
    if tau is None:
        pytest.skip("nothing certified")
    assert tau < exact
    if math.isfinite(exact) and exact < 5:
        found = attack(system, 1.05 * exact, 0.0, min_tau=True)
        assert found.destabilising and tau < found.min_tau


def test_interval_certificate_of_an_unstable_continuous_loop():
    """A + BK has eigenvalues 0.5 ± 1i; periodic sampling is stable for h in about
    [1.5, 1.86] (spectral radius 0.86 at 1.75 s) and unstable at 2 s (1.62)."""
    A, B, K = [[-0.5, 2], [-1.5, 1]], [[0], [1]], [[0.5, 0.5]]
    system = zoh_loop(A, B, K)
    assert np.linalg.eigvals(system.A).real.max() > 0
    assert certify_lifted(system, 1.78, 1.72).certified
    assert not certify_lifted(system, 2.2, 1.8).certified
    assert zoh_radius(A, B, K)(2.0) > 1


def test_one_clock_only():
    from synth.certify.loop import SampledDataSystem
    from synth.exceptions import InputError

    two = SampledDataSystem([[-1.0, 0], [0, -1]], np.eye(2), -np.eye(2), np.zeros((2, 2)),
                            np.zeros((2, 1)), [[0], [1]])
    with pytest.raises(InputError, match="one sampling clock"):
        certify_lifted(two, 0.1)
