r"""The dense form of the spectral certificate: one network LMI with a supply per link.

The modal form of :mod:`synth.certify.spectral` ties the network to the links through the size ``γ``
of one link's gain only, and pays the eigenvector conditioning of H.  For blocks of at most
:data:`synth.certify.spectral.DENSE_NETWORK_LIMIT` followers this module certifies the same split
loop — the network ``(e, φ, ζ)`` in feedback with the links ``(δ_l, z_l)``, each with its own
clock (:mod:`synth.certify.spectral`, "The model, rewritten") — with one LMI over the network and
every link's sampling deviation ``z_l``, and one 4 x 4 Wirtinger LMI per link, all solved together.
No eigenvectors enter (no κ), and each link's supply carries a *phase* term: the sampling
deviation of a link is an integrate-and-reset of its input (``ż_l = r_l - B^T δ_l``, ``z_l = 0``
after a sample), and such an operator is passive as well as small (for the pure integrator,
``∫ r z dt = Σ_k ½ (∫_{t_k}^{t_{k+1}} r)² >= 0``), which a gain bound alone throws away.

Theorem (dense certificate)
---------------------------
Number the block's links ``l = 1..L`` (receiver ``i(l)``, sender ``s(l)``, weight ``w_l``;
:attr:`synth.certify.split.BlockData.link_list`), let ``W`` (``n x L``) hold ``w_l`` at
``(i(l), l)`` so that ``ẑ = W z``, and let ``x = (x_1, ..., x_n)``, ``x_i = (e_i, φ_i, ζ_i)``
obey ``ẋ = Â x + B̂ ẑ``, ``r = C_r x`` (:func:`network_matrices`).  Suppose a symmetric ``P``
(``6n x 6n``) and, for every link, ``ρ_l >= 1``, ``g_l``, ``b_l``, a symmetric ``P_l``
(2 x 2) and ``W_l >= 0`` satisfy

1. (*network*) ``[[He(P Â) + 2αP + Σ_l g_l C_{s(l)}^T C_{s(l)},
   P B̂ W + Σ_l b_l C_{s(l)}^T e_l^T], [·^T, -diag(ρ)]] ≺ 0``
   (``C_j`` the row of ``C_r`` of follower j; links from the leader or from an earlier block
   have no term: their input is exogenous to the block, ``g_l = b_l = 0``);
2. (*links*) for every link, over ``(δ_l, z_l, r_l)``: ``He(J_δ^T P_l M_δ) + 2α J_δ^T P_l J_δ
   + τ_M² W_l M_z^T M_z - (π²/4) e^{-2ατ_M} W_l J_z^T J_z + ρ_l J_z^T J_z - g_l J_r^T J_r
   - b_l He(J_r^T J_z) ≺ 0`` (:func:`synth.certify.split.link_matrices`; for an exogenous link the
   same matrix without its ``r`` row and column);
3. ``P ≻ 0`` and every ``P_l ≻ 0``.

Then the block is exponentially stable with rate α for every independent sampling of its
links with intervals at most ``τ_M``, and strictly so (what the cascade of
:func:`synth.certify.loop.cascade_components` needs for the exogenous inputs).

*Proof.* Let ``V_l = δ_l^T P_l δ_l + W_l`` times the Wirtinger functional of ``z_l`` (as in
condition 1 of :mod:`synth.certify.spectral`; non-negative, zero after a sample of link l, and it
does not increase at a sample).  Condition 2 is condition 1 of :mod:`synth.certify.spectral` with
the supply ``s_l = g_l r_l² + 2 b_l r_l z_l - ρ_l z_l²``: between the samples of link l,
``V̇_l + 2αV_l <= s_l(r_{s(l)}, z_l)``.  Condition 1 is, as a quadratic form in ``(x, z)``,
``V̇_N + 2αV_N + Σ_l s_l(r_{s(l)}, z_l) < 0`` for ``V_N = x^T P x``, since ``r_{s(l)} =
C_{s(l)} x`` and ``ẋ = Â x + B̂ W z``.  The supplies cancel in the sum, so
``V = V_N + Σ_l V_l`` obeys ``V̇ + 2αV < 0`` between samples and does not increase at them;
with condition 3 it is positive definite in ``(x, δ)``. ∎

It contains the earlier dense form with per-receiver scalings σ_i and one shared link
certificate (``ρ_l = σ_{i(l)}|w_l|``, ``b_l = 0``: its Cauchy–Schwarz step is the Schur
complement of the ``-diag(ρ)`` block) and is never worse than it.  Measured on the
cyclic blocks of the 10-follower random digraphs of ``benchmarks/bench_certify_scaling.py``
with (8, 0.8, 1): seed 0 (5 followers, 19 links) τ_M 0.0354 s → 0.0404 s, seed 3 (8 followers,
27 links) 0.0473 s → 0.0520 s, against synchronous periodic limits of 0.074 s and 0.0896 s;
without the phase terms (``b_l = 0``) the first stays below 0.040 s.  The price: one LMI of
``6n + L`` rows (1 s for the 5-follower block, 6 s for the 8-follower one) per τ_M and α,
instead of a 7n-row one per step of a gain bisection.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..cache import LRUCache
from ..exceptions import InputError
from .checks import negative_definite, positive_definite
from .split import (
    MODE_MARGIN,
    BlockCertificate,
    BlockData,
    _bisect,
    _finish,
    _gains_check,
    _link_lmi,
    _link_lmi_expr,
    checks_outcome,
    first_unstable_period,
    link_matrices,
    link_scale,
    mode_matrices,
)

if TYPE_CHECKING:
    from ..progress import Progress

__all__ = ["DenseCertificate", "network_matrices", "network_lmi", "link_lmi", "solve_dense",
           "certify_block_dense", "verify_dense", "dense_max_tau", "dense_decay_rate"]

#: Strictness imposed in the solver on each link LMI (the network LMI gets MODE_MARGIN).
LINK_MARGIN = 1e-9
#: Relative resolution of the τ_M and α bisections (each step is one solve of the whole LMI).
DENSE_REL_TOL = 1e-2
#: Periods of the coarse synchronous grid that brackets the τ_M bisection, up to the first
#: unstable one (no certificate exists beyond it): ``k · θ^{-1} / 32``, k = 1, 2, ...
_BRACKET_STEPS = 32
#: Factors of the τ_M search of :func:`dense_max_tau` before its bisection: up by 5 % from
#: half the synchronous limit (the benchmark blocks end between 0.51 and 0.58 of it), or down
#: by 20 % (at most 12 times, to about 3 % of it).
_UP, _DOWN, _DOWN_STEPS = 1.05, 0.8, 12


@dataclass
class DenseCertificate:
    """The variables of conditions 1–3 (module docstring), one entry per link."""

    P: np.ndarray = field(repr=False)
    rho: np.ndarray
    g: np.ndarray
    b: np.ndarray
    link_P: np.ndarray = field(repr=False)   # shape (L, 2, 2)
    link_W: np.ndarray = field(repr=False)   # shape (L,)
    #: The polynomial form's ``Z`` and degree (:mod:`synth.certify.polynomial`), which ``P``
    #: was assembled from; None for a full ``P``.  Not verified: ``P`` is.
    Z: np.ndarray | None = field(default=None, repr=False)
    degree: int | None = None


def network_matrices(block: BlockData, theta: float, lam: float, cbar: float
                     ) -> tuple[NDArray[np.floating[Any]], NDArray[np.floating[Any]],
                                NDArray[np.floating[Any]], NDArray[np.float64], NDArray[np.int_]]:
    """``(Â, B̂, C_r, W, senders)`` of the block's network in real coordinates.

    ``Â = I ⊗ F_0 + H ⊗ F_1`` (the mode matrix of :func:`synth.certify.split.mode_matrices` is
    ``F_0 + μ F_1``), ``B̂ = I ⊗ B_z``, ``C_r = I ⊗ c_r``; ``W`` (``n x L``) the link weights
    by receiver; ``senders[l]`` the block position of link l's sender, -1 when exogenous.
    """
    A0, Bz, Cr = mode_matrices(0.0, theta, lam, cbar)
    A1 = mode_matrices(1.0, theta, lam, cbar)[0] - A0
    n = block.H.shape[0]
    eye = np.eye(n)
    Ahat = np.kron(eye, A0.real) + np.kron(block.H, A1.real)
    Bhat = np.kron(eye, Bz.real)
    Chat = np.kron(eye, Cr.real)
    links = block.link_list
    W = np.zeros((n, len(links)))
    for k, (i, _, w) in enumerate(links):
        W[i, k] = w
    senders = np.array([s for _, s, _ in links], dtype=int)
    return Ahat, Bhat, Chat, W, senders


def network_lmi(block: BlockData, theta: float, lam: float, cbar: float, alpha: float,
                cert: DenseCertificate) -> NDArray[np.float64]:
    """Condition 1 (numpy): the ``(6n + L)``-row network matrix."""
    Ahat, Bhat, Chat, W, senders = network_matrices(block, theta, lam, cbar)
    n6, L = Ahat.shape[0], W.shape[1]
    P = (cert.P + cert.P.T) / 2
    top = P @ Ahat
    X = top + top.T + 2 * alpha * P
    Y = P @ Bhat @ W
    for k, s in enumerate(senders):
        if s >= 0:
            row = Chat[s]
            X = X + cert.g[k] * np.outer(row, row)
            Y[:, k] += cert.b[k] * row
    M = np.zeros((n6 + L, n6 + L))
    M[:n6, :n6] = X
    M[:n6, n6:] = Y
    M[n6:, :n6] = Y.T
    M[n6:, n6:] = -np.diag(cert.rho)
    return M


def link_lmi(theta: float, lam: float, tau_M: float, alpha: float, cert: DenseCertificate,
             k: int, exogenous: bool) -> NDArray[np.float64]:
    """Condition 2 for link k (numpy): 4 x 4 over ``(δ, z, r)``, 3 x 3 over ``(δ, z)`` for an
    exogenous link (:func:`synth.certify.split._link_lmi` with the link's supply)."""
    X = _link_lmi(theta, lam, tau_M, alpha, cert.link_P[k], cert.link_W[k], cert.g[k],
                  rho=cert.rho[k], beta=cert.b[k])
    return X[:3, :3] if exogenous else X


def _network_scale(block, theta, lam, cbar, alpha, cert):
    """``Σ_t Π ||factor||_F`` of the products :func:`network_lmi` assembles (the ``scale`` of
    :func:`synth.certify.checks.rounding_bound`)."""
    Ahat, Bhat, Chat, W, senders = network_matrices(block, theta, lam, cbar)
    fro = np.linalg.norm
    normP = float(fro(cert.P))
    rows = [float(fro(Chat[s])) if s >= 0 else 0.0 for s in senders]
    return (2 * normP * (float(fro(Ahat)) + alpha) + 2 * normP * float(fro(Bhat)) * float(fro(W))
            + sum(abs(g) * r**2 + 2 * abs(b) * r for g, b, r in zip(cert.g, cert.b, rows))
            + float(fro(cert.rho)))


def verify_dense(block: BlockData, theta: float, lam: float, cbar: float,
                 cert: BlockCertificate) -> tuple[bool, dict[str, Any]]:
    """Re-check conditions 1–3 of a dense block certificate from its numbers alone.

    Every strict condition is checked with the margin of
    :func:`synth.certify.checks.negative_definite` (relative to the matrix's norm, tolerance
    ``max(VERIFY_TOLERANCE, rounding bound)``): condition 3 (``P ≻ 0``, every ``P_l ≻ 0``),
    condition 1 (the network LMI ``≺ 0``), condition 2 (every link LMI ``≺ 0``); the scalars
    ``ρ_l > 0`` and ``W_l >= 0`` are decided exactly.

    Returns ``(ok, checks)`` as :func:`synth.certify.spectral.verify_block`: ``network`` (margin of
    condition 1), ``links`` (how many link LMIs were checked), ``link`` (their smallest
    margin), ``margin``, ``failed`` and, when not verified, ``outcome``
    (:class:`synth.certify.outcome.CertificateStatus`).
    """
    checks: dict[str, Any] = {"failed": None, "form": "dense"}
    d = cert.network
    L = len(block.link_list)
    n6 = 6 * block.H.shape[0]
    shapes_ok = (isinstance(d, DenseCertificate) and d.P.shape == (n6, n6)
                 and all(np.shape(v) == (L,) for v in (d.rho, d.g, d.b, d.link_W))
                 and np.shape(d.link_P) == (L, 2, 2))
    if not shapes_ok or not all(np.all(np.isfinite(v)) for v in
                                (d.P, d.rho, d.g, d.b, d.link_P, d.link_W)):
        checks["failed"] = "the dense certificate is malformed (or for another block)"
        return False, checks
    if np.any(d.rho <= 0) or np.any(d.link_W < 0):
        checks["failed"] = "condition 2 (a link weight rho_l <= 0 or W_l < 0)"
        return False, checks

    def fail(condition, check_list):
        outcome, _, failed = checks_outcome(check_list)
        checks["failed"], checks["outcome"] = f"{condition} ({failed})", outcome
        return False, checks

    positivity = [positive_definite(f"{name} positive definite", M) for name, M in
                  [("P", d.P)] + [(f"P_{k + 1}", d.link_P[k]) for k in range(L)]]
    if not all(c.passed for c in positivity):
        return fail("condition 3", positivity)
    network = negative_definite("network LMI", network_lmi(block, theta, lam, cbar, cert.alpha,
                                                           d),
                                _network_scale(block, theta, lam, cbar, cert.alpha, d))
    checks["network"] = float(network.margin)
    if not network.passed:
        return fail("condition 1", [network])
    senders = [s for _, s, _ in block.link_list]
    links = []
    for k in range(L):
        X = link_lmi(theta, lam, cert.tau_M, cert.alpha, d, k, senders[k] < 0)
        scale = link_scale(theta, lam, cert.tau_M, cert.alpha, d.link_P[k], d.link_W[k],
                           d.g[k], d.rho[k], d.b[k])
        links.append(negative_definite(f"LMI of link {k + 1}", X, scale))
        if not links[-1].passed:
            return fail("condition 2", [links[-1]])
    checks["links"] = L
    checks["link"] = float(min(c.margin for c in links))
    checks["margin"] = float(min(network.margin, checks["link"]))
    return True, checks


def solve_dense(block: BlockData, theta: float, lam: float, cbar: float, tau_M: float,
                alpha: float = 0.0, phase: bool = True, structure: str = "full",
                degree: int | None = None) -> DenseCertificate | None:
    """Conditions 1–2 for one block, solved together (cvxpy + Clarabel): a
    :class:`DenseCertificate` or None.  ``phase=False`` fixes every ``b_l = 0`` (the
    gain-only supplies, to measure what the phase terms buy).

    ``structure="polynomial"``: ``P = P(Z)`` of :mod:`synth.certify.polynomial` (degree
    ``degree``, default :data:`synth.certify.polynomial.DEFAULT_DEGREE`), solved with CVXOPT
    (whose Schur-complement steps suit few unknowns; that module says why); the certificate
    records the assembled ``P(Z)`` and ``Z``.  ``structure="scout"``: the same with degree 1
    and one supply (and one link LMI) per class of links — same weight, same kind of sender
    (itself, another follower of the block, exogenous) — about five times faster, for the
    tuner's candidates; the certificate still holds one entry per link (each link carries its
    class's), and is verified exactly like the others.

    A fresh problem per call, so the answer does not depend on what was solved before (a
    cached DPP problem with the gains, ``τ_M`` and α as parameters measured slower: 1.7 s
    against 1.0 s per solve on a 5-follower block, and it broke down numerically on a path).
    Positive definiteness (condition 3) is not imposed: it follows from the diagonal blocks of
    conditions 1–2 when ``Â + αI`` and ``A_o + αI`` are Hurwitz, and :func:`verify_dense`
    checks it.
    """
    import cvxpy as cp

    from . import polynomial

    Ahat, Bhat, Chat, W, senders = network_matrices(block, theta, lam, cbar)
    n6, L = Ahat.shape[0], W.shape[1]
    degree = (1 if structure == "scout" else polynomial.DEFAULT_DEGREE) if degree is None \
        else int(degree)
    P, Z, cons = _network_lyapunov(block, structure, degree)
    cls = link_classes(block) if structure == "scout" else list(range(L))
    C = max(cls) + 1
    rho_c, g_c = cp.Variable(C), cp.Variable(C)
    rho, g = rho_c[cls], g_c[cls]
    b_c: Any = cp.Variable(C) if phase else np.zeros(C)
    b: Any = b_c[cls] if phase else np.zeros(L)
    G, Y = np.zeros((n6, n6)), P @ (Bhat @ W)
    for k in [k for k in range(L) if senders[k] >= 0]:  # Σ g_l C_s^T C_s, Σ b_l C_s^T e_l^T
        row = Chat[senders[k]]
        G = G + g[k] * np.outer(row, row)
        if phase:
            E = np.zeros((n6, L))
            E[:, k] = row
            Y = Y + b[k] * E
    top = P @ Ahat
    M = cp.bmat([[top + top.T + 2 * alpha * P + G, Y], [Y.T, -cp.diag(rho)]])
    cons += [(M + M.T) / 2 << -MODE_MARGIN * np.eye(n6 + L), rho >= 1]
    exogenous = [k for k in range(L) if senders[k] < 0]
    if exogenous:
        cons.append(g[exogenous] == 0)
        if phase:
            cons.append(b[exogenous] == 0)
    first = [cls.index(c) for c in range(C)]  # one link LMI per class, on its first link
    Ps, Ws = _link_constraints(cons, [senders[k] for k in first], theta, lam, tau_M, alpha,
                               rho_c, g_c, b_c)
    if not _solved_with(cp.Problem(cp.Minimize(0), cons), structure) or Z.value is None:
        return None
    b_value = np.array(b.value) if phase else np.zeros(L)
    Ps, Ws = [Ps[c] for c in cls], [Ws[c] for c in cls]
    polynomial_form = structure in ("polynomial", "scout")
    P_value = (polynomial.polynomial_matrix(block.H, Z.value, degree) if polynomial_form
               else np.array(P.value))
    return DenseCertificate(P_value, np.array(rho.value), np.array(g.value),
                            b_value, np.array([p.value for p in Ps]),
                            np.array([max(float(w.value), 0.0) for w in Ws]),
                            Z=np.array(Z.value) if polynomial_form else None,
                            degree=degree if polynomial_form else None)


def _network_lyapunov(block, structure, degree):
    """``(P, Z, constraints)``: the network Lyapunov matrix of :func:`solve_dense` (full, or
    ``P(Z)`` with ``Z ⪰ Z_FLOOR I``) and its variable."""
    import cvxpy as cp

    from . import polynomial

    if structure in ("polynomial", "scout"):
        P, Z = polynomial.polynomial_lyapunov(block.H, degree)
        return P, Z, [Z >> polynomial.Z_FLOOR * np.eye(Z.shape[0])]
    if structure == "full":
        n6 = 6 * block.H.shape[0]
        P = cp.Variable((n6, n6), symmetric=True)
        return P, P, []
    raise InputError(f"unknown structure {structure!r} (valid: full, polynomial, scout)")


def link_classes(block: BlockData) -> list[int]:
    """A class index per link (``structure="scout"`` of :func:`solve_dense`): links with the
    same weight and the same kind of sender (the receiver itself, another follower of the
    block, exogenous) share one, numbered in order of first appearance."""
    seen: dict[tuple[float, int], int] = {}
    out = []
    for i, s, w in block.link_list:
        kind = -1 if s < 0 else (0 if s == i else 1)
        out.append(seen.setdefault((round(float(w), 12), kind), len(seen)))
    return out


def _link_constraints(cons, senders, theta, lam, tau_M, alpha, rho, g, b):
    """Condition 2 for every link (appended to ``cons``); ``(P_l, W_l)`` variables."""
    import cvxpy as cp

    Mx = link_matrices(theta, lam)[0]
    pen = (math.pi**2 / 4) * math.exp(-2 * alpha * tau_M)
    Ps: list[Any] = []
    Ws: list[Any] = []
    for k in range(len(senders)):
        Pl, Wl = cp.Variable((2, 2), symmetric=True), cp.Variable(nonneg=True)
        X = _link_lmi_expr(Pl, Wl, Mx, tau_M**2, pen, 2 * alpha, rho[k], g[k], b[k])
        if senders[k] < 0:
            X = X[:3, :3]
        cons.append(X << -LINK_MARGIN * np.eye(X.shape[0]))
        Ps.append(Pl)
        Ws.append(Wl)
    return Ps, Ws


def _solved_with(prob, structure):
    """Solve (CVXOPT for the polynomial structures, Clarabel for a full P); whether optimal."""
    import warnings

    import cvxpy as cp

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            prob.solve(solver=cp.CLARABEL if structure == "full" else cp.CVXOPT)
        except (cp.error.SolverError, ArithmeticError, ValueError):
            return False
    return prob.status == "optimal"


#: Block certificates by content (the block's signature, gains, τ_M, α and options): the
#: searches ask the same question again (the tuner's "does it beat the best rate" solve is the
#: first step of its rate bisection; a largest-τ_M search re-certifies its start).  Every solve
#: is fresh (:func:`solve_dense` builds a new problem), so a cached answer is the one a new
#: solve would give (:mod:`synth.cache`).
_CERTIFICATES: LRUCache[BlockCertificate] = LRUCache(64)


def certify_block_dense(block: BlockData, theta: float, lam: float, cbar: float, tau_M: float,
                        alpha: float = 0.0, phase: bool = True, structure: str = "full"
                        ) -> BlockCertificate:
    """Certify a block with conditions 1–3 (no eigendecomposition); ``phase`` and
    ``structure`` as in :func:`solve_dense` (the record's ``form`` is ``"dense"`` for a full
    ``P``, ``"polynomial"`` for ``P(Z)``).  Answers are cached by content
    (:data:`_CERTIFICATES`)."""
    key = (block.signature(), float(theta), float(lam), float(cbar), float(tau_M),
           float(alpha), bool(phase), structure)
    return _CERTIFICATES.get(key, lambda: _certify_block_dense(
        block, theta, lam, cbar, tau_M, alpha, phase, structure))


def _certify_block_dense(block, theta, lam, cbar, tau_M, alpha, phase, structure):
    """:func:`certify_block_dense` without the cache."""
    _gains_check(theta, lam, cbar)
    start = time.perf_counter()
    form = "dense" if structure == "full" else "polynomial"
    out = BlockCertificate(False, "", tau_M, alpha, None, form=form)
    network = solve_dense(block, theta, lam, cbar, tau_M, alpha, phase, structure)
    if network is None:
        out.status = (f"not certified: the {form} LMI (network and per-link supplies) has no "
                      "solution")
        out.seconds = time.perf_counter() - start
        return out
    out.network = network
    ok, checks = verify_dense(block, theta, lam, cbar, out)
    _finish(out, ok, checks)
    out.seconds = time.perf_counter() - start
    return out


def _upper_tau(block, theta, lam, cbar):
    """The first unstable synchronous period on the grid ``k / (32 θ)`` (up to 64 / θ): no
    certificate exists at or beyond it; ``inf`` if none."""
    step = 1.0 / (_BRACKET_STEPS * theta)
    return first_unstable_period(block, theta, lam, cbar,
                                 [k * step for k in range(1, 64 * _BRACKET_STEPS + 1)])


def _verdicts(best, attempt, name, unit, progress):
    """``ok(value)`` for a search: certify with ``attempt(value)``, keep every certified
    certificate in ``best`` by value, report the verdict to ``progress``."""
    def ok(value):
        cert = attempt(value)
        if progress is not None:
            progress.update(1, status=f"{name} = {value:.4g} {unit}: {cert.certified}")
        if cert.certified:
            best[value] = cert
        return cert.certified

    return ok


def dense_max_tau(block: BlockData, theta: float, lam: float, cbar: float, alpha: float = 0.0,
                  rel_tol: float = DENSE_REL_TOL, progress: Progress | None = None,
                  structure: str = "full"
                  ) -> tuple[float | None, BlockCertificate | None]:
    """The largest certified ``τ_M`` of a block with the dense form: ``(tau, cert)`` or
    ``(None, None)``.

    One solve per step: from half the first unstable synchronous period ``h`` (no certificate
    exists beyond ``h``; the dense form reaches about 0.55 h on the benchmark blocks), up by
    :data:`_UP` or down by :data:`_DOWN` until the verdict changes, then bisection to
    ``rel_tol``.
    """
    _gains_check(theta, lam, cbar)
    h = _upper_tau(block, theta, lam, cbar)
    if not math.isfinite(h):
        h = 64.0 / theta
    best: dict[float, BlockCertificate] = {}
    ok = _verdicts(best, lambda tau: certify_block_dense(block, theta, lam, cbar, tau, alpha,
                                                         structure=structure),
                   "tau_M", "s", progress)
    tau = h / 2
    if ok(tau):
        lo, hi = tau, min(tau * _UP, h)
        while hi < h and ok(hi):
            lo, hi = hi, min(hi * _UP, h)
    else:
        lo, hi = 0.0, tau
        for _ in range(_DOWN_STEPS):
            tau *= _DOWN
            if ok(tau):
                lo = tau
                break
            hi = tau
    lo = _bisect(ok, lo, hi, rel_tol, "tau_M", "s", progress)
    return (lo, best[lo]) if lo > 0 else (None, None)


def dense_decay_rate(block: BlockData, theta: float, lam: float, cbar: float, tau_M: float,
                     rel_tol: float = 2e-2, lower: float | None = None,
                     progress: Progress | None = None, structure: str = "full"
                     ) -> tuple[float | None, BlockCertificate | None]:
    """The largest certified decay rate of a block at ``τ_M`` with the dense form;
    ``(None, None)`` if not even α = 0 is certified."""
    best: dict[float, BlockCertificate] = {}
    ok = _verdicts(best, lambda a: certify_block_dense(block, theta, lam, cbar, tau_M, a,
                                                       structure=structure),
                   "alpha", "1/s", progress)
    lo = 0.0
    if lower and ok(float(lower)):
        lo, hi = float(lower), 1.5 * float(lower)
    elif ok(0.0):
        hi = float(lower) if lower else 1.0
    else:
        return None, None
    while ok(hi):
        lo, hi = hi, 4 * hi
        if hi > 1e4:
            return lo, best[lo]
    lo = _bisect(ok, lo, hi, rel_tol, "alpha", "1/s", progress)
    return lo, best[lo]
