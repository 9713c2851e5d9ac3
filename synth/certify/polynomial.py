r"""The polynomial form: the dense certificate with a network Lyapunov matrix polynomial in H.

The dense form of :mod:`synth.certify.dense` certifies a strongly connected block with a full
``6n x 6n`` network Lyapunov matrix ``P``: ``18n² + 3n`` unknowns, whose interior-point cost
grows like ``n⁶`` (8 followers: 6 s per solve; 11 followers: 30 s; 20: out of reach).  The modal
form of :mod:`synth.certify.spectral` needs only small LMIs but pays the eigenvector conditioning
``κ(V)²`` of a non-normal H, and fails on most directed graphs with cycles.  This form keeps the
dense theorem and restricts ``P`` to a family whose size does not depend on ``n``:

.. math::

    P(Z) = \sum_{a, b = 0}^{k} (H^a)^T H^b \otimes Z_{ab}
         = T^T (I_n \otimes Z) T, \qquad T = \begin{bmatrix} I \\ H \\ \vdots \\ H^k
           \end{bmatrix} \otimes I_6,

with one symmetric ``6(k+1) x 6(k+1)`` matrix ``Z = [Z_ab]`` (the ``degree`` ``k``, default 2:
``171`` unknowns for any ``n``), solved together with the per-link supplies and link LMIs of the
dense form.

Theorem (polynomial certificate)
--------------------------------
If ``Z ≻ 0`` and ``P = P(Z)`` satisfies conditions 1 and 2 of the dense theorem of
:mod:`synth.certify.dense` (the network LMI and every link LMI, with their per-link supplies),
the block is exponentially stable with rate α for every independent sampling of its links with
intervals at most ``τ_M``.

*Proof.* ``T`` has full column rank (its first block row is the identity), so
``x^T P x = (Tx)^T (I ⊗ Z)(Tx) >= λ_min(Z) ||Tx||² >= λ_min(Z) ||x||²``: ``P ≻ 0``, which is
condition 3 of the dense theorem; conditions 1 and 2 hold by hypothesis, and the dense theorem
gives the conclusion.  ∎

The certificate is therefore checked exactly as a dense one
(:func:`synth.certify.dense.verify_dense`): ``P(Z)`` is assembled in numpy from the solver's
``Z`` and every condition — ``P ≻ 0``, the network LMI, each link LMI — is re-verified with its
margin; the structure is how the certificate is found, not part of what is verified.

What the family contains.  For an undirected graph (H symmetric, ``H = V Λ V^T`` with V
orthogonal), ``P(Z) = (V ⊗ I) diag_k(X(μ_k)) (V ⊗ I)^T`` with
``X(μ) = [1, μ, …, μ^k] Z [1, μ, …, μ^k]^T``: a modal Lyapunov function whose matrices are a
polynomial of degree ``2k`` in the eigenvalue, with the modes coupled to the links exactly
(per-link supplies, phase terms) instead of through the modal form's tie.  For a directed graph
no eigenvector enters: no κ, and the form is as well defined for a defective H as for a normal
one.  ``P`` has the sparsity of ``(H^k)^T H^k`` (paths of length up to ``2k``); the network LMI,
``6n + L`` rows, is formed dense.

Measured (``benchmarks/bench_certify_scaling.py``; largest certified ``τ_M`` against the
synchronous periodic limit, per solve with CVXOPT): the 8-follower block of
``random_network(10, 2, 3)`` at (8, 0.8, 1) 0.52 × in 2 s per solve (dense form 0.58 × in
6 s), the 11-follower block of a 15-follower digraph at (6, 0.5, 1) 0.41 × in 3.6 s (dense
30 s; modal: not certified), a 20-follower block (62 links) 0.47 × in 17 s.  Degree 1 loses
about 0.05 of the ratio; a shared supply per link class halves the time and loses as much.

Routes measured and not kept (same blocks, same gains).  *Per-agent blocks*
(``P = blkdiag(P_i)``, the functional ``Σ_i d_i V_i`` of the issue, with the graph's sparsity):
infeasible at every ``τ_M`` on both cyclic blocks of ``random_network(10, 2, 0 | 3)`` at
(8, 0.8, 1) — as the monolithic per-follower structure is (:mod:`synth.certify.spectral`).  With
``P = D ⊗ P_0`` and ``P_0 B ∝ K^T`` the continuous-time condition reduces to
``c̄ σ > 1/2``, ``σ = λ_min(D^{-1/2}(DH + H^T D)D^{-1/2})``: the thesis's ``c̄ >= c̄_min`` in
another guise, far from ``c̄ = 1`` on these graphs.  *Degree 0* (``P = I ⊗ Z`` or ``D ⊗ Z``):
infeasible likewise.  *D-scaled powers* (``T^T (D ⊗ Z) T`` with ``D = diag(H^{-T}1 / H^{-1}1)``):
never better than ``D = I``, and 0.20 against 0.30 of the periodic limit on the 11-follower block.

Why CVXOPT.  Clarabel factors a dense block of the size of each semidefinite cone's vector
(``m(m+1)/2`` for an ``m``-row LMI) in every iteration, about ``m⁶`` operations, whatever the
number of unknowns; CVXOPT's semidefinite solver forms the Schur complement in the unknowns
(``O(u m³ + u² m²)`` for ``u`` unknowns), which is what a structured ``P`` with few unknowns
needs: 0.9 s against 9.4 s on the 8-follower block.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["DEFAULT_DEGREE", "POLYNOMIAL_ROWS_LIMIT", "Z_FLOOR", "powers", "polynomial_lyapunov",
           "polynomial_matrix", "unknowns"]

#: Degree ``k`` of the family (module docstring): 2 certified 0.05 more of the periodic limit
#: than 1 on the benchmark blocks, 3 no more than 2 at twice the time.
DEFAULT_DEGREE = 2
#: ``auto`` uses this form on blocks whose network LMI has at most this many rows
#: (``6n + L``): an 11-follower block with 35 links (101 rows) takes 3.6 s per solve, a
#: 20-follower block with 62 links (182 rows) 17 s, too slow for a bisection of 8 solves.
POLYNOMIAL_ROWS_LIMIT = 140
#: ``Z ⪰ Z_FLOOR I`` in the solver (the LMIs are homogeneous up to the supplies' ``ρ_l >= 1``;
#: this only keeps the solver away from a singular Z).  The verification asks ``P ≻ 0``.
Z_FLOOR = 1e-9


def powers(H: NDArray[np.float64], degree: int) -> list[NDArray[np.float64]]:
    """``[I, H, …, H^degree]``."""
    out = [np.eye(H.shape[0])]
    for _ in range(degree):
        out.append(H @ out[-1])
    return out


def unknowns(degree: int = DEFAULT_DEGREE) -> int:
    """Unknowns of ``Z`` (``s(s+1)/2``, ``s = 6(degree + 1)``), for any number of followers."""
    s = 6 * (degree + 1)
    return s * (s + 1) // 2


def polynomial_lyapunov(H: NDArray[np.float64], degree: int = DEFAULT_DEGREE
                        ) -> tuple[Any, Any]:
    """``(P, Z)``: the cvxpy expression ``P(Z)`` of the module docstring and its variable."""
    import cvxpy as cp

    Hk = powers(H, degree)
    Z = cp.Variable((6 * (degree + 1), 6 * (degree + 1)), symmetric=True)
    P: Any = 0
    for a in range(degree + 1):
        for b in range(degree + 1):
            P = P + cp.kron(Hk[a].T @ Hk[b], Z[6 * a:6 * a + 6, 6 * b:6 * b + 6])
    return P, Z


def polynomial_matrix(H: NDArray[np.float64], Z: NDArray[np.float64],
                      degree: int = DEFAULT_DEGREE) -> NDArray[np.float64]:
    """``P(Z)`` in numpy (the same sum; what the certificate records and the verifier checks)."""
    Z = (np.asarray(Z, dtype=float) + np.asarray(Z, dtype=float).T) / 2
    Hk = powers(H, degree)
    n = H.shape[0]
    P = np.zeros((6 * n, 6 * n))
    for a in range(degree + 1):
        for b in range(degree + 1):
            P += np.kron(Hk[a].T @ Hk[b], Z[6 * a:6 * a + 6, 6 * b:6 * b + 6])
    return (P + P.T) / 2
