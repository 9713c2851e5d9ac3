r"""Certificates for switching topologies (§2.5): one functional per mode, the jump bound μ at
a switching instant, and the certified average-dwell-time threshold.

The thesis's Theorem 29 asks, once corrected, for an average dwell time of about 10⁹ s on its own
example (``synth gains thesis-fig-2.16``).  This module certifies the same switched loop with
sampled-data LMIs, and every number it reports is re-verified in numpy.

The switched loop
-----------------
On ``[t_l, t_{l+1})`` the graph ``G_σ`` is active and the loop is the fixed-topology loop of
:func:`synth.certify.loop.consensus_loop` for ``G_σ`` (``m = 1``; every spatial component is a
copy): state ``ξ_p = (e, x̃_l for the links l of G_p)``, one clock per link, ``z_l`` the link's
sampling deviation (reset to 0 at its instants).  At a switching instant ``p -> q``
(:mod:`sim_validate.model`, Assumption 27):

* ``e`` is continuous;
* a link of both graphs keeps its observer error ``x̃_l``, its sampling sequence and ``z_l``;
* a new link ``(i, j)`` starts from ``x̂_ij = x̂_jj``, i.e. ``x̃_(i,j) = x̃_(j,j)`` (the sender's
  self-estimate error; the self-link ``(j, j)`` is a link of every graph with a spanning tree,
  since ``w_(j,j) = Σ_k a_jk + b_j > 0``), and ``x̃_(i,0) = 0`` for the leader; it samples at
  ``t_l``, so ``z_l(t_l) = 0``;
* links of ``G_p`` only are dropped.

So ``ξ_q(t_l) = J_pq ξ_p(t_l^-)`` with the 0/1 matrix :func:`jump_map`.

Theorem (switching certificate)
-------------------------------
Let ``α > 0``.  Suppose that for every mode ``p`` a matrix ``P_p ≻ 0`` and weights ``W_{p,l}
>= 0`` satisfy the wirtinger LMI of :mod:`synth.certify` at ``(τ_M, α)``
(:func:`synth.certify.lkf_matrix` ``≺ 0``), and let

.. math::

    μ_{pq} = \max\Big(λ_{\max}\big(P_p^{-1/2} J_{pq}^T P_q J_{pq} P_p^{-1/2}\big),
             \max_{l ∈ G_p ∩ G_q} W_{q,l} / W_{p,l}\Big), \qquad μ = \max_{p ≠ q} μ_{pq}.

Then for every switching signal and every sampling of the links with intervals at most
``τ_M`` (a new link's first interval starting at its activation), the functional
``V(t) = ξ_σ^T P_σ ξ_σ + Σ_{l ∈ G_σ} W_{σ,l} U_l(t)`` satisfies
``V(t) <= (Π_k μ_{σ_{k-1} σ_k}) e^{-2αt} V(0)`` (the product over the switchings in
``(0, t]``).  With an average dwell time ``τ_a`` (Definition 26: ``N_σ(s, t) <= N_0 + (t -
s)/τ_a``),

.. math::

    \|ξ(t)\| <= \sqrt{κ μ^{N_0}}\, e^{-(α - \ln μ / (2τ_a)) t} \|ξ(0)\|, \qquad
    κ = \max_p λ_{\max}(P_p) / \min_p λ_{\min}(P_p),

exponential for every ``τ_a > τ_a^* = \ln μ / (2α)``.  A dwell time ``τ_d > τ_a^*`` is the
case ``N_0 = 1``, so ``τ_d^* = τ_a^*``: with one rate ``α`` for every mode, nothing is gained
from the stronger hypothesis.  ``μ <= 1`` is a *common* functional: every switching signal.

*Proof.* ``U_l = ∫_{t - s_l}^t e^{2α(σ - t)} (τ_M² ż_l² - e^{-2ατ_M} (π²/4) z_l²) dσ``
(``s_l`` the time since link l's last instant) is the Wirtinger term of :mod:`synth.certify`:
it depends only on link ``l``'s own ``z_l`` since its last instant, is non-negative and
vanishes at the link's instants.  Between switchings the mode's LMI gives ``V̇ + 2αV <= 0`` and
the resets only lower ``V``.  At a switching ``p -> q``: the quadratic part is
``ξ_q^T P_q ξ_q = ξ_p^T J_{pq}^T P_q J_{pq} ξ_p <= μ_{pq} ξ_p^T P_p ξ_p``; a persisting link
keeps ``U_l`` (same ``z_l`` history, same functional) and its weight grows at most by
``μ_{pq}``; a new link has ``U_l = 0`` (``z_l(t_l) = 0``, empty integral); a dropped link's
``U_l >= 0`` leaves the sum.  So ``V(t_l) <= μ_{pq} V(t_l^-)``.  At ``t = 0`` every link
samples, so ``V(0) = ξ(0)^T P ξ(0)``; the bound follows with ``V >= λ_{\min} \|ξ\|²``. ∎

How the certificate is found
----------------------------
``μ`` depends on how alike the modes' functionals are, so the modes are solved *together*: one
problem with every mode's LMI and the jump conditions ``J_{pq}^T P_q J_{pq} ⪯ μ P_p``,
``W_{q,l} <= μ W_{p,l}`` (quasi-convex: a bisection on ``ln μ`` at fixed ``α``,
:func:`min_jump`).  ``μ`` grows with ``α``, and ``τ_a^*(α) = \ln μ(α) / (2α)`` trades them off;
:func:`certify_switching` searches ``α`` by golden sections between 0 and the largest ``α`` the
modes certify together (itself bounded by the continuous-time abscissa of every mode).  Every
candidate is re-verified (:func:`verify_switching`) and the reported ``μ``, ``τ_a^*`` and
decay rate are computed from the verified matrices, not taken from the solver.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .certify import (
    EPS,
    CertificateStatus,
    Check,
    lkf_matrix,
    lkf_scale,
    negative_definite,
    verdict,
)
from .certify.loop import consensus_loop, link_weights
from .exceptions import InputError

if TYPE_CHECKING:
    from .certify.loop import SampledDataSystem
    from .graph import Network
    from .progress import Progress

__all__ = ["SwitchingSet", "SwitchingCertificate", "switching_set", "jump_map",
           "verify_switching", "min_jump", "certify_switching", "MODE_ROW_LIMIT"]

#: Rows of one mode's LMI (``2N + 3L``) above which the joint problem is refused.  Measured: the
#: three 32-row modes of thesis-fig-2.16 give a joint problem of 924 unknowns that Clarabel
#: solves in about 7 s; the cost grows like the cube of the rows.
MODE_ROW_LIMIT = 120
#: Strictness imposed on every mode LMI in the solver, relative to the mean eigenvalue of the
#: mode's ``P``: ``Φ_p ⪯ -LMI_STRICTNESS · t I`` with ``tr P_p <= n t`` (a relative margin of
#: about ``1e-5 / (n ||𝒜||)`` in the verification, far above its 1e-9).
LMI_STRICTNESS = 1e-5
#: Largest ``μ`` the search considers (``ln μ`` up to 13.8).
MU_MAX = 1e6
#: Relative inflation of every verified ``μ_pq``: the eigenvalues of the congruence
#: ``P_p^{-1/2} (J^T P_q J) P_p^{-1/2}`` carry a relative rounding error below
#: ``n ε cond(P_p)`` (< 24 · 2.2e-16 · 1e7 < 1e-7 for the conditions accepted below).
MU_ROUNDING = 1e-7
#: Condition number of a ``P_p`` above which the verification refuses the certificate.
CONDITION_LIMIT = 1e7


@dataclass
class SwitchingSet:
    """The modes of a switching set: graphs, gains, each mode's loop and links."""

    networks: list[Network]
    theta: float
    lam: float
    cbar: float
    systems: list[SampledDataSystem] = field(repr=False)
    links: list[list[tuple[int, int]]] = field(repr=False)
    _jumps: dict[tuple[int, int], NDArray[np.float64]] = field(default_factory=dict, repr=False)

    @property
    def N(self) -> int:
        """The number of followers (the same in every mode)."""
        return self.networks[0].N

    @property
    def names(self) -> list[str]:
        """The graphs' names, by mode."""
        return [net.name for net in self.networks]

    def pairs(self) -> list[tuple[int, int]]:
        """Every ordered pair of distinct modes ``(p, q)`` (a switching ``p -> q``)."""
        M = len(self.networks)
        return [(p, q) for p in range(M) for q in range(M) if p != q]

    def jump(self, p: int, q: int) -> NDArray[np.float64]:
        """``J_pq`` (:func:`jump_map`), built once per pair: every verification uses it."""
        if (p, q) not in self._jumps:
            self._jumps[(p, q)] = jump_map(self.links[p], self.links[q], self.N)
        return self._jumps[(p, q)]


def switching_set(networks: Iterable[Network], theta: float, lam: float,
                  cbar: float) -> SwitchingSet:
    """Check a switching set and build every mode's loop (structure ``"full"``).

    Raises
    ------
    InputError
        Fewer than two graphs, graphs with different follower counts, a graph without a
        spanning tree rooted at the leader (Assumption 19), non-positive gains, or a mode too
        large for the joint problem (:data:`MODE_ROW_LIMIT`); the message names the graph.
    """
    networks = list(networks)
    if len(networks) < 2:
        raise InputError(f"a switching set needs at least two graphs, got {len(networks)}")
    N = networks[0].N
    for net in networks[1:]:
        if net.N != N:
            raise InputError(f"{net.name}: {net.N} followers, but {networks[0].name} has {N} "
                             "(every graph of a switching set has the same followers)")
    for net in networks:
        if not net.has_spanning_tree():
            raise InputError(f"{net.name}: no directed spanning tree rooted at the leader "
                             "(Assumption 19): this mode cannot be certified")
    systems = [consensus_loop(net, theta, lam, cbar, structure="full") for net in networks]
    for net, s in zip(networks, systems):
        rows = s.n + s.p
        if rows > MODE_ROW_LIMIT:
            raise InputError(f"{net.name}: its loop has {rows} LMI rows (2N + 3L), above the "
                             f"{MODE_ROW_LIMIT} the joint switching problem accepts")
    links = [sorted(link_weights(net)) for net in networks]
    return SwitchingSet(networks, float(theta), float(lam), float(cbar), systems, links)


def jump_map(links_p: Sequence[tuple[int, int]], links_q: Sequence[tuple[int, int]],
             N: int) -> NDArray[np.float64]:
    """``J_pq``: the state of mode ``q`` right after a switching from mode ``p`` (Assumption 27).

    ``ξ = (e_1, ..., e_N, x̃_l for l in links)`` (2 states each, the order of
    :func:`synth.certify.loop.consensus_loop`).  ``e`` and the links of both modes are kept; a new
    follower link ``(i, j)`` gets ``x̃_(j,j)``, a new leader link ``(i, 0)`` gets 0.
    """
    index_p = {link: k for k, link in enumerate(links_p)}
    J = np.zeros((2 * N + 2 * len(links_q), 2 * N + 2 * len(links_p)))
    J[:2 * N, :2 * N] = np.eye(2 * N)
    for kq, (i, j) in enumerate(links_q):
        if (i, j) in index_p:
            source = index_p[(i, j)]
        elif j == 0:
            continue
        else:
            if (j, j) not in index_p:
                raise InputError(f"link ({i}, {j}) becomes active but follower {j} has no "
                                 "self-estimate in the previous graph")
            source = index_p[(j, j)]
        row, col = 2 * N + 2 * kq, 2 * N + 2 * source
        J[row:row + 2, col:col + 2] = np.eye(2)
    return J


# ----------------------------------------------------------------------------- verification
@dataclass
class _Verified:
    ok: bool
    reason: str
    mu: float = math.inf
    mu_pairs: dict[tuple[int, int], float] = field(default_factory=dict)
    margins: list[float] = field(default_factory=list)
    kappa: float = math.inf
    outcome: CertificateStatus = CertificateStatus.NOT_CERTIFIED


def _refused(outcome: CertificateStatus, reason: str, **more: Any) -> _Verified:
    return _Verified(False, reason, outcome=outcome, **more)


def verify_switching(sset: SwitchingSet, P: Sequence[ArrayLike], W: Sequence[ArrayLike],
                     tau_M: float, alpha: float, mu: float | None = None) -> _Verified:
    """Re-verify a switching certificate in numpy, from the definitions.

    Conditions (the theorem of the module docstring), each strict with a stated margin:

    * ``P_p ≻ 0`` with condition number below :data:`CONDITION_LIMIT` (the margin that keeps
      the rounding of every ``μ_pq`` below :data:`MU_ROUNDING`);
    * every mode LMI ``≺ 0`` (:func:`synth.certify.lkf_matrix`), with the margin of
      :func:`synth.certify.negative_definite`; ``W_{p,l} >= 0`` exactly (scalars);
    * the jump bound: ``μ_pq`` is computed from the matrices and inflated by
      :data:`MU_ROUNDING`, so ``J_pq^T P_q J_pq ⪯ μ_pq P_p`` and ``W_{q,l} <= μ_pq W_{p,l}``
      hold in exact arithmetic; with ``mu`` (a claimed bound, e.g. the one a certificate
      reports) each pair must also satisfy ``λ̃_pq (1 + m) <= mu`` with a margin ``m`` above
      the rounding bound ``n ε cond(P_p)`` of ``λ̃_pq`` (the computed generalised eigenvalue or
      weight ratio).

    Parameters
    ----------
    sset : SwitchingSet
    P : list of ndarray
        ``P_p`` per mode.
    W : list of ndarray
        Wirtinger weights per mode (one per link, in the order of ``sset.links[p]``).
    tau_M, alpha : float
    mu : float, optional
        A claimed jump bound to check.

    Returns
    -------
    _Verified
        ``ok``; ``outcome`` (:class:`synth.certify.CertificateStatus`); ``mu`` and ``mu_pairs``
        (``{(p, q): μ_pq}``) computed from the matrices and inflated by :data:`MU_ROUNDING`;
        each mode's relative LMI margin; ``kappa``.
    """
    if len(P) != len(sset.systems) or len(W) != len(sset.systems):
        return _refused(CertificateStatus.NOT_CERTIFIED, "one P and one W per mode are needed")
    bounds = _ModeBounds()
    for p in range(len(sset.systems)):
        failure = _verify_mode(sset, p, P[p], W[p], tau_M, alpha, bounds)
        if failure is not None:
            return failure
    pairs, checks = _jump_bounds(sset, P, W, mu, bounds.conditions)
    worst = max(pairs.values())
    if not math.isfinite(worst):
        return _refused(CertificateStatus.NOT_CERTIFIED, "a persisting link has weight 0 before "
                        "a switching and > 0 after it", mu=worst, mu_pairs=pairs,
                        margins=bounds.margins)
    if checks:
        out = verdict(checks)
        if not out.ok:
            return _refused(out.outcome, out.detail, mu=worst, mu_pairs=pairs,
                            margins=bounds.margins)
    return _Verified(True, "verified", worst, pairs, bounds.margins, bounds.hi / bounds.lo,
                     CertificateStatus.CERTIFIED)


@dataclass
class _ModeBounds:
    """What the per-mode checks of :func:`verify_switching` gather: each mode's relative LMI
    margin, the extreme eigenvalues of every ``P_p`` and each ``P_p``'s condition number."""

    margins: list[float] = field(default_factory=list)
    lo: float = math.inf
    hi: float = 0.0
    conditions: dict[int, float] = field(default_factory=dict)


def _verify_mode(sset: SwitchingSet, p: int, P: ArrayLike, W: ArrayLike, tau_M: float,
                 alpha: float, bounds: _ModeBounds) -> _Verified | None:
    """Mode ``p``'s conditions (shapes, finite values, ``W >= 0``, ``P ≻ 0`` well conditioned,
    the mode LMI ``≺ 0``): the refusal, or None (``bounds`` updated)."""
    s, name = sset.systems[p], sset.names[p]
    refused = CertificateStatus.NOT_CERTIFIED
    Pp = np.asarray(P, dtype=float)
    Wp = np.asarray(W, dtype=float)
    if Pp.shape != (s.n, s.n) or Wp.shape != (s.p,):
        return _refused(refused, f"{name}: matrices of the wrong shape")
    if not (np.all(np.isfinite(Pp)) and np.all(np.isfinite(Wp))):
        return _refused(refused, f"{name}: non-finite values")
    if np.any(Wp < 0):
        return _refused(refused, f"{name}: a negative Wirtinger weight")
    Pp = (Pp + Pp.T) / 2
    eig = np.linalg.eigvalsh(Pp)
    if eig[0] <= 0 or eig[-1] / eig[0] > CONDITION_LIMIT:
        return _refused(refused, f"{name}: P is not positive definite with condition "
                                 f"below {CONDITION_LIMIT:g}")
    bounds.conditions[p] = eig[-1] / eig[0]
    bounds.lo, bounds.hi = min(bounds.lo, eig[0]), max(bounds.hi, eig[-1])
    Wl = [np.array([[w]]) for w in Wp]
    Phi = lkf_matrix(s, Pp, Wl, tau_M, alpha, "wirtinger")
    check = negative_definite(f"{name}: the mode LMI", Phi,
                              lkf_scale(s, Pp, Wl, tau_M, alpha, "wirtinger"))
    bounds.margins.append(float(check.margin))
    if not check.passed:
        out = verdict([check])
        return _refused(out.outcome, out.detail, margins=bounds.margins)
    return None


def _jump_bounds(sset: SwitchingSet, P: Sequence[ArrayLike], W: Sequence[ArrayLike],
                 mu: float | None, conditions: Mapping[int, float]
                 ) -> tuple[dict[tuple[int, int], float], list[Check]]:
    """``{(p, q): μ_pq}`` inflated by :data:`MU_ROUNDING`, and with a claimed ``mu`` the check
    ``λ̃_pq (1 + m) <= mu`` of every pair."""
    pairs: dict[tuple[int, int], float] = {}
    checks: list[Check] = []
    for p, q in sset.pairs():
        value = _jump_value(sset, P, W, p, q)
        pairs[(p, q)] = value * (1 + MU_ROUNDING)
        if mu is not None:
            # λ̃ (1 + m) <= mu with m above the rounding of λ̃ (n ε cond(P_p); 4ε for a ratio)
            tolerance = max(len(np.asarray(P[p])) * EPS * conditions[p], 4 * EPS)
            margin = mu / value - 1 if value > 0 else math.inf
            checks.append(Check(f"jump {sset.names[p]} -> {sset.names[q]} (mu = {mu:.6g})",
                                margin, tolerance))
    return pairs, checks


def _jump_value(sset: SwitchingSet, P: Sequence[ArrayLike], W: Sequence[ArrayLike], p: int,
                q: int) -> float:
    """``λ̃_pq``: the largest of ``λ_max(P_p^{-1/2} J^T P_q J P_p^{-1/2})`` and the weight ratios
    ``W_{q,l} / W_{p,l}`` of the persisting links (computed, before the inflation)."""
    Pp = (np.asarray(P[p], float) + np.asarray(P[p], float).T) / 2
    Pq = (np.asarray(P[q], float) + np.asarray(P[q], float).T) / 2
    J = sset.jump(p, q)
    Lc = np.linalg.cholesky(Pp)
    X = np.linalg.solve(Lc, np.linalg.solve(Lc, J.T @ Pq @ J).T)
    value = float(np.linalg.eigvalsh((X + X.T) / 2)[-1])
    Wp, Wq = np.asarray(W[p], float), np.asarray(W[q], float)
    index_p = {link: k for k, link in enumerate(sset.links[p])}
    for kq, link in enumerate(sset.links[q]):
        if link in index_p:
            wq, wp = float(Wq[kq]), float(Wp[index_p[link]])
            if wq > 0:
                value = max(value, wq / wp if wp > 0 else math.inf)
    return value


# ----------------------------------------------------------------------------- the solver
def _joint_problem(sset: SwitchingSet, tau_M: float) -> dict[str, Any]:
    """The joint problem of every mode at fixed ``τ_M``; ``2α``, ``pen = (π²/4) e^{-2ατ_M}`` and
    ``μ`` are cvxpy parameters (DPP), so it is compiled once."""
    import cvxpy as cp

    two_alpha = cp.Parameter(nonneg=True)
    pen = cp.Parameter(nonneg=True)
    mu = cp.Parameter(nonneg=True)
    Ps, Ws, cons = [], [], []
    scale = cp.Variable(nonneg=True)
    for index, s in enumerate(sset.systems):
        n, p = s.n, s.p
        P = cp.Variable((n, n), symmetric=True)
        W = cp.Variable(p, nonneg=True)
        Mx = np.hstack([s.A, s.G])
        Mz = np.hstack([s.E, s.F])
        Jx = np.eye(n + p)[:n]
        Jz = np.eye(n + p)[n:]
        X = Jx.T @ P @ Mx
        Phi = (X + X.T + two_alpha * (Jx.T @ P @ Jx) + tau_M**2 * (Mz.T @ cp.diag(W) @ Mz)
               - pen * (Jz.T @ cp.diag(W) @ Jz))
        # strict with a margin proportional to the size of P (tr P <= n t bounds λ_max(P));
        # P ≻ 0 in every mode follows from the LMI, A + αI being Hurwitz (α below the cap);
        # the first mode's P ⪰ I fixes the scale of the homogeneous problem
        cons += [(Phi + Phi.T) / 2 << -LMI_STRICTNESS * scale * np.eye(n + p),
                 cp.trace(P) <= n * scale]
        if index == 0:
            cons.append(P >> np.eye(n))
        Ps.append(P)
        Ws.append(W)
    for p, q in sset.pairs():
        J = sset.jump(p, q)
        M = J.T @ Ps[q] @ J
        cons.append((M + M.T) / 2 << mu * Ps[p])
        index_p = {link: k for k, link in enumerate(sset.links[p])}
        for kq, link in enumerate(sset.links[q]):
            if link in index_p:
                cons.append(Ws[q][kq] <= mu * Ws[p][index_p[link]])
    problem = cp.Problem(cp.Minimize(0), cons)
    return {"problem": problem, "two_alpha": two_alpha, "pen": pen, "mu": mu, "P": Ps, "W": Ws,
            "tau_M": tau_M}


@dataclass
class _Point:
    """One verified candidate: ``α``, the verified ``μ`` and the matrices."""

    alpha: float
    mu: float
    verified: _Verified = field(repr=False)
    P: list[NDArray[np.float64]] = field(repr=False)
    W: list[NDArray[np.float64]] = field(repr=False)

    @property
    def threshold(self) -> float:
        return max(math.log(self.mu), 0.0) / (2 * self.alpha)


def _try(built: dict[str, Any], sset: SwitchingSet, alpha: float, mu: float,
         counter: dict[str, Any]) -> _Point | None:
    """Solve at ``(α, μ)``; the verified point, or None (recorded in ``counter["records"]``
    as ``(α, ln μ, feasible)``, with the verified ``μ`` when feasible)."""
    built["two_alpha"].value = 2 * alpha
    built["pen"].value = (math.pi**2 / 4) * math.exp(-2 * alpha * built["tau_M"])
    built["mu"].value = mu
    point = _solve_and_verify(built, sset, alpha, counter)
    counter.setdefault("records", []).append(
        (alpha, math.log(mu) if point is None else math.log(max(point.mu, 1.0)),
         point is not None))
    return point


def _solve_and_verify(built: dict[str, Any], sset: SwitchingSet, alpha: float,
                      counter: dict[str, Any]) -> _Point | None:
    import cvxpy as cp

    from .certify.split import _solve_fresh

    counter["solves"] += 1
    t0 = time.perf_counter()
    try:
        _solve_fresh(built["problem"])
    except cp.error.SolverError:
        return None
    finally:
        counter["seconds"] += time.perf_counter() - t0
        if counter.get("progress") is not None:
            counter["progress"].update(1, status=f"alpha {alpha:.4g}, mu {built['mu'].value:.4g}")
    if built["problem"].status != "optimal" or built["P"][0].value is None:
        return None
    P = [np.array(v.value, dtype=float) for v in built["P"]]
    W = [np.maximum(np.array(v.value, dtype=float), 0.0) for v in built["W"]]
    check = verify_switching(sset, P, W, built["tau_M"], alpha)
    if not check.ok:
        return None
    return _Point(alpha, check.mu, check, P, W)


def min_jump(sset: SwitchingSet, tau_M: float, alpha: float, rel_tol: float = 0.03,
             built: dict[str, Any] | None = None,
             counter: dict[str, Any] | None = None) -> _Point | None:
    """The smallest verified ``μ`` at decay rate ``α``: a bisection on ``ln μ``.

    Returns the best verified :class:`_Point` (its ``μ`` recomputed from the matrices, which is
    often below the bisection's value), or None if the modes are not certified together at
    ``α`` even with ``μ =`` :data:`MU_MAX`.  ``counter["records"]`` (kept across calls) narrows
    the bracket: the smallest ``μ`` grows with ``α`` (a solution at ``α`` also solves every
    smaller rate: ``2αP`` shrinks and the penalty ``(π²/4) e^{-2ατ_M}`` grows), so a verified
    point at a larger rate bounds it above and an infeasible ``μ`` at a smaller rate below.
    """
    built = built if built is not None else _joint_problem(sset, tau_M)
    counter = counter if counter is not None else {"solves": 0, "seconds": 0.0}
    records = counter.setdefault("records", [])
    lo = max([m for a, m, ok in records if not ok and a <= alpha], default=-1.0)
    hi_known = [m for a, m, ok in records if ok and a >= alpha]
    hi = min(hi_known, default=math.log(MU_MAX))

    def attempt(log_mu: float) -> _Point | None:
        return _try(built, sset, alpha, math.exp(log_mu), counter)

    best = attempt(hi)
    if best is None:
        return None
    hi = min(hi, math.log(max(best.mu, 1.0)))
    if lo < 0.0:  # μ = 1 (a common functional) not yet ruled out at this rate
        common = attempt(0.0)
        if common is not None:
            return common
        lo = 0.0
    while hi - lo > max(rel_tol * hi, 1e-3):
        mid = (lo + hi) / 2
        point = attempt(mid)
        if point is None:
            lo = mid
        else:
            best = point if point.mu < best.mu else best
            hi = min(mid, math.log(max(point.mu, 1.0)))
    return best


# ----------------------------------------------------------------------------- the result
@dataclass
class SwitchingCertificate:
    """The outcome of :func:`certify_switching`.

    Attributes
    ----------
    certified : bool
        True when the modes share a verified certificate at some ``α > 0``.
    status : str
        The report text, starting with ``outcome``'s value.
    outcome : synth.certify.CertificateStatus
    names : list of str
        The graphs (modes).
    gains : dict
    tau_M : float
    alpha : float or None
        The rate of every mode between switchings (``V̇ + 2αV <= 0``).
    mu : float or None
        The verified jump bound, max over the ordered pairs of modes.
    mu_pairs : dict
        ``{"g1 -> g2": μ_pq}``.
    adt_threshold : float or None
        ``τ_a^* = ln μ / (2α)`` (0 for a common functional); :attr:`dwell_threshold` is the
        same number.
    common : bool
        ``μ <= 1``: one functional for every switching signal.  A ``μ`` within the rounding
        allowance of 1 (every ``μ_pq`` is inflated by :data:`MU_ROUNDING`; e.g. two graphs with
        the same links) is reported with ``common`` False and a tiny threshold
        (:attr:`common_up_to_rounding`).
    kappa : float or None
        ``max λ_max(P_p) / min λ_min(P_p)``: the transient factor of the state bound.
    per_mode : list of dict
        Each mode's graph, LMI rows and verified relative margin.
    average_dwell, decay_rate : float or None
        The ``τ_a`` asked for and the certified state decay rate ``α - ln μ / (2τ_a)`` there (the
        best over the searched ``α``; None when ``τ_a`` is not above its threshold).
    decay_alpha, decay_mu : float or None
        The certificate that gives ``decay_rate``.
    P, W : list of ndarray
        The verified matrices of each mode (``W``: one weight per link of ``sset.links[p]``).
    jumps : dict
        ``{(p, q): μ_pq}`` by mode index.
    evaluated : list of (float, float)
        The ``(α, μ)`` of every verified candidate of the search.
    solves : int
    solve_seconds : float
    """

    certified: bool
    status: str
    names: list[str]
    gains: dict[str, float]
    tau_M: float
    outcome: CertificateStatus | None = None
    alpha: float | None = None
    mu: float | None = None
    mu_pairs: dict[str, float] = field(default_factory=dict)
    adt_threshold: float | None = None
    common: bool = False
    kappa: float | None = None
    per_mode: list[dict[str, Any]] = field(default_factory=list)
    average_dwell: float | None = None
    decay_rate: float | None = None
    decay_alpha: float | None = None
    decay_mu: float | None = None
    evaluated: list[tuple[float, float]] = field(default_factory=list)
    solves: int = 0
    solve_seconds: float = 0.0
    P: list[NDArray[np.float64]] = field(default_factory=list, repr=False)
    W: list[NDArray[np.float64]] = field(default_factory=list, repr=False)
    jumps: dict[tuple[int, int], float] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.outcome is None:
            self.outcome = (CertificateStatus.CERTIFIED if self.certified
                            else CertificateStatus.NOT_CERTIFIED)

    @property
    def dwell_threshold(self) -> float | None:
        """``τ_d^* = τ_a^*``: one rate for every mode (module docstring)."""
        return self.adt_threshold

    @property
    def common_up_to_rounding(self) -> bool:
        """``μ`` above 1 by no more than the verification's rounding allowance (e.g. two graphs
        with the same links): a functional that is common in exact arithmetic."""
        return self.mu is not None and 1.0 < self.mu <= (1 + MU_ROUNDING) ** 2

    def rate_at(self, tau_a: float) -> float | None:
        """The certified state decay rate ``α - ln μ / (2τ_a)`` of this certificate (None
        below the threshold)."""
        if not self.certified or self.adt_threshold is None or tau_a <= self.adt_threshold:
            return None
        assert self.alpha is not None and self.mu is not None   # set when certified
        return self.alpha - max(math.log(self.mu), 0.0) / (2 * tau_a)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (without the matrices)."""
        return {"certified": self.certified, "status": self.status, "graphs": self.names,
                "gains": self.gains, "tau_M": self.tau_M, "alpha": self.alpha, "mu": self.mu,
                "mu_pairs": self.mu_pairs, "adt_threshold": self.adt_threshold,
                "dwell_threshold": self.dwell_threshold, "common": self.common,
                "kappa": self.kappa, "per_mode": self.per_mode,
                "average_dwell": self.average_dwell, "decay_rate": self.decay_rate,
                "decay_alpha": self.decay_alpha, "decay_mu": self.decay_mu,
                "evaluated": [list(e) for e in self.evaluated], "solves": self.solves,
                "solve_seconds": self.solve_seconds,
                "checked": ["every mode LMI (numpy, lkf_matrix)", "P_p positive definite",
                            "mu_pq from the verified matrices"] if self.certified else []}


def _alpha_cap(sset: SwitchingSet) -> float:
    """No certificate has ``α`` at or above ``-max_p`` (continuous-time abscissa of mode p):
    the loop under continuous measurement is the limit ``τ_M -> 0``."""
    worst = -math.inf
    for s in sset.systems:
        worst = max(worst, float(np.linalg.eigvals(s.A).real.max()))
    return -worst


def certify_switching(networks: Sequence[Network] | SwitchingSet, theta: float, lam: float,
                      cbar: float, tau_M: float, alpha: float | None = None,
                      average_dwell: float | None = None, rel_tol: float = 0.04,
                      evaluations: int = 4,
                      progress: Progress | None = None) -> SwitchingCertificate:
    """Certify the switched loop: per-mode functionals, the jump bound and ``τ_a^*``.

    Parameters
    ----------
    networks : sequence of Network
        The graphs of the switching set (same followers, each with a spanning tree).
    theta, lam, cbar : float
        Gains (one set for every mode, as in Theorem 29).
    tau_M : float
        Largest sampling interval of every link.
    alpha : float, optional
        Certify at this rate only (a bisection on ``μ``); default: search ``α`` for the
        smallest ``τ_a^*`` (and, with ``average_dwell``, also for the best decay rate there).
    average_dwell : float, optional
        An average dwell time ``τ_a`` for which to report the certified decay rate.
    rel_tol : float
        Relative tolerance on ``ln μ`` of each bisection.
    evaluations : int
        Number of ``α`` values of the golden-section search (after the bracket is found).
    progress : synth.progress.Progress, optional

    Returns
    -------
    SwitchingCertificate
    """
    if not (np.isfinite(tau_M) and tau_M > 0):
        raise InputError(f"tau_M must be finite and > 0, got {tau_M!r}")
    if alpha is not None and not (np.isfinite(alpha) and alpha > 0):
        raise InputError(f"the decay rate must be finite and > 0, got {alpha!r}")
    if average_dwell is not None and not (np.isfinite(average_dwell) and average_dwell > 0):
        raise InputError(f"the average dwell time must be finite and > 0, got {average_dwell!r}")
    sset = networks if isinstance(networks, SwitchingSet) else switching_set(
        networks, theta, lam, cbar)
    gains = {"theta": sset.theta, "lambda": sset.lam, "cbar": sset.cbar}
    base: dict[str, Any] = dict(names=sset.names, gains=gains, tau_M=float(tau_M),
                                average_dwell=average_dwell)
    counter = {"solves": 0, "seconds": 0.0, "progress": progress}
    cap = _alpha_cap(sset)
    if cap <= 0:
        worst = max(range(len(sset.systems)),
                    key=lambda p: np.linalg.eigvals(sset.systems[p].A).real.max())
        return SwitchingCertificate(False, f"not certified: {sset.names[worst]} is not stable "
                                    "even under continuous measurement (continuous-time "
                                    "abscissa >= 0)", **base)
    built = _joint_problem(sset, tau_M)
    points = []
    if alpha is not None:
        point = min_jump(sset, tau_M, alpha, rel_tol, built, counter)
        if point is not None:
            points.append(point)
    else:
        points = _search(sset, tau_M, cap, rel_tol, evaluations, built, counter)
    base.update(solves=counter["solves"], solve_seconds=counter["seconds"],
                evaluated=[(pt.alpha, pt.mu) for pt in sorted(points, key=lambda x: x.alpha)])
    if not points:
        where = f"at alpha = {alpha:g}" if alpha is not None else "at any decay rate"
        return SwitchingCertificate(False, f"not certified: the modes have no verified joint "
                                    f"certificate {where} with mu <= {MU_MAX:g}", **base)
    best = min(points, key=lambda pt: (pt.threshold, -pt.alpha))
    decay = None
    if average_dwell is not None:
        rated = [(pt.alpha - max(math.log(pt.mu), 0.0) / (2 * average_dwell), pt)
                 for pt in points if average_dwell > pt.threshold]
        decay = max(rated, key=lambda r: r[0]) if rated else None
    check = best.verified
    per_mode = [{"graph": name, "rows": s.n + s.p, "lmi_margin": m}
                for name, s, m in zip(sset.names, sset.systems, check.margins)]
    pairs = {f"{sset.names[p]} -> {sset.names[q]}": v for (p, q), v in check.mu_pairs.items()}
    return SwitchingCertificate(
        True, "certified", alpha=best.alpha, mu=best.mu, mu_pairs=pairs,
        adt_threshold=best.threshold, common=best.mu <= 1.0,
        kappa=check.kappa, per_mode=per_mode,
        decay_rate=None if decay is None else decay[0],
        decay_alpha=None if decay is None else decay[1].alpha,
        decay_mu=None if decay is None else decay[1].mu, P=best.P, W=best.W,
        jumps=dict(check.mu_pairs), **base)


#: Golden ratio conjugate (the golden-section step).
_GOLDEN = (math.sqrt(5) - 1) / 2


def _search(sset: SwitchingSet, tau_M: float, cap: float, rel_tol: float, evaluations: int,
            built: dict[str, Any], counter: dict[str, Any]) -> list[_Point]:
    """Golden sections on ``α`` for the smallest ``τ_a^*``; every verified point is kept."""
    # the largest α with a joint certificate at μ = MU_MAX: halve from the cap until one is
    # found, then bisect to 10 %
    lo, hi = 0.0, cap
    for _ in range(12):
        mid = hi / 2
        if _try(built, sset, mid, MU_MAX, counter) is not None:
            lo = mid
            break
        hi = mid
    if lo == 0.0:
        return []
    while hi - lo > 0.1 * hi:
        mid = (lo + hi) / 2
        if _try(built, sset, mid, MU_MAX, counter) is None:
            hi = mid
        else:
            lo = mid
    points = {}

    def value(a: float) -> float:
        if a not in points:
            points[a] = min_jump(sset, tau_M, a, rel_tol, built, counter)
        pt = points[a]
        return math.inf if pt is None else pt.threshold

    a, b = 0.05 * lo, lo
    c = b - _GOLDEN * (b - a)
    d = a + _GOLDEN * (b - a)
    fc, fd = value(c), value(d)
    for _ in range(max(evaluations - 2, 0)):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = value(c)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = value(d)
    return [pt for pt in points.values() if pt is not None]
