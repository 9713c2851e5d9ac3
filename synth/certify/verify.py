"""The independent re-verification of a monolithic certificate (:func:`verify_values`): every
condition of its method assembled again in numpy from the certificate's numbers, not from the
solver's data, and checked strictly with the margins of :mod:`synth.certify.checks`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .checks import Verification, _Malformed, _malformed
from .clock import _clock_solution, _verify_clock
from .lkf import _lkf_solution, _verify_lkf
from .loop import SampledDataSystem

if TYPE_CHECKING:
    from .outcome import Certificate

__all__ = ["METHODS", "verify_values", "verify_certificate"]

#: The monolithic methods (the ``method=`` registry of :func:`synth.certify.search.certify`).
METHODS = ("jensen", "wirtinger", "looped", "clock")


def _solution(system, built):
    """The solver's values as numpy arrays (the names of :func:`verify_values`), or None when
    one is missing."""
    if built["method"] == "clock":
        return _clock_solution(built)
    return _lkf_solution(system, built)


def verify_values(system: SampledDataSystem, method: str, values: dict[str, Any], tau_M: float,
                  tau_m: float = 0.0, alpha: float = 0.0) -> Verification:
    """Re-verify a certificate of :func:`synth.certify.search.certify` from its numbers alone.

    Every condition of the package docstring is assembled again in numpy from ``values`` (not
    from the solver's data) and checked strictly, with the margin of
    :func:`synth.certify.checks.negative_definite` (tolerance ``max(VERIFY_TOLERANCE, rounding_bound
    / ||X||)``):

    * jensen, wirtinger: ``P ≻ 0``; every ``W_l ⪰ 0``
      (:func:`synth.certify.checks.semidefinite_part`: proved, or shifted by at most three
      rounding bounds); the LMI ``Φ ≺ 0`` (with ``-μ J_w^T J_w`` when
      ``values`` holds ``mu``);
    * looped: the same ``P ≻ 0``, ``W_l ⪰ 0``, ``U_l ⪰ 0``, the ``2^L`` vertex LMIs ``≺ 0`` and
      the positivity ``[[P, N], [N^T, S/τ_M + e^{-2ατ_M} U/τ_M²]] ≻ 0``;
    * clock: ``P(d_j) ≻ 0`` at every node (then ``V >= c ||ζ||²`` with ``c = min_j
      λ_min(P(d_j)) > 0``: ``λ_min`` is concave and 𝒫 affine between nodes); the flow LMI at
      both ends of every segment ``≺ 0``; the jump ``J P(d_j) J - P(0) ≺ 0`` (strict, so that
      the non-strict ``⪯`` of the theorem is proved) at every node ``j >= 1`` from the node at
      or below ``τ_m`` on; and, when that node is node 0 (``τ_m < τ_M / K``),
      ``J P(0) J ⪯ P(0)``, which holds exactly once the ``ξz`` block of ``P(0)`` is zero: the
      verifier sets it to zero (the solver imposed it) and checks every other condition with
      that ``P(0)``.

    Parameters
    ----------
    system : SampledDataSystem
    method : str
        One of :data:`METHODS`.
    values : dict
        ``P``, ``W`` (one ``p x p`` matrix per clock, zero outside its components), for looped
        also ``N``, ``S``, ``U`` per clock, optionally ``mu``; for clock ``P_nodes`` (the
        ``K + 1`` node matrices, ``K`` the segments).
    tau_M, tau_m, alpha : float

    Returns
    -------
    Verification
    """
    try:
        if method == "clock":
            return _verify_clock(system, values, tau_M, tau_m, alpha)
        if method not in METHODS:
            return _malformed(f"unknown method {method!r}")
        return _verify_lkf(system, method, values, tau_M, alpha)
    except _Malformed as exc:
        return _malformed(str(exc), values)
    except (KeyError, TypeError, IndexError) as exc:  # a missing value, or not an array
        return _malformed(f"{type(exc).__name__}: {exc}", values)


def verify_certificate(system: SampledDataSystem, cert: Certificate) -> Verification:
    """:func:`verify_values` of a :class:`synth.certify.outcome.Certificate` (its method, values,
    τ_M, τ_m, α)."""
    return verify_values(system, cert.method, cert.values, cert.tau_M, cert.tau_m, cert.alpha)


def _verify(system, built, tau_M, tau_m, alpha):
    """:func:`verify_values` of the solver's solution in ``built``."""
    values = _solution(system, built)
    if values is None:
        return _malformed("the solver returned no values")
    return verify_values(system, built["method"], values, tau_M, tau_m, alpha)
