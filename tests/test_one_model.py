"""The loop synth certifies is the loop sim_validate simulates (issue 14, "one model").

For random graphs (with cycles) and random gains, every link samples with one period T at its
own phase; between two cycle boundaries the exact simulation must follow the monodromy
``Φ`` of :func:`synth.attack.monodromy`, built from :func:`synth.sampled.consensus_loop`:
``ζ((k+1)T) = Φ ζ(kT)`` with ``ζ = (e, x̃_l, z_l)`` read off the simulation
(``x̃_l = x̂_l - x_j``, ``z_l = p_l - (r̂_l - r_j)``).  Tolerance: relative 1e-9 of the state's
size — the two sides propagate the same linear loop along different paths (matrix
exponentials of the whole loop against the simulator's closed-form per-agent updates); the
largest deviation measured over these cases is 8.7e-16 of the state, and a c̄ changed by
0.1 % in the monodromy fails every case.
"""

import numpy as np
import pytest

from sim_validate.model import Gains
from sim_validate.scenario import Scenario
from sim_validate.schedule import Schedule
from sim_validate.signals import LeaderInput
from sim_validate.simulate import simulate
from synth.attack import Pattern, monodromy
from synth.graph import Network
from synth.sampled import consensus_loop, link_weights


def _random_case(seed):
    rng = np.random.default_rng(seed)
    N = int(rng.integers(2, 5))
    edges = {(int(j), int(i)) for i, j in rng.integers(1, N + 1, (2 * N, 2)) if i != j}
    edges |= {(k, k + 1) for k in range(1, N)}
    net = Network.from_edges(N, sorted(edges), [1], name=f"random-{seed}")
    theta = float(rng.uniform(4, 12))
    gains = (theta, float(rng.uniform(0.2, 0.8)) * theta / 4, float(rng.uniform(0.3, 1.0)))
    return net, gains, rng


@pytest.mark.parametrize("seed", range(5))
def test_simulation_follows_the_certified_loop(seed):
    net, gains, rng = _random_case(seed)
    links = sorted(link_weights(net))
    T, cycles = 0.07, 6
    phases = rng.uniform(0.05 * T, 0.95 * T, len(links))   # nobody samples at k T
    system = consensus_loop(net, *gains, structure="full")
    Phi = monodromy(system, Pattern(T, [np.array([p]) for p in phases]))
    instants = {link: np.r_[0.0, phase + T * np.arange(cycles + 2)]
                for link, phase in zip(links, phases)}
    N = net.N
    sc = Scenario([net], Gains(*gains), 0.0, 1.01 * T, (cycles + 1) * T, T, [0.4], [0.3],
                  LeaderInput.zero(), rng.uniform(-2, 2, (N, 1)), rng.uniform(-1, 1, (N, 1)),
                  schedule=Schedule(instants))
    boundaries = T * np.arange(1, cycles + 1)
    res = simulate(sc, times=boundaries)
    index = {link: k for k, link in enumerate(res.model.links)}

    def zeta(k):
        r, v = res.r[k, :, 0], res.v[k, :, 0]
        e = [x for i in range(1, N + 1) for x in (r[i] - r[0], v[i] - v[0])]
        obs, z = [], []
        for link in links:
            kl, j = index[link], link[1]
            rt = res.r_hat[k, kl, 0] - r[j]
            obs += [rt, res.v_hat[k, kl, 0] - v[j]]
            z.append(res.predictor[k, kl, 0] - rt)
        return np.array(e + obs + z)

    assert np.allclose(res.t, boundaries, rtol=0, atol=1e-12)
    for k in range(len(boundaries) - 1):
        now, after = zeta(k), zeta(k + 1)
        np.testing.assert_allclose(after, Phi @ now, rtol=0,
                                   atol=1e-9 * np.abs(now).max())
