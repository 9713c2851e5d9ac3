"""Many seeded runs of one configuration: convergence statistics (``sim-validate validate``).

Run ``k`` (``k = 0..runs-1``) uses the sampling seed ``seed + k`` (a random schedule, every link
independent and uniform in (τ_m, τ_M)) and the initial-state seed ``seed + 1_000_003 + k``
(positions uniform in [-10, 10], velocities in [-1, 1], observers at zero), so a failing run is
reproduced by ``sim-validate run`` with the same seeds and the statistics do not depend on the
number of worker processes.

A run *passes* when it does not diverge and its final total tracking error ``Σ ||e_i||`` is at
most ``tolerance`` times its maximum (default 1e-3).  With a leader input the error does not
vanish (practical consensus); use ``tolerance`` accordingly.  When the gains are inside the
region Theorem 24 certifies, the bound (2.23) is checked on every run as well.
"""

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from .model import Gains
from .scenario import Scenario, random_initial_state
from .signals import LeaderInput
from .simulate import simulate

__all__ = ["ValidationReport", "validate", "run_seeds", "INITIAL_SEED_OFFSET"]

#: Offset between the sampling seed and the initial-state seed of a run.
INITIAL_SEED_OFFSET = 1_000_003

_TEMPLATE = None


@dataclass
class ValidationReport:
    """Statistics of :func:`validate`.

    Attributes
    ----------
    runs, passed : int
    worst_final_error : float
        Largest final ``Σ ||e_i||`` over the runs.
    worst_decay_rate : float
        Smallest estimated decay rate over the runs.
    failures : list of dict
        ``{"run", "sampling_seed", "initial_seed", "final_error", "diverged_at"}`` per failure.
    bound : dict or None
        Worst ratio observed/claimed of (2.23) when the gains are certified, else None.
    per_run : list of dict
    seconds : float
    """

    runs: int
    passed: int
    worst_final_error: float
    worst_decay_rate: float
    median_decay_rate: float
    failures: list
    bound: dict | None
    per_run: list = field(repr=False, default_factory=list)
    seconds: float = 0.0
    jobs: int = 1

    def as_dict(self):
        return {"runs": self.runs, "passed": self.passed, "failed": self.runs - self.passed,
                "worst_final_error": self.worst_final_error,
                "worst_decay_rate": self.worst_decay_rate,
                "median_decay_rate": self.median_decay_rate, "failures": self.failures,
                "bound_2_23": self.bound, "seconds": self.seconds, "jobs": self.jobs}


def run_seeds(seed, k):
    """``(sampling_seed, initial_seed)`` of run ``k``."""
    return seed + k, seed + INITIAL_SEED_OFFSET + k


def _init_worker(template):
    global _TEMPLATE
    _TEMPLATE = template


def _one(k):
    t = _TEMPLATE
    sampling_seed, initial_seed = run_seeds(t["seed"], k)
    N, m = t["network"].N, t["m"]
    r, v = random_initial_state(N, m, initial_seed)
    sc = Scenario([t["network"]], t["gains"], t["tau_m"], t["tau_M"], t["duration"],
                  t["output_dt"], t["r0"], t["v0"], t["leader_input"], r, v, seed=sampling_seed)
    res = simulate(sc)
    total = res.total_tracking_error()
    final = float(total[-1]) if total.size else math.nan
    peak = float(np.nanmax(total)) if total.size else math.nan
    ok = (not res.diverged) and np.isfinite(final) and final <= t["tolerance"] * peak
    out = {"run": k, "sampling_seed": sampling_seed, "initial_seed": initial_seed,
           "final_error": final, "max_error": peak, "decay_rate": res.decay_rate(),
           "diverged_at": res.diverged_at, "passed": bool(ok)}
    if t["bound"] is not None and not res.diverged:
        from .lyapunov import bound_2_23

        out["bound_ratio"] = bound_2_23(res, t["bound"]).worst_ratio
    return out


def _progress(done, total, start, stream):
    width = 30
    filled = int(width * done / total)
    rate = done / max(time.perf_counter() - start, 1e-9)
    eta = (total - done) / rate if rate > 0 else 0.0
    stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs, "
                 f"ETA {eta:5.1f} s")
    stream.flush()


def validate(network, gains, tau_M, tau_m=0.0, runs=100, duration=20.0, output_dt=0.05, seed=0,
             leader_v0=0.0, leader_input=None, tolerance=1e-3, jobs=None, progress=None,
             bound=None):
    """Simulate ``runs`` seeded runs and collect convergence statistics.

    Parameters
    ----------
    network : Network
    gains : Gains
    tau_M, tau_m : float
    runs : int
    duration, output_dt : float
    seed : int
    leader_v0 : float or array_like
        Leader velocity (the leader starts at the origin).
    leader_input : LeaderInput, optional
        Default: zero.
    tolerance : float
        Pass when ``final error <= tolerance * max error``.
    jobs : int, optional
        Worker processes (default: the number of CPUs; 1 runs in this process).
    progress : file-like or None
        Where to draw a progress bar (default: stderr when it is a terminal).
    bound : dict, optional
        :func:`sim_validate.lyapunov.bound_constants` of a Theorem 24 certificate; when given
        and ``bound["applies"]``, (2.23) is checked on every run.
    """
    if not isinstance(gains, Gains):
        raise TypeError("gains must be a Gains instance")
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    leader_input = leader_input or LeaderInput.zero()
    v0 = np.atleast_1d(np.asarray(leader_v0, dtype=float))
    m = v0.size
    template = {"network": network, "gains": gains, "tau_m": tau_m, "tau_M": tau_M,
                "duration": duration, "output_dt": output_dt, "seed": seed, "m": m,
                "r0": np.zeros(m), "v0": v0, "leader_input": leader_input,
                "tolerance": tolerance, "bound": bound if bound and bound["applies"] else None}
    # validate the configuration once, in this process (clear errors before forking)
    Scenario([network], gains, tau_m, tau_M, duration, output_dt, np.zeros(m), v0, leader_input,
             np.zeros((network.N, m)), np.zeros((network.N, m)))
    jobs = jobs or os.cpu_count() or 1
    if progress is None and sys.stderr.isatty():
        progress = sys.stderr
    start = time.perf_counter()
    results = []
    if jobs == 1:
        _init_worker(template)
        for k in range(runs):
            results.append(_one(k))
            if progress:
                _progress(k + 1, runs, start, progress)
    else:
        with ProcessPoolExecutor(max_workers=jobs, initializer=_init_worker,
                                 initargs=(template,)) as pool:
            chunk = max(1, min(50, runs // (4 * jobs)))
            for out in pool.map(_one, range(runs), chunksize=chunk):
                results.append(out)
                if progress:
                    _progress(len(results), runs, start, progress)
    if progress:
        progress.write("\n")
    seconds = time.perf_counter() - start
    results.sort(key=lambda r: r["run"])
    passed = sum(r["passed"] for r in results)
    finals = [r["final_error"] for r in results]
    rates = [r["decay_rate"] for r in results if np.isfinite(r["decay_rate"])]
    failures = [{k: r[k] for k in ("run", "sampling_seed", "initial_seed", "final_error",
                                   "diverged_at")} for r in results if not r["passed"]]
    bound_info = None
    if template["bound"] is not None:
        ratios = [r["bound_ratio"] for r in results if "bound_ratio" in r]
        bound_info = {"applies": True, "worst_ratio": max(ratios) if ratios else None,
                      "violations": sum(x > 1 for x in ratios)}
    return ValidationReport(runs, passed, float(np.nanmax(finals)),
                            float(min(rates)) if rates else math.nan,
                            float(np.median(rates)) if rates else math.nan, failures, bound_info,
                            results, seconds, jobs)
