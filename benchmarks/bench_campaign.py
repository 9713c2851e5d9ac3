"""Validation campaigns on Dask against a plain process pool (issue 15 targets).

Every figure is a whole process, ``sim-validate validate`` on the default example at
(13, 1.2, 1), τ_M = 0.1 s, τ_m = 0.01 s, 20 s runs, without the certificate and the Theorem 24
region (``--no-certificate --no-bound``: only the runs are timed), measured in the same call:

1. **Overhead**: 1000 runs on a local cluster of 2 workers against the peer — the same
   command with its engine replaced by a ``multiprocessing`` pool of 2 processes (``fork``,
   ``imap_unordered``, chunks of 8), what ``validate`` used before the campaign layer.
   Target: Dask ≤ 1.10 × the pool.  The bare runs on such a pool, without the command
   (imports, arguments, report), are printed as a second reference.
2. **Speed-up** from 1 worker (in-process: ``--jobs 1``) to 2 on the same 1000 runs.  Target
   ≥ 1.7×.
3. **10 000 runs** on 2 workers, rows streamed to a folder, with the parent's peak resident
   memory (``ru_maxrss``: the parent holds rows, never trajectories).  Target ≤ 8 min.

The three commands of 1 and 2 run in turn, ``--repeat`` rounds; the ratios are taken within
each round and their medians printed.

Run: python benchmarks/bench_campaign.py [--runs 1000] [--big 10000] [--repeat 3]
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

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["validate", "thesis-fig-2.3", "--theta", "13", "--lambda", "1.2", "--cbar", "1",
        "--tau-M", "0.1", "--tau-m", "0.01", "--no-certificate", "--no-bound", "--json"]

#: The peer: the same ``sim-validate validate`` command, its campaign engine replaced by a
#: ``multiprocessing`` pool of forked processes (what ``validate`` used before the campaign
#: layer), so that the ratio is the engine's overhead, everything else (imports, arguments,
#: report) being equal.  Run as a script in its own process (the figures are whole processes).
POOL_ENGINE = """
import multiprocessing, sys
import synth.campaign

class PoolEngine:
    def __init__(self, jobs=1, scheduler=None, preload=()):
        self.jobs, self.dask = jobs, None
    def __enter__(self):
        return self
    def __exit__(self, *exc):
        pass
    def run(self, name, function, context, tasks):
        global TASK
        TASK = (function, context)
        with multiprocessing.get_context("fork").Pool(self.jobs) as pool:
            yield from pool.imap_unordered(one, list(tasks), chunksize=8)

def one(task):
    return task[0], TASK[0](TASK[1], task[1])

if __name__ == "__main__":
    synth.campaign.Engine = PoolEngine
    from sim_validate.cli import main
    sys.exit(main(sys.argv[1:]))
"""

#: A second reference: the bare runs on such a pool, without the command around them.
POOL = """
import multiprocessing, sys, time
from synth.examples import load_example
from sim_validate.model import Gains
from sim_validate.signals import LeaderInput
import numpy as np
import sim_validate.validate as v

def one(k):
    return v.run_one(TEMPLATE, {"run": k})

net = load_example("thesis-fig-2.3")
TEMPLATE = {"network": net, "gains": Gains(13, 1.2, 1.0), "tau_m": 0.01, "tau_M": 0.1,
            "duration": 20.0, "output_dt": 0.05, "seed": 0, "m": 1, "r0": np.zeros(1),
            "v0": np.zeros(1), "leader_input": LeaderInput.zero(), "tolerance": 1e-3,
            "bound": None, "cascade_depth": 1}
if __name__ == "__main__":
    runs = int(sys.argv[1])
    with multiprocessing.get_context("fork").Pool(2) as pool:
        rows = list(pool.imap_unordered(one, range(runs), chunksize=8))
    print(sum(r["passed"] for r in rows))
"""


def _command():
    exe = shutil.which("sim-validate")
    return [exe] if exe else [sys.executable, "-m", "sim_validate.cli"]


def _timed(argv):
    """Wall seconds of one run of ``argv`` (a whole process) and its stdout."""
    start = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - start
    if proc.returncode not in (0, 3):
        raise SystemExit(f"{' '.join(argv[:4])}...: exit {proc.returncode}: "
                         f"{proc.stderr[-500:]}")
    return seconds, proc.stdout


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--big", type=int, default=10000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    cmd = _command()
    with tempfile.TemporaryDirectory() as tmp:
        pool_script, engine_script = Path(tmp) / "pool.py", Path(tmp) / "pool_engine.py"
        pool_script.write_text(POOL)
        engine_script.write_text(POOL_ENGINE)
        runs = ["--runs", str(args.runs)]
        # the commands in turn, ``repeat`` rounds: each ratio is taken within a round and its
        # median quoted, so that a drift of the machine's speed cancels
        rounds = []
        for _ in range(args.repeat):
            peer, out_peer = _timed([sys.executable, str(engine_script), *ARGS, *runs,
                                     "--jobs", "2"])
            bare = _timed([sys.executable, str(pool_script), str(args.runs)])[0]
            dask2, out2 = _timed([*cmd, *ARGS, *runs, "--jobs", "2"])
            one, out1 = _timed([*cmd, *ARGS, *runs, "--jobs", "1"])
            same = json.loads(out1) == json.loads(out2) == json.loads(out_peer)
            rounds.append((peer, bare, dask2, one, same))
        peer, bare, dask2, one, same = zip(*rounds)
        median = statistics.median
        print(f"{args.runs} runs, medians of {args.repeat} rounds: validate on a process pool "
              f"of 2: {median(peer):.1f} s; on Dask, 2 workers: {median(dask2):.1f} s (ratio "
              f"{median(d / p for d, p in zip(dask2, peer)):.3f}, target <= 1.10); the bare "
              f"runs on a pool of 2: {median(bare):.1f} s (Dask / bare "
              f"{median(d / b for d, b in zip(dask2, bare)):.3f}); in-process (--jobs 1): "
              f"{median(one):.1f} s (speed-up 1 -> 2 workers "
              f"{median(o / d for o, d in zip(one, dask2)):.2f}x, target >= 1.7); same "
              f"report on the three engines: {all(same)}")
        if args.big:
            folder = Path(tmp) / "big"
            probe = ("import resource, subprocess, sys, time; s = time.perf_counter(); "
                     "p = subprocess.run(sys.argv[1:], capture_output=True); "
                     "print(time.perf_counter() - s, "
                     "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, p.returncode)")
            proc = subprocess.run([sys.executable, "-c", probe, *cmd, *ARGS, "--runs",
                                   str(args.big), "--jobs", "2", "--out", str(folder)],
                                  capture_output=True, text=True, check=True)
            seconds, rss_kb, status = proc.stdout.split()
            rows = sum(1 for _ in open(folder / "results.csv")) - 1
            print(f"{args.big} runs, 2 workers, streamed to disk: {float(seconds):.0f} s "
                  f"(target <= 480 s), {rows} rows, exit {status}; largest process "
                  f"{int(rss_kb) / 1024:.0f} MB resident")


if __name__ == "__main__":
    main()
