"""The verifier's primitives: strict conditions checked with a margin above the rounding error.

A strict condition (``Φ ≺ 0``, ``P ≻ 0``) must hold with a relative margin above
``max(VERIFY_TOLERANCE, rounding bound)`` (:func:`negative_definite`, :func:`rounding_bound`:
the error of the computed eigenvalue of the assembled matrix); a non-strict ``W ⪰ 0`` is proved,
or made certain by a shift of at most three rounding bounds that the strict LMI must then absorb
(:func:`semidefinite_part`).  :func:`verdict` turns a list of :class:`Check` into a
:class:`Verification` whose outcome is a :class:`synth.certify.outcome.CertificateStatus`: a
margin that is positive but not above its tolerance is ``MARGIN_BELOW_TOLERANCE`` ("not
certified (margin below tolerance)"); only ``CERTIFIED`` is "certified".
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .outcome import CertificateStatus

__all__ = ["Check", "Verification", "rounding_bound", "negative_definite",
           "negative_definite_stack", "positive_definite", "semidefinite_part", "verdict",
           "VERIFY_TOLERANCE", "EPS", "ROUNDING_CONSTANT"]

#: Machine epsilon of IEEE double precision (``2^-52``; the unit roundoff is ``EPS / 2``).
EPS = float(np.finfo(float).eps)
#: Floor of the relative margin every strict condition must exceed in the re-verification:
#: ``λ_max(Φ) < -tol ||Φ||₂`` for an LMI ``Φ ≺ 0``, ``λ_min(P) > tol ||P||₂`` for ``P ≻ 0``.
#: The tolerance actually demanded is the larger of this floor and the rounding bound
#: :func:`rounding_bound` of the condition (relative to the same norm), which is what
#: soundness needs: a computed margin above it proves the condition in exact arithmetic.  The
#: floor exceeds that bound for every LMI the toolkit builds as long as its terms do not cancel
#: by more than a factor 3700 (``4 · 300 · ε = 2.7e-13`` for the largest monolithic LMI of
#: :data:`synth.certify.network.MONOLITHIC_LIMIT` = 300 rows), so that no verdict hangs on the last
#: bits of a solver's output; where the terms cancel more, the computed bound takes over.
VERIFY_TOLERANCE = 1e-9
#: Constant of :func:`rounding_bound`: twice the sum of the first-order constants of the
#: assembly (``rows`` for products of inner dimension at most ``rows``, ``rows`` more for the
#: sums of at most that many terms) and of the symmetric eigensolver (``rows``), over ``ε``
#: rather than the unit roundoff ``ε/2``: ``2 · 3 · rows · (ε/2) <= 4 · rows · ε`` rounded up.
ROUNDING_CONSTANT = 4.0


# --------------------------------------------------------------- strict conditions, verified
def rounding_bound(rows: int, scale: float) -> float:
    """A bound on the error of a computed extreme eigenvalue of an assembled symmetric matrix.

    ``|λ̃ - λ| <= ROUNDING_CONSTANT · rows · ε · scale`` for a matrix of ``rows`` rows that is a
    sum of at most ``2 rows`` products of inner dimension at most ``rows``, whose factors'
    Frobenius norms multiply to at most ``scale`` in total (``scale >= Σ_t Π ||factor||_F``),
    its eigenvalues computed by LAPACK's symmetric solver (:func:`numpy.linalg.eigvalsh`).

    Notes
    -----
    Assembly: a computed product obeys ``|fl(AB) - AB| <= γ_k |A||B|`` entrywise with
    ``γ_k = k u / (1 - k u)`` (Higham, *Accuracy and Stability of Numerical Algorithms*, 2002,
    eq. (3.13)), so ``||fl(AB) - AB||_F <= γ_k ||A||_F ||B||_F``; summing ``t`` terms adds
    ``γ_t`` of their sum.  Eigenvalues: the symmetric eigensolver is backward stable, the
    computed values being exact eigenvalues of ``X̃ + F`` with ``||F||₂ <= p(rows) ε ||X̃||₂``
    (LAPACK Users' Guide, 3rd ed., §4.7; ``p(rows) = rows`` here).  Weyl's inequality adds the
    two; :data:`ROUNDING_CONSTANT` covers the constants.
    """
    return ROUNDING_CONSTANT * max(int(rows), 1) * EPS * float(scale)


@dataclass(frozen=True)
class Check:
    """One strict condition of a re-verification, with its margin and tolerance.

    Attributes
    ----------
    name : str
        The condition, as the reports name it (e.g. ``"flow LMI at node 3"``).
    margin : float
        ``-λ_max(X) / ||X||₂`` for ``X ≺ 0`` (``λ_min / ||X||₂`` for ``X ≻ 0``); ``-inf`` for
        non-finite data.
    tolerance : float
        The relative margin the condition must exceed: ``max(VERIFY_TOLERANCE,
        rounding_bound(rows, scale) / ||X||₂)``.
    """

    name: str
    margin: float
    tolerance: float

    @property
    def passed(self) -> bool:
        """The condition is proved: the margin exceeds the tolerance."""
        return self.margin > self.tolerance

    @property
    def failed(self) -> bool:
        """The condition is refuted: the computed margin is below minus the tolerance."""
        return self.margin <= -self.tolerance


def negative_definite(name: str, X: ArrayLike, scale: float | None = None) -> Check:
    """Check ``X ≺ 0`` strictly, with a margin relative to ``||X||₂``.

    Parameters
    ----------
    name : str
    X : ndarray, shape (m, m)
        Symmetric or Hermitian (symmetrised here).
    scale : float, optional
        ``Σ_t Π ||factor||_F`` over the products ``X`` was assembled from
        (:func:`rounding_bound`); default ``||X||_F`` (a stored matrix, no assembly).

    Returns
    -------
    Check
        Passed when ``-λ_max(X) / ||X||₂ > max(VERIFY_TOLERANCE, rounding_bound(m, scale) /
        ||X||₂)``.  A zero matrix is not negative definite (margin 0).
    """
    X = np.asarray(X)
    if X.size == 0:
        return Check(name, math.inf, VERIFY_TOLERANCE)
    if not np.all(np.isfinite(X)):
        return Check(name, -math.inf, VERIFY_TOLERANCE)
    X = (X + X.conj().T) / 2
    eig = np.linalg.eigvalsh(X)
    norm = float(max(abs(eig[0]), abs(eig[-1])))
    if norm == 0.0:
        return Check(name, 0.0, VERIFY_TOLERANCE)
    terms = max(float(np.linalg.norm(X)) if scale is None else float(scale), norm)
    tolerance = max(VERIFY_TOLERANCE, rounding_bound(X.shape[0], terms) / norm)
    return Check(name, float(-eig[-1] / norm), float(tolerance))


def negative_definite_stack(names: Sequence[str], Xs: ArrayLike,
                            scales: Sequence[float] | NDArray[np.float64]) -> list[Check]:
    """:func:`negative_definite` of every matrix of the stack ``Xs`` (shape ``(k, m, m)``),
    with one eigenvalue call for all of them; ``names[i]`` and ``scales[i]`` as there."""
    Xs = np.asarray(Xs)
    if not np.all(np.isfinite(Xs)):
        return [negative_definite(name, X, s) for name, X, s in zip(names, Xs, scales)]
    eig = np.linalg.eigvalsh((Xs + np.swapaxes(Xs, 1, 2).conj()) / 2)
    norms = np.maximum(np.abs(eig[:, 0]), np.abs(eig[:, -1]))
    out = []
    for name, top, norm, s in zip(names, eig[:, -1], norms, scales):
        if norm == 0.0:
            out.append(Check(name, 0.0, VERIFY_TOLERANCE))
            continue
        tolerance = max(VERIFY_TOLERANCE, rounding_bound(Xs.shape[1], max(s, norm)) / norm)
        out.append(Check(name, float(-top / norm), float(tolerance)))
    return out


def positive_definite(name: str, X: ArrayLike, scale: float | None = None) -> Check:
    """Check ``X ≻ 0`` strictly: :func:`negative_definite` of ``-X`` (margin
    ``λ_min(X) / ||X||₂``, i.e. the inverse condition number of a positive definite X)."""
    return negative_definite(name, -np.asarray(X), scale)


def semidefinite_part(name: str, W: ArrayLike
                      ) -> tuple[NDArray[np.float64] | None, Check | None]:
    """Decide the non-strict ``W ⪰ 0``: ``(W', None)`` with ``W' ⪰ 0`` proved, or
    ``(None, check)`` with the failed :class:`Check`.

    A computed ``λ̃_min >= b`` (``b = rounding_bound(m, ||W||_F)``) proves ``W ⪰ 0``: then
    ``W' = W``.  For ``-b <= λ̃_min < b`` the eigenvalues cannot decide, and ``W' = W + s I``
    with ``s = 2b - λ̃_min`` (at most ``3b``) is positive semidefinite for certain
    (``λ_min(W') >= λ̃_min - b + s - b``, the last ``b`` for the rounding of the sum); the
    caller checks its strict conditions with ``W'`` instead of ``W``, so the shift must be
    absorbed by their margins.  ``λ̃_min < -b`` refutes ``W ⪰ 0``.
    """
    W = np.atleast_2d(np.asarray(W, dtype=float))
    if not np.all(np.isfinite(W)):
        return None, Check(name + " positive semidefinite", -math.inf, VERIFY_TOLERANCE)
    W = (W + W.T) / 2
    norm = float(np.linalg.norm(W))
    if norm == 0.0:
        return W, None
    b = rounding_bound(W.shape[0], norm)
    lam = float(np.linalg.eigvalsh(W)[0])
    if lam >= b:
        return W, None
    if lam < -b:
        return None, Check(name + " positive semidefinite", lam / norm, b / norm)
    return W + (2 * b - lam) * np.eye(W.shape[0]), None


@dataclass
class Verification:
    """The verdict of a re-verification.

    Attributes
    ----------
    outcome : CertificateStatus
        ``CERTIFIED`` when every check passed, ``NOT_CERTIFIED`` when one is refuted (or the
        data are malformed), ``MARGIN_BELOW_TOLERANCE`` otherwise.
    margin : float or None
        The smallest relative margin over the checks.
    detail : str
        The first refuted check, or the first undecided one, with its margin and tolerance.
    checks : list of Check
    values : dict
        The values checked (with the exact structural zeros and the semidefinite shifts of
        :func:`semidefinite_part` applied).
    """

    outcome: CertificateStatus
    margin: float | None
    detail: str = ""
    checks: list[Check] = field(default_factory=list)
    values: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        return self.outcome is CertificateStatus.CERTIFIED

    @property
    def message(self) -> str:
        return self.outcome.message(self.detail)


def verdict(checks: Iterable[Check], values: dict[str, Any] | None = None,
            refuted: Iterable[Check] = ()) -> Verification:
    """The :class:`Verification` of a list of :class:`Check` (``refuted``: checks that failed
    outright, e.g. of :func:`semidefinite_part`, which come first)."""
    checks = list(refuted) + list(checks)
    values = {} if values is None else values
    if not checks:
        return Verification(CertificateStatus.NOT_CERTIFIED, None, "no condition to check",
                            checks, values)
    smallest = min(c.margin for c in checks)
    margin = float(smallest) if math.isfinite(smallest) else None
    for c in checks:
        if c.failed:
            return Verification(CertificateStatus.NOT_CERTIFIED, margin,
                                f"{c.name} fails (relative margin {c.margin:.3g})", checks,
                                values)
    for c in checks:
        if not c.passed:
            return Verification(CertificateStatus.MARGIN_BELOW_TOLERANCE, margin,
                                f"{c.name}: relative margin {c.margin:.3g} <= tolerance "
                                f"{c.tolerance:.3g}", checks, values)
    return Verification(CertificateStatus.CERTIFIED, margin, "", checks, values)


class _Malformed(Exception):
    """Raised inside the verifiers for certificate data of the wrong shape or not finite;
    :func:`verify_values` turns it into a ``NOT_CERTIFIED`` verdict (never seen by a user)."""


def _malformed(why: str, values: dict[str, Any] | None = None) -> Verification:
    return Verification(CertificateStatus.NOT_CERTIFIED, None, f"malformed certificate ({why})",
                        [], {} if values is None else values)



def _finite_matrix(value: ArrayLike, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    M = np.asarray(value, dtype=float)
    if M.shape != shape:
        raise _Malformed(f"{name} has shape {M.shape}, expected {shape}")
    if not np.all(np.isfinite(M)):
        raise _Malformed(f"{name} is not finite")
    return M

