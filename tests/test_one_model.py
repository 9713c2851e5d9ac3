"""The loop synth certifies is the loop sim_validate simulates (issue 14, "one model").

For random graphs (with cycles) and random gains, every link samples with one period T at its
own phase; between two cycle boundaries the exact simulation must follow the monodromy
``Φ`` of :func:`synth.attack.monodromy`, built from :func:`synth.certify.loop.consensus_loop`:
``ζ((k+1)T) = Φ ζ(kT)`` with ``ζ = (e, x̃_l, z_l)`` read off the simulation
(``x̃_l = x̂_l - x_j``, ``z_l = p_l - (r̂_l - r_j)``).  Tolerance: relative 1e-9 of the state's
size — the two sides propagate the same linear loop along different paths (matrix
exponentials of the whole loop against the simulator's closed-form per-agent updates); the
largest deviation measured over these cases is 8.7e-16 of the state, and a c̄ changed by
0.1 % in the monodromy fails every case.

Then the monodromy itself is measured on the simulator (in a basis of the states the runs
reach) and compared with synth's, with the spectral radii; and the control law the
validators evaluate on a result (``sim_validate.lyapunov.control_inputs``) is compared with
the loop's.  The other implementations of the loop are tied elsewhere: the ODE reference
(``sim_validate.reference``) to the exact propagation in ``tests/sim_validate/test_exact.py``,
the Step-2 form of ``proofs_check.checks.numeric`` in ``tests/proofs_check/test_numeric.py``.
"""

import numpy as np
import pytest

from sim_validate.model import Gains
from sim_validate.scenario import Scenario
from sim_validate.schedule import Schedule
from sim_validate.signals import LeaderInput
from sim_validate.simulate import simulate
from synth.attack import Pattern, monodromy
from synth.certify.loop import consensus_loop, link_weights
from synth.graph import Network


def _random_case(seed):
    rng = np.random.default_rng(seed)
    N = int(rng.integers(2, 5))
    edges = {(int(j), int(i)) for i, j in rng.integers(1, N + 1, (2 * N, 2)) if i != j}
    edges |= {(k, k + 1) for k in range(1, N)}
    net = Network.from_edges(N, sorted(edges), [1], name=f"random-{seed}")
    theta = float(rng.uniform(4, 12))
    gains = (theta, float(rng.uniform(0.2, 0.8)) * theta / 4, float(rng.uniform(0.3, 1.0)))
    return net, gains, rng


def _zeta(res, links, k):
    """ζ = (e, x̃_l, z_l) at output instant ``k`` of a simulation, in synth's link order."""
    N = res.r.shape[1] - 1
    index = {link: kk for kk, link in enumerate(res.model.links)}
    r, v = res.r[k, :, 0], res.v[k, :, 0]
    e = [x for i in range(1, N + 1) for x in (r[i] - r[0], v[i] - v[0])]
    obs, z = [], []
    for link in links:
        kl, j = index[link], link[1]
        rt = res.r_hat[k, kl, 0] - r[j]
        obs += [rt, res.v_hat[k, kl, 0] - v[j]]
        z.append(res.predictor[k, kl, 0] - rt)
    return np.array(e + obs + z)


def _periodic_run(net, gains, T, phases, cycles, r0, v0, rhat0=None, vhat0=None):
    """sim_validate's exact simulation with every link sampling at 0 and then with period T
    at its own phase; the state is read at the cycle boundaries T, 2T, ..."""
    links = sorted(link_weights(net))
    instants = {link: np.r_[0.0, phase + T * np.arange(cycles + 2)]
                for link, phase in zip(links, phases)}
    sc = Scenario([net], Gains(*gains), 0.0, 1.01 * T, (cycles + 1) * T, T, [0.4], [0.3],
                  LeaderInput.zero(), r0, v0, rhat_init=rhat0, vhat_init=vhat0,
                  schedule=Schedule(instants))
    boundaries = T * np.arange(1, cycles + 1)
    res = simulate(sc, times=boundaries)
    assert np.allclose(res.t, boundaries, rtol=0, atol=1e-12)
    return [_zeta(res, links, k) for k in range(cycles)]


@pytest.mark.parametrize("seed", range(5))
def test_simulation_follows_the_certified_loop(seed):
    net, gains, rng = _random_case(seed)
    links = sorted(link_weights(net))
    T, cycles = 0.07, 6
    phases = rng.uniform(0.05 * T, 0.95 * T, len(links))   # nobody samples at k T
    system = consensus_loop(net, *gains, structure="full")
    Phi = monodromy(system, Pattern(T, [np.array([p]) for p in phases]))
    N = net.N
    zetas = _periodic_run(net, gains, T, phases, cycles, rng.uniform(-2, 2, (N, 1)),
                          rng.uniform(-1, 1, (N, 1)))
    for now, after in zip(zetas, zetas[1:]):
        np.testing.assert_allclose(after, Phi @ now, rtol=0,
                                   atol=1e-9 * np.abs(now).max())


#: Agreement of the spectral radii.  The matrices agree to 1e-15 (asserted at 1e-9 above), but
#: the slowest eigenvalue of these loops can be (nearly) double — repeated modes along a chain
#: of the graph — and a perturbation δ of a matrix moves a double eigenvalue by about √δ:
#: 1e-15 of rounding gives up to ~3e-8 (1.2e-7 measured on case 1 after the simulator's
#: re-summation changed its rounding).  1e-6 still fails a c̄ changed by 1e-4.
SPECTRAL_RTOL = 1e-6


@pytest.mark.parametrize("seed", range(3))
def test_the_two_monodromies_are_equal(seed):
    """The monodromy measured on sim_validate against synth's, with their spectral radii.

    The runs start with every link sampled at 0 (z = 0 at 0⁺), so their states ζ(kT) lie in
    a subspace of dimension d = 2N + 2L (the initial e and x̃).  d runs from random initial
    states (followers and every observer estimate) give Z1 = [ζ(2T)] and Z2 = [ζ(3T)]; in the
    basis Z1, sim_validate's monodromy is M_sim = Z1⁺ Z2 and synth's is M = Z1⁺ Φ Z1.
    Asserted: Z2 lies in the span of Z1 (relative 1e-9; measured 2e-11, so that span is
    invariant), M_sim = M to relative 1e-9 (measured 4e-15: rounding of both propagations
    amplified by cond(Z1) < 1e5), and ρ(M_sim) = ρ(Φ) to relative :data:`SPECTRAL_RTOL`
    (the slowest mode of Φ is reached from z = 0).
    """
    net, gains, rng = _random_case(100 + seed)
    links = sorted(link_weights(net))
    N, L, T = net.N, len(links), 0.07
    phases = rng.uniform(0.05 * T, 0.95 * T, L)
    system = consensus_loop(net, *gains, structure="full")
    Phi = monodromy(system, Pattern(T, [np.array([p]) for p in phases]))
    d = 2 * N + 2 * L
    runs = [_periodic_run(net, gains, T, phases, 3, rng.uniform(-2, 2, (N, 1)),
                          rng.uniform(-1, 1, (N, 1)), rng.uniform(-2, 2, (L, 1)),
                          rng.uniform(-1, 1, (L, 1))) for _ in range(d)]
    Z1 = np.array([run[1] for run in runs]).T
    Z2 = np.array([run[2] for run in runs]).T
    singular = np.linalg.svd(Z1, compute_uv=False)
    assert singular[-1] > 1e-6 * singular[0]          # a basis (cond measured < 1e5)
    pinv = np.linalg.pinv(Z1)
    M_sim, M = pinv @ Z2, pinv @ Phi @ Z1
    assert np.abs(Z1 @ M_sim - Z2).max() <= 1e-9 * np.abs(Z2).max()   # an invariant span
    assert np.abs(M_sim - M).max() <= 1e-9 * np.abs(M).max()
    rho_sim = np.abs(np.linalg.eigvals(M_sim)).max()
    rho = np.abs(np.linalg.eigvals(Phi)).max()
    assert rho_sim == pytest.approx(rho, rel=SPECTRAL_RTOL)
    assert 0 < rho < 1        # these gains and T give a stable pattern: the test is not vacuous


def test_a_changed_gain_separates_the_monodromies():
    net, gains, rng = _random_case(100)
    links = sorted(link_weights(net))
    N, L, T = net.N, len(links), 0.07
    phases = rng.uniform(0.05 * T, 0.95 * T, L)
    wrong = (gains[0], gains[1], gains[2] * 1.001)
    Phi = monodromy(consensus_loop(net, *wrong, structure="full"),
                    Pattern(T, [np.array([p]) for p in phases]))
    zetas = _periodic_run(net, gains, T, phases, 2, rng.uniform(-2, 2, (N, 1)),
                          rng.uniform(-1, 1, (N, 1)), rng.uniform(-2, 2, (L, 1)),
                          rng.uniform(-1, 1, (L, 1)))
    assert np.abs(zetas[1] - Phi @ zetas[0]).max() > 1e-6 * np.abs(zetas[0]).max()


@pytest.mark.parametrize("seed", range(3))
def test_the_validators_control_law_is_synths(seed):
    """``sim_validate.lyapunov.control_inputs`` (the control law (3.7) evaluated on a result,
    used by the Lyapunov checks) against synth's u_i = -c̄ K_c Γ_λ (Σ_k H_ik e_k + Σ_l w_l x̃_l)
    — the velocity row of the consensus loop — at every output instant.  Relative 1e-12 of the
    terms (the two differ only by the order of a few sums)."""
    from sim_validate.lyapunov import control_inputs

    net, gains, rng = _random_case(200 + seed)
    links = sorted(link_weights(net))
    N, L, T = net.N, len(links), 0.07
    phases = rng.uniform(0.05 * T, 0.95 * T, L)
    instants = {link: np.r_[0.0, phase + T * np.arange(6)] for link, phase in zip(links, phases)}
    sc = Scenario([net], Gains(*gains), 0.0, 1.01 * T, 5 * T, T / 7, [0.4], [0.3],
                  LeaderInput.zero(), rng.uniform(-2, 2, (N, 1)), rng.uniform(-1, 1, (N, 1)),
                  rhat_init=rng.uniform(-2, 2, (L, 1)), vhat_init=rng.uniform(-1, 1, (L, 1)),
                  schedule=Schedule(instants))
    res = simulate(sc)
    U = consensus_loop(net, *gains, structure="full").A[1:2 * N:2, :2 * N + 2 * L]
    u = control_inputs(res)[:, :, 0]
    for k in range(res.t.size):
        xi = _zeta(res, links, k)[:2 * N + 2 * L]
        scale = np.abs(U * xi).max()
        assert np.abs(U @ xi - u[k]).max() <= 1e-12 * scale, k
