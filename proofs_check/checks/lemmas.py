"""Checks of the preliminaries of §2.2: Lemma 14, Lemma 15 (a)–(k), Lemma 16 and Lemma 18.

Conventions
-----------
* Graphs follow :mod:`synth.graph`: ``a[i, j] > 0`` when follower ``i`` receives follower
  ``j``'s position, the leader is node 0 and ``H = L + B``.
* An inequality ``lhs <= rhs`` is reported through the *ratio* ``lhs / rhs`` when
  ``rhs > tol``, and through ``1 + (lhs - rhs) / scale`` otherwise (``rhs`` zero or negative,
  e.g. the Rayleigh inequality (i) for an indefinite matrix, or a Loewner inequality reduced to
  ``λ_max(X - Y) <= 0``).  Either way a ratio ``<= 1`` (up to the tolerance) means that the
  claim held on that instance, and ``value`` is the worst (largest) ratio found; where the
  statement is attained (equality cases are sampled on purpose) it is 1 up to rounding.
  Identities report the largest relative residual.
* Floating-point comparisons use the relative tolerance :data:`RTOL` ``= 1e-12`` times a
  natural scale of the instance (``||A||_2 ||B||_2`` for Kronecker products, ``||x||_2^2
  ||M||_2`` for quadratic forms, ...): an inequality is violated only when
  ``lhs - rhs > RTOL * scale``.
* The instances are random but reproducible (``context.rng(check id)``) and include the edge
  cases that the statements allow: zero, rank-deficient and rank-one matrices, positive
  semi-definite ``B`` in (k), vectors with zero entries in (c)–(d), and the extremal
  instances where an inequality is an equality.

Two printed steps are wrong and are registered as refuted with their erratum id:
``E-L15-j`` (the proof of (j) writes ``(det A)^n (det B)^m`` for ``det(A ⊗ B)``, the exponents
swapped with respect to its own, correct, first formula) and ``E-L16-alpha`` (Lemma 16 states
``ᾱ >= 0`` but its proof takes ``ᾱ = W(v_0) - k/σ``, which can be negative).
"""

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from synth.exceptions import InputError

from ..registration import REFUTED, UNDECIDED, VERIFIED, CheckResult, check

__all__ = ["RTOL", "random_m_matrix", "is_hurwitz", "extremal_dde"]

#: Relative tolerance of the floating-point comparisons (times the scale of the instance).
RTOL = 1e-12
#: Tolerance on the ratio of the trajectory check of Lemma 16 (the integration is accurate to
#: ~1e-13 relative; the accuracy actually reached is measured and reported).
DDE_RTOL = 1e-9
_SQRT2 = math.sqrt(2.0)


# ============================================================================ shared helpers
def _compare(lhs, rhs, scale):
    """``(ratio, violated)`` for the claim ``lhs <= rhs`` (see the module conventions)."""
    lhs, rhs, scale = float(lhs), float(rhs), float(scale)
    tol = RTOL * scale
    violated = not lhs - rhs <= tol  # NaN counts as a violation
    if rhs > tol:
        ratio = lhs / rhs
    elif scale > 0:
        ratio = 1.0 + (lhs - rhs) / scale
    else:  # every quantity is zero: equality
        ratio = 1.0 if lhs <= rhs else math.inf
    return ratio, violated


def _fmt(value):
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _property_check(context, name, sampler, sides, what, examples=None):
    """Evaluate ``sides(instance)`` on random instances and return a :class:`CheckResult`.

    Parameters
    ----------
    context : proofs_check.context.Context
    name : str
        Check id: seeds the random stream and names saved evidence.
    sampler : callable
        ``sampler(rng, k) -> dict`` of arrays (the ``k``-th instance).
    sides : callable
        ``sides(instance) -> list of (label, lhs, rhs, scale)``, one tuple per claimed
        ``lhs <= rhs``.
    what : str
        The claim, for the detail line.
    examples : int, optional
        Number of instances (default ``context.examples``).

    Returns
    -------
    CheckResult
        ``refuted`` (with the first counterexample saved as evidence) if some
        ``lhs - rhs > RTOL * scale``, else ``verified``; ``value`` is the worst ratio.
    """
    rng = context.rng(name)
    count = context.examples if examples is None else examples
    worst, worst_label, violations, first = -math.inf, "", 0, None
    for k in range(count):
        instance = sampler(rng, k)
        for label, lhs, rhs, scale in sides(instance):
            ratio, violated = _compare(lhs, rhs, scale)
            if ratio > worst:
                worst, worst_label = ratio, label
            if violated:
                violations += 1
                if first is None:
                    first = (k, label, lhs, rhs, instance)
    if first is not None:
        k, label, lhs, rhs, instance = first
        path = context.save_evidence(name, **{key: np.asarray(v) for key, v in instance.items()})
        return CheckResult(REFUTED, f"{what}: {violations} violation(s) in {count} instances; "
                           f"first at instance {k}, {label}: {lhs!r} > {rhs!r}", float(worst),
                           evidence=path)
    return CheckResult(VERIFIED, f"{what}: holds on {count} random instances (rtol {RTOL:g}); "
                       f"worst ratio {_fmt(worst)} ({worst_label})", float(worst))


def _identity_check(context, name, sampler, residuals, what, examples=None):
    """Like :func:`_property_check` for identities: ``residuals(instance)`` returns
    ``(label, relative residual)`` pairs, each of which must be ``<= RTOL``."""
    rng = context.rng(name)
    count = context.examples if examples is None else examples
    worst, worst_label, first = 0.0, "", None
    for k in range(count):
        instance = sampler(rng, k)
        for label, residual in residuals(instance):
            residual = float(residual)
            if residual > worst or math.isnan(residual):
                worst, worst_label = residual, label
            if (not residual <= RTOL) and first is None:
                first = (k, label, residual, instance)
    if first is not None:
        k, label, residual, instance = first
        path = context.save_evidence(name, **{key: np.asarray(v) for key, v in instance.items()})
        return CheckResult(REFUTED, f"{what}: relative residual {residual:.3e} > {RTOL:g} at "
                           f"instance {k} ({label})", float(worst), evidence=path)
    return CheckResult(VERIFIED, f"{what}: holds on {count} random instances, largest relative "
                       f"residual {worst:.2e} ({worst_label}; rtol {RTOL:g})", float(worst))


def _decide(expr):
    """Three-valued truth of a sympy relational: True, False or None (could not decide)."""
    value = sp.simplify(expr)
    if value is sp.true:
        return True
    if value is sp.false:
        return False
    return None


def _is_zero(expr):
    """Three-valued zero test of a sympy expression.

    True when expansion, cancellation or simplification reduces it to 0; False when it is
    non-zero at some rational point (sympy decides the sign of the value); None otherwise.
    """
    e = sp.expand(expr)
    if e == 0:
        return True
    for simplify in (lambda z: sp.cancel(sp.powsimp(z)), sp.simplify):
        e = simplify(e)
        if e == 0:
            return True
    if e.is_zero is False:
        return False
    symbols = sorted(e.free_symbols, key=str)
    for trial in range(3):
        point = {sym: sp.Rational(2 * i + 3 + trial, 7 + i + 2 * trial)
                 for i, sym in enumerate(symbols)}
        if sp.simplify(e.subs(point)).is_zero is False:
            return False
    return None


# ============================================================================ Lemma 14
def random_m_matrix(rng: np.random.Generator, n: int,
                    kind: str = "dense") -> NDArray[np.float64]:
    """A random nonsingular M-matrix (Definition 13) of size ``n``.

    The semipositivity construction: draw a non-negative off-diagonal part ``N``, a positive
    ``x`` and a positive ``r``, and set the diagonal so that ``W x = r``, i.e.
    ``w_ii = (sum_j N_ij x_j + r_i) / x_i``.  A Z-matrix with ``W x > 0`` for some ``x > 0``
    is a nonsingular M-matrix ([BP94]_ Ch. 6, Thm 2.3, condition I27).

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
        Size, ``n >= 1``.
    kind : {"dense", "sparse", "symmetric", "laplacian"}
        ``"dense"``/``"sparse"``: non-symmetric weighted off-diagonal part of density 1 or
        ~``2/n``; ``"symmetric"``: a symmetric one; ``"laplacian"``: ``H = L + B`` of a random
        weighted digraph with a directed spanning tree rooted at the leader (built with
        :meth:`synth.graph.Network.from_edges`), a nonsingular M-matrix by Lemma 18.

    Returns
    -------
    ndarray, shape (n, n)

    References
    ----------
    .. [BP94] A. Berman and R. J. Plemmons, *Nonnegative Matrices in the Mathematical
       Sciences*, SIAM, 1994.

    Examples
    --------
    >>> W = random_m_matrix(np.random.default_rng(0), 5)
    >>> bool(np.all(np.linalg.eigvals(W).real > 0))
    True
    """
    if kind == "laplacian":
        return _random_network(rng, n, mode="tree", integer=False).H
    if kind not in ("dense", "sparse", "symmetric"):
        raise InputError(f"unknown kind {kind!r}; valid: dense, sparse, symmetric, laplacian")
    density = 1.0 if kind == "dense" else min(1.0, 2.0 / max(n - 1, 1))
    N = rng.lognormal(0.0, 1.0, (n, n)) * (rng.random((n, n)) < density)
    np.fill_diagonal(N, 0.0)
    if kind == "symmetric":
        N = np.triu(N, 1)
        N = N + N.T
    x = rng.uniform(0.2, 1.0, n)
    r = rng.uniform(0.05, 1.0, n) * (1.0 + N.sum(axis=1))
    if kind == "symmetric":
        x = np.ones(n)  # W 1 = r > 0 keeps W symmetric
    W = -N
    np.fill_diagonal(W, (N @ x + r) / x)
    return W


def _not_m_matrix(rng, n):
    """A Z-matrix ``s I - N`` with ``N > 0`` off the diagonal and ``0 < s < ρ(N)``: not an
    M-matrix (its eigenvalue ``s - ρ(N)`` is negative), though its diagonal is positive."""
    N = rng.uniform(0.1, 1.0, (n, n))
    np.fill_diagonal(N, 0.0)
    s = rng.uniform(0.2, 0.9) * max(abs(np.linalg.eigvals(N)))
    return s * np.eye(n) - N


def _lemma14_instance(W):
    """Check Lemma 14 on one matrix: ``(ok, margin, message)``.

    ``ok`` is True when W is a nonsingular M-matrix (Definition 13, decided with numpy
    eigenvalues) and the closed-form Ω of :func:`synth.omega.omega_closed_form` is positive
    with ``λ_min(Ω W + W^T Ω) > 64 n eps ||Ω W + W^T Ω||_2`` recomputed here; False when W is
    an M-matrix and no Ω is found or it fails; None when W is not an M-matrix (the lemma does
    not apply).  ``margin`` is ``λ_min / ||·||_2``.
    """
    from synth.exceptions import SynthError
    from synth.omega import omega_closed_form

    n = W.shape[0]
    off = W - np.diag(np.diag(W))
    if np.any(off > 0) or np.any(np.diag(W) <= 0) or np.any(np.linalg.eigvals(W).real <= 0):
        return None, math.nan, "not a nonsingular M-matrix (Definition 13)"
    try:
        omega = omega_closed_form(W).omega
    except SynthError as exc:
        return False, math.nan, f"no Omega: {exc}"
    if not np.all(omega > 0):
        return False, math.nan, "Omega has a non-positive entry"
    M = omega[:, None] * W + W.T * omega
    eig = np.linalg.eigvalsh((M + M.T) / 2)
    norm = max(abs(eig[0]), abs(eig[-1]))
    margin = eig[0] / norm
    if not eig[0] > 64 * n * np.finfo(float).eps * norm:
        return False, margin, f"lambda_min(Omega W + W^T Omega) = {eig[0]:.3e} is not > 0"
    return True, margin, ""


def _lemma14_negative(W):
    """The negative control on a Z-matrix that is not an M-matrix: True when ``x = W^-1 1``
    is not positive and both the closed form and the LMI of :mod:`synth.omega` fail."""
    from synth.exceptions import SolverError, VerificationError
    from synth.omega import omega_closed_form, omega_lmi

    try:
        x = np.linalg.solve(W, np.ones(W.shape[0]))
        semipositive = bool(np.all(x > 0))
    except np.linalg.LinAlgError:
        semipositive = False
    failures = 0
    for method in (omega_closed_form, omega_lmi):
        try:
            method(W)
        except (SolverError, VerificationError):
            failures += 1
    return (not semipositive) and failures == 2


def _lemma14_exact_control():
    """Exactly: ``W = [[1, -2], [-2, 1]]`` (a Z-matrix with eigenvalue -1) admits no positive
    diagonal Ω with ``Ω W + W^T Ω ≻ 0``.  With the scale fixed, ``Ω = diag(1, w)`` and
    ``det = -4 (w^2 + w + 1) < 0`` for every real w.  Returns True/False/None."""
    w = sp.Symbol("w", positive=True)
    W = sp.Matrix([[1, -2], [-2, 1]])
    Omega = sp.diag(1, w)
    det = sp.factor((Omega * W + W.T * Omega).det())
    feasible = sp.solve_univariate_inequality(det > 0, w, relational=False)
    if feasible.intersect(sp.Interval.open(0, sp.oo)) == sp.S.EmptySet:
        return True
    return False


@check("L14-omega", ("Lemma 14",), "numeric")
def _check_lemma14(context):
    """Lemma 14: every nonsingular M-matrix W has a positive diagonal Ω with ΩW + WᵀΩ ≻ 0.

    Random M-matrices of sizes 2..30 (non-symmetric dense and sparse weighted, symmetric, and
    ``H = L + B`` of random pinned digraphs with a spanning tree) get Ω from
    :func:`synth.omega.omega_closed_form`; ``λ_min(ΩW + WᵀΩ)`` is recomputed with
    ``numpy.linalg.eigvalsh`` and must exceed ``64 n eps ||ΩW + WᵀΩ||_2``.  Negative controls:
    Z-matrices ``sI - N`` with ``s < ρ(N)`` (not M-matrices) must make the closed form and
    the LMI :func:`synth.omega.omega_lmi` fail and have ``W^{-1} 1`` not positive, and the
    2×2 control ``[[1, -2], [-2, 1]]`` is shown exactly to admit no Ω.

    ``value`` is the smallest relative margin ``λ_min / ||ΩW + WᵀΩ||_2`` (> 0: held).
    """
    rng = context.rng("L14-omega")
    kinds = ("dense", "sparse", "symmetric", "laplacian")
    worst, failures, skipped = math.inf, [], 0
    for k in range(context.examples):
        n = int(rng.integers(2, 31))
        W = random_m_matrix(rng, n, kinds[k % 4])
        ok, margin, message = _lemma14_instance(W)
        if ok is None:
            skipped += 1
            continue
        if ok is False:
            failures.append((k, message, W))
        else:
            worst = min(worst, float(margin))
    if skipped:
        return CheckResult(UNDECIDED, f"{skipped} generated matrices were not M-matrices "
                           "(generator error)")
    if failures:
        k, message, W = failures[0]
        path = context.save_evidence("L14-omega", W=W)
        return CheckResult(UNDECIDED, f"Lemma 14: Omega not found or not verified for "
                           f"{len(failures)} M-matrices (first #{k}: {message}); Lemma 14 is a "
                           "theorem, so this is a numerical failure", worst, evidence=path)
    controls = max(3, context.examples // 40)
    negatives = [_lemma14_negative(_not_m_matrix(rng, int(rng.integers(2, 7))))
                 for _ in range(controls)]
    exact = _lemma14_exact_control()
    if not all(negatives) or exact is not True:
        return CheckResult(UNDECIDED, "Lemma 14: a negative control (Z-matrix that is not an "
                           "M-matrix) was not rejected, so the test cannot discriminate", worst)
    return CheckResult(VERIFIED, f"Lemma 14: Omega W + W^T Omega > 0 verified with numpy for "
                       f"{context.examples} random M-matrices (n = 2..30; {', '.join(kinds)}); "
                       f"smallest margin lambda_min/||.|| = {worst:.3e}; {controls} non-M "
                       "Z-matrices rejected (no LMI solution, W^-1 1 not positive) and "
                       "[[1,-2],[-2,1]] proved to admit no Omega exactly", worst)


# ============================================================================ Lemma 15
def _dims(rng, low=1, high=8):
    return int(rng.integers(low, high + 1))


def _random_matrix(rng, n, k, m=None):
    """A random ``n × m`` matrix; ``k`` cycles through the edge cases."""
    m = n if m is None else m
    scale = 10.0 ** rng.uniform(-3, 3)
    case = k % 6
    if case == 0:
        return np.zeros((n, m))
    if case == 1:  # rank one: ||A||_2 = ||A||_F
        return scale * np.outer(rng.standard_normal(n), rng.standard_normal(m))
    if case == 2 and n == m:  # multiple of an orthogonal matrix: ||A||_F = sqrt(n) ||A||_2
        Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
        return scale * Q
    if case == 3:  # rank-deficient
        r = int(rng.integers(0, min(n, m) + 1))
        return scale * rng.standard_normal((n, r)) @ rng.standard_normal((r, m))
    return scale * rng.standard_normal((n, m))


def _random_vector(rng, n, k, nonnegative=False):
    scale = 10.0 ** rng.uniform(-3, 3)
    case = k % 6
    if case == 0:
        x = np.zeros(n)
    elif case == 1:  # a basis vector: equality in the left inequalities
        x = np.zeros(n)
        x[rng.integers(n)] = scale
    elif case == 2:  # constant: equality in the right inequalities
        x = np.full(n, scale)
    elif case == 3:  # some zero entries
        x = scale * rng.standard_normal(n) * (rng.random(n) < 0.5)
    else:
        x = scale * rng.standard_normal(n)
    return np.abs(x) if nonnegative else x


def _random_spd(rng, n, k, semidefinite=False):
    """A symmetric positive definite (or, with ``semidefinite``, possibly singular PSD)
    matrix with condition number up to 1e4 and scale 1e-3..1e3."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    scale = 10.0 ** rng.uniform(-3, 3)
    case = k % 5
    if case == 0:
        eig = np.full(n, 1.0)  # a multiple of I: equality everywhere
    else:
        eig = 10.0 ** rng.uniform(-4, 0, n)
    if semidefinite and case in (1, 3):
        eig[rng.random(n) < 0.5] = 0.0
        if case == 3:
            eig[:] = 0.0
    M = scale * (Q * eig) @ Q.T
    return (M + M.T) / 2


def _sample_15a(rng, k):
    n = _dims(rng)
    return {"A": _random_matrix(rng, n, k)}


def _sides_15a(inst):
    A = inst["A"]
    n = A.shape[0]
    norm2, normF = np.linalg.norm(A, 2), np.linalg.norm(A, "fro")
    return [("||A||_2 <= ||A||_F", norm2, normF, normF),
            ("||A||_F <= sqrt(n) ||A||_2", normF, math.sqrt(n) * norm2, normF)]


def _sample_15b(rng, k):
    return {"x": _random_vector(rng, _dims(rng), k)}


def _sides_15b(inst):
    x = inst["x"]
    n = x.size
    n1, n2 = np.linalg.norm(x, 1), np.linalg.norm(x, 2)
    return [("||x||_2 <= ||x||_1", n2, n1, n1),
            ("||x||_1 <= sqrt(n) ||x||_2", n1, math.sqrt(n) * n2, n1)]


def _sample_15cd(rng, k):
    return {"x": _random_vector(rng, _dims(rng), k, nonnegative=True)}


def _sides_15c(inst):
    x = inst["x"]
    n = x.size
    lhs, rhs = np.sum(np.sqrt(x)), math.sqrt(n) * math.sqrt(np.sum(x))
    # the proof: ||X||_1 = sum sqrt(x_i) and ||X||_2 = sqrt(sum x_i) for X = sqrt(x), then (b)
    X = np.sqrt(x)
    return [("sum sqrt(x_i) <= sqrt(n) sqrt(sum x_i)", lhs, rhs, max(lhs, rhs)),
            ("proof: ||X||_1 <= sqrt(n) ||X||_2", np.linalg.norm(X, 1),
             math.sqrt(n) * np.linalg.norm(X, 2), max(lhs, rhs))]


def _sides_15d(inst):
    x = inst["x"]
    lhs, rhs = np.sum(x**2), np.sum(x) ** 2
    return [("sum x_i^2 <= (sum x_i)^2", lhs, rhs, rhs)]


def _sample_kron(rng, k):
    m, n = _dims(rng), _dims(rng)
    return {"A": _random_matrix(rng, m, k), "B": _random_matrix(rng, n, k + 3)}


def _matched_spectra(A, B):
    """Largest distance, relative to ``||A||_2 ||B||_2``, between the eigenvalues of
    ``A ⊗ B`` and the products ``μ_i ν_j`` under an optimal one-to-one matching."""
    scale = np.linalg.norm(A, 2) * np.linalg.norm(B, 2)
    if scale == 0:
        return 0.0
    lam = np.linalg.eigvals(np.kron(A, B))
    prod = np.outer(np.linalg.eigvals(A), np.linalg.eigvals(B)).ravel()
    cost = np.abs(lam[:, None] - prod[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max() / scale)


def _residuals_15e(inst):
    return [("eig(A kron B) = {mu_i nu_j} (matched)", _matched_spectra(inst["A"], inst["B"]))]


def _exact_15e(A, B):
    """Exactly: ``det(λI - A ⊗ B) = Res_x(p_A(x), Π_j (λ - x ν_j))`` where
    ``Π_j (λ - x ν_j) = x^n p_B(λ/x)``; for monic ``p_A`` the resultant is
    ``Π_i Π_j (λ - μ_i ν_j)``, so equality is Lemma 15 (e) with multiplicities, also for
    defective matrices.  Returns True/False/None."""
    lam, x = sp.symbols("lambda x")
    A, B = sp.Matrix(A), sp.Matrix(B)
    n = B.shape[0]
    pA = A.charpoly(x).as_expr()
    pB = B.charpoly(x).as_expr()
    g = sp.expand(sp.cancel(x**n * pB.subs(x, lam / x)))
    target = sp.resultant(pA, g, x)
    kron = _kron_exact(A, B)
    return _is_zero(kron.charpoly(lam).as_expr() - target)


def _residuals_15f(inst):
    A, B = inst["A"], inst["B"]
    K = np.kron(A, B)
    scale = (np.linalg.norm(A, 2) * np.linalg.norm(B, 2)) or 1.0
    lhs = np.linalg.norm(K, 2)
    # the proof: ||A⊗B||^2 = ρ((A⊗B)^T (A⊗B)) = ρ(A^T A ⊗ B^T B) = ρ(A^T A) ρ(B^T B)
    rho1 = max(abs(np.linalg.eigvalsh(K.T @ K)))
    rho2 = max(abs(np.linalg.eigvalsh(np.kron(A.T @ A, B.T @ B))))
    rho3 = max(abs(np.linalg.eigvalsh(A.T @ A))) * max(abs(np.linalg.eigvalsh(B.T @ B)))
    return [("||A kron B||_2 = ||A||_2 ||B||_2",
             abs(lhs - np.linalg.norm(A, 2) * np.linalg.norm(B, 2)) / scale),
            ("proof: ||A kron B||^2 = rho(K^T K)", abs(lhs**2 - rho1) / scale**2),
            ("proof: rho(K^T K) = rho(A^T A kron B^T B)", abs(rho1 - rho2) / scale**2),
            ("proof: = rho(A^T A) rho(B^T B)", abs(rho2 - rho3) / scale**2)]


def _sample_15g(rng, k):
    n = _dims(rng)
    return {"A": _random_spd(rng, n, k), "B": _random_spd(rng, n, k + 2)}


def _sides_15g(inst):
    A, B = inst["A"], inst["B"]
    eig = np.linalg.eigvalsh(np.kron(A, B))
    a, b = np.linalg.eigvalsh(A), np.linalg.eigvalsh(B)
    scale = a[-1] * b[-1]
    return [("lambda_max(A kron B) <= lambda_max(A) lambda_max(B)", eig[-1], a[-1] * b[-1],
             scale),
            ("lambda_min(A) lambda_min(B) <= lambda_min(A kron B)", a[0] * b[0], eig[0], scale),
            # equality in fact (the eigenvalues are the positive products a_i b_j): both ways
            ("equality: lambda_max(A) lambda_max(B) <= lambda_max(A kron B)", a[-1] * b[-1],
             eig[-1], scale),
            ("equality: lambda_min(A kron B) <= lambda_min(A) lambda_min(B)", eig[0],
             a[0] * b[0], scale)]


def _sample_15h(rng, k):
    n = _dims(rng)
    M = _random_spd(rng, n, k)
    x = _random_vector(rng, n, k)
    y = rng.uniform(0.1, 10) * x if k % 4 == 1 else _random_vector(rng, n, k + 1)
    return {"M": M, "x": x, "y": y}


def _sides_15h(inst):
    M, x, y = inst["M"], inst["x"], inst["y"]
    rhs = math.sqrt(max(x @ M @ x, 0.0)) * math.sqrt(max(y @ M @ y, 0.0))
    scale = np.linalg.norm(M, 2) * np.linalg.norm(x) * np.linalg.norm(y)
    return [("x^T M y <= sqrt(x^T M x) sqrt(y^T M y)", x @ M @ y, rhs, scale)]


def _sample_15i(rng, k):
    n = _dims(rng)
    G = _random_matrix(rng, n, k + 4)
    M = (G + G.T) / 2  # symmetric, indefinite in general
    if k % 3 == 1:  # an eigenvector: equality
        x = np.linalg.eigh(M)[1][:, rng.integers(n)] * rng.uniform(0.1, 10)
    else:
        x = _random_vector(rng, n, k)
    return {"M": M, "x": x}


def _sides_15i(inst):
    M, x = inst["M"], inst["x"]
    eig = np.linalg.eigvalsh(M)
    xx, quad = x @ x, x @ M @ x
    scale = max(abs(eig[0]), abs(eig[-1])) * xx
    return [("lambda_min(M) x^T x <= x^T M x", eig[0] * xx, quad, scale),
            ("x^T M x <= lambda_max(M) x^T x", quad, eig[-1] * xx, scale)]


def _sample_15j(rng, k):
    n, m = _dims(rng), _dims(rng)
    U = rng.standard_normal((n, n))
    V = rng.standard_normal((m, m))
    return {"U": U, "V": V}


def _residuals_15j(inst):
    U, V = inst["U"], inst["V"]
    n, m = U.shape[0], V.shape[0]
    K = np.kron(U, V)
    # the columns of kron(U, V), in the order of the proof, are u^i ⊗ v^j
    cols = np.column_stack([np.kron(U[:, i], V[:, j]) for i in range(n) for j in range(m)])
    su, sv = np.linalg.svd(U, compute_uv=False), np.linalg.svd(V, compute_uv=False)
    sk = np.linalg.svd(K, compute_uv=False)
    smin = su[-1] * sv[-1]
    scale = su[0] * sv[0]
    rank_ok = smin > 1e-8 * scale  # generic bases: well conditioned
    return [("columns of kron(U, V) are u^i kron v^j", np.abs(K - cols).max() / scale),
            ("sigma_min(U kron V) = sigma_min(U) sigma_min(V) > 0",
             abs(sk[-1] - smin) / scale if rank_ok else math.inf)]


def _kron_exact(A, B):
    """``A ⊗ B`` of two sympy matrices, entry by entry: ``(A⊗B)[r, c] = A[r//p, c//q]
    B[r%p, c%q]`` for ``B`` of shape ``(p, q)``."""
    p, q = B.shape
    return sp.Matrix(A.shape[0] * p, A.shape[1] * q,
                     lambda r, c: A[r // p, c // q] * B[r % p, c % q])


def _exact_det_kron(A, B):
    """``(det(A ⊗ B), (det A)^m (det B)^n, (det A)^n (det B)^m)`` exactly (A n×n, B m×m)."""
    A, B = sp.Matrix(A), sp.Matrix(B)
    n, m = A.shape[0], B.shape[0]
    kron = _kron_exact(A, B)
    dA, dB = A.det(), B.det()
    return kron.det(), dA**m * dB**n, dA**n * dB**m


def _integer_bases(rng, n, m, swapped_differs=False):
    """Random integer matrices with non-zero determinants (and, with ``swapped_differs``,
    ``(det A)^m (det B)^n != (det A)^n (det B)^m``)."""
    while True:
        A = rng.integers(-3, 4, (n, n))
        B = rng.integers(-3, 4, (m, m))
        dA, dB = round(np.linalg.det(A)), round(np.linalg.det(B))
        if dA == 0 or dB == 0:
            continue
        if swapped_differs and dA**m * dB**n == dA**n * dB**m:
            continue
        return A, B


_LEMMA15 = {
    "a": ("inequalities", _sample_15a, _sides_15a,
          "Lemma 15 (a) ||A||_2 <= ||A||_F <= sqrt(n) ||A||_2"),
    "b": ("inequalities", _sample_15b, _sides_15b,
          "Lemma 15 (b) ||x||_2 <= ||x||_1 <= sqrt(n) ||x||_2"),
    "c": ("inequalities", _sample_15cd, _sides_15c,
          "Lemma 15 (c) sum sqrt(x_i) <= sqrt(n) sqrt(sum x_i), x_i >= 0"),
    "d": ("inequalities", _sample_15cd, _sides_15d,
          "Lemma 15 (d) sum x_i^2 <= (sum x_i)^2, x_i >= 0"),
    "e": ("identity", _sample_kron, _residuals_15e,
          "Lemma 15 (e) eigenvalues of A kron B are mu_i nu_j"),
    "f": ("identity", _sample_kron, _residuals_15f,
          "Lemma 15 (f) ||A kron B||_2 = ||A||_2 ||B||_2 (and each line of its proof)"),
    "g": ("inequalities", _sample_15g, _sides_15g,
          "Lemma 15 (g) lambda_max/min of A kron B, A, B positive definite n x n"),
    "h": ("inequalities", _sample_15h, _sides_15h,
          "Lemma 15 (h) Cauchy-Schwarz x^T M y <= sqrt(x^T M x) sqrt(y^T M y)"),
    "i": ("inequalities", _sample_15i, _sides_15i,
          "Lemma 15 (i) Rayleigh lambda_min x^T x <= x^T M x <= lambda_max x^T x"),
    "j": ("identity", _sample_15j, _residuals_15j,
          "Lemma 15 (j) (u^i kron v^j) is a basis of R^{nm}"),
}
"""Lemma 15 items: ``item -> (form, sampler, sides or residuals, claim)``; (k) is separate."""


def lemma15_item(context, item, examples=None):
    """Evaluate Lemma 15 ``item`` (``"a"`` .. ``"j"``) on random instances (no exact part)."""
    form, sampler, sides, what = _LEMMA15[item]
    name = f"L15{item}"
    runner = _property_check if form == "inequalities" else _identity_check
    return runner(context, name, sampler, sides, what, examples)


def _register_15(item, doc):
    def function(context):
        return lemma15_item(context, item)

    function.__doc__ = doc
    function.__name__ = f"_check_lemma15{item}"
    check(f"L15{item}", ("Lemma 15",), "numeric")(function)
    return function


_check_lemma15a = _register_15("a", """Lemma 15 (a): ||A||_2 <= ||A||_F <= sqrt(n) ||A||_2.

    Random ``A ∈ R^{n×n}``, n = 1..8, including zero, rank-one (left equality), multiples of
    orthogonal matrices (right equality) and rank-deficient matrices; ``value`` is the worst of
    ``||A||_2/||A||_F`` and ``||A||_F/(sqrt(n)||A||_2)``.
    """)
_check_lemma15b = _register_15("b", """Lemma 15 (b): ||x||_2 <= ||x||_1 <= sqrt(n) ||x||_2.

    Random ``x ∈ R^n``, n = 1..8, including 0, basis vectors and constant vectors (the
    equality cases); ``value`` is the worst ratio of the two sides.
    """)
_check_lemma15c = _register_15("c", """Lemma 15 (c): sum_i sqrt(x_i) <= sqrt(n) sqrt(sum_i x_i).

    Non-negative ``x`` (zeros allowed; constant x gives equality); the proof's step, (b)
    applied to ``X = (sqrt(x_i))``, is evaluated as a second pair of sides.
    """)
_check_lemma15d = _register_15("d", """Lemma 15 (d): sum_i x_i^2 <= (sum_i x_i)^2 for x_i >= 0.

    Non-negative ``x`` with zeros; a single non-zero entry gives equality.
    """)


@check("L15e", ("Lemma 15",), "numeric")
def _check_lemma15e(context):
    """Lemma 15 (e): the eigenvalues of A ⊗ B are the products μ_i ν_j (with multiplicity).

    Numerically on random (non-symmetric, rank-deficient, zero) ``A ∈ R^{m×m}``,
    ``B ∈ R^{n×n}``, m, n = 1..8: the eigenvalues of ``A ⊗ B`` are matched one-to-one with
    the products (optimal assignment) and the largest distance relative to
    ``||A||_2 ||B||_2`` must be below ``RTOL``.  Exactly, on integer matrices including
    Jordan blocks: ``det(λI - A⊗B) = Res_x(p_A(x), x^n p_B(λ/x)) = Π_ij (λ - μ_i ν_j)``.
    """
    result = lemma15_item(context, "e")
    if result.status != VERIFIED:
        return result
    rng = context.rng("L15e-exact")
    cases = [(np.array([[0, 1], [0, 0]]), np.array([[2, 1], [0, 2]])),  # defective
             (np.array([[1, 2], [3, 4]]), np.array([[0, -1], [1, 0]]))]  # complex ν
    cases += [(rng.integers(-3, 4, (int(rng.integers(1, 4)),) * 2),
               rng.integers(-3, 4, (int(rng.integers(1, 4)),) * 2)) for _ in range(3)]
    decided = [_exact_15e(A, B) for A, B in cases]
    if any(d is False for d in decided):
        A, B = cases[decided.index(False)]
        return CheckResult(REFUTED, f"Lemma 15 (e): characteristic polynomial of A kron B "
                           f"differs from prod(lambda - mu_i nu_j) for A={A.tolist()}, "
                           f"B={B.tolist()}", result.value)
    if any(d is None for d in decided):
        return CheckResult(UNDECIDED, "Lemma 15 (e): sympy could not decide an exact "
                           "characteristic-polynomial identity", result.value)
    return CheckResult(VERIFIED, result.detail + f"; exactly (characteristic polynomials) on "
                       f"{len(cases)} integer pairs including a defective one", result.value)


_check_lemma15f = _register_15("f", """Lemma 15 (f): ||A ⊗ B||_2 = ||A||_2 ||B||_2.

    Random ``A ∈ R^{n×n}``, ``B ∈ R^{m×m}`` (sizes 1..8, zero and rank-deficient included);
    each line of the printed proof — ``||A⊗B||² = ρ((A⊗B)ᵀ(A⊗B)) = ρ(AᵀA ⊗ BᵀB) =
    ρ(AᵀA)ρ(BᵀB)`` — is evaluated too.  ``value`` is the largest relative residual.
    """)


@check("L15g", ("Lemma 15",), "numeric")
def _check_lemma15g(context):
    """Lemma 15 (g): λ_max(A⊗B) <= λ_max(A)λ_max(B), λ_min(A⊗B) >= λ_min(A)λ_min(B).

    ``A, B ∈ R^{n×n}`` symmetric positive definite as printed (n = 1..8, condition numbers up
    to 1e4, scales 1e-3..1e3, multiples of I).  Both inequalities in fact hold with equality
    (by (e) the eigenvalues of ``A⊗B`` are the positive products ``a_i b_j``), which is
    checked as the reverse inequalities; the restriction to equal sizes n is not needed.
    """
    result = lemma15_item(context, "g")
    if result.status == VERIFIED:
        result.detail += "; both hold with equality (the reverse inequalities hold too)"
    return result


_check_lemma15h = _register_15("h", """Lemma 15 (h): xᵀMy <= sqrt(xᵀMx) sqrt(yᵀMy), M ≻ 0.

    Random SPD ``M`` (condition up to 1e4), ``x``, ``y`` including 0 and ``y = c x, c > 0``
    (equality).
    """)
_check_lemma15i = _register_15("i", """Lemma 15 (i): λ_min(M)xᵀx <= xᵀMx <= λ_max(M)xᵀx.

    Random symmetric, in general indefinite, ``M`` (zero and rank-deficient included) and
    ``x``, including eigenvectors (equality).  The ratio uses the additive form where the
    right-hand side is not positive (module conventions).
    """)


@check("L15j", ("Lemma 15",), "numeric")
def _check_lemma15j(context):
    """Lemma 15 (j): (u^i ⊗ v^j) is a basis of R^{nm} when (u^i), (v^j) are bases.

    Numerically: for random bases ``U ∈ R^{n×n}``, ``V ∈ R^{m×m}`` the columns of
    ``kron(U, V)`` are the ``u^i ⊗ v^j`` in the proof's order, and ``σ_min(U⊗V) =
    σ_min(U)σ_min(V) > 0``.  Exactly (sympy, random integer bases): ``det(U⊗V) =
    (det U)^m (det V)^n != 0``, the proof's first (correct) formula.  The proof's second
    formula is checked by ``L15j-proof``.
    """
    result = lemma15_item(context, "j")
    if result.status != VERIFIED:
        return result
    rng = context.rng("L15j-exact")
    for _ in range(4):
        n, m = int(rng.integers(1, 4)), int(rng.integers(1, 4))
        U, V = _integer_bases(rng, n, m)
        det_kron, first, _ = _exact_det_kron(U, V)
        if det_kron != first or det_kron == 0:
            return CheckResult(REFUTED, f"Lemma 15 (j): det(U kron V) = {det_kron} but "
                               f"(det U)^m (det V)^n = {first} for U={U.tolist()}, "
                               f"V={V.tolist()}", result.value)
    return CheckResult(VERIFIED, result.detail + "; det(U kron V) = (det U)^m (det V)^n != 0 "
                       "exactly on 4 integer pairs", result.value)


@check("L15j-proof", ("Lemma 15",), "symbolic")
def _check_lemma15j_proof(context):
    """The proof of Lemma 15 (j): its two formulas for det(A ⊗ B) disagree.

    The proof first quotes ``det(A⊗B) = (det A)^m (det B)^n`` (A n×n, B m×m; correct), then
    writes ``det([u^1⊗v^1, ..., u^n⊗v^m]) = (det A)^n (det B)^m``, exponents swapped: false
    whenever ``n != m`` and ``(det A)^{m-n} != (det B)^{m-n}``.  Decided exactly with sympy:
    symbolically for ``n = 1, m = 2`` and on a random integer pair with ``n = 2, m = 3``.
    The lemma itself is right (either product is non-zero), so the erratum ``E-L15-j`` is a
    typo.  ``value`` is the relative error of the printed formula on the integer pair.
    """
    a = sp.Symbol("a")
    B = sp.Matrix(2, 2, sp.symbols("b11 b12 b21 b22"))
    A = sp.Matrix([[a]])
    det_kron, first, printed = _exact_det_kron(A, B)
    first_ok = _is_zero(det_kron - first)
    printed_ok = _is_zero(det_kron - printed)
    rng = context.rng("L15j-proof")
    U, V = _integer_bases(rng, 2, 3, swapped_differs=True)
    d_kron, d_first, d_printed = _exact_det_kron(U, V)
    if first_ok is not True or d_kron != d_first:
        return CheckResult(UNDECIDED, "det(A kron B) = (det A)^m (det B)^n was not confirmed")
    if printed_ok is None:
        return CheckResult(UNDECIDED, "sympy could not decide det(aB) = a (det B)^2")
    if printed_ok is True and d_kron == d_printed:
        return CheckResult(VERIFIED, "the proof's (det A)^n (det B)^m equals det(A kron B)",
                           0.0)
    value = float(abs(sp.Rational(d_printed - d_kron, d_kron)))
    path = context.save_evidence("L15j-proof", A=U, B=V,
                                 dets=np.array([int(d_kron), int(d_first), int(d_printed)]))
    return CheckResult(
        REFUTED,
        f"proof of Lemma 15 (j): det(A kron B) = (det A)^n (det B)^m is false for n != m: "
        f"n=1, m=2, A=[a]: det(A kron B) = a^2 det B but the printed formula gives "
        f"a (det B)^2; A={U.tolist()}, B={V.tolist()} (n=2, m=3): det(A kron B) = {d_kron} "
        f"= (det A)^3 (det B)^2, printed (det A)^2 (det B)^3 = {d_printed}; the claim (j) "
        "holds (the correct formula is non-zero too)",
        value, erratum="E-L15-j",
        evidence=f"A={U.tolist()}, B={V.tolist()}: det(A kron B)={d_kron}, "
                 f"(det A)^n (det B)^m={d_printed} ({path})")


def _sample_15k(rng, k):
    n, m = _dims(rng), _dims(rng)
    A = _random_spd(rng, n, k)
    B = _random_spd(rng, m, k + 1, semidefinite=True)
    x = rng.standard_normal(n * m)
    return {"A": A, "B": B, "x": x}


def _sides_15k(inst):
    """λ_min(A) I⊗B ⪯ A⊗B ⪯ λ_max(A) I⊗B as ``λ_max(X - Y) <= 0`` (additive ratio), and the
    proof's expansion ``xᵀ(A⊗B)x = Σ α_ij² μ_i λ_j`` in orthonormal eigenvectors."""
    A, B, x = inst["A"], inst["B"], inst["x"]
    n = A.shape[0]
    mu, U = np.linalg.eigh(A)
    lam, V = np.linalg.eigh(B)
    K = np.kron(A, B)
    IB = np.kron(np.eye(n), B)
    scale = mu[-1] * max(lam[-1], 0.0) or 1.0
    lower = np.linalg.eigvalsh(mu[0] * IB - K)[-1]  # λ_min(A) I⊗B - A⊗B ⪯ 0
    upper = np.linalg.eigvalsh(K - mu[-1] * IB)[-1]  # A⊗B - λ_max(A) I⊗B ⪯ 0
    alpha = np.kron(U, V).T @ x  # coordinates of x in the basis (u^i ⊗ v^j), by (j)
    expansion = np.sum(alpha**2 * np.kron(mu, lam))
    quad = x @ K @ x
    xscale = scale * (x @ x)
    return [("lambda_min(A) I kron B <= A kron B", lower, 0.0, scale),
            ("A kron B <= lambda_max(A) I kron B", upper, 0.0, scale),
            ("proof: x^T (A kron B) x <= sum alpha_ij^2 mu_i lambda_j", quad, expansion, xscale),
            ("proof: sum alpha_ij^2 mu_i lambda_j <= x^T (A kron B) x", expansion, quad, xscale)]


@check("L15k", ("Lemma 15",), "numeric")
def _check_lemma15k(context):
    """Lemma 15 (k): λ_min(A) I_n⊗B ⪯ A⊗B ⪯ λ_max(A) I_n⊗B for A ≻ 0, B ⪰ 0.

    Random SPD ``A ∈ R^{n×n}`` and PSD ``B ∈ R^{m×m}`` (singular and zero B included), n, m =
    1..8: the largest eigenvalue of each difference must be ``<= RTOL ||A||_2 ||B||_2``; the
    proof's expansion ``xᵀ(A⊗B)x = Σ α_ij² μ_i λ_j`` in orthonormal eigenvectors is evaluated
    too.  The proof cites "point h)" for the basis property, which is point (j).
    """
    result = _property_check(context, "L15k", _sample_15k, _sides_15k,
                             "Lemma 15 (k) lambda_min(A) I kron B <= A kron B <= "
                             "lambda_max(A) I kron B")
    if result.status == VERIFIED:
        result.detail += ("; equality is attained (the differences are singular); the proof "
                          "cites point h) for the basis property, meaning point j)")
    return result


# ============================================================================ Lemma 16
def _varrho_exact():
    """ϱ = (2 - √2)/4, the limit of (2.6) (:func:`synth.lemma16.largest_varrho`)."""
    return (2 - sp.sqrt(2)) / 4


def _exp_bound_holds(x0):
    """Three-valued: ``1 + 2x - e^x >= 0`` on ``[0, x0]`` (x0 > 0 exact).

    ``f(x) = 1 + 2x - e^x`` is concave (``f'' = -e^x < 0``) with ``f(0) = 0``, so ``f >= 0``
    on ``[0, x0]`` iff ``f(x0) >= 0``.  For ``0 < x0 <= 1``, ``e^x0 <= 1 + x0 + (e - 2) x0^2 <
    1 + x0 + (3/4) x0^2`` (``e < 11/4``), so ``f(x0) > x0 - (3/4) x0^2 > 0``: decided in exact
    algebraic arithmetic; otherwise sympy decides the sign of ``f(x0)`` (or cannot).
    """
    x = sp.Symbol("x", real=True)
    f = 1 + 2 * x - sp.exp(x)
    concave = sp.diff(f, x, 2).is_negative
    if concave is not True or f.subs(x, 0) != 0:
        return None
    if sp.simplify(x0 - 1).is_nonpositive:
        lower = sp.simplify(x0 - sp.Rational(3, 4) * x0**2)
        if lower.is_positive:
            return True
    return f.subs(x, x0).is_nonnegative


def _varrho_conditions(varrho):
    """Whether (2.6) and (2.7) hold for every admissible δ at ``varrho`` (exact, three-valued).

    By (2.4) ``κ`` ranges over ``(1 - 2ϱ, 1)``, so (2.6) holds for every admissible δ iff
    ``1 - 2ϱ >= 1/√2``; by (2.5) ``x = νκδ`` ranges over a subset of ``(0, √2 ϱ)`` that fills
    it (take ``b/c = 1/σ``, δ → ϱ/σ, c → 0), so (2.7) holds iff ``e^x <= 1 + 2x`` on
    ``[0, √2 ϱ]``.  Returns ``{"(2.6)": bool or None, "(2.7)": bool or None}``.
    """
    varrho = sp.nsimplify(varrho)
    c26 = _decide(1 - 2 * varrho >= 1 / sp.sqrt(2))
    return {"(2.6)": c26, "(2.7)": _exp_bound_holds(sp.sqrt(2) * varrho)}


@check("L16-rho", ("Lemma 16", "(2.4)", "(2.5)", "(2.6)", "(2.7)"), "symbolic")
def _check_lemma16_rho(context):
    """ϱ = (2 - √2)/4 makes (2.6) and (2.7) hold for every admissible δ, and is the largest.

    With :func:`synth.lemma16.largest_varrho` (compared with ``(2 - √2)/4`` to 1e-15) and
    exactly with sympy: ``1 - 2ϱ = 1/√2``, so by (2.4) ``κ = 1 - ξ ∈ (1/√2, 1)`` for
    ``ξ ∈ (0, 2ϱ)`` — (2.6); ``ν/σ = √2`` so by (2.5) ``νκδ ∈ (0, √2 ϱ)``, and
    ``1 + 2x - e^x`` is concave, zero at 0 and positive at ``√2 ϱ`` — (2.7).  Tightness: for
    ``ϱ' = ϱ + ε`` (ε > 0), ``a = b = c = 1`` and ``δ = ϱ + ε/2`` (admissible) give
    ``κ = 1/√2 - ε``, violating (2.6).  ``value`` is ``|largest_varrho() - (2 - √2)/4|``.
    """
    from synth.lemma16 import largest_varrho

    rho = _varrho_exact()
    residual = abs(largest_varrho() - float(rho))
    if residual > 1e-15:
        return CheckResult(REFUTED, f"largest_varrho() = {largest_varrho()!r} differs from "
                           f"(2 - sqrt 2)/4 by {residual:.2e}", residual)
    m, eps = sp.symbols("m epsilon", positive=True)  # m = min(a, b)
    steps = {
        "1 - 2 varrho = 1/sqrt 2": _is_zero(1 - 2 * rho - 1 / sp.sqrt(2)),
        "nu/sigma = sqrt 2 in (2.5)": _is_zero((m / sp.sqrt(2)) / (m / 2) - sp.sqrt(2)),
    }
    steps.update(_varrho_conditions(rho))
    # tightness: a = b = c = 1, sigma = 1/2, min(b/c, 1/sigma) = 1, delta = rho + eps/2
    delta = rho + eps / 2
    kappa = 1 - 2 * 1 * delta / 1
    steps["tightness: kappa = 1/sqrt 2 - epsilon"] = _is_zero(kappa - (1 / sp.sqrt(2) - eps))
    bigger = _varrho_conditions(rho * (1 + sp.Rational(1, 10**9)))
    steps["varrho (1 + 1e-9) violates (2.6)"] = (None if bigger["(2.6)"] is None
                                                 else not bigger["(2.6)"])
    failed = [k for k, v in steps.items() if v is False]
    unknown = [k for k, v in steps.items() if v is None]
    if failed:
        return CheckResult(REFUTED, f"Lemma 16 varrho: false steps {failed}", residual)
    if unknown:
        return CheckResult(UNDECIDED, f"Lemma 16 varrho: sympy could not decide {unknown}",
                           residual)
    return CheckResult(VERIFIED, "varrho = (2 - sqrt 2)/4 = largest_varrho(): kappa in "
                       "(1/sqrt 2, 1) (2.6) and exp(x) <= 1 + 2x on [0, sqrt(2) varrho] (2.7) "
                       "for every admissible delta, proved exactly; any larger varrho violates "
                       "(2.6) for an admissible delta ((2.7) is not binding)", residual)


def _leibniz_residuals_exact():
    """Exact residuals of the Leibniz step of the proof of Lemma 16 for ``v2² = e^{λμ}``.

    With ``F(t) = ∫_0^δ ∫_{t-s}^t e^{q(μ - t + s)} v2²(μ) dμ ds`` (the integral term of (2.8)
    divided by c, ``q = νκ``), the residuals are ``F'(t) - [-q F(t) + ∫_0^δ (e^{qs} v2²(t) -
    v2²(t-s)) ds]`` and the two identities of the next line, ``∫_{t-δ}^t v2²(s) ds - ∫_0^δ
    v2²(t - s) ds`` and ``∫_0^δ e^{qs} ds - (e^{qδ} - 1)/q``, for symbolic ``λ, q, δ > 0`` and
    t.  Both sides are entire in λ, so an identity for λ > 0 holds for every complex λ, hence
    (by linearity and differentiation in λ) for every exponential polynomial ``v2²``.
    """
    t, s, mu = sp.symbols("t s mu", real=True)
    q, delta, lam = sp.symbols("q delta lambda", positive=True)

    def g(z):
        return sp.exp(lam * z)

    def definite(expr, var, lo, hi):
        primitive = sp.integrate(sp.expand(expr), var)
        return sp.expand(primitive.subs(var, hi) - primitive.subs(var, lo))

    inner = definite(sp.exp(q * (mu - t + s)) * g(mu), mu, t - s, t)
    F = definite(inner, s, 0, delta)
    printed = -q * F + definite(sp.exp(q * s) * g(t) - g(t - s), s, 0, delta)
    return [sp.diff(F, t) - printed,
            definite(g(s), s, t - delta, t) - definite(g(t - s), s, 0, delta),
            definite(sp.exp(q * s), s, 0, delta) - (sp.exp(q * delta) - 1) / q]


#: Test functions ``(v2, v2')`` of the numerical Leibniz check.
_LEIBNIZ_FUNCTIONS = {
    "1 + 2mu - mu^2/3": (lambda z: 1 + 2 * z - z**2 / 3, lambda z: 2 - 2 * z / 3),
    "exp(-mu/3)(1 + mu)": (lambda z: np.exp(-z / 3) * (1 + z),
                           lambda z: np.exp(-z / 3) * (1 - (1 + z) / 3)),
    "cos(3mu) + sin(mu)/2": (lambda z: np.cos(3 * z) + np.sin(z) / 2,
                             lambda z: -3 * np.sin(3 * z) + np.cos(z) / 2),
}


def _leibniz_residual_numeric(v2, dv2, q, delta, t, order=40):
    """Relative residual of the printed derivative of (2.8) by Gauss–Legendre quadrature.

    The substitution ``μ = t + ν`` gives ``F(t) = ∫_0^δ ∫_{-s}^0 e^{q(ν+s)} v2²(t+ν) dν ds``
    with fixed limits, so ``F'(t)`` is the same integral of ``2 v2 v2'(t+ν)``: no Leibniz rule
    is used on this side.  The printed side is ``-q F(t) + ∫_0^δ (e^{qs} v2²(t) - v2²(t-s))
    ds``.  Tensor Gauss–Legendre rules of ``order`` points (exact to rounding for these
    analytic integrands).
    """
    nodes, weights = np.polynomial.legendre.leggauss(order)
    s = delta * (nodes + 1) / 2
    ws = weights * delta / 2
    nu = -s[:, None] * (nodes[None, :] + 1) / 2  # ν in [-s, 0] for each s
    wnu = weights[None, :] * s[:, None] / 2
    kernel = np.exp(q * (nu + s[:, None]))
    g = v2(t + nu) ** 2
    dg = 2 * v2(t + nu) * dv2(t + nu)
    F = ws @ np.sum(wnu * kernel * g, axis=1)
    dF = ws @ np.sum(wnu * kernel * dg, axis=1)
    boundary = ws @ (np.exp(q * s) * v2(t) ** 2 - v2(t - s) ** 2)
    printed = -q * F + boundary
    scale = max(abs(dF), abs(q * F), abs(boundary), 1e-300)
    return abs(dF - printed) / scale


@check("L16-leibniz", ("Lemma 16", "(2.8)"), "symbolic")
def _check_lemma16_leibniz(context):
    """The derivative of the functional (2.8) by Leibniz's rule, as printed.

    ``d/dt ∫_0^δ ∫_{t-s}^t e^{νκ(μ-t+s)} v2²(μ) dμ ds = -νκ ∫_0^δ ∫_{t-s}^t e^{νκ(μ-t+s)}
    v2²(μ) dμ ds + ∫_0^δ (e^{νκs} v2²(t) - v2²(t-s)) ds``, decided exactly (sympy) for
    ``v2² = e^{λμ}`` with symbolic ``λ, q = νκ, δ, t`` — hence for every exponential
    polynomial — together with the two identities of the next line, ``∫_{t-δ}^t v2² =
    ∫_0^δ v2²(t - s) ds`` and ``∫_0^δ e^{νκs} ds = (e^{νκδ} - 1)/(νκ)``; and numerically, to
    ``RTOL``, for polynomial, exponential and trigonometric ``v2`` at random ``(q, δ, t)``
    (:func:`_leibniz_residual_numeric`).  ``value`` is the largest numerical residual.
    """
    residuals = _leibniz_residuals_exact()
    decided = [_is_zero(r) for r in residuals]
    rng = context.rng("L16-leibniz")
    worst, worst_label = 0.0, ""
    for k in range(max(3, context.examples // 10)):
        q, delta, t = rng.uniform(0.01, 5), rng.uniform(0.01, 1), rng.uniform(0, 5)
        for label, (v2, dv2) in _LEIBNIZ_FUNCTIONS.items():
            residual = float(_leibniz_residual_numeric(v2, dv2, q, delta, t))
            if residual > worst:
                worst, worst_label = residual, f"v2 = {label}, q={q:.3g}, delta={delta:.3g}"
    if any(d is False for d in decided) or worst > RTOL:
        return CheckResult(REFUTED, "the derivative of (2.8) differs from the printed Leibniz "
                           f"formula (exact: {decided}; numerical residual {worst:.2e}, "
                           f"{worst_label})", worst)
    if any(d is None for d in decided):
        return CheckResult(UNDECIDED, "sympy could not decide the Leibniz step of (2.8)", worst)
    return CheckResult(VERIFIED, "Leibniz derivative of (2.8) and the next line's identities: "
                       "exact for v2^2 = exp(lambda mu) (all exponential polynomials); "
                       f"numerically for polynomial, exponential and trigonometric v2, largest "
                       f"relative residual {worst:.1e} (rtol {RTOL:g})", worst)


def _sample_lemma16(rng, k):
    """Random ``a, b, c`` and an admissible ``δ`` (up to just below ``ϱ min(b/c, 1/σ)``)."""
    from synth.lemma16 import largest_varrho

    a, b = 10.0 ** rng.uniform(-2, 2, 2)
    sigma = min(a, b) / 2
    c = 10.0 ** rng.uniform(-3, 3) * b * sigma
    bound = largest_varrho() * min(b / c, 1 / sigma)
    delta = bound * (1 - 10.0 ** rng.uniform(-9, -2) if k % 2 else rng.uniform(1e-3, 1))
    return {"a": a, "b": b, "c": c, "delta": delta}


def _sides_lemma16(inst):
    """The bounds of the proof of Lemma 16 after (2.8), on one admissible ``(a, b, c, δ)``."""
    a, b, c, delta = inst["a"], inst["b"], inst["c"], inst["delta"]
    nu = min(a, b) / _SQRT2
    xi = 2 * c * delta / b
    kappa = 1 - xi
    sigma = min(a, b) / 2
    q = nu * kappa
    r = 1 - 1 / _SQRT2
    return [("(2.6) 1/sqrt 2 < kappa", 1 / _SQRT2, kappa, 1.0),
            ("(2.7) exp(nu kappa delta) <= 1 + 2 nu kappa delta", math.exp(q * delta),
             1 + 2 * q * delta, 1.0),
            ("(exp(nu kappa delta) - 1)/(nu kappa) <= 2 delta", math.expm1(q * delta) / q,
             2 * delta, delta),
            ("-b + 2 c delta + nu kappa <= -b kappa (1 - 1/sqrt 2)", -b + 2 * c * delta + q,
             -b * kappa * r, b),
            ("-a + nu kappa <= -a (1 - 1/sqrt 2)", -a + q, -a * r, a),
            ("sigma <= nu kappa", sigma, q, q)]


@check("L16-proof-kappa", ("Lemma 16", "(2.6)", "(2.7)"), "symbolic")
def _check_lemma16_kappa(context):
    """The coefficient bounds of the proof of Lemma 16 that follow from (2.6)–(2.7).

    With ``ν = min(a,b)/√2 = m/√2``, ``ξ = 2cδ/b``, ``κ = 1 - ξ`` and ``x = νκδ``, exactly:
    ``(e^{νκδ} - 1)/(νκ) - 2δ = (e^x - 1 - 2x)/(νκ)`` (≤ 0 by (2.7));
    ``(-b + 2cδ + νκ) + bκ(1 - 1/√2) = κ(m - b)/√2`` (≤ 0: m ≤ b, κ > 0), together with the
    printed rewriting ``-b(1 - (1-κ) - κ/√2) = -bκ(√2-1)/√2``;
    ``(-a + νκ) + a(1 - 1/√2) = (mκ - a)/√2`` (≤ 0: m ≤ a, κ < 1) and ``a(1 - 1/√2) =
    a(√2-1)/√2``; ``νκ - σ = (m/√2)(κ - 1/√2)`` (> 0 by (2.6), σ = m/2).  The step
    ``-νκW <= -σW`` needs ``W >= 0``, true for (2.8).  Numerically every bound is evaluated
    on random admissible ``(a, b, c, δ)``; ``value`` is the worst ratio.
    """
    a, b, c, delta, m = sp.symbols("a b c delta m", positive=True)
    xi = sp.Symbol("xi", positive=True)
    kappa = 1 - xi
    nu = m / sp.sqrt(2)
    x = nu * kappa * delta
    r2 = sp.sqrt(2)
    identities = {
        "(e^x - 1)/(nu kappa) - 2 delta = (e^x - 1 - 2x)/(nu kappa)":
            (sp.exp(x) - 1) / (nu * kappa) - 2 * delta - (sp.exp(x) - 1 - 2 * x) / (nu * kappa),
        "v2 coefficient": (-b + b * xi + nu * kappa) + b * kappa * (1 - 1 / r2)
                          - kappa * (m - b) / r2,
        "printed -b(1 - (1 - kappa) - kappa/sqrt 2)": -b * (1 - (1 - kappa) - kappa / r2)
                                                       + b * kappa * (r2 - 1) / r2,
        "v1 coefficient": (-a + nu * kappa) + a * (1 - 1 / r2) - (m * kappa - a) / r2,
        "printed a (sqrt 2 - 1)/sqrt 2": a * (1 - 1 / r2) - a * (r2 - 1) / r2,
        "nu kappa - sigma": nu * kappa - m / 2 - (m / r2) * (kappa - 1 / r2),
    }
    decided = {k: _is_zero(v) for k, v in identities.items()}
    failed = [k for k, v in decided.items() if v is False]
    unknown = [k for k, v in decided.items() if v is None]
    numeric = _property_check(context, "L16-proof-kappa", _sample_lemma16, _sides_lemma16,
                              "bounds of the proof of Lemma 16")
    if failed:
        return CheckResult(REFUTED, f"proof of Lemma 16: identities {failed} are false",
                           numeric.value)
    if numeric.status != VERIFIED:
        return numeric
    if unknown:
        return CheckResult(UNDECIDED, f"proof of Lemma 16: sympy could not decide {unknown}",
                           numeric.value)
    return CheckResult(VERIFIED, "proof of Lemma 16: (e^{nu kappa delta} - 1)/(nu kappa) <= "
                       "2 delta, -b + 2c delta + nu kappa <= -b kappa (1 - 1/sqrt 2), -a + nu "
                       "kappa <= -a (1 - 1/sqrt 2), nu kappa >= sigma: exact factorisations "
                       "with signs from (2.6)-(2.7); " + numeric.detail, numeric.value)


@check("L16-comparison", ("Lemma 16", "(2.2)"), "symbolic")
def _check_lemma16_comparison(context):
    """The comparison step of Lemma 16: Ẇ <= -σW + k gives (2.2) with ᾱ = W(v_0) - k/σ.

    Exactly: ``z(t) = (z(0) - k/σ)e^{-σt} + k/σ`` solves ``ż = -σz + k`` (and is what
    ``sympy.dsolve`` returns), and for any differentiable W, ``d/dt[(W - k/σ)e^{σt}] = (Ẇ +
    σW - k)e^{σt}``, so ``Ẇ <= -σW + k`` makes ``(W - k/σ)e^{σt}`` non-increasing: ``W(t) <=
    z(t)`` with ``z(0) = W(v_0)``; and ``v1² + v2² <= W`` since the integral term of (2.8) is
    non-negative.
    """
    t = sp.Symbol("t", nonnegative=True)
    sigma, k = sp.symbols("sigma k", positive=True)
    z0 = sp.Symbol("z0", real=True)
    z = (z0 - k / sigma) * sp.exp(-sigma * t) + k / sigma
    Wf = sp.Function("W")
    Z = sp.Function("z")
    solved = sp.dsolve(sp.Eq(Z(t).diff(t), -sigma * Z(t) + k), Z(t), ics={Z(0): z0})
    checks = {
        "z' + sigma z - k = 0": _is_zero(sp.diff(z, t) + sigma * z - k),
        "z(0) = z0": _is_zero(z.subs(t, 0) - z0),
        "dsolve agrees": _is_zero(solved.rhs - z),
        "d/dt[(W - k/sigma) e^{sigma t}] = (W' + sigma W - k) e^{sigma t}":
            _is_zero(sp.diff((Wf(t) - k / sigma) * sp.exp(sigma * t), t)
                     - (Wf(t).diff(t) + sigma * Wf(t) - k) * sp.exp(sigma * t)),
    }
    failed = [name for name, v in checks.items() if v is False]
    unknown = [name for name, v in checks.items() if v is None]
    if failed:
        return CheckResult(REFUTED, f"comparison step of Lemma 16: {failed} false")
    if unknown:
        return CheckResult(UNDECIDED, f"comparison step of Lemma 16: {unknown} undecided")
    return CheckResult(VERIFIED, "comparison step of Lemma 16: z = (z0 - k/sigma) e^{-sigma t} "
                       "+ k/sigma solves z' = -sigma z + k, and W' <= -sigma W + k implies "
                       "W <= z (exact)", 0.0)


def _phi2(x):
    """``(e^x - 1 - x)/x²`` without cancellation."""
    if abs(x) < 1e-2:
        return 0.5 + x / 6 + x**2 / 24 + x**3 / 120 + x**4 / 720
    return (math.expm1(x) - x) / x**2


def _w0(a, b, c, delta, y0, u0=0.0):
    """``W(v_0)`` of (2.8) for ``v1² ≡ u0``, ``v2² ≡ y0`` on ``[-δ, 0]`` in closed form:
    ``u0 + y0 + c y0 ∫_0^δ ∫_{-s}^0 e^{q(μ+s)} dμ ds = u0 + y0 + c y0 (e^{qδ} - 1 - qδ)/q²``
    with ``q = νκ``."""
    q = min(a, b) / _SQRT2 * (1 - 2 * c * delta / b)
    return u0 + y0 + c * y0 * delta**2 * _phi2(q * delta), q


@check("L16-alpha", ("Lemma 16", "(2.2)"), "symbolic")
def _check_lemma16_alpha(context):
    """Lemma 16 states ᾱ >= 0, but the proof's ᾱ = W(v_0) - k/σ can be negative.

    Exact instance: ``a = b = 1`` (σ = 1/2, ν = 1/√2), ``c = 1/10``, ``k = 1``, ``δ = 1/5``
    (admissible: ``δ < ϱ min(10, 2)``), ``v1 ≡ 0`` and ``v2² ≡ 1/2`` on ``[-δ, 0]``: ``W(v_0)
    = 1/2 + (c/2)(e^{qδ} - 1 - qδ)/q²`` with ``q = νκ``, ``κ = 24/25``, and ``ᾱ = W(v_0) - 2
    < 0`` (sympy decides the sign).  Harmless — ``e^{-σt} > 0``, so (2.2) also holds with
    ``max(ᾱ, 0)`` — hence the erratum ``E-L16-alpha`` is a typo; ``value`` is ᾱ.
    """
    a = b = sp.Integer(1)
    c, k, delta, y0 = sp.Rational(1, 10), sp.Integer(1), sp.Rational(1, 5), sp.Rational(1, 2)
    sigma = sp.Min(a, b) / 2
    admissible = _decide(delta < _varrho_exact() * sp.Min(b / c, 1 / sigma))
    kappa = 1 - 2 * c * delta / b
    q = sp.Min(a, b) / sp.sqrt(2) * kappa
    s, mu = sp.symbols("s mu", real=True)
    W0 = y0 + c * sp.integrate(sp.integrate(sp.exp(q * (mu + s)) * y0, (mu, -s, 0)),
                               (s, 0, delta))
    closed = y0 + c * y0 * (sp.exp(q * delta) - 1 - q * delta) / q**2
    alpha = W0 - k / sigma
    negative = sp.simplify(alpha).is_negative
    if admissible is not True or _is_zero(W0 - closed) is not True:
        return CheckResult(UNDECIDED, "Lemma 16 alpha: the instance could not be set up")
    if negative is None:
        return CheckResult(UNDECIDED, "Lemma 16 alpha: sympy could not decide the sign")
    value = float(alpha)
    if not negative:
        return CheckResult(VERIFIED, f"alpha = {value} >= 0 on the instance", value)
    # the bound itself on the extremal solution of this instance, with alpha and max(alpha, 0)
    params = {"a": 1.0, "b": 1.0, "c": 0.1, "k": 1.0, "k1": 0.0, "y0": 0.5, "u0": 0.0,
              "delta": 0.2}
    res = _dde_instance(params)
    t, v = res["sol"]["t"], res["sol"]["y"] + res["u"]
    clipped = float(np.max(v / (max(value, 0.0) * np.exp(-0.5 * t) + 2.0)))
    return CheckResult(
        REFUTED,
        f"Lemma 16 states alpha >= 0 but its proof takes alpha = W(v_0) - k/sigma = {value:.6f} "
        "< 0 for a = b = 1, c = 1/10, k = 1, delta = 1/5, v1 = 0, v2^2 = 1/2 on [-delta, 0]; "
        f"(2.2) still holds, with this alpha (worst ratio {res['ratio']:.4f} on the extremal "
        f"solution) and with max(alpha, 0) (worst ratio {clipped:.4f})", value,
        erratum="E-L16-alpha",
        evidence=f"a=b=1, c=1/10, k=1, delta=1/5, y0=1/2: W(v_0) = {float(W0):.6f}, "
                 f"k/sigma = 2, alpha = {value:.6f}")


def _cheb(N):
    """Chebyshev–Lobatto nodes ``x_j = cos(πj/N)`` and differentiation matrix (Trefethen)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.hstack([2.0, np.ones(N - 1), 2.0]) * (-1.0) ** np.arange(N + 1)
    dX = x[:, None] - x[None, :]
    D = np.outer(c, 1 / c) / (dX + np.eye(N + 1))
    D -= np.diag(D.sum(axis=1))
    return x, D


def _clenshaw_curtis(x):
    """Quadrature weights on ``[-1, 1]`` for the nodes ``x = cos(πj/N)``."""
    N = x.size - 1
    k = np.arange(N + 1)
    V = np.cos(np.outer(k, np.pi * np.arange(N + 1) / N))
    moments = np.where(k % 2 == 0, 2.0 / (1.0 - k.astype(float) ** 2 + (k == 1)), 0.0)
    return np.linalg.solve(V, moments)


def extremal_dde(b: float, c: float, k: float, y0: float, delta: float, T: float,
                 nodes: int = 14, substeps: int | None = None) -> dict[str, Any]:
    """Solve ``y'(t) = -b y(t) + c ∫_{t-δ}^t y(s) ds + k``, ``y = y0`` on ``[-δ, 0]``.

    This is (2.1) with equality for ``v1 ≡ 0`` and ``y = v2²``.  With ``Y(t) = ∫_{t-δ}^t y``
    the system is ``y' = -b y + c Y + k``, ``Y' = y(t) - y(t - δ)``, ``Y(0) = δ y0``.

    Parameters
    ----------
    b, c, k, y0, delta : float
        The constants of (2.1) (``b, c, δ > 0``, ``k >= 0``) and the constant history.
    T : float
        Horizon (rounded up to a whole number of steps).
    nodes : int
        Chebyshev–Lobatto degree per step.
    substeps : int, optional
        Steps per delay interval (default: enough for ``h b <= 1`` and ``h² c <= 1``).

    Returns
    -------
    dict
        ``t`` (shape (M, nodes + 1), node times per step), ``y`` and ``Y`` (same shape),
        ``h``, ``substeps``, ``weights`` (Clenshaw–Curtis weights on one step) and
        ``quadrature_residual`` (max over step ends of ``|Y - ∫_{t-δ}^t y|``, the integral
        recomputed by quadrature of y, relative to ``max(δ max|y|)``: an independent check of
        the accuracy).

    Notes
    -----
    Method of steps by spectral collocation: the step ``h = δ/substeps`` divides the delay, so
    the delayed value at a node of step ``n`` is the value at the same node of step
    ``n - substeps`` (no interpolation), and every step lies between the points ``jδ`` where
    the derivatives of ``y`` jump.  On a step, ``y`` and ``Y`` are polynomials of degree
    ``nodes`` collocated at the Chebyshev–Lobatto points (an implicit collocation
    Runge–Kutta method of high order); the same ``2 nodes × 2 nodes`` matrix is inverted once.

    Examples
    --------
    >>> sol = extremal_dde(1.0, 0.5, 0.2, 1.0, 0.1, 5.0)
    >>> bool(sol["quadrature_residual"] < 1e-12)
    True
    """
    if substeps is None:
        substeps = max(1, math.ceil(delta * max(b, math.sqrt(c))))
    h = delta / substeps
    steps = max(1, math.ceil(T / h))
    x, D = _cheb(nodes)
    tau = h * (1 - x) / 2  # 0 .. h
    Dt = -(2.0 / h) * D
    D11, D10 = Dt[1:, 1:], Dt[1:, 0]
    Id = np.eye(nodes)
    M = np.block([[D11 + b * Id, -c * Id], [-Id, D11]])
    Minv = np.linalg.inv(M)
    y = np.empty((steps, nodes + 1))
    Y = np.empty((steps, nodes + 1))
    y_start, Y_start = y0, delta * y0
    history = np.full(nodes, y0)
    for n in range(steps):
        delayed = history if n < substeps else y[n - substeps, 1:]
        rhs = np.concatenate([k - D10 * y_start, -delayed - D10 * Y_start])
        z = Minv @ rhs
        y[n, 0], y[n, 1:] = y_start, z[:nodes]
        Y[n, 0], Y[n, 1:] = Y_start, z[nodes:]
        y_start, Y_start = y[n, -1], Y[n, -1]
    weights = _clenshaw_curtis(x) * h / 2
    # independent check: Y at the end of step n = quadrature of y over the last `substeps` steps
    per_step = np.concatenate([np.full(substeps, y0 * h), y @ weights])
    window = np.convolve(per_step, np.ones(substeps), mode="valid")[1:]
    yscale = max(np.abs(y).max(), abs(y0)) * delta
    quadrature_residual = float(np.abs(Y[:, -1] - window).max() / yscale) if yscale else 0.0
    t = np.arange(steps)[:, None] * h + tau[None, :]
    return {"t": t, "y": y, "Y": Y, "h": h, "substeps": substeps, "weights": weights,
            "quadrature_residual": quadrature_residual}


def _functional_along(sol, c, q, y0):
    """The integral term of (2.8), ``c ∫_{t-δ}^t y(μ)(e^{q(μ-t+δ)} - 1)/q dμ`` (the double
    integral with the order of integration exchanged), at the end of every step."""
    r, h, w = sol["substeps"], sol["h"], sol["weights"]
    t, y = sol["t"], sol["y"]
    delta = r * h
    steps, p = y.shape
    history_t = (np.arange(-r, 0)[:, None] * h + (t[0] - t[0, 0])[None, :])
    all_t = np.vstack([history_t, t])
    all_y = np.vstack([np.full((r, p), y0), y])
    out = np.empty(steps)
    for n in range(steps):
        tn = t[n, -1]
        mu = all_t[n + 1:n + 1 + r]
        kernel = np.expm1(q * (mu - tn + delta)) / q
        out[n] = c * np.sum((all_y[n + 1:n + 1 + r] * kernel) @ w)
    return out


def _dde_instance(params, nodes=14, T=None, rate=None):
    """Evaluate (2.2) and the proof's bound on W along the extremal solution of (2.1).

    ``v1² = u`` solves ``u' = -a u + k1`` exactly, ``v2² = y`` the delay equation with
    ``k2 = k - k1`` (so that ``d/dt(u + y)`` equals the right-hand side of (2.1)).
    ``rate`` overrides σ in the bound (for tests of the check itself).  Returns a dict with the
    worst ratios of ``u + y <= ᾱ e^{-σt} + k/σ`` (2.2) and ``W <= (W0 - k/σ)e^{-σt} + k/σ``,
    and the accuracy estimates.
    """
    a, b, c, k, k1 = (params[key] for key in ("a", "b", "c", "k", "k1"))
    y0, u0, delta = params["y0"], params["u0"], params["delta"]
    sigma = min(a, b) / 2 if rate is None else rate
    T = 12.0 / sigma if T is None else T
    k2 = k - k1
    sol = extremal_dde(b, c, k2, y0, delta, T, nodes=nodes)
    t, y = sol["t"], sol["y"]
    u = (u0 - k1 / a) * np.exp(-a * t) + k1 / a
    W0, q = _w0(a, b, c, delta, y0, u0)
    alpha = W0 - k / sigma
    bound = alpha * np.exp(-sigma * t) + k / sigma
    ratios = (u + y) / bound
    ratio = float(ratios.max())
    t_worst = float(t.flat[int(np.argmax(ratios))])
    late = t >= 1.0 / sigma
    late_ratio = float(np.max(ratios[late])) if np.any(late) else math.nan
    W = u[:, -1] + y[:, -1] + _functional_along(sol, c, q, y0)
    w_bound = alpha * np.exp(-sigma * t[:, -1]) + k / sigma
    w_ratio = float(np.max(W / w_bound))
    return {"ratio": ratio, "t_worst": t_worst, "late_ratio": late_ratio, "w_ratio": w_ratio,
            "alpha": alpha, "sol": sol, "u": u, "bound": bound,
            "quadrature_residual": sol["quadrature_residual"]}


def _sample_dde(rng, k):
    """Random ``a, b, c, k, y0`` (and ``u0, k1`` on odd instances) with ``δ`` just below
    ``ϱ min(b/c, 1/σ)``; ``a/b`` and ``bσ/c`` within [1/20, 20] keep the horizon ``12/σ``
    within a few thousand steps."""
    from synth.lemma16 import largest_varrho

    b = 10.0 ** rng.uniform(-2, 2)
    a = b * 10.0 ** rng.uniform(-1, 1)
    sigma = min(a, b) / 2
    c = 10.0 ** rng.uniform(-1.3, 1.3) * b * sigma
    delta = largest_varrho() * min(b / c, 1 / sigma) * (1 - 10.0 ** rng.uniform(-9, -3))
    k_total = 0.0 if k % 5 == 0 else 10.0 ** rng.uniform(-2, 1) * sigma
    with_v1 = k % 2 == 1
    return {"a": a, "b": b, "c": c, "delta": delta, "k": k_total,
            "y0": 10.0 ** rng.uniform(-2, 1),
            "u0": 10.0 ** rng.uniform(-2, 1) if with_v1 else 0.0,
            "k1": k_total * rng.uniform(0, 1) if with_v1 else 0.0}


@check("L16-dde", ("Lemma 16", "(2.1)", "(2.2)"), "trajectory")
def _check_lemma16_dde(context):
    """Falsification of (2.2) on extremal solutions of (2.1).

    With ``y = v2²`` solving ``y' = -b y + c ∫_{t-δ}^t y + k2`` (history ``y0`` on
    ``[-δ, 0]``; :func:`extremal_dde`) and, on every other instance, ``u = v1²`` solving
    ``u' = -a u + k1`` (``k1 + k2 = k``), (2.1) holds with equality.  For random ``a, b, c,
    k, y0`` and ``δ`` just below ``ϱ min(b/c, 1/σ)`` the check evaluates, at every collocation
    node up to ``t = 12/σ``, ``u + y <= ᾱ e^{-σt} + k/σ`` (2.2) with ``ᾱ = W(v_0) - k/σ`` in
    closed form, and at every step end the proof's ``W(v_t) <= ᾱ e^{-σt} + k/σ`` for the
    functional (2.8).  Accuracy: the integral state is compared with a Clenshaw–Curtis
    quadrature of y, and (on the first four instances) a run at degree 20 with the base run
    at degree 14; both must agree to 1e-11 relative (else undecided).  Verified if the worst
    ratio is ``<= 1 + 1e-9``.
    """
    rng = context.rng("L16-dde")
    count = max(4, context.examples // 2)
    worst, worst_w, worst_late, accuracy, first = -math.inf, -math.inf, -math.inf, 0.0, None
    t_worst = math.nan
    for k in range(count):
        params = _sample_dde(rng, k)
        res = _dde_instance(params)
        accuracy = max(accuracy, res["quadrature_residual"])
        if k < 4:  # resolution study on a few instances
            fine = _dde_instance(params, nodes=20)
            diff = np.abs(fine["sol"]["y"][:, -1] - res["sol"]["y"][:, -1]).max()
            accuracy = max(accuracy, diff / max(np.abs(fine["sol"]["y"]).max(), 1e-300))
        if res["ratio"] > worst:
            t_worst = res["t_worst"]
        worst, worst_w = max(worst, res["ratio"]), max(worst_w, res["w_ratio"])
        worst_late = max(worst_late, res["late_ratio"])
        if (res["ratio"] > 1 + DDE_RTOL or res["w_ratio"] > 1 + DDE_RTOL) and first is None:
            first = (k, params, res)
    if accuracy > 1e-11:
        return CheckResult(UNDECIDED, f"Lemma 16 trajectories: integration accuracy "
                           f"{accuracy:.1e} is not good enough", worst)
    if first is not None:
        k, params, res = first
        sol = res["sol"]
        path = context.save_evidence("L16-dde", t=sol["t"].ravel(),
                                     v_squared=(res["u"] + sol["y"]).ravel(),
                                     bound=res["bound"].ravel(),
                                     params=np.array([params[key] for key in
                                                      ("a", "b", "c", "k", "k1", "y0", "u0",
                                                       "delta")]))
        return CheckResult(REFUTED, f"Lemma 16: (2.2) or the bound on W violated on the "
                           f"extremal solution #{k} ({params}): ratio {res['ratio']:.6g}, "
                           f"W ratio {res['w_ratio']:.6g}", max(worst, worst_w), evidence=path)
    return CheckResult(VERIFIED, f"(2.2) holds on {count} extremal solutions of (2.1) (delta "
                       f"just below varrho min(b/c, 1/sigma); v1 = 0 and v1 != 0): worst ratio "
                       f"{worst:.6f} (at t = {t_worst:.3g}; {worst_late:.4f} over "
                       f"t >= 1/sigma), worst ratio of the proof's bound "
                       f"on W {worst_w:.6f} (tolerance {DDE_RTOL:g}, integration accuracy "
                       f"{accuracy:.1e})", worst)


# ============================================================================ Lemma 18
def is_hurwitz(coefficients: Sequence[int | Fraction]) -> bool:
    """Routh–Hurwitz: whether every root of the polynomial has negative real part (exact).

    Parameters
    ----------
    coefficients : sequence of int or Fraction
        Highest degree first; the leading coefficient must be positive.

    Returns
    -------
    bool
        True iff all entries of the first column of the Routh array are positive (a zero
        entry means a root on the imaginary axis or in the right half-plane).

    Examples
    --------
    >>> is_hurwitz([1, 3, 3, 1]), is_hurwitz([1, 0, 1]), is_hurwitz([1, -1])
    (True, False, False)
    """
    coeffs = [Fraction(v) for v in coefficients]
    if not coeffs or coeffs[0] <= 0:
        raise InputError(f"need a positive leading coefficient, got {coefficients!r}")
    degree = len(coeffs) - 1
    if degree == 0:
        return True
    width = degree // 2 + 1
    rows = [coeffs[0::2] + [Fraction(0)] * (width - len(coeffs[0::2])),
            coeffs[1::2] + [Fraction(0)] * (width - len(coeffs[1::2]))]
    while len(rows) < degree + 1:
        upper, lower = rows[-2], rows[-1]
        if lower[0] <= 0:
            return False
        new = [(lower[0] * upper[j + 1] - upper[0] * lower[j + 1]) / lower[0]
               for j in range(width - 1)] + [Fraction(0)]
        rows.append(new)
    return all(row[0] > 0 for row in rows)


def _positive_stable_exact(H):
    """Definition 13 decided exactly for an integer Z-matrix H: positive diagonal and every
    eigenvalue with positive real part, i.e. ``det(λI + H)`` Hurwitz (Routh–Hurwitz)."""
    from sympy import ZZ
    from sympy.polys.matrices import DomainMatrix

    Hint = np.rint(H).astype(np.int64)
    if not np.array_equal(Hint, H):
        raise InputError("the exact eigenvalue test needs an integer matrix")
    if np.any(np.diag(Hint) <= 0):
        return False
    n = Hint.shape[0]
    dm = DomainMatrix([[ZZ(int(-v)) for v in row] for row in Hint], (n, n), ZZ)
    return is_hurwitz([int(v) for v in dm.charpoly()])  # charpoly of -H is det(λI + H)


def _random_network(rng, N, mode="random", integer=True):
    """A random pinned digraph (:meth:`synth.graph.Network.from_edges`).

    ``mode``: ``"tree"`` adds a random spanning tree rooted at the leader; ``"cut"`` makes a
    random set of unpinned followers unreachable (no spanning tree); ``"random"`` draws
    edges with a random density only.  Integer weights 1..3 when ``integer``.
    """
    from synth.graph import Network

    p = rng.uniform(0.0, 0.5)
    edges = {(j, i) for i in range(1, N + 1) for j in range(1, N + 1)
             if i != j and rng.random() < p}
    pinned = sorted(int(i) + 1 for i in rng.choice(N, int(rng.integers(1, max(1, N // 3) + 1)),
                                                   replace=False))
    if mode == "tree":
        order = [int(i) + 1 for i in rng.permutation(N)]
        pinned = set(pinned) | {order[0]}
        for position, i in enumerate(order[1:], start=1):
            parent = int(rng.integers(position + 1))  # 0: the leader, else order[parent - 1]
            if parent == 0:
                pinned.add(i)
            else:
                edges.add((order[parent - 1], i))
        pinned = sorted(pinned)
    elif mode == "cut" and len(pinned) < N:
        free = [i for i in range(1, N + 1) if i not in pinned]
        cut = set(int(i) for i in rng.choice(free, int(rng.integers(1, len(free) + 1)),
                                             replace=False))
        edges = {(j, i) for j, i in edges if not (i in cut and j not in cut)}
    edges = sorted(edges)
    if integer:
        weights = [float(rng.integers(1, 4)) for _ in edges]
    else:
        weights = [float(w) for w in rng.uniform(0.1, 5.0, len(edges))]
    return Network.from_edges(N, [list(e) for e in edges], pinned, weights or None)


def _lemma18_instance(net):
    """``(spanning tree, exact M-matrix test, numeric min Re λ(H) / ||H||)`` for one network."""
    H = net.H
    tree = net.has_spanning_tree()
    exact = _positive_stable_exact(H)
    eig = np.linalg.eigvals(H)
    return tree, exact, float(eig.real.min() / max(np.linalg.norm(H, 2), 1e-300))


@check("L18", ("Lemma 18",), "numeric")
def _check_lemma18(context):
    """Lemma 18: H = L + B is a nonsingular M-matrix iff the graph has a spanning tree.

    Random weighted pinned digraphs (1..12 followers, densities 0..0.5; with a planted
    spanning tree, with an unreachable cut, or unconstrained) built with
    :meth:`synth.graph.Network.from_edges`.  ``Network.has_spanning_tree()`` (graph search)
    is compared with an independent eigenvalue test of Definition 13: H is a Z-matrix by
    construction, its diagonal must be positive and every eigenvalue must have a positive
    real part, decided exactly by the Routh–Hurwitz criterion on ``det(λI + H)`` (integer
    weights); numpy eigenvalues are reported alongside.  ``value`` is the number of
    disagreements.
    """
    rng = context.rng("L18")
    modes = ("tree", "cut", "random")
    counts = {True: 0, False: 0}
    mismatches, numeric_band = [], 0
    for k in range(context.examples):
        net = _random_network(rng, int(rng.integers(1, 13)), modes[k % 3])
        tree, exact, margin = _lemma18_instance(net)
        counts[exact] += 1
        if tree != exact:
            mismatches.append((k, net, tree, exact))
        if (margin > 1e-8) != exact:
            numeric_band += 1  # a (defective) zero eigenvalue perturbed by rounding
    if mismatches:
        k, net, tree, exact = mismatches[0]
        path = context.save_evidence("L18", H=net.H)
        return CheckResult(REFUTED, f"Lemma 18: {len(mismatches)} disagreement(s); first #{k} "
                           f"{net.edges} pinned {net.pinned}: spanning tree {tree}, nonsingular "
                           f"M-matrix {exact}", float(len(mismatches)), evidence=path)
    if not counts[True] or not counts[False]:
        return CheckResult(UNDECIDED, f"Lemma 18: the sample lacks a class ({counts})", 0.0)
    return CheckResult(VERIFIED, f"Lemma 18: spanning tree <=> nonsingular M-matrix on "
                       f"{context.examples} random digraphs ({counts[True]} with, "
                       f"{counts[False]} without a spanning tree; eigenvalues decided exactly "
                       f"by Routh-Hurwitz; numpy eigenvalues within 1e-8 of the axis on "
                       f"{numeric_band})", 0.0)
