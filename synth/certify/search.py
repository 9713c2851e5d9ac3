"""The monolithic certificate of a :class:`synth.certify.loop.SampledDataSystem` and the searches
built on it: :func:`certify` (one τ_M and α; solved once per problem, re-verified by
:func:`synth.certify.verify.verify_values`), the bisections :func:`max_tau_M` and
:func:`decay_rate`, and the input-to-state certificates behind :func:`ultimate_bound`.

Methods (``method=`` registry :data:`synth.certify.verify.METHODS`): the Lyapunov–Krasovskii
ones of :mod:`synth.certify.lkf` and the clock-dependent one of :mod:`synth.certify.clock`.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from ..cache import LRUCache
from ..exceptions import InputError
from .clock import _clock_problem, _set_clock
from .lkf import _lkf_problem, _set_lkf
from .lmi import _parameters
from .loop import SampledDataSystem
from .outcome import Certificate, CertificateStatus, _solver_outcome
from .verify import METHODS, _verify

if TYPE_CHECKING:
    from ..progress import Progress

__all__ = ["certify", "max_tau_M", "decay_rate", "input_certificates", "ultimate_bound",
           "INPUT_RATE_FRACTIONS", "LARGE_LMI"]

#: Clarabel splits a large sparse LMI along its chordal cliques.  From this LMI size on, the
#: non-compact form (clique overlaps kept as separate cone entries) is used: it is faster on large
#: loops (the 207 x 207 LMI of the N = 30 cyclic benchmark: 94 s instead of 112 s) and slower on
#: mid-sized ones (the 92 x 92 whole default loop: 38 s instead of 32 s for its τ_M bisection).
#: Solutions are re-verified either way, so the choice affects only speed.
LARGE_LMI = 150


def _validate(system, tau_M, tau_m, method, alpha):
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (valid: {', '.join(METHODS)})")
    if not (np.isfinite(tau_M) and tau_M > 0):
        raise InputError(f"tau_M must be finite and > 0, got {tau_M!r}")
    if not (np.isfinite(tau_m) and 0 <= tau_m < tau_M):
        raise InputError(f"need 0 <= tau_m < tau_M, got tau_m = {tau_m!r}, tau_M = {tau_M!r}")
    if not (np.isfinite(alpha) and alpha >= 0):
        raise InputError(f"the decay rate must be finite and >= 0, got {alpha!r}")
    if method == "clock" and system.L != 1:
        raise InputError(f"method 'clock' needs a single clock (synchronous sampling); the "
                         f"system has {system.L} clocks")


def _problem(system, method, with_input=False, segments=32):
    """Build the cvxpy problem once; τ-dependent coefficients are Parameters (DPP)."""
    par = _parameters()
    if method == "clock":
        return _clock_problem(system, par, segments)
    return _lkf_problem(system, method, with_input, par)


def _set(built, tau_M, tau_m, alpha):
    """Set the Parameters of a built problem for ``(τ_M, τ_m, α)``."""
    if built["method"] == "clock":
        _set_clock(built, tau_M, tau_m, alpha)
        return
    _set_lkf(built, tau_M, alpha)


def _solve(built):
    import cvxpy as cp

    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            settings = ({"chordal_decomposition_compact": False}
                        if built.get("m", 0) >= LARGE_LMI else {})
            # warm_start=False: a re-used Clarabel solver object makes the answer depend on
            # the previous solves (see synth.certify.split._solve_fresh)
            built["problem"].solve(solver=cp.CLARABEL, warm_start=False, **settings)
        status = built["problem"].status
    except cp.error.SolverError as exc:
        status = f"solver_error: {str(exc).splitlines()[0]}"
    return status, time.perf_counter() - start


# ------------------------------------------------------------------------------ public API
#: Built problems by the content of the system (:meth:`SampledDataSystem.signature`) and the
#: options, the least recently used dropped (:class:`synth.cache.LRUCache`).  Each problem is
#: compiled once (DPP) and re-solved with new τ_M and α.  Measured (a loaded 2-core machine):
#: the clock bisection of the standard benchmark (32 segments) 3.6 s with the cache, 28 s
#: without; the default example's largest τ_M at (13, 1.2, 1) 1.4 s against 3.8 s; the
#: wirtinger bisection of the benchmark 1.4 s either way (its compile is cheap).  Hashing the
#: matrices costs microseconds per call.
#: Sixteen problems are kept (a network's distinct blocks, times the methods and options in use).
_CACHE: LRUCache[dict[str, Any]] = LRUCache(16)


def _built(system, method, with_input, segments):
    key = (system.signature(), method, bool(with_input), int(segments) if method == "clock"
           else None)
    return _CACHE.get(key, lambda: _problem(system, method, with_input, segments))


def certify(system: SampledDataSystem, tau_M: float, tau_m: float = 0.0, method: str = "wirtinger",
            alpha: float = 0.0, segments: int = 32, with_input: bool = False) -> Certificate:
    """Certify exponential stability (rate ``alpha``) of ``system`` for intervals up to ``tau_M``.

    Parameters
    ----------
    system : SampledDataSystem
    tau_M : float
        Largest sampling interval of every clock.
    tau_m : float, optional
        Smallest interval (used by ``"clock"``; the LKF methods hold for any ``tau_m >= 0``).
    method : {"jensen", "wirtinger", "looped", "clock"}
    alpha : float, optional
        Decay rate to certify (``V̇ + 2αV <= 0``).
    segments : int, optional
        Grid of the ``"clock"`` method.
    with_input : bool, optional
        Also bound the effect of the input ``w`` (dissipation ``V̇ + 2αV <= μ ||w||²``,
        minimising μ); needs ``alpha > 0`` for an ultimate bound.

    Returns
    -------
    Certificate
        ``certified`` is True only after the independent verification passed.
    """
    _validate(system, tau_M, tau_m, method, alpha)
    if with_input and method in ("looped", "clock"):
        raise InputError("the input certificate is implemented for the jensen and wirtinger "
                         "methods")
    built = _built(system, method, with_input, segments)
    _set(built, tau_M, tau_m, alpha)
    seconds = 0.0
    if with_input:
        status, seconds = _solve({"problem": built["minimise"], "m": built["m"]})
        mu_star = built["x"].value[built["mu_index"]] if built["x"].value is not None else None
        if status != "optimal" or mu_star is None or not np.isfinite(mu_star):
            outcome, message = _solver_outcome(status)
            return Certificate(False, method, tau_M, tau_m, alpha, None, message, seconds,
                               outcome=outcome)
        # stage 2 asks for μ <= 1.2 μ*: a 20 % allowance leaves the interior-point solution a
        # margin to verify (at μ = μ* the LMI is singular); 1e-12 keeps the bound positive
        built["par"]["mu_bound"].value = max(1.2 * float(mu_star), 1e-12)
    status, more = _solve(built)
    seconds += more
    if status != "optimal":
        outcome, message = _solver_outcome(status)
        return Certificate(False, method, tau_M, tau_m, alpha, None, message, seconds,
                           outcome=outcome)
    check = _verify(system, built, tau_M, tau_m, alpha)
    if not check.ok:
        detail = "the solution failed the independent verification" + (
            f" ({check.detail})" if check.detail else "")
        if check.outcome is CertificateStatus.MARGIN_BELOW_TOLERANCE:
            detail = check.detail
        return Certificate(False, method, tau_M, tau_m, alpha, check.margin,
                           check.outcome.message(detail), seconds, check.values,
                           outcome=check.outcome)
    return Certificate(True, method, tau_M, tau_m, alpha, check.margin,
                       CertificateStatus.CERTIFIED.message(), seconds, check.values,
                       check.values.get("mu"), outcome=CertificateStatus.CERTIFIED)


def _report(progress, status):
    if progress is not None:
        progress.update(1, status=status)


def _largest_certified(check: Callable[[float], Certificate], lo: float, lo_cert: Certificate,
                       hi: float, *, growth: float, rel_tol: float, max_steps: int,
                       ceiling: float = math.inf, floor: float = 0.0, quantity: str,
                       unit: str, progress: Progress | None) -> tuple[float, Certificate]:
    """The bracket-then-bisect search of :func:`max_tau_M` and :func:`decay_rate`.

    ``check(lo)`` is certified (``lo_cert``).  First ``hi`` is multiplied by ``growth`` until
    ``check(hi)`` fails (the search gives up growing and returns the last certified value once
    ``hi`` exceeds ``ceiling``); then the bracket ``[lo, hi]`` is halved until
    ``hi - lo <= rel_tol max(lo, floor)``.  At ``lo = 0`` (only ``α = 0`` certified) the trial
    point is ``hi / 4``, a geometric approach to 0, and the search stops below ``hi = 1e-8``.
    At most ``max_steps`` certificates are solved in all; every value returned was certified.
    """
    steps = 0
    while steps < max_steps:  # grow until not certified
        cert = check(hi)
        steps += 1
        _report(progress, f"{quantity} in [{lo:.4g}, >{hi:.4g}] {unit}")
        if not cert.certified:
            break
        lo, lo_cert, hi = hi, cert, hi * growth
        if hi > ceiling:
            return lo, lo_cert
    while hi - lo > rel_tol * max(lo, floor) and steps < max_steps:
        mid = (lo + hi) / 2 if lo > 0 else hi / 4
        cert = check(mid)
        steps += 1
        if cert.certified:
            lo, lo_cert = mid, cert
        else:
            hi = mid
        _report(progress, f"{quantity} in [{lo:.4g}, {hi:.4g}] {unit}")
        if lo == 0 and hi < 1e-8:  # only α = 0: the rate is 0 to every useful precision
            break
    return lo, lo_cert


def max_tau_M(system: SampledDataSystem, tau_m: float = 0.0, method: str = "wirtinger",
              alpha: float = 0.0, hi: float | None = None, rel_tol: float = 1e-3,
              segments: int = 32, max_steps: int = 40, start: float | None = None,
              progress: Progress | None = None) -> tuple[float | None, Certificate | None]:
    """The largest certified ``τ_M`` (bisection; every reported value was itself verified).

    Parameters
    ----------
    start : float, optional
        An interval believed certifiable (e.g. the τ_M just certified): the search starts
        there instead of at a small multiple of the fastest time constant.  It is certified
        again like every other point, so a wrong hint costs time, never soundness.
    progress : synth.progress.Progress, optional
        Advanced once per LMI solved, with the current bracket as its status.

    Returns
    -------
    tau : float or None
        None when nothing above ``tau_m`` could be certified.
    certificate : Certificate or None
    """
    # start from a small interval (relative to the fastest dynamics), grow if needed
    scale = 1.0 / max(cast(float, np.linalg.norm(system.flow, 2)), 1e-12)
    cert: Certificate | None = None
    if start is not None and start > tau_m:
        lo = float(start)
        cert = certify(system, lo, tau_m, method, alpha, segments)
        _report(progress, f"tau_M >= {lo:.4g} s?")
    if cert is None or not cert.certified:
        lo = max(tau_m * 1.001, 0.01 * scale)
        for _ in range(4):
            cert = certify(system, lo, tau_m, method, alpha, segments)
            _report(progress, f"tau_M >= {lo:.4g} s?")
            if cert.certified:
                break
            lo *= 10
        else:
            return None, None
    assert cert is not None   # certified above
    return _largest_certified(lambda tau: certify(system, tau, tau_m, method, alpha, segments),
                              lo, cert, hi or 2 * lo, growth=2.0, rel_tol=rel_tol,
                              max_steps=max_steps, ceiling=1e6, quantity="tau_M", unit="s",
                              progress=progress)


def decay_rate(system: SampledDataSystem, tau_M: float, tau_m: float = 0.0,
               method: str = "wirtinger", rel_tol: float = 2e-2, segments: int = 32,
               max_steps: int = 30, lower: float | None = None, progress: Progress | None = None
               ) -> tuple[float | None, Certificate | None]:
    """The largest certified decay rate α at ``tau_M`` (bisection); ``(0.0, cert)`` if only
    stability (α = 0) is certified, ``(None, cert)`` if not even that.

    Parameters
    ----------
    lower : float, optional
        A rate believed certifiable (e.g. the best rate found so far by a tuner): tried first
        and, when certified, the bracket starts there.  Certified again like every other point.
    progress : synth.progress.Progress, optional
        Advanced once per LMI solved, with the current bracket as its status.
    """
    lo_cert: Certificate | None = None
    if lower is not None and lower > 0:
        cert = certify(system, tau_M, tau_m, method, float(lower), segments)
        _report(progress, f"alpha >= {lower:.4g} 1/s?")
        if cert.certified:
            lo, lo_cert, hi = float(lower), cert, 1.5 * float(lower)
    if lo_cert is None:
        cert0 = certify(system, tau_M, tau_m, method, 0.0, segments)
        _report(progress, "stable?")
        if not cert0.certified:
            return None, cert0
        lo, lo_cert = 0.0, cert0
        hi = 1.0
    return _largest_certified(lambda a: certify(system, tau_M, tau_m, method, a, segments),
                              lo, lo_cert, hi, growth=4.0, rel_tol=rel_tol, max_steps=max_steps,
                              floor=1e-9, quantity="alpha", unit="1/s", progress=progress)


#: Fractions of the certified decay rate at which :func:`input_certificates` seeks the
#: input-to-state certificates (a coarse grid: μ/α is flat near its minimum).
INPUT_RATE_FRACTIONS = (0.1, 0.3, 0.5, 0.7, 0.9)


def input_certificates(system: SampledDataSystem, tau_M: float, tau_m: float = 0.0,
                       method: str = "wirtinger",
                       alphas: Sequence[float] | NDArray[np.float64] | None = None
                       ) -> tuple[float | None, Certificate | None,
                                  list[tuple[float, Certificate]]]:
    """Certificates of ``V̇ + 2αV <= μ ||w||²`` (``with_input=True``) on a grid of rates α.

    Returns ``(rate, decay_certificate, pairs)``: the certified decay rate (bisection to 10 %)
    with its certificate, and ``(α, certificate)`` for every α of ``alphas`` (default:
    :data:`INPUT_RATE_FRACTIONS` of that rate) certified with a finite μ — none when no
    positive rate is certified.
    """
    rate, cert = decay_rate(system, tau_M, tau_m, method, rel_tol=0.1)
    if not rate:
        return rate, cert, []
    pairs: list[tuple[float, Certificate]] = []
    for a in (alphas if alphas is not None else rate * np.array(INPUT_RATE_FRACTIONS)):
        c = certify(system, tau_M, tau_m, method, float(a), with_input=True)
        if c.certified and c.mu is not None:
            pairs.append((float(a), c))
    return rate, cert, pairs


def ultimate_bound(system: SampledDataSystem, tau_M: float, delta0: float, tau_m: float = 0.0,
                   method: str = "wirtinger",
                   alphas: Sequence[float] | NDArray[np.float64] | None = None
                   ) -> tuple[float | None, Certificate | None]:
    """A certified bound on ``limsup Σ_i ||ξ_{g_i}(t)||`` for ``||w(t)|| <= δ0``.

    With ``V̇ + 2αV <= μ ||w||²`` and the normalisation ``P ⪰ S^T S`` (S stacks the output
    groups), ``V(t) <= e^{-2αt} V(0) + μ δ0²/(2α)`` so ultimately ``||S ξ||² <= μ δ0²/(2α)`` and
    ``Σ_i ||ξ_{g_i}|| <= sqrt(#groups) sqrt(μ/(2α)) δ0``.  α is searched on a grid
    (:func:`input_certificates`).

    Returns
    -------
    bound : float or None
    certificate : Certificate or None
    """
    if not (np.isfinite(delta0) and delta0 >= 0):
        raise InputError(f"delta0 must be finite and >= 0, got {delta0!r}")
    groups = system.output_groups or [np.arange(system.n)]
    rate, cert, pairs = input_certificates(system, tau_M, tau_m, method, alphas)
    if not rate:
        return None, cert
    best: tuple[float | None, Certificate | None] = (None, None)
    S = np.zeros((sum(len(g) for g in groups), system.n))
    row = 0
    for g in groups:
        for idx in g:
            S[row, idx] = 1.0
            row += 1
    for a, c in pairs:
        P = c.values["P"]
        # ||S ξ||² <= λ_max(S P^{-1} S^T) ξ^T P ξ
        kappa = float(np.linalg.eigvalsh(S @ np.linalg.solve(P, S.T))[-1])
        bound = math.sqrt(len(groups)) * math.sqrt(kappa * max(c.mu or 0.0, 0.0) / (2 * a)) * delta0
        if best[0] is None or bound < best[0]:
            best = (bound, c)
    return best
