"""The observer matrix P of (A.2), the controller matrix Q of (A.3), and the gains K_o, K_c.

For the double integrator (A.1) with state ``x = [r; v]`` (``r, v`` in R^m),

.. math::

    A = \\begin{pmatrix} 0 & I_m \\\\ 0 & 0 \\end{pmatrix},\\quad
    B = \\begin{pmatrix} 0 \\\\ I_m \\end{pmatrix},\\quad C = (I_m \\; 0),

the thesis uses the symmetric positive definite solutions of

.. math::

    P + A^T P + P A = C^T C \\qquad (A.2)

    Q + Q A + A^T Q = Q B B^T Q \\qquad (A.3)

and the gains ``K_o = P^{-1} C^T`` (Step 1 of Appendix A) and ``K_c = B^T Q``.  Both equations are
those of ``A + I/2``: (A.2) is the Lyapunov equation ``(A + I/2)^T P + P (A + I/2) = C^T C``,
which has a unique solution because the eigenvalues of ``A + I/2`` (both 1/2) never sum to
zero, and (A.3) is the algebraic Riccati equation
``(A + I/2)^T Q + Q (A + I/2) - Q B B^T Q = 0`` with zero state weight, which has several
solutions; the one the thesis needs is positive definite and stabilizing
(``A + I/2 - B B^T Q`` Hurwitz).  The equations are solved exactly for ``m = 1`` with sympy, every
solution is classified, and the general dimension follows from Kronecker products:
``P_m = P ⊗ I_m`` solves (A.2) for ``A ⊗ I_m``, ``C ⊗ I_m`` (and likewise for ``Q``).

The exact solutions are ``P = [[1, -1], [-1, 2]]``, ``Q = [[1, 1], [1, 2]]``,
``K_o = [2, 1]^T`` and ``K_c = [1, 2]``, as printed in Appendix A.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .exceptions import VerificationError

__all__ = [
    "ObserverControllerMatrices",
    "double_integrator",
    "solve_P",
    "solve_Q",
    "observer_controller_matrices",
    "crosscheck_scipy",
    "crosscheck_control",
]


def double_integrator(m: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The matrices ``A, B, C`` of (A.1) for dimension ``m`` (numpy arrays)."""
    eye = np.eye(m)
    A = np.kron(np.array([[0.0, 1.0], [0.0, 0.0]]), eye)
    B = np.kron(np.array([[0.0], [1.0]]), eye)
    C = np.kron(np.array([[1.0, 0.0]]), eye)
    return A, B, C


def _symbolic_system():
    import sympy as sp

    A = sp.Matrix([[0, 1], [0, 0]])
    B = sp.Matrix([[0], [1]])
    C = sp.Matrix([[1, 0]])
    return A, B, C


def _symmetric_unknowns(prefix):
    import sympy as sp

    a, b, c = sp.symbols(f"{prefix}11 {prefix}12 {prefix}22", real=True)
    return sp.Matrix([[a, b], [b, c]]), (a, b, c)


def _all_solutions(equations, unknowns):
    """Every (complex) solution of the three scalar equations of a symmetric 2 x 2 equation.

    ``sympy.solve_poly_system`` computes a lexicographic Groebner basis, so for a
    zero-dimensional system it returns all solutions (it refuses systems with infinitely many).
    """
    import sympy as sp

    polys = [equations[0, 0], equations[0, 1], equations[1, 1]]
    sols = sp.solve_poly_system(polys, *unknowns)
    if sols is None:
        raise VerificationError("the matrix equation has no isolated solutions")
    return [dict(zip(unknowns, sol)) for sol in sols]


def _classify(X, closed_loop):
    """Return the reasons (possibly none) why ``X`` is not the wanted solution."""
    import sympy as sp

    reasons = []
    if not X.is_symmetric():
        reasons.append("not symmetric")
    pd = X.is_positive_definite
    if pd is not True:
        reasons.append("not positive definite")
    if closed_loop is not None:
        eigs = closed_loop.eigenvals()
        if not all(sp.re(e).is_negative for e in eigs):
            reasons.append(f"not stabilizing (closed-loop eigenvalues {sorted(map(str, eigs))})")
    return reasons


@lru_cache(maxsize=1)
def solve_P() -> tuple[Any, tuple[Any, ...]]:
    """Solve (A.2) exactly.

    Returns
    -------
    P : sympy.Matrix
        The unique solution, rational, positive definite.
    solutions : tuple of (sympy.Matrix, tuple of str)
        Every solution found with the reasons it is rejected (empty for ``P``).
    """

    A, B, C = _symbolic_system()
    X, unknowns = _symmetric_unknowns("p")
    equations = X + A.T * X + X * A - C.T * C  # (A.2)
    sols = _all_solutions(equations, unknowns)
    classified = []
    for sol in sols:
        candidate = X.subs(sol)
        # the observer gain K_o = P^{-1} C^T must make A - K_o C Hurwitz
        K_o = candidate.inv() * C.T if candidate.det() != 0 else None
        loop = (A - K_o * C) if K_o is not None else None
        reasons = list(_classify(candidate, loop))
        if K_o is None:
            reasons.append("singular")
        classified.append((candidate, tuple(reasons)))
    accepted = [X for X, reasons in classified if not reasons]
    if len(accepted) != 1:
        raise VerificationError(f"(A.2) has {len(accepted)} admissible solutions, expected "
                                     "exactly one")
    return accepted[0], tuple(classified)


@lru_cache(maxsize=1)
def solve_Q() -> tuple[Any, tuple[Any, ...]]:
    """Solve (A.3) exactly and keep its positive definite, stabilizing solution.

    Returns
    -------
    Q : sympy.Matrix
        The admissible solution.
    solutions : tuple of (sympy.Matrix, tuple of str)
        Every real solution with the reasons it is rejected; for the double integrator these
        are ``0`` and ``diag(0, 1)`` (singular, not stabilizing) besides ``Q``.
    """
    import sympy as sp

    A, B, C = _symbolic_system()
    X, unknowns = _symmetric_unknowns("q")
    equations = X + X * A + A.T * X - X * B * B.T * X  # (A.3)
    sols = _all_solutions(equations, unknowns)
    classified = []
    for sol in sols:
        candidate = X.subs(sol)
        if not all(v.is_real for v in candidate):
            continue
        loop = A + sp.eye(2) / 2 - B * B.T * candidate  # Riccati closed loop of A + I/2
        classified.append((candidate, tuple(_classify(candidate, loop))))
    accepted = [X for X, reasons in classified if not reasons]
    if len(accepted) != 1:
        raise VerificationError(f"(A.3) has {len(accepted)} admissible solutions, expected "
                                     "exactly one")
    return accepted[0], tuple(classified)


@dataclass(frozen=True)
class ObserverControllerMatrices:
    """P, Q, K_o, K_c for dimension ``m`` (numpy) with their exact ``m = 1`` blocks (sympy).

    Attributes
    ----------
    m : int
    P, Q, K_o, K_c : ndarray
        ``P ⊗ I_m`` (2m x 2m), ``Q ⊗ I_m``, ``K_o ⊗ I_m`` (2m x m), ``K_c ⊗ I_m`` (m x 2m).
    P_exact, Q_exact, K_o_exact, K_c_exact : sympy.Matrix
        The exact ``m = 1`` blocks.
    rejected_Q : tuple of (sympy.Matrix, tuple of str)
        The other solutions of (A.3) and why they are rejected.
    """

    m: int
    P: np.ndarray
    Q: np.ndarray
    K_o: np.ndarray
    K_c: np.ndarray
    P_exact: object
    Q_exact: object
    K_o_exact: object
    K_c_exact: object
    rejected_Q: tuple

    def eigen_summary(self) -> dict[str, float]:
        """Extreme eigenvalues and norms used by the constants of Appendix A."""
        eP = np.linalg.eigvalsh(self.P)
        eQ = np.linalg.eigvalsh(self.Q)
        return {
            "lambda_min_P": float(eP[0]),
            "lambda_max_P": float(eP[-1]),
            "lambda_min_Q": float(eQ[0]),
            "lambda_max_Q": float(eQ[-1]),
            "K_o_norm": float(np.linalg.norm(self.K_o, 2)),
            "K_c_norm": float(np.linalg.norm(self.K_c, 2)),
        }


def _to_numpy(M):
    return np.array([[float(v) for v in row] for row in M.tolist()])


@lru_cache(maxsize=8)
def observer_controller_matrices(m: int = 1) -> ObserverControllerMatrices:
    """Return :class:`ObserverControllerMatrices` for dimension ``m``.

    The exact ``m = 1`` solutions of (A.2)–(A.3) are lifted with Kronecker products and
    checked against their defining equations in dimension ``m`` (residual below ``1e-12``;
    the entries are small integers, so any residual above rounding would be an error).

    Examples
    --------
    >>> mats = observer_controller_matrices(1)
    >>> bool(np.allclose(mats.K_o, [[2], [1]]) and np.allclose(mats.K_c, [[1, 2]]))
    True
    """
    P1, _ = solve_P()
    Q1, solutions = solve_Q()
    A1, B1, C1 = _symbolic_system()
    K_o1 = P1.inv() * C1.T
    K_c1 = B1.T * Q1
    eye = np.eye(m)
    P = np.kron(_to_numpy(P1), eye)
    Q = np.kron(_to_numpy(Q1), eye)
    K_o = np.kron(_to_numpy(K_o1), eye)
    K_c = np.kron(_to_numpy(K_c1), eye)
    A, B, C = double_integrator(m)
    residual_P = np.abs(P + A.T @ P + P @ A - C.T @ C).max()  # (A.2)
    residual_Q = np.abs(Q + Q @ A + A.T @ Q - Q @ B @ B.T @ Q).max()  # (A.3)
    if max(residual_P, residual_Q) > 1e-12:
        raise VerificationError(
                 f"Kronecker lift fails (A.2)/(A.3): residuals {residual_P}, {residual_Q}"
             )
    rejected = tuple((X, r) for X, r in solutions if r)
    return ObserverControllerMatrices(m, P, Q, K_o, K_c, P1, Q1, K_o1, K_c1, rejected)


def crosscheck_scipy(m: int = 1) -> float:
    """Solve (A.2)–(A.3) numerically with SciPy and return the largest deviation.

    Uses :func:`scipy.linalg.solve_continuous_lyapunov` on ``(A + I/2)^T`` and
    :func:`scipy.linalg.solve_continuous_are` on ``A + I/2`` with zero state weight.
    """
    from scipy import linalg

    A, B, C = double_integrator(m)
    shifted = A + np.eye(2 * m) / 2
    P = linalg.solve_continuous_lyapunov(shifted.T, C.T @ C)
    Q = linalg.solve_continuous_are(shifted, B, np.zeros((2 * m, 2 * m)), np.eye(m))
    mats = observer_controller_matrices(m)
    return float(max(np.abs(P - mats.P).max(), np.abs(Q - mats.Q).max()))


def crosscheck_control(m: int = 1) -> float:
    """Solve (A.2)–(A.3) numerically with python-control and return the largest deviation.

    ``control.lyap(F, W)`` solves ``F X + X F^T + W = 0``; with ``F = (A + I/2)^T`` and
    ``W = -C^T C`` that is (A.2).  ``control.care(F, B, Q)`` solves
    ``F^T X + X F - X B B^T X + Q = 0`` and returns the stabilizing solution; with
    ``F = A + I/2`` and ``Q = 0`` that is (A.3).
    """
    import control

    A, B, C = double_integrator(m)
    shifted = A + np.eye(2 * m) / 2
    P = control.lyap(shifted.T, -C.T @ C)
    Q, _, _ = control.care(shifted, B, np.zeros((2 * m, 2 * m)), np.eye(m))
    mats = observer_controller_matrices(m)
    return float(max(np.abs(np.asarray(P) - mats.P).max(), np.abs(np.asarray(Q) - mats.Q).max()))
