r"""Collision avoidance without Theorem 42: a certified tube around every formation slot.

Theorem 42 (collision-free formation tracking under the repulsion (3.15)) is not established
(erratum E-D.11).  This module certifies what can be certified soundly, for a formation whose
slots keep their mutual distances (constant offsets, or the rigid rotation of §3.2.3.2)
tracked by the linear law (3.7) without repulsion.

The reduction (Appendix C, E-C.2; :mod:`synth.formation`): the formation errors
``e_i = x_i - x_0 - f_i`` and the observers' errors obey exactly the consensus loop
(2.17)–(2.19) of the same graph and gains, per coordinate of the plane
(:func:`synth.certify.loop.consensus_loop`, ``ξ = [e; x̃]``), driven by the leader's input ``u_0``
only.

Theorem (tube)
--------------
Let a certificate of :func:`synth.certify.search.certify` hold for the whole loop with rate
``α >= 0``
— ``V̇ + 2αV <= μ ||u_0||²`` between samples (``μ = 0`` for a leader without input), V not
increasing at samples, ``V >= ξ^T P ξ`` — and let every link take its first sample at
``t = 0`` ((2.11): the Wirtinger terms of V vanish then, ``V(0) = Σ_d ξ_d(0)^T P ξ_d(0)`` over
the coordinates d).  With ``||u_0(t)|| <= δ_0``,

.. math:: V(t) <= \bar V = \max\{V(0), μ δ_0^2 / (2α)\} \quad (t >= 0),

and, by Cauchy–Schwarz, every follower's position stays within
``ρ_i = sqrt(s_i \bar V)`` of its slot ``x_0 + f_i``, ``s_i = (P^{-1})_{r_i r_i}`` (the
position entry of ``e_i``).  Hence every pair of agents (the leader at its own position, slot
offset 0) keeps the distance

.. math:: d_{ij}(t) >= ||f_i - f_j|| - ρ_i - ρ_j \quad (t >= 0)

(the slot distance ``||f_i - f_j||`` being the same at every instant)

**in the loop without repulsion**.  Where that bound exceeds the detection radius ``R`` for every
pair, no follower ever senses another within ``R``: the repulsion of (3.15) is zero along the
whole trajectory, the loop with repulsion *is* the linear loop, and the bound holds for it too.
So a scenario is certified collision-free when the smallest bound exceeds ``R`` (with
repulsion) or ``2r`` (without). ∎

The bound is sufficient, not necessary: it charges every agent its worst deviation at once, at
all times, so initial errors of the order of the slot spacing (the thesis's §3.3 scenarios
start far from their slots, with observers at zero) leave it negative — "not certified", with
the numbers.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .cache import LRUCache
from .certify import CertificateStatus, certify, input_certificates
from .certify.loop import consensus_loop
from .exceptions import InputError

if TYPE_CHECKING:
    from .graph import Network

__all__ = ["TubeCertificate", "tube_certificate"]

#: Whole-loop certificates of :func:`_loop_certificate` by loop content
#: (:meth:`~synth.certify.loop.SampledDataSystem.signature`), ``τ_M``, ``τ_m``, ``δ_0 > 0`` and
#: method.  The scenarios of one loop share one (§3.3.3's square and circle, with and without
#: repulsion, differ only in the initial state, the offsets and the radii), and a certificate
#: does not depend on the solves before it (:func:`synth.certify.split._solve_fresh`), so a
#: cached one is the one a new search would find.  Measured: the input-to-state search of the
#: §3.3.3 loop takes 14 s (16 LMI solves); notebook 05 asks for it four times.
#: Eight loops are kept (the least recently used is dropped beyond them).
_LOOP_CACHE: LRUCache[tuple[Any, Any, Any]] = LRUCache(8)

@dataclass
class TubeCertificate:
    """The outcome of :func:`tube_certificate`.

    Attributes
    ----------
    certified : bool
        Collision-free certified (the smallest pair bound exceeds ``threshold``).
    status : str
    threshold : float
        ``R`` with repulsion, ``2r`` without.
    radii : ndarray or None
        ``ρ_i`` per follower (m): the certified distance from its slot, for all t >= 0.
    min_distance_bound : float or None
        The smallest pair bound (m); negative when the tube proves nothing.
    pair : tuple or None
        The agents (0 the leader) of that bound.
    V0, V_bar, mu, alpha : float or None
        The functional at 0, its certified bound, and the certificate's constants.
    method : str
    margin : float or None
        The verified margin of the loop certificate.
    outcome : synth.certify.outcome.CertificateStatus
        Derived from ``certified`` when not given.
    """

    certified: bool
    status: str
    threshold: float
    radii: np.ndarray | None = field(default=None, repr=False)
    min_distance_bound: float | None = None
    pair: tuple | None = None
    V0: float | None = None
    V_bar: float | None = None
    mu: float | None = None
    alpha: float | None = None
    method: str = "wirtinger"
    margin: float | None = None
    outcome: CertificateStatus | None = None

    def __post_init__(self):
        if self.outcome is None:
            self.outcome = (CertificateStatus.CERTIFIED if self.certified
                            else CertificateStatus.NOT_CERTIFIED)

    def describe(self) -> str:
        if self.certified:
            return (f"collision-free: certified (distance >= {self.min_distance_bound:.4g} m "
                    f"> {self.threshold:g} m, every agent within {np.max(self.radii):.4g} m of "
                    f"its slot)")
        return f"collision-free: not certified ({self.status})"

    def as_dict(self) -> dict[str, Any]:
        def num(x):
            return None if x is None or not math.isfinite(x) else float(x)

        return {"certified": self.certified, "status": self.status,
                "threshold": self.threshold, "min_distance_bound": num(self.min_distance_bound),
                "pair": None if self.pair is None else list(self.pair),
                "radii": None if self.radii is None else [float(v) for v in self.radii],
                "V0": num(self.V0), "V_bar": num(self.V_bar), "mu": num(self.mu),
                "alpha": num(self.alpha), "method": self.method, "margin": num(self.margin)}


def _matrix(name, value, rows, cols):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (rows, cols) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite {rows} x {cols} array, got shape "
                         f"{arr.shape}")
    return arr


def _loop_certificate(system, tau_M, tau_m, delta0, method):
    """The whole-loop certificate the tube rests on: ``(certificate, alpha, mu)``, the α = 0 one
    when ``δ_0 = 0``, else the input-to-state one of :func:`synth.certify.search.input_certificates`
    with the smallest ``μ/(2α)`` (each computed once per loop: :data:`_LOOP_CACHE`)."""
    key = (system.signature(), float(tau_M), float(tau_m), delta0 > 0, method)
    return _LOOP_CACHE.get(key, lambda: _search_loop_certificate(system, tau_M, tau_m, delta0,
                                                                 method))


def _search_loop_certificate(system, tau_M, tau_m, delta0, method):
    if delta0 == 0:
        cert = certify(system, tau_M, tau_m, method, 0.0)
        return (cert, 0.0, 0.0) if cert.certified else (None, None, None)
    _, _, pairs = input_certificates(system, tau_M, tau_m, method)
    if not pairs:
        return None, None, None
    a, c = min(pairs, key=lambda pair: pair[1].mu / pair[0])  # the first of equal ones
    return c, a, float(c.mu)


def tube_certificate(network: Network, theta: float, lam: float, cbar: float, tau_M: float,
                     tau_m: float, e0: ArrayLike, xt0: ArrayLike, offsets: ArrayLike, R: float,
                     r: float, repulsion: bool = True, delta0: float = 0.0,
                     method: str = "wirtinger") -> TubeCertificate:
    """Certify a constant-formation scenario collision-free (module docstring).

    Parameters
    ----------
    network : Network
    theta, lam, cbar, tau_M, tau_m : float
    e0 : array, shape (N, 2, m)
        Initial formation errors ``(r_i - r_0 - f_i, v_i - v_0)`` per follower.
    xt0 : array, shape (L, 2, m)
        Initial observer errors ``(r_j - r̂_l, v_j - v̂_l)`` per link, in the order of
        :func:`synth.certify.loop.consensus_loop` (sorted ``(receiver, sender)``).
    offsets : array, shape (N, m)
        The formation offsets ``f_{i,r}`` at t = 0; their mutual distances (and their distances
        to the leader, ``||f_{i,r}||``) must not change with time (constant offsets, or a rigid
        rotation about the leader), which the caller guarantees.
    R, r : float
        Detection radius and safety radius (``R > 2r > 0``).
    repulsion : bool
        Whether the scenario runs the repulsion (3.15) (threshold R) or not (threshold 2r).
    delta0 : float
        Bound on the leader's input ``||u_0(t)||``.
    """
    if not (math.isfinite(R) and math.isfinite(r) and r > 0 and R > 2 * r):
        raise InputError(f"collision radii: need R > 2r > 0, got R = {R!r}, r = {r!r}")
    if not (math.isfinite(delta0) and delta0 >= 0):
        raise InputError(f"delta0 must be finite and >= 0, got {delta0!r}")
    N = network.N
    f = np.asarray(offsets, dtype=float)
    if f.ndim != 2 or f.shape[0] != N or not np.all(np.isfinite(f)):
        raise InputError(f"formation offsets must be a finite {N} x m array, got shape "
                         f"{f.shape}")
    m = f.shape[1]
    system = consensus_loop(network, theta, lam, cbar, structure="full")
    L = system.L
    e0 = np.asarray(e0, dtype=float)
    xt0 = np.asarray(xt0, dtype=float)
    if e0.shape != (N, 2, m) or xt0.shape != (L, 2, m) or not (
            np.all(np.isfinite(e0)) and np.all(np.isfinite(xt0))):
        raise InputError(f"initial errors must be finite arrays of shapes ({N}, 2, {m}) and "
                         f"({L}, 2, {m}), got {e0.shape} and {xt0.shape}")
    threshold = float(R if repulsion else 2 * r)
    cert, alpha, mu = _loop_certificate(system, tau_M, tau_m, delta0, method)
    if cert is None:
        return TubeCertificate(False, f"the loop is not certified at tau_M = {tau_M:g} s "
                               f"with method {method!r}", threshold, method=method)
    P = cert.values["P"]
    P = (P + P.T) / 2
    # ξ_d = [e_1; ...; e_N; x̃_1; ...; x̃_L] per coordinate d (consensus_loop's order)
    V0 = 0.0
    for d in range(m):
        xi = np.concatenate([e0[:, :, d].reshape(-1), xt0[:, :, d].reshape(-1)])
        V0 += float(xi @ P @ xi)
    V_bar = max(V0, mu * delta0**2 / (2 * alpha)) if delta0 > 0 else V0
    Pinv_diag = np.diag(np.linalg.inv(P))
    radii = np.sqrt(np.maximum(Pinv_diag[[2 * i for i in range(N)]], 0.0) * V_bar)
    slots = np.vstack([np.zeros((1, m)), f])          # agent 0 is the leader
    rho = np.concatenate([[0.0], radii])
    bound, pair = math.inf, None
    for a, b in itertools.combinations(range(N + 1), 2):
        value = float(np.linalg.norm(slots[a] - slots[b]) - rho[a] - rho[b])
        if value < bound:
            bound, pair = value, (a, b)
    ok = bound > threshold
    what = "R (the repulsion never acts)" if repulsion else "2r"
    status = ("certified" if ok else
              f"the smallest pair bound {bound:.4g} m (agents {pair[0]} and {pair[1]}) is not "
              f"above {what} = {threshold:g} m: every agent within "
              f"{np.max(radii):.4g} m of its slot, V(0) = {V0:.4g}")
    return TubeCertificate(ok, status, threshold, radii, bound, pair, V0, V_bar,
                           mu, alpha, method, cert.margin)
