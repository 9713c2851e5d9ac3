"""``synth sweep``: 20 x 20 (θ, τ_M) points on the default example (issue 15 target).

1. **One point**, in this process: :func:`synth.sweep.evaluate_point` (the task of the point
   campaign: the certificate with its decay-rate bisection) at three kinds of point of the
   default example's gains (λ = 1.2, c̄ = 1, τ_m = 0.01 s) — certified (θ = 13, τ_M = 0.05 s),
   not certified below the periodic limit (θ = 13, τ_M = 0.17 s: the LMIs fail, then the
   retry with a full Lyapunov matrix) and beyond it (θ = 13, τ_M = 0.25 s: the screen, no
   LMI) — and :func:`synth.sweep.evaluate_gains` (the periodic limit of one triple); medians of
   ``--repeat`` calls.
2. **The sweep**, a whole process: ``synth sweep --theta 5:40:20 --tau-M 0.02:0.3:20 --jobs 2
   --out DIR`` (certificates, periodic limits, the map).  Target: <= 10 min on this 2-core
   machine.  Printed: the wall time, the target, and the number of certified points.

Run: python benchmarks/bench_sweep.py [--jobs 2] [--repeat 3] [--no-screen] [--keep DIR]
"""

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The target of issue 15 (seconds) and the benchmark's grid.
TARGET = 600.0
GRID = ["--theta", "5:40:20", "--tau-M", "0.02:0.3:20"]


def _command():
    exe = shutil.which("synth")
    return [exe] if exe else [sys.executable, "-m", "synth.cli"]


def point_costs(repeat):
    """Median seconds of one point task of each kind, and of one triple task."""
    from synth.examples import load_example
    from synth.sweep import evaluate_gains, evaluate_point

    net = load_example("thesis-fig-2.3")
    gains_context = {"network": net, "tau_m": 0.01, "method": "auto", "max_tau": False,
                     "attack": False, "start": 0.02}
    params = {"gains": 0, "theta": 13.0, "lambda": 1.2, "cbar": 1.0}
    evaluate_gains(gains_context, params)   # imports and first solver call: not timed
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        row = evaluate_gains(gains_context, params)
        times.append(time.perf_counter() - start)
    out = {"triple (periodic limit)": (statistics.median(times), row["periodic_limit"])}
    context = {"network": net, "tau_m": 0.01, "method": "auto", "screen": True, "runs": 0,
               "seed": 0, "gains": {0: row}}
    for label, tau in (("certified", 0.05), ("not certified, below the limit", 0.17),
                       ("beyond the periodic limit (screen)", 0.25)):
        times = []
        for _ in range(repeat):
            start = time.perf_counter()
            point = evaluate_point(context, {**params, "point": 0, "tau_M": tau})
            times.append(time.perf_counter() - start)
        out[f"point: {label}"] = (statistics.median(times), point["certified"])
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-screen", action="store_true")
    parser.add_argument("--keep", metavar="DIR", default=None,
                        help="write the sweep there (new or empty) and keep it")
    args = parser.parse_args()
    for label, (seconds, value) in point_costs(args.repeat).items():
        print(f"{label:<40} {seconds:8.3f} s   ({value})")
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    out = folder if args.keep else folder / "sweep"
    argv = _command() + ["sweep", *GRID, "--jobs", str(args.jobs), "--out", str(out), "--json",
                         "--quiet"] + (["--no-screen"] if args.no_screen else [])
    start = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - start
    if proc.returncode not in (0, 3):
        raise SystemExit(f"synth sweep: exit {proc.returncode}: {proc.stderr[-500:]}")
    data = json.loads(proc.stdout)
    print(f"synth sweep {' '.join(GRID)} --jobs {args.jobs}"
          + (" --no-screen" if args.no_screen else ""))
    print(f"  {data['points']} points in {seconds:.1f} s ({seconds / data['points']:.3f} s per "
          f"point), target <= {TARGET:.0f} s: {'met' if seconds <= TARGET else 'NOT met'}")
    print(f"  certified points: {data['certified']}; screened (tau_M >= periodic limit, no "
          f"LMI): {data['screened']}")
    if args.keep:
        print(f"  map: {out / 'stability-map.png'}")
    else:
        shutil.rmtree(folder)


if __name__ == "__main__":
    main()
