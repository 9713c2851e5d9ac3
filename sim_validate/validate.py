"""Many seeded runs of one configuration: convergence statistics (``sim-validate validate``).

Run ``k`` (``k = 0..runs-1``) uses the sampling seed ``seed + k`` (a random schedule, every link
independent and uniform in (τ_m, τ_M)) and the initial-state seed ``seed + 1_000_003 + k``
(positions uniform in [-10, 10], velocities in [-1, 1], observers at zero), so a failing run is
reproduced by ``sim-validate run`` with the same seeds and the statistics do not depend on the
number of worker processes (the results are sorted by run index; no timing enters them).

A run *passes* when it does not diverge and its final total tracking error ``Σ ||e_i||`` is at
most ``tolerance`` times its maximum (default 1e-3).  With a leader input the error does not
vanish (practical consensus); use ``tolerance`` accordingly.

Two different certificates can be compared with the runs, and they answer different questions:

* :func:`certificate_summary` — the toolkit's certificate engine
  (:func:`synth.certify.network.certify_network`: sampled-data LMIs, every solution re-verified in
  numpy).  When it certifies, every schedule with intervals in (τ_m, τ_M] gives
  ``||ξ(t)|| <= c e^{-α t} ||ξ(0)||`` with the certified decay rate α; :func:`decay_consistent`
  compares α with the worst decay rate the runs measure.
* :func:`theorem24_region` — whether the gains lie inside the region (2.20)–(2.22) of
  Theorem 24 with this graph's constants.  Only there does Theorem 24 claim the bound (2.23),
  which :func:`validate` then checks on every run.  The region is far more conservative than
  the engine: gains the engine certifies are usually outside it.

The runs are the tasks of a campaign (:mod:`synth.campaign`): in this process for
``jobs=1`` (no cluster), else on a Dask ``LocalCluster`` of ``jobs`` worker processes on the
loopback interface that the call starts and stops, or on an existing cluster (``scheduler``).
With ``directory`` the rows stream to disk as the runs finish (``rows.csv``; ``results.csv``
sorted by run at the end) and ``resume`` continues an interrupted validation.  Whatever ends
the call — ``KeyboardInterrupt`` and :class:`synth.cliutil.Terminated` included — the cluster
it started is closed first, and Dask's worker processes exit when their parent dies.
"""

import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from synth.campaign import Campaign, Column, Engine, run_campaign
from synth.exceptions import InputError
from synth.graph import Network
from synth.progress import Progress

from .model import Gains
from .result import estimate_envelope_rate
from .scenario import Scenario, random_initial_state
from .signals import LeaderInput
from .simulate import simulate

__all__ = ["ValidationReport", "validate", "run_seeds", "INITIAL_SEED_OFFSET",
           "certificate_summary", "theorem24_region", "decay_consistent", "DECAY_RTOL",
           "CERTIFICATE_ENGINE", "adapted_run", "RATE_TIME_CONSTANTS", "MAX_ADAPTED_DURATION"]

#: Offset between the sampling seed and the initial-state seed of a run.
INITIAL_SEED_OFFSET = 1_000_003

#: Relative tolerance of :func:`decay_consistent` (measured worst rate >= (1 - DECAY_RTOL) x
#: certified rate).  The measured rate of a run is the least-squares slope of
#: ``log Σ ||e_i||`` over a finite window (:func:`sim_validate.result.estimate_decay_rate`),
#: not the asymptotic rate the certificate bounds, and two effects move it:
#:
#: * faster modes still present when the window opens (at 1/e of the peak) raise it.  Where
#:   the exact rate is known — thesis-fig-2.3, synchronous periodic sampling, exact rate
#:   ``-log ρ(Φ(h))/h`` — 30 runs each of 20 s gave +5 … +32 % for (13, 1.2, 1) (exact 0.615
#:   1/s; h = 0.02, 0.05, 0.1 s) and +16 … +49 % for (8, 0.8, 1) (exact 0.406 1/s), half that
#:   over 40 s; never below the exact rate;
#: * a polynomial factor ``t^k e^{-αt}`` (repeated eigenvalues: the chains of a directed
#:   acyclic graph) and the ripple between sampling instants lower it: a deviation δ of the
#:   log-error from a straight line moves a least-squares slope over a window of length T by
#:   up to ``3δ/T`` (uniform grid), e.g. 0.1 1/s for δ = 0.5 over the ~15 s window of a
#:   default 20 s run — 16 % of the certified 0.613 1/s of (13, 1.2, 1).
#:
#: 20 % allows for the second effect on runs of the default length.  The first effect favours
#: the check, so "consistent" is weak evidence and "inconsistent" (a worst measured rate more
#: than 20 % below the certified one) strong evidence against the certificate.
#:
#: For a block-triangular certificate of cascade depth ``d`` (:class:`synth.certify.network.
#: NetworkCertificate`) the claim itself carries a factor ``(1 + t)^{d-1}``: blocks with equal
#: rates along a chain.  On Figure 2.3 (d = 7) it lowers the slope of a 12 s run from the
#: certified 1.16 1/s to 0.73 1/s for the tuned gains of ``synth gains``.  The comparison is
#: therefore made on ``Σ ||e_i|| / (1 + t)^{d-1}`` (``adjusted_rate``): the same test for
#: ``sim-validate validate`` and the design card of ``synth gains``.  Its rate is that of the
#: upper envelope (:func:`sim_validate.result.estimate_envelope_rate`), which the certificate
#: bounds as well and which does not dip with a lightly damped slow mode; on a monotone error
#: (Figure 2.3) it is the plain slope.
DECAY_RTOL = 0.2

#: Time constants ``1/α`` of a certified rate that a run judging it lasts at least
#: (:func:`adapted_run`): the slope is fitted from ``1/e`` of the peak on
#: (:func:`sim_validate.result.estimate_decay_rate`), so five leave four for the fit.
RATE_TIME_CONSTANTS = 5.0
#: Longest run (s) :func:`adapted_run` asks for: a certified rate slower than
#: ``RATE_TIME_CONSTANTS / MAX_ADAPTED_DURATION`` (0.0083 1/s) is judged over fewer time
#: constants (simulation cost grows with the run's length).
MAX_ADAPTED_DURATION = 600.0


def adapted_run(rate: float | None, duration: float, tolerance: float = 1e-3,
                cascade_depth: int = 1) -> tuple[float, float]:
    """``(duration, tolerance)`` of runs that judge a certified decay rate ``α = rate``.

    A fixed fall (final error at most ``tolerance`` of the peak) within a fixed run is a claim
    the certificate does not make when α is slow: a run of ``T`` seconds at the certified rate
    falls by ``e^{-αT}`` only.  So the run is lengthened to ``RATE_TIME_CONSTANTS / α``
    seconds when it is shorter (at most :data:`MAX_ADAPTED_DURATION`), and the fall asked of it
    is the one the certified rate, less the rate check's tolerance, implies over the run:
    ``max(tolerance, min(1, (1 + T)^{d-1} e^{-(1 - DECAY_RTOL) α T}))`` for a cascade of depth
    ``d`` (its claim carries the transient ``(1 + t)^{d-1}``; where that exceeds 1 no fall is
    asked, and the slope alone judges the rate).  Where the certified rate brings the error
    down by more than ``1/tolerance`` within ``duration`` (every fast rate), both are returned
    unchanged; a rate the runs contradict still fails, by the fall or by the slope
    (:func:`decay_consistent`).  Without a positive rate nothing is changed.
    """
    if rate is None or not math.isfinite(rate) or rate <= 0:
        return duration, tolerance
    needed = min(math.ceil(RATE_TIME_CONSTANTS / rate), MAX_ADAPTED_DURATION)
    duration = max(float(duration), float(needed))
    log_fall = (cascade_depth - 1) * math.log1p(duration) - (1.0 - DECAY_RTOL) * rate * duration
    return duration, max(tolerance, math.exp(min(0.0, log_fall)))


#: What :func:`certificate_summary` reports as the engine.
CERTIFICATE_ENGINE = "sampled-data LMI"

#: The columns of a validation's table (one row per run).
COLUMNS = (Column("run", "int"), Column("sampling_seed", "int"), Column("initial_seed", "int"),
           Column("final_error"), Column("max_error"), Column("decay_rate"),
           Column("adjusted_rate"), Column("diverged_at"), Column("passed", "bool"),
           Column("bound_ratio"), Column("bound_violated", "bool"))


@dataclass
class ValidationReport:
    """Statistics of :func:`validate`.

    Attributes
    ----------
    runs, passed : int
    worst_final_error : float or None
        Largest final ``Σ ||e_i||`` over the runs (None when no run has a finite one).
    worst_decay_rate, median_decay_rate : float or None
        Smallest and median estimated decay rate over the runs with a finite estimate; None
        when no run has one (see :attr:`decay_rate_note`).
    failures : list of dict
        ``{"run", "sampling_seed", "initial_seed", "final_error", "diverged_at"}`` per failure.
    bound : dict or None
        Worst ratio observed/claimed of (2.23) when the gains are inside Theorem 24's region,
        else None.
    per_run : list of dict
    seconds : float
        Wall-clock time of the runs (not part of :meth:`as_dict`: the result of a seeded
        validation is reproducible byte for byte).
    jobs : int
        Processes used (not part of :meth:`as_dict` either: the results do not depend on it).
    decay_rate_note : str or None
        Why the decay rates are None, or how many runs had no estimate.
    worst_adjusted_rate : float or None
        Smallest decay rate of ``Σ ||e_i|| / (1 + t)^{d-1}`` (``d`` the ``cascade_depth``
        given to :func:`validate`; the plain rate for ``d = 1``), the rate compared with a
        certified one (see :data:`DECAY_RTOL`).
    """

    runs: int
    passed: int
    worst_final_error: float | None
    worst_decay_rate: float | None
    median_decay_rate: float | None
    failures: list[dict[str, Any]]
    bound: dict[str, Any] | None
    per_run: list[dict[str, Any]] = field(repr=False, default_factory=list)
    seconds: float = 0.0
    jobs: int = 1
    decay_rate_note: str | None = None
    worst_adjusted_rate: float | None = None

    def as_dict(self) -> dict[str, Any]:
        """The JSON form: deterministic for a seeded validation (no timing, no job count)."""
        d: dict[str, Any] = {
            "runs": self.runs, "passed": self.passed, "failed": self.runs - self.passed,
            "worst_final_error": self.worst_final_error,
            "worst_decay_rate": self.worst_decay_rate,
            "median_decay_rate": self.median_decay_rate,
            "worst_adjusted_rate": self.worst_adjusted_rate, "failures": self.failures,
            "bound_2_23": self.bound}
        if self.decay_rate_note is not None:
            d["decay_rate_note"] = self.decay_rate_note
        return d


def run_seeds(seed: int, k: int) -> tuple[int, int]:
    """``(sampling_seed, initial_seed)`` of run ``k``."""
    return seed + k, seed + INITIAL_SEED_OFFSET + k


def run_one(template, params):
    """One seeded run of a validation (the task of its campaign): a row of :data:`COLUMNS`.
    """
    t = template
    k = params["run"]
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
    degree = t.get("cascade_depth", 1) - 1
    adjusted = estimate_envelope_rate(res.t, total / (1.0 + res.t) ** degree)
    out = {"run": k, "sampling_seed": sampling_seed, "initial_seed": initial_seed,
           "final_error": final, "max_error": peak, "decay_rate": res.decay_rate(),
           "adjusted_rate": adjusted, "diverged_at": res.diverged_at, "passed": bool(ok)}
    if t["bound"] is not None and not res.diverged:
        from .lyapunov import bound_2_23

        ratio = bound_2_23(res, t["bound"]).worst_ratio
        out["bound_ratio"] = ratio
        out["bound_violated"] = not ratio <= 1
    return out


def validation_campaign(template, runs):
    """The :class:`synth.campaign.Campaign` of a validation: its columns and the parameters
    every row depends on (a resume folder must hold the same)."""
    t = template
    parameters = {"graph": t["network"].name, "edges": [list(e) for e in t["network"].edges],
                  "pinning": [float(b) for b in t["network"].pinning],
                  "gains": t["gains"].as_dict(), "tau_m": t["tau_m"], "tau_M": t["tau_M"],
                  "duration": t["duration"], "output_dt": t["output_dt"], "seed": t["seed"],
                  "v0": [float(x) for x in t["v0"]], "leader_input": t["leader_input"].describe(),
                  "tolerance": t["tolerance"], "bound": t["bound"] is not None,
                  "cascade_depth": t["cascade_depth"], "runs": runs}
    return Campaign("sim-validate validate", "run", COLUMNS, parameters, passed="passed")


def validate(network: Network, gains: Gains, tau_M: float, tau_m: float = 0.0, runs: int = 100,
             duration: float = 20.0, output_dt: float = 0.05, seed: int = 0,
             leader_v0: float | ArrayLike = 0.0, leader_input: LeaderInput | None = None,
             tolerance: float = 1e-3, jobs: int | None = None,
             progress: Progress | None = None, bound: dict[str, Any] | None = None,
             cascade_depth: int = 1, scheduler: str | None = None,
             directory: str | os.PathLike | None = None, resume: bool = False,
             engine: Engine | None = None) -> ValidationReport:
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
        Worker processes of the local Dask cluster (default: the number of CPUs, at most
        ``runs``; 1 runs in this process and starts no cluster).  The results do not depend
        on it.
    scheduler : str, optional
        Address of an existing Dask scheduler to run on instead (default
        ``$DASK_SCHEDULER_ADDRESS`` when set).
    directory : path, optional
        Stream the rows there (:mod:`synth.campaign`).
    resume : bool
        Continue the validation in ``directory`` (its runs on disk are not simulated again).
    engine : synth.campaign.Engine, optional
        An open engine to run on (``jobs`` and ``scheduler`` are then not used).
    progress : synth.progress.Progress or None
        Advanced by one per finished run (None or False: no progress line).
    bound : dict, optional
        :func:`sim_validate.lyapunov.bound_constants` of a Theorem 24 result; when given
        and ``bound["applies"]``, (2.23) is checked on every run.

    Returns
    -------
    ValidationReport

    """
    if not isinstance(gains, Gains):
        raise TypeError("gains must be a Gains instance")
    if runs < 1:
        raise InputError(f"runs must be >= 1, got {runs}")
    leader_input = leader_input or LeaderInput.zero()
    v0 = np.atleast_1d(np.asarray(leader_v0, dtype=float))
    m = v0.size
    template = {"network": network, "gains": gains, "tau_m": tau_m, "tau_M": tau_M,
                "duration": duration, "output_dt": output_dt, "seed": seed, "m": m,
                "r0": np.zeros(m), "v0": v0, "leader_input": leader_input,
                "tolerance": tolerance, "bound": bound if bound and bound["applies"] else None,
                "cascade_depth": int(cascade_depth)}
    # validate the configuration once, in this process (clear errors before any task runs)
    Scenario([network], gains, tau_m, tau_M, duration, output_dt, np.zeros(m), v0, leader_input,
             np.zeros((network.N, m)), np.zeros((network.N, m)))
    jobs = min(jobs or os.cpu_count() or 1, runs)
    start = time.perf_counter()
    rows = run_campaign(validation_campaign(template, runs), run_one, template,
                        [(k, {"run": k}) for k in range(runs)], jobs=jobs, scheduler=scheduler,
                        directory=directory, resume=resume, progress=progress, engine=engine)
    seconds = time.perf_counter() - start
    results = list(rows.values())
    passed = sum(r["passed"] for r in results)
    finals = [r["final_error"] for r in results if _finite(r["final_error"]) is not None]
    # None or NaN: no estimate (sim_validate.result.estimate_decay_rate)
    rates = [r["decay_rate"] for r in results if _finite(r["decay_rate"]) is not None]
    failures = [{"run": r["run"], "sampling_seed": r["sampling_seed"],
                 "initial_seed": r["initial_seed"], "final_error": _finite(r["final_error"]),
                 "diverged_at": r["diverged_at"]} for r in results if not r["passed"]]
    bound_info = None
    if template["bound"] is not None:
        finite_ratios = [r["bound_ratio"] for r in results if r["bound_ratio"] is not None]
        bound_info = {"applies": True,
                      "worst_ratio": max(finite_ratios) if finite_ratios else None,
                      "violations": sum(bool(r["bound_violated"]) for r in results)}
    note = None
    if not rates:
        note = ("no run has a decay-rate estimate (fewer than three output instants in the "
                "estimation window: a longer duration or a finer output step gives one)")
    elif len(rates) < len(results):
        note = (f"{len(results) - len(rates)} of {len(results)} runs have no decay-rate "
                "estimate (fewer than three output instants in the estimation window); the "
                "statistics are over the others")
    adjusted = [_finite(r["adjusted_rate"]) for r in results]
    worst_adjusted = min(adjusted) if adjusted and None not in adjusted else None
    return ValidationReport(runs, passed, float(max(finals)) if finals else None,
                            float(min(rates)) if rates else None,
                            float(np.median(rates)) if rates else None, failures, bound_info,
                            results, seconds, jobs, note, worst_adjusted)


def _finite(x):
    """``x`` as a float, or None when it is NaN or infinite (JSON has neither)."""
    return float(x) if x is not None and math.isfinite(x) else None


def certificate_summary(network: Network, gains: Gains, tau_M: float, tau_m: float = 0.0,
                        method: str = "wirtinger", decay: bool = True) -> dict[str, Any]:
    """The certificate engine's verdict on ``gains``
    (:func:`synth.certify.network.certify_network`).

    Parameters
    ----------
    network : Network
    gains : Gains
    tau_M, tau_m : float
    method : {"jensen", "wirtinger", "looped"}
    decay : bool
        Also bisect for the largest certified decay rate (a few more LMI solves; about 1 s on
        thesis-fig-2.3).

    Returns
    -------
    dict
        ``engine``, ``method``, ``certified`` (the engine's verdict, re-verified in numpy),
        ``status``, ``margin``, ``decay_rate`` (α of ``||ξ(t)|| <= c e^{-αt} ||ξ(0)||`` for
        every schedule with intervals in (τ_m, τ_M]; None when not certified or not asked),
        ``blocks`` and ``claim`` (the statement in words).  No timing, so the summary of a
        given input is reproducible.
    """
    from synth.certify.network import certify_network

    cert = certify_network(network, float(gains.theta), float(gains.lam), float(gains.cbar),
                           tau_M, tau_m, method=method, decay=decay)
    claim = (f"exponential stability of the consensus loop for every schedule with intervals "
             f"in ({tau_m:g}, {tau_M:g}] s")
    if cert.certified and cert.decay_rate is not None:
        poly = "" if cert.cascade_depth == 1 else f" (1 + t)^{cert.cascade_depth - 1}"
        claim += f", ||xi(t)|| <= c{poly} exp(-{cert.decay_rate:.4g} t) ||xi(0)||"
    return {"engine": CERTIFICATE_ENGINE, "function": "synth.certify.network.certify_network",
            "method": cert.method, "certified": bool(cert.certified), "status": cert.status,
            "margin": _finite(cert.margin) if cert.margin is not None else None,
            "decay_rate": (_finite(cert.decay_rate) if cert.certified
                           and cert.decay_rate is not None else None),
            "blocks": len(cert.components), "cascade_depth": int(cert.cascade_depth),
            "claim": claim if cert.certified else None}


def theorem24_region(
    network: Network, gains: Gains, tau_M: float, tau_m: float = 0.0, dimension: int = 1,
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Whether ``gains`` lie inside the region (2.20)–(2.22) of Theorem 24 for ``network``.

    Returns
    -------
    region : dict
        ``inside`` (bool), ``conditions`` (the checks in words), the bounds ``theta_max``,
        ``lambda_max``, ``cbar_min`` of the recommended c̄ (``cbar``: ε* and θ_max depend on
        c̄; ``inside`` is evaluated at the given c̄), ``decay_rate`` λ/8 of (2.23) when inside;
        or ``{"inside": False, "reason": ...}`` when Theorem 24 does not apply to the graph.
    bound : dict or None
        :func:`sim_validate.lyapunov.bound_constants` for :func:`validate` (checking (2.23)
        on every run) when inside, else None.
    """
    from synth.exceptions import CertificateError
    from synth.theorem24 import theorem24

    from .lyapunov import bound_constants

    conditions = ("(2.22) cbar >= cbar_min, (2.20) 0 < theta < theta_max(cbar), (2.21) "
                  "0 < lambda < epsilon*(cbar) theta, with the constants of this graph")
    try:
        thm = theorem24(network, tau_M, tau_m=tau_m, dimension=dimension)
    except CertificateError as exc:
        return {"inside": False, "conditions": conditions, "reason": str(exc)}, None
    bound = bound_constants(thm, gains)
    region = {"inside": bound["applies"], "conditions": conditions,
              "theta_max": _finite(thm.values["theta_max"]),
              "lambda_max": _finite(thm.values["lambda_max"]),
              "cbar_min": _finite(thm.values["cbar_min"]),
              "cbar": _finite(thm.gains["cbar"]), "formulas": thm.formulas}
    if bound["applies"]:
        region["decay_rate"] = float(gains.lam) / 8.0  # the rate lambda/8 of (2.23)
    return region, (bound if bound["applies"] else None)


def decay_consistent(certified_rate: float | None, measured_worst: float | None,
                     rtol: float = DECAY_RTOL) -> bool | None:
    """Whether a measured worst decay rate is consistent with a certified one.

    ``measured_worst >= (1 - rtol) * certified_rate`` (see :data:`DECAY_RTOL` for the
    tolerance); None when either is unknown (no certified rate, no finite estimate).
    """
    if certified_rate is None or measured_worst is None:
        return None
    return bool(measured_worst >= (1.0 - rtol) * certified_rate)
