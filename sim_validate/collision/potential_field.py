"""The artificial potential of §3.3.2: (3.11)–(3.14).

Conventions
-----------
Agents are indexed ``0..N`` with the leader at index 0, as in the rest of :mod:`sim_validate`;
``r_ij = r_i - r_j`` is the *true* relative position of agents i and j, which follower i senses
directly within the detection radius ``R`` (Assumption 38) — the repulsion does not use the
observers' estimates.  ``r`` is the radius of the safety disc around each agent, so two agents
touch at the distance ``2r``; the thesis requires ``R > 2r``.

The potential (3.11) and what it really does
--------------------------------------------
With ``d = ||r_ij||``,

.. math:: q_{ij} = \\Big(\\min\\Big\\{0, \\frac{d^2 - R^2}{d^2 - 4r^2}\\Big\\}\\Big)^2 .

* ``2r < d < R``: the fraction is negative and ``q_ij > 0``;
* ``d >= R``: the fraction is ``>= 0`` and ``q_ij = 0``;
* ``d -> 2r+``: ``q_ij -> +inf`` (the singularity is at the *contact* distance ``2r``, not at
  ``d -> r`` as the text of §3.3.2 and the end of Appendix D say);
* ``d < 2r``: numerator and denominator are both negative, the fraction is positive and
  ``q_ij = 0`` again — a pair that is already closer than ``2r`` feels no repulsion at all.

:func:`potential` returns ``inf`` exactly at ``d = 2r`` (the limit from above) and the formula
elsewhere, including the zero region ``d < 2r``; :func:`gradient` is zero outside
``2r < d < R`` (at ``d = 2r`` it is undefined and also returned as zero, see its Notes).
"""

import itertools
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ScenarioError
from ..scenario import check_radii

__all__ = ["potential", "gradient", "repulsion", "make_repulsion", "pairwise_distances",
           "total_potential", "ExtraAcceleration"]

#: ``extra(t, r_all, v_all) -> (N, m)``: an acceleration added to the followers' inputs, as
#: ``sim_validate.simulate.simulate(..., extra_acceleration=extra)`` takes it.
ExtraAcceleration = Callable[[float, NDArray[np.float64], NDArray[np.float64]],
                             NDArray[np.float64]]


def _squared_norms(r_ij):
    r_ij = np.asarray(r_ij, dtype=float)
    if r_ij.ndim == 0:
        raise ScenarioError("relative positions must have a last axis of m components")
    return r_ij, np.sum(r_ij**2, axis=-1)


def potential(r_ij: ArrayLike, R: float, r: float) -> NDArray[np.float64]:
    """The potential ``q_ij`` of (3.11) for relative positions ``r_ij = r_i - r_j``.

    .. math:: q_{ij} = \\Big(\\min\\Big\\{0,
              \\frac{\\|r_{ij}\\|^2 - R^2}{\\|r_{ij}\\|^2 - 4r^2}\\Big\\}\\Big)^2

    Parameters
    ----------
    r_ij : array_like, shape (..., m)
        Relative positions.
    R, r : float
        Detection radius and safety radius (``R > 2r``, see :func:`check_radii`).

    Returns
    -------
    ndarray, shape (...)
        ``q_ij``: positive for ``2r < ||r_ij|| < R``, zero for ``||r_ij|| >= R``, ``inf`` at
        ``||r_ij|| = 2r`` and — as the formula is printed — zero again for ``||r_ij|| < 2r``.

    Notes
    -----
    The thesis states that ``q_ij`` tends to infinity as the distance tends to ``r``; the
    formula's singularity is at ``2r`` (where the denominator vanishes), and below ``2r`` the
    minimum with 0 removes the potential altogether.  This function implements the printed
    formula, it does not "repair" the region ``||r_ij|| < 2r``.

    References
    ----------
    Ajwad (2020), eq. (3.11), §3.3.2.

    Examples
    --------
    >>> import numpy as np
    >>> q = potential([[3.0, 0.0], [1.0, 0.0], [0.5, 0.0], [0.2, 0.0]], 2.0, 0.25)
    >>> bool(q[0] == 0 and q[1] > 0 and np.isinf(q[2]) and q[3] == 0)
    True
    """
    R, r = check_radii(R, r)
    _, d2 = _squared_norms(r_ij)
    den = d2 - 4 * r**2
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = (d2 - R**2) / den
    q = np.minimum(0.0, ratio) ** 2  # eq. (3.11)
    return np.where(den == 0, np.inf, q)


def gradient(r_ij: ArrayLike, R: float, r: float) -> NDArray[np.float64]:
    """The gradient ``∂q_ij/∂r_i`` of (3.12) (as a vector of the shape of ``r_ij``).

    .. math:: \\frac{\\partial q_{ij}}{\\partial r_i}^T =
              \\frac{4(\\|r_{ij}\\|^2 - R^2)(R^2 - 4r^2)}{(\\|r_{ij}\\|^2 - 4r^2)^3}\\, r_{ij}
              \\quad (2r < \\|r_{ij}\\| < R), \\qquad 0 \\text{ otherwise.}

    Parameters
    ----------
    r_ij : array_like, shape (..., m)
        Relative positions ``r_i - r_j``.
    R, r : float
        Detection radius and safety radius.

    Returns
    -------
    ndarray, shape (..., m)
        The gradient; ``∂q_ij/∂r_j = -∂q_ij/∂r_i`` (3.13).

    Notes
    -----
    The thesis prints the case ``2r <= ||r_ij|| <= R``; at ``||r_ij|| = R`` both branches give
    0, and at ``||r_ij|| = 2r`` the gradient does not exist (the potential is infinite), so the
    open interval is used and 0 is returned at the singular distance.  For ``||r_ij|| < 2r``
    the printed potential is identically zero, so its gradient is 0 there too.

    References
    ----------
    Ajwad (2020), eqs. (3.12)–(3.13).

    Examples
    --------
    >>> import numpy as np
    >>> x, h = np.array([1.0, 0.3]), 1e-6
    >>> fd = [(potential(x + h * e, 2, 0.25) - potential(x - h * e, 2, 0.25)) / (2 * h)
    ...       for e in np.eye(2)]
    >>> bool(np.allclose(gradient(x, 2, 0.25), fd, rtol=1e-6))
    True
    """
    R, r = check_radii(R, r)
    r_ij, d2 = _squared_norms(r_ij)
    inside = (d2 > 4 * r**2) & (d2 < R**2)
    den = np.where(inside, d2 - 4 * r**2, 1.0)
    factor = np.where(inside, 4 * (d2 - R**2) * (R**2 - 4 * r**2) / den**3, 0.0)  # eq. (3.12)
    return np.asarray(factor[..., None] * r_ij, dtype=float)


def repulsion(positions: ArrayLike, R: float, r: float,
              include_leader: bool = True) -> NDArray[np.float64]:
    """The repulsion inputs ``u_i^r = -Σ_{j=0, j≠i}^N ∂q_ij/∂r_i`` of (3.14).

    Parameters
    ----------
    positions : array_like, shape (N + 1, m)
        True positions, index 0 the leader.
    R, r : float
        Detection radius and safety radius.
    include_leader : bool
        Include the terms ``j = 0`` (the leader as an obstacle), as (3.14) does; ``False``
        keeps only follower–follower terms (then ``Σ_i u_i^r = 0``, Newton's third law).

    Returns
    -------
    ndarray, shape (N, m)
        ``u_i^r`` for the followers ``i = 1..N`` (the leader is not repelled: (3.15) changes
        the followers' inputs only).

    References
    ----------
    Ajwad (2020), eqs. (3.14)–(3.15).

    Examples
    --------
    >>> import numpy as np
    >>> u = repulsion([[9.0, 9.0], [0.0, 0.0], [1.0, 0.0]], 2, 0.25)
    >>> bool(u[0, 0] < 0 < u[1, 0] and np.allclose(u.sum(axis=0), 0))
    True
    """
    R, r = check_radii(R, r)
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[0] < 2:
        raise ScenarioError(f"positions must have shape (N + 1, m) with N >= 1, got "
                            f"{pos.shape}")
    diff = pos[1:, None, :] - pos[None, :, :]  # r_ij = r_i - r_j, i = 1..N, j = 0..N
    grads = gradient(diff, R, r)
    grads[np.arange(pos.shape[0] - 1), np.arange(1, pos.shape[0])] = 0.0  # j ≠ i
    if not include_leader:
        grads[:, 0] = 0.0
    return -grads.sum(axis=1)  # eq. (3.14)


def make_repulsion(R: float, r: float, include_leader: bool = True) -> ExtraAcceleration:
    """An ``extra_acceleration`` adding the repulsion (3.14) to the formation law, as in (3.15).

    Parameters
    ----------
    R, r : float
        Detection radius and safety radius (validated here, once).
    include_leader : bool
        See :func:`repulsion`.

    Returns
    -------
    callable
        ``extra(t, r_all, v_all) -> (N, m)`` for
        ``sim_validate.simulate.simulate(scenario, method="ode", extra_acceleration=extra)``;
        ``r_all, v_all`` have shape (N + 1, m) with the leader at index 0.

    Examples
    --------
    >>> import numpy as np
    >>> extra = make_repulsion(2, 0.25)
    >>> pos = np.array([[9.0, 9.0], [0.0, 0.0], [1.0, 0.0]])
    >>> bool(np.allclose(extra(0.0, pos, 0 * pos), repulsion(pos, 2, 0.25)))
    True
    """
    R, r = check_radii(R, r)

    def extra(t, r_all, v_all):
        return repulsion(r_all, R, r, include_leader=include_leader)

    extra.R, extra.r = R, r  # type: ignore[attr-defined]
    return extra


def pairwise_distances(r: ArrayLike) -> tuple[NDArray[np.float64], list[tuple[int, int]]]:
    """Distances ``||r_i - r_j||`` of every pair of agents along a trajectory.

    Parameters
    ----------
    r : array_like, shape (K, N + 1, m)
        Positions at K instants (index 0 the leader), e.g. ``SimulationResult.r``.

    Returns
    -------
    distances : ndarray, shape (K, P)
        ``P = (N + 1) N / 2`` columns, one per pair ``i < j``.
    pairs : list of (int, int)
        The pair ``(i, j)`` of each column.

    Examples
    --------
    >>> import numpy as np
    >>> d, pairs = pairwise_distances(np.array([[[0, 0], [3, 4], [0, 1]]]))
    >>> pairs, bool(np.allclose(d, [[5, 1, np.sqrt(18)]]))
    ([(0, 1), (0, 2), (1, 2)], True)
    """
    pos = np.asarray(r, dtype=float)
    if pos.ndim != 3:
        raise ScenarioError(f"positions must have shape (K, N + 1, m), got {pos.shape}")
    pairs = list(itertools.combinations(range(pos.shape[1]), 2))
    if not pairs:
        return np.zeros((pos.shape[0], 0)), pairs
    first = np.array([i for i, _ in pairs])
    second = np.array([j for _, j in pairs])
    return np.linalg.norm(pos[:, first] - pos[:, second], axis=-1), pairs


def total_potential(positions: ArrayLike, R: float, r: float) -> NDArray[np.float64]:
    """The potential part of ``V2`` in Appendix D: ``½ Σ_{i,j=1}^N q_ij + Σ_{i=1}^N q_i0``.

    The double sum runs over ordered follower pairs ``i ≠ j`` (``q_ii`` is excluded: ``r_ii = 0``
    would lie in the zero region of (3.11) anyway), so it counts every unordered follower pair
    once; the leader pairs are counted once.

    Parameters
    ----------
    positions : array_like, shape (..., N + 1, m)
        Positions (index 0 the leader), one configuration or a trajectory (K, N + 1, m).
    R, r : float
        Detection radius and safety radius.

    Returns
    -------
    ndarray, shape (...)
        The potential energy of each configuration.

    References
    ----------
    Ajwad (2020), Appendix D (definition of ``V2``), eq. (3.11).

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.array([[9.0, 9.0], [0.0, 0.0], [1.0, 0.0]])
    >>> bool(np.isclose(total_potential(pos, 2, 0.25), potential([1.0, 0.0], 2, 0.25)))
    True
    """
    R, r = check_radii(R, r)
    pos = np.asarray(positions, dtype=float)
    if pos.ndim < 2 or pos.shape[-2] < 2:
        raise ScenarioError(f"positions must have shape (..., N + 1, m), got {pos.shape}")
    n_agents = pos.shape[-2]
    total = np.zeros(pos.shape[:-2])
    for i, j in itertools.combinations(range(n_agents), 2):
        # followers: ½ (q_ij + q_ji) = q_ij; leader: q_i0 once
        total = total + potential(pos[..., j, :] - pos[..., i, :], R, r)
    return total
