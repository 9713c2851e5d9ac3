"""The simulation check of ``synth gains``'s design card (the ``simulation`` validator).

:mod:`synth.design` finds this function through the entry-point group ``synth.validators`` (so
that :mod:`synth` never imports :mod:`sim_validate`) and calls it with a
:class:`synth.design.ValidationRequest`:

* ``runs`` seeded asynchronous runs of the recommended certified gains
  (:func:`sim_validate.validate.validate`: every link sampled at its own random instants with
  intervals uniform in (τ_m, τ_M), positions uniform in [-10, 10], velocities in [-1, 1],
  observers starting at zero, leader at rest at the origin), each long enough for the
  certified rate to bring the error down by 10⁶ (between 10 s and 60 s), and for a slow rate at
  least five time constants (at most 600 s; :func:`sim_validate.validate.adapted_run`);
* the verdict on the certificate's claim — ``||ξ(t)|| <= c (1 + t)^{d-1} e^{-αt} ||ξ(0)||`` for
  the certified rate α and the cascade depth ``d``
  (:class:`synth.certify.network.NetworkCertificate`): every run converges (no divergence, and
  the final ``Σ||e_i||`` at most ``max(10⁻³, (1 + T)^{d-1} e^{-0.8 α T})`` of its peak over a
  run of ``T`` seconds: the fall the claim less the rate check's 20 % implies, so that a slow
  certified rate is not judged by a fall it does not claim) and the
  worst measured rate of ``Σ||e_i|| / (1 + t)^{d-1}`` is at least ``(1 - DECAY_RTOL) α`` —
  the test of ``sim-validate validate`` (:func:`sim_validate.validate.decay_consistent`;
  :data:`sim_validate.validate.DECAY_RTOL` states why 20 %).  The plain measured rate of
  ``Σ||e_i||`` is reported beside it: on a deep cascade of blocks with equal rates it is far
  below α over any window a simulation can reach (the transient ``t^{d-1}``), without
  contradicting the certificate;
* α of (2.23) for Theorem 24's recommended gains at the same initial states (the bound's
  constant depends on ``V̄_c(0)`` and ``V̄_o(0)``, (A.51)): the largest over the batch.
"""

import math
from typing import Any, cast

import numpy as np

from synth.design import ValidationRequest
from synth.graph import Network

from ..lyapunov import bound_2_23
from ..model import Gains
from ..scenario import Scenario, random_initial_state
from ..signals import LeaderInput
from ..simulate import simulate
from ..validate import DECAY_RTOL, adapted_run, decay_consistent, validate

__all__ = ["validate_design", "run_duration", "INITIAL_STATES"]

#: The initial-condition set of the batch, in words (the same as ``sim-validate validate``).
INITIAL_STATES = ("positions uniform in [-10, 10], velocities uniform in [-1, 1], observers "
                  "starting at zero, leader at rest at the origin")
#: Output grid of the check's runs, seconds (the decay-rate fit needs only a few points per
#: time constant; the fastest certified rates here are a few 1/s).
OUTPUT_DT = 0.05
#: Most output points of a run (a 600 s run is written every 0.5 s).
OUTPUT_POINTS = 1200
#: Factor by which the certified rate must bring the error down within a run.
DECADES = 1e6


def output_step(duration: float) -> float:
    """The output grid of a run: :data:`OUTPUT_DT`, coarser for long runs (at most
    :data:`OUTPUT_POINTS` points; the decay-rate fit needs only a few per time constant)."""
    return max(OUTPUT_DT, duration / OUTPUT_POINTS)


def _finite(x):
    return float(x) if x is not None and math.isfinite(x) else None


def run_duration(rate: float) -> float:
    """Seconds for a run: ``ln(10⁶)/rate`` rounded up, clipped to [10, 60] s, then lengthened
    for a slow rate (:func:`sim_validate.validate.adapted_run`: at least five time constants,
    at most 600 s)."""
    base = float(min(60.0, max(10.0, math.ceil(math.log(DECADES) / rate))))
    return adapted_run(rate, base)[0]


def _alpha_2_23(request, sampling_seeds):
    """The largest α of (2.23) over the batch's initial states, for Theorem 24's gains."""
    thm = request.analytic
    g = request.analytic_gains
    gains = Gains(g["theta"], g["lambda"], g["cbar"])
    N = request.network.N
    worst = None
    for sampling_seed, initial_seed in sampling_seeds:
        r, v = random_initial_state(N, 1, initial_seed)
        # α needs only the initial state: two output steps of simulation give t = 0 exactly
        sc = Scenario([request.network], gains, request.tau_m, request.tau_M, 2 * OUTPUT_DT,
                      OUTPUT_DT, np.zeros(1), np.zeros(1), LeaderInput.zero(), r, v,
                      seed=sampling_seed)
        alpha = bound_2_23(simulate(sc), thm).alpha
        worst = alpha if worst is None else max(worst, alpha)
    return worst


def validate_design(request: ValidationRequest) -> dict[str, Any]:
    """Simulate the design card's recommended gains (see the module docstring).

    Parameters
    ----------
    request : synth.design.ValidationRequest

    Returns
    -------
    dict
        ``runs``, ``converged``, ``duration``, ``output_dt``, ``tau_m``, ``tau_M``,
        ``initial_states``, ``seed``, ``certified_rate``, ``cascade_depth``,
        ``worst_measured_rate`` / ``median_measured_rate`` (of ``Σ||e_i||``),
        ``worst_adjusted_rate`` (of ``Σ||e_i|| / (1 + t)^{d-1}``), ``threshold`` (the smallest
        adjusted rate that passes), ``passed``, ``verdict`` (one sentence), ``failures`` (run
        and seeds, reproducible with ``sim-validate validate --seed``), ``alpha_2_23``.
    """
    g = request.gains
    gains = Gains(g["theta"], g["lambda"], g["cbar"])
    duration = run_duration(request.certified_rate)
    _, tolerance = adapted_run(request.certified_rate, duration,
                               cascade_depth=request.cascade_depth)
    # the runs of ``sim-validate validate`` with the same seeds, in this process
    network = cast(Network, request.network)
    report = validate(network, gains, request.tau_M, request.tau_m, runs=request.runs,
                      duration=duration, output_dt=output_step(duration), seed=request.seed,
                      jobs=1, tolerance=tolerance, cascade_depth=request.cascade_depth)
    runs = report.per_run
    measured = [_finite(r["decay_rate"]) for r in runs]
    adjusted = [_finite(r["adjusted_rate"]) for r in runs]
    known = None not in measured and None not in adjusted
    worst = min(measured) if known else None
    worst_adjusted = min(adjusted) if known else None
    threshold = (1.0 - DECAY_RTOL) * request.certified_rate
    converged = report.passed
    consistent = decay_consistent(request.certified_rate, worst_adjusted) if known else None
    passed = converged == len(runs) and bool(consistent)
    d = request.cascade_depth
    measure = "rate" if d == 1 else f"rate of sum ||e_i|| / (1 + t)^{d - 1}"
    if converged < len(runs):
        fall = ("" if tolerance >= 1 else f"; the claim asks a fall to {tolerance:.3g} of "
                f"the peak within {duration:g} s")
        verdict = (f"FAIL: {len(runs) - converged} of {len(runs)} runs did not converge "
                   f"({sum(r['diverged_at'] is not None for r in runs)} diverged{fall})")
    elif not known:
        verdict = "FAIL: a run's decay rate could not be estimated"
    elif not consistent:
        verdict = (f"FAIL: worst measured {measure} {worst_adjusted:.4g} 1/s is below "
                   f"{1 - DECAY_RTOL:g} x the certified {request.certified_rate:.4g} 1/s")
    else:
        verdict = (f"PASS: all {len(runs)} runs converge and the worst measured {measure} "
                   f"{worst_adjusted:.4g} 1/s is at least {1 - DECAY_RTOL:g} x the certified "
                   f"{request.certified_rate:.4g} 1/s")
    alpha = None
    if request.analytic is not None and request.analytic_gains is not None:
        alpha = _alpha_2_23(request, [(r["sampling_seed"], r["initial_seed"]) for r in runs])
    return {"runs": len(runs), "converged": converged, "duration": duration,
            "output_dt": output_step(duration), "tolerance": tolerance,
            "tau_m": request.tau_m, "tau_M": request.tau_M,
            "initial_states": INITIAL_STATES, "seed": request.seed,
            "certified_rate": request.certified_rate, "cascade_depth": d,
            "worst_measured_rate": worst,
            "median_measured_rate": float(np.median(measured)) if known else None,
            "worst_adjusted_rate": worst_adjusted, "threshold": threshold,
            "passed": bool(passed), "verdict": verdict,
            "failures": [{k: r[k] for k in ("run", "sampling_seed", "initial_seed",
                                            "diverged_at")}
                         for r in runs if not r["passed"]],
            "alpha_2_23": alpha}
