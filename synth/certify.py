"""Certificates of exponential stability under asynchronous sampling, far less conservative
than Theorem 24 — LMIs in cvxpy, solved with Clarabel, every solution re-verified.

For a :class:`synth.sampled.SampledDataSystem` (``ξ̇ = 𝒜ξ + Gz + Dw``, ``ż_l = E_lξ + F_lz``,
``z_l`` reset to 0 at each instant of clock ``li``, intervals at most ``τ_M``, clocks
independent), write ``ζ = [ξ; z]``, ``ξ̇ = M_ξ ζ``, ``ż = M_z ζ`` and let ``s_l`` be the time since
clock ``li``'s last instant and ``d_l`` the time to its next one.  Each method builds a functional
``V >= ||ξ||²_P`` that never jumps up at a reset and proves ``V̇ + 2αV <= 0`` between resets,
hence ``||ξ(t)|| <= c e^{-αt} ||ξ(0)||`` whatever the (independent) sampling sequences.

Methods (``method=`` registry :data:`METHODS`)
----------------------------------------------
``"jensen"`` — input-delay Lyapunov–Krasovskii functional with Jensen's inequality
    [Fri04]_, [FSR04]_: ``V = ξ^T P ξ + Σ_l ∫_{t-τ_M}^t e^{2α(σ-t)} (σ - t + τ_M)
    ż_l^T R_l ż_l dσ`` (``P ≻ 0``, ``R_l ⪰ 0``; continuous), whose derivative has
    ``τ_M ż_l^T R_l ż_l - ∫_{t-τ_M}^t e^{2α(σ-t)} ż_l^T R_l ż_l <= τ_M ż_l^T R_l ż_l -
    e^{-2ατ_M} ∫_{t-s_l}^t ż_l^T R_l ż_l``; Jensen's inequality
    ``∫_{t-s}^t ż^T R ż >= z^T R z / s >= z^T R z / τ_M`` (``z(t - s) = 0``) gives the LMI
    ``He(J_ξ^T P M_ξ) + 2α J_ξ^T P J_ξ + Σ_l (τ_M M_{z,li}^T R_l M_{z,li}
    - (e^{-2ατ_M}/τ_M) J_{z,li}^T R_l J_{z,li}) ≺ 0``.
``"wirtinger"`` — Wirtinger's inequality [LF12]_, [SG13]_: the functional
    ``V_W,li = ∫_{t-s_l}^t e^{2α(σ-t)} (τ_M² ż_l^T W_l ż_l - e^{-2ατ_M} (π²/4) z_l^T W_l z_l) dσ``
    is non-negative because ``∫_0^s z^T W z <= (4 s²/π²) ∫_0^s ż^T W ż`` for ``z(0) = 0``
    (Wirtinger), and vanishes at resets; the LMI is the Jensen one with ``τ_M² W_l`` and
    ``(π²/4) e^{-2ατ_M} W_l`` (the penalty is π²/4 times larger for the same cost).
``"looped"`` — Wirtinger plus looped terms [Seu12]_, [FSR04]_: ``Σ_l d_l q_l(ζ)`` with
    ``q_l = 2ξ^T N_l z_l + z_l^T S_l z_l``, and ``Σ_l d_l ∫_{t-s_l}^t e^{2α(σ-t)} ż_l^T U_l ż_l dσ``
    (``U_l ⪰ 0``); each term vanishes just before clock ``li``'s instant (``d_l -> 0``) and just
    after it (``z_l = 0``, empty integral), so V is continuous.  The integral term's derivative
    ``d_l ż_l^T U_l ż_l - ∫ e^{2α(σ-t)} ż_l^T U_l ż_l`` is bounded with Jensen's inequality and
    ``s_l <= τ_M - d_l`` (the current interval of clock ``li`` is at most τ_M), then with the
    tangent of the convex ``1/(τ_M - d)`` at ``d = 0``:
    ``-∫ <= -e^{-2ατ_M} z_l^T U_l z_l / s_l <= -e^{-2ατ_M} (1/τ_M + d_l/τ_M²) z_l^T U_l z_l``.
    ``V >= ||ξ||²_P`` is guaranteed by ``[[P, N], [N^T, S/τ_M + e^{-2ατ_M} U/τ_M²]] ≻ 0`` (the
    integral term is at least ``d_l e^{-2ατ_M} z_l^T U_l z_l / τ_M`` by Jensen's inequality).
    ``V̇ + 2αV <= ζ^T(Φ_0 + Σ_l d_l Φ_l)ζ`` is affine in every ``d_l ∈ [0, τ_M]``: the LMI is
    imposed at the ``2^L`` vertices, for up to :data:`VERTEX_LIMIT` clocks.
``"clock"`` — a clock-dependent quadratic Lyapunov function [Bri13]_ for one clock (e.g.
    synchronous sampling): ``V = ζ^T 𝒫(d) ζ`` with ``𝒫`` piecewise linear on a uniform grid of
    ``segments`` intervals of ``[0, τ_M]`` (``d`` the time to the next instant); ``𝒫(d_j) ≻ 0``
    at every node (so ``V >= c ||ζ||²``, ``c = min_j λ_min(𝒫(d_j))``); flow
    ``-𝒫' + He(𝒫 M) + 2α𝒫 ≺ 0`` at both ends of every segment (exact: affine in d there) and
    jump ``J 𝒫(h) J ⪯ 𝒫(0)`` for every ``h ∈ [τ_m, τ_M]``, imposed at the nodes from the one
    at or below ``τ_m`` (exact for the same reason).  When that node is node 0 (``τ_m <
    τ_M / K``, e.g. ``τ_m = 0``) the jump at ``h -> 0`` is ``J 𝒫(0) J ⪯ 𝒫(0)``, which holds
    exactly when the ``ξz`` block of ``𝒫(0)`` is zero: that block is fixed to zero.  (Node 0
    used to be skipped, which left intervals shorter than ``τ_M / K`` uncovered when ``τ_m <
    τ_M / K``; on the standard benchmark the solver's ``𝒫(0)`` had that block zero anyway, and
    the certified 1.6542 s is unchanged.)

What the wirtinger method leaves out: its functional is ``ξ^T P ξ`` plus the Wirtinger term
alone.  The published Wirtinger-based figure on the standard benchmark, 1.69 s [LF12]_, and the
refined input-delay figure 1.695 s [FSR04]_ come from richer functionals (terms weighted by the
time to the next instant, on the state augmented with the sampled state) that are not
reproduced here; this implementation certifies 1.365 s.  The ``looped`` method carries terms
of that kind (1.532 s), and for a single clock the lifted certificate of :mod:`synth.lifted`
reaches 1.7293 s against the exact periodic limit 1.72941 s.

Every solution is re-verified outside the solver (:func:`verify_values`): the LMI matrices are
assembled again in numpy from the returned variables (from the definitions above, not from the
solver's data).  A strict condition (``Φ ≺ 0``, ``P ≻ 0``, and the clock method's jump, checked
as ``J 𝒫 J - 𝒫(0) ≺ 0`` so that its ``⪯`` is proved) must hold with a relative margin above
``max(VERIFY_TOLERANCE, rounding bound)`` (:func:`negative_definite`, :func:`rounding_bound`:
the error of the computed eigenvalue of the assembled matrix); a non-strict ``W ⪰ 0`` is proved,
or made certain by a shift of at most three rounding bounds that the strict LMI must then absorb
(:func:`semidefinite_part`).  The outcome is a :class:`CertificateStatus`: a margin that is
positive but not above its tolerance is ``MARGIN_BELOW_TOLERANCE`` ("not certified (margin below
tolerance)"), an inaccurate or failed solve ``SOLVER_FAILED``; only ``CERTIFIED`` is
"certified".

References
----------
.. [Fri04] E. Fridman, A. Seuret, J.-P. Richard, "Robust sampled-data stabilization of linear
   systems: an input delay approach", Automatica 40(8), 2004 (0.869 on the benchmark).
.. [FSR04] E. Fridman, "A refined input delay approach to sampled-data control", Automatica
   46(2), 2010.
.. [LF12] K. Liu, E. Fridman, "Wirtinger's inequality and Lyapunov-based sampled-data
   stabilization", Automatica 48(1), 2012 (1.69 on the benchmark).
.. [SG13] A. Seuret, F. Gouaisbaut, "Wirtinger-based integral inequality: application to
   time-delay systems", Automatica 49(9), 2013.
.. [Seu12] A. Seuret, "A novel stability analysis of linear systems under asynchronous
   samplings", Automatica 48(1), 2012 (1.7279 on the benchmark).
.. [Bri13] C. Briat, "Convex conditions for robust stability analysis and stabilization of
   linear aperiodic impulsive and sampled-data systems under dwell-time constraints",
   Automatica 49(11), 2013.
"""

import enum
import itertools
import math
import time
import warnings
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sps

from .exceptions import InputError

__all__ = ["METHODS", "Certificate", "CertificateStatus", "Check", "Verification", "certify",
           "verify_certificate", "verify_values", "lkf_matrix", "lkf_scale", "max_tau_M",
           "decay_rate", "ultimate_bound", "rounding_bound", "negative_definite",
           "negative_definite_stack",
           "positive_definite", "semidefinite_part", "verdict", "VERTEX_LIMIT",
           "VERIFY_TOLERANCE", "EPS"]

#: Up to this many clocks the looped method imposes its LMI at every vertex (2^L of them).
VERTEX_LIMIT = 3
#: Machine epsilon of IEEE double precision (``2^-52``; the unit roundoff is ``EPS / 2``).
EPS = float(np.finfo(float).eps)
#: Floor of the relative margin every strict condition must exceed in the re-verification:
#: ``λ_max(Φ) < -tol ||Φ||₂`` for an LMI ``Φ ≺ 0``, ``λ_min(P) > tol ||P||₂`` for ``P ≻ 0``.
#: The tolerance actually demanded is the larger of this floor and the rounding bound
#: :func:`rounding_bound` of the condition (relative to the same norm), which is what
#: soundness needs: a computed margin above it proves the condition in exact arithmetic.  The
#: floor exceeds that bound for every LMI the toolkit builds as long as its terms do not cancel
#: by more than a factor 3700 (``4 · 300 · ε = 2.7e-13`` for the largest monolithic LMI of
#: :data:`synth.netcert.MONOLITHIC_LIMIT` = 300 rows), so that no verdict hangs on the last
#: bits of a solver's output; where the terms cancel more, the computed bound takes over.
VERIFY_TOLERANCE = 1e-9
#: Constant of :func:`rounding_bound`: twice the sum of the first-order constants of the
#: assembly (``rows`` for products of inner dimension at most ``rows``, ``rows`` more for the
#: sums of at most that many terms) and of the symmetric eigensolver (``rows``), over ``ε``
#: rather than the unit roundoff ``ε/2``: ``2 · 3 · rows · (ε/2) <= 4 · rows · ε`` rounded up.
ROUNDING_CONSTANT = 4.0
#: Clarabel splits a large sparse LMI along its chordal cliques.  From this LMI size on, the
#: non-compact form (clique overlaps kept as separate cone entries) is used: it is faster on large
#: loops (the 207 x 207 LMI of the N = 30 cyclic benchmark: 94 s instead of 112 s) and slower on
#: mid-sized ones (the 92 x 92 whole default loop: 38 s instead of 32 s for its τ_M bisection).
#: Solutions are re-verified either way, so the choice affects only speed.
LARGE_LMI = 150
#: Strictness imposed in the solver, relative to the normalisation P ⪰ I: every strict LMI is
#: imposed as ``Φ ⪯ -_STRICT · I``, a hundred times the verification floor at unit scale, so that
#: an interior solution passes the re-verification (which asks for ``VERIFY_TOLERANCE`` relative
#: to ``||Φ||``).
_STRICT = 1e-7
#: Strictness of the looped method's positivity ``[[P, N], [N^T, S/τ + e U/τ²]] ⪰ _POS_STRICT I``
#: in the solver (relative to ``P ⪰ I``; the verification asks for ``VERIFY_TOLERANCE``).
_POS_STRICT = 1e-6

METHODS = ("jensen", "wirtinger", "looped", "clock")


class CertificateStatus(str, enum.Enum):
    """The outcome of a certification (the value is the text every report starts with).

    Only :attr:`CERTIFIED` means that the independent re-verification proved every condition;
    :attr:`MARGIN_BELOW_TOLERANCE` is the "could not decide" of a condition whose computed
    margin is positive but not above its rounding tolerance, and it is *not* certified.
    """

    CERTIFIED = "certified"
    #: The conditions have no solution, or a condition fails in the re-verification.
    NOT_CERTIFIED = "not certified"
    #: Every condition holds in floating point, but one with a margin at or below its
    #: re-verification tolerance (three-valued: undecided is never "certified").
    MARGIN_BELOW_TOLERANCE = "not certified (margin below tolerance)"
    #: The solver failed or returned an inaccurate status ("optimal_inaccurate" is not
    #: "optimal").
    SOLVER_FAILED = "not certified (solver failure)"

    def __str__(self):
        return self.value

    def message(self, detail=""):
        """The report text: the value, then ``": detail"`` when there is one."""
        return f"{self.value}: {detail}" if detail else self.value


#: cvxpy statuses that mean "the conditions have no solution" (not a solver failure); the
#: ``*_inaccurate`` ones are solver failures (not decided either way), like every other status.
_INFEASIBLE = ("infeasible", "unbounded")


def _solver_outcome(status):
    """The outcome of a solve that did not return ``optimal``, with its report text."""
    kind = (CertificateStatus.NOT_CERTIFIED if status in _INFEASIBLE
            else CertificateStatus.SOLVER_FAILED)
    return kind, kind.message(f"solver status {status!r}")


@dataclass
class Certificate:
    """The outcome of one certification.

    Attributes
    ----------
    certified : bool
        True only when the solver returned ``optimal`` *and* the independent verification
        passed (``outcome is CertificateStatus.CERTIFIED``).
    method : str
    tau_M, tau_m, alpha : float
    margin : float or None
        The verified relative margin (min over the strict conditions of ``-λ_max/||·||``).
    status : str
        The report text: ``outcome``'s value, then why (e.g. ``"not certified: solver status
        'infeasible'"``).
    solve_seconds : float
    values : dict
        The verified decision variables (numpy arrays), as :func:`verify_values` checked them.
    mu : float or None
        The ``L2`` gain-type constant of the ultimate-bound certificate, when computed.
    outcome : CertificateStatus
        Derived from ``certified`` when not given.
    """

    certified: bool
    method: str
    tau_M: float
    tau_m: float
    alpha: float
    margin: float | None
    status: str
    solve_seconds: float
    values: dict = field(default_factory=dict, repr=False)
    mu: float | None = None
    outcome: CertificateStatus | None = None

    def __post_init__(self):
        if self.outcome is None:
            self.outcome = (CertificateStatus.CERTIFIED if self.certified
                            else CertificateStatus.NOT_CERTIFIED)
        if self.certified != (self.outcome is CertificateStatus.CERTIFIED):
            raise AssertionError("a certificate's flag and outcome disagree")  # internal

    def as_dict(self):
        return {"certified": self.certified, "method": self.method, "tau_M": self.tau_M,
                "tau_m": self.tau_m, "alpha": self.alpha, "margin": self.margin,
                "status": self.status, "solve_seconds": self.solve_seconds}


# --------------------------------------------------------------- strict conditions, verified
def rounding_bound(rows, scale):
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
    def passed(self):
        """The condition is proved: the margin exceeds the tolerance."""
        return self.margin > self.tolerance

    @property
    def failed(self):
        """The condition is refuted: the computed margin is below minus the tolerance."""
        return self.margin <= -self.tolerance


def negative_definite(name, X, scale=None):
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


def negative_definite_stack(names, Xs, scales):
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


def positive_definite(name, X, scale=None):
    """Check ``X ≻ 0`` strictly: :func:`negative_definite` of ``-X`` (margin
    ``λ_min(X) / ||X||₂``, i.e. the inverse condition number of a positive definite X)."""
    return negative_definite(name, -np.asarray(X), scale)


def semidefinite_part(name, W):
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
    checks: list = field(default_factory=list)
    values: dict = field(default_factory=dict, repr=False)

    @property
    def ok(self):
        return self.outcome is CertificateStatus.CERTIFIED

    @property
    def message(self):
        return self.outcome.message(self.detail)


def verdict(checks, values=None, refuted=()):
    """The :class:`Verification` of a list of :class:`Check` (``refuted``: checks that failed
    outright, e.g. of :func:`semidefinite_part`, which come first)."""
    checks = list(refuted) + list(checks)
    values = {} if values is None else values
    if not checks:
        return Verification(CertificateStatus.NOT_CERTIFIED, None, "no condition to check",
                            checks, values)
    margin = min(c.margin for c in checks)
    margin = float(margin) if math.isfinite(margin) else None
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


def _malformed(why, values=None):
    return Verification(CertificateStatus.NOT_CERTIFIED, None, f"malformed certificate ({why})",
                        [], {} if values is None else values)


# ---------------------------------------------------------------------- sparse affine builder
class _Affine:
    """Accumulates ``vec(Φ) = Σ_k x_k C_k`` (row-major, m x m) for groups of coefficients."""

    def __init__(self, m):
        self.m = m
        self.rows, self.cols, self.data = [], [], []

    def add(self, k, rows, cols, vals):
        m = self.m
        self.rows.append(np.asarray(rows) * m + np.asarray(cols))
        self.cols.append(np.full(len(vals), k))
        self.data.append(np.asarray(vals, dtype=float))

    def matrix(self, nvar):
        if not self.rows:
            return sps.csr_matrix((self.m * self.m, nvar))
        T = sps.csr_matrix((np.concatenate(self.data), (np.concatenate(self.rows),
                                                         np.concatenate(self.cols))),
                           shape=(self.m * self.m, nvar))
        T.sum_duplicates()
        return T


def _outer_sym(acc, k, u_idx, u_val, v_idx, v_val, scale=1.0):
    """Add ``scale (u v^T + v u^T)`` for sparse vectors u, v to coefficient k."""
    if len(u_idx) == 0 or len(v_idx) == 0:
        return
    r = np.repeat(u_idx, len(v_idx))
    c = np.tile(v_idx, len(u_idx))
    val = scale * np.outer(u_val, v_val).ravel()
    acc.add(k, np.r_[r, c], np.r_[c, r], np.r_[val, val])


def _sparse_rows(M):
    rows = []
    for r in np.asarray(M):
        idx = np.flatnonzero(r)
        rows.append((idx, r[idx]))
    return rows


class _Vars:
    """Decision variables as one vector, with named structured blocks."""

    def __init__(self):
        self.size = 0
        self.blocks = {}

    def sym(self, name, indices):
        """A symmetric matrix variable supported on ``indices`` (basis of pairs a <= b)."""
        indices = np.asarray(indices)
        pairs = [(int(indices[a]), int(indices[b])) for a in range(len(indices))
                 for b in range(a, len(indices))]
        start = self.size
        self.size += len(pairs)
        self.blocks.setdefault(name, []).append(("sym", start, pairs))
        return start, pairs

    def general(self, name, rows, cols):
        pairs = [(int(r), int(c)) for r in rows for c in cols]
        start = self.size
        self.size += len(pairs)
        self.blocks.setdefault(name, []).append(("gen", start, pairs))
        return start, pairs

    def scalar(self, name):
        start = self.size
        self.size += 1
        self.blocks.setdefault(name, []).append(("scalar", start, None))
        return start

    def value(self, x, name, shape, index=0):
        kind, start, pairs = self.blocks[name][index]
        if kind == "scalar":
            return float(x[start])
        M = np.zeros(shape)
        for k, (a, b) in enumerate(pairs):
            M[a, b] += x[start + k]
            if kind == "sym" and a != b:
                M[b, a] += x[start + k]
        return M


def _structure(system):
    return system.blocks if system.blocks is not None else [np.arange(system.n)]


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


# ------------------------------------------------------------------------------ the LMIs
def _problem(system, method, with_input=False, segments=32):
    """Build the cvxpy problem once; τ-dependent coefficients are Parameters (DPP)."""
    import cvxpy as cp

    n, p = system.n, system.p
    q = system.D.shape[1] if with_input else 0
    m = n + p + q
    Mx = np.hstack([system.A, system.G, system.D if with_input else np.zeros((n, 0))])
    Mz = np.hstack([system.E, system.F, np.zeros((p, q))])
    vars_ = _Vars()
    par = {"tau": cp.Parameter(nonneg=True), "tau2": cp.Parameter(nonneg=True),
           "pen": cp.Parameter(nonneg=True), "two_alpha": cp.Parameter(nonneg=True),
           "inv_tau": cp.Parameter(nonneg=True), "u_pen": cp.Parameter(nonneg=True),
           "u_pos": cp.Parameter(nonneg=True), "h_two_alpha": cp.Parameter(nonneg=True),
           "tau_two_alpha": cp.Parameter(nonneg=True)}
    if method == "clock":
        return _clock_problem(system, par, segments)
    # P on the structure blocks
    P_parts = [vars_.sym("P", blk) for blk in _structure(system)]
    mx_rows = _sparse_rows(Mx)
    mz_rows = _sparse_rows(Mz)
    base = _Affine(m)        # τ-independent part of Φ_0
    alpha_part = _Affine(m)  # multiplied by 2α
    cost = _Affine(m)        # multiplied by τ² (wirtinger) / τ (jensen)
    penalty = _Affine(m)     # multiplied by -pen
    Pmat = _Affine(n)        # P itself, for P ⪰ I
    for start, pairs in P_parts:
        for k, (a, b) in enumerate(pairs):
            idx = start + k
            ia, va = mx_rows[a]
            ib, vb = mx_rows[b]
            # He(J_ξ^T P M_ξ): basis e_a e_b^T + e_b e_a^T
            if a == b:
                _outer_sym(base, idx, [a], [1.0], ia, va)
                alpha_part.add(idx, [a], [a], [1.0])
                Pmat.add(idx, [a], [a], [1.0])
            else:
                _outer_sym(base, idx, [a], [1.0], ib, vb)
                _outer_sym(base, idx, [b], [1.0], ia, va)
                alpha_part.add(idx, [a, b], [b, a], [1.0, 1.0])
                Pmat.add(idx, [a, b], [b, a], [1.0, 1.0])
    # per-clock multiplier W_l (Jensen R_l): cost M_z,li^T W M_z,li, penalty J_z,li^T W J_z,li
    for comps in system.clocks:
        start, pairs = vars_.sym("W", comps)
        for k, (c, d) in enumerate(pairs):
            idx = start + k
            ic, vc = mz_rows[c]
            id_, vd = mz_rows[d]
            scale = 0.5 if c == d else 1.0
            _outer_sym(cost, idx, ic, vc, id_, vd, scale)
            if c == d:
                penalty.add(idx, [n + c], [n + c], [1.0])
            else:
                penalty.add(idx, [n + c, n + d], [n + d, n + c], [1.0, 1.0])
    extra = {}
    mu_index = None
    if with_input:
        mu_index = vars_.scalar("mu")
        w_idx = np.arange(n + p, m)
        penalty_mu = _Affine(m)
        penalty_mu.add(mu_index, w_idx, w_idx, np.ones(q))
        extra["mu"] = penalty_mu
    looped = method == "looped"
    if looped:
        extra.update(_looped_terms(system, vars_, m, Mx, Mz, mx_rows, mz_rows))
    nvar = vars_.size
    x = cp.Variable(nvar)
    T_base, T_alpha = base.matrix(nvar), alpha_part.matrix(nvar)
    T_cost, T_pen = cost.matrix(nvar), penalty.matrix(nvar)
    cost_coef = par["tau2"] if method != "jensen" else par["tau"]
    Phi0 = (T_base @ x + par["two_alpha"] * (T_alpha @ x) + cost_coef * (T_cost @ x)
            - par["pen"] * (T_pen @ x))
    if with_input:
        Phi0 = Phi0 - extra["mu"].matrix(nvar) @ x
    cons = [cp.reshape(Pmat.matrix(nvar) @ x, (n, n), order="C") >> np.eye(n)]
    for i, comps in enumerate(system.clocks):  # W_l ⪰ 0
        cons.append(_psd_block(vars_.blocks["W"][i], comps, x, nvar))
    strict = _STRICT * np.eye(m)
    if not looped:
        cons.append(cp.reshape(Phi0, (m, m), order="C") << -strict)
    else:
        cons += _looped_constraints(system, vars_, extra, x, Phi0, par, m, nvar, strict)
    out = {"problem": cp.Problem(cp.Minimize(0), cons), "x": x, "vars": vars_, "par": par,
           "m": m, "Mx": Mx, "Mz": Mz, "with_input": with_input, "method": method}
    if with_input:
        # stage 1 minimises mu (a boundary point); stage 2 is the feasibility problem with
        # mu <= 1.2 mu*, whose interior-point solution has a verifiable margin
        par["mu_bound"] = cp.Parameter(nonneg=True)
        out["minimise"] = cp.Problem(cp.Minimize(x[mu_index]), cons)
        out["problem"] = cp.Problem(cp.Minimize(0), cons + [x[mu_index] <= par["mu_bound"]])
        out["mu_index"] = mu_index
    return out


def _psd_block(block, comps, x, nvar):
    """``X ⪰ 0`` for a symmetric variable block of :class:`_Vars` supported on ``comps``."""
    import cvxpy as cp

    kind, start, pairs = block
    X = _Affine(len(comps))
    local = {int(c): j for j, c in enumerate(comps)}
    for k, (c, d) in enumerate(pairs):
        if c == d:
            X.add(start + k, [local[c]], [local[c]], [1.0])
        else:
            X.add(start + k, [local[c], local[d]], [local[d], local[c]], [1.0, 1.0])
    if len(comps) == 1:
        return X.matrix(nvar) @ x >= 0
    return cp.reshape(X.matrix(nvar) @ x, (len(comps), len(comps)), order="C") >> 0


def _looped_terms(system, vars_, m, Mx, Mz, mx_rows, mz_rows):
    """Sparse pieces of the looped terms: constant part (-q_l), d-parts Φ_l, positivity."""
    n = system.n
    const = _Affine(m)
    alpha_const = _Affine(m)
    dparts, upens = [], []
    supports = system.supports or [np.arange(n)] * system.L
    for li, comps in enumerate(system.clocks):
        phi = _Affine(m)
        start, pairs = vars_.general("N", supports[li], comps)
        for k, (a, c) in enumerate(pairs):
            idx = start + k
            # -q: -He(J_ξ^T N J_z)  ;  Φ_l: He(M_ξ^T N J_z) + He(J_ξ^T N M_z) + 2α He(J_ξ^T N J_z)
            _outer_sym(const, idx, [a], [-1.0], [n + c], [1.0])
            ia, va = mx_rows[a]
            _outer_sym(phi, idx, ia, va, [n + c], [1.0])
            ic, vc = mz_rows[c]
            _outer_sym(phi, idx, [a], [1.0], ic, vc)
            _outer_sym(alpha_const, idx, [a], [1.0], [n + c], [1.0])
        sstart, spairs = vars_.sym("S", comps)
        for k, (c, d) in enumerate(spairs):
            idx = sstart + k
            # -q: -J_z^T S J_z ; Φ_l: He(J_z^T S M_z) + 2α J_z^T S J_z
            if c == d:
                const.add(idx, [n + c], [n + c], [-1.0])
                alpha_const.add(idx, [n + c], [n + c], [1.0])
            else:
                const.add(idx, [n + c, n + d], [n + d, n + c], [-1.0, -1.0])
                alpha_const.add(idx, [n + c, n + d], [n + d, n + c], [1.0, 1.0])
            ic, vc = mz_rows[c]
            id_, vd = mz_rows[d]
            _outer_sym(phi, idx, [n + c], [1.0], id_, vd)
            if c != d:
                _outer_sym(phi, idx, [n + d], [1.0], ic, vc)
        # the integral term d_l ∫ ż^T U ż: Φ_l gets M_z^T U M_z; its Jensen penalty J_z^T U J_z
        # enters with the coefficient e^{-2ατ}/τ in Φ_0 and again at the vertex d_l = τ
        upen = _Affine(m)
        ustart, upairs = vars_.sym("U", comps)
        for k, (c, d) in enumerate(upairs):
            idx = ustart + k
            ic, vc = mz_rows[c]
            id_, vd = mz_rows[d]
            _outer_sym(phi, idx, ic, vc, id_, vd, 0.5 if c == d else 1.0)
            if c == d:
                upen.add(idx, [n + c], [n + c], [1.0])
            else:
                upen.add(idx, [n + c, n + d], [n + d, n + c], [1.0, 1.0])
        dparts.append(phi)
        upens.append(upen)
    return {"const": const, "dalpha": alpha_const, "dparts": dparts, "upen": upens}


def _looped_constraints(system, vars_, extra, x, Phi0, par, m, nvar, strict):
    import cvxpy as cp

    n = system.n
    const = extra["const"].matrix(nvar) @ x
    # the 2α part of the d-coefficient: 2α (He(J_ξ^T N J_z) + J_z^T S J_z), per clock; it is
    # included in each Φ_l below through "dalpha" restricted to the clock's variables
    dalpha = extra["dalpha"].matrix(nvar)
    phis = []
    for li, phi in enumerate(extra["dparts"]):
        T = phi.matrix(nvar)
        mask = np.zeros(nvar)
        for kind, start, pairs in (vars_.blocks["N"][li], vars_.blocks["S"][li]):
            mask[start:start + len(pairs)] = 1.0
        Da = dalpha @ sps.diags(mask)
        phis.append((T @ x, Da @ x))
    upens = [U.matrix(nvar) @ x for U in extra["upen"]]
    cons = []
    base = Phi0 + const - par["u_pen"] * sum(upens)
    L = system.L
    if L <= VERTEX_LIMIT:
        for vertex in itertools.product((0.0, 1.0), repeat=L):
            expr = base
            for li, on in enumerate(vertex):
                if on:
                    # τ Φ_l, with τ·2α one parameter so that the problem stays DPP
                    expr = (expr + par["tau"] * phis[li][0] + par["tau_two_alpha"] * phis[li][1]
                            - par["u_pen"] * upens[li])
            cons.append(cp.reshape(expr, (m, m), order="C") << -strict)
    else:
        raise InputError(f"method 'looped' is implemented for at most {VERTEX_LIMIT} clocks "
                         f"(the system has {L}); use 'wirtinger' for more")
    # positivity: [[P, N], [N^T, S/τ]] ≻ 0 (so V >= ||ξ||²_P - ... >= 0 for d in [0, τ])
    size = n + system.p
    pos = _Affine(size)
    for kind, start, pairs in vars_.blocks["P"]:
        for k, (a, b) in enumerate(pairs):
            if a == b:
                pos.add(start + k, [a], [a], [1.0])
            else:
                pos.add(start + k, [a, b], [b, a], [1.0, 1.0])
    for li, comps in enumerate(system.clocks):
        kind, start, pairs = vars_.blocks["N"][li]
        for k, (a, c) in enumerate(pairs):
            pos.add(start + k, [a, n + c], [n + c, a], [1.0, 1.0])
    Tpos = pos.matrix(nvar)
    spos, upos = _Affine(size), _Affine(size)
    for li, comps in enumerate(system.clocks):
        for name, acc in (("S", spos), ("U", upos)):
            kind, start, pairs = vars_.blocks[name][li]
            for k, (c, d) in enumerate(pairs):
                if c == d:
                    acc.add(start + k, [n + c], [n + c], [1.0])
                else:
                    acc.add(start + k, [n + c, n + d], [n + d, n + c], [1.0, 1.0])
        cons.append(_psd_block(vars_.blocks["U"][li], comps, x, nvar))  # U_l ⪰ 0
    cons.append(cp.reshape(Tpos @ x + par["inv_tau"] * (spos.matrix(nvar) @ x)
                           + par["u_pos"] * (upos.matrix(nvar) @ x), (size, size),
                           order="C") >> _POS_STRICT * np.eye(size))
    return cons


def _jump_first_node(tau_M, tau_m, segments):
    """The first grid node of the clock method's jump condition: the node at or below ``τ_m``
    (node 0 when ``τ_m < τ_M / K``).  The quotient is rounded down (the factor ``1 - 1e-12``
    moves a ``τ_m`` within rounding of a node to the node below it): a lower first node only
    asks for more."""
    return max(0, int(np.floor(tau_m / (tau_M / segments) * (1 - 1e-12))))


def _clock_problem(system, par, segments):
    """The clock-dependent function 𝒫(d), piecewise linear on ``segments`` intervals."""
    import cvxpy as cp

    n, p = system.n, system.p
    m = n + p
    M = system.flow
    J = system.reset(0)
    Ps = [cp.Variable((m, m), symmetric=True) for _ in range(segments + 1)]
    # nodes d_j = j τ / K: P_j at d_j; slope (P_{j+1} - P_j) K / τ -> multiply the flow LMI by
    # τ/K (positive) to keep it affine in the parameters: -(P_{j+1} - P_j) + (τ/K)(He(P M)+2αP)
    h = par["tau"]  # stands for τ/K (set in _set)
    # P_j ≻ 0, normalised to P_j ⪰ I (every condition is homogeneous in 𝒫): V >= ||ζ||²
    cons = [Pj >> np.eye(m) for Pj in Ps]
    strict = _STRICT * np.eye(m)
    for j in range(segments):
        for Pk in (Ps[j], Ps[j + 1]):
            # (τ/K)(He(P M) + 2αP), with (τ/K)·2α one parameter so that the problem stays DPP
            # (compiled once, re-solved with new parameter values)
            X = -(Ps[j + 1] - Ps[j]) + h * (Pk @ M + M.T @ Pk) + par["h_two_alpha"] * Pk
            cons.append((X + X.T) / 2 << -h * strict)
    jump_nodes = cp.Parameter(segments + 1, nonneg=True)  # 1 from the node at or below τ_m
    for j in range(1, segments + 1):
        # J P(d_j) J ⪯ P(0) for d_j >= τ_m (nodes below τ_m exempt), strict with the solver's
        # margin so that the verification can prove it (it is checked as J P J - P(0) ≺ 0)
        X = J @ Ps[j] @ J - Ps[0]
        cons.append(jump_nodes[j] * ((X + X.T) / 2 + strict) << 0)
    # node 0 (τ_m < τ_M / K: intervals shorter than the first segment): J P(0) J ⪯ P(0) holds
    # exactly when the ξz block of P(0) is zero (J P J - P = [[0, -P_ξz], [-P_zξ, -P_zz]])
    cons.append(jump_nodes[0] * Ps[0][:n, n:] == 0)
    return {"problem": cp.Problem(cp.Minimize(0), cons), "Ps": Ps, "par": par, "m": m,
            "jump": jump_nodes, "segments": segments, "method": "clock", "with_input": False}


def _set(built, tau_M, tau_m, alpha):
    par = built["par"]
    if built["method"] == "clock":
        K = built["segments"]
        par["tau"].value = tau_M / K
        par["two_alpha"].value = 2 * alpha
        par["h_two_alpha"].value = tau_M / K * 2 * alpha
        # J P(h) J ⪯ P(0) for h in [τ_m, τ_M]: P is affine on each segment, so it suffices at
        # the nodes from the one at or below τ_m up to τ_M (node 0 included when τ_m < τ_M/K)
        mask = np.zeros(K + 1)
        mask[_jump_first_node(tau_M, tau_m, K):] = 1.0
        built["jump"].value = mask
        return
    par["tau"].value = tau_M
    par["tau2"].value = tau_M**2
    par["inv_tau"].value = 1.0 / tau_M
    par["two_alpha"].value = 2 * alpha
    par["tau_two_alpha"].value = tau_M * 2 * alpha
    gamma = 1.0 / tau_M if built["method"] == "jensen" else math.pi**2 / 4
    par["pen"].value = gamma * math.exp(-2 * alpha * tau_M)
    par["u_pen"].value = math.exp(-2 * alpha * tau_M) / tau_M  # looped integral term
    par["u_pos"].value = math.exp(-2 * alpha * tau_M) / tau_M**2


def _solve(built):
    import cvxpy as cp

    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            settings = ({"chordal_decomposition_compact": False}
                        if built.get("m", 0) >= LARGE_LMI else {})
            # warm_start=False: a re-used Clarabel solver object makes the answer depend on
            # the previous solves (see synth.splitloop._solve_fresh)
            built["problem"].solve(solver=cp.CLARABEL, warm_start=False, **settings)
        status = built["problem"].status
    except cp.error.SolverError as exc:
        status = f"solver_error: {str(exc).splitlines()[0]}"
    return status, time.perf_counter() - start


# ---------------------------------------------------------------------------- verification
def _He(X):
    return X + X.T


def lkf_matrix(system, P, W, tau_M, alpha, method="wirtinger", inputs=0):
    """The matrix of the jensen or wirtinger LMI of the module docstring, in numpy.

    ``He(J_ξ^T P M_ξ) + 2α J_ξ^T P J_ξ + Σ_l (c M_{z,l}^T W_l M_{z,l} - g e^{-2ατ_M}
    J_{z,l}^T W_l J_{z,l})`` over ``[ξ; z; w]`` (``w``: the first ``inputs`` columns of ``D``),
    with ``(c, g) = (τ_M, 1/τ_M)`` (jensen) or ``(τ_M², π²/4)`` (wirtinger), so that
    ``V̇ + 2αV <= [ξ; z; w]^T Φ [ξ; z; w]`` between resets.  ``W`` holds one matrix per clock:
    ``p x p`` (zero outside the clock's components of ``z``) or the block on those components.
    The verifier of :func:`certify` and the switching certificate (:mod:`synth.switched`) both
    assemble their LMIs with it.
    """
    n, p, q = system.n, system.p, int(inputs)
    m = n + p + q
    Mx = np.hstack([system.A, system.G, system.D[:, :q]])
    Mz = np.hstack([system.E, system.F, np.zeros((p, q))])
    Jx = np.eye(m)[:n]
    Phi = _He(Jx.T @ P @ Mx) + 2 * alpha * Jx.T @ P @ Jx
    gamma = 1.0 / tau_M if method == "jensen" else math.pi**2 / 4
    cost = tau_M if method == "jensen" else tau_M**2
    for comps, Wl in zip(system.clocks, W):
        Wl = np.atleast_2d(np.asarray(Wl, dtype=float))
        if Wl.shape == (p, p):
            Wfull = Wl
        else:
            Wfull = np.zeros((p, p))
            Wfull[np.ix_(comps, comps)] = Wl
        Phi += cost * Mz.T @ Wfull @ Mz
        Phi[n:n + p, n:n + p] -= gamma * math.exp(-2 * alpha * tau_M) * Wfull
    return Phi


def lkf_scale(system, P, W, tau_M, alpha, method="wirtinger", inputs=0):
    """``Σ_t Π ||factor||_F`` over the products :func:`lkf_matrix` assembles (the ``scale`` of
    :func:`rounding_bound`): ``2||P|| ||M_ξ|| + 2α||P|| + Σ_l (c ||M_z||² + g e^{-2ατ_M})
    ||W_l||``."""
    q = int(inputs)
    Mx = np.hstack([system.A, system.G, system.D[:, :q]])
    Mz = np.hstack([system.E, system.F, np.zeros((system.p, q))])
    gamma = 1.0 / tau_M if method == "jensen" else math.pi**2 / 4
    cost = tau_M if method == "jensen" else tau_M**2
    normP = float(np.linalg.norm(P))
    normW = sum(float(np.linalg.norm(np.atleast_2d(Wl))) for Wl in W)
    return (2 * normP * float(np.linalg.norm(Mx)) + 2 * alpha * normP
            + (cost * float(np.linalg.norm(Mz)) ** 2 + gamma * math.exp(-2 * alpha * tau_M))
            * normW)


def _solution(system, built):
    """The solver's values as numpy arrays (the names of :func:`verify_values`), or None when
    one is missing."""
    n, p = system.n, system.p
    if built["method"] == "clock":
        Ps = [P.value for P in built["Ps"]]
        if any(P is None for P in Ps):
            return None
        return {"P_nodes": [np.array(P, dtype=float) for P in Ps]}
    x = built["x"].value
    if x is None:
        return None
    vars_ = built["vars"]
    values = {"P": sum(vars_.value(x, "P", (n, n), i) for i in range(len(vars_.blocks["P"]))),
              "W": [vars_.value(x, "W", (p, p), li) for li in range(system.L)]}
    if built["method"] == "looped":
        for name, shape in (("N", (n, p)), ("S", (p, p)), ("U", (p, p))):
            values[name] = [vars_.value(x, name, shape, li) for li in range(system.L)]
    if built["with_input"]:
        values["mu"] = vars_.value(x, "mu", ())
    return values


def verify_values(system, method, values, tau_M, tau_m=0.0, alpha=0.0):
    """Re-verify a certificate of :func:`certify` from its numbers alone.

    Every condition of the module docstring is assembled again in numpy from ``values`` (not
    from the solver's data) and checked strictly, with the margin of :func:`negative_definite`
    (tolerance ``max(VERIFY_TOLERANCE, rounding_bound / ||X||)``):

    * jensen, wirtinger: ``P ≻ 0``; every ``W_l ⪰ 0`` (:func:`semidefinite_part`: proved, or
      shifted by at most three rounding bounds); the LMI ``Φ ≺ 0`` (with ``-μ J_w^T J_w`` when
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


def verify_certificate(system, cert):
    """:func:`verify_values` of a :class:`Certificate` (its method, values, τ_M, τ_m, α)."""
    return verify_values(system, cert.method, cert.values, cert.tau_M, cert.tau_m, cert.alpha)


def _finite_matrix(value, shape, name):
    M = np.asarray(value, dtype=float)
    if M.shape != shape:
        raise _Malformed(f"{name} has shape {M.shape}, expected {shape}")
    if not np.all(np.isfinite(M)):
        raise _Malformed(f"{name} is not finite")
    return M


def _clock_psd(system, W, name):
    """:func:`semidefinite_part` of each clock's block of ``W`` (re-embedded, zero elsewhere)."""
    out, refuted = [], []
    for li, (comps, Wl) in enumerate(zip(system.clocks, W)):
        Wl = _finite_matrix(Wl, (system.p, system.p), f"{name}_{li + 1}")
        block, check = semidefinite_part(f"{name}_{li + 1}", Wl[np.ix_(comps, comps)])
        full = np.zeros((system.p, system.p))
        if check is not None:
            refuted.append(check)
        else:
            full[np.ix_(comps, comps)] = block
        out.append(full)
    return out, refuted


def _verify_lkf(system, method, values, tau_M, alpha):
    n, p, L = system.n, system.p, system.L
    P = _finite_matrix(values["P"], (n, n), "P")
    P = (P + P.T) / 2
    if len(values["W"]) != L:
        raise _Malformed(f"{len(values['W'])} weights W for {L} clocks")
    W, refuted = _clock_psd(system, values["W"], "W")
    used = {"P": P, "W": W}
    q, mu = 0, None
    if "mu" in values and values["mu"] is not None:
        mu = float(values["mu"])
        if not math.isfinite(mu):
            raise _Malformed("mu is not finite")
        q = system.D.shape[1]
        used["mu"] = mu
    checks = [positive_definite("P positive definite", P)]
    base = "wirtinger" if method == "looped" else method
    Phi0 = lkf_matrix(system, P, W, tau_M, alpha, base, inputs=q)
    scale0 = lkf_scale(system, P, W, tau_M, alpha, base, q)
    m = n + p + q
    if mu is not None:
        Jw = np.eye(m)[n + p:]
        Phi0 = Phi0 - mu * Jw.T @ Jw
        scale0 += abs(mu) * math.sqrt(q)
    if method != "looped":
        checks.append(negative_definite(f"{method} LMI", Phi0, scale0))
        return verdict(checks, used, refuted)
    refuted += _looped_checks(system, values, used, checks, Phi0, scale0, tau_M, alpha, q)
    return verdict(checks, used, refuted)


def _looped_checks(system, values, used, checks, Phi0, scale0, tau_M, alpha, q):
    """Append to ``checks`` the looped functional's conditions: its LMI at every vertex
    ``d ∈ {0, τ_M}^L`` of the clocks' ages, and its positivity; record N, S, U in ``used``
    and return the clocks whose U is refuted (see :func:`_clock_psd`)."""
    n, p, L = system.n, system.p, system.L
    m, P = n + p + q, used["P"]
    N = [_finite_matrix(v, (n, p), f"N_{li + 1}") for li, v in enumerate(values["N"])]
    S = [_finite_matrix(v, (p, p), f"S_{li + 1}") for li, v in enumerate(values["S"])]
    if not len(N) == len(S) == len(values["U"]) == L:
        raise _Malformed("N, S and U need one matrix per clock")
    S = [(v + v.T) / 2 for v in S]
    U, refuted_u = _clock_psd(system, values["U"], "U")
    used.update(N=N, S=S, U=U)
    Mx = np.hstack([system.A, system.G, np.zeros((n, q))])
    Mz = np.hstack([system.E, system.F, np.zeros((p, q))])
    Jx = np.eye(m)[:n]
    Jz = np.eye(m)[n:n + p]
    e = math.exp(-2 * alpha * tau_M)
    # V̇ + 2αV <= ζ^T (const + Σ_l d_l Φ_l) ζ, from the definitions in the module docstring
    const = sum(-_He(Jx.T @ N[li] @ Jz) - Jz.T @ S[li] @ Jz - (e / tau_M) * Jz.T @ U[li] @ Jz
                for li in range(L))
    phis = [_He(Mx.T @ N[li] @ Jz) + _He(Jx.T @ N[li] @ Mz) + _He(Jz.T @ S[li] @ Mz)
            + 2 * alpha * (_He(Jx.T @ N[li] @ Jz) + Jz.T @ S[li] @ Jz)
            + Mz.T @ U[li] @ Mz - (e / tau_M**2) * Jz.T @ U[li] @ Jz
            for li in range(L)]
    fro = np.linalg.norm
    nMx, nMz = float(fro(Mx)), float(fro(Mz))
    scale_const = sum(2 * fro(N[li]) + fro(S[li]) + (e / tau_M) * fro(U[li]) for li in range(L))
    scale_phi = [2 * fro(N[li]) * (nMx + nMz) + 2 * fro(S[li]) * nMz
                 + 2 * alpha * (2 * fro(N[li]) + fro(S[li]))
                 + (nMz**2 + e / tau_M**2) * fro(U[li]) for li in range(L)]
    for vertex in itertools.product((0.0, tau_M), repeat=L):
        X = Phi0 + const + sum(d * ph for d, ph in zip(vertex, phis))
        scale = scale0 + scale_const + sum(d * s for d, s in zip(vertex, scale_phi))
        label = ", ".join("tau_M" if d else "0" for d in vertex)
        checks.append(negative_definite(f"looped LMI at d = ({label})", X, scale))
    pos = np.zeros((n + p, n + p))
    pos[:n, :n] = P
    for li in range(L):
        pos[:n, n:] += N[li]
        pos[n:, :n] += N[li].T
        pos[n:, n:] += S[li] / tau_M + e * U[li] / tau_M**2
    checks.append(positive_definite("looped positivity", pos, fro(P) + sum(
        2 * fro(N[li]) + fro(S[li]) / tau_M + e * fro(U[li]) / tau_M**2 for li in range(L))))
    return refuted_u


def _verify_clock(system, values, tau_M, tau_m, alpha):
    if system.L != 1:
        raise _Malformed(f"the clock certificate is for one clock, the system has {system.L}")
    n, p = system.n, system.p
    m = n + p
    Ps = [_finite_matrix(P, (m, m), f"P(d_{j})") for j, P in enumerate(values["P_nodes"])]
    K = len(Ps) - 1
    if K < 1:
        raise _Malformed("the clock certificate needs at least two nodes")
    Ps = [(P + P.T) / 2 for P in Ps]
    first = _jump_first_node(tau_M, tau_m, K)
    if first == 0:  # the structural zero that makes J P(0) J ⪯ P(0) exact
        Ps[0] = Ps[0].copy()
        Ps[0][:n, n:] = 0.0
        Ps[0][n:, :n] = 0.0
    h = tau_M / K
    M = system.flow
    J = system.reset(0)
    fro = np.linalg.norm
    nM = float(fro(M))
    norms = [float(fro(P)) for P in Ps]
    checks = [positive_definite(f"P(d_{j}) positive definite", P) for j, P in enumerate(Ps)]
    for j in range(K):
        slope = (Ps[j + 1] - Ps[j]) / h
        for k in (j, j + 1):
            X = -slope + Ps[k] @ M + M.T @ Ps[k] + 2 * alpha * Ps[k]
            scale = (norms[j] + norms[j + 1]) / h + 2 * norms[k] * (nM + alpha)
            checks.append(negative_definite(f"flow LMI on segment {j + 1} at node {k}", X,
                                            scale))
    for j in range(max(first, 1), K + 1):
        checks.append(negative_definite(f"jump at node {j}", J @ Ps[j] @ J - Ps[0],
                                        norms[j] + norms[0]))
    return verdict(checks, {"P_nodes": Ps})


def _verify(system, built, tau_M, tau_m, alpha):
    """:func:`verify_values` of the solver's solution in ``built``."""
    values = _solution(system, built)
    if values is None:
        return _malformed("the solver returned no values")
    return verify_values(system, built["method"], values, tau_M, tau_m, alpha)


# ------------------------------------------------------------------------------ public API
#: Built problems by the content of the system (:meth:`SampledDataSystem.signature`) and the
#: options; the least recently used is dropped beyond :data:`_CACHE_SIZE`.  Each problem is
#: compiled once (DPP) and re-solved with new τ_M and α.  Measured (a loaded 2-core machine):
#: the clock bisection of the standard benchmark (32 segments) 3.6 s with the cache, 28 s
#: without; the default example's largest τ_M at (13, 1.2, 1) 1.4 s against 3.8 s; the
#: wirtinger bisection of the benchmark 1.4 s either way (its compile is cheap).  Hashing the
#: matrices costs microseconds per call.
_CACHE = OrderedDict()
#: Problems kept (a network's distinct blocks, times the methods and options in use).
_CACHE_SIZE = 16


def _built(system, method, with_input, segments):
    key = (system.signature(), method, bool(with_input), int(segments) if method == "clock"
           else None)
    if key in _CACHE:
        _CACHE.move_to_end(key)
    else:
        _CACHE[key] = _problem(system, method, with_input, segments)
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return _CACHE[key]


def certify(system, tau_M, tau_m=0.0, method="wirtinger", alpha=0.0, segments=32,
            with_input=False):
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


def max_tau_M(system, tau_m=0.0, method="wirtinger", alpha=0.0, hi=None, rel_tol=1e-3,
              segments=32, max_steps=40, start=None, progress=None):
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
    scale = 1.0 / max(np.linalg.norm(system.flow, 2), 1e-12)
    cert = None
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
    lo_cert = cert
    hi = hi or 2 * lo
    steps = 0
    while steps < max_steps:  # grow until infeasible
        cert = certify(system, hi, tau_m, method, alpha, segments)
        steps += 1
        _report(progress, f"tau_M in [{lo:.4g}, >{hi:.4g}] s")
        if not cert.certified:
            break
        lo, lo_cert, hi = hi, cert, hi * 2
        if hi > 1e6:
            return lo, lo_cert
    while hi - lo > rel_tol * lo and steps < max_steps:
        mid = (lo + hi) / 2
        cert = certify(system, mid, tau_m, method, alpha, segments)
        steps += 1
        if cert.certified:
            lo, lo_cert = mid, cert
        else:
            hi = mid
        _report(progress, f"tau_M in [{lo:.4g}, {hi:.4g}] s")
    return lo, lo_cert


def decay_rate(system, tau_M, tau_m=0.0, method="wirtinger", rel_tol=2e-2, segments=32,
               max_steps=30, lower=None, progress=None):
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
    lo_cert = None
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
    steps = 0
    while steps < max_steps:
        cert = certify(system, tau_M, tau_m, method, hi, segments)
        steps += 1
        _report(progress, f"alpha in [{lo:.4g}, >{hi:.4g}] 1/s")
        if not cert.certified:
            break
        lo, lo_cert, hi = hi, cert, hi * 4
    while hi - lo > rel_tol * max(lo, 1e-9) and steps < max_steps:
        mid = (lo + hi) / 2 if lo > 0 else hi / 4
        cert = certify(system, tau_M, tau_m, method, mid, segments)
        steps += 1
        if cert.certified:
            lo, lo_cert = mid, cert
        else:
            hi = mid
        _report(progress, f"alpha in [{lo:.4g}, {hi:.4g}] 1/s")
        if lo == 0 and hi < 1e-8:
            break
    return lo, lo_cert


#: Fractions of the certified decay rate at which :func:`input_certificates` seeks the
#: input-to-state certificates (a coarse grid: μ/α is flat near its minimum).
INPUT_RATE_FRACTIONS = (0.1, 0.3, 0.5, 0.7, 0.9)


def input_certificates(system, tau_M, tau_m=0.0, method="wirtinger", alphas=None):
    """Certificates of ``V̇ + 2αV <= μ ||w||²`` (``with_input=True``) on a grid of rates α.

    Returns ``(rate, decay_certificate, pairs)``: the certified decay rate (bisection to 10 %)
    with its certificate, and ``(α, certificate)`` for every α of ``alphas`` (default:
    :data:`INPUT_RATE_FRACTIONS` of that rate) certified with a finite μ — none when no
    positive rate is certified.
    """
    rate, cert = decay_rate(system, tau_M, tau_m, method, rel_tol=0.1)
    if not rate:
        return rate, cert, []
    pairs = []
    for a in (alphas if alphas is not None else rate * np.array(INPUT_RATE_FRACTIONS)):
        c = certify(system, tau_M, tau_m, method, float(a), with_input=True)
        if c.certified and c.mu is not None:
            pairs.append((float(a), c))
    return rate, cert, pairs


def ultimate_bound(system, tau_M, delta0, tau_m=0.0, method="wirtinger", alphas=None):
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
    best = (None, None)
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
        bound = math.sqrt(len(groups)) * math.sqrt(kappa * max(c.mu, 0.0) / (2 * a)) * delta0
        if best[0] is None or bound < best[0]:
            best = (bound, c)
    return best
