"""Helpers shared by the benchmark scripts (not a test: these print figures)."""

import statistics
import time

import numpy as np

from synth.graph import Network


def random_network(N, edges_per_follower=3, seed=0):
    """A random digraph with N followers, a spanning tree rooted at the leader, about
    ``edges_per_follower * N`` edges and about N/50 pinned followers (at least one)."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(N)
    pairs = set()
    for k in range(1, N):
        pairs.add((int(order[rng.integers(0, k)]), int(order[k])))
    while len(pairs) < edges_per_follower * N:
        j, i = (int(v) for v in rng.integers(0, N, size=2))
        if i != j:
            pairs.add((j, i))
    pins = {int(order[0])} | {int(v) for v in rng.choice(N, max(1, N // 50), replace=False)}
    senders, receivers = zip(*sorted(pairs))
    pinning = np.zeros(N)
    pinning[list(pins)] = 1.0
    return Network(senders, receivers, np.ones(len(senders)), pinning, name=f"random-{N}")


def timed(scenario, method="exact", repeat=1):
    """Median wall time of ``repeat`` simulations of ``scenario``, and the last result."""
    from sim_validate.simulate import simulate

    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = simulate(scenario, method=method)
        times.append(time.perf_counter() - start)
    return statistics.median(times), result
