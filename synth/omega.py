"""The diagonal matrix Ω of Lemma 14 and its quantities ρ, ω_max, ω_min (2.13)–(2.15).

Lemma 14 guarantees, for the nonsingular M-matrix ``H = L + B`` (Lemma 18), a positive diagonal
``Ω = diag(ω)`` with

.. math::  H^T Ω + Ω H \\succ 0,

and the thesis then uses ``ω_max = max ω_i`` (2.13), ``ω_min = min ω_i`` (2.14) and
``ρ = λ_min(H^T Ω + Ω H)`` (2.15).  Ω is far from unique: it has a free positive scale (ρ, ω_max
and ω_min all scale with it, so ``c̄_min = ω_max/ρ`` of (2.22) does not, but k1 of (A.13) grows
like √scale and k4 of (A.22) like 1/√scale) and a free shape.

Methods (``method=`` registry :data:`OMEGA_METHODS`)
-------------------------------------------------------
``"lmi"``
    The plain LMI: minimise ``trace Ω`` subject to ``ω_i >= 1`` and ``H^T Ω + Ω H ⪰ I``
    (cvxpy + Clarabel).  This is the baseline a user would get from the textbook LMI.
``"lmi-optimized"``
    Shape and scale chosen to maximise an *objective* (the pipeline passes the admissible
    ``ε*``, so that ``λ_max = ε* θ_max`` is as large as possible).  For the thesis formulas the
    objective depends on Ω through ``ρ``, ``ω_max`` and ``ω_min`` only, and increases with
    ``ρ`` and ``ω_min`` and decreases with ``ω_max``; by scale invariance one may fix
    ``ω_max <= 1``, and then every optimum is attained by the SDP

    .. math::  ρ^*(t) = \\max\\{s : H^T Ω + Ω H ⪰ s I,\\; t <= ω_i <= 1\\}

    for some ``t = ω_min`` in (0, 1]: the optimum Ω° (normalised to ``ω°_max = 1``) is feasible
    for ``t° = ω°_min``, and the SDP's solution there is at least as good.  ρ* is concave in
    ``t``, so for the thesis objective the value along the search is bounded below by a
    log-concave (unimodal) function of ``t`` with the same maximum; a coarse grid over
    ``log10 t`` followed by a golden-section refinement finds it.  Each SDP is solved once
    per ``t`` from one parametrised cvxpy problem (built once, DPP), every candidate is
    re-evaluated with an independent eigenvalue computation, and the scale is then optimised
    by a one-dimensional search.
``"closed-form"``
    The M-matrix construction ``Ω = diag(y_i / x_i)`` with ``H x = 1`` and ``H^T y = 1``: with
    ``X = diag(x)``, ``X (H^T Ω + Ω H) X = G + G^T`` where ``G = diag(y) H X`` is a Z-matrix
    with row sums ``y > 0`` and column sums ``x > 0``, so ``G + G^T`` is strictly diagonally
    dominant and ``H^T Ω + Ω H ≻ 0`` (the proof is this sentence; the existence of such an Ω
    is [BP94]_ Ch. 6, Thm 2.3 (H24), the reference [164] of Lemma 14).  One sparse LU
    factorisation and two solves: it scales to many thousands of followers.  The Gershgorin
    bound ``ρ >= min(x + y)/max(x)^2`` that the construction implies is checked against the
    computed ρ.  The scale is optimised as above; the shape is not.
``"auto"``
    ``"lmi-optimized"`` up to :data:`LMI_LIMIT` followers, ``"closed-form"`` beyond.

Every Ω, whichever method produced it, is re-verified by :func:`verify_omega` before use.

References
----------
.. [BP94] A. Berman and R. J. Plemmons, *Nonnegative Matrices in the Mathematical Sciences*,
   SIAM, 1994.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from .exceptions import InputError, SolverError, VerificationError
from .graph import DENSE_LIMIT

__all__ = [
    "OmegaResult",
    "OMEGA_METHODS",
    "LMI_LIMIT",
    "verify_omega",
    "omega_lmi",
    "omega_closed_form",
    "omega_lmi_optimized",
    "optimize_scale",
    "best_scale",
    "select_omega",
]

#: Largest N for which ``method="auto"`` runs the optimised LMI search (each SDP costs
#: ~0.1 s at N = 30 and ~5 s at N = 100 with Clarabel on this class of machine).
LMI_LIMIT = 40
#: Verification tolerance factor: λ_min must exceed ``64 N eps ||M||``, well above the
#: backward error of a symmetric eigensolver (O(sqrt(N) eps ||M||)).
_VERIFY_FACTOR = 64.0
_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class OmegaResult:
    """A verified Ω with the quantities of (2.13)–(2.15).

    Attributes
    ----------
    omega : ndarray, shape (N,)
        Diagonal of Ω.
    rho : float
        ``λ_min(H^T Ω + Ω H)`` (2.15), computed independently of the solver.
    omega_max, omega_min : float
        (2.13), (2.14).
    method : str
        The method that produced the shape.
    margin : float
        ``rho / ||H^T Ω + Ω H||_2`` (the verified relative margin).
    objective : float or None
        Value of the objective the shape and scale were chosen for.
    baseline : dict or None
        ``{"method", "objective", "omega"}`` of the plain solution the optimisation is compared
        with (``objective / baseline["objective"]`` is the gain).
    details : dict
        Search information (best ``t``, scale, number of SDP solves, solver statuses).
    """

    omega: np.ndarray
    rho: float
    omega_max: float
    omega_min: float
    method: str
    margin: float
    objective: float | None = None
    baseline: dict | None = None
    details: dict = field(default_factory=dict)

    @property
    def Omega(self) -> NDArray[np.float64]:
        """Ω as a dense diagonal matrix."""
        return np.diag(self.omega)

    @property
    def gain(self) -> float | None:
        """``objective / baseline objective`` (``None`` without a baseline)."""
        if self.objective is None or not self.baseline or not self.baseline.get("objective"):
            return None
        return self.objective / self.baseline["objective"]

    def scaled(self, s: float) -> OmegaResult:
        """The same Ω multiplied by ``s > 0`` (ρ, ω_max, ω_min scale with it exactly)."""
        return OmegaResult(self.omega * s, self.rho * s, self.omega_max * s, self.omega_min * s,
                           self.method, self.margin, None, None, dict(self.details))


# ---------------------------------------------------------------------------------- verification
def _lyapunov_matrix(H, omega):
    if sps.issparse(H):
        D = sps.diags(omega)
        return (H.T @ D + D @ H).tocsc()
    return H.T * omega + (omega[:, None] * H)


def verify_omega(H: np.ndarray | sps.spmatrix, omega: ArrayLike,
                 name: str = "Omega") -> tuple[float, float]:
    """Re-verify ``H^T Ω + Ω H ≻ 0`` outside any solver and return ``(ρ, margin)``.

    Parameters
    ----------
    H : ndarray or sparse matrix, shape (N, N)
    omega : array_like, shape (N,)
        Diagonal of Ω; every entry must be finite and positive.

    Returns
    -------
    rho : float
        ``λ_min(H^T Ω + Ω H)``.
    margin : float
        ``rho / ||H^T Ω + Ω H||_2``.

    Raises
    ------
    VerificationError
        If some ``ω_i`` is not positive and finite, or ``λ_min`` does not exceed
        ``64 N eps ||M||`` (a margin scaled to the norm of ``M = H^T Ω + Ω H``).

    Notes
    -----
    Up to :data:`~synth.graph.DENSE_LIMIT` followers the spectrum is computed densely with
    ``numpy.linalg.eigvalsh``.  Beyond, ``M - tol I`` is factorised as ``L D L^T`` (SuperLU with
    a symmetric ordering and no pivoting; by Sylvester's law of inertia positive pivots prove
    positive definiteness) and ρ is computed by shift-invert Lanczos on that factorisation.
    """
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 1 or not np.all(np.isfinite(omega)) or not np.all(omega > 0):
        raise VerificationError(f"{name}: diagonal entries must be finite and > 0, got {omega}")
    N = omega.size
    if N <= DENSE_LIMIT:
        Hd = H.toarray() if sps.issparse(H) else np.asarray(H, dtype=float)
        M = _lyapunov_matrix(Hd, omega)
        M = (M + M.T) / 2
        eig = np.linalg.eigvalsh(M)
        norm = float(max(abs(eig[0]), abs(eig[-1])))
        rho = float(eig[0])
    else:
        M = _lyapunov_matrix(sps.csr_matrix(H), omega)
        norm = float(abs(M).sum(axis=1).max())  # ||M||_inf >= ||M||_2 for symmetric M
        tol = _VERIFY_FACTOR * N * _EPS * norm
        shifted = (M - tol * sps.identity(N, format="csc")).tocsc()
        try:
            lu = spla.splu(shifted, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                           options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise VerificationError(
                f"{name}: H^T Omega + Omega H - tol I is singular: {exc}"
            ) from None
        if not np.array_equal(lu.perm_r, lu.perm_c):
            raise VerificationError(f"{name}: symmetric LDL^T factorisation unavailable")
        pivots = lu.U.diagonal()
        if not np.all(pivots > 0):
            raise VerificationError(
                f"{name}: H^T Omega + Omega H is not positive definite "
                f"({int(np.sum(pivots <= 0))} non-positive pivots)"
            )
        solve = spla.LinearOperator((N, N), matvec=lambda v: lu.solve(np.asarray(v).ravel()))
        value = spla.eigsh(M, k=1, sigma=0.0, which="LM", OPinv=solve,
                           return_eigenvectors=False, tol=1e-12, v0=np.ones(N))
        rho = float(value[0]) + tol  # eigenvalue of M nearest tol, i.e. lambda_min(M)
    tol = _VERIFY_FACTOR * N * _EPS * norm
    if not rho > tol:
        raise VerificationError(
            f"{name}: lambda_min(H^T Omega + Omega H) = {rho:.3e} is not above the verification "
            f"margin {tol:.1e} (64 N eps ||M||)"
        )
    return rho, rho / norm


def _result(H, omega, method, **extra):
    rho, margin = verify_omega(H, omega, name=f"Omega ({method})")
    return OmegaResult(np.asarray(omega, dtype=float), rho, float(np.max(omega)),
                       float(np.min(omega)), method, margin, **extra)


# ---------------------------------------------------------------------------------- LMI methods
def _cvxpy():
    import cvxpy as cp

    return cp


def _solve(problem, what):
    """Solve with Clarabel and return the status (cvxpy's inaccuracy warning is silenced:
    the status is checked by every caller, and an inaccurate status is never accepted)."""
    cp = _cvxpy()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise SolverError(f"{what}: Clarabel failed: {exc}") from None
    return problem.status


def omega_lmi(H: ArrayLike) -> OmegaResult:
    """The plain LMI solution: ``min trace Ω`` s.t. ``ω >= 1``, ``H^T Ω + Ω H ⪰ I`` (Lemma 14).

    Raises
    ------
    SolverError
        If Clarabel fails or returns any status other than ``optimal`` (``optimal_inaccurate``
        is not accepted).
    VerificationError
        If the returned Ω fails :func:`verify_omega`.
    """
    cp = _cvxpy()
    H = H.toarray() if sps.issparse(H) else np.asarray(H, dtype=float)
    N = H.shape[0]
    w = cp.Variable(N)
    M = H.T @ cp.diag(w) + cp.diag(w) @ H
    problem = cp.Problem(cp.Minimize(cp.sum(w)), [(M + M.T) / 2 >> np.eye(N), w >= 1])
    status = _solve(problem, "Omega LMI of Lemma 14")
    if status != cp.OPTIMAL or w.value is None:
        raise SolverError(f"Omega LMI of Lemma 14: solver status {status!r} (need 'optimal')")
    return _result(H, np.asarray(w.value, dtype=float), "lmi", details={"status": status})


def omega_closed_form(H: np.ndarray | sps.spmatrix) -> OmegaResult:
    """The M-matrix closed form ``Ω = diag(y/x)``, ``H x = 1``, ``H^T y = 1`` .

    Works with sparse ``H`` and thousands of followers.

    Raises
    ------
    VerificationError
        If ``H`` is singular or ``x``, ``y`` are not positive (then ``H`` is not a nonsingular
        M-matrix) or the result fails :func:`verify_omega`.
    """
    Hs = sps.csc_matrix(H, dtype=float)
    N = Hs.shape[0]
    try:
        lu = spla.splu(Hs)
    except RuntimeError as exc:
        raise VerificationError(f"closed-form Omega: H is singular ({exc})") from None
    x = lu.solve(np.ones(N))
    y = lu.solve(np.ones(N), trans="T")
    if not (np.all(x > 0) and np.all(y > 0)):
        raise VerificationError("closed-form Omega: H^{-1} 1 or H^{-T} 1 is not positive, "
                                "so H is not a nonsingular M-matrix")
    omega = y / x
    # Gershgorin on X M X = G + G^T gives an independent lower bound on rho
    rho_lower = float(np.min(x + y) / np.max(x) ** 2)
    result = _result(Hs if N > DENSE_LIMIT else Hs.toarray(), omega, "closed-form",
                     details={"rho_lower_bound": rho_lower})
    if result.rho < rho_lower * (1 - 1e-9):
        raise VerificationError(f"closed-form Omega: rho = {result.rho} is below its "
                                f"Gershgorin lower bound {rho_lower}")
    return result


class _ShapeProblem:
    """``max s`` s.t. ``H^T Ω + Ω H ⪰ s I``, ``t <= ω <= 1``, built once with ``t`` a Parameter."""

    def __init__(self, H):
        cp = _cvxpy()
        self.H = H
        N = H.shape[0]
        self.w = cp.Variable(N)
        self.s = cp.Variable()
        self.t = cp.Parameter(nonneg=True)
        M = H.T @ cp.diag(self.w) + cp.diag(self.w) @ H
        self.problem = cp.Problem(
            cp.Maximize(self.s),
            [(M + M.T) / 2 >> self.s * np.eye(N), self.w >= self.t, self.w <= 1],
        )
        self.solves = 0
        self.statuses = {}

    def solve(self, t):
        cp = _cvxpy()
        self.t.value = t
        try:
            status = _solve(self.problem, "Omega shape SDP")
        except SolverError:
            status = "solver_error"
        self.solves += 1
        self.statuses[status] = self.statuses.get(status, 0) + 1
        if status != cp.OPTIMAL or self.w.value is None:
            return None
        return np.asarray(self.w.value, dtype=float)


def _golden_max(f, lo, hi, grid=9, iterations=18):
    """Maximise a unimodal ``f`` on ``[lo, hi]``: a coarse grid then golden-section refinement."""
    xs = np.linspace(lo, hi, grid)
    values = [f(x) for x in xs]
    k = int(np.argmax(values))
    a, b = xs[max(k - 1, 0)], xs[min(k + 1, grid - 1)]
    best_x, best_v = xs[k], values[k]
    ratio = (math.sqrt(5) - 1) / 2
    x1, x2 = b - ratio * (b - a), a + ratio * (b - a)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        if f1 >= f2:
            b, x2, f2 = x2, x1, f1
            x1 = b - ratio * (b - a)
            f1 = f(x1)
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + ratio * (b - a)
            f2 = f(x2)
        for x, v in ((x1, f1), (x2, f2)):
            if v > best_v:
                best_x, best_v = x, v
    return best_x, best_v


def _rho_dense(H, omega):
    M = _lyapunov_matrix(H, omega)
    return float(np.linalg.eigvalsh((M + M.T) / 2)[0])


def best_scale(f: Callable[[float], float], decades: int = 12) -> tuple[float, float]:
    """Maximise ``f(s)`` over ``s in [10^-decades, 10^decades]`` by a search over ``log10 s``.

    ``f`` must be unimodal in ``log s`` (ε* is: it is the minimum of terms that are monotone in
    the scale).  Returns ``(s, f(s))``.
    """
    u, value = _golden_max(lambda u: f(10.0**u), -decades, decades, grid=4 * decades + 1,
                           iterations=40)
    return 10.0**u, value


def optimize_scale(objective: Callable[[np.ndarray, float], float], omega: np.ndarray,
                   rho: float, decades: int = 12) -> tuple[float, float]:
    """The scale ``s`` maximising ``objective(s ω, s ρ)``; returns ``(s, value)``."""
    return best_scale(lambda s: objective(omega * s, rho * s), decades)


def omega_lmi_optimized(H: ArrayLike, objective: Callable[[np.ndarray, float], float],
                        t_range: tuple[float, float] = (1e-4, 1.0)) -> OmegaResult:
    """Ω whose shape and scale maximise ``objective(omega, rho)`` (see module notes).

    Parameters
    ----------
    H : ndarray, shape (N, N)
    objective : callable
        ``objective(omega, rho) -> float`` to maximise; it must be non-decreasing in ρ and
        ω_min and non-increasing in ω_max (as ε* of Step 5 is).
    t_range : (float, float)
        Range of the lower bound ``t = ω_min`` (with ``ω_max <= 1``) searched in log scale.

    Raises
    ------
    SolverError
        If no SDP of the search returned an ``optimal`` status.
    """
    H = H.toarray() if sps.issparse(H) else np.asarray(H, dtype=float)
    shape = _ShapeProblem(H)
    candidates = {}

    def f(u):
        t = 10.0**u
        w = shape.solve(t)
        if w is None or not np.all(w > 0):
            return 0.0
        rho = _rho_dense(H, w)  # independent of the solver's s
        if not rho > 0:
            return 0.0
        s, value = optimize_scale(objective, w, rho)
        candidates[u] = (w, s, value)
        return value

    lo, hi = (math.log10(v) for v in t_range)
    u_best, value = _golden_max(f, lo, hi)
    if u_best not in candidates:
        raise SolverError(
            f"Omega shape search: no SDP returned 'optimal' (statuses {shape.statuses})"
        )
    w, s, _ = candidates[u_best]
    details = {"t": 10.0**u_best, "scale": s, "sdp_solves": shape.solves,
               "statuses": dict(shape.statuses)}
    result = _result(H, w * s, "lmi-optimized", details=details)
    return OmegaResult(result.omega, result.rho, result.omega_max, result.omega_min,
                       result.method, result.margin, objective(result.omega, result.rho),
                       None, details)


#: Valid ``method=`` names of :func:`select_omega`.
OMEGA_METHODS = ("auto", "lmi", "lmi-optimized", "closed-form")


def select_omega(H: np.ndarray | sps.spmatrix, method: str = "auto",
                 objective: Callable[[np.ndarray, float], float] | None = None) -> OmegaResult:
    """Compute a verified Ω by ``method``, optimised for ``objective`` when one is given.

    Parameters
    ----------
    H : ndarray or sparse matrix, shape (N, N)
        A nonsingular M-matrix.
    method : {"auto", "lmi", "lmi-optimized", "closed-form"}
    objective : callable, optional
        ``objective(omega, rho) -> float`` to maximise.  ``"lmi-optimized"`` optimises shape
        and scale for it; ``"lmi"`` and ``"closed-form"`` optimise only the scale.

    Returns
    -------
    OmegaResult
        With ``objective`` its value and ``baseline`` the plain, unscaled solution of the
        method's family (the plain LMI for ``"lmi"``/``"lmi-optimized"``, the closed form for
        ``"closed-form"``), so that :attr:`OmegaResult.gain` is what the optimisation buys.

    Raises
    ------
    InputError
        For an unknown method (listing the valid ones); a ``ValueError``.
    SolverError, VerificationError
        When no verified Ω can be produced.

    Notes
    -----
    Scaling a verified Ω by ``s > 0`` scales ``H^T Ω + Ω H`` and its eigenvalues exactly, and
    the verification margin is relative, so a scaled result needs no new verification.
    """
    if method not in OMEGA_METHODS:
        raise InputError(f"unknown Omega method {method!r} (valid: {', '.join(OMEGA_METHODS)})")
    N = H.shape[0]
    if method == "auto":
        method = "lmi-optimized" if N <= LMI_LIMIT else "closed-form"
    if method == "lmi-optimized" and objective is None:
        raise InputError("method 'lmi-optimized' needs an objective")
    plain = omega_closed_form(H) if method == "closed-form" else omega_lmi(H)
    if objective is None:
        return plain
    base = {"method": plain.method, "objective": objective(plain.omega, plain.rho),
            "omega": plain.omega.tolist(), "rho": plain.rho}
    s, _ = optimize_scale(objective, plain.omega, plain.rho)
    result = plain.scaled(s)
    result.details["scale"] = s
    if method == "lmi-optimized":
        shaped = omega_lmi_optimized(H, objective)
        if objective(shaped.omega, shaped.rho) >= objective(result.omega, result.rho):
            result = shaped
    value = objective(result.omega, result.rho)
    return OmegaResult(result.omega, result.rho, result.omega_max, result.omega_min,
                       result.method, result.margin, value, base, result.details)
