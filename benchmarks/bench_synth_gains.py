"""`synth gains` on the default example, timed as a whole process.

Targets (issue 10): the default report — design card with certificates, tuning and the
simulation check — within 10 s wall; ``--analytic-only`` (Theorem 24 alone) about 1.5 s.
Prints the median, min and max of each over ``--repeat`` runs and the ratio of the median to
its target, measured in the same run.

Run: python benchmarks/bench_synth_gains.py [--repeat 5]
"""

import argparse
import shutil
import statistics
import subprocess
import sys
import time

#: (label, arguments after ``synth``, target wall seconds)
CASES = (("synth gains (design card, default)", ["gains"], 10.0),
         ("synth gains --analytic-only", ["gains", "--analytic-only"], 1.5))


def _time(cmd, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return times


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    exe = shutil.which("synth")
    base = [exe] if exe else [sys.executable, "-m", "synth.cli"]
    for label, argv, target in CASES:
        times = _time(base + argv, args.repeat)
        median = statistics.median(times)
        print(f"{label}: median {median:.2f} s, min {min(times):.2f} s, max {max(times):.2f} s "
              f"over {args.repeat} runs; target {target:g} s, median/target = "
              f"{median / target:.2f}")


if __name__ == "__main__":
    main()
