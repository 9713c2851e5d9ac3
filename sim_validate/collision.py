"""Collision avoidance by an artificial potential: (3.11)–(3.14) of §3.3.2.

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

Simulating the law (3.15) fast: :func:`run_loop`
------------------------------------------------
The repulsion makes the loop nonlinear, but only in the followers' accelerations: between two
sampling events the observers, and hence the formation law (3.7), evolve in closed form
whatever the followers do (see :mod:`sim_validate.exact`).  :func:`run_loop` therefore
propagates every inter-event interval exactly when no pair can come within ``R`` before the
next event (a bound from the current distances, relative speeds and a bound on the
accelerations, :meth:`_Pairs.safe`), and otherwise integrates with DOP853 only the deviation
``δ`` of the followers from the exact linear flow (``δ̈_i = u_i^r``, ``δ = δ̇ = 0`` at the
interval start), the linear part staying in closed form.  For the §3.3.3 square (60 s,
about 5100 intervals) about 140 intervals need the integrator; the run takes about 2 s, against
about 28 s for the reference path (:mod:`sim_validate.reference`), and agrees with it to
about 3e-9 of the problem scale — the reference's own error: with its tolerances tightened to
1e-13 the two agree to 4e-11 (``benchmarks/bench_collision.py``).

The minimum distance: :func:`min_distance_report`
-------------------------------------------------
Every stretch of the run (an exact interval or an integrator step) carries a certified bound on
each agent's acceleration — from the closed form where the loop is linear, from a bootstrap on
the repulsion (3.12) where it is not (:meth:`_Pairs.accel_bound`) — so the distance of every
pair between the two ends of a stretch is bounded below by Taylor expansions from both ends
(:func:`_two_sided_bound`).  Where that bound falls below the smallest distance found, the local
minimum is located by Brent's method on ``d/dt ||r_ij||²`` (closed form or dense output) and the
stretch is bisected until the bound is within :data:`CERT_RTOL` of it.  The run reports the
achieved minimum (attained by the computed trajectory), its pair and instant, and the certified
lower bound.
"""

import functools
import itertools

import numpy as np

from .exact import phi_functions, phi_functions_array
from .exceptions import ScenarioError
from .scenario import CollisionSettings, assumption_40_of, check_radii

__all__ = ["check_radii", "potential", "gradient", "repulsion", "make_repulsion",
           "pairwise_distances", "total_potential", "square_scenario", "SQUARE_SCENARIO",
           # read from SQUARE_SCENARIO on first use (module __getattr__)
           "THESIS_R", "THESIS_r", "SQUARE_INITIAL", "SQUARE_OFFSETS",  # noqa: F822
           "CollisionSettings", "assumption_40_of",
           "run_loop", "RepulsiveRun", "simulate_repulsive", "min_distance_report",
           "collision_report_exact", "collision_report_samples", "attach_report", "RTOL",
           "ATOL_FACTOR", "CERT_RTOL"]

#: The embedded scenario that holds the data of §3.3.3.1 — graph, gains, sampling bounds,
#: initial states, square offsets and the radii ``R``, ``r`` — their only source:
#: :func:`square_scenario`, :data:`THESIS_R`, :data:`THESIS_r`, :data:`SQUARE_INITIAL` and
#: :data:`SQUARE_OFFSETS` are read from it.
SQUARE_SCENARIO = "thesis-fig-3.20-square-static"

#: Module attributes read from :data:`SQUARE_SCENARIO` on first use (PEP 562): ``THESIS_R``,
#: ``THESIS_r``, the detection and safety radii of §3.3.3 (m); ``SQUARE_INITIAL``, the initial
#: states ``[x, y, vx, vy]`` of followers 1..4; ``SQUARE_OFFSETS``, the square formation
#: offsets f_{i,r} of §3.3.3.1.
_SQUARE_DATA = ("THESIS_R", "THESIS_r", "SQUARE_INITIAL", "SQUARE_OFFSETS")


@functools.lru_cache(maxsize=1)
def _square_file():
    """The mapping in the scenario file of :data:`SQUARE_SCENARIO` (read once).

    Read here rather than through :mod:`sim_validate.examples`, which imports this module (by
    way of :mod:`sim_validate.scenario`).
    """
    from importlib import resources

    from synth.graph import parse_text

    name = f"{SQUARE_SCENARIO}.yaml"
    text = resources.files("sim_validate").joinpath("data", "scenarios", name).read_text(
        encoding="utf-8")
    return parse_text(text, name)


@functools.lru_cache(maxsize=1)
def _square_data():
    """The §3.3.3.1 data of :data:`_SQUARE_DATA`, from the file of :data:`SQUARE_SCENARIO`."""
    data = _square_file()
    R, r = check_radii(data["collision"]["R"], data["collision"]["r"])
    initial = data["initial"]
    return {"THESIS_R": R, "THESIS_r": r,
            "SQUARE_INITIAL": tuple(tuple(float(x) for x in (*ri, *vi))
                                    for ri, vi in zip(initial["r"], initial["v"])),
            "SQUARE_OFFSETS": tuple(tuple(float(x) for x in row)
                                    for row in data["formation"]["offsets"])}


def __getattr__(name):
    if name in _SQUARE_DATA:
        return _square_data()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _squared_norms(r_ij):
    r_ij = np.asarray(r_ij, dtype=float)
    if r_ij.ndim == 0:
        raise ScenarioError("relative positions must have a last axis of m components")
    return r_ij, np.sum(r_ij**2, axis=-1)


def potential(r_ij, R, r):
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


def gradient(r_ij, R, r):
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
    return factor[..., None] * r_ij


def repulsion(positions, R, r, include_leader=True):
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


def make_repulsion(R, r, include_leader=True):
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

    extra.R, extra.r = R, r
    return extra


def pairwise_distances(r):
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


def total_potential(positions, R, r):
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


def square_scenario(duration=15.0, seed=2, output_dt=0.01, leader_input=None):
    """The collision-avoidance scenario of §3.3.3.1: four followers forming a square.

    The data are those of the embedded scenario :data:`SQUARE_SCENARIO` (their only source):
    graph ``thesis-fig-3.18`` (0→1, 1→2, 2→3, 2→4, 3→4), θ = 10, λ = 0.6, c̄ = 1,
    τ_m = 0.01 s, τ_M = 0.2 s, m = 2, the initial states :data:`SQUARE_INITIAL`, the offsets
    :data:`SQUARE_OFFSETS`, the leader stationary at the origin (or driven by
    ``leader_input``).  The observers start from zero estimates (the thesis does not say).
    The scenario's ``collision`` section is dropped: the law is chosen when simulating.
    Simulate it with ``method="ode"`` and ``extra_acceleration=make_repulsion(THESIS_R,
    THESIS_r)`` for the control law (3.15), or with the default ``method="exact"`` for (3.7).

    Parameters
    ----------
    duration : float
        Simulated time (s); the thesis's figures run longer, the transient in which agents
        come close is over after about 10 s.
    seed : int
        Seed of the random sampling schedule.
    output_dt : float
        Output step (s).
    leader_input : LeaderInput, optional
        Default :meth:`LeaderInput.zero`; the second case of §3.3.3.1 is
        ``LeaderInput.constant([0.03, 0.02])``.

    Returns
    -------
    Scenario
    """
    from .scenario import parse_scenario
    from .signals import LeaderInput

    sc = parse_scenario(_square_file(), source=f"scenario {SQUARE_SCENARIO}",
                        name=SQUARE_SCENARIO, seed=int(seed))
    return sc.with_changes(duration=float(duration), output_dt=float(output_dt),
                           leader_input=leader_input if leader_input is not None
                           else LeaderInput.zero(),
                           collision=None, name="thesis-sec-3.3.3-square",
                           description="Square formation with collision avoidance, §3.3.3.1",
                           thesis={})


# ====================================================================== settings of a scenario
# ============================================================= the repulsive loop (3.15), fast
#: Relative tolerance of the DOP853 integration over the intervals where a pair may be within R.
RTOL = 1e-10
#: Absolute tolerance of that integration, relative to the scale of the problem (the integrated
#: quantity is the deviation from the exact linear flow, which starts at 0 on every interval).
ATOL_FACTOR = 1e-12
#: The minimum distance is refined until its certified lower bound is within this fraction of
#: the achieved minimum (or :data:`MAX_DEPTH` bisections).
CERT_RTOL = 1e-9
#: Bisection depth limit of the min-distance refinement.
MAX_DEPTH = 40
#: An integrator step is split at most this many times for the acceleration bootstrap.
BOOTSTRAP_DEPTH = 8
#: At most this many (piece, pair) candidates are refined.
MAX_CANDIDATES = 512


def _formation_fn(formation, N, m):
    """``(f(t) -> (f_r, f_v), sup ||ḟ_{i,v}||)``; the bound is None for callables."""
    if formation.kind in ("none", "constant"):
        fr = formation.offsets(0.0, N, m)[0]
        zero = np.zeros((N, m))
        return (lambda t: (fr, zero)), 0.0
    if formation.kind == "circular":
        formation.offsets(0.0, N, m)  # shape checks
        p = formation.params
        radius, rate, phases = p["radius"], p["rate"], p["phases"]

        def offsets(t):
            phi = rate * t + phases
            c, s = np.cos(phi), np.sin(phi)
            return radius * np.column_stack((c, s)), (radius * rate) * np.column_stack((-s, c))

        return offsets, radius * rate * rate  # ||ḟ_{i,v}|| = R ω²
    return (lambda t: formation.offsets(t, N, m)), None


def _leader_fn(leader_input, r0, v0, m):
    """``t -> (r_0(t), v_0(t))`` in closed form (the leader of (2.10))."""
    if leader_input.kind == "zero":
        return lambda t: (r0 + v0 * t, v0)
    if leader_input.kind == "constant":
        acc = np.asarray(leader_input(0.0, m), dtype=float)
        return lambda t: (r0 + v0 * t + (0.5 * t * t) * acc, v0 + t * acc)
    return lambda t: leader_input.trajectory(t, r0, v0)


def _flow_terms(s, phi, theta, a_gain, b_gain):
    """The entries of the exact flow of :mod:`sim_validate.exact` over a step ``s`` (scalars or
    arrays of steps), from ``phi = (e^z, φ_1, ..., φ_4)`` at ``z = -2θs``.

    Returns ``(rows, link)``: ``rows`` are the two rows of the (2, 5) map of a follower's
    ``[r', v', R, V, P]`` to ``[r'(s), v'(s)]`` (the closed form of the module notes of
    :mod:`sim_validate.exact`, with ``I_k = s^k φ_k``); ``link = (c_rv, c_rp, c_vp, q)`` gives
    ``r̂' + c_rv v̂' + c_rp p``, ``v̂' + c_vp p`` and ``q p``.
    """
    q, p1, p2, p3, p4 = phi
    ss = s * s
    sss = ss * s
    I1, I2, I3, I4 = s * p1, ss * p2, sss * p3, sss * s * p4
    th2 = theta * theta
    rows = ((1.0, s, -a_gain * ss / 2, -a_gain * sss / 6 - b_gain * ss / 2,
             a_gain * (2 * theta * I3 + th2 * I4) + b_gain * th2 * I3),
            (0.0, 1.0, -a_gain * s, -a_gain * ss / 2 - b_gain * s,
             a_gain * (2 * theta * I2 + th2 * I3) + b_gain * th2 * I2))
    return rows, (s, -(2 * theta * I1 + th2 * I2), -th2 * I1, q)


def _flow_coefficients(s, theta, a_gain, b_gain):
    """:func:`_flow_terms` at one step ``s``: ``C`` of shape (2, 5) and the link scalars."""
    rows, link = _flow_terms(s, phi_functions(-2.0 * theta * s), theta, a_gain, b_gain)
    return np.array(rows), link


def _flow_coefficients_many(s, theta, a_gain, b_gain):
    """:func:`_flow_terms` at many steps: ``C`` (K, 2, 5) and the link scalars (K,)."""
    s = np.asarray(s, dtype=float)
    rows, link = _flow_terms(s, phi_functions_array(-2.0 * theta * s), theta, a_gain, b_gain)
    C = np.stack([np.stack(np.broadcast_arrays(*row), -1) for row in rows], axis=1)
    return C, link


class _Pairs:
    """Every pair ``i < j`` of the agents ``0..N`` and the repulsion (3.14) over them."""

    def __init__(self, n_agents, R, r):
        self.R, self.r = float(R), float(r)
        self.R2, self.r4 = self.R**2, 4 * self.r**2
        self.pairs = list(itertools.combinations(range(n_agents), 2))
        self.I = np.array([i for i, _ in self.pairs], dtype=np.int64)
        self.J = np.array([j for _, j in self.pairs], dtype=np.int64)
        P = len(self.pairs)
        self.incidence = np.zeros((P, n_agents))
        self.incidence[np.arange(P), self.I] = 1.0
        self.incidence[np.arange(P), self.J] = -1.0
        self.touch = np.abs(self.incidence).T.copy()  # (n_agents, P): agent in pair

    def accel(self, pos):
        """``u_i^r`` of (3.14) for every agent (row 0, the leader's share, is not applied)."""
        diff = self.incidence @ pos  # r_ij = r_i - r_j
        d2 = np.einsum("pc,pc->p", diff, diff)
        inside = np.flatnonzero((d2 > self.r4) & (d2 < self.R2))
        if inside.size == 0:
            return np.zeros_like(pos)
        d2 = d2[inside]
        factor = 4 * (d2 - self.R2) * (self.R2 - self.r4) / (d2 - self.r4) ** 3  # eq. (3.12)
        return -(self.incidence[inside].T @ (factor[:, None] * diff[inside]))  # eq. (3.14)

    def gradient_norm(self, d):
        """``||∂q_ij/∂r_i||`` of (3.12) at distance ``d`` (decreasing on (2r, R)); inf at or
        below 2r, 0 from R on."""
        d = np.asarray(d, dtype=float)
        inside = (d > 2 * self.r) & (d < self.R)
        d2 = np.where(inside, d * d, 2 * self.R2)
        g = 4 * (self.R2 - d2) * (self.R2 - self.r4) * np.abs(d) / (d2 - self.r4) ** 3
        return np.where(inside, g, np.where(d >= self.R, 0.0, np.inf))

    def safe(self, pos, vel, A, h):
        """Whether no pair can come within R during ``[0, h]`` when the loop is linear.

        ``||r_ij(s)|| >= ||r_ij(0)|| - ||w_ij(0)|| s - (A_i + A_j) s²/2`` with the relative
        velocity ``w_ij`` and the acceleration bounds ``A``; if this exceeds R at ``s = h``
        for every pair, the repulsion stays zero on the interval (if a pair reached R first at
        some ``t*``, the loop would be linear on ``[0, t*]`` and the bound would hold there).
        """
        p = self.incidence @ pos
        w = self.incidence @ vel
        d = np.sqrt(np.einsum("pc,pc->p", p, p))
        speed = np.sqrt(np.einsum("pc,pc->p", w, w))
        return bool((d - speed * h - (self.touch.T @ A) * (0.5 * h * h)).min() > self.R)

    def accel_bound(self, pos, vel, A_lin, h, repelled):
        """A certified bound on ``||r̈_i||`` over ``[0, h]`` with repulsion, or None.

        Bootstrap: assume ``||r̈_i|| < A_i``; then every pair keeps
        ``dlow_ij <= ||r_ij(s)|| <= dhigh_ij`` with ``dlow_ij = min_s ||r_ij(0) + s w_ij(0)||
        - (A_i + A_j) h²/2`` (and ``dhigh`` the maximum plus the same), and, the gradient norm
        (3.12) being decreasing on (2r, R) and zero below 2r,
        ``||r̈_i|| <= A_lin_i + Σ_j G_ij =: A'_i`` with ``G_ij = ||(3.12)||(dlow_ij)``, or 0
        when ``dhigh_ij < 2r``; a pair whose range straddles 2r has no finite bound.  If
        ``A' < A`` the assumption holds on the whole interval (it holds at 0, and the first
        instant where it failed would contradict ``A' < A`` by continuity), and ``A'`` is
        returned.  ``repelled`` masks the agents the repulsion acts on (not the leader).
        """
        p = self.incidence @ pos
        w = self.incidence @ vel
        d_line = _segment_min(p, w, h)
        d_far = np.maximum(np.linalg.norm(p, axis=1), np.linalg.norm(p + h * w, axis=1))
        now = np.linalg.norm(self.accel(pos), axis=1)
        A = (A_lin + 1.25 * now) * (1 + 1e-9) + 1e-300
        two_r = 2 * self.r
        for _ in range(16):
            spread = (self.touch.T @ A) * (0.5 * h * h)
            dlow, dhigh = d_line - spread, d_far + spread
            below = dhigh < two_r  # all of [dlow, dhigh] below 2r: (3.12) is zero there
            if np.any((dlow <= two_r) & ~below):
                return None
            G = np.where(below, 0.0, self.gradient_norm(np.where(below, self.R, dlow)))
            A_new = A_lin + np.where(repelled, self.touch @ G, 0.0)
            if np.all(A_new < A):
                return A_new
            A = np.maximum(A, A_new) * 1.5 + 1e-300
        return None


def _segment_min(p, w, T):
    """``min_{0 <= s <= T} ||p + s w||`` (last axis the components; ``T`` broadcasts)."""
    ww = np.einsum("...c,...c->...", w, w)
    pw = np.einsum("...c,...c->...", p, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(ww > 0, np.clip(-pw / np.where(ww > 0, ww, 1.0), 0.0, T), 0.0)
    return np.linalg.norm(p + s[..., None] * w, axis=-1)


def _two_sided_bound(p0, w0, p1, w1, h, A):
    """Lower bound on ``min ||r_ij||`` over a piece of length ``h`` from both ends.

    For ``s <= h/2``: ``||r(s)|| >= ||p0 + s w0|| - A s²/2``; for ``s >= h/2`` the same from
    the end, backwards; hence ``min >= min(seg(p0, w0), seg(p1, -w1)) - A h²/8`` over half
    the piece each, with ``A`` a bound on the relative acceleration.
    """
    half = 0.5 * h
    return np.minimum(_segment_min(p0, w0, half), _segment_min(p1, -w1, half)) \
        - A * (h * h / 8.0)


class _Piece:
    """A stretch ``[t0, t1]`` of one inter-event interval with one acceleration bound."""

    __slots__ = ("t0", "t1", "interval", "dense", "A")

    def __init__(self, t0, t1, interval, dense, A):
        self.t0, self.t1, self.interval, self.dense, self.A = t0, t1, interval, dense, A


class RepulsiveRun:
    """The record of one run of :func:`run_loop`: intervals, pieces and diagnostics.

    Attributes
    ----------
    interval_t : ndarray, shape (n,)
        Start of every inter-event interval (the state is logged right after the resets).
    agent_state : ndarray, shape (n, 5, N, m)
        ``[r', v', R, V, P]`` of every follower (formation coordinates) at the interval starts.
    link_state : ndarray, shape (n, 3, L, m)
        ``[r̂', v̂', p]`` of every link at the interval starts.
    integrated : ndarray of bool, shape (n,)
        Intervals integrated numerically (some pair may have been within R).
    pieces : list
        Consecutive stretches covering ``[0, end]`` (one per exact interval, one or more per
        integrator step).
    pos, vel : ndarray, shape (n_pieces + 1, N + 1, m)
        True positions and velocities (leader first) at the piece boundaries.
    A : ndarray, shape (n_pieces, N + 1)
        A bound on every agent's acceleration over each piece.
    diverged_at : float or None
    stats : dict
        Interval, step and right-hand-side counts.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    # ------------------------------------------------------------------ evaluation
    def state(self, piece, t):
        """True positions and velocities ``(N + 1, m)`` (leader first) at ``t`` in ``piece``."""
        k = piece.interval
        s = t - self.interval_t[k]
        C, _ = _flow_coefficients(s, self.theta, self.a_gain, self.b_gain)
        S = self.agent_state[k]  # (5, N, m)
        lin = np.einsum("qc,cnm->qnm", C, S)
        rp, vp = lin[0], lin[1]
        if piece.dense is not None:
            delta = piece.dense(s)
            rp = rp + delta[:self.Nm].reshape(self.N, self.m)
            vp = vp + delta[self.Nm:].reshape(self.N, self.m)
        fr, fv = self.formation_fn(t)
        lr, lv = self.leader_fn(t)
        return np.vstack([lr[None], rp + fr]), np.vstack([lv[None], vp + fv])


def run_loop(sc, model, schedule, R, r, repulsion=True):
    """Propagate the loop (3.15) (``repulsion=True``) or (3.7) through all sampling events.

    Between two events the observers and the aggregates ``(R, V, P)`` of
    :mod:`sim_validate.exact` evolve in closed form whatever the followers do; only the
    followers' accelerations carry the repulsion.  On each interval:

    1. the followers' linear accelerations are bounded from the aggregates
       (``||ḟ_{i,v}|| + c̄(λ²(||R|| + h||V|| + (2θh + θ²h²/2)||P||) + 2λ(||V|| + θ²h||P||))``,
       from ``0 <= I_1(s) <= s`` and ``0 <= I_2(s) <= s²/2``), the leader's by δ0;
    2. if no pair can come within R before the next event (:meth:`_Pairs.safe`) the interval
       is propagated exactly (:func:`_flow_coefficients`);
    3. otherwise the deviation ``δ`` from the exact linear flow, ``δ̈_i = u_i^r(r(t))``,
       ``δ(t_k) = δ̇(t_k) = 0``, is integrated by DOP853 (:data:`RTOL`, :data:`ATOL_FACTOR`
       times the problem scale), the linear part staying in closed form;
    4. the links are propagated exactly and the sampled predictors reset.

    Switching topologies (Assumption 27 at the switching instants) and packet loss are handled
    as in :mod:`sim_validate.reference`.

    Notes
    -----
    Tolerances: ``δ`` restarts from 0 on every interval and stays small (at most
    ``||u^r|| h²/2``, well under 1 mm here), so the error control is effectively absolute,
    ``ATOL_FACTOR · scale`` = 1e-12 of the problem scale (the reference path's absolute
    tolerance) on every step; ``RTOL = 1e-10`` only matters where ``δ`` grows.  With about 300
    steps in a 60 s run the accumulated error is of order 1e-10 of the scale, far below the
    1e-6 asked of the comparison with the reference; measured: tightening both tolerances by
    three orders of magnitude changes the trajectory by 3e-10 m (scale 10 m).  The gradient
    (3.12) has a kink at ``||r_ij|| = R`` (it is continuous, its derivative is not), which the
    step-size control absorbs by shorter steps.

    Returns
    -------
    RepulsiveRun
    """
    from scipy.integrate import DOP853

    from .exact import DIVERGENCE_FACTOR
    from .exceptions import DivergenceError
    from .scenario import problem_scale
    from .schedule import event_arrays

    N, m, L = sc.N, sc.m, model.n_links
    Nm = N * m
    g = sc.gains
    theta, lam, cbar = float(g.theta), float(g.lam), float(g.cbar)
    a_gain, b_gain = cbar * lam * lam, 2.0 * cbar * lam
    th2 = theta * theta
    recv0 = model.receivers - 1
    send = model.senders
    W_modes = np.zeros((model.n_modes, N, L))
    for p in range(model.n_modes):
        W_modes[p, recv0, np.arange(L)] = model.weights[p]
    formation_fn, f_acc = _formation_fn(sc.formation, N, m)
    sc.leader_input.prepare(sc.duration, sc.leader_r0, sc.leader_v0)
    leader_fn = _leader_fn(sc.leader_input, sc.leader_r0, sc.leader_v0, m)
    delta0 = float(sc.leader_input.delta0)
    pairs = _Pairs(N + 1, R, r)
    repelled = np.r_[False, np.ones(N, dtype=bool)]
    times, links = event_arrays(model, schedule)
    switch_t = [] if sc.switching is None else [float(x) for x in sc.switching.times[1:]
                                                if x < sc.duration]
    switch_modes = [] if sc.switching is None else [int(x) for x in sc.switching.modes[1:]]
    mode = 0 if sc.switching is None else int(sc.switching.modes[0])
    breaks = np.unique(np.r_[times, switch_t, sc.duration]).tolist()
    first = np.searchsorted(times, breaks, side="left").tolist()
    last = np.searchsorted(times, breaks, side="right").tolist()
    scale = problem_scale(sc)
    atol = ATOL_FACTOR * scale
    limit = DIVERGENCE_FACTOR * scale
    f_bound = np.inf if f_acc is None else f_acc
    c_R = cbar * lam * lam
    c_V = 2 * cbar * lam

    fr0, fv0 = formation_fn(0.0)
    agent = np.empty((2, N, m))  # [r', v'] of the followers (formation coordinates)
    agent[0] = sc.r_init - fr0
    agent[1] = sc.v_init - fv0
    follower_links = send > 0
    X = np.zeros((3, L, m))  # [r̂', v̂', p] of the links
    X[0] = sc.rhat_init
    X[1] = sc.vhat_init
    X[0, follower_links] -= fr0[send[follower_links] - 1]
    X[1, follower_links] -= fv0[send[follower_links] - 1]
    W = W_modes[mode]

    interval_t, agent_log, link_log, integrated = [], [], [], []
    pieces, pos0s, vel0s, pos1s, vel1s, As = [], [], [], [], [], []
    stats = {"intervals": 0, "integrated_intervals": 0, "steps": 0, "rhs_evaluations": 0,
             "bootstrap_failures": 0}
    h_hint = None
    t_now = 0.0
    diverged_at = None
    next_switch = 0
    pos = np.empty((N + 1, m))
    vel = np.empty((N + 1, m))
    fr, fv = formation_fn(0.0)
    pos[0], vel[0] = leader_fn(0.0)
    pos[1:] = agent[0] + fr
    vel[1:] = agent[1] + fv
    A_all = np.empty(N + 1)
    A_all[0] = delta0

    for b, tb in enumerate(breaks):
        if tb > t_now:
            h = tb - t_now
            k = len(interval_t)
            agg = np.einsum("nl,alm->anm", W, X)  # R, V, P of (exact.py), (3, N, m)
            S = np.concatenate((agent, agg))  # (5, N, m)
            interval_t.append(t_now)
            agent_log.append(S)
            link_log.append(X)
            nR, nV, nP = np.sqrt(np.einsum("anm,anm->an", agg, agg))
            A_all[1:] = f_bound + c_R * (nR + h * nV + (2 * theta * h + 0.5 * th2 * h * h) * nP) \
                + c_V * (nV + th2 * h * nP)
            C, (c_rv, c_rp, c_vp, q) = _flow_coefficients(h, theta, a_gain, b_gain)
            lin = np.einsum("qc,cnm->qnm", C, S)
            fr1, fv1 = formation_fn(tb)
            pos1 = np.empty((N + 1, m))
            vel1 = np.empty((N + 1, m))
            pos1[0], vel1[0] = leader_fn(tb)
            stats["intervals"] += 1
            if not repulsion or pairs.safe(pos, vel, A_all, h):
                agent = lin
                pos1[1:] = lin[0] + fr1
                vel1[1:] = lin[1] + fv1
                pieces.append(_Piece(t_now, tb, k, None, None))
                pos0s.append(pos)
                vel0s.append(vel)
                pos1s.append(pos1)
                vel1s.append(vel1)
                As.append(A_all.copy())
                integrated.append(False)
            else:
                integrated.append(True)
                stats["integrated_intervals"] += 1
                t_a = t_now
                S5 = S.reshape(5, Nm)
                buffer = np.empty((N + 1, m))
                out = np.empty(2 * Nm)

                def rhs(s, y, S5=S5, t_a=t_a, buffer=buffer, out=out):
                    Cs, _ = _flow_coefficients(s, theta, a_gain, b_gain)
                    buffer[0] = leader_fn(t_a + s)[0]
                    buffer[1:] = (Cs[0] @ S5 + y[:Nm]).reshape(N, m) + formation_fn(t_a + s)[0]
                    out[:Nm] = y[Nm:]
                    out[Nm:] = pairs.accel(buffer)[1:].ravel()
                    return out.copy()

                first_step = h if h_hint is None else min(h, h_hint)
                solver = DOP853(rhs, 0.0, np.zeros(2 * Nm), h, rtol=RTOL, atol=atol,
                                first_step=first_step)
                p_pos, p_vel = pos, vel
                A_step = A_all.copy()
                while solver.status == "running":
                    solver.step()
                    if solver.status == "failed":
                        raise DivergenceError(f"repulsive loop: integration failed at t = "
                                              f"{t_a + solver.t:g}")
                    stats["steps"] += 1
                    dense = solver.dense_output()
                    s1 = solver.t
                    y = solver.y
                    if s1 >= h:
                        lin1, n_pos, n_vel = lin, pos1, vel1
                        f_r, f_v = fr1, fv1
                    else:
                        Cs, _ = _flow_coefficients(s1, theta, a_gain, b_gain)
                        lin1 = np.einsum("qc,cnm->qnm", Cs, S)
                        f_r, f_v = formation_fn(t_a + s1)
                        n_pos = np.empty((N + 1, m))
                        n_vel = np.empty((N + 1, m))
                        n_pos[0], n_vel[0] = leader_fn(t_a + s1)
                    lin1 = lin1 + y.reshape(2, N, m)
                    n_pos[1:] = lin1[0] + f_r
                    n_vel[1:] = lin1[1] + f_v
                    _bootstrap_pieces(pairs, A_step, repelled, t_a + solver.t_old, t_a + s1,
                                      p_pos, p_vel, n_pos, n_vel, k, dense, t_a,
                                      formation_fn, leader_fn, S, theta, a_gain, b_gain, Nm,
                                      pieces, pos0s, vel0s, pos1s, vel1s, As, stats)
                    p_pos, p_vel = n_pos, n_vel
                stats["rhs_evaluations"] += solver.nfev
                h_hint = solver.h_abs
                agent = lin1
            X = np.einsum("ab,blm->alm", np.array([[1.0, c_rv, c_rp], [0.0, 1.0, c_vp],
                                                   [0.0, 0.0, q]]), X)
            pos, vel = pos1, vel1
            t_now = tb
            if not (np.all(np.isfinite(agent)) and np.abs(agent).max() < limit):
                diverged_at = tb
                break
        if next_switch < len(switch_t) and switch_t[next_switch] == tb:
            old = model.active[mode]
            mode = switch_modes[next_switch]
            W = W_modes[mode]
            X = X.copy()
            for kk in np.flatnonzero(model.active[mode] & ~old):  # Assumption 27
                j = send[kk]
                if j == 0:
                    X[0, kk], X[1, kk] = pos[0], vel[0]
                else:
                    s_link = model.index[(j, j)]
                    X[0, kk], X[1, kk] = X[0, s_link], X[1, s_link]
                X[2, kk] = 0.0
            next_switch += 1
        if last[b] > first[b]:
            sampled = links[first[b]:last[b]]
            j = send[sampled]
            X = X.copy()
            senders_now = np.where((j == 0)[:, None], pos[0], agent[0][np.maximum(j - 1, 0)])
            X[2, sampled] = X[0, sampled] - senders_now  # p = r̂' - r'_j, f_0 = 0
    end = t_now
    # the final state, for outputs at the very end
    interval_t.append(end)
    agent_log.append(np.concatenate((agent, np.einsum("nl,alm->anm", W, X))))
    link_log.append(X)
    integrated.append(False)
    stats["repulsive"] = bool(repulsion)
    return RepulsiveRun(
        interval_t=np.array(interval_t), agent_state=np.array(agent_log),
        link_state=np.array(link_log), integrated=np.array(integrated), pieces=pieces,
        pos=np.array(pos0s + pos1s[-1:]), vel=np.array(vel0s + vel1s[-1:]), A=np.array(As),
        diverged_at=diverged_at, end=end, stats=stats,
        N=N, m=m, Nm=Nm, theta=theta, a_gain=a_gain, b_gain=b_gain, pairs=pairs,
        formation_fn=formation_fn, leader_fn=leader_fn, model=model, scale=scale,
        certifiable=f_acc is not None)


def _bootstrap_pieces(pairs, A_all, repelled, t0, t1, pos0, vel0, pos1, vel1, k, dense, t_a,
                      formation_fn, leader_fn, S, theta, a_gain, b_gain, Nm, pieces, pos0s,
                      vel0s, pos1s, vel1s, As, stats, depth=0):
    """Append the pieces of one integrator step ``[t0, t1]``, split until the acceleration
    bootstrap of :meth:`_Pairs.accel_bound` succeeds (or :data:`MAX_DEPTH`)."""
    finite = bool(np.all(np.isfinite(A_all)))
    A = pairs.accel_bound(pos0, vel0, A_all, t1 - t0, repelled) if finite else None
    if A is None and finite and depth < BOOTSTRAP_DEPTH and \
            t1 - t0 > 1e-12 * max(1.0, abs(t1)):
        tm = 0.5 * (t0 + t1)
        s = tm - t_a
        C, _ = _flow_coefficients(s, theta, a_gain, b_gain)
        lin = np.einsum("qc,cnm->qnm", C, S)
        delta = dense(s)
        N, m = S.shape[1], S.shape[2]
        f_r, f_v = formation_fn(tm)
        l_r, l_v = leader_fn(tm)
        pos_m = np.vstack([l_r[None], lin[0] + delta[:Nm].reshape(N, m) + f_r])
        vel_m = np.vstack([l_v[None], lin[1] + delta[Nm:].reshape(N, m) + f_v])
        args = (k, dense, t_a, formation_fn, leader_fn, S, theta, a_gain, b_gain, Nm, pieces,
                pos0s, vel0s, pos1s, vel1s, As, stats)
        _bootstrap_pieces(pairs, A_all, repelled, t0, tm, pos0, vel0, pos_m, vel_m, *args,
                          depth=depth + 1)
        _bootstrap_pieces(pairs, A_all, repelled, tm, t1, pos_m, vel_m, pos1, vel1, *args,
                          depth=depth + 1)
        return
    if A is None:
        stats["bootstrap_failures"] += 1
        A = np.full(A_all.shape, np.inf)
    pieces.append(_Piece(t0, t1, k, dense, None))
    pos0s.append(pos0)
    vel0s.append(vel0)
    pos1s.append(pos1)
    vel1s.append(vel1)
    As.append(A)


# ===================================================================== outputs and the result
def _outputs(run, sc, t_out):
    """States at the output instants from the run's logs (closed form + dense output)."""
    N, m = run.N, run.m
    model = run.model
    idx = np.clip(np.searchsorted(run.interval_t, t_out, side="right") - 1, 0,
                  run.interval_t.size - 1)
    s = t_out - run.interval_t[idx]
    C, (c_rv, c_rp, c_vp, q) = _flow_coefficients_many(s, run.theta, run.a_gain, run.b_gain)
    lin = np.einsum("kqc,kcnm->kqnm", C, run.agent_state[idx])
    rp, vp = lin[:, 0].copy(), lin[:, 1].copy()
    if run.pieces:
        starts = np.array([p.t0 for p in run.pieces])
        for k in np.flatnonzero(run.integrated[idx]):
            piece = run.pieces[int(np.searchsorted(starts, t_out[k], side="right") - 1)]
            if piece.dense is not None:
                delta = piece.dense(s[k])
                rp[k] += delta[:run.Nm].reshape(N, m)
                vp[k] += delta[run.Nm:].reshape(N, m)
    LS = run.link_state[idx]  # (K, 3, L, m)
    c_rv, c_rp, c_vp, q = (x[:, None, None] for x in (c_rv, c_rp, c_vp, q))
    r_hat = LS[:, 0] + c_rv * LS[:, 1] + c_rp * LS[:, 2]
    v_hat = LS[:, 1] + c_vp * LS[:, 2]
    pred = q * LS[:, 2]
    fr, fv = sc.formation.offsets_many(t_out, N, m)
    K = t_out.size
    r = np.empty((K, N + 1, m))
    v = np.empty((K, N + 1, m))
    r[:, 1:] = rp + fr
    v[:, 1:] = vp + fv
    r[:, 0], v[:, 0] = sc.leader_input.trajectory(t_out, sc.leader_r0, sc.leader_v0)
    senders = model.senders
    followers = senders > 0
    r_hat[:, followers] += fr[:, senders[followers] - 1]
    v_hat[:, followers] += fv[:, senders[followers] - 1]
    if sc.switching is not None:
        inactive = ~model.active[sc.switching.mode_at(t_out)]
        r_hat[inactive] = np.nan
        v_hat[inactive] = np.nan
        pred[inactive] = np.nan
    return r, v, r_hat, v_hat, pred, fr, fv


def simulate_repulsive(sc, model, schedule, t_out):
    """The loop (3.15) of ``sc`` (which has a ``collision`` section) by :func:`run_loop`.

    Called by :func:`sim_validate.simulate.simulate` for scenarios with ``collision.repulsion``;
    returns a :class:`~sim_validate.result.SimulationResult` with ``method = "exact+dop853"``
    and the inter-agent distance report of :func:`min_distance_report` in ``extra``.
    """
    from .result import SimulationResult

    col = sc.collision
    run = run_loop(sc, model, schedule, col.R, col.r, repulsion=True)
    if run.diverged_at is not None:
        t_out = t_out[t_out <= run.diverged_at]
        if t_out.size == 0:
            t_out = np.zeros(1)
    r, v, r_hat, v_hat, pred, fr, fv = _outputs(run, sc, t_out)
    result = SimulationResult(t_out, r, v, list(model.links), r_hat, v_hat, pred, fr, fv,
                              sc.leader_input.values(t_out, sc.m), None, run.diverged_at,
                              "exact+dop853")
    attach_report(result, sc, min_distance_report(run), run.stats)
    return result


def attach_report(result, sc, report, stats=None):
    """Put the distance report and the collision settings into ``result.extra``."""
    from synth.collision import theorem42_line, theorem42_status

    col = sc.collision
    result.extra.update({key: report[key] for key in
                         ("min_distance", "min_distance_pair", "min_distance_time",
                          "min_distance_lower_bound")})
    info = dict(report)
    info.update(col.as_dict())
    info["theorem_42"] = theorem42_status().as_dict()
    info["theorem_42_line"] = theorem42_line(report["min_distance"], col.r)
    if stats is not None:
        info["integrator"] = dict(stats)
    result.extra["collision"] = info
    return result


def collision_report_exact(result, sc, model, schedule):
    """The distance report of a run of (3.7) without repulsion (``collision.repulsion:
    false``), certified on the same closed form by :func:`run_loop` with ``repulsion=False``.

    The trajectory of that second propagation is compared with ``result`` at the output
    instants (``extra["collision"]["trajectory_check"]``, the largest position difference
    relative to the problem scale; both are closed forms, so it is at rounding level).
    """
    col = sc.collision
    run = run_loop(sc, model, schedule, col.R, col.r, repulsion=False)
    report = min_distance_report(run)
    t = result.t[result.t <= run.end]
    r = _outputs(run, sc, t)[0]
    report["trajectory_check"] = float(np.abs(r - result.r[:t.size]).max() / run.scale) \
        if t.size else None
    return attach_report(result, sc, report, run.stats)


def collision_report_samples(result, sc):
    """A distance report from the output samples only (for ``method="ode"``): the achieved
    minimum over the samples, no certified lower bound."""
    col = sc.collision
    d, pairs = pairwise_distances(result.r)
    finite = np.where(np.isfinite(d), d, np.inf)
    k, p = np.unravel_index(int(np.argmin(finite)), finite.shape)
    best = float(finite[k, p])
    report = {"min_distance": best, "min_distance_pair": list(pairs[p]),
              "min_distance_time": float(result.t[k]), "min_distance_lower_bound": None,
              "contact_distance": 2 * col.r, "certified_collision_free": False,
              "collided": best <= 2 * col.r,
              "min_distance_method": "output samples only (no certificate)"}
    return attach_report(result, sc, report)


# ================================================================ the certified minimum distance
def min_distance_report(run, rtol=CERT_RTOL):
    """The minimum inter-agent distance of a run, achieved and certified.

    Every piece ``[t0, t1]`` of the run (one per exact interval, one or more per integrator
    step) carries the positions and velocities at both ends and a bound ``A_i`` on every
    agent's acceleration over it (linear part from the aggregates, repulsion from the
    bootstrap of :meth:`_Pairs.accel_bound`).  Per pair, :func:`_two_sided_bound` gives a
    lower bound on the distance over the piece.  The pieces whose bound falls below the
    smallest distance found are examined further: where ``d/dt ||r_ij||²`` changes sign from
    negative to positive the local minimum is located by Brent's method on the closed form
    (or the DOP853 dense output), and the piece is bisected until its bound is within ``rtol``
    of the achieved minimum.

    Returns
    -------
    dict
        ``min_distance`` (achieved: attained by the computed trajectory),
        ``min_distance_pair`` ([i, j], 0 the leader), ``min_distance_time``,
        ``min_distance_lower_bound`` (certified for the computed trajectory: rigorous given the
        states at the piece ends, which are exact closed forms where the loop is linear and
        DOP853 values where it is not; None when a callable formation gives no acceleration
        bound), ``certified_collision_free`` (lower bound > 2r), ``collided`` (achieved
        minimum <= 2r), and the search statistics.
    """
    from scipy.optimize import brentq

    pairs = run.pairs
    first, second = pairs.I, pairs.J
    two_r = 2 * pairs.r
    if not run.pieces:
        return {"min_distance": None, "min_distance_pair": None, "min_distance_time": None,
                "min_distance_lower_bound": None, "contact_distance": two_r,
                "certified_collision_free": False, "collided": False, "pieces": 0,
                "candidates": 0, "roots": 0, "refined": 0}
    t0 = np.array([p.t0 for p in run.pieces])
    t1 = np.array([p.t1 for p in run.pieces])
    n_pieces, n_pairs = t0.size, first.size
    incidence = pairs.incidence
    keep = MAX_CANDIDATES + 1
    top_lb, top_piece, top_pair = np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64)
    best = [np.inf, None, None]  # distance, time, pair index

    def offer(d, t, pp):
        if d < best[0]:
            best[0], best[1], best[2] = float(d), float(t), int(pp)

    # coarse pass in chunks of pieces (memory O(chunk x pairs)); keeps the smallest bounds
    chunk = max(1, 2_000_000 // max(1, n_pairs * run.m))
    boundary_t = np.r_[t0, t1[-1]]
    for c0 in range(0, n_pieces, chunk):
        c1 = min(n_pieces, c0 + chunk)
        p = np.matmul(incidence, run.pos[c0:c1 + 1])  # (k + 1, P, m)
        w = np.matmul(incidence, run.vel[c0:c1 + 1])
        d = np.linalg.norm(p, axis=-1)
        k, pp = np.unravel_index(int(np.argmin(d)), d.shape)
        offer(d[k, pp], boundary_t[c0 + k], pp)
        A = run.A[c0:c1, first] + run.A[c0:c1, second]  # relative acceleration bound
        with np.errstate(invalid="ignore"):
            lb = _two_sided_bound(p[:-1], w[:-1], p[1:], w[1:], (t1 - t0)[c0:c1, None], A)
        lb = np.where(np.isnan(lb), -np.inf, lb).ravel()
        part = np.argpartition(lb, keep)[:keep] if lb.size > keep else np.arange(lb.size)
        top_lb = np.r_[top_lb, lb[part]]
        top_piece = np.r_[top_piece, c0 + part // n_pairs]
        top_pair = np.r_[top_pair, part % n_pairs]
        if top_lb.size > keep:
            sel = np.argpartition(top_lb, keep)[:keep]
            top_lb, top_piece, top_pair = top_lb[sel], top_piece[sel], top_pair[sel]
    order = np.argsort(top_lb, kind="stable")
    top_lb, top_piece, top_pair = top_lb[order], top_piece[order], top_pair[order]
    rest = top_lb[MAX_CANDIDATES] if top_lb.size > MAX_CANDIDATES else np.inf
    top_lb, top_piece, top_pair = (x[:MAX_CANDIDATES] for x in (top_lb, top_piece, top_pair))

    def pair_state(piece, pp, t):
        pos, vel = run.state(piece, t)
        i, j = first[pp], second[pp]
        return pos[i] - pos[j], vel[i] - vel[j]

    def ends(kk, pp):
        """``(p, w)`` of pair ``pp`` at both ends of piece ``kk``."""
        i, j = first[pp], second[pp]
        return ((run.pos[kk, i] - run.pos[kk, j], run.vel[kk, i] - run.vel[kk, j]),
                (run.pos[kk + 1, i] - run.pos[kk + 1, j], run.vel[kk + 1, i] - run.vel[kk + 1, j]))

    candidates = [(int(kk), int(pp), float(bound))
                  for kk, pp, bound in zip(top_piece, top_pair, top_lb) if bound < best[0]]
    roots = 0
    for kk, pp, _ in candidates:
        (pa, wa), (pb, wb) = ends(kk, pp)
        if pa @ wa < 0 < pb @ wb:
            piece = run.pieces[kk]

            def g(t, piece=piece, pp=pp):
                p, w = pair_state(piece, pp, t)
                return float(p @ w)

            try:
                t_star = brentq(g, t0[kk], t1[kk], xtol=1e-15 * max(1.0, t1[kk]), rtol=1e-15)
            except ValueError:  # no sign change on the interpolant (rounding at an end)
                continue
            roots += 1
            offer(np.linalg.norm(pair_state(piece, pp, t_star)[0]), t_star, pp)
    refined = 0
    final = top_lb.copy()  # the bounds of the kept (piece, pair) entries, refined in place
    where = {(int(kk), int(pp)): n for n, (kk, pp) in enumerate(zip(top_piece, top_pair))}
    for kk, pp, bound in candidates:
        tol = rtol * best[0] + 1e-15 * run.scale
        A_pair = float(run.A[kk, first[pp]] + run.A[kk, second[pp]])
        if bound >= best[0] - tol or not np.isfinite(A_pair):
            continue
        refined += 1
        piece = run.pieces[kk]
        sa, sb = ends(kk, pp)
        stack = [(t0[kk], t1[kk], sa, sb, 0)]
        low = np.inf
        while stack:
            a, b, sa, sb, depth = stack.pop()
            node = float(_two_sided_bound(sa[0], sa[1], sb[0], sb[1], b - a, A_pair))
            if np.isnan(node):
                node = -np.inf
            if node >= best[0] - tol or depth >= MAX_DEPTH:
                low = min(low, node)
                continue
            tm = 0.5 * (a + b)
            sm = pair_state(piece, pp, tm)
            offer(np.linalg.norm(sm[0]), tm, pp)
            stack.append((a, tm, sa, sm, depth + 1))
            stack.append((tm, b, sm, sb, depth + 1))
        final[where[(kk, pp)]] = max(low, bound)
    lowest = min(rest, final.min() if final.size else np.inf)
    lower = float(min(lowest, best[0]))
    certifiable = run.certifiable and np.isfinite(lower)
    lower_out = max(lower, 0.0) if certifiable else None
    i, j = pairs.pairs[best[2]]
    return {"min_distance": best[0], "min_distance_pair": [int(i), int(j)],
            "min_distance_time": best[1], "min_distance_lower_bound": lower_out,
            "contact_distance": two_r,
            "certified_collision_free": bool(certifiable and lower > two_r),
            "collided": bool(best[0] <= two_r), "pieces": len(run.pieces),
            "candidates": len(candidates), "roots": roots, "refined": refined}
