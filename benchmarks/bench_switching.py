"""The switching certificate on thesis-fig-2.16: threshold, cost, and 200 validation runs.

1. :func:`synth.switched.certify_switching` on thesis-fig-2.16 with the thesis's gains at its
   ``τ_M = 0.2 s`` and the full rate search (what ``synth certify thesis-fig-2.16 --theta 10
   --lambda 0.7 --cbar 1.6`` runs): its seconds, the certified ``τ_a^*``, ``μ``, ``α`` and the
   number of LMI solves; beside it the corrected Theorem 29's threshold and the ratio of the
   two.  Issue target: ``τ_a^* < 10 s``.
2. 200 seeded runs (:func:`sim_validate.checks.switching.validate_switching`) with switching
   signals at ``1.05 τ_a^*`` (N0 = 2, dwell ``τ_a/10``), 60 s each: how many stay inside the
   certified envelope, the worst envelope ratio, and the worst measured decay rate of
   ``Σ ||e_i||`` against the certified rate ``α - ln μ / (2τ_a)``.
3. Below the threshold: 50 runs each at ``τ_a^*/2``, ``/4``, ``/8``, ``/16`` (N0 = 2, dwell
   ``τ_a/10``; the last has ``τ_a`` below ``τ_M``): runs that diverge or end above their start,
   and the worst envelope ratio (the envelope holds for every signal; only its decay needs
   ``τ_a > τ_a^*``).  Finding no divergence says nothing against the threshold's conservatism
   being large: it is sufficient, not necessary.

Run: python benchmarks/bench_switching.py [--runs 200] [--below-runs 50]
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--below-runs", type=int, default=50)
    args = parser.parse_args()

    from sim_validate.checks.switching import validate_switching
    from synth.examples import resolve_graphs
    from synth.switched import certify_switching
    from synth.theorem29 import theorem29

    nets = [n for n, _ in resolve_graphs("thesis-fig-2.16")]
    start = time.perf_counter()
    cert = certify_switching(nets, 10.0, 0.7, 1.6, 0.2)
    seconds = time.perf_counter() - start
    t29 = theorem29(nets, 0.2, tau_m=0.01).values["adt_threshold"]
    print("1. certify_switching(thesis-fig-2.16, (theta, lambda, cbar) = (10, 0.7, 1.6), "
          "tau_M = 0.2 s), the full rate search")
    if not cert.certified:
        sys.exit(f"   NOT certified: {cert.status}")
    tau_a = cert.adt_threshold
    print(f"   certified tau_a* = {tau_a:.4g} s (alpha = {cert.alpha:.4g} 1/s, mu = "
          f"{cert.mu:.4g}, {cert.solves} LMI solves) in {seconds:.1f} s")
    print(f"   Theorem 29 (corrected, at its own gains): {t29:.4g} s; ratio {t29 / tau_a:.3g}")
    print(f"   target tau_a* < 10 s: {'met' if tau_a < 10 else 'NOT met'}")

    start = time.perf_counter()
    rep = validate_switching(nets, cert, 0.2, 0.01, runs=args.runs, duration=60.0)
    took = time.perf_counter() - start
    print(f"\n2. {rep.runs} runs at tau_a = {rep.average_dwell:.4g} s (1.05 tau_a*), N0 = "
          f"{rep.chatter}, 60 s each, {rep.switchings} switchings, {took:.1f} s")
    print(f"   inside the certified envelope: {rep.passed}/{rep.runs} (worst ratio "
          f"{rep.worst_ratio:.3g} <= 1)")
    print(f"   certified decay rate {rep.certified_rate:.4g} 1/s; measured worst "
          f"{rep.worst_measured_rate:.4g} 1/s (ratio "
          f"{rep.worst_measured_rate / rep.certified_rate:.3g})")

    print(f"\n3. below the threshold ({args.below_runs} runs each, 60 s)")
    for factor in (2, 4, 8, 16):
        rep = validate_switching(nets, cert, 0.2, 0.01, runs=args.below_runs, duration=60.0,
                                 average_dwell=tau_a / factor, seed=10_000 * factor)
        diverged = sum(r["diverged_at"] is not None for r in rep.rows)
        rates = [r["measured_rate"] for r in rep.rows if r["measured_rate"] is not None]
        slowest = min(rates) if rates else math.nan
        print(f"   tau_a = tau_a*/{factor} = {tau_a / factor:.3g} s: {rep.switchings} "
              f"switchings, diverged {diverged}/{rep.runs}, slowest measured decay "
              f"{slowest:.3g} 1/s, worst envelope ratio {rep.worst_ratio:.3g}, inside "
              f"{rep.passed}/{rep.runs}")
    print("   (no divergence found means nothing about how conservative tau_a* is: the "
          "threshold is sufficient, not necessary)")
    return 0 if np.isfinite(tau_a) else 1


if __name__ == "__main__":
    sys.exit(main())
