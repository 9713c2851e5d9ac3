r"""The lifted (discrete-time) certificate for one sampling clock: a quadratic Lyapunov function
of the sampled state, with every interval in ``[τ_m, τ_M]`` covered by a rigorous bound.

For a :class:`synth.certify.loop.SampledDataSystem` with a single clock (every ``z`` reset together,
e.g. :func:`synth.certify.loop.zoh_loop`), ``z = 0`` right after each instant, so the state right
after consecutive instants obeys ``ξ_{k+1} = Φ(h_k) ξ_k`` with
``Φ(h) = J_ξ e^{M h} J_ξ^T`` (``M`` = :attr:`~synth.certify.loop.SampledDataSystem.flow`).  Write
``Φ(h) = I + h G(h)``, ``G(h) = J_ξ M φ_1(M h) J_ξ^T`` (``φ_1(X) = ∫_0^1 e^{uX} du``; ``G(0) =
J_ξ M J_ξ^T``, the continuous loop).  Then, for ``h > 0``,

.. math::

    Φ(h)^T P Φ(h) - P = h\, F(h), \qquad F(h) = G(h)^T P + P G(h) + h\, G(h)^T P G(h).

Theorem (lifted certificate)
----------------------------
Split ``[τ_m, τ_M]`` into cells ``[h_i, h_i + Δ_i]``.  On each cell let ``L_0 = G(h_i)``,
``L_1 = G(h_i) + Δ_i G'(h_i)`` and ``r_i`` bound the Taylor remainder
``||G(h) - G(h_i) - (h - h_i) G'(h_i)|| <= r_i``.  If ``P ⪰ I`` and, at both vertices
``L ∈ {L_0, L_1}`` of every cell, with ``h̄ = h_i + Δ_i`` and ``c_i = r_i (2 + 2 h̄ ||L|| + h̄ r_i)``,

.. math::

    L^T P + P L + h̄\, L^T P L + c_i\, λ_{\max}(P)\, I ≺ -m I,

then ``Φ(h)^T P Φ(h) ⪯ (1 - h m / λ_{\max}(P)) P`` for every ``h ∈ [τ_m, τ_M]``: the sampled
state decays for every sequence of intervals in ``[τ_m, τ_M]``, at rate at least
``m / (2 λ_max(P))`` per unit time, and between instants the state is bounded by
``max_{s <= τ_M} ||e^{Ms}||`` times it — exponential stability.  With ``τ_m > 0`` nothing is asked
of short intervals, so loops whose continuous closed loop is unstable can be certified on an
interval (the certificate :mod:`synth.loopfile` needs for them).

*Proof.* For ``h`` in a cell, ``G(h) = L(t) + E`` with ``L(t) = G(h_i) + t G'(h_i)``, ``t = h -
h_i ∈ [0, Δ_i]`` and ``||E|| <= r_i``.  ``G^T P G ⪰ 0``, so ``F(h) ⪯ He(PG) + h̄ G^TPG``, and
expanding ``G = L + E``: ``He(PE) + h̄ (He(L^T P E) + E^T P E) ⪯ c_i λ_max(P) I``.  What remains,
``He(P L(t)) + h̄ L(t)^T P L(t)``, is matrix-convex in ``t`` (a linear term plus a convex
quadratic), so ``v^T(·)v`` is at most its larger value at ``t = 0`` or ``t = Δ_i`` for every
``v``: the two vertex LMIs give ``F(h) ≺ -m I``, hence ``Φ^T P Φ - P = h F ⪯ -h m I ⪯ -(h m /
λ_max) P``.  The remainder: ``G''(h) = J_ξ M ∫_0^1 u² M² e^{uMh} du J_ξ^T``, so
``||G''|| <= ||M||³ e^{||M|| h}/3`` and ``r_i = Δ_i² ||M||³ e^{||M|| h̄} / 6`` (inflated below for
the rounding of ``G`` and ``G'``). ∎

The cells are graded (:data:`GRADE`); :data:`CELLS` of them over ``[τ_m, τ_M]``.  Every
solution is re-verified in numpy (:func:`lifted_verification`): ``P ≻ 0`` (the theorem's
``P ⪰ I`` is the solver's normalisation of a homogeneous condition) and every vertex LMI
``≺ 0``, each strictly with the margin of :func:`synth.certify.checks.negative_definite`, the
remainder term using the computed ``λ_max(P)`` plus its rounding bound (the theorem needs an
upper bound of it); the margin reported is the verified ``m / λ_max(P)``.
References: the discrete-time approach to aperiodic sampling, Fujioka 2009 (IEEE TAC 54(10));
the gridding with a norm-bounded remainder follows Hetel, Daafouz & Iung 2006.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ..cache import LRUCache
from ..exceptions import InputError
from .checks import (
    _malformed,
    negative_definite_stack,
    positive_definite,
    rounding_bound,
    verdict,
)
from .outcome import Certificate, CertificateStatus

if TYPE_CHECKING:
    from ..progress import Progress
    from .checks import Verification
    from .loop import SampledDataSystem

__all__ = ["lifted_data", "certify_lifted", "verify_lifted", "lifted_verification",
           "max_tau_lifted", "CELLS"]

#: Cells of the grid of ``[τ_m, τ_M]`` (graded: finer towards τ_M, where the decrease of the
#: worst interval vanishes at the limit; measured on the standard benchmark: 256 cells certify
#: 1.7285 s against the exact periodic limit 1.7294 s).
CELLS = 256
#: Grading exponent of the cells: edges ``τ_m + (τ_M - τ_m)(1 - (1 - u)^GRADE)``, ``u`` uniform.
GRADE = 2.0
#: Strictness of the vertex LMIs in the solver (``-m I`` with ``P ⪰ I``).
STRICTNESS = 1e-9
#: Relative allowance for the rounding of ``G``, ``G'`` and the norms (expm of a small matrix
#: is accurate to ~1e-15 relative; the running product of ``e^{Mδ}`` to ~1e-13 over 4096 steps).
ROUNDING = 1e-11
#: Steps of the running bound on ``sup_{s <= h} ||e^{Ms}||``.
SUP_STEPS = 4096


def _phis(X):
    """``(e^X, φ_1(X), φ_2(X))`` from one exponential of the augmented matrix."""
    n = X.shape[0]
    Z = np.zeros((3 * n, 3 * n))
    Z[:n, :n] = X
    Z[:n, n:2 * n] = np.eye(n)
    Z[n:2 * n, 2 * n:] = np.eye(n)
    E = scipy.linalg.expm(Z)
    return E[:n, :n], E[:n, n:2 * n], E[:n, 2 * n:]


def _balanced(system):
    """``(D^{-1} M D, d)``: the flow balanced by a diagonal similarity ``D = diag(d)`` of powers
    of two (exact in floating point; scipy's ``matrix_balance``).  A diagonal ``D`` keeps the
    reset structure (it scales each ``z`` component by itself), and it can shrink ``||M||`` —
    which the remainder bound carries to the third power — from ``θ²`` to about ``θ`` for the
    observer gains ``[2θ; θ²]``.  The certificate holds in either coordinates:
    ``P = D_ξ^{-1} P_b D_ξ^{-1}``."""
    M = system.flow
    Mb, (d, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
    return Mb, d


#: :func:`lifted_data` by content (:meth:`synth.certify.loop.SampledDataSystem.signature`, τ_M,
#: τ_m, cells; read-only arrays), the least recently used dropped (:class:`synth.cache.LRUCache`):
#: a re-verification (:func:`synth.certify.network.verify_network`) or a second certificate of
#: the same block at the same τ_M needs no new exponentials (measured: 0.25 s of the 0.35 s of
#: one certificate of the standard benchmark are this data).
#: 32 entries are kept (about 40 kB each for a 4-state block and 256 cells).
_DATA_CACHE: LRUCache[Any] = LRUCache(32)


def lifted_data(system: SampledDataSystem, tau_M: float, tau_m: float = 0.0,
                cells: int = CELLS) -> Any:
    """The vertices ``(h̄, L, c)`` of every cell (see the module docstring), as arrays
    ``(hbar (2K,), L (2K, n, n), c (2K,))``, in the coordinates balanced by ``D_ξ =
    diag(d_ξ)`` (:func:`_balanced`), and ``d_ξ`` (the fourth item); read-only.

    The remainder uses ``||G''(h)|| <= ||J_ξ M|| ||M||² sup_{s <= h} ||e^{Ms}|| / 3``; the
    supremum is bounded on a grid of step ``δ`` by ``max_j ||e^{M s_j}|| e^{||M|| δ}``
    (``e^{Ms} = e^{M s_j} e^{M (s - s_j)}``).
    """
    if len(system.clocks) != 1:
        raise InputError(f"the lifted certificate needs one sampling clock, the system has "
                         f"{len(system.clocks)}")
    key = (system.signature(), float(tau_M), float(tau_m), int(cells))
    return _DATA_CACHE.get(key, lambda: _read_only(_lifted_data(system, tau_M, tau_m, cells)))


def _read_only(rows):
    for a in rows:
        a.flags.writeable = False
    return rows


def _lifted_data(system, tau_M, tau_m, cells):
    M, d = _balanced(system)
    n = system.n
    Jx = np.eye(M.shape[0])[:n]
    normM = float(np.linalg.norm(M, 2))
    normJM = float(np.linalg.norm(Jx @ M, 2))
    delta = tau_M / SUP_STEPS
    step = scipy.linalg.expm(M * delta)
    powers = np.empty((SUP_STEPS + 1,) + M.shape)  # e^{M s_j}, s_j = j δ
    powers[0] = np.eye(M.shape[0])
    for j in range(SUP_STEPS):
        powers[j + 1] = powers[j] @ step
    sup = np.linalg.norm(powers, 2, axis=(1, 2))  # one batched SVD call
    sup = np.maximum.accumulate(sup) * math.exp(normM * delta) * (1 + ROUNDING * SUP_STEPS)
    u = np.linspace(0.0, 1.0, cells + 1)
    edges = tau_m + (tau_M - tau_m) * (1 - (1 - u) ** GRADE)
    edges[-1] = tau_M
    Gs, dGs = [], []
    for a in edges[:-1]:
        _, p1, p2 = _phis(M * a)
        Gs.append(Jx @ M @ p1 @ Jx.T)
        dGs.append(Jx @ M @ M @ (p1 - p2) @ Jx.T)
    widths = [b - a for a, b in zip(edges[:-1], edges[1:])]
    vertices = [(G, G + width * dG) for G, dG, width in zip(Gs, dGs, widths)]
    # the spectral norms in batched SVD calls (the same LAPACK routine, the same bits)
    norms = np.linalg.norm(np.array(Gs + dGs + [L for pair in vertices for L in pair]), 2,
                           axis=(1, 2))
    K = len(Gs)
    hbar, Ls, cs = [], [], []
    for i, (b, width) in enumerate(zip(edges[1:], widths)):
        bound = sup[min(SUP_STEPS, int(math.ceil(b / delta)))]
        r = width**2 * normJM * normM**2 * bound / 6
        r += ROUNDING * (norms[i] + width * norms[K + i] + 1.0)
        for k, L in enumerate(vertices[i]):
            hbar.append(b)
            Ls.append(L)
            cs.append(r * (2 + 2 * b * norms[2 * K + 2 * i + k] + b * r))
    return np.array(hbar), np.array(Ls), np.array(cs), d[:n]


def _vertex_matrix(P, lam_max, hbar, L, c):
    return L.T @ P + P @ L + hbar * L.T @ P @ L + c * lam_max * np.eye(P.shape[0])


def lifted_verification(system: SampledDataSystem, P: ArrayLike, tau_M: float,
                        tau_m: float = 0.0, cells: int = CELLS,
                        rows: Any = None) -> Verification:
    """Re-verify ``P`` in numpy from the definitions of the module docstring.

    Conditions, each strict with the margin of :func:`synth.certify.checks.negative_definite`
    (tolerance ``max(VERIFY_TOLERANCE, rounding bound / ||X||)``), in the balanced coordinates
    of the vertex data (a congruence by the exact diagonal ``D_ξ``: it keeps definiteness):

    * ``P ≻ 0``;
    * at every vertex, ``L^T P + P L + h̄ L^T P L + c λ̄ I ≺ 0``, with ``λ̄`` the computed
      ``λ_max(P)`` plus its rounding bound (an upper bound of the exact one, as the theorem's
      remainder term needs).

    Returns
    -------
    Verification
        ``values`` holds ``P`` (original coordinates), ``margin`` (``m / λ̄`` of the module
        docstring, ``m`` the smallest vertex margin) and ``decay_rate`` (``margin / 2``).
    """
    P = np.asarray(P, dtype=float)
    if P.shape != (system.n, system.n) or not np.all(np.isfinite(P)):
        return _malformed(f"P must be a finite {system.n} x {system.n} matrix")
    hbar, Ls, cs, dx = rows if rows is not None else lifted_data(system, tau_M, tau_m, cells)
    Pb = (P + P.T) / 2 * np.outer(dx, dx)  # the balanced coordinates of the vertex data
    normP = float(np.linalg.norm(Pb))
    checks = [positive_definite("P positive definite", Pb)]
    lam_max = float(np.linalg.eigvalsh(Pb)[-1]) + rounding_bound(len(Pb), normP)
    LT = np.transpose(Ls, (0, 2, 1))
    Xs = (LT @ Pb + Pb @ Ls + hbar[:, None, None] * (LT @ Pb @ Ls)
          + (cs * lam_max)[:, None, None] * np.eye(len(Pb)))  # _vertex_matrix, every vertex
    normL = np.linalg.norm(Ls, axis=(1, 2))
    scales = (2 * normL + hbar * normL**2) * normP + cs * lam_max * math.sqrt(len(Pb))
    names = [f"vertex LMI {k + 1} (h = {hb:.6g} s)" for k, hb in enumerate(hbar)]
    checks += negative_definite_stack(names, Xs, scales)
    worst = float(np.max(np.linalg.eigvalsh((Xs + np.transpose(Xs, (0, 2, 1))) / 2)[:, -1]))
    out = verdict(checks, {"P": (P + P.T) / 2})
    if lam_max > 0 and math.isfinite(worst):
        out.values["margin"] = -worst / lam_max
        if out.ok:
            out.values["decay_rate"] = -worst / lam_max / 2
    return out


def verify_lifted(system: SampledDataSystem, P: ArrayLike, tau_M: float, tau_m: float = 0.0,
                  cells: int = CELLS,
                  rows: Any = None) -> tuple[bool, float | None, float | None]:
    """Re-verify ``P`` (:func:`lifted_verification`): ``(ok, relative margin, decay rate)``
    (margin ``m / λ_max(P)`` of the module docstring; decay rate ``m / (2 λ_max(P))``, None
    when not verified)."""
    out = lifted_verification(system, P, tau_M, tau_m, cells, rows)
    return out.ok, out.values.get("margin"), out.values.get("decay_rate")


def _svec_basis(n):
    """Clarabel's PSD-triangle vectorisation (upper triangle, column-major, off-diagonals
    times √2) and the symmetric basis ``E_m`` of the unknown ``P``."""
    idx = [(i, j) for j in range(n) for i in range(j + 1)]
    scale = np.array([1.0 if i == j else math.sqrt(2.0) for i, j in idx])
    basis = []
    for i, j in idx:
        E = np.zeros((n, n))
        E[i, j] = E[j, i] = 1.0
        basis.append(E)
    return idx, scale, basis


def _svec(X, idx, scale):
    return np.array([X[..., i, j] for i, j in idx]).T * scale


def certify_lifted(system: SampledDataSystem, tau_M: float, tau_m: float = 0.0,
                   cells: int = CELLS) -> Certificate:
    """Certify every interval sequence in ``[τ_m, τ_M]`` with the lifted certificate.

    The LMIs (``P ⪰ I``, ``P ⪯ t I``, one per vertex) go to Clarabel directly in its conic
    form (thousands of small cones: building them through a modelling layer costs more than
    the solve).  Returns a :class:`synth.certify.outcome.Certificate` (``method = "lifted"``);
    ``certified`` only after :func:`verify_lifted` passed, with the verified margin and the
    certified decay rate in ``values["decay_rate"]``.
    """
    import clarabel
    from scipy import sparse

    if not (np.isfinite(tau_M) and tau_M > 0 and np.isfinite(tau_m) and 0 <= tau_m < tau_M):
        raise InputError(f"need 0 <= tau_m < tau_M, got tau_m = {tau_m!r}, tau_M = {tau_M!r}")
    start = time.perf_counter()
    rows = lifted_data(system, tau_M, tau_m, cells)
    hbar, Ls, cs, dx = rows
    n = system.n
    idx, scale, basis = _svec_basis(n)
    d = len(idx)
    nv = d + 1  # P's coordinates, then t
    eye = np.eye(n)
    blocks_A, blocks_b = [], []
    # P - I ⪰ 0:  s = b - A x with s = svec(P - I)
    blocks_A.append(np.hstack([-np.array([_svec(E, idx, scale) for E in basis]).T,
                               np.zeros((d, 1))]))
    blocks_b.append(-_svec(eye, idx, scale))
    # t I - P ⪰ 0
    blocks_A.append(np.hstack([np.array([_svec(E, idx, scale) for E in basis]).T,
                               -_svec(eye, idx, scale)[:, None]]))
    blocks_b.append(np.zeros(d))
    # every vertex: -ε I - X(P, t) ⪰ 0, X = L^T P + P L + h̄ L^T P L + c t I
    LT = np.transpose(Ls, (0, 2, 1))
    cols = []
    for E in basis:
        X = LT @ E + E @ Ls + hbar[:, None, None] * (LT @ E @ Ls)
        cols.append(_svec(X, idx, scale))                   # (2K, d)
    cols.append(cs[:, None] * _svec(eye, idx, scale)[None, :])
    A_vert = np.stack(cols, axis=2)                          # (2K, d, nv)
    blocks_A.append(A_vert.reshape(-1, nv))
    blocks_b.append(np.tile(-STRICTNESS * _svec(eye, idx, scale), len(cs)))
    A = sparse.csc_matrix(np.vstack(blocks_A))
    b = np.concatenate(blocks_b)
    cones = [clarabel.PSDTriangleConeT(n)] * (2 + len(cs))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sparse.csc_matrix((nv, nv)), np.zeros(nv), A, b, cones,
                                    settings)
    sol = solver.solve()
    seconds = time.perf_counter() - start
    status = str(sol.status)
    if status != "Solved":
        # Clarabel's infeasibility certificates are "not certified"; anything else (e.g.
        # "AlmostSolved", iteration limits) is a solver failure
        kind = (CertificateStatus.NOT_CERTIFIED if "Infeasible" in status
                else CertificateStatus.SOLVER_FAILED)
        return Certificate(False, "lifted", tau_M, tau_m, 0.0, None,
                           kind.message(f"solver status {status!r}"), seconds, outcome=kind)
    x = np.asarray(sol.x, dtype=float)
    P = sum(x[m] * basis[m] for m in range(d)) / np.outer(dx, dx)  # back from D_ξ-balanced
    check = lifted_verification(system, P, tau_M, tau_m, cells, rows)
    seconds = time.perf_counter() - start
    margin = check.values.get("margin")
    if not check.ok:
        detail = (check.detail if check.outcome is CertificateStatus.MARGIN_BELOW_TOLERANCE
                  else f"the solution failed the independent verification ({check.detail})")
        return Certificate(False, "lifted", tau_M, tau_m, 0.0, margin,
                           check.outcome.message(detail), seconds, {"P": P},
                           outcome=check.outcome)
    return Certificate(True, "lifted", tau_M, tau_m, 0.0, margin,
                       CertificateStatus.CERTIFIED.message(), seconds,
                       {"P": P, "decay_rate": check.values["decay_rate"]},
                       outcome=CertificateStatus.CERTIFIED)


def max_tau_lifted(system: SampledDataSystem, tau_m: float = 0.0, hi: float | None = None,
                   rel_tol: float = 1e-4, cells: int = CELLS, progress: Progress | None = None
                   ) -> tuple[float | None, Certificate | None]:
    """The largest ``τ_M`` the lifted certificate covers (bisection; every reported value was
    itself certified).  Returns ``(τ, Certificate)`` or ``(None, None)``."""
    scale = 1.0 / max(cast(float, np.linalg.norm(system.flow, 2)), 1e-12)
    lo, best = None, None
    tau = max(tau_m * 1.01, 0.1 * scale) if hi is None else hi
    for _ in range(60):  # grow until a failure brackets the limit
        c = certify_lifted(system, tau, tau_m, cells)
        if progress is not None:
            progress.update(1, status=f"tau_M {tau:.5g} s: {c.certified}")
        if not c.certified:
            hi = tau
            break
        lo, best = tau, c
        tau *= 1.5
    else:
        return lo, best
    if lo is None:
        found = _certified_below(system, tau_m, hi, cells)
        if found is None:
            return None, None
        lo, best, hi = found
    while hi - lo > rel_tol * lo:
        mid = (lo + hi) / 2
        c = certify_lifted(system, mid, tau_m, cells)
        if progress is not None:
            progress.update(1, status=f"[{lo:.5g}, {hi:.5g}] s")
        if c.certified:
            lo, best = mid, c
        else:
            hi = mid
    return lo, best


def _certified_below(system, tau_m, hi, cells):
    """Halve the distance from ``τ_m`` to ``hi`` (up to 20 times) until a ``τ_M`` is certified:
    ``(τ_M, certificate, the smallest failed τ_M above it)``, or None."""
    lo_try = tau_m + (hi - tau_m) / 2
    for _ in range(20):
        c = certify_lifted(system, lo_try, tau_m, cells)
        if c.certified:
            return lo_try, c, hi
        hi, lo_try = lo_try, tau_m + (lo_try - tau_m) / 2
    return None
