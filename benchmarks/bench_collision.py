"""Collision avoidance (§3.3.3): speed and accuracy of the fast repulsive loop.

Prints
1. the square scenario of §3.3.3.1 (``thesis-fig-3.20-square-static``), 60 simulated seconds
   with the repulsion (3.15): wall time (target < 5 s), how many inter-event intervals needed
   the integrator, the minimum distance and its certified lower bound;
2. the fast loop against the reference ``solve_ivp`` path (DOP853, rtol 1e-12, restarted at
   every event) with the repulsion, over --ode-duration simulated seconds: speed ratio and the
   largest deviation (relative to the problem scale), and the reference against itself with
   tighter tolerances (its own error);
3. every embedded §3.3.3 scenario, with and without repulsion: wall time, minimum distance,
   certified lower bound, the pair and the instant, the final position error.

Run: python benchmarks/bench_collision.py [--repeat 3] [--ode-duration 5]
"""

import argparse

import numpy as np
from _common import timed

import sim_validate.reference as reference
from sim_validate.examples import load_example_scenario, scenario_names

TARGET_SECONDS = 5.0


def deviation(a, b):
    scale = max(1.0, float(np.abs(b.r).max()))
    return max(float(np.abs(getattr(a, f) - getattr(b, f)).max()) for f in ("r", "v")) / scale


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--ode-duration", type=float, default=5.0)
    args = parser.parse_args()

    name = "thesis-fig-3.20-square-static"
    sc = load_example_scenario(name)
    wall, res = timed(sc, repeat=args.repeat)
    stats = res.extra["collision"]["integrator"]
    e = res.extra
    print(f"1. {name}, {sc.duration:g} s simulated, repulsion (3.15): {wall:.2f} s wall "
          f"(median of {args.repeat}; target < {TARGET_SECONDS:g} s: "
          f"{'met' if wall < TARGET_SECONDS else 'MISSED'})")
    print(f"   {stats['intervals']} inter-event intervals, {stats['integrated_intervals']} "
          f"integrated ({stats['steps']} DOP853 steps, {stats['rhs_evaluations']} right-hand "
          f"sides), the rest exact")
    print(f"   minimum distance {e['min_distance']:.9f} m (agents {e['min_distance_pair']}, "
          f"t = {e['min_distance_time']:.6f} s), certified >= "
          f"{e['min_distance_lower_bound']:.9f} m; 2r = 0.5 m")

    short = sc.with_changes(duration=args.ode_duration)
    fast_wall, fast = timed(short, repeat=args.repeat)
    ode_wall, ode = timed(short, method="ode")
    saved = reference.RTOL, reference.ATOL_FACTOR
    reference.RTOL, reference.ATOL_FACTOR = 1e-13, 1e-15
    try:
        _, tight = timed(short, method="ode")
    finally:
        reference.RTOL, reference.ATOL_FACTOR = saved
    print(f"2. against the reference over {args.ode_duration:g} s: fast {fast_wall:.3f} s, "
          f"reference {ode_wall:.2f} s ({ode_wall / fast_wall:.0f}x); max deviation "
          f"{deviation(fast, ode):.2e} (reference at rtol 1e-12), {deviation(fast, tight):.2e} "
          f"(reference at rtol 1e-13); reference vs itself {deviation(ode, tight):.2e} "
          "(relative to the problem scale)")

    print("3. the embedded §3.3.3 scenarios (60 s):")
    print(f"   {'scenario':45s} {'wall':>6s} {'min distance':>13s} {'lower bound':>13s} "
          f"{'pair':>6s} {'t [s]':>8s} {'final err':>10s}")
    for scenario in scenario_names():
        if not ("square" in scenario or "circle" in scenario):
            continue
        wall, res = timed(load_example_scenario(scenario))
        e = res.extra
        print(f"   {scenario:45s} {wall:6.2f} {e['min_distance']:13.9f} "
              f"{e['min_distance_lower_bound']:13.9f} {str(e['min_distance_pair']):>6s} "
              f"{e['min_distance_time']:8.4f} {res.summary()['final_position_error']:10.3e}")


if __name__ == "__main__":
    main()
