r"""The switching certificate checked along simulated trajectories.

:mod:`synth.switched` proves, for every switching signal and every sampling with intervals at
most ``τ_M``, ``V(t) <= (Π_k μ_{σ_{k-1} σ_k}) e^{-2αt} V(0)`` with ``V(0) = ξ(0)^T P_{σ(0)} ξ(0)``
and ``V >= λ_min(P_σ) ||ξ||²``, where ``ξ = (e_i = x_i - x_0, x̃_l = x̂_l - x_{s(l)}`` for the
links of the active graph``)``.  :func:`envelope_ratios` evaluates

.. math::

    ρ(t) = \frac{λ_{\min}(P_{σ(t)}) \|ξ(t)\|²}{(Π_k μ_{σ_{k-1} σ_k})\, e^{-2αt}\, V(0)}

at the output instants of a run (every spatial component: the loop is ``⊗ I_m``): the claim is
``ρ <= 1``.  It uses each switching's own ``μ_pq`` and the switching times of the run, so it is
the certificate's exact statement along that run, not a rate fitted afterwards.

:func:`validate_switching` runs seeded batches with switching signals of a given average dwell
time (:func:`sim_validate.switching.generate_switching`) and random schedules, and reports the
worst ``ρ`` and the measured decay of ``Σ ||e_i||`` beside the certified rate
``α - ln μ / (2τ_a)``.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from synth.certify.loop import link_weights
from synth.exceptions import CertificateError, InputError
from synth.graph import Network
from synth.progress import Progress
from synth.switched import SwitchingCertificate

from ..model import Gains
from ..result import SimulationResult, estimate_decay_rate
from ..scenario import Scenario, random_initial_state
from ..signals import LeaderInput
from ..simulate import simulate
from ..switching import generate_switching
from ..validate import INITIAL_SEED_OFFSET, decay_consistent

__all__ = ["envelope_ratios", "SwitchingValidation", "validate_switching", "ENVELOPE_RTOL"]

#: Relative slack of the check ``ρ <= 1 + ENVELOPE_RTOL``: the simulated state is exact up to
#: rounding (relative 1e-12 of the initial scale, :mod:`sim_validate.exact`), and ``ρ`` compares
#: squared norms, so 1e-9 covers rounding with three orders to spare and nothing else.
ENVELOPE_RTOL = 1e-9


def _xi(result, k, mode_links, index, c):
    """``ξ`` of mode ``mode_links`` at output ``k``, spatial component ``c``."""
    r, v = result.r[k, :, c], result.v[k, :, c]
    N = result.N
    parts = []
    for i in range(1, N + 1):
        parts += [r[i] - r[0], v[i] - v[0]]
    for link in mode_links:
        j = link[1]
        kl = index[link]
        parts += [result.r_hat[k, kl, c] - r[j], result.v_hat[k, kl, c] - v[j]]
    return np.array(parts)


def envelope_ratios(result: SimulationResult,
                    cert: SwitchingCertificate) -> NDArray[np.float64]:
    """``ρ(t)`` of the module docstring at every output instant of ``result``.

    Parameters
    ----------
    result : SimulationResult
        A run of the switching set the certificate is for (same graphs in the same order,
        no formation, leader input zero).
    cert : synth.switched.SwitchingCertificate
        A certified result.

    Returns
    -------
    ndarray, shape (K,)
    """
    if not cert.certified:
        raise CertificateError("the certificate does not certify anything")
    model, sw = result.model, result.switching
    if sw is None or model is None:
        raise InputError("the run has no switching signal")
    networks = result.scenario.networks
    if [net.name for net in networks] != list(cert.names):
        raise InputError("the run's graphs are not the certificate's")
    links = [sorted(link_weights(net)) for net in networks]
    index = {link: k for k, link in enumerate(model.links)}
    lam_min = [float(np.linalg.eigvalsh((P + P.T) / 2)[0]) for P in cert.P]
    times = np.asarray(sw.times, dtype=float)
    modes = np.asarray(sw.modes, dtype=int)
    log_jump = np.concatenate([[0.0], np.cumsum(
        [math.log(cert.jumps[(int(modes[b - 1]), int(modes[b]))]) for b in range(1, modes.size)])])
    m = result.m
    alpha = cast(float, cert.alpha)  # set on a certified result
    first = int(modes[0])
    V0 = sum(float(x @ cert.P[first] @ x) for x in
             (_xi(result, 0, links[first], index, c) for c in range(m)))
    out = np.empty(result.t.size)
    for k, t in enumerate(result.t):
        b = int(np.searchsorted(times, t, side="right")) - 1
        mode = int(modes[b])
        sq = sum(float(np.sum(_xi(result, k, links[mode], index, c) ** 2)) for c in range(m))
        bound = math.exp(log_jump[b] - 2 * alpha * t) * V0
        out[k] = lam_min[mode] * sq / bound if bound > 0 else (0.0 if sq == 0 else math.inf)
    return out


@dataclass
class SwitchingValidation:
    """The outcome of :func:`validate_switching`.

    Attributes
    ----------
    runs, passed : int
        Runs, and runs with ``ρ <= 1 + ENVELOPE_RTOL`` everywhere and no divergence.
    average_dwell, chatter, dwell : float, int, float
        The switching signals' ``τ_a``, ``N_0`` and dwell time.
    certified_rate : float
        ``α - ln μ / (2τ_a)`` of the certificate.
    worst_ratio : float
        The largest ``ρ`` over every run and instant.
    worst_measured_rate : float or None
        The smallest decay rate of ``Σ ||e_i||`` fitted on a run (``estimate_decay_rate``).
    switchings : int
        Switchings over all runs.
    rows : list of dict
        One per run: seeds, switchings, worst ratio, measured rate, diverged.
    """

    runs: int
    passed: int
    average_dwell: float
    chatter: int
    dwell: float
    certified_rate: float | None
    worst_ratio: float
    worst_measured_rate: float | None
    switchings: int
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def decay_consistent(self) -> bool | None:
        """Worst measured rate >= (1 - DECAY_RTOL) x certified rate (None when either is
        missing): :func:`sim_validate.validate.decay_consistent`, weak evidence beside the
        envelope, which is the certificate's own statement."""
        if self.certified_rate is None or self.worst_measured_rate is None:
            return None
        return decay_consistent(self.certified_rate, self.worst_measured_rate)

    def as_dict(self) -> dict[str, Any]:
        """The outcome as a JSON-ready dict."""
        return {"runs": self.runs, "passed": self.passed, "average_dwell": self.average_dwell,
                "chatter": self.chatter, "dwell": self.dwell,
                "certified_rate": self.certified_rate, "worst_ratio": self.worst_ratio,
                "worst_measured_rate": self.worst_measured_rate,
                "decay_consistent": self.decay_consistent,
                "switchings": self.switchings, "envelope_rtol": ENVELOPE_RTOL,
                "rows": self.rows}


def validate_switching(
    networks: Sequence[Network], cert: SwitchingCertificate, tau_M: float, tau_m: float = 0.0,
    runs: int = 20, duration: float = 30.0, average_dwell: float | None = None,
    chatter: int = 2, dwell: float | None = None, output_dt: float = 0.05, seed: int = 0,
    leader_v0: float = 0.0, progress: Progress | None = None,
) -> SwitchingValidation:
    """Seeded runs of the switched loop, each checked against the certificate's envelope.

    Run ``k`` uses the switching seed, the sampling seed ``seed + k`` and the initial-state
    seed ``seed + INITIAL_SEED_OFFSET + k`` (positions in [-10, 10], velocities in [-1, 1],
    observers at zero).  The switching signal has average dwell time ``average_dwell``
    (default ``1.05 τ_a^*``), chatter ``N_0 = chatter`` and dwell time ``dwell`` (default
    ``τ_a / 10``): bursts of ``N_0`` switchings as close as the dwell allows.
    """
    if not cert.certified:
        raise CertificateError("the certificate does not certify anything")
    if average_dwell is None:
        threshold = cast(float, cert.adt_threshold)  # set on a certified result
        average_dwell = 1.05 * threshold if threshold > 0 else 1.0
    dwell = average_dwell / 10 if dwell is None else dwell
    gains = Gains(cert.gains["theta"], cert.gains["lambda"], cert.gains["cbar"])
    rate = cert.rate_at(average_dwell)  # None at or below the threshold
    rows, worst, passed, switchings, measured = [], 0.0, 0, 0, []
    N = networks[0].N
    for k in range(runs):
        signal = generate_switching(len(networks), duration, dwell, average_dwell, chatter,
                                    seed=seed + k)
        r, v = random_initial_state(N, 1, seed + INITIAL_SEED_OFFSET + k)
        sc = Scenario(list(networks), gains, tau_m, tau_M, duration, output_dt, np.zeros(1),
                      np.array([leader_v0], dtype=float), LeaderInput.zero(), r, v, seed=seed + k,
                      switching=signal)
        res = simulate(sc)
        ratio = float(np.max(envelope_ratios(res, cert))) if not res.diverged else math.inf
        decay = estimate_decay_rate(res.t, res.total_tracking_error())
        ok = (not res.diverged) and ratio <= 1 + ENVELOPE_RTOL
        passed += ok
        worst = max(worst, ratio)
        switchings += signal.n_switchings
        if math.isfinite(decay):
            measured.append(decay)
        rows.append({"run": k, "seed": seed + k, "initial_seed": seed + INITIAL_SEED_OFFSET + k,
                     "switchings": int(signal.n_switchings), "worst_ratio": ratio,
                     "measured_rate": decay if math.isfinite(decay) else None,
                     "diverged_at": res.diverged_at, "passed": bool(ok)})
        if progress is not None:
            progress.update(1, status=f"worst ratio {worst:.3g}")
    return SwitchingValidation(runs, passed, float(average_dwell), int(chatter), float(dwell),
                               rate, worst, min(measured) if measured else None, switchings,
                               rows)
