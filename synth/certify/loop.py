"""Linear systems with several independent sampling clocks, and the consensus loop in that form.

The class
---------
:class:`SampledDataSystem` is

.. math::

    \\dot ξ = 𝒜 ξ + \\sum_l G_l z_l + D w, \\qquad
    \\dot z_l = E_l ξ + F_l z \\quad\\text{between the instants of clock } l, \\qquad
    z_l(t^l_k) = 0,

where ``z = [z_1; ...; z_L]``, clock ``l`` has instants with ``τ_m <= t^l_{k+1} - t^l_k <= τ_M``
and the clocks are independent.  Two members:

* the classic sampled-data loop with a zero-order hold ``ẋ = A x + B K x(t_k)``: with
  ``z = x(t_k) - x(t)``, ``ẋ = (A + BK) x + BK z`` and ``ż = -ẋ`` (one clock,
  :func:`zoh_loop`);
* the observer-based consensus loop (2.17)–(2.19): state ``ξ = [e_1..e_N, x̃_l for every link]``
  (tracking and estimation errors), one clock per link, ``z_l = e^{-2θ(t-t_k)} C x̃_l(t_k) -
  C x̃_l(t)``, which restarts at 0 at every sample of the link and obeys ``ż_l = -B^T x̃_l``
  (Step 4.2 of Appendix A, checked by ``proofs-check``), and ``w = u_0``
  (:func:`consensus_loop`).

Why ``m = 1`` suffices
----------------------
For dimension ``m`` every matrix of the consensus loop is the ``m = 1`` matrix ``⊗ I_m``, and
the spatial components share the clocks.  Every certificate of :mod:`synth.certify` is a set of
LMIs ``Φ(X) ≺ 0`` whose data are these matrices; for the lifted data, ``X ⊗ I_m`` gives
``Φ(X) ⊗ I_m``, which is negative definite exactly when ``Φ(X)`` is.  So a certificate for
``m = 1`` is one for every ``m`` (and the tests check it on the lifted matrices).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError

if TYPE_CHECKING:
    from ..graph import Network

__all__ = ["SampledDataSystem", "zoh_loop", "consensus_loop", "lift", "subsystem", "link_weights",
           "cascade_components", "consensus_components", "scc_order", "link_components"]


@dataclass
class SampledDataSystem:
    """``ξ̇ = 𝒜ξ + Gz + Dw``, ``ż = Eξ + Fz``, ``z_l`` reset to 0 at clock ``l``'s instants.

    Attributes
    ----------
    A : ndarray, shape (n, n)
        𝒜.
    G : ndarray, shape (n, p)
    E : ndarray, shape (p, n)
    F : ndarray, shape (p, p)
    D : ndarray, shape (n, q)
    clocks : list of ndarray
        ``clocks[l]`` holds the indices of ``z`` that clock ``l`` resets.
    blocks : list of ndarray or None
        Index sets of ξ on which the Lyapunov matrix may be block-diagonal (``None``: full).
    output_groups : list of ndarray
        Index groups ``g_i`` of ξ whose norms ``Σ_i ||ξ_{g_i}||`` the ultimate bound measures
        (for the consensus loop: the tracking errors ``e_i``).
    supports : list of ndarray or None
        For each clock, the indices of ξ a looped cross term may use (default: all).
    name : str
    """

    A: np.ndarray
    G: np.ndarray
    E: np.ndarray
    F: np.ndarray
    D: np.ndarray
    clocks: list
    blocks: list | None = None
    output_groups: list = field(default_factory=list)
    supports: list | None = None
    name: str = "system"

    def __post_init__(self):
        self.A = np.asarray(self.A, dtype=float)
        n = self.A.shape[0]
        self.G = np.asarray(self.G, dtype=float).reshape(n, -1)
        p = self.G.shape[1]
        self.E = np.asarray(self.E, dtype=float).reshape(p, n)
        self.F = np.asarray(self.F, dtype=float).reshape(p, p)
        self.D = np.asarray(self.D, dtype=float).reshape(n, -1)
        self.clocks = [np.asarray(c, dtype=int) for c in self.clocks]
        covered = np.sort(np.concatenate(self.clocks)) if self.clocks else np.zeros(0, int)
        if not np.array_equal(covered, np.arange(p)):
            raise InputError("every component of z must belong to exactly one clock")
        if self.blocks is not None:
            self.blocks = [np.asarray(b, dtype=int) for b in self.blocks]
            cov = np.sort(np.concatenate(self.blocks))
            if not np.array_equal(cov, np.arange(n)):
                raise InputError("the Lyapunov blocks must partition the state")
        self.output_groups = [np.asarray(g, dtype=int) for g in self.output_groups]
        if self.supports is not None:
            self.supports = [np.asarray(s, dtype=int) for s in self.supports]

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def p(self) -> int:
        return self.G.shape[1]

    @property
    def L(self) -> int:
        return len(self.clocks)

    @property
    def flow(self) -> NDArray[np.float64]:
        """The matrix of ``ζ = [ξ; z]`` between resets (w = 0)."""
        return np.block([[self.A, self.G], [self.E, self.F]])

    def reset(self, clock: int) -> NDArray[np.float64]:
        """The reset map of ``ζ`` at an instant of ``clock`` (zeroes its z components)."""
        J = np.eye(self.n + self.p)
        for c in self.clocks[clock]:
            J[self.n + c, self.n + c] = 0.0
        return J

    def signature(self) -> str:
        """A digest of everything an LMI built from this system depends on: the bytes and
        shapes of ``A, G, E, F, D``, the clocks, the Lyapunov blocks and the looped supports
        (not the name or the output groups).  Equal signatures: equal problems and equal
        certificates; a system changed in place gets a new signature."""
        import hashlib

        h = hashlib.sha256()
        for M in (self.A, self.G, self.E, self.F, self.D):
            M = np.ascontiguousarray(M, dtype=float)
            h.update(repr(M.shape).encode())
            h.update(M.tobytes())
        for part in (self.clocks, self.blocks, self.supports):
            h.update(repr(None if part is None else [np.asarray(c).tolist() for c in part])
                     .encode())
        return h.hexdigest()

    def synchronous(self) -> SampledDataSystem:
        """The same system with one clock for all of z (synchronous sampling)."""
        return SampledDataSystem(self.A, self.G, self.E, self.F, self.D, [np.arange(self.p)],
                                 self.blocks, self.output_groups, None, self.name + "-sync")


def zoh_loop(A: ArrayLike, B: ArrayLike, K: ArrayLike, name: str = "zoh") -> SampledDataSystem:
    """``ẋ = A x + B K x(t_k)`` as a :class:`SampledDataSystem` (one clock, ``z = x(t_k) - x``)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    K = np.asarray(K, dtype=float).reshape(B.shape[1], A.shape[0])
    n = A.shape[0]
    Acl = A + B @ K
    return SampledDataSystem(Acl, B @ K, -Acl, -B @ K, np.zeros((n, 1)), [np.arange(n)],
                             output_groups=[np.arange(n)], name=name)


def consensus_loop(network: Network, theta: float, lam: float, cbar: float,
                   structure: str = "agent") -> SampledDataSystem:
    """The closed loop (2.17)–(2.19) of ``network`` in the form of :class:`SampledDataSystem`.

    Parameters
    ----------
    network : Network
    theta, lam, cbar : float
        Gains (> 0).
    structure : {"agent", "full"}
        ``"agent"``: the Lyapunov matrix is block-diagonal with one block per follower holding
        ``e_i`` and follower i's observer errors (this contains the thesis's own functional
        V̄_c + V̄_o of (A.4)–(A.6), and keeps the LMIs sparse); ``"full"``: no structure.

    Notes
    -----
    With link weights ``w_(i,i) = Σ_j a_ij + b_i``, ``w_(i,j) = -a_ij``, ``w_(i,0) = -b_i``,
    ``u_i = -c̄ K_c Γ_λ (Σ_k H_ik e_k + Σ_l w_l x̃_l)`` (Step 1 of Appendix A),
    ``ė_i = A e_i + B u_i - B u_0`` and, for the link ``l = (i, j)``,
    ``x̃̇_l = (A - L_θ C) x̃_l - L_θ z_l - B u_j`` (``u_0`` for ``j = 0``) with
    ``L_θ = θ Δ_θ^{-1} K_o = [2θ; θ²]``.
    """
    for name, value in (("theta", theta), ("lambda", lam), ("cbar", cbar)):
        if not np.isfinite(value) or value <= 0:
            raise InputError(f"{name} must be finite and > 0, got {value!r}")
    weights = link_weights(network)
    links = sorted(weights)
    N, L = network.N, len(links)
    U = _control_rows(network.H, weights, links, lam, cbar)
    Acal, G, E, D = _loop_matrices(N, links, U, theta)
    blocks, supports = _lyapunov_structure(structure, N, links)
    return SampledDataSystem(Acal, G, E, np.zeros((L, L)), D, [np.array([k]) for k in range(L)],
                             blocks, [np.arange(2 * i, 2 * i + 2) for i in range(N)], supports,
                             name=f"consensus({network.name}, theta={theta:g}, lambda={lam:g}, "
                                  f"cbar={cbar:g})")


#: The double integrator of every agent and its position output, ``(A, B, C)`` of (2.1).
_A = np.array([[0.0, 1.0], [0.0, 0.0]])
_B = np.array([[0.0], [1.0]])
_C = np.array([[1.0, 0.0]])


def _e(i):
    """The slice of follower i's tracking error ``e_i`` in ξ (0-based i)."""
    return slice(2 * i, 2 * i + 2)


def _x(N, k):
    """The slice of link k's observer error ``x̃_k`` in ξ."""
    return slice(2 * N + 2 * k, 2 * N + 2 * k + 2)


def _control_rows(H, weights, links, lam, cbar):
    """``u_i`` as a row over ξ: ``u_i = -c̄ K_c Γ_λ (Σ_k H_ik e_k + Σ_l w_l x̃_l)``."""
    N = H.shape[0]
    KG = np.array([lam**2, 2.0 * lam])  # K_c Γ_λ
    U = np.zeros((N, 2 * N + 2 * len(links)))
    for i in range(N):
        for k in range(N):
            if H[i, k] != 0:
                U[i, _e(k)] -= cbar * H[i, k] * KG
    for idx, (i, j) in enumerate(links):
        U[i - 1, _x(N, idx)] -= cbar * weights[(i, j)] * KG
    return U


def _loop_matrices(N, links, U, theta):
    """``(𝒜, G, E, D)`` of the loop: ``ė_i = A e_i + B u_i - B u_0``, and for the link
    ``l = (i, j)``: ``x̃̇_l = (A - L_θ C) x̃_l - L_θ z_l - B u_j``, ``ż_l = -B^T x̃_l``."""
    L = len(links)
    n = 2 * N + 2 * L
    Lt = np.array([2.0 * theta, theta**2])
    Acal = np.zeros((n, n))
    G = np.zeros((n, L))
    E = np.zeros((L, n))
    D = np.zeros((n, 1))
    for i in range(N):
        Acal[_e(i), _e(i)] += _A
        Acal[_e(i), :] += np.outer(_B[:, 0], U[i])
        D[_e(i), 0] -= _B[:, 0]
    for idx, (i, j) in enumerate(links):
        x = _x(N, idx)
        Acal[x, x] += _A - np.outer(Lt, _C[0])
        G[x, idx] = -Lt
        if j == 0:
            D[x, 0] -= _B[:, 0]
        else:
            Acal[x, :] -= np.outer(_B[:, 0], U[j - 1])
        E[idx, x] = -_B[:, 0]
    return Acal, G, E, D


def _lyapunov_structure(structure, N, links):
    """``(blocks, supports)`` of :class:`SampledDataSystem` for ``structure`` (see
    :func:`consensus_loop`)."""
    if structure == "agent":
        blocks = [np.r_[np.arange(2 * i, 2 * i + 2),
                        np.concatenate([np.arange(2 * N + 2 * k, 2 * N + 2 * k + 2)
                                        for k, (a, _) in enumerate(links) if a == i + 1])]
                  for i in range(N)]
        return blocks, [blocks[i - 1] for i, _ in links]
    if structure == "full":
        return None, None
    raise InputError(f"unknown structure {structure!r} (valid: agent, full)")


def link_weights(network: Network) -> dict[tuple[int, int], float]:
    """The observer links of ``network`` with their weights in the control law.

    Returns ``{(i, j): w}`` (1-based followers, leader 0): ``w_(i,i) = Σ_j a_ij + b_i``,
    ``w_(i,j) = -a_ij``, ``w_(i,0) = -b_i``, so that
    ``Σ_k H_ik x_k - b_i x_0 = Σ_l w_l x_(sender of l)`` for follower ``i``'s links.
    """
    weights = {}
    degree = np.zeros(network.N)
    for j, i, a in network.edges:
        weights[(i, j)] = -a
        degree[i - 1] += a
    for i in range(1, network.N + 1):
        b = float(network.pinning[i - 1])
        if b > 0:
            weights[(i, 0)] = -b
        weights[(i, i)] = degree[i - 1] + b
    return weights


def lift(system: SampledDataSystem, m: int) -> SampledDataSystem:
    """The system for spatial dimension ``m`` (every matrix ``⊗ I_m``, clocks shared)."""
    eye = np.eye(m)
    k = lambda M: np.kron(M, eye)  # noqa: E731
    clocks = [np.concatenate([c * m + r for r in range(m)]) for c in system.clocks]
    expand = lambda idx: np.sort(np.concatenate([idx * m + r for r in range(m)]))  # noqa: E731
    blocks = None if system.blocks is None else [expand(b) for b in system.blocks]
    supports = None if system.supports is None else [expand(s) for s in system.supports]
    return SampledDataSystem(k(system.A), k(system.G), k(system.E), k(system.F), k(system.D),
                             [np.sort(c) for c in clocks], blocks,
                             [expand(g) for g in system.output_groups], supports,
                             f"{system.name} (m = {m})")


def subsystem(system: SampledDataSystem, states: ArrayLike, clocks: Sequence[int],
              name: str | None = None) -> SampledDataSystem:
    """The system restricted to ``states`` (indices of ξ) and ``clocks`` (indices of clocks).

    Used by :func:`cascade_components`: couplings to the removed states are dropped, which is
    exact for the diagonal blocks of a block-triangular system.
    """
    states = np.asarray(states, dtype=int)
    zidx = np.concatenate([system.clocks[c] for c in clocks]) if len(clocks) else \
        np.zeros(0, int)
    pos_x = {int(s): k for k, s in enumerate(states)}
    pos_z = {int(z): k for k, z in enumerate(zidx)}
    new_clocks = [np.array([pos_z[int(z)] for z in system.clocks[c]]) for c in clocks]
    blocks = None
    if system.blocks is not None:
        blocks = [np.array([pos_x[int(i)] for i in b if int(i) in pos_x]) for b in system.blocks]
        blocks = [b for b in blocks if b.size]
    supports = None
    if system.supports is not None:
        supports = [np.array([pos_x[int(i)] for i in system.supports[c] if int(i) in pos_x])
                    for c in clocks]
    groups = [np.array([pos_x[int(i)] for i in g]) for g in system.output_groups
              if all(int(i) in pos_x for i in g)]
    return SampledDataSystem(system.A[np.ix_(states, states)], system.G[np.ix_(states, zidx)],
                             system.E[np.ix_(zidx, states)], system.F[np.ix_(zidx, zidx)],
                             system.D[states], new_clocks, blocks, groups, supports,
                             name or f"{system.name}[{len(states)} states]")


def cascade_components(system: SampledDataSystem, agent_states: Sequence[ArrayLike],
                       agent_clocks: Sequence[Sequence[int]], order: Sequence[Sequence[int]]
                       ) -> list[SampledDataSystem] | None:
    """Split a block-triangular system into its diagonal blocks.

    Parameters
    ----------
    system : SampledDataSystem
    agent_states, agent_clocks : list of ndarray
        Per agent, its state indices and its clocks.
    order : list of list of int
        Groups of agents (strongly connected components) in an order such that every group
        depends only on the groups before it.

    Returns
    -------
    list of SampledDataSystem or None
        ``None`` when the claimed structure does not hold (a coupling from a later group), in
        which case the system must be certified whole.

    Notes
    -----
    If ``ζ̇`` is block lower-triangular over the groups and every diagonal block has a strict
    certificate (``V̇_S + 2αV_S <= -ε ||ζ_S||²``, verified with a margin), then for the block
    driven by the earlier groups' states ``v``, ``V̇_S + 2αV_S <= μ ||v||²`` with
    ``μ = 2 ||P_S B_S||² / ε`` (Young's inequality: the input enters ξ̇ only, not ż), so
    ``V_S(t) <= e^{-2αt} V_S(0) + μ ∫ e^{-2α(t-s)} ||v(s)||² ds``; by induction every block's
    state decays exponentially, with any rate below the smallest certified rate.  The clocks
    of a block reset only its own z, so the blocks' sampling sequences stay independent.
    """
    flow = system.flow
    n = system.n
    comps = []
    seen_x: list[NDArray[np.int_]] = []
    seen_z: list[NDArray[np.int_]] = []
    for group in order:
        xs = np.concatenate([agent_states[a] for a in group])
        cs = [c for a in group for c in agent_clocks[a]]
        zs = np.concatenate([system.clocks[c] for c in cs]) if cs else np.zeros(0, int)
        later_x = np.setdiff1d(np.arange(n), np.concatenate(seen_x + [xs]))
        later_z = np.setdiff1d(np.arange(system.p), np.concatenate(seen_z + [zs]))
        rows = np.r_[xs, n + zs]
        cols = np.r_[later_x, n + later_z]
        if cols.size and np.any(flow[np.ix_(rows, cols)] != 0):
            return None
        comps.append(subsystem(system, xs, cs, f"{system.name}, agents "
                                               f"{', '.join(str(a + 1) for a in group)}"))
        seen_x.append(xs)
        seen_z.append(zs)
    return comps


def scc_order(network: Network) -> list[list[int]]:
    """The strongly connected components of ``network``'s follower graph (0-based followers,
    each sorted), in an order where every component depends only on earlier ones."""
    import networkx as nx

    G = nx.DiGraph()
    G.add_nodes_from(range(network.N))
    for j, i, _ in network.edges:
        G.add_edge(j - 1, i - 1)
    cond = nx.condensation(G)
    return [sorted(cond.nodes[c]["members"]) for c in nx.topological_sort(cond)]


def consensus_components(network: Network, system: SampledDataSystem
                         ) -> list[SampledDataSystem] | None:
    """The strongly connected components of ``network``'s follower graph, in dependency order
    (:func:`scc_order`), as diagonal blocks of the consensus loop ``system`` (see
    :func:`cascade_components`)."""
    N = network.N
    order = scc_order(network)
    links = sorted(link_weights(network))
    agent_states = [np.r_[np.arange(2 * i, 2 * i + 2),
                          np.concatenate([np.arange(2 * N + 2 * k, 2 * N + 2 * k + 2)
                                          for k, (a, _) in enumerate(links) if a == i + 1])]
                    for i in range(N)]
    agent_clocks = [[k for k, (a, _) in enumerate(links) if a == i + 1] for i in range(N)]
    return cascade_components(system, agent_states, agent_clocks, order)


def link_components(network: Network, system: SampledDataSystem
                    ) -> list[SampledDataSystem] | None:
    """A finer cascade of an acyclic network's loop: one block per observer link and one per
    follower, each with a single clock (for :mod:`synth.certify.lifted`).

    With every strongly connected component a single follower ``i``, the observer error of a
    link ``(i, j)``, ``j != i``, obeys ``x̃̇ = A_o x̃ - L_θ z - B u_j``: its only inputs are the
    sender's (earlier) states, so it is a block of its own with its own clock; what remains of
    follower ``i``, ``(e_i, x̃_(i,i))`` with the self-link's clock, depends on those links and on
    earlier followers.  Order: for each follower in dependency order, its incoming links, then
    itself.  Returns the blocks (:func:`cascade_components`), or None when the follower graph
    has a cycle or the structure does not hold.
    """
    order = scc_order(network)
    if any(len(comp) > 1 for comp in order):
        return None
    N = network.N
    links = sorted(link_weights(network))
    states, clocks = [], []
    for (i,) in order:
        for k, (a, b) in enumerate(links):
            if a == i + 1 and b != i + 1:
                states.append(np.arange(2 * N + 2 * k, 2 * N + 2 * k + 2))
                clocks.append([k])
        k = links.index((i + 1, i + 1))
        states.append(np.r_[np.arange(2 * i, 2 * i + 2),
                            np.arange(2 * N + 2 * k, 2 * N + 2 * k + 2)])
        clocks.append([k])
    return cascade_components(system, states, clocks, [[b] for b in range(len(states))])
