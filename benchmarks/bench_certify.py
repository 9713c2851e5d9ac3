"""Sampled-data certificates (synth certify / tune): conservatism, speed, thesis examples.

Prints
1. the standard sampled-data benchmark (x' = Ax + BKx(t_k), A = [[0, 1], [0, -0.1]],
   B = [0, 0.1]^T, K = -[3.75, 11.5]): the largest interval each method certifies, against the
   exact periodic limit (monodromy) and the published values;
2. one certification of the default example (Figure 2.3 graph, (8, 0.8, 1), tau_M = 0.1 s),
   whole loop and cascade-decomposed (target < 10 s), and the largest certified tau_M for the
   thesis's gains (13, 1.2, 1) (goal: 0.1 s);
3. random networks with N = 30 followers (one acyclic, one with cycles) (target < 2 min);
4. for every thesis example and gain set: the certified tau_M against the exact synchronous
   periodic limit (their ratio) and the simulated worst case of `sim-validate validate`.

Run: python benchmarks/bench_certify.py [--skip-n30] [--runs 100]
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import random_network
from scipy.linalg import expm

from synth.certify import max_tau_M
from synth.certify.loop import consensus_loop, zoh_loop
from synth.certify.network import certify_network
from synth.examples import EXAMPLES, load_example
from synth.graph import Network

#: Published figures for the benchmark (seconds) and their source; the issue's list.
PUBLISHED = {"jensen": (0.869, "input delay, Fridman et al. 2004"),
             "wirtinger": (1.69, "Wirtinger, Liu & Fridman 2012"),
             "looped": (1.723, "looped functional, Seuret 2012"),
             "clock": (1.7279, "clock-dependent SOS, Briat 2013"),
             "lifted": (1.7294, "SOS looped functional, 4.5 s")}
BENCH_LOOP = "A: [[0, 1], [0, -0.1]]\nB: [[0], [0.1]]\nK: [[-3.75, -11.5]]\ntau_M: 1.0\n"


def periodic_limit(system, hmax=5.0, steps=2000):
    """First period h on the grid ``hmax/steps, ..., hmax`` at which synchronous periodic
    sampling of ``system`` (a :class:`synth.certify.loop.SampledDataSystem`) is no longer stable.

    A labelled copy of ``tests/periodic_helpers.py::periodic_limit`` (a script cannot import
    ``tests/``; synth has no such function for a general sampled-data system, only per
    consensus block in :mod:`synth.certify.split`), through the lifted flow instead of the ZOH
    monodromy; ``test_the_benchmark_script_has_the_same_periodic_limit`` in
    ``tests/synth/test_certify.py`` checks that the two agree on the benchmark.
    """
    n = system.n
    for h in np.linspace(hmax / steps, hmax, steps):
        if max(abs(np.linalg.eigvals(expm(system.flow * h)[:n, :n]))) >= 1:
            return h
    return np.inf


def _synth(argv):
    """Run ``synth ARGV`` as a child process: its JSON and wall seconds."""
    exe = Path(sys.executable).with_name("synth")
    start = time.perf_counter()
    proc = subprocess.run([str(exe), *argv], capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if proc.returncode not in (0, 3):
        sys.exit(f"synth {' '.join(argv)} failed: {proc.stderr.strip()}")
    return json.loads(proc.stdout), seconds


def benchmark():
    A = np.array([[0.0, 1.0], [0.0, -0.1]])
    B = np.array([[0.0], [0.1]])
    K = -np.array([[3.75, 11.5]])
    system = zoh_loop(A, B, K)
    exact = periodic_limit(system, 3.0, 6000)
    print(f"1. benchmark: exact periodic limit {exact:.4f} s; each method through the whole "
          "'synth certify --loop FILE --max-tau-M --method M' process")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "benchmark.yaml"
        path.write_text(BENCH_LOOP)
        for method in ("jensen", "wirtinger", "looped", "clock", "lifted"):
            d, seconds = _synth(["certify", "--loop", str(path), "--max-tau-M", "--method",
                                 method, "--json", "--quiet"])
            tau = d["methods"][0]["tau_M_max"]
            value, source = PUBLISHED[method]
            print(f"   {method:10s} certifies {tau:.4f} s in {seconds:.1f} s; published "
                  f"{value} ({source}): ratio {tau / value:.3f}; / exact {tau / exact:.3f}")
        d, seconds = _synth(["attack", "--loop", str(path), "--tau-M", "1.8", "--min-tau",
                             "--json", "--quiet"])
        print(f"   synth attack --loop: smallest destabilising tau_M {d['min_tau']:.4f} s in "
              f"{seconds:.1f} s ({d['pattern']['kind']}); / exact {d['min_tau'] / exact:.4f}")
    # the clock-dependent function is piecewise linear on a uniform grid: refining the grid
    # approaches the aperiodic limit (32 segments is the library default)
    for segments in (64, 128, 256):
        start = time.perf_counter()
        tau, cert = max_tau_M(system, method="clock", segments=segments, rel_tol=1e-3)
        print(f"   clock, {segments:3d} segments: {tau:.4f} s (verified margin {cert.margin:.2g}; "
              f"{time.perf_counter() - start:.1f} s)")


def default_example():
    net = load_example("thesis-fig-2.3")
    for decompose in (False, True):
        start = time.perf_counter()
        cert = certify_network(net, 8.0, 0.8, 1.0, 0.1, decompose=decompose)
        print(f"2. default example (8, 0.8, 1) at tau_M = 0.1 s, "
              f"{'decomposed' if decompose else 'whole loop'}: certified = {cert.certified} in "
              f"{time.perf_counter() - start:.2f} s (target < 10 s)")
    for decompose in (True, False):
        start = time.perf_counter()
        cert = certify_network(net, 13.0, 1.2, 1.0, 0.1, max_tau=True, decompose=decompose)
        print(f"   (13, 1.2, 1): largest certified tau_M = {cert.tau_M_max:.4f} s "
              f"({'decomposed' if decompose else 'whole loop'}; {time.perf_counter() - start:.1f}"
              " s; goal 0.1 s)")


def n30():
    rng = np.random.default_rng(5)
    N = 30
    edges = [[int(rng.integers(1, k + 1)), k + 1] for k in range(1, N)]  # a random tree
    extra = 0
    while extra < N:
        j, i = sorted(int(x) for x in rng.choice(np.arange(1, N + 1), 2, replace=False))
        if [j, i] not in edges:
            edges.append([j, i])  # j < i: still acyclic
            extra += 1
    dag = Network.from_edges(N, edges, [1, 2], name="random-dag-30")
    # a random digraph with cycles (one strongly connected block of 150 states), every fifth
    # follower pinned: with a single pinned follower the loop is barely stable (slowest mode
    # -0.015 1/s) and no certificate can be expected
    base = random_network(N, edges_per_follower=2, seed=3)
    pins = np.zeros(N)
    pins[::5] = 1.0
    pins[base.pinning > 0] = 1.0
    cyclic = Network([j - 1 for j, i, _ in base.edges], [i - 1 for j, i, _ in base.edges],
                     np.ones(base.n_edges), pins, name="random-cyclic-30")
    for net in (dag, cyclic):
        start = time.perf_counter()
        cert = certify_network(net, 8.0, 0.4, 0.5, 0.05)
        print(f"3. {net.name}: N = {net.N}, {net.n_edges} edges, {len(cert.components)} "
              f"block(s), largest block {max(c['states'] for c in cert.components)} states: "
              f"certified = {cert.certified} ({cert.status}) in "
              f"{time.perf_counter() - start:.1f} s (target < 120 s)")


def thesis_examples(runs):
    from sim_validate.model import Gains
    from sim_validate.validate import validate

    print("4. thesis examples: certified tau_M vs exact synchronous periodic limit; simulated "
          f"worst case of {runs} validation runs at the thesis tau_M")
    for name, ex in EXAMPLES.items():
        if name.startswith("thesis-fig-2.16"):
            continue  # switching set: the certificates are for a fixed topology
        net = load_example(name)
        for g in ex.gains:
            theta, lam, cbar = g["theta"], g["lambda"], g["cbar"]
            cert = certify_network(net, theta, lam, cbar, ex.tau_M or 0.1, max_tau=True)
            exact = periodic_limit(consensus_loop(net, theta, lam, cbar), 1.0, 2000)
            tau = cert.tau_M_max or 0.0
            line = (f"   {name:16s} ({theta:g}, {lam:g}, {cbar:g}): certified tau_M {tau:.4f} s,"
                    f" periodic limit {exact:.4f} s, ratio {tau / exact:.2f}")
            if ex.tau_M:
                rep = validate(net, Gains(theta, lam, cbar), ex.tau_M, ex.tau_m or 0.0, runs=runs,
                               duration=30.0, progress=False)
                line += (f"; simulated at tau_M = {ex.tau_M:g}: {rep.passed}/{rep.runs} "
                         f"converged, worst decay {rep.worst_decay_rate:.3g} 1/s")
            print(line)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--skip-n30", action="store_true")
    parser.add_argument("--runs", type=int, default=100)
    args = parser.parse_args()
    benchmark()
    default_example()
    if not args.skip_n30:
        n30()
    thesis_examples(args.runs)


if __name__ == "__main__":
    main()
