r"""The consensus loop split into a network and identical links: what both scalable
certificates build on.

:mod:`synth.certify.spectral` ("The model, rewritten") splits each observer error of the loop
(2.17)–(2.19) into the response to its sender's input and a sampling deviation,
``ε_l = φ_{s(l)} + δ_l``: a continuous-time **network** ``(e, φ, ζ)`` (6 states per follower,
every matrix ``I ⊗ X + H ⊗ Y``; one mode per eigenvalue μ of H, :func:`mode_matrices`) in
feedback with identical **links** ``(δ_l, z_l)``, each with its own clock
(:func:`link_matrices`).  This module holds that model and what is shared by the modal
certificate (:mod:`synth.certify.spectral`) and the dense one (:mod:`synth.certify.dense`):

* the link's Wirtinger LMI (condition 1 of :mod:`synth.certify.spectral`; :func:`certify_link`,
  :func:`verify_link`, and its matrix :func:`_link_lmi` with a general supply);
* a strongly connected block's data (:func:`block_data`) and the certificate record
  (:class:`BlockCertificate`);
* the synchronous reduction: under synchronous periodic sampling the loop splits into one
  5-state mode per eigenvalue of H and copies of one link's observer, which gives the exact
  synchronous periodic limit (:func:`periodic_limit`, :func:`first_unstable_period`) and the
  continuous-time abscissa (:func:`continuous_abscissa`) — references and screens, not
  certificates.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..cache import LRUCache
from ..exceptions import InputError
from .checks import VERIFY_TOLERANCE, Check, negative_definite, positive_definite, verdict
from .outcome import CertificateStatus

if TYPE_CHECKING:
    from ..graph import Network

__all__ = ["LinkCertificate", "BlockData", "BlockCertificate", "link_matrices", "certify_link",
           "verify_link", "mode_matrices", "block_data", "periodic_limit",
           "first_unstable_period", "continuous_abscissa", "synchronous_screen", "ModeScreen",
           "mode_screen", "distinct_eigenvalues",
           "VERIFY_TOLERANCE", "MODE_MARGIN", "SPECTRAL_LIMIT", "link_checks", "link_scale"]


#: Strictness imposed in the solver on each mode LMI (relative to the supply's unit weight).
#: The re-verification demands :data:`synth.certify.checks.VERIFY_TOLERANCE` (or the rounding bound)
#: of every strict condition, relative to its norm (:func:`synth.certify.checks.negative_definite`).
MODE_MARGIN = 1e-7
#: Solver normalisation and strictness of the link LMI: ``P ⪰ _LINK_P_FLOOR I`` (the link
#: LMI is homogeneous in ``(P, W_z)`` only up to the supply's unit weight on ``z²``, so this is
#: a floor, not a scale) and ``X ⪯ -_LINK_STRICT I``; the verification asks for
#: ``VERIFY_TOLERANCE`` relative to each matrix's norm.
_LINK_P_FLOOR, _LINK_STRICT = 1e-6, 1e-8
#: Followers in one strongly connected block above which the dense eigendecomposition of its
#: H (N² complex numbers, O(N³) time) is refused: 20 000 followers need 6.4 GB for V alone.
SPECTRAL_LIMIT = 20000


_A = np.array([[0.0, 1.0], [0.0, 0.0]])
_B = np.array([[0.0], [1.0]])
_C = np.array([[1.0, 0.0]])


def _gains_check(theta, lam, cbar):
    for name, value in (("theta", theta), ("lambda", lam), ("cbar", cbar)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name} must be finite and > 0, got {value!r}")


def _solve_fresh(prob):
    """Solve a cached (DPP) cvxpy problem with Clarabel from scratch.

    cvxpy's default ``warm_start=True`` re-uses the previous Clarabel solver object through
    its data update, and the answer then depends on what was solved before (measured: the
    same parameters gave a different last bit after another solve).  Solving fresh makes
    every certificate — and ``synth tune``'s choices — independent of the order of calls in
    a process and of how many worker processes share the work.
    """
    import warnings

    import cvxpy as cp

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver=cp.CLARABEL, warm_start=False)


def _solved(prob, var):
    """:func:`_solve_fresh`, then whether it is ``optimal`` with a value for ``var``."""
    import cvxpy as cp

    try:
        _solve_fresh(prob)
    except cp.error.SolverError:
        return False
    return prob.status == "optimal" and var.value is not None


def link_matrices(theta: float, lam: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The link subsystem ``(δ, z)`` with input ``r`` and output ``z`` (condition 1).

    Returns ``(M_ξ, M_z, C_y)`` over ``[δ; z; r]``: ``δ̇ = A_o δ - L_θ z = M_ξ [δ; z; r]``,
    ``ż = r - B^T δ = M_z [δ; z; r]``, ``z = C_y [δ; z; r]``.  ``lam`` is unused (the link
    does not see the controller); it is kept so that every function takes the same gains.
    """
    Lt = np.array([[2.0 * theta], [theta**2]])
    Ao = _A - Lt @ _C
    Mx = np.zeros((2, 4))
    Mx[:, 0:2] = Ao
    Mx[:, 2] = -Lt[:, 0]
    Mz = np.zeros((1, 4))
    Mz[0, 0:2] = -_B[:, 0]
    Mz[0, 3] = 1.0
    Cy = np.zeros((1, 4))
    Cy[0, 2] = 1.0
    return Mx, Mz, Cy


def _link_lmi(theta, lam, tau_M, alpha, P, Wz, gamma2, rho=1.0, beta=0.0):
    """The link LMI matrix (4 x 4) from its variables (numpy; the definition of condition 1,
    with the supply ``γ² r² - z²``; the dense form of :mod:`synth.certify.dense` uses the general
    supply ``γ² r² + 2β r z - ρ z²``)."""
    Mx, Mz, Cy = link_matrices(theta, lam)
    Jx, Jz, Jv = np.eye(4)[:2], np.eye(4)[2:3], np.eye(4)[3:4]
    X = Jx.T @ P @ Mx
    return (X + X.T + 2 * alpha * Jx.T @ P @ Jx + tau_M**2 * Wz * Mz.T @ Mz
            - (math.pi**2 / 4) * math.exp(-2 * alpha * tau_M) * Wz * Jz.T @ Jz
            + rho * Cy.T @ Cy - gamma2 * Jv.T @ Jv - beta * (Jv.T @ Cy + Cy.T @ Jv))


@dataclass
class LinkCertificate:
    """A verified link certificate (condition 1): ``V̇_l + 2αV_l <= γ² v² - y²``."""

    theta: float
    lam: float
    tau_M: float
    alpha: float
    gamma: float
    P: np.ndarray = field(repr=False)
    Wz: float = 0.0
    margin: float | None = 0.0


_LINK_PROBLEM: dict[str, Any] = {}


def _link_lmi_expr(P, Wz, Mx, tau2, pen, two_alpha, rho, g2, beta):
    """The link LMI of :func:`_link_lmi` as a cvxpy expression (symmetrised, 4 x 4 over
    ``[δ; z; r]``), for the solvers of both certificates; the coefficients may be cvxpy
    parameters, variables (``rho``, ``g2``, ``beta`` in the dense form) or numbers.
    ``tau2 = τ_M²``, ``pen = (π²/4) e^{-2ατ_M}``, ``two_alpha = 2α``."""
    Mz, Cy = link_matrices(1.0, 1.0)[1:]  # neither depends on the gains
    Jx, Jv = np.eye(4)[:2], np.eye(4)[3:4]
    He = Jx.T @ P @ Mx
    X = (He + He.T + two_alpha * (Jx.T @ P @ Jx) + tau2 * Wz * (Mz.T @ Mz)
         - pen * Wz * (Cy.T @ Cy) + rho * (Cy.T @ Cy) - g2 * (Jv.T @ Jv)
         - beta * (Jv.T @ Cy + Cy.T @ Jv))
    return (X + X.T) / 2


def _link_problem():
    import cvxpy as cp

    if "p" in _LINK_PROBLEM:
        return _LINK_PROBLEM["p"]
    P = cp.Variable((2, 2), symmetric=True)
    Wz = cp.Variable(nonneg=True)
    g2 = cp.Variable()
    par = {"Mx": cp.Parameter((2, 4)), "tau2": cp.Parameter(nonneg=True),
           "two_alpha": cp.Parameter(nonneg=True), "pen": cp.Parameter(nonneg=True)}
    X = _link_lmi_expr(P, Wz, par["Mx"], par["tau2"], par["pen"], par["two_alpha"], 1.0, g2,
                       0.0)
    cons = [P >> _LINK_P_FLOOR * np.eye(2), X << -_LINK_STRICT * np.eye(4)]
    prob = cp.Problem(cp.Minimize(g2), cons)
    _LINK_PROBLEM["p"] = (prob, P, Wz, g2, par)
    return _LINK_PROBLEM["p"]


def certify_link(theta: float, lam: float, tau_M: float, alpha: float = 0.0
                 ) -> LinkCertificate | None:
    """The smallest link gain γ certified at ``(τ_M, α)`` (condition 1), verified in numpy.

    Returns
    -------
    LinkCertificate or None
        None when the solver finds no certificate or its solution fails the verification.
    """
    prob, P, Wz, g2, par = _link_problem()
    par["Mx"].value = link_matrices(theta, lam)[0]
    par["tau2"].value = tau_M**2
    par["two_alpha"].value = 2 * alpha
    par["pen"].value = (math.pi**2 / 4) * math.exp(-2 * alpha * tau_M)
    if not _solved(prob, P):
        return None
    # the minimiser sits on the boundary; a 1 % larger γ² leaves a margin to verify
    gamma2 = float(g2.value) * 1.01 + 1e-12
    cert = LinkCertificate(theta, lam, tau_M, alpha, math.sqrt(max(gamma2, 0.0)),
                           np.array(P.value), float(Wz.value))
    ok, margin = verify_link(cert)
    cert.margin = margin
    return cert if ok else None


def link_scale(theta: float, lam: float, tau_M: float, alpha: float, P: ArrayLike, Wz: float,
               gamma2: float, rho: float = 1.0, beta: float = 0.0) -> float:
    """``Σ_t Π ||factor||_F`` of the products :func:`_link_lmi` assembles (the ``scale`` of
    :func:`synth.certify.checks.rounding_bound`)."""
    Mx, Mz, _ = link_matrices(theta, lam)
    normP = float(np.linalg.norm(P))
    return (2 * normP * (float(np.linalg.norm(Mx)) + alpha) + abs(Wz) * (
        tau_M**2 * float(np.linalg.norm(Mz)) ** 2 + (math.pi**2 / 4)) + abs(rho) + abs(gamma2)
        + 2 * abs(beta))


def link_checks(cert: LinkCertificate) -> list[Check]:
    """The strict conditions of a link certificate (condition 1 of :mod:`synth.certify.spectral`),
    re-assembled from its numbers: ``P ≻ 0`` and the link LMI ``≺ 0``, each with the margin of
    :func:`synth.certify.checks.negative_definite`; ``W_z >= 0`` and ``γ > 0`` are scalars, decided
    exactly (a failing one gives a refuted check)."""
    P = np.asarray(cert.P, dtype=float)
    if not (P.shape == (2, 2) and np.all(np.isfinite(P)) and np.isfinite(cert.Wz)
            and cert.Wz >= 0 and np.isfinite(cert.gamma) and cert.gamma > 0):
        return [negative_definite("link certificate (finite P, W_z >= 0, gamma > 0)",
                                  np.array([[np.nan]]))]
    P = (P + P.T) / 2
    X = _link_lmi(cert.theta, cert.lam, cert.tau_M, cert.alpha, P, cert.Wz, cert.gamma**2)
    return [positive_definite("link P positive definite", P),
            negative_definite("link LMI", X, link_scale(cert.theta, cert.lam, cert.tau_M,
                                                        cert.alpha, P, cert.Wz,
                                                        cert.gamma**2))]


def verify_link(cert: LinkCertificate) -> tuple[bool, float | None]:
    """Re-assemble condition 1 from the certificate's numbers (:func:`link_checks`);
    ``(ok, margin)``, the margin being the link LMI's relative margin (None when the data are
    malformed or P is not positive definite)."""
    checks = link_checks(cert)
    out = verdict(checks)
    if len(checks) < 2 or not checks[0].passed:
        return False, None
    return out.ok, float(checks[1].margin)


# ------------------------------------------------------------------------------- a mode
def mode_matrices(mu: complex, theta: float, lam: float, cbar: float
                  ) -> tuple[NDArray[np.complex128], NDArray[np.complex128],
                             NDArray[np.complex128]]:
    """``(Â, B̂, C_r)`` of the mode ``μ`` (condition 2): ``ẋ = Â x + B̂ ẑ``, ``r = C_r x``.

    ``x = (e, φ, ζ)``: ``ė = A e + B u``, ``φ̇ = A_o φ - B u``, ``ζ̇ = A_o ζ - L_θ ẑ``,
    ``u = -c̄ μ K (e + φ) - c̄ K ζ``, ``r = -B^T φ``.
    """
    Lt = np.array([[2.0 * theta], [theta**2]])
    Ao = _A - Lt @ _C
    K = np.array([[lam**2, 2.0 * lam]])
    F = np.zeros((6, 6), dtype=complex)
    F[0:2, 0:2] = _A
    F[2:4, 2:4] = Ao
    F[4:6, 4:6] = Ao
    G = np.vstack([_B, -_B, np.zeros((2, 1))]).astype(complex)
    Cu = -cbar * np.hstack([mu * K, mu * K, K]).astype(complex)
    Bz = np.zeros((6, 1), dtype=complex)
    Bz[4:6, 0] = -Lt[:, 0]
    Cr = np.zeros((1, 6), dtype=complex)
    Cr[0, 3] = -1.0
    return F + G @ Cu, Bz, Cr


# ------------------------------------------------------------------------------ a block
@dataclass
class BlockData:
    """What the spectral certificate of one strongly connected block depends on: its H and
    its observer links; the link weights ``c``, ``d`` and the link count follow from them."""

    nodes: np.ndarray
    H: np.ndarray
    #: ``(receiver, sender, w)`` per observer link of the block's followers, block positions
    #: (0-based), sender -1 for the leader and for followers of earlier blocks (their inputs
    #: are exogenous to the block); the dense form (:mod:`synth.certify.dense`) needs them one by
    #: one.
    link_list: tuple[tuple[int, int, float], ...] = ()

    @property
    def c(self) -> NDArray[np.float64]:
        """``c_i = Σ_{l ∈ in(i)} |w_l| = 2 H_ii`` (see :func:`block_data`)."""
        return 2 * np.diag(self.H)

    @property
    def d(self) -> NDArray[np.float64]:
        """``d_j = H_jj + Σ_{i in block} a_ij = 2 H_jj - Σ_i H_ij`` (see :func:`block_data`)."""
        return 2 * np.diag(self.H) - self.H.sum(axis=0)

    @property
    def links(self) -> int:
        return len(self.link_list)

    def signature(self) -> str:
        import hashlib

        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.H, dtype=float).tobytes())
        h.update(repr((self.H.shape, self.link_list)).encode())
        return h.hexdigest()


def block_data(network: Network, nodes: Iterable[int]) -> BlockData:
    """The block's ``H`` (its rows and columns of the network's H) and its link weights.

    ``c_i = Σ_{l ∈ in(i)} |w_l| = 2 H_ii`` (every link of a block follower counts, including
    links from earlier blocks, whose inputs the cascade treats as exogenous);
    ``d_j = Σ_{l: s(l) = j} |w_l| = H_jj + Σ_{i in block} a_ij`` (the self link and the links
    to followers of the same block).
    """
    nodes = np.asarray(sorted(int(v) for v in nodes), dtype=int)
    if len(nodes) > SPECTRAL_LIMIT:
        raise InputError(f"method 'spectral': a strongly connected block of {len(nodes)} "
                         f"followers exceeds the limit of {SPECTRAL_LIMIT} (its dense "
                         f"eigendecomposition would need about "
                         f"{16 * 3 * len(nodes)**2 / 1e9:.1f} GB)")
    pos = {int(v): k for k, v in enumerate(nodes)}
    Hs = np.zeros((len(nodes), len(nodes)))
    degree = np.zeros(len(nodes))
    link_list = []
    pin = network.pinning
    for j, i, a in network.edges:
        i0, j0 = i - 1, j - 1
        if i0 in pos:
            degree[pos[i0]] += a
            link_list.append((pos[i0], pos.get(j0, -1), -float(a)))
            if j0 in pos:
                Hs[pos[i0], pos[j0]] -= a
    for v, k in pos.items():
        Hs[k, k] = degree[k] + pin[v]
        link_list.append((k, k, float(Hs[k, k])))
        if pin[v] > 0:
            link_list.append((k, -1, -float(pin[v])))
    return BlockData(nodes, Hs, tuple(sorted(link_list)))


@dataclass
class BlockCertificate:
    """The spectral certificate of one block (module docstring), verified or not."""

    certified: bool
    status: str
    tau_M: float
    alpha: float
    link: LinkCertificate | None = None
    modes: list[tuple[complex, NDArray[np.complex128]]] = field(default_factory=list, repr=False)
    kappa: float | None = None
    residual: float | None = None
    g2: float | None = None
    margin: float | None = None
    checks: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0
    form: str = "modal"
    #: The dense form's variables (a :class:`synth.certify.dense.DenseCertificate`), or None.
    network: Any = field(default=None, repr=False)
    #: :class:`synth.certify.outcome.CertificateStatus` of the verdict (``status`` is its report
    #: text).
    outcome: CertificateStatus = CertificateStatus.NOT_CERTIFIED


def checks_outcome(check_list):
    """``(outcome, margin, failed)`` of a list of :class:`synth.certify.checks.Check`: the verdict
    of :func:`synth.certify.checks.verdict`, its smallest margin and the first refuted (else
    undecided) condition's description, None when all passed."""
    out = verdict(check_list)
    return out.outcome, out.margin, (out.detail or None)


def _finish(out, ok, checks):
    """Record a block verification on its certificate: flag, outcome, margin and status."""
    outcome = checks.get("outcome", CertificateStatus.CERTIFIED if ok
                         else CertificateStatus.NOT_CERTIFIED)
    out.checks, out.margin, out.certified, out.outcome = checks, checks.get("margin"), ok, outcome
    if ok:
        out.status = CertificateStatus.CERTIFIED.message()
    elif outcome is CertificateStatus.MARGIN_BELOW_TOLERANCE:
        out.status = outcome.message(checks["failed"])
    else:
        out.status = outcome.message(f"verification failed ({checks['failed']})")
    return out


def _bisect(ok, lo, hi, rel_tol, name, unit, progress):
    """The largest value found with ``ok`` in ``[lo, hi)``, given ``ok(lo)`` (or ``lo = 0``) and
    not ``ok(hi)``: halving to a relative width ``rel_tol``; from ``lo = 0`` the bracket
    shrinks by quarters first (down to 1e-8, where it stops at 0)."""
    while hi - lo > rel_tol * max(lo, 1e-9):
        mid = (lo + hi) / 2 if lo > 0 else hi / 4
        if ok(mid):
            lo = mid
        else:
            hi = mid
        if progress is not None:
            progress.update(1, status=f"{name} in [{lo:.4g}, {hi:.4g}] {unit}")
        if lo == 0 and hi < 1e-8:
            break
    return lo


# ------------------------------------------------------- the synchronous periodic limit, reduced
def _link_flow(theta):
    """The 3-state link observer ``(ε, z)`` of the synchronous reduction (its last state is
    reset at the sampling instants)."""
    Lt = np.array([[2.0 * theta], [theta**2]])
    link = np.zeros((3, 3))
    link[:2, :2] = _A - Lt @ _C
    link[:2, 2] = -Lt[:, 0]
    link[2, :2] = -_B[:, 0]
    return link.astype(complex)


def _mode_flow_stack(mus, theta, lam, cbar):
    """The 5-state modes ``(e, η, ẑ)`` of the synchronous reduction, one per entry of ``mus``,
    stacked ``(len(mus), 5, 5)`` (the formula of :func:`periodic_limit`; the last state is the
    one reset at the sampling instants)."""
    mus = np.asarray(mus, dtype=complex).reshape(-1)
    Lt = np.array([[2.0 * theta], [theta**2]])
    Ao = _A - Lt @ _C
    K = np.array([[lam**2, 2.0 * lam]])
    M = np.zeros((len(mus), 5, 5), dtype=complex)
    m = mus[:, None, None]
    # u = Cu (e, η) with Cu = -c̄ [μ K, K]; ė = A e + B u, η̇ = A_o η - L_θ ẑ - μ B u
    BCu = -cbar * np.concatenate([m * (_B @ K)[None], np.broadcast_to(_B @ K, (len(mus), 2, 2))],
                                 axis=2)
    M[:, 0:2, 0:4] += BCu
    M[:, 0:2, 0:2] += _A
    M[:, 2:4, 2:4] += Ao
    M[:, 2:4, 0:4] += -m * BCu
    M[:, 2:4, 4] = -Lt[:, 0]
    M[:, 4, 2:4] = -_B[:, 0]
    return M


#: Distinct eigenvalues of a block's H (rounded to 12 digits), by the bytes of H: the tuner
#: screens hundreds of gain triples on one graph, and the eigendecomposition is the only part
#: of a screen that grows with the block (O(N³)).
_EIGEN_CACHE: LRUCache[NDArray[np.complex128]] = LRUCache(8)


def distinct_eigenvalues(H: NDArray[np.float64]) -> NDArray[np.complex128]:
    """The distinct eigenvalues of ``H`` (rounded to 12 digits, sorted), cached by content."""
    H = np.ascontiguousarray(H, dtype=float)
    key = (H.shape, H.tobytes())
    return _EIGEN_CACHE.get(key, lambda: np.unique(np.round(np.linalg.eigvals(H), 12)))


@dataclass(frozen=True)
class ModeScreen:
    """The exact synchronous screen of a block (:func:`mode_screen`).

    Attributes
    ----------
    abscissa : float
        Largest real part of an eigenvalue of the loop under continuous measurement (1/s):
        negative exactly when continuous-time consensus holds.
    abscissa_mode : complex or None
        The eigenvalue μ of H whose mode attains it (None: the link observer).
    limit : float
        The first of the screened periods at which synchronous periodic sampling is unstable
        (``inf`` if none).
    limit_mode : complex or None
        The eigenvalue μ of H whose mode is unstable there (None: the link observer, or no
        unstable period).
    """

    abscissa: float
    abscissa_mode: complex | None
    limit: float
    limit_mode: complex | None


def mode_screen(block: BlockData, theta: float, lam: float, cbar: float,
                periods: Iterable[float]) -> ModeScreen:
    """The synchronous reduction's exact tests, with the blocking mode named: what
    :func:`continuous_abscissa`, :func:`first_unstable_period` and :func:`synchronous_screen`
    report.

    The reduction of :func:`periodic_limit` (one 5-state mode per distinct eigenvalue μ of H,
    :func:`_mode_flow_stack`, and the 3-state link observer); the continuous-time abscissa
    from each with its reset state removed, and per period ``h`` (in the order given) the
    spectral radius of ``e^{M h}`` without the reset state (a map that overflows counts as
    unstable).  The eigenvalues of H are computed once per block
    (:func:`distinct_eigenvalues`) and the matrix exponentials of all modes at once.
    """
    from scipy.linalg import expm

    mus = distinct_eigenvalues(block.H)
    stack = _mode_flow_stack(mus, theta, lam, cbar)
    link = _link_flow(theta)
    reals = np.linalg.eigvals(stack[:, :4, :4]).real.max(axis=1)
    k = int(np.argmax(reals))
    link_abscissa = float(np.linalg.eigvals(link[:2, :2]).real.max())
    if link_abscissa > reals[k]:
        abscissa, a_mode = link_abscissa, None
    else:
        abscissa, a_mode = float(reals[k]), complex(mus[k])
    for h in periods:
        if _radii(expm(link[None] * h)[:, :2, :2])[0] >= 1:
            return ModeScreen(abscissa, a_mode, float(h), None)
        with np.errstate(over="ignore", invalid="ignore"):  # a fast unstable mode overflows
            radii = _radii(expm(stack * h)[:, :4, :4])
        j = int(np.argmax(radii))
        if radii[j] >= 1:
            return ModeScreen(abscissa, a_mode, float(h), complex(mus[j]))
    return ModeScreen(abscissa, a_mode, math.inf, None)


def _radii(maps):
    """Spectral radius of each matrix of a stack; ``inf`` for one that overflowed (its mode
    grows beyond double precision over the period: unstable)."""
    finite = np.all(np.isfinite(maps), axis=(1, 2))
    out = np.full(len(maps), np.inf)
    if finite.any():
        out[finite] = np.abs(np.linalg.eigvals(maps[finite])).max(axis=1)
    return out


def continuous_abscissa(block: BlockData, theta: float, lam: float, cbar: float) -> float:
    """The spectral abscissa (largest real part of an eigenvalue) of the block's loop under
    continuous measurement (``τ_M -> 0``: ``ẑ ≡ 0``), from the modes of :func:`periodic_limit`
    with their reset state removed.  Negative exactly when continuous-time consensus holds;
    :func:`synth.certify.tune.tune` uses it to move towards stabilising gains."""
    return mode_screen(block, theta, lam, cbar, ()).abscissa


def periodic_limit(block: BlockData, theta: float, lam: float, cbar: float, hmax: float = 2.0,
                   steps: int = 400) -> float:
    """First period ``h`` (on a grid of ``steps`` values up to ``hmax``) at which synchronous
    periodic sampling of every link is no longer stable; ``inf`` if none.

    Under synchronous sampling the aggregates ``(e, η = (W ⊗ I) ε, ẑ = W z)`` form a closed
    subsystem (``W ż = -(I ⊗ B^T) η``, ``W ε̇ = (I ⊗ A_o) η - (I ⊗ L_θ) ẑ - (H ⊗ B) u``, and
    ``u`` depends on ``e`` and ``η`` only), whose matrices are ``I ⊗ X + H ⊗ Y``: per eigenvalue
    μ of H it is the 5-state mode ``ė = A e + B u``, ``η̇ = A_o η - L_θ ẑ - μ B u``,
    ``ż = -B^T η``, ``u = -c̄ μ K e - c̄ K η``.  The rest (the kernel of W) is a cascade of
    copies of one link's observer ``ε̇ = A_o ε - L_θ z``, ``ż = -B^T ε``.  The monodromy's
    spectrum is the union of the modes' and the link's (similarity does not change eigenvalues),
    so this is the exact periodic limit at grid resolution — for N = 1000 as for N = 10 — and
    the tests tie it to the monodromy of the whole loop.  This is a reference for the
    certificates (no aperiodic or asynchronous sampling can be certified beyond it), not one.
    """
    return first_unstable_period(block, theta, lam, cbar, np.linspace(hmax / steps, hmax, steps))


def first_unstable_period(block: BlockData, theta: float, lam: float, cbar: float,
                          periods: Iterable[float]) -> float:
    """The first of ``periods`` (in the order given) at which synchronous periodic sampling of
    the block's links is unstable (the monodromy of :func:`periodic_limit`'s reduction has an
    eigenvalue of modulus >= 1); ``inf`` if none.  Each answer is exact for its period, so an
    unstable period in ``(τ_m, τ_M]`` proves that no certificate can hold at ``τ_M``."""
    return mode_screen(block, theta, lam, cbar, periods).limit


def synchronous_screen(block: BlockData, theta: float, lam: float, cbar: float,
                       periods: Iterable[float]) -> tuple[float, float]:
    """``(continuous_abscissa, first_unstable_period)`` of the block from one synchronous
    reduction (:func:`mode_screen` without the modes' names)."""
    r = mode_screen(block, theta, lam, cbar, periods)
    return r.abscissa, r.limit
