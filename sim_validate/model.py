"""The closed loop of Chapter 2 and §3.2 as data: links, their weights per topology, gains.

Semantics (shared by every simulator in this package)
-----------------------------------------------------
* Followers 1..N obey (2.9), ``ṙ_i = v_i``, ``v̇_i = u_i``; the leader 0 obeys (2.10) with the
  input ``u0(t)``.  Positions, velocities and inputs are in R^m.
* A *link* ``(i, j)`` means follower ``i`` receives follower ``j``'s position (``j = 0``: the
  leader; ``j = i``: ``i``'s own measurement).  Follower ``i`` runs one observer (2.18)–(2.19)
  (with the feed-forward ``ḟ_{j,v}`` of (3.6) for a formation) per link, with the predictor
  state ``p_ij(t) = exp(-2θ (t - t_k)) (r̂_ij(t_k) - r_j(t_k))``: ``ṗ_ij = -2θ p_ij`` between
  samples, and at each sampling instant ``t_k`` of the link the predictor restarts from the
  sampled output error, ``p_ij(t_k) = r̂_ij(t_k) - r_j(t_k)``; the observer state ``x̂_ij`` itself
  does not jump.  Observer estimates start at zero unless given.
* The control law is (2.17) (fixed topology), (2.30) (switching) or (3.7) (formation):
  ``u_i = ḟ_{i,v} - c̄ (λ² ρ_i + 2 λ ν_i)`` with
  ``ρ_i = Σ_j a_ij (r̂_ii - f_ir - r̂_ij + f_jr) + b_i (r̂_ii - f_ir - r̂_i0)`` and ``ν_i`` the
  same with velocities.  Equivalently ``u_i - ḟ_{i,v} = -c̄ Σ_l w_l (λ² r̂'_l + 2 λ v̂'_l)`` over
  the links ``l`` of ``i`` with weights ``w_(i,i) = Σ_j a_ij + b_i``, ``w_(i,j) = -a_ij``,
  ``w_(i,0) = -b_i`` and the formation coordinates ``x̂'_ij = x̂_ij - f_j`` (``f_0 = 0``).
* Switching (§2.5): on ``[t_l, t_{l+1})`` the graph ``σ(t)`` is active.  At a switching instant
  every link that becomes active is initialised by Assumption 27, ``x̂_ij(t_l) = x̂_jj(t_l)``
  (the leader sends its true state), and takes a sample at ``t_l``: its sampling sequence
  restarts there (``t_0^{ij} = t_l``).  Links that stay active keep their state and sequence;
  links that become inactive are no longer used (their observers are frozen).
"""

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from synth.certify.loop import link_weights
from synth.exceptions import InputError
from synth.graph import Network

__all__ = ["Gains", "LoopModel", "links_and_weights"]


@dataclass(frozen=True)
class Gains:
    """The tuning gains θ (observer), λ (controller) and c̄ (coupling), all > 0."""

    theta: float
    lam: float
    cbar: float

    def __post_init__(self) -> None:
        for name, value in (("theta", self.theta), ("lambda", self.lam), ("cbar", self.cbar)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise InputError(f"gain {name} must be a number, got {value!r}")
            if not np.isfinite(value) or value <= 0:
                raise InputError(f"gain {name} must be finite and > 0, got {value!r}")

    def as_dict(self) -> dict[str, float]:
        """``{"theta", "lambda", "cbar"}`` as floats."""
        return {"theta": float(self.theta), "lambda": float(self.lam), "cbar": float(self.cbar)}


def links_and_weights(network: Network) -> dict[tuple[int, int], float]:
    """The links of ``network`` with their weights ``w_l`` (see the module notes); the same
    table as :func:`synth.certify.loop.link_weights`, which the certificates use.

    Returns
    -------
    dict
        ``{(i, j): w}`` with 1-based followers and the leader 0.
    """
    return link_weights(network)


class LoopModel:
    """Links, weights and gains of the closed loop over one or several topologies.

    Parameters
    ----------
    networks : sequence of Network
        One network (fixed topology) or the graphs of a switching set (same N).
    gains : Gains

    Attributes
    ----------
    N : int
    links : list of (int, int)
        The union of the links of every topology, sorted.
    weights : ndarray, shape (n_modes, n_links)
        ``w_l`` per topology (0 where the link is inactive; self links are always active).
    active : ndarray of bool, shape (n_modes, n_links)
    receivers, senders : ndarray of int, shape (n_links,)
    """

    def __init__(self, networks: Iterable[Network], gains: Gains) -> None:
        networks = list(networks)
        if not networks:
            raise InputError("no network given")
        Ns = {n.N for n in networks}
        if len(Ns) != 1:
            raise InputError("the graphs of a switching set must have the same followers")
        self.networks = networks
        self.N = networks[0].N
        self.gains = gains
        per_mode = [links_and_weights(n) for n in networks]
        self.links = sorted(set().union(*per_mode))
        self.index = {link: k for k, link in enumerate(self.links)}
        L = len(self.links)
        self.weights = np.zeros((len(networks), L))
        self.active = np.zeros((len(networks), L), dtype=bool)
        for p, w in enumerate(per_mode):
            for link, value in w.items():
                self.weights[p, self.index[link]] = value
                self.active[p, self.index[link]] = True
        self.receivers = np.array([i for i, _ in self.links], dtype=np.int64)
        self.senders = np.array([j for _, j in self.links], dtype=np.int64)

    @property
    def n_modes(self) -> int:
        """The number of topologies."""
        return len(self.networks)

    @property
    def n_links(self) -> int:
        """The number of links (over every topology)."""
        return len(self.links)

    def links_of_mode(self, mode: int = 0) -> list[tuple[int, int]]:
        """The links active in topology ``mode``."""
        return [link for link, on in zip(self.links, self.active[mode]) if on]
