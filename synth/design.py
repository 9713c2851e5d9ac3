"""The design card of ``synth gains``: certified, usable gains for a graph and τ_M.

Theorem 24's region is an analytic guarantee some 10⁹ times too small to design with (on the
default example it allows λ < 3·10⁻¹⁰, a time constant of about a thousand years).  The design
card is what ``synth gains`` leads with instead:

1. the gains the thesis simulates with for this example (if any), each certified — or not — at
   τ_M by the sampled-data certificate engine of :func:`synth.certify.network.certify_network` (the
   same call as ``synth certify``), with its verified margin, its certified decay rate and its
   largest certified τ_M;
2. a tuned triple (:func:`synth.certify.tune.tune`, the same search as ``synth tune``) with its
   certificate, certified again from scratch, and its largest certified τ_M;
3. the recommended gains — the certified triple with the largest certified decay rate — checked
   by simulation: a short seeded batch of asynchronous runs whose measured decay rate is set
   beside the certified one.

Every certificate on the card comes from :func:`synth.certify.search.certify`, which reports
"certified" only after the solver's solution has been re-assembled in numpy and found negative
definite with a margin (:data:`synth.certify.checks.VERIFY_TOLERANCE`); nothing is typed in.

The simulation check and the direction of the packages
------------------------------------------------------
:mod:`synth` does not import :mod:`sim_validate` (data flow one way: ``synth ← sim_validate``).
The card's simulation check is a *validator*: a callable registered under the entry-point group
:data:`VALIDATOR_GROUP` (``sim_validate`` registers ``simulation``), called as
``validator(request) -> dict`` with a :class:`ValidationRequest`.  Without a validator the card
says so and reports the certificates alone.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .exceptions import CertificateError

if TYPE_CHECKING:
    from .examples import Example, Sampling
    from .graph import Network
    from .progress import Progress
    from .theorem24 import Theorem24Result

__all__ = ["DesignCard", "GainRow", "ValidationRequest", "design_card", "find_validator",
           "card_status", "decay_time",
           "VALIDATOR_GROUP", "DEFAULT_TUNE_BUDGET", "DEFAULT_RUNS", "SECONDS_PER_YEAR"]

#: Entry-point group of the simulation validators (see the module docstring).
VALIDATOR_GROUP = "synth.validators"
#: Gain triples the card's tuner evaluates (about 2 s on the default example).
DEFAULT_TUNE_BUDGET = 24
#: Seeded asynchronous runs of the card's simulation check.
DEFAULT_RUNS = 8
#: A Julian year, for stating Theorem 24's decay time in years.
SECONDS_PER_YEAR = 365.25 * 86400.0


@dataclass
class GainRow:
    """One gain triple on the card and its certificate.

    Attributes
    ----------
    role : str
        ``"thesis"`` (the gains the thesis simulates with) or ``"tuned"``.
    gains : dict
        ``{"theta", "lambda", "cbar"}``.
    certificate : NetworkCertificate
        At the card's τ_M, with ``decay_rate`` (when certified) and ``tau_M_max``.
    """

    role: str
    gains: dict
    certificate: object

    @property
    def certified(self) -> bool:
        return bool(self.certificate.certified)

    def as_dict(self) -> dict[str, Any]:
        c = self.certificate
        return {"role": self.role, "gains": dict(self.gains), "certified": c.certified,
                "method": c.method, "margin": c.margin, "decay_rate": c.decay_rate,
                "tau_M_max": c.tau_M_max, "status": c.status, "verified": bool(c.certified)}


@dataclass(frozen=True)
class ValidationRequest:
    """What a validator is asked to simulate.

    Attributes
    ----------
    network : Network
    gains : dict
        The recommended certified gains.
    tau_m, tau_M : float
    certified_rate : float
        The certified decay rate the runs are compared with.
    runs : int
    seed : int
    analytic_gains : dict or None
        Theorem 24's recommended gains, for which the validator evaluates α of (2.23) at the
        batch's initial states.
    analytic : object or None
        The :class:`synth.theorem24.Theorem24Result` (for α of (2.23)).
    cascade_depth : int
        Blocks on the longest chain of the certificate (see
        :class:`synth.certify.network.NetworkCertificate`): the claim allows a transient factor
        ``(1 + t)^{cascade_depth - 1}``.
    """

    network: object
    gains: dict
    tau_m: float
    tau_M: float
    certified_rate: float
    runs: int = DEFAULT_RUNS
    seed: int = 0
    analytic_gains: dict | None = None
    analytic: object = None
    cascade_depth: int = 1


@dataclass
class DesignCard:
    """The design card (see the module docstring).

    Attributes
    ----------
    network : Network
    sampling : synth.examples.Sampling
    method : str
    rows : list of GainRow
        The thesis's gain sets, then the tuned triple.
    recommended : GainRow or None
        The certified row with the largest certified decay rate.
    tune : TuneResult or None
    tune_error : str or None
        Why no tuned triple is on the card.
    validation : dict or None
        The validator's report (see :class:`ValidationRequest`); ``None`` when no validator is
        installed or nothing was certified.
    validation_note : str
    """

    network: object
    sampling: object
    method: str
    rows: list = field(default_factory=list)
    recommended: GainRow | None = None
    tune: object = None
    tune_error: str | None = None
    validation: dict | None = None
    validation_note: str = ""
    seconds: float = 0.0

    def certified_dict(self) -> dict[str, Any] | None:
        """The ``certified`` object of ``synth gains --json`` (``None`` when nothing is)."""
        row = self.recommended
        if row is None:
            return None
        c = row.certificate
        return {"gains": dict(row.gains), "role": row.role, "method": c.method,
                "margin": c.margin, "decay_rate": c.decay_rate, "tau_M_max": c.tau_M_max,
                "tau_M": c.tau_M, "tau_m": c.tau_m, "verified": bool(c.certified),
                "verification": "every LMI re-assembled in numpy from the solver's variables "
                                "and checked negative definite with a relative margin >= 1e-9",
                "simulation": self.validation}

    def as_dict(self) -> dict[str, Any]:
        return {"sampling": self.sampling.as_dict(), "method": self.method,
                "rows": [r.as_dict() for r in self.rows],
                "recommended": None if self.recommended is None else self.recommended.as_dict(),
                "tune": None if self.tune is None else {
                    "candidates": len(self.tune.evaluated), "stopped": self.tune.stopped,
                    "budget": DEFAULT_TUNE_BUDGET},
                "tune_error": self.tune_error, "simulation": self.validation,
                "simulation_note": self.validation_note}


def find_validator(name: str | None = None) -> Callable[..., Any] | None:
    """The simulation validator registered under :data:`VALIDATOR_GROUP` (or ``None``).

    Parameters
    ----------
    name : str, optional
        The entry point's name (default: the first one, by name).
    """
    from importlib.metadata import entry_points

    found = sorted(entry_points(group=VALIDATOR_GROUP), key=lambda ep: ep.name)
    if name is not None:
        found = [ep for ep in found if ep.name == name]
    return found[0].load() if found else None


def _step(progress, desc):
    if progress is not None:
        progress.describe(desc)


def design_card(network: Network, sampling: Sampling, example: Example | None = None,
                method: str = "auto", budget: int = DEFAULT_TUNE_BUDGET,
                time_limit: float | None = None, runs: int = DEFAULT_RUNS, seed: int = 0,
                validator: Callable[..., Any] | str | None = "default",
                analytic: Theorem24Result | None = None,
                progress: Progress | None = None) -> DesignCard:
    """Certify the thesis's gains, tune a certified triple and check the best by simulation.

    Parameters
    ----------
    network : Network
    sampling : synth.examples.Sampling
    example : synth.examples.Example, optional
        Supplies the gains the thesis simulates with.
    method : str
        Certificate method (:data:`synth.certify.network.NETWORK_METHODS`; default auto, as
        ``synth certify``).
    budget : int
        Tuning candidates.
    time_limit : float, optional
        Seconds for the tuner (the best certified candidate so far is kept).
    runs, seed : int
        The simulation check's batch (``runs = 0`` skips it).
    validator : callable, "default" or None
        ``"default"``: :func:`find_validator`; ``None``: no simulation check.
    analytic : Theorem24Result, optional
        Passed to the validator for α of (2.23).
    progress : synth.progress.Progress, optional

    Returns
    -------
    DesignCard
    """
    from .certify.network import certify_network
    from .certify.tune import tune

    start = time.perf_counter()
    tau_m, tau_M = sampling.tau_m, sampling.tau_M
    card = DesignCard(network, sampling, method)
    for g in (example.gains if example is not None else ()):
        _step(progress, f"certify the thesis's gains ({g['theta']:g}, {g['lambda']:g}, "
                        f"{g['cbar']:g})")
        cert = certify_network(network, g["theta"], g["lambda"], g["cbar"], tau_M, tau_m,
                               method, decay=True, max_tau=True, progress=progress)
        card.rows.append(GainRow("thesis", dict(g), cert))
    _step(progress, "tune")
    try:
        card.tune = tune(network, tau_M, tau_m, method, budget, time_limit=time_limit,
                         progress=progress, max_tau=True)
    except CertificateError as exc:
        card.tune_error = str(exc)
    if card.tune is not None:
        card.rows.append(GainRow("tuned", dict(card.tune.gains), card.tune.certificate))
    certified = [r for r in card.rows if r.certified and r.certificate.decay_rate is not None]
    if certified:
        card.recommended = max(certified, key=lambda r: r.certificate.decay_rate)
    if validator == "default":
        validator = find_validator()
    if card.recommended is None:
        card.validation_note = "nothing certified: no simulation check"
    elif runs <= 0:
        card.validation_note = "simulation check skipped (--runs 0)"
    elif validator is None:
        card.validation_note = (f"no simulation validator installed (entry-point group "
                                f"'{VALIDATOR_GROUP}'): certificates only")
    elif not card.recommended.certificate.decay_rate:
        card.validation_note = "only stability (rate 0) certified: no decay rate to compare"
    else:
        _step(progress, f"simulate {runs} asynchronous runs")
        req = ValidationRequest(network, dict(card.recommended.gains), tau_m, tau_M,
                                float(card.recommended.certificate.decay_rate), runs, seed,
                                None if analytic is None else dict(analytic.gains), analytic,
                                int(card.recommended.certificate.cascade_depth))
        card.validation = validator(req)
    card.seconds = time.perf_counter() - start
    return card


def card_status(card: DesignCard) -> int:
    """Exit status of ``synth gains`` for a card: 0 when a certified triple is recommended and
    its simulation check (if one ran) passed, 3 otherwise (not certified, or a failed run)."""
    if card.recommended is None:
        return 3
    if card.validation is not None and not card.validation["passed"]:
        return 3
    return 0


def decay_time(rate: float) -> tuple[float, float] | None:
    """``(seconds, years)`` of the time constant ``1/rate`` (``None`` for a zero rate)."""
    if not rate or not math.isfinite(rate) or rate <= 0:
        return None
    seconds = 1.0 / rate
    return seconds, seconds / SECONDS_PER_YEAR

