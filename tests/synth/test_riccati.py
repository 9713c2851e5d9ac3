"""P of (A.2), Q of (A.3), K_o and K_c: exact, unique where claimed, cross-checked."""

import numpy as np
import pytest
import sympy as sp

from synth.riccati import (
    crosscheck_control,
    crosscheck_scipy,
    double_integrator,
    observer_controller_matrices,
    solve_P,
    solve_Q,
)


def test_P_exact_and_unique():
    P, solutions = solve_P()
    assert P == sp.Matrix([[1, -1], [-1, 2]])
    assert len(solutions) == 1  # (A.2) is linear with a unique solution
    A, _, C = sp.Matrix([[0, 1], [0, 0]]), None, sp.Matrix([[1, 0]])
    assert P + A.T * P + P * A - C.T * C == sp.zeros(2, 2)
    assert all(isinstance(v, sp.Integer) for v in P)


def test_Q_exact_and_the_other_solutions_rejected():
    Q, solutions = solve_Q()
    assert Q == sp.Matrix([[1, 1], [1, 2]])
    rejected = {tuple(X): reasons for X, reasons in solutions if reasons}
    # the real solutions of (A.3) besides Q: 0 and diag(0, 1), both singular
    assert set(rejected) == {(0, 0, 0, 0), (0, 0, 0, 1)}
    assert all("not positive definite" in r for r in rejected.values())
    A, B = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([[0], [1]])
    for X, _ in solutions:  # every reported solution really solves (A.3)
        assert X + X * A + A.T * X - X * B * B.T * X == sp.zeros(2, 2)


def test_gains_as_printed_in_appendix_A():
    mats = observer_controller_matrices(1)
    assert mats.K_o_exact == sp.Matrix([[2], [1]])  # K_o = [2 1]^T
    assert mats.K_c_exact == sp.Matrix([[1, 2]])  # K_c = (1 2)
    # the closed loops are -1 (double): A - K_o C and A - B K_c
    A, B, C = double_integrator(1)
    for M in (A - mats.K_o @ C, A - B @ mats.K_c):
        assert np.allclose(np.linalg.eigvals(M), [-1, -1], atol=1e-7)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_kronecker_lift(m):
    mats = observer_controller_matrices(m)
    A, B, C = double_integrator(m)
    P, Q = mats.P, mats.Q
    assert np.abs(P + A.T @ P + P @ A - C.T @ C).max() == 0  # integers: exact
    assert np.abs(Q + Q @ A + A.T @ Q - Q @ B @ B.T @ Q).max() == 0
    assert np.allclose(mats.K_o, np.linalg.solve(P, C.T), atol=1e-15)
    assert np.array_equal(mats.K_c, B.T @ Q)
    e = mats.eigen_summary()
    # eigenvalues of [[1, -1], [-1, 2]] and [[1, 1], [1, 2]]: (3 -+ sqrt 5)/2, norms sqrt 5
    assert e["lambda_min_P"] == pytest.approx((3 - 5**0.5) / 2, rel=1e-14)
    assert e["lambda_max_Q"] == pytest.approx((3 + 5**0.5) / 2, rel=1e-14)
    assert e["K_o_norm"] == pytest.approx(5**0.5, rel=1e-14)
    assert e["K_c_norm"] == pytest.approx(5**0.5, rel=1e-14)


@pytest.mark.parametrize("m", [1, 2])
def test_crosscheck_python_control(m):
    # python-control's lyap/care against the exact sympy solution: agreement to 1e-10
    # (both solvers are backward stable on a 2m x 2m problem with O(1) entries)
    assert crosscheck_control(m) < 1e-10


@pytest.mark.parametrize("m", [1, 2])
def test_crosscheck_scipy(m):
    assert crosscheck_scipy(m) < 1e-10
