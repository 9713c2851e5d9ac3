"""Helpers shared by the benchmark scripts (not a test: these print figures)."""

import statistics
import time

from synth.graph import random_network  # noqa: F401  (the benchmarks' graph family)


def timed(scenario, method="exact", repeat=1):
    """Median wall time of ``repeat`` simulations of ``scenario``, and the last result."""
    from sim_validate.simulate import simulate

    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = simulate(scenario, method=method)
        times.append(time.perf_counter() - start)
    return statistics.median(times), result
