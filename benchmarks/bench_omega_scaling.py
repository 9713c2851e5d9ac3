"""Ω + constants (Theorem 24) for random digraphs of growing size.

Prints, for N = 10, 100, 1000, 5000 followers (about 3N edges), the seconds spent and the
achieved ε*, with the Ω method ``auto`` picks (target: N = 1000 under 10 s).

Run: python benchmarks/bench_omega_scaling.py [--sizes 10 100 1000 5000]
"""

import argparse
import time

from _common import random_network

from synth.theorem24 import theorem24


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000, 5000])
    args = parser.parse_args()
    theorem24(random_network(5), 0.1)  # warm-up: imports, sympy solution of (A.2)-(A.3)
    print(f"{'N':>6} {'edges':>7} {'method':>14} {'seconds':>8} {'epsilon*':>11} "
          f"{'gain vs plain':>13} {'theta_max':>10}")
    for N in args.sizes:
        net = random_network(N)
        start = time.perf_counter()
        result = theorem24(net, 0.1)
        seconds = time.perf_counter() - start
        gain = result.omega.gain
        print(f"{N:>6} {net.n_edges:>7} {result.omega.method:>14} {seconds:>8.2f} "
              f"{result.values['epsilon_star']:>11.3e} "
              f"{(f'x{gain:.2f}' if gain else '-'):>13} {result.values['theta_max']:>10.3e}")


if __name__ == "__main__":
    main()
