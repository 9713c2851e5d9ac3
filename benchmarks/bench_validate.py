"""`sim-validate validate` with 1000 runs of the default example, as a whole process
(target: under 60 s on 2 cores).

Run: python benchmarks/bench_validate.py [--runs 1000]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import time


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=1000)
    args = parser.parse_args()
    exe = shutil.which("sim-validate")
    cmd = [exe] if exe else [sys.executable, "-m", "sim_validate.cli"]
    cmd += ["validate", "thesis-fig-2.3", "--theta", "13", "--lambda", "1.2", "--cbar", "1",
            "--tau-M", "0.1", "--tau-m", "0.01", "--runs", str(args.runs), "--json"]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - start
    report = json.loads(proc.stdout)
    # the JSON holds no job count (a seeded validation prints the same bytes whatever --jobs):
    # the default is every core
    print(f"sim-validate validate, {args.runs} runs of the default example "
          f"({report['duration']:g} s simulated each) on {os.cpu_count()} workers: "
          f"{seconds:.1f} s wall (target < 60 s); {report['passed']}/{report['runs']} passed, "
          f"worst decay rate {report['worst_decay_rate']:.3g} 1/s")


if __name__ == "__main__":
    main()
