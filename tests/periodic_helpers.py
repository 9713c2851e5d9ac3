"""The exact periodic limit of a zero-order-hold loop, recomputed for the tests.

For ``ẋ = A x + B K x(t_k)`` sampled periodically with period ``h`` the state at the samples
obeys ``x_{k+1} = Φ(h) x_k`` with the ZOH monodromy

.. math:: Φ(h) = e^{Ah} + \\int_0^h e^{As}\\,ds\\; B K ,

read off the block exponential ``exp([[A, BK], [0, 0]] h) = [[e^{Ah}, ∫_0^h e^{As} ds BK],
[0, I]]`` (Van Loan).  The *periodic limit* is the first ``h`` at which ``ρ(Φ(h)) >= 1``: no
certificate for aperiodic sampling on ``(0, τ_M]`` can reach beyond it.  Everything is built
from ``A, B, K`` here, without :mod:`synth.certify.loop`, so it checks that module along with the
certificates.  ``benchmarks/bench_certify.py`` keeps a labelled copy (a script cannot import
``tests/``); ``tests/synth/test_certify.py`` checks that the two agree.
"""

import math

import numpy as np
from scipy.linalg import expm

__all__ = ["A_BENCH", "B_BENCH", "K_BENCH", "zoh_radius", "periodic_limit"]

#: The standard sampled-data benchmark ``ẋ = A x + B K x(t_k)`` (Fridman et al. 2004 and the
#: papers that followed it); its exact periodic limit is 1.729414 s.
A_BENCH = np.array([[0.0, 1.0], [0.0, -0.1]])
B_BENCH = np.array([[0.0], [0.1]])
K_BENCH = -np.array([[3.75, 11.5]])


def zoh_radius(A, B, K):
    """``h -> ρ(Φ(h))``, the spectral radius of the ZOH monodromy of the module docstring.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, p)
    K : array_like, shape (p, n)

    Returns
    -------
    callable
        ``radius(h) -> float``.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    BK = np.asarray(B, dtype=float).reshape(n, -1) @ np.asarray(K, dtype=float).reshape(-1, n)
    M = np.block([[A, BK], [np.zeros((n, 2 * n))]])

    def radius(h):
        E = expm(M * h)
        return float(max(abs(np.linalg.eigvals(E[:n, :n] + E[:n, n:]))))

    return radius


def periodic_limit(radius, hmax, steps, rtol=None):
    """Bracket ``(stable, unstable)`` of the first period at which ``radius(h) >= 1``.

    The grid ``hmax/steps, 2 hmax/steps, ..., hmax`` is scanned for its first unstable point
    ``unstable`` (``stable`` is the grid point before it); with ``rtol``, the bracket is then
    bisected until ``unstable - stable <= rtol * unstable``.

    Parameters
    ----------
    radius : callable
        ``h -> ρ(Φ(h))``, e.g. :func:`zoh_radius`.
    hmax : float
        Largest period screened.
    steps : int
        Number of grid points.
    rtol : float, optional
        Relative width to which the bracket is bisected (default: the grid step).

    Returns
    -------
    (float, float)
        ``(stable, unstable)``; ``(inf, inf)`` if every grid point is stable.
    """
    step = hmax / steps
    for hi in np.linspace(step, hmax, steps):
        if radius(hi) >= 1:
            break
    else:
        return math.inf, math.inf
    lo, hi = float(hi) - step, float(hi)
    while rtol is not None and hi - lo > rtol * hi:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if radius(mid) < 1 else (lo, mid)
    return lo, hi
