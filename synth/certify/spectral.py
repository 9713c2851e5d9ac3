r"""A scalable certificate for the consensus loop: one small LMI per link type, one per mode of H.

The monolithic LMIs of :mod:`synth.certify` carry every state of the loop (2.17)–(2.19) and
every clock: ``2N + 3L`` rows for ``N`` followers and ``L`` observer links.  This module
certifies the same loop, under the same independent per-link sampling (intervals at most
``τ_M``), with problems whose size does not grow with the network:

* **one** 4 x 4 LMI for the link (every link is the same observer, so they share it);
* **one** 7 x 7 complex LMI per eigenvalue ``μ_k`` of ``H`` (complex-conjugate pairs share
  one);
* a scalar *tie* condition, and a bound on the eigendecomposition's rounding error.

The model, rewritten
--------------------
Write the loop of :func:`synth.certify.loop.consensus_loop` (m = 1) with the link incidence: ``W``
(``N x L``) holds the control weights ``w_l`` of follower i's links in row i, ``S``
(``L x N``) selects each link's sender (zero row for a leader link), so that ``W S = H``.  With
``K = K_c Γ_λ = [λ², 2λ]``, ``L_θ = [2θ; θ²]``, ``A_o = A - L_θ C``:

.. math::

    \dot e = (I ⊗ A) e + (I ⊗ B) u, \quad
    u = -\bar c (H ⊗ K) e - \bar c (W ⊗ K) ε, \quad
    \dot ε_l = A_o ε_l - L_θ z_l - B u_{s(l)}, \quad \dot z_l = -B^T ε_l,

``z_l`` reset to 0 at the instants of link l.  Split each observer error into the response
to its sender's input and the rest, ``ε_l = φ_{s(l)} + δ_l`` with ``φ̇_j = A_o φ_j - B u_j``
(one per follower, ``φ_j(0) = 0``, ``φ_0 = 0`` for the leader) and ``δ̇_l = A_o δ_l - L_θ z_l``
(``δ_l(0) = ε_l(0)``): an exact augmentation, since both sides obey the same equation.  Then
``ż_l = r_l - B^T δ_l`` with ``r_l = -B^T φ_{s(l)}``, and, because ``W S = H``,
``(W ⊗ K) ε = (H ⊗ K) φ + (I ⊗ K) ζ`` with ``ζ_i = Σ_{l ∈ in(i)} w_l δ_l``, which obeys
``ζ̇ = (I ⊗ A_o) ζ - (I ⊗ L_θ) ẑ``, ``ẑ_i = Σ_{l ∈ in(i)} w_l z_l``.  Two subsystems remain:

* the **network** ``(e, φ, ζ)`` (6 states per follower), continuous-time, every matrix
  ``I ⊗ X + H ⊗ Y``: ``ė = A e + B u``, ``φ̇ = A_o φ - B u``, ``ζ̇ = A_o ζ - L_θ ẑ``,
  ``u = -c̄ (H ⊗ K)(e + φ) - c̄ (I ⊗ K) ζ``; input ``ẑ``, output ``r = -(I ⊗ B^T) φ``;
* the **links** ``(δ_l, z_l)``, identical, each with its own clock: input ``r_{s(l)}``
  (0 for a leader link), output ``z_l``.

Theorem (spectral certificate)
------------------------------
Let ``c_i = Σ_{l ∈ in(i)} |w_l| = 2 H_ii`` and ``d_j = Σ_{l: s(l) = j} |w_l| = H_jj +
Σ_i a_ij``, ``C = diag(c)``, ``D = diag(d)``.  Suppose

1. (*link*) ``P ≻ 0`` (2 x 2), ``W_z >= 0`` and ``γ > 0`` satisfy the Wirtinger LMI of
   :mod:`synth.certify` for the link with the supply ``γ² r² - z²``:
   ``He(J_δ^T P M_δ) + 2α J_δ^T P J_δ + τ_M² W_z M_z^T M_z - (π²/4) e^{-2ατ_M} W_z J_z^T J_z
   + J_z^T J_z - γ² J_r^T J_r ≺ 0`` (:func:`link_matrices`), so that
   ``V̇_l + 2αV_l <= γ² r_l² - z_l²`` between the instants of link l, ``V_l`` being
   ``δ^T P δ`` plus the Wirtinger functional (non-negative, zero right after a reset);
2. (*modes*) ``H = V Λ V^{-1}`` with ``Λ = diag(μ_k)`` up to the residual
   ``E = V^{-1} H V - Λ``, ``n_d = ||D^{1/2} V||``, ``n_c = ||V^{-1} C^{1/2}||``,
   ``g² = (γ n_d n_c)²``, and for every k a Hermitian ``X_k ≻ 0`` (6 x 6) satisfies the
   bounded-real LMI of the mode ``ẋ = Â_k x + B̂ ẑ``, ``r = C_r x`` (:func:`mode_matrices`):
   ``[[He(X_k Â_k) + 2αX_k + g² C_r^* C_r, X_k B̂], [B̂^* X_k, -1]] ≺ -m_k I``;
3. (*rounding*) ``min_k m_k`` exceeds the bound :func:`residual_bound` of the terms that ``E``
   adds to the sum of the mode inequalities.

Then the loop is exponentially stable with rate α for every independent sampling of the links
with intervals at most ``τ_M``: ``V = n_c^{-2} Σ_k x_k^* X_k x_k + Σ_l |w_l| V_l``
(``x = (V^{-1} ⊗ I)(e, φ, ζ)``) satisfies ``V̇ + 2αV <= 0``.

For blocks of at most :data:`DENSE_NETWORK_LIMIT` followers, conditions 1–3 are replaced by
the dense form of :mod:`synth.certify.dense` (its theorem and proof are in that module): one LMI
over the network state and every link's ``z_l``, solved together with one Wirtinger LMI per link,
each link with its own supply ``g_l r² + 2 b_l r z - ρ_l z²``.  No eigenvectors enter (no κ),
and the cross term ``b_l`` keeps the phase of the sampling deviation that the tie below throws
away.

*Proof.* Summing the mode inequalities, ``Σ_k (V̇_k + 2αV_k) <= ||ẑ_m||² - g² ||r_m||²`` in
modal coordinates (``ẑ = V ẑ_m``, ``r = V r_m``; condition 3 covers E).  With
``||ẑ_m|| <= n_c ||C^{-1/2} ẑ||`` and ``||D^{1/2} r|| <= n_d ||r_m||``:
``n_c^{-2}(V̇_N + 2αV_N) <= Σ_i ẑ_i²/c_i - γ² Σ_j d_j r_j²``.  For the links, Cauchy–Schwarz
gives ``ẑ_i² <= c_i Σ_{l ∈ in(i)} |w_l| z_l²``, and ``Σ_l |w_l| r_{s(l)}² = Σ_j d_j r_j²``, so
``Σ_l |w_l| (V̇_l + 2αV_l) <= γ² Σ_j d_j r_j² - Σ_i ẑ_i²/c_i``.  The two sum to
``V̇ + 2αV <= 0``.  ``V`` is positive definite in ``(e, φ, ζ, δ)`` and the Wirtinger terms
vanish or decrease at resets, so ``(e, ε) = (e, φ_s + δ)`` decays like ``e^{-αt}``.  Every
inequality is strict (with the verified margins), which is what the cascade argument of
:func:`synth.certify.loop.cascade_components` needs when a strongly connected block is driven by
earlier blocks. ∎

What it costs, and what it gives up
-----------------------------------
The eigendecomposition of ``H`` (``N x N``, dense) is the only network-size computation; the
loop's ``(2N + 3L)``-row LMI is never formed.  The price is conservatism in two places: the
small-gain tie (only the size ``γ`` of the sampling deviation is used, not its phase), and the
eigenvector conditioning in ``n_d n_c`` (``κ = ||V|| ||V^{-1}||``), which is 1 when ``H`` is
symmetric (an undirected graph) but grows with non-normality: it is the price of a modal
Lyapunov function, and a nearly defective ``H`` makes the certificate fail, honestly, with
``κ`` in its status.  At ``τ_M -> 0`` the link gain ``γ -> 0`` and the
certificate becomes exact: every mode Hurwitz, i.e. continuous-time consensus.

Why the monolithic LMI failed on cyclic graphs
----------------------------------------------
Measured on a random 10-follower digraph with cycles, (θ, λ, c̄) = (8, 0.8, 1), τ_M = 0.01 s:
the per-follower block-diagonal Lyapunov matrix that keeps the monolithic LMI sparse
(``structure="agent"``) is infeasible *already for the continuous-time loop* (``A^T P + P A ≺
0`` with that structure: infeasible; with a full P: feasible).  With cycles, the consensus
modes of complex ``μ`` need a Lyapunov matrix coupling the followers (Lemma 14's diagonal Ω
does that only for large enough c̄), so no τ_M could ever be certified with it; the full
matrix certifies τ_M = 0.01 s (margin 1.6e-4) but its 70-state block takes 39 s per solve and
it was only tried up to 80 states.  Conditioning, scaling and the margin were not the cause.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from .checks import Check, positive_definite, rounding_bound
from .dense import certify_block_dense, dense_decay_rate, dense_max_tau, verify_dense
from .outcome import CertificateStatus
from .split import (  # noqa: F401  (re-exported: the public names of both certificates)
    _A,
    _B,
    _C,
    MODE_MARGIN,
    SPECTRAL_LIMIT,
    VERIFY_TOLERANCE,
    BlockCertificate,
    BlockData,
    LinkCertificate,
    _bisect,
    _finish,
    _gains_check,
    _link_lmi,
    _solve_fresh,
    _solved,
    block_data,
    certify_link,
    checks_outcome,
    continuous_abscissa,
    first_unstable_period,
    link_checks,
    link_matrices,
    mode_matrices,
    periodic_limit,
    verify_link,
)

if TYPE_CHECKING:
    from ..graph import Network
    from ..progress import Progress

__all__ = ["LinkCertificate", "ModeCertificate", "BlockCertificate", "link_matrices",
           "certify_link", "verify_link", "mode_matrices", "mode_gains", "block_data",
           "certify_block", "verify_block", "residual_bound", "block_max_tau", "block_decay_rate",
           "periodic_limit", "first_unstable_period", "continuous_abscissa", "ultimate_bound",
           "observer_l1_gains", "MODE_MARGIN", "SPECTRAL_LIMIT"]

#: Frequency grid of the gain estimates (rad/s, log-spaced, refined around the peak).  The
#: estimates only choose what to certify; every claim rests on the verified LMIs.
_GRID = np.logspace(-4, 4, 1601)


# ------------------------------------------------------------------------------- the modes
def mode_gains(mus: ArrayLike, theta: float, lam: float, cbar: float, alpha: float = 0.0
               ) -> NDArray[np.float64]:
    """Estimates of ``sup_ω |T_k(jω - α)|`` per mode, with the mode's transfer ``ẑ -> r``

    ``T_k(s) = c̄ g_r(s) k_L(s) / (1 + c̄ μ_k q(s))``, ``g_r = (s + 2θ)/(s + θ)²``,
    ``k_L = (λ²(2θs + θ²) + 2λθ² s)/(s + θ)²``,
    ``q = (2λs + λ²)/s² - (λ² + 2λ(s + 2θ))/(s + θ)²``.

    (Derived in the module docstring; :func:`mode_matrices` is the state-space form and the
    tests tie the two.)  ``inf`` for a mode whose shifted closed loop is not Hurwitz.  A grid
    estimate: it only decides what is worth certifying.
    """
    mus = np.asarray(mus, dtype=complex)
    # both signs of ω: for complex μ the response is not conjugate-symmetric (the conjugate
    # mode's positive frequencies are this one's negative ones)
    s = 1j * np.r_[-_GRID[::-1], _GRID] - alpha
    k = (2 * lam * s + lam**2) / s**2
    ko = (lam**2 + 2 * lam * (s + 2 * theta)) / (s + theta) ** 2
    q = k - ko
    gr = (s + 2 * theta) / (s + theta) ** 2
    kl = (lam**2 * (2 * theta * s + theta**2) + 2 * lam * theta**2 * s) / (s + theta) ** 2
    num = cbar * gr * kl
    out = np.empty(len(mus))
    for start in range(0, len(mus), 256):
        block = mus[start:start + 256, None]
        T = np.abs(num[None, :] / (1 + cbar * block * q[None, :]))
        out[start:start + 256] = T.max(axis=1)
    # Hurwitz test of the shifted mode (the grid alone cannot see an unstable mode)
    for idx, mu in enumerate(mus):
        Ahat = mode_matrices(mu, theta, lam, cbar)[0]
        if np.linalg.eigvals(Ahat).real.max() >= -alpha:
            out[idx] = np.inf
    return out


def _mode_lmi(mu, theta, lam, cbar, alpha, g2, X):
    """The mode LMI matrix (7 x 7 Hermitian) of condition 2 (numpy)."""
    Ahat, Bhat, Cr = mode_matrices(mu, theta, lam, cbar)
    top = X @ Ahat
    M = np.zeros((7, 7), dtype=complex)
    M[:6, :6] = top + top.conj().T + 2 * alpha * X + g2 * Cr.conj().T @ Cr
    M[:6, 6:] = X @ Bhat
    M[6:, :6] = (X @ Bhat).conj().T
    M[6, 6] = -1.0
    return M


_MODE_PROBLEM: dict[str, Any] = {}
#: Floor of ``X_k`` in the solver (``X_k ⪰ _MODE_X_FLOOR I``; the mode LMI's ``-1`` entry
#: fixes the scale, so this only keeps the solver away from singular X).  The verification
#: asks ``X_k ≻ 0`` with the margin of :func:`synth.certify.checks.positive_definite`.
_MODE_X_FLOOR = 1e-9


def _mode_problem():
    import cvxpy as cp

    if "p" in _MODE_PROBLEM:
        return _MODE_PROBLEM["p"]
    X = cp.Variable((6, 6), hermitian=True)
    A0 = cp.Parameter((6, 6), complex=True)
    Bh = cp.Parameter((6, 1), complex=True)
    Q = cp.Parameter((7, 7), hermitian=True)
    two_alpha = cp.Parameter(nonneg=True)
    top = X @ A0
    XB = X @ Bh
    M = cp.bmat([[top + top.H + two_alpha * X, XB], [XB.H, np.zeros((1, 1))]]) + Q
    cons = [X >> _MODE_X_FLOOR * np.eye(6), (M + M.H) / 2 << -MODE_MARGIN * np.eye(7)]
    prob = cp.Problem(cp.Minimize(0), cons)
    _MODE_PROBLEM["p"] = (prob, X, A0, Bh, Q, two_alpha)
    return _MODE_PROBLEM["p"]


@dataclass
class ModeCertificate:
    """A verified mode certificate (condition 2) for one eigenvalue ``mu``."""

    mu: complex
    X: np.ndarray = field(repr=False)
    margin: float = 0.0


def certify_mode(mu, theta, lam, cbar, alpha, g2):
    """Solve condition 2 for one mode; the Hermitian ``X`` or None."""
    prob, X, A0, Bh, Q, two_alpha = _mode_problem()
    Ahat, Bhat, Cr = mode_matrices(mu, theta, lam, cbar)
    Qv = np.zeros((7, 7), dtype=complex)
    Qv[:6, :6] = g2 * Cr.conj().T @ Cr
    Qv[6, 6] = -1.0
    A0.value, Bh.value, Q.value, two_alpha.value = Ahat, Bhat, (Qv + Qv.conj().T) / 2, 2 * alpha
    if not _solved(prob, X):
        return None
    return np.array(X.value)


def _mode_margin(mu, theta, lam, cbar, alpha, g2, X):
    """Absolute margin ``-λ_max`` of the mode LMI, or -inf when X is not positive definite
    (strictly, with the margin of :func:`synth.certify.checks.positive_definite`)."""
    X = (X + X.conj().T) / 2
    if not np.all(np.isfinite(X)) or not positive_definite("X", X).passed:
        return -np.inf
    M = _mode_lmi(mu, theta, lam, cbar, alpha, g2, X)
    return float(-np.linalg.eigvalsh((M + M.conj().T) / 2)[-1])


def _mode_scale(mu, theta, lam, cbar, alpha, g2, X):
    """``Σ_t Π ||factor||_F`` of the products :func:`_mode_lmi` assembles (the ``scale`` of
    :func:`synth.certify.checks.rounding_bound`)."""
    Ahat, Bhat, Cr = mode_matrices(mu, theta, lam, cbar)
    normX = float(np.linalg.norm(X))
    return (2 * normX * (float(np.linalg.norm(Ahat)) + alpha + float(np.linalg.norm(Bhat)))
            + g2 * float(np.linalg.norm(Cr)) ** 2 + 1.0)


def residual_bound(E_norm: float, theta: float, lam: float, cbar: float, X_norm: float
                   ) -> float:
    """Condition 3: a bound on what the residual ``E = V^{-1} H V - Λ`` adds to the summed
    mode inequalities, per unit of ``||(x, ŷ)||²``.

    With ``E`` the modal control becomes ``u = -c̄ ((Λ + E) ⊗ K)(e + φ) - c̄ ŷ``: the extra
    term ``δu`` has ``||δu|| <= c̄ ||K|| ||E|| ||e + φ|| <= √2 c̄ ||K|| ||E|| ||x||`` and enters
    ``ẋ`` through ``G = [B; -B]`` (``||G|| = √2``), so it adds at most
    ``2 max_k ||X_k|| · √2 · √2 c̄ ||K|| ||E||`` to ``Σ_k (V̇_k + 2αV_k)``; the output
    ``r = -B^T φ`` and the input ``ŷ`` do not involve ``E``.
    """
    K = math.hypot(lam**2, 2 * lam)
    return 4.0 * X_norm * cbar * K * E_norm


def _eigenbasis(H):
    """Eigenvalues (complex) and unit-column eigenvectors of H; orthonormal when H is
    symmetric (an undirected graph), through the symmetric solver."""
    if np.array_equal(H, H.T):
        mu, V = np.linalg.eigh(H)
        mu = mu.astype(complex)
    else:
        mu, V = np.linalg.eig(H)
    return mu, V / np.linalg.norm(V, axis=0)


def _modal(block):
    """Eigenvalues and column-normalised eigenvectors of the block's H, the weighted norms
    ``n_d = ||D^{1/2} V||``, ``n_c = ||V^{-1} C^{1/2}||``, ``κ = ||V|| ||V^{-1}||`` and ``||E||``
    (``inf`` when V is numerically singular)."""
    H = block.H
    mu, V = _eigenbasis(H)
    sv = np.linalg.svd(V, compute_uv=False)
    if sv[-1] <= 1e-14 * sv[0]:
        return mu, math.inf, math.inf, math.inf, math.inf
    Vinv = np.linalg.inv(V)
    E = Vinv @ H @ V - np.diag(mu)
    n_d = float(np.linalg.norm(np.sqrt(block.d)[:, None] * V, 2))
    n_c = float(np.linalg.norm(Vinv * np.sqrt(block.c)[None, :], 2))
    kappa = float(sv[0] / sv[-1])
    return mu, n_d, n_c, kappa, float(np.linalg.norm(E, 2))


_MODAL_CACHE: dict[str, Any] = {}


def _modal_cached(block):
    key = block.signature()
    if key not in _MODAL_CACHE:
        if len(_MODAL_CACHE) > 8:
            _MODAL_CACHE.clear()
        _MODAL_CACHE[key] = _modal(block)
    return _MODAL_CACHE[key]


_GAIN_CACHE: dict[tuple[Any, ...], float] = {}


def _worst_mode_gain(block, theta, lam, cbar, alpha):
    """``max_k`` of :func:`mode_gains` over the block's distinct modes (``inf`` when a mode is
    not Hurwitz at rate α), memoised: the τ_M searches ask it again at every step with the
    same α, and for 1000 modes it costs 1000 eigenvalue problems and a 3202-point grid each."""
    key = (block.signature(), theta, lam, cbar, alpha)
    if key not in _GAIN_CACHE:
        if len(_GAIN_CACHE) > 256:
            _GAIN_CACHE.clear()
        mu = _modal_cached(block)[0]
        keep, _ = _distinct_modes(mu)
        gains = mode_gains(mu[keep], theta, lam, cbar, alpha)
        _GAIN_CACHE[key] = float(np.max(gains)) if len(gains) else 0.0
    return _GAIN_CACHE[key]


def _distinct_modes(mu):
    """Indices of the modes to solve: one of each conjugate pair, exact duplicates once."""
    keep, seen = [], {}
    for k, m in enumerate(mu):
        if m.imag < 0:
            continue
        key = (float(m.real), float(m.imag))
        if key not in seen:
            seen[key] = k
            keep.append(k)
    return keep, seen


#: Blocks of at most this many followers take the dense form (:mod:`synth.certify.dense`: one LMI of
#: ``6n + L`` rows, no eigenvectors, so no κ).  Measured on the 10-follower random digraphs:
#: a 5-follower block (19 links) about 1 s per solve, an 8-follower one (27 links) about 6 s.
DENSE_NETWORK_LIMIT = 8


#: The forms of a block's certificate (``form=``): ``auto`` tries :func:`forms_for` in order;
#: ``cheap`` tries the same forms, the modal one (milliseconds) first: the tuner's order.
FORMS = ("auto", "cheap", "dense", "polynomial", "scout", "modal")
#: The structure of :func:`synth.certify.dense.solve_dense` behind each LMI form.
_STRUCTURE = {"dense": "full", "polynomial": "polynomial", "scout": "scout"}


def forms_for(block: BlockData, form: str = "auto") -> list[str]:
    """The forms ``certify_block`` tries, in order, decided from the block's size before
    anything is built.

    ``auto``: the dense form up to :data:`DENSE_NETWORK_LIMIT` followers (the tightest: a full
    ``P``), else the polynomial form (:mod:`synth.certify.polynomial`) while the network LMI
    has at most :data:`synth.certify.polynomial.POLYNOMIAL_ROWS_LIMIT` rows, then the modal
    form (any size; milliseconds per solve, but it pays κ) as the fallback when the first
    fails.  A symmetric H (an undirected graph: κ = 1, the modal form's only loss is its
    tie) takes the modal form first and the polynomial one as its fallback.  ``cheap``: the
    same forms with the modal one first (what :func:`synth.certify.tune.tune` asks of its
    candidates; the winner is certified again with ``auto``).  Any other ``form``: that one
    only.
    """
    from .polynomial import POLYNOMIAL_ROWS_LIMIT

    if form not in FORMS:
        raise InputError(f"unknown form {form!r} (valid: {', '.join(FORMS)})")
    if form == "cheap":  # the polynomial form as its faster scout (a subfamily: sound)
        return ["modal"] + [{"polynomial": "scout"}.get(f, f)
                            for f in forms_for(block, "auto") if f != "modal"]
    if form != "auto":
        return [form]
    n = block.H.shape[0]
    if n <= DENSE_NETWORK_LIMIT:
        return ["dense", "modal"]
    if 6 * n + block.links > POLYNOMIAL_ROWS_LIMIT:
        return ["modal"]
    if np.array_equal(block.H, block.H.T):
        return ["modal", "polynomial"]
    return ["polynomial", "modal"]


def _form(block, form):
    """The first form :func:`forms_for` gives."""
    return forms_for(block, form)[0]


def certify_block(block: BlockData, theta: float, lam: float, cbar: float, tau_M: float,
                  alpha: float = 0.0, link: LinkCertificate | None = None,
                  progress: Progress | None = None, form: str = "auto") -> BlockCertificate:
    """Certify one block with the spectral theorem; every condition re-verified in numpy.

    Parameters
    ----------
    block : BlockData
    link : LinkCertificate, optional
        A link certificate for the same ``(θ, λ, τ_M, α)`` (shared by all blocks); verified
        again here.
    form : {"auto", "modal", "dense"}
        Conditions 1–3 (modes), or the dense form of :mod:`synth.certify.dense` (one LMI over the
        network and the links, for blocks of at most :data:`DENSE_NETWORK_LIMIT` followers
        with ``auto``; ``link`` is then unused).
    """
    first, later = None, []
    for chosen in forms_for(block, form):
        cert = _certify_form(block, theta, lam, cbar, tau_M, alpha, link, progress, chosen)
        if cert.certified:
            return cert
        if first is None:
            first = cert
        else:  # a fallback that failed too: its reason joins the first form's
            later.append(f"{chosen} form: {cert.status.removeprefix('not certified: ')}")
    out = cast(BlockCertificate, first)
    if later:
        out.status = f"{out.status} (fallback {'; '.join(later)})"
    return out


def _certify_form(block, theta, lam, cbar, tau_M, alpha, link, progress, form):
    """:func:`certify_block` with one form."""
    if form in _STRUCTURE:
        return certify_block_dense(block, theta, lam, cbar, tau_M, alpha,
                                   structure=_STRUCTURE[form])
    _gains_check(theta, lam, cbar)
    start = time.perf_counter()
    link = link if link is not None else certify_link(theta, lam, tau_M, alpha)
    if link is None:
        return BlockCertificate(False, "not certified: no link certificate (the sampling "
                                "deviation of one observer link has no certified gain at this "
                                "tau_M and rate)", tau_M, alpha,
                                seconds=time.perf_counter() - start)
    mu, n_d, n_c, kappa, E_norm = _modal_cached(block)
    g2 = (link.gamma * n_d * n_c) ** 2
    out = BlockCertificate(False, "", tau_M, alpha, link, kappa=kappa, g2=g2)
    if not np.isfinite(g2):
        out.status = "not certified: H of the block is numerically defective (no eigenbasis)"
        return out
    keep, _ = _distinct_modes(mu)
    worst = _worst_mode_gain(block, theta, lam, cbar, alpha)
    if not np.isfinite(worst):
        out.status = "not certified: a consensus mode is not Hurwitz at this decay rate"
        return out
    if worst**2 * g2 >= 1:
        out.status = (f"not certified: the tie fails (estimated max_k |T_k| = {worst:.4g} >= "
                      f"1/g = {1 / math.sqrt(g2):.4g}, kappa = {kappa:.3g})")
        return out
    X = {}
    for n_done, k in enumerate(keep):
        sol = certify_mode(mu[k], theta, lam, cbar, alpha, g2)
        if sol is None:
            out.status = f"not certified: the LMI of mode mu = {mu[k]:.4g} has no solution"
            return out
        X[k] = sol
        if progress is not None and n_done % 50 == 49:
            progress.status(f"modes {n_done + 1}/{len(keep)}")
    out.modes = [(complex(mu[k]), X[k]) for k in keep]
    out.residual = E_norm
    ok, checks = verify_block(block, theta, lam, cbar, out)
    _finish(out, ok, checks)
    out.seconds = time.perf_counter() - start
    return out


def verify_block(block: BlockData, theta: float, lam: float, cbar: float,
                 cert: BlockCertificate) -> tuple[bool, dict[str, Any]]:
    """Re-check conditions 1–3 of a block certificate from its numbers alone.

    The modal data are recomputed from ``block.H`` (not taken from the certificate); each
    eigenvalue must carry a mode certificate (its own, or the conjugate of its conjugate's).
    Conditions and margins (:func:`synth.certify.checks.negative_definite`: relative to the matrix's
    norm, tolerance ``max(VERIFY_TOLERANCE, rounding bound)``):

    1. the link: ``P ≻ 0`` and the link LMI ``≺ 0`` (:func:`synth.certify.split.link_checks`;
       ``W_z >= 0``, ``γ > 0`` exactly);
    2. every mode: ``X_k ≻ 0`` strictly;
    3. the tie and the rounding of ``E``: ``(min_k m_k - residual_bound) / max(1, ||X||)``
       above the larger of ``VERIFY_TOLERANCE`` and the mode LMIs' rounding bound (7 rows)
       over the same scale, ``m_k = -λ_max`` of mode k's LMI.

    Returns
    -------
    ok : bool
    checks : dict
        ``link`` (margin of condition 1), ``modes`` (how many mode LMIs were checked),
        ``kappa``, ``residual`` (the bound of condition 3), ``margin`` (the smallest relative
        margin), ``failed`` (the first condition that failed, or None) and, when not
        verified, ``outcome`` (:class:`synth.certify.outcome.CertificateStatus`; absent: not
        certified).
    """
    if cert.form in ("dense", "polynomial"):
        return verify_dense(block, theta, lam, cbar, cert)
    checks: dict[str, Any] = {"failed": None}
    link = cert.link
    if link is None or (link.theta, link.lam, link.tau_M, link.alpha) != (
            theta, lam, cert.tau_M, cert.alpha):
        checks["failed"] = "the link certificate is for other gains or another tau_M/rate"
        return False, checks
    conditions = link_checks(link)  # condition 1: link P ≻ 0, link LMI ≺ 0
    ok, lmargin = verify_link(link)
    checks["link"] = lmargin
    if not ok:
        outcome, _, failed = checks_outcome(conditions)
        checks["failed"] = f"condition 1 (link LMI: {failed})"
        checks["outcome"] = outcome
        return False, checks
    checks["form"] = "modal"
    mu, n_d, n_c, kappa, E_norm = _modal(block)
    g2 = (link.gamma * n_d * n_c) ** 2
    checks["kappa"] = kappa
    if not np.isfinite(g2):
        checks["failed"] = "H has no eigenbasis"
        return False, checks
    margins, scales, X_norm, missing = _mode_checks(mu, cert, theta, lam, cbar, g2, conditions)
    if missing is not None:
        checks["failed"] = missing
        return False, checks
    checks["modes"] = len(margins)
    worst = min(margins) if margins else math.inf
    bound = residual_bound(E_norm, theta, lam, cbar, X_norm)
    checks["residual"] = bound
    checks["mode_margin"] = worst
    # conditions 2-3: min_k m_k > residual bound, strictly, relative to max(1, ||X||) (the
    # mode LMI's -1 entry and X set its size); the tolerance is the verification floor or the
    # rounding bound of the mode LMIs (7 rows), whichever is larger
    unit = max(1.0, X_norm)
    tie = (worst - bound) / unit if math.isfinite(worst) else -math.inf
    tolerance = max([VERIFY_TOLERANCE] + [rounding_bound(7, s) / unit for s in scales])
    conditions.append(Check("conditions 2-3 (mode margin above the rounding bound of E)", tie,
                            tolerance))
    outcome, _, failed = checks_outcome(conditions)
    if outcome is not CertificateStatus.CERTIFIED:
        checks["failed"] = (f"condition 2/3 (mode margin {worst:.3g} against the rounding "
                            f"bound {bound:.3g}: {failed})")
        checks["outcome"] = outcome
        return False, checks
    checks["margin"] = float(min(cast(float, lmargin), worst / unit))
    return True, checks


def _mode_checks(mu, cert, theta, lam, cbar, g2, conditions):
    """Condition 2 for every eigenvalue of ``mu``: its mode certificate (its own, or the conjugate
    of its conjugate's) must be a finite 6 x 6 matrix; ``X_k ≻ 0`` is appended to
    ``conditions``.  Returns ``(margins, scales, max ||X_k||, None)``, or a description of the
    first missing or malformed certificate as the fourth item."""
    table = {}
    for m, X in cert.modes:
        table[(float(m.real), float(m.imag))] = X
    margins, scales, X_norm = [], [], 0.0
    for m in mu:
        key = (float(m.real), float(m.imag))
        if key in table:
            X = table[key]
        elif (key[0], -key[1]) in table:
            X = table[(key[0], -key[1])].conj()
        else:
            return margins, scales, X_norm, f"no certificate for the mode mu = {m:.6g}"
        X = np.asarray(X)
        if X.shape != (6, 6) or not np.all(np.isfinite(X)):
            return margins, scales, X_norm, f"the certificate of the mode mu = {m:.6g} is malformed"
        conditions.append(positive_definite(f"X of the mode mu = {m:.6g} positive definite", X))
        margins.append(_mode_margin(m, theta, lam, cbar, cert.alpha, g2, X))
        scales.append(_mode_scale(m, theta, lam, cbar, cert.alpha, g2, X))
        X_norm = max(X_norm, float(np.linalg.norm(X, 2)))
    return margins, scales, X_norm, None


# ------------------------------------------------------------------- searches over τ_M and α
#: The estimates must pass with this much room before an LMI is attempted (the grid estimate
#: of the peak may be low by a little).
_ESTIMATE_ROOM = 0.98


def _estimate_ok(block, theta, lam, cbar, tau_M, alpha):
    """The tie evaluated with grid estimates (cheap): ``(ok, link certificate)``."""
    link = certify_link(theta, lam, tau_M, alpha)
    if link is None:
        return False, None
    mu, n_d, n_c, kappa, E_norm = _modal_cached(block)
    if not np.isfinite(n_d * n_c):
        return False, link
    worst = _worst_mode_gain(block, theta, lam, cbar, alpha)
    return bool(worst * link.gamma * n_d * n_c < _ESTIMATE_ROOM), link


def _certify_below(block, theta, lam, cbar, value, other, kind, progress):
    """Certify at ``value`` (τ_M or α) with the modal form, backing off by 2 % up to 10 times,
    then by halves up to 4 times, when the LMIs fail (the search chose ``value`` from grid
    estimates of the mode gains, which can be optimistic)."""
    factors = [0.98**k for k in range(10)] + [0.5**k for k in range(1, 5)]
    for factor in factors:
        v = value * factor
        tau, alpha = (v, other) if kind == "tau" else (other, v)
        cert = certify_block(block, theta, lam, cbar, tau, alpha, form="modal")
        if progress is not None:
            progress.update(1, status=f"{kind} = {v:.4g}: certify")
        if cert.certified:
            return v, cert
    return None, None


def block_max_tau(block: BlockData, theta: float, lam: float, cbar: float, alpha: float = 0.0,
                  rel_tol: float = 5e-3, progress: Progress | None = None, form: str = "auto",
                  start: float | None = None
                  ) -> tuple[float | None, BlockCertificate | None]:
    """The largest certified ``τ_M`` of a block (bisection on the cheap tie, then certified).

    ``start``: a ``τ_M`` at which the block is known to be certified; the search brackets
    from it and never answers less (the tie's grid estimate is not monotone in ``τ_M`` near
    the link LMI's numerical floor, and a bracket grown from ``10⁻³/θ`` could stop early).

    Returns ``(tau, BlockCertificate)`` or ``(None, None)``.
    """
    best: tuple[float | None, BlockCertificate | None] = (None, None)
    for chosen in forms_for(block, form):
        if chosen == "modal":
            found = _modal_max_tau(block, theta, lam, cbar, alpha, rel_tol, progress, start)
        else:
            found = dense_max_tau(block, theta, lam, cbar, alpha, progress=progress,
                                  structure=_STRUCTURE[chosen])
        found = _not_below(found, start, block, theta, lam, cbar, alpha, chosen)
        if found[0] is not None and (start is None or found[0] >= start):
            return found  # the first form that reaches the known certified τ_M
        if found[0] is not None and (best[0] is None or found[0] > best[0]):
            best = found
    return best


def _not_below(found, start, block, theta, lam, cbar, alpha, form):
    """``found = (tau, cert)``, or the certificate at ``start`` when that is larger."""
    tau = found[0]
    if start is None or (tau is not None and tau >= start):
        return found
    cert = certify_block(block, theta, lam, cbar, start, alpha, form=form)
    return (start, cert) if cert.certified else found


def _modal_max_tau(block, theta, lam, cbar, alpha, rel_tol, progress, start):
    """The modal form's search of :func:`block_max_tau`."""
    lo, hi = (0.0, 1e-3 / max(theta, 1e-12)) if start is None else (start, 2 * start)
    while _estimate_ok(block, theta, lam, cbar, hi, alpha)[0]:
        lo, hi = hi, hi * 2
        if hi > 1e3:
            break
    if lo == 0.0:
        hi_tau = hi
        for _ in range(20):  # shrink until something passes
            hi_tau /= 4
            if _estimate_ok(block, theta, lam, cbar, hi_tau, alpha)[0]:
                lo, hi = hi_tau, hi_tau * 4
                break
        else:
            return None, None
    lo = _bisect(lambda tau: _estimate_ok(block, theta, lam, cbar, tau, alpha)[0], lo, hi,
                 rel_tol, "tau_M", "s", progress)
    return _certify_below(block, theta, lam, cbar, lo, alpha, "tau", progress)


def block_decay_rate(block: BlockData, theta: float, lam: float, cbar: float, tau_M: float,
                     rel_tol: float = 2e-2, lower: float | None = None,
                     progress: Progress | None = None, form: str = "auto"
                     ) -> tuple[float | None, BlockCertificate | None]:
    """The largest certified decay rate of a block at ``τ_M``; ``(None, None)`` if not even
    α = 0 is certified."""
    best: tuple[float | None, BlockCertificate | None] = (None, None)
    for chosen in forms_for(block, form):
        if chosen == "modal":
            found = _modal_decay_rate(block, theta, lam, cbar, tau_M, rel_tol, lower, progress)
        else:
            found = dense_decay_rate(block, theta, lam, cbar, tau_M, rel_tol, lower, progress,
                                     structure=_STRUCTURE[chosen])
        if found[0] is not None and (lower is None or found[0] >= lower):
            return found  # the first form that reaches the rate asked about
        if found[0] is not None and (best[0] is None or found[0] > best[0]):
            best = found
    return best


def _modal_decay_rate(block, theta, lam, cbar, tau_M, rel_tol, lower, progress):
    """The modal form's search of :func:`block_decay_rate`."""
    if not _estimate_ok(block, theta, lam, cbar, tau_M, 0.0)[0]:
        return None, None
    lo = 0.0
    hi = float(lower) * 1.5 if lower else 1.0
    while _estimate_ok(block, theta, lam, cbar, tau_M, hi)[0]:
        lo, hi = hi, hi * 4
        if hi > 1e4:
            break
    lo = _bisect(lambda a: _estimate_ok(block, theta, lam, cbar, tau_M, a)[0], lo, hi,
                 rel_tol, "alpha", "1/s", progress)
    if lo == 0.0:
        cert = certify_block(block, theta, lam, cbar, tau_M, 0.0, form="modal")
        return (0.0, cert) if cert.certified else (None, None)
    return _certify_below(block, theta, lam, cbar, lo, tau_M, "alpha", progress)


# ------------------------------------------------------------------------- ultimate bound
def observer_l1_gains(theta: float, lam: float) -> tuple[float, float]:
    """``(β_K, β_B)``: the L1 norms of ``K e^{A_o t} B`` and ``B^T e^{A_o t} B``.

    ``(sI - A_o)^{-1} B = [1; s + 2θ]/(s + θ)²`` has the impulse response
    ``[t; 1 + θ t] e^{-θ t}``, non-negative, so the L1 norms are the integrals:
    ``β_B = ∫ (1 + θt) e^{-θt} dt = 2/θ`` and ``β_K = λ²/θ² + 2λ · 2/θ``.
    """
    return lam**2 / theta**2 + 4 * lam / theta, 2.0 / theta


def ultimate_bound(network: Network, theta: float, lam: float, cbar: float, tau_M: float,
                   delta0: float, progress: Progress | None = None
                   ) -> tuple[float | None, float | None]:
    """A certified bound on ``limsup Σ_i ||e_i(t)||`` for a leader input ``|u_0(t)| <= δ0``.

    The whole network is one block (the cascade is not used: its blocks' bounds would have to
    be chained).  With ``u_0`` the rewrite of the module docstring gains the leader's filter
    ``φ̇_0 = A_o φ_0 - B u_0`` (``ε_l = φ_0 + δ_l`` on the leader links), so
    ``ė_i`` gets ``-B u_0``, ``u_i`` gets ``c̄ b_i K φ_0`` and the leader links the input
    ``r_l = -B^T φ_0``; pointwise ``|K φ_0| <= β_K δ0`` and ``|B^T φ_0| <= β_B δ0``
    (:func:`observer_l1_gains`).  With a certificate at rate α, Young's inequality on the
    network's input terms (``2 Re x^* X g <= α x^* X x + g^* X g / α``) and the link
    inequalities (which hold for any input r) give ``V̇ + αV <= M δ0²`` with
    ``M = n_c^{-2} α^{-1} Σ_k ||X_k|| (|(V^{-1} 1)_k| + √2 c̄ β_K |(V^{-1} b)_k|)²
    + γ² β_B² Σ_i b_i``; so ``limsup V <= M δ0²/α`` and, from
    ``||e||² <= ||V||² n_c² V / min_k λ_min(X_k)``,
    ``limsup Σ_i ||e_i|| <= sqrt(N) ||V|| n_c sqrt(M / (α min_k λ_min(X_k))) δ0``.

    Returns
    -------
    bound : float or None
        None when no positive decay rate is certified for the whole network at ``τ_M``.
    rate : float or None
        The certified rate α used.
    """
    if not (np.isfinite(delta0) and delta0 >= 0):
        raise InputError(f"delta0 must be finite and >= 0, got {delta0!r}")
    block = block_data(network, range(network.N))
    rate, cert = block_decay_rate(block, theta, lam, cbar, tau_M, rel_tol=0.1,
                                  progress=progress, form="modal")  # the bound uses the modes
    if not rate or cert is None or not cert.certified:
        return None, None
    mu, V = _eigenbasis(block.H)
    Vinv = np.linalg.inv(V)
    n_c = float(np.linalg.norm(Vinv * np.sqrt(block.c)[None, :], 2))
    c1 = Vinv @ np.ones(network.N)
    cb = Vinv @ np.asarray(network.pinning, dtype=float)
    table = {(float(m.real), float(m.imag)): X for m, X in cert.modes}
    beta_K, beta_B = observer_l1_gains(theta, lam)
    total, lam_min = 0.0, math.inf
    for k, m in enumerate(mu):
        key = (float(m.real), float(m.imag))
        X = table[key] if key in table else table[(key[0], -key[1])].conj()
        X = (X + X.conj().T) / 2
        eig = np.linalg.eigvalsh(X)
        lam_min = min(lam_min, float(eig[0]))
        total += float(eig[-1]) * (abs(c1[k]) + math.sqrt(2) * cbar * beta_K * abs(cb[k])) ** 2
    alpha = cert.alpha
    gamma = cast(LinkCertificate, cert.link).gamma
    M = total / (n_c**2 * alpha) + gamma**2 * beta_B**2 * float(np.sum(network.pinning))
    bound = (math.sqrt(network.N) * float(np.linalg.norm(V, 2)) * n_c
             * math.sqrt(M / (alpha * lam_min)) * delta0)
    return bound, alpha
