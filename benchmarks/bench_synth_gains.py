"""`synth gains` on the default example, timed as a whole process (target: under 3 s wall).

Run: python benchmarks/bench_synth_gains.py [--repeat 5]
"""

import argparse
import shutil
import statistics
import subprocess
import sys
import time


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    exe = shutil.which("synth")
    cmd = [exe, "gains"] if exe else [sys.executable, "-m", "synth.cli", "gains"]
    times = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    print(f"synth gains (default example, whole process): median {statistics.median(times):.2f} s"
          f", min {min(times):.2f} s, max {max(times):.2f} s over {args.repeat} runs "
          f"(target < 3 s)")


if __name__ == "__main__":
    main()
