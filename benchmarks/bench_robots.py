"""Robots of Chapter 4 (§4.11): the velocity cone against plain APF, and the cost of a run.

For each sampling seed, the four §4.11 cases (square and circle, static and moving leader) are
simulated without repulsion, with plain APF repulsion and with the cone-gated repulsion of
Algorithm 3, all twelve runs in one batch on one sampling schedule.  Prints, per case and mode:
the path deviation D = Σ_i ∫ ||r_i - r_i^none|| dt (m·s) caused by the repulsion, the extra path
length (m), the closest approach, its lower bound between samples, and the final formation
error; then the wall time of the batch and of one single run.

Run: python benchmarks/bench_robots.py [--seeds 0 1 2 3] [--duration 60]
"""

import argparse
import time

from sim_validate.robots import extra_path_length, path_deviation, simulate_robot_batch
from sim_validate.robots.examples import load_robot_scenario

CASES = ["thesis-sec-4.11-square", "thesis-sec-4.11-square-moving", "thesis-sec-4.11-circle",
         "thesis-sec-4.11-circle-moving"]
MODES = ("none", "apf", "cone")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args(argv)
    wins = total = 0
    for seed in args.seeds:
        scenarios = [load_robot_scenario(case, seed=seed, duration=args.duration, collision=mode)
                     for case in CASES for mode in MODES]
        start = time.perf_counter()
        results = simulate_robot_batch(scenarios)
        batch_seconds = time.perf_counter() - start
        runs = {(sc.name, sc.collision): res for sc, res in zip(scenarios, results)}
        print(f"seed {seed}, {args.duration:g} s simulated; batch of {len(scenarios)} runs in "
              f"{batch_seconds:.1f} s")
        print(f"  {'case':<32} {'mode':<5} {'D [m s]':>9} {'extra [m]':>10} {'closest':>9} "
              f"{'bound':>9} {'final err':>10}")
        for case in CASES:
            none = runs[(case, "none")]
            deviation = {}
            for mode in MODES:
                res = runs[(case, mode)]
                if mode == "none":
                    D = extra = float("nan")
                else:
                    D = float(path_deviation(res, none).sum())
                    extra = float(extra_path_length(res, none).sum())
                    deviation[mode] = D
                bound = res.closest_approach_lower_bound
                print(f"  {case:<32} {mode:<5} {D:>9.4g} {extra:>10.4g} "
                      f"{res.closest_approach[0]:>9.6g} "
                      f"{bound if bound is not None else float('nan'):>9.6g} "
                      f"{res.final_formation_error:>10.3g}")
            total += 1
            wins += deviation["cone"] < deviation["apf"]
    print(f"the cone deviates less than plain APF in {wins} of {total} (case, seed) pairs")
    start = time.perf_counter()
    simulate_robot_batch([load_robot_scenario(CASES[-1], duration=args.duration)])
    print(f"one {args.duration:g} s run of {CASES[-1]}: {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
