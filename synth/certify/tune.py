"""Gain tuning for the consensus loop of a network (``synth tune``).

:func:`tune` searches (θ, λ, c̄) for the largest certified decay rate, in two phases.

*Feasibility.*  The classic start ``θ = 1.3/τ_M``, ``λ = 0.1 θ``, ``c̄ = 1`` is tried first (on
the default example it certifies, and the search goes on from it as before).  When it is not
certified, a coarse log grid over ``θ τ_M`` (:data:`GRID_THETA_TAU`), ``λ/θ``
(:data:`GRID_LAMBDA_RATIO`, down to 10⁻³) and ``c̄`` (:data:`GRID_CBAR`, above and below 1) is
ranked by the exact screen (:func:`screen_modes`: the continuous-time loop must be Hurwitz and
synchronous periodic sampling stable up to ``τ_M``; among those, the larger the first unstable
period on :data:`ROBUSTNESS_PERIODS` ``· τ_M``, then the faster the continuous-time loop, the
more robust), and the most robust candidates are certified first (one LMI per distinct block,
at rate 0).  A screen result is never reported as certified: only an LMI certificate,
re-verified, is.  When no candidate of the grid can work, the error says why from exact facts
(:func:`infeasibility_reason`): the continuous-time loop is unstable for every triple of the
grid, or synchronous periodic sampling at ``τ_M`` is, naming the mode (the eigenvalue μ of H,
or the link observer) that blocks it.

*Improvement.*  A pattern search in ``(log θ, log(λ/θ), log c̄)`` from the certified point, with
steps that halve when no neighbour improves, within a budget of candidates and an optional time
limit.  Every candidate is first screened in milliseconds (:func:`screen`, exact necessary
conditions).  A candidate that passes is first asked only whether it beats the best rate so far
(one LMI per block at ``α = (1 + IMPROVEMENT) · best``; the first block that fails ends the
question); only a candidate that beats it is scored by a bisection (to 10 %) started from the
best rate.  The winner is certified again, from scratch, by
:func:`synth.certify.network.certify_network`, with the forms its candidates were scored with
(``spectral_form="cheap"``: the modal form first, the polynomial form's degree-1 scout next;
``synth certify`` on the tuned gains may certify more with ``auto``).

"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

from ..exceptions import CertificateError, InputError
from .loop import scc_order
from .network import (
    NETWORK_METHODS,
    NetworkCertificate,
    _block_rate,
    _blocks,
    _certify_block,
    _distinct,
    _finite,
    certify_network,
    check_size,
)
from .split import ModeScreen

if TYPE_CHECKING:
    from ..graph import Network
    from ..progress import Progress

__all__ = ["TuneResult", "tune", "screen", "screen_modes", "feasibility_grid",
           "infeasibility_reason", "IMPROVEMENT", "SCREEN_PERIODS", "SCREEN_FACTOR",
           "GRID_THETA_TAU", "GRID_LAMBDA_RATIO", "GRID_CBAR", "ROBUSTNESS_PERIODS",
           "FEASIBILITY_SHARE"]

#: A tuning candidate replaces the best one only when it certifies a rate this much larger
#: (relative): below the 10 % resolution of the scoring bisection a "gain" is noise.
IMPROVEMENT = 0.02


@dataclass
class TuneResult:
    """The outcome of :func:`tune`.

    Attributes
    ----------
    gains : dict
        The best certified ``{"theta", "lambda", "cbar"}``.
    decay_rate : float
        Its certified decay rate (from the final, fresh certificate).
    certificate : NetworkCertificate
        The final certificate of ``gains`` (certified again from scratch, with ``decay=True``).
    evaluated : list of dict
        Every candidate: gains and ``decay_rate`` (``None``: not scored because it does not beat
        the best so far; ``-1``: not certified at all), the :func:`screen` values
        ``abscissa`` and ``periodic_limit`` (``None``: stable at every screened period), and
        ``screened`` (ruled out by the screen, without an LMI).
    seconds : float
    stopped : str
        Why the search ended: ``"converged"``, ``"budget"`` or ``"time limit"``.
    """

    gains: dict[str, float]
    decay_rate: float
    certificate: NetworkCertificate
    evaluated: list[dict[str, Any]]
    seconds: float
    stopped: str = "converged"

    @property
    def screened(self) -> int:
        """Candidates the screen ruled out without an LMI."""
        return sum(bool(e["screened"]) for e in self.evaluated)

    def as_dict(self, timings: bool = True) -> dict[str, Any]:
        d: dict[str, Any] = {"gains": self.gains, "decay_rate": self.decay_rate,
             "certificate": self.certificate.as_dict(), "evaluated": self.evaluated,
             "stopped": self.stopped, "search": "pattern search in (log theta, "
             "log(lambda/theta), log cbar) maximising the certified decay rate"}
        if timings:
            d["seconds"] = self.seconds
        else:
            d["certificate"].pop("solve_seconds", None)
            for comp in d["certificate"].get("components", []):
                comp.pop("solve_seconds", None)
        return d



def _beats(network, theta, lam, cbar, tau_M, tau_m, method, best):
    """The certified rate of a candidate if it beats ``best`` by :data:`IMPROVEMENT`, else
    ``None`` (it may still be certified), or ``-1.0`` when it is not even stable-certified
    (only decided when ``best < 0``)."""
    blocks = _blocks(network, theta, lam, cbar, method, form="cheap")[0]
    unique, _ = _distinct(blocks)
    if best >= 0:
        target = best * (1 + IMPROVEMENT) if best > 0 else 1e-6
        for blk in unique:  # cheap question first: does every block certify the target?
            if not _certify_block(blk, theta, lam, cbar, tau_M, tau_m, target)[0]:
                return None
        rates = [_block_rate(b, theta, lam, cbar, tau_M, tau_m, rel_tol=0.1, lower=target)
                 for b in unique]
    else:
        rates = [_block_rate(b, theta, lam, cbar, tau_M, tau_m, rel_tol=0.1) for b in unique]
        if any(r is None for r in rates):
            return -1.0
    rates = [r or 0.0 for r in rates]
    return min(rates)



def _certifies(network, theta, lam, cbar, tau_M, tau_m, method):
    """Whether every distinct block of the loop is certified at rate 0 (the first block that
    fails ends the question)."""
    blocks = _blocks(network, theta, lam, cbar, method, form="cheap")[0]
    unique, _ = _distinct(blocks)
    return all(_certify_block(blk, theta, lam, cbar, tau_M, tau_m, 0.0)[0] for blk in unique)


#: Periods of the tune screen, as multiples of τ_M: those up to 1 decide (exactly) that a
#: candidate cannot be certified; the larger ones only grade how far from it the candidate is.
SCREEN_PERIODS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0)
#: Candidates the screen alone may reject, per unit of :func:`tune`'s budget (a screen costs
#: milliseconds against seconds for a candidate that needs an LMI).
SCREEN_FACTOR = 10

#: The feasibility grid of :func:`tune` (log-spaced): ``θ τ_M``, ``λ/θ`` and ``c̄``.  ``θ τ_M``
#: spans the observer speeds a sampled link can follow (the link observer alone is unstable
#: under periodic sampling beyond ``θ h ≈ 8``); ``λ/θ`` reaches 10⁻³ (slow controllers on
#: large or weakly pinned graphs); ``c̄`` reaches 10 (a directed ring needs ``c̄ >= 2``).
GRID_THETA_TAU = (0.05, 0.1, 0.2, 0.4, 0.8, 1.6)
GRID_LAMBDA_RATIO = (1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3)
GRID_CBAR = (0.1, 0.3, 1.0, 3.0, 10.0)
#: Periods of the robustness screen, as multiples of τ_M: the first unstable one grades a
#: candidate of the feasibility grid (the certificates reach about half of the synchronous
#: periodic limit on cyclic blocks, so a candidate stable up to 2 τ_M or more is worth an LMI).
ROBUSTNESS_PERIODS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0, 8.0)
#: Feasibility candidates certified (one LMI per distinct block each) before the search gives up
#: on the grid, as a fraction of :func:`tune`'s budget (at least one).
FEASIBILITY_SHARE = 0.5


def screen(network: Network, theta: float, lam: float, cbar: float, tau_M: float,
           tau_m: float = 0.0) -> tuple[float, float]:
    """Cheap necessary conditions for a certificate at ``τ_M``, exact where they fail.

    Returns ``(abscissa, limit)``: the largest real part of an eigenvalue of the loop under
    continuous measurement (:func:`synth.certify.split.continuous_abscissa`, over the strongly
    connected blocks of the follower graph, whose synchronous loops form a cascade) and the first
    period of :data:`SCREEN_PERIODS` ``· τ_M`` at which synchronous periodic sampling is
    unstable (:func:`synth.certify.split.first_unstable_period`; ``inf`` if none).  Synchronous
    periodic sampling with a period in ``(τ_m, τ_M]`` is one admissible sampling, so
    ``tau_m < limit <= tau_M`` proves that no method can certify the gains at ``τ_M``, and a
    continuous-time loop that is not Hurwitz (``abscissa >= 0``) cannot be certified at any.
    """
    r = screen_modes(network, theta, lam, cbar, tau_M, [f * tau_M for f in SCREEN_PERIODS])
    return r.abscissa, r.limit


def _screened_out(abscissa, limit, tau_M, tau_m):
    return abscissa >= 0 or tau_m < limit <= tau_M


def screen_modes(network: Network, theta: float, lam: float, cbar: float, tau_M: float,
                 periods: Sequence[float]) -> ModeScreen:
    """The exact screen of :func:`screen` over every strongly connected block, with the
    blocking mode named (:func:`synth.certify.split.mode_screen`): the largest abscissa and
    the first unstable period of ``periods`` over the blocks (whose synchronous loops form a
    cascade), each with the eigenvalue μ of H that attains it."""
    from .split import block_data, mode_screen

    worst = ModeScreen(-math.inf, None, math.inf, None)
    for nodes in scc_order(network):
        r = mode_screen(block_data(network, nodes), theta, lam, cbar, periods)
        a, a_mode = ((r.abscissa, r.abscissa_mode) if r.abscissa > worst.abscissa
                     else (worst.abscissa, worst.abscissa_mode))
        h, h_mode = ((r.limit, r.limit_mode) if r.limit < worst.limit
                     else (worst.limit, worst.limit_mode))
        worst = ModeScreen(a, a_mode, h, h_mode)
    return worst


def _mode_name(mu):
    """A mode in words: the eigenvalue μ of H, or the link observer (``None``)."""
    if mu is None:
        return "the link observer (theta h too large for a sampled observer)"
    text = f"{mu.real:.4g}" if abs(mu.imag) < 1e-12 else f"{mu.real:.4g}{mu.imag:+.4g}j"
    return f"the consensus mode mu = {text} (an eigenvalue of H)"


def _most_common(modes):
    """The mode named most often (ties: the first), rounded to 6 digits to compare."""
    counts: dict[Any, list[Any]] = {}
    for mu in modes:
        key = None if mu is None else (round(mu.real, 6), round(mu.imag, 6))
        counts.setdefault(key, [0, mu])[0] += 1
    return max(counts.values(), key=lambda c: c[0])[1]


def infeasibility_reason(screens: Sequence[ModeScreen], tau_M: float, tau_m: float
                         ) -> str | None:
    """Why no triple of the feasibility grid can be certified, from exact facts, or None.

    Each screen is exact for its triple: a continuous-time loop that is not Hurwitz cannot be
    certified at any τ_M, and a synchronous period in ``(τ_m, τ_M]`` at which periodic sampling
    is unstable is an admissible sampling that does not converge.  When every triple fails one
    of the two, no method can certify any of them; the mode named is the one that blocks most
    triples.
    """
    unstable = [r for r in screens if r.abscissa >= 0]
    if len(unstable) == len(screens):
        return ("the continuous-time loop (tau_M -> 0) is unstable for every triple of the grid "
                f"(cbar from {GRID_CBAR[0]:g} to {GRID_CBAR[-1]:g}, lambda/theta from "
                f"{GRID_LAMBDA_RATIO[0]:g} to {GRID_LAMBDA_RATIO[-1]:g}): "
                f"{_mode_name(_most_common([r.abscissa_mode for r in unstable]))} blocks it")
    sampled = [r for r in screens if r.abscissa < 0]
    if all(_screened_out(r.abscissa, r.limit, tau_M, tau_m) for r in sampled):
        return (f"synchronous periodic sampling at a period up to tau_M = {tau_M:g} s is "
                f"unstable for every triple of the grid whose continuous-time loop is stable "
                f"({len(sampled)} of {len(screens)}): "
                f"{_mode_name(_most_common([r.limit_mode for r in sampled]))} blocks it")
    return None


def feasibility_grid(network: Network, tau_M: float, tau_m: float = 0.0
                     ) -> tuple[list[tuple[float, float, float]], list[ModeScreen]]:
    """The triples of the feasibility grid that pass the exact screen, most robust first, and
    the screen of every triple of the grid.

    A triple passes when its continuous-time loop is Hurwitz and synchronous periodic sampling
    is stable at every period of :data:`ROBUSTNESS_PERIODS` ``· τ_M`` up to ``τ_M`` (those in
    ``(τ_m, τ_M]`` are exact necessary conditions).  Order: the first unstable period (larger
    first; stable at every screened period counts as the largest), then the continuous-time
    abscissa (more negative first), then the grid order.
    """
    periods = [f * tau_M for f in ROBUSTNESS_PERIODS]
    passing, screens = [], []
    for tt in GRID_THETA_TAU:
        for ratio in GRID_LAMBDA_RATIO:
            for cbar in GRID_CBAR:
                theta = tt / tau_M
                r = screen_modes(network, theta, ratio * theta, cbar, tau_M, periods)
                screens.append(r)
                if not _screened_out(r.abscissa, r.limit, tau_M, tau_m):
                    passing.append((-r.limit, r.abscissa, len(screens),
                                    (theta, ratio * theta, cbar)))
    passing.sort()
    return [p[-1] for p in passing], screens


def _surrogate(abscissa, limit, tau_M, theta):
    """The search value of a candidate that is not certified, in ``(-3, -1)`` (every certified
    rate is >= 0): closer to stabilising (a smaller abscissa relative to θ: scaling θ and λ by
    the same factor scales time, and the abscissa with it), then a larger synchronous periodic
    limit relative to ``τ_M``, is better."""
    if abscissa >= 0:
        return -2.0 - (abscissa / theta) / (1.0 + abscissa / theta)
    ratio = min(limit / tau_M, SCREEN_PERIODS[-1] + 1.0)  # inf: beyond the screen's periods
    return -1.0 - 1.0 / (1.0 + ratio)


def _evaluate(network, theta, lam, cbar, tau_M, tau_m, method, best):
    """One candidate of :func:`tune`: ``(rate, abscissa, limit)``, where ``rate`` is that of
    :func:`_beats`, or ``-1.0`` without any LMI when :func:`screen` already rules it out (only
    asked while nothing is certified: afterwards a screened-out candidate cannot beat ``best``
    either, and gets ``None`` without a solve)."""
    abscissa, limit = screen(network, theta, lam, cbar, tau_M, tau_m)
    if _screened_out(abscissa, limit, tau_M, tau_m):
        return (-1.0 if best < 0 else None), abscissa, limit
    return _beats(network, theta, lam, cbar, tau_M, tau_m, method, best), abscissa, limit


def _evaluate_task(context, args):
    """One candidate of :func:`tune` as a campaign task (:class:`synth.campaign.Engine`)."""
    return _evaluate(*args)



_UNSET = object()


def tune(network: Network, tau_M: float, tau_m: float = 0.0, method: str = "wirtinger",
         budget: int = 24, start: Sequence[float] | None = None,
         time_limit: float | None = None, progress: Progress | None = None,
         max_tau: bool = False, jobs: int = 1, scheduler: str | None = None) -> TuneResult:
    """Search (θ, λ, c̄) maximising the certified decay rate at ``τ_M`` (module docstring).

    Parameters
    ----------
    method : str
        One of :data:`NETWORK_METHODS`.
    jobs : int
        Worker processes.  With more than one, the (up to 6) neighbours of a pattern-search
        step are evaluated at once, all against the best rate at the start of the step; the
        step then takes the first improving neighbour in the fixed order, exactly as the
        one-process search does (whose evaluations of the neighbours before that one see the
        same best rate).  Neighbours evaluated beyond it are discarded, so the result, the
        list of evaluated candidates and the budget count do not depend on ``jobs``.  The
        candidates are the tasks of a campaign engine (:class:`synth.campaign.Engine`): with
        ``jobs > 1`` a local Dask cluster of fresh worker processes (spawned, not forked: a
        fork taken while the solver's or BLAS's threads hold locks deadlocks the child), so a
        script calling ``tune(..., jobs > 1)`` needs the usual ``if __name__ == "__main__":``
        guard of :mod:`multiprocessing`.
    scheduler : str, optional
        Evaluate the candidates on the Dask scheduler at this address instead (default
        ``$DASK_SCHEDULER_ADDRESS`` when set); the result does not depend on it either.
    budget : int
        Number of gain triples that need an LMI.  Candidates that :func:`screen` rules out
        (continuous-time loop not Hurwitz, or synchronous periodic sampling unstable at a
        period in ``(τ_m, τ_M]``) cost no LMI and do not count, up to :data:`SCREEN_FACTOR`
        ``· budget`` of them.  While nothing is certified the search climbs the screen's
        surrogate (:func:`_surrogate`) instead of the rate, so that it walks from a start that
        does not stabilise the loop (on a directed ring, ``λ = 0.1 θ``) towards one that does.
    start : (θ, λ, c̄), optional
    time_limit : float, optional
        Seconds after which no new candidate is started; the best certified candidate found
        so far is then certified again and returned.
    progress : synth.progress.Progress, optional
        Advanced once per candidate; its status shows the best certified candidate so far.
    max_tau : bool
        Also bisect the winner's largest certified τ_M in its final certification.

    Raises
    ------
    CertificateError
        When no candidate could be certified (exit status 3 on the command line).
    """
    if method not in NETWORK_METHODS:
        raise InputError(f"unknown method {method!r} for a network (valid: "
                         f"{', '.join(NETWORK_METHODS)})")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"jobs must be an integer >= 1, got {jobs!r}")
    check_size(network, method)
    search = _Search(network, tau_M, tau_m, method, budget, time_limit, progress)
    theta0, lam0, cbar0 = start or (1.3 / tau_M, 0.13 / tau_M, 1.0)  # θτ_M = 1.3, λ = 0.1 θ
    point = [math.log(theta0), math.log(lam0 / theta0), math.log(cbar0)]

    from ..campaign import Engine, one_blas_thread

    # candidates evaluated here run with one BLAS thread, as on the workers: the same
    # arithmetic whatever ``jobs`` (see synth.campaign.one_blas_thread)
    limit, engine = cast(Any, one_blas_thread()), None
    try:
        best = search.score(point)
        if best < 0 and start is None:  # the classic start fails: the feasibility phase
            found = search.feasibility()
            if found is not None:
                best, point = found
        engine = Engine(jobs, scheduler, preload=(__name__,))
        best, point = search.walk(engine, point, best)
    finally:
        if engine is not None:
            engine.close()
        limit.unregister()
    if best < 0:
        raise CertificateError(search.failure())
    theta, lam, cbar = _gains_of(point)
    if progress is not None:
        progress.describe("tune: certifying the winner again")
    cert = certify_network(network, theta, lam, cbar, tau_M, tau_m, method, decay=True,
                           max_tau=max_tau, progress=progress, spectral_form="cheap",
                           decay_lower=best / (1 + IMPROVEMENT) if best > 0 else None)
    if not cert.certified:  # cannot happen unless the solver is not deterministic
        raise CertificateError("tune: the best candidate failed its final certification")
    return TuneResult({"theta": theta, "lambda": lam, "cbar": cbar},
                      cast(float, cert.decay_rate), cert,
                      search.evaluated, time.perf_counter() - search.t0, search.stopped)


def _gains_of(u):
    """The gains ``(θ, λ, c̄)`` of a point ``(log θ, log(λ/θ), log c̄)`` (λ at most 0.9 θ)."""
    theta, ratio, cbar = math.exp(u[0]), math.exp(u[1]), math.exp(u[2])
    return theta, theta * min(ratio, 0.9), cbar


def _key_of(u):
    """The cache key of a point (rounded to 6 digits)."""
    return tuple(round(v, 6) for v in u)


def _neighbours(point, step):
    """The (up to 6) neighbours of a pattern-search step, in the fixed order of :func:`tune`
    (``λ/θ`` kept at most 0.9)."""
    cands = []
    for k in range(3):
        for sign in (1, -1):
            cand = list(point)
            cand[k] += sign * step[k]
            if not (k == 1 and cand[1] > math.log(0.9)):
                cands.append(cand)
    return cands


class _Search:
    """The state of one :func:`tune` search: the scored candidates, the best value so far, the
    budget and why the search stopped."""

    def __init__(self, network, tau_M, tau_m, method, budget, time_limit, progress):
        self.t0 = time.perf_counter()
        self.network, self.tau_M, self.tau_m, self.method = network, tau_M, tau_m, method
        self.budget, self.time_limit, self.progress = budget, time_limit, progress
        self.cache, self.evaluated = {}, []
        self.best = -math.inf
        self.stopped = "converged"
        self.label = None
        self.reason: str | None = None      # why nothing can work (feasibility phase)
        self.passing: int | None = None     # grid triples that pass the exact screen
        self.tried = 0                      # of them, certified (or not) by the phase

    def failure(self):
        """The one-line error when nothing was certified: the counts, and why (exact facts of
        the feasibility grid, :func:`infeasibility_reason`) when it is known."""
        attempts = self.attempts()
        text = (f"tune: none of the {len(self.evaluated)} gain triples tried could be certified "
                f"at tau_M = {self.tau_M:g} s ({attempts} needed an LMI, "
                f"{len(self.evaluated) - attempts} were ruled out by the synchronous screen; "
                f"{self.stopped})")
        if self.reason is not None:
            return f"{text}: no triple of the grid can work: {self.reason}"
        if self.passing is not None:
            return (f"{text}; {self.passing} triples of the feasibility grid pass the exact "
                    f"screen and the {self.tried} most robust of them were not certified")
        return text

    def feasibility(self):
        """The feasibility phase (module docstring): ``(value, point)`` of the first certified
        triple of the ranked grid, or None (the reason, when exact facts give one, is kept
        for :meth:`failure`)."""
        candidates, screens = feasibility_grid(self.network, self.tau_M, self.tau_m)
        self.reason = infeasibility_reason(screens, self.tau_M, self.tau_m)
        self.passing = len(candidates)
        limit = max(1, int(FEASIBILITY_SHARE * self.budget))
        for theta, lam, cbar in candidates:
            if self.tried >= limit or self.spent() or self.out_of_time():
                break
            u = [math.log(theta), math.log(lam / theta), math.log(cbar)]
            if _key_of(u) in self.cache:
                continue
            self.tried += 1
            if self.progress is not None:
                self.progress.update(1, status=f"feasibility: theta = {theta:.4g}, lambda = "
                                     f"{lam:.4g}, cbar = {cbar:.4g}")
            if not _certifies(self.network, theta, lam, cbar, self.tau_M, self.tau_m,
                              self.method):
                a, h = screen(self.network, theta, lam, cbar, self.tau_M, self.tau_m)
                self.score(u, (-1.0, a, h))
                continue
            value = self.score(u)
            if value >= 0:
                return value, u
        return None

    def out_of_time(self):
        if self.time_limit is not None and time.perf_counter() - self.t0 >= self.time_limit:
            self.stopped = "time limit"
            return True
        return False

    def attempts(self):
        return sum(not e["screened"] for e in self.evaluated)

    def spent(self):
        """The budget is spent: ``budget`` candidates needed an LMI, or the screen alone
        rejected :data:`SCREEN_FACTOR` times as many (each costs milliseconds)."""
        return (self.attempts() >= self.budget
                or len(self.evaluated) - self.attempts() >= SCREEN_FACTOR * self.budget)

    def score(self, u, answer=_UNSET):
        """The search value of the point ``u`` (its certified rate, else the screen's
        surrogate), evaluated once."""
        key = _key_of(u)
        if key in self.cache:
            return self.cache[key]
        theta, lam, cbar = _gains_of(u)
        if answer is _UNSET:
            answer = _evaluate(self.network, theta, lam, cbar, self.tau_M, self.tau_m,
                               self.method, self.best)
        rate, abscissa, limit = answer
        screened = _screened_out(abscissa, limit, self.tau_M, self.tau_m)
        self.evaluated.append({"theta": theta, "lambda": lam, "cbar": cbar, "decay_rate": rate,
                               "screened": screened, "abscissa": abscissa,
                               "periodic_limit": _finite(limit)})
        if rate is None:
            value = -math.inf
        elif rate < 0:
            value = _surrogate(abscissa, limit, self.tau_M, theta)
        else:
            value = rate
        self.cache[key] = value
        if value > self.best:
            self.best = value
            if value >= 0:
                self.label = (f"best certified: {value:.4g} 1/s at theta = {theta:.4g}, "
                              f"lambda = {lam:.4g}, cbar = {cbar:.4g}")
        if self.progress is not None:
            self.progress.update(1, status=self.label or "none certified yet")
        return value

    def walk(self, engine, point, best):
        """The pattern search from ``point`` (whose value is ``best``): ``(best, point)``."""
        step = [0.5, 0.5, 0.5]
        parallel = engine.dask is not None
        while max(step) > 0.05:
            if self.spent():
                self.stopped = "budget"
                break
            if self.out_of_time():
                break
            cands = _neighbours(point, step)
            speculative = self.speculate(engine, cands) if parallel else {}
            moved = self.first_better(cands, speculative, best, parallel)
            if moved is None:
                step = [s / 2 for s in step]
            else:
                best, point = moved
        return best, point

    def speculate(self, engine, cands):
        """Evaluate the step's new neighbours at once (see ``jobs`` of :func:`tune`)."""
        fresh, seen = [], set()
        for cand in cands:
            key = _key_of(cand)
            if key not in self.cache and key not in seen:
                seen.add(key)
                fresh.append(cand)
        args = [(self.network, *_gains_of(c), self.tau_M, self.tau_m, self.method, self.best)
                for c in fresh]
        answers = engine.map(_evaluate_task, None, args, name="synth tune")
        return {_key_of(cand): answer for cand, answer in zip(fresh, answers)}

    def first_better(self, cands, speculative, best, parallel):
        """``(value, point)`` of the first neighbour that improves on ``best``, in order;
        None when none does (or the budget or the time runs out first)."""
        for cand in cands:
            if self.spent() or (not parallel and self.out_of_time()):
                break
            val = self.score(cand, speculative.get(_key_of(cand), _UNSET))
            if val > best:
                return val, cand
        return None
