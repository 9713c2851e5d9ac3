"""Simulation benchmarks (issue: sim_validate).

Prints:
1. the default example (Figure 2.3 graph, thesis gains, sinusoidal leader input, random
   asynchronous sampling in (0.01, 0.1) s), 60 simulated seconds, exact propagation
   (target < 0.5 s wall);
2. a random digraph with N = 100 followers and about 300 edges, 30 simulated seconds
   (target < 20 s);
3. the exact propagation against the solve_ivp reference on the same run (default example,
   --ode-duration simulated seconds): the speed ratio (target >= 50x) and the deviation.

Run: python benchmarks/bench_sim.py [--repeat 3] [--ode-duration 10]
"""

import argparse

import numpy as np
from _common import random_network, timed

from sim_validate.examples import load_example_scenario
from sim_validate.model import Gains
from sim_validate.scenario import Scenario, random_initial_state
from sim_validate.signals import LeaderInput
from sim_validate.simulate import simulate


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--ode-duration", type=float, default=10.0)
    args = parser.parse_args()
    sc = load_example_scenario("thesis-fig-2.12")  # 60 s, sinusoidal input
    simulate(sc.with_changes(duration=1.0))  # warm-up
    seconds, res = timed(sc, repeat=args.repeat)
    print(f"default example, 60 s simulated, {len(res.schedule)} samples on "
          f"{len(res.links)} links: {seconds:.3f} s wall (median of {args.repeat}; "
          f"target < 0.5 s)")

    net = random_network(100, edges_per_follower=3, seed=1)
    r, v = random_initial_state(net.N, 1, 2)
    # lambda = 0.5: the thesis gains (13, 1.2, 1) make this larger graph diverge
    big = Scenario([net], Gains(13.0, 0.5, 1.0), 0.01, 0.1, 30.0, 0.01, [0.0], [1.0],
                   LeaderInput.zero(), r, v, seed=3)
    seconds, res = timed(big)
    print(f"random digraph N = 100, {net.n_edges} edges, 30 s simulated, {len(res.schedule)} "
          f"samples: {seconds:.2f} s wall (target < 20 s); diverged: {res.diverged}")

    short = sc.with_changes(duration=args.ode_duration)
    exact_s, exact = timed(short, repeat=args.repeat)
    ode_s, ode = timed(short, method="ode")
    deviation = max(float(np.nanmax(np.abs(getattr(exact, k) - getattr(ode, k)))
                          / np.nanmax(np.abs(getattr(ode, k)))) for k in ("r", "v", "r_hat",
                                                                          "v_hat"))
    print(f"exact vs solve_ivp (DOP853, rtol 1e-12, restarted at {len(exact.schedule)} events), "
          f"{args.ode_duration:g} s simulated: exact {exact_s:.3f} s, reference {ode_s:.2f} s, "
          f"ratio x{ode_s / exact_s:.0f} (target >= 50), max relative deviation "
          f"{deviation:.2e}")


if __name__ == "__main__":
    main()
