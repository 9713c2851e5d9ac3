"""The clock-dependent method ``"clock"`` for one clock: ``V = ζ^T 𝒫(d) ζ`` with ``𝒫``
piecewise linear on a uniform grid of ``segments`` intervals of ``[0, τ_M]`` (``d`` the time to
the next instant); its LMIs for the solver and their re-verification in numpy.

The conditions (package docstring, :mod:`synth.certify`): ``𝒫(d_j) ≻ 0`` at every node; the
flow ``-𝒫' + He(𝒫 M) + 2α𝒫 ≺ 0`` at both ends of every segment; the jump ``J 𝒫(h) J ⪯ 𝒫(0)``
at the nodes from the one at or below ``τ_m`` (:func:`_jump_first_node`), with the ``ξz`` block
of ``𝒫(0)`` fixed to zero when that node is node 0.

Reference: C. Briat, Automatica 49(11), 2013 (the package docstring, :mod:`synth.certify`).
"""

from __future__ import annotations

import numpy as np

from .checks import (
    _finite_matrix,
    _Malformed,
    negative_definite,
    positive_definite,
    verdict,
)
from .lmi import _STRICT

__all__: list[str] = []


def _jump_first_node(tau_M, tau_m, segments):
    """The first grid node of the clock method's jump condition: the node at or below ``τ_m``
    (node 0 when ``τ_m < τ_M / K``).  The quotient is rounded down (the factor ``1 - 1e-12``
    moves a ``τ_m`` within rounding of a node to the node below it): a lower first node only
    asks for more."""
    return max(0, int(np.floor(tau_m / (tau_M / segments) * (1 - 1e-12))))


def _clock_problem(system, par, segments):
    """The clock-dependent function 𝒫(d), piecewise linear on ``segments`` intervals."""
    import cvxpy as cp

    n, p = system.n, system.p
    m = n + p
    M = system.flow
    J = system.reset(0)
    Ps = [cp.Variable((m, m), symmetric=True) for _ in range(segments + 1)]
    # nodes d_j = j τ / K: P_j at d_j; slope (P_{j+1} - P_j) K / τ -> multiply the flow LMI by
    # τ/K (positive) to keep it affine in the parameters: -(P_{j+1} - P_j) + (τ/K)(He(P M)+2αP)
    h = par["tau"]  # stands for τ/K (set in _set)
    # P_j ≻ 0, normalised to P_j ⪰ I (every condition is homogeneous in 𝒫): V >= ||ζ||²
    cons = [Pj >> np.eye(m) for Pj in Ps]
    strict = _STRICT * np.eye(m)
    for j in range(segments):
        for Pk in (Ps[j], Ps[j + 1]):
            # (τ/K)(He(P M) + 2αP), with (τ/K)·2α one parameter so that the problem stays DPP
            # (compiled once, re-solved with new parameter values)
            X = -(Ps[j + 1] - Ps[j]) + h * (Pk @ M + M.T @ Pk) + par["h_two_alpha"] * Pk
            cons.append((X + X.T) / 2 << -h * strict)
    jump_nodes = cp.Parameter(segments + 1, nonneg=True)  # 1 from the node at or below τ_m
    for j in range(1, segments + 1):
        # J P(d_j) J ⪯ P(0) for d_j >= τ_m (nodes below τ_m exempt), strict with the solver's
        # margin so that the verification can prove it (it is checked as J P J - P(0) ≺ 0)
        X = J @ Ps[j] @ J - Ps[0]
        cons.append(jump_nodes[j] * ((X + X.T) / 2 + strict) << 0)
    # node 0 (τ_m < τ_M / K: intervals shorter than the first segment): J P(0) J ⪯ P(0) holds
    # exactly when the ξz block of P(0) is zero (J P J - P = [[0, -P_ξz], [-P_zξ, -P_zz]])
    cons.append(jump_nodes[0] * Ps[0][:n, n:] == 0)
    return {"problem": cp.Problem(cp.Minimize(0), cons), "Ps": Ps, "par": par, "m": m,
            "jump": jump_nodes, "segments": segments, "method": "clock", "with_input": False}


def _set_clock(built, tau_M, tau_m, alpha):
    """Set the Parameters of the clock problem for ``(τ_M, τ_m, α)``."""
    par = built["par"]
    K = built["segments"]
    par["tau"].value = tau_M / K
    par["two_alpha"].value = 2 * alpha
    par["h_two_alpha"].value = tau_M / K * 2 * alpha
    # J P(h) J ⪯ P(0) for h in [τ_m, τ_M]: P is affine on each segment, so it suffices at
    # the nodes from the one at or below τ_m up to τ_M (node 0 included when τ_m < τ_M/K)
    mask = np.zeros(K + 1)
    mask[_jump_first_node(tau_M, tau_m, K):] = 1.0
    built["jump"].value = mask


def _clock_solution(built):
    """The solver's node matrices (``P_nodes`` of :func:`synth.certify.verify.verify_values`),
    or None when one is missing."""
    Ps = [P.value for P in built["Ps"]]
    if any(P is None for P in Ps):
        return None
    return {"P_nodes": [np.array(P, dtype=float) for P in Ps]}


def _verify_clock(system, values, tau_M, tau_m, alpha):
    if system.L != 1:
        raise _Malformed(f"the clock certificate is for one clock, the system has {system.L}")
    n, p = system.n, system.p
    m = n + p
    Ps = [_finite_matrix(P, (m, m), f"P(d_{j})") for j, P in enumerate(values["P_nodes"])]
    K = len(Ps) - 1
    if K < 1:
        raise _Malformed("the clock certificate needs at least two nodes")
    Ps = [(P + P.T) / 2 for P in Ps]
    first = _jump_first_node(tau_M, tau_m, K)
    if first == 0:  # the structural zero that makes J P(0) J ⪯ P(0) exact
        Ps[0] = Ps[0].copy()
        Ps[0][:n, n:] = 0.0
        Ps[0][n:, :n] = 0.0
    h = tau_M / K
    M = system.flow
    J = system.reset(0)
    fro = np.linalg.norm
    nM = float(fro(M))
    norms = [float(fro(P)) for P in Ps]
    checks = [positive_definite(f"P(d_{j}) positive definite", P) for j, P in enumerate(Ps)]
    for j in range(K):
        slope = (Ps[j + 1] - Ps[j]) / h
        for k in (j, j + 1):
            X = -slope + Ps[k] @ M + M.T @ Ps[k] + 2 * alpha * Ps[k]
            scale = (norms[j] + norms[j + 1]) / h + 2 * norms[k] * (nM + alpha)
            checks.append(negative_definite(f"flow LMI on segment {j + 1} at node {k}", X,
                                            scale))
    for j in range(max(first, 1), K + 1):
        checks.append(negative_definite(f"jump at node {j}", J @ Ps[j] @ J - Ps[0],
                                        norms[j] + norms[0]))
    return verdict(checks, {"P_nodes": Ps})
