"""Collision avoidance (§3.3): the radii of (3.11), Assumption 40 and the status of Theorem 42.

Conventions
-----------
Agents are numbered ``0..N``: ``0`` is the leader, ``1..N`` the followers (as in the rest of
the toolkit).  Positions are arrays of shape ``(N, m)`` (followers) and ``(m,)`` (the leader).
The formation offsets ``f_{i,r}`` place follower ``i`` at ``r_0 + f_{i,r}`` in the desired
formation, so the desired inter-agent distances are ``||f_{i,r} - f_{j,r}||`` between followers
and ``||f_{i,r}||`` between follower ``i`` and the leader.

What is (and is not) guaranteed
-------------------------------
Theorem 42 claims collision-free practical formation tracking under the law (3.15).  Its proof
(Appendix D) does not follow (erratum E-D.11: (D.11) applies the bound (C.7) of the loop without
repulsion to the loop with repulsion), so :func:`theorem42_status` reports it as *not
established*; collision avoidance is supported by simulations only.  Assumption 40 is what the
thesis requires of the initial configuration and of the formation; :func:`check_assumption_40`
checks it.

This module knows nothing of the simulator (:mod:`sim_validate`), which imports it.
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InputError
from .guarantees import Guarantee, guarantee

__all__ = ["check_radii", "Assumption40", "assumption_40", "check_assumption_40",
           "theorem42_status", "theorem42_line", "agent_name", "pair_name",
           "PERIOD_SAMPLES"]

#: Grid points per period at which a time-varying formation is checked (Assumption 40).
PERIOD_SAMPLES = 3600


def check_radii(R: float, r: float) -> tuple[float, float]:
    """Validate the detection radius ``R`` (Assumption 38) and the safety radius ``r`` of (3.11).

    Parameters
    ----------
    R : float
        Detection (sensing) radius of Assumption 38.
    r : float
        Radius of the safety disc around an agent.

    Returns
    -------
    (float, float)
        ``(R, r)`` as floats.

    Raises
    ------
    InputError
        If a radius is not a finite number > 0, or if ``R <= 2r`` (the potential (3.11) would
        then have no repulsive region ``2r < ||r_ij|| < R``).

    Examples
    --------
    >>> check_radii(2, 0.25)
    (2.0, 0.25)
    """
    values: list[float] = []
    for name, value in (("detection radius R", R), ("safety radius r", r)):
        if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.integer,
                                                             np.floating)):
            raise InputError(f"{name} must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value) or value <= 0:
            raise InputError(f"{name} must be finite and > 0, got {value!r}")
        values.append(value)
    R, r = values
    if R <= 2 * r:
        raise InputError(f"need R > 2r for the potential (3.11), got R = {R:g}, r = {r:g} "
                         f"(2r = {2 * r:g})")
    return R, r


def agent_name(i: int) -> str:
    """``"the leader"`` for 0, ``"follower i"`` otherwise."""
    return "the leader" if i == 0 else f"follower {i}"


def pair_name(i: int, j: int) -> str:
    """``"followers 2 and 3"`` or ``"the leader and follower 1"`` (agents in any order)."""
    i, j = sorted((int(i), int(j)))
    return f"the leader and follower {j}" if i == 0 else f"followers {i} and {j}"


@dataclass(frozen=True)
class Assumption40:
    """The outcome of the Assumption 40 check.

    Attributes
    ----------
    holds : bool
        Every initial distance and every desired-formation distance exceeds ``R``.
    R : float
    pair : (int, int) or None
        The offending pair (agents ``0`` = leader, ``1..N``), the closest one; ``None`` when
        the assumption holds.
    distance : float or None
        Its distance (m).
    kind : {"initial", "formation"} or None
        Whether the initial configuration or the desired formation violates it.
    time : float or None
        For a time-varying formation, the grid instant of the violation (s).
    min_initial_distance, min_formation_distance : float
        The smallest initial distance and the smallest desired-formation distance (over the
        grid for a time-varying formation); ``inf`` with a single agent.
    """

    holds: bool
    R: float
    pair: tuple[int, int] | None = None
    distance: float | None = None
    kind: str | None = None
    time: float | None = None
    min_initial_distance: float = math.inf
    min_formation_distance: float = math.inf

    @property
    def message(self) -> str:
        """One line describing the violation (empty when the assumption holds)."""
        if self.holds:
            return ""
        assert self.pair is not None   # a violation names its pair
        who = pair_name(*self.pair)
        if self.kind == "initial":
            return (f"Assumption 40: {who} start {self.distance:.4g} m apart, within "
                    f"R = {self.R:g} m")
        when = "" if self.time is None else f" at t = {self.time:.4g} s"
        return (f"Assumption 40: {who} are {self.distance:.4g} m apart in the desired "
                f"formation{when}, within R = {self.R:g} m")

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return {"holds": self.holds, "R": self.R,
                "pair": None if self.pair is None else list(self.pair),
                "distance": self.distance, "kind": self.kind, "time": self.time,
                "min_initial_distance": _finite_or_none(self.min_initial_distance),
                "min_formation_distance": _finite_or_none(self.min_formation_distance),
                "message": self.message}


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _array(value: ArrayLike, name: str, shape_text: str, ndim: int) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers {shape_text}") from None
    if arr.ndim != ndim:
        raise InputError(f"{name} must have shape {shape_text}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite")
    return arr


def _closest_pair(points: NDArray[np.float64]
                  ) -> tuple[float, tuple[int, int] | None, int | None]:
    """``(distance, (i, j), k)`` of the closest pair over a stack ``(K, n, m)`` of points.

    ``k`` is the first sample at which that pair is (to rounding) at its closest.
    """
    n = points.shape[1]
    pairs = list(itertools.combinations(range(n), 2))
    if not pairs:
        return math.inf, None, None
    first = np.array([i for i, _ in pairs])
    second = np.array([j for _, j in pairs])
    d = np.linalg.norm(points[:, first] - points[:, second], axis=-1)  # (K, P)
    p = int(np.argmin(d.min(axis=0)))
    dmin = float(d[:, p].min())
    k = int(np.flatnonzero(d[:, p] <= dmin * (1 + 1e-12))[0])
    return dmin, pairs[p], k


#: Offsets as ``(times or None, array (K, N, m))``.
_OffsetGrid = tuple[NDArray[np.floating[Any]] | None, NDArray[np.float64]]


def _offset_grid(formation_offsets: ArrayLike | Callable[[float], ArrayLike], N: int, m: int,
                 period: float | None, samples: int, times: ArrayLike | None) -> _OffsetGrid:
    """Offsets as ``(times or None, array (K, N, m))``."""
    if callable(formation_offsets):
        return _callable_offsets(formation_offsets, N, m, period, samples)
    return _sampled_offsets(formation_offsets, N, m, times)


def _check_period(period: float | None, samples: int) -> float:
    """The period (returned as a float) and the grid points per period of a callable
    formation."""
    if period is None:
        raise InputError("a time-varying formation (callable offsets) needs its period")
    if isinstance(period, bool) or not isinstance(period, numbers.Real) or \
            not math.isfinite(period) or period <= 0:
        raise InputError(f"the formation period must be finite and > 0, got {period!r}")
    if isinstance(samples, bool) or not isinstance(samples, numbers.Integral) or \
            samples < 1:
        raise InputError(f"samples must be a positive integer, got {samples!r}")
    return float(period)


def _callable_offsets(formation_offsets: Callable[[float], ArrayLike], N: int, m: int,
                      period: float | None, samples: int) -> _OffsetGrid:
    """A callable formation on the grid ``t_k = k · period / samples``."""
    T = _check_period(period, samples)
    grid_t = np.arange(int(samples)) * (T / int(samples))
    values: list[NDArray[np.float64]] = []
    for t in grid_t:
        try:
            values.append(np.asarray(formation_offsets(float(t)), dtype=float))
        except (TypeError, ValueError) as exc:
            raise InputError(f"formation offsets at t = {t:g}: {exc}") from None
    try:
        grid = np.array(values, dtype=float)
    except ValueError:
        grid = np.zeros(0)
    if grid.shape != (grid_t.size, N, m) or not np.all(np.isfinite(grid)):
        raise InputError(f"the formation offsets must be finite arrays of shape ({N}, {m})")
    return grid_t, grid


def _sampled_offsets(formation_offsets: ArrayLike, N: int, m: int,
                     times: ArrayLike | None) -> _OffsetGrid:
    """A fixed formation ``(N, m)``, or offsets sampled over time ``(K, N, m)`` with their
    optional instants."""
    arr = _array(formation_offsets, "formation offsets", f"({N}, {m}) or (K, {N}, {m})",
                 np.ndim(formation_offsets))
    if arr.shape == (N, m):
        return None, arr[None]
    if arr.ndim == 3 and arr.shape[1:] == (N, m) and arr.shape[0] >= 1:
        if times is None:
            return None, arr
        times = _array(times, "times", f"({arr.shape[0]},)", 1)
        if times.shape != (arr.shape[0],):
            raise InputError(f"times must have one entry per offset sample ({arr.shape[0]}), "
                             f"got {times.size}")
        return times, arr
    raise InputError(f"formation offsets must have shape ({N}, {m}) or (K, {N}, {m}), got "
                     f"{arr.shape}")


def assumption_40(initial_positions: ArrayLike, leader_position: ArrayLike,
                  formation_offsets: ArrayLike | Callable[[float], ArrayLike], R: float,
                  period: float | None = None, samples: int = PERIOD_SAMPLES,
                  times: ArrayLike | None = None) -> Assumption40:
    """Evaluate Assumption 40 without raising; see :func:`check_assumption_40`.

    Returns
    -------
    Assumption40
    """
    if isinstance(R, bool) or not isinstance(R, (numbers.Real, np.floating)) or \
            not math.isfinite(R) or R <= 0:
        raise InputError(f"detection radius R must be finite and > 0, got {R!r}")
    R = float(R)
    followers = _array(initial_positions, "initial positions", "(N, m)", 2)
    N, m = followers.shape
    leader = _array(leader_position, "leader position", f"({m},)", 1)
    if leader.shape != (m,):
        raise InputError(f"the leader position has {leader.size} components, the followers {m}")
    initial = np.vstack([leader[None], followers])[None]
    d0, pair0, _ = _closest_pair(initial)
    times, grid = _offset_grid(formation_offsets, N, m, period, samples, times)
    desired = np.concatenate([np.zeros((grid.shape[0], 1, m)), grid], axis=1)  # leader at 0
    df, pairf, kf = _closest_pair(desired)
    common = {"R": R, "min_initial_distance": d0, "min_formation_distance": df}
    if pair0 is not None and d0 <= R:
        return Assumption40(False, pair=pair0, distance=d0, kind="initial", **common)
    if pairf is not None and df <= R:
        return Assumption40(False, pair=pairf, distance=df, kind="formation",
                            time=None if times is None else float(times[kf]), **common)
    return Assumption40(True, **common)


def check_assumption_40(initial_positions: ArrayLike, leader_position: ArrayLike,
                        formation_offsets: ArrayLike | Callable[[float], ArrayLike], R: float,
                        period: float | None = None, samples: int = PERIOD_SAMPLES,
                        times: ArrayLike | None = None) -> Assumption40:
    """Check Assumption 40: ``||r_i(0) - r_j(0)|| > R`` for every pair, and the desired
    formation keeps every inter-agent distance above ``R``.

    Parameters
    ----------
    initial_positions : array_like, shape (N, m)
        Initial follower positions ``r_i(0)``, ``i = 1..N``.
    leader_position : array_like, shape (m,)
        The leader's initial position ``r_0(0)`` (the leader is agent 0 and an obstacle like the
        followers, as in (3.14)).
    formation_offsets : array_like or callable
        A fixed formation: the offsets ``f_{i,r}``, shape (N, m).  A time-varying one: either
        offsets sampled over time, shape (K, N, m) (each sample is checked), or a callable
        ``f(t) -> (N, m)`` together with its ``period``, checked on the grid
        ``t_k = k · period / samples``, ``k = 0..samples-1``.
    R : float
        Detection radius of Assumption 38.
    period : float, optional
        Period of a callable formation (s).
    samples : int, optional
        Grid points per period (default :data:`PERIOD_SAMPLES`).
    times : array_like, shape (K,), optional
        The instants of sampled offsets (K, N, m), named in the message.

    Returns
    -------
    Assumption40
        With ``holds = True`` (a violation raises).

    Raises
    ------
    InputError
        One line naming the closest offending pair (agents ``0`` = leader, ``1..N``) and its
        distance, e.g. ``"Assumption 40: followers 2 and 3 start 1.2 m apart, within R = 2 m"``
        — the initial configuration is checked first, then the formation; also for malformed
        arrays.

    Notes
    -----
    Assumption 40 asks for strict inequalities, so a distance of exactly ``R`` is a violation.
    For a callable formation only the grid instants are checked: between them the desired
    distances of a rigidly rotating formation (the circular formation of §3.2.3.2) do not
    change, but those of an arbitrary callable could dip below ``R``; pass a finer grid
    (``samples``) when the offsets change quickly.

    References
    ----------
    Ajwad (2020), Assumption 40, §3.3.2.

    Examples
    --------
    >>> import numpy as np
    >>> x0 = [[-8, -5.5], [-6, 0], [-4.5, 5], [-6, 8]]
    >>> square = [[6, 6], [6, -6], [-6, 6], [-6, -6]]
    >>> check_assumption_40(x0, [0, 0], square, 2.0).holds
    True
    >>> try:
    ...     check_assumption_40([[0, 0], [1.2, 0]], [9, 9], [[5, 0], [-5, 0]], 2.0)
    ... except InputError as exc:
    ...     print(exc)
    Assumption 40: followers 1 and 2 start 1.2 m apart, within R = 2 m
    """
    status = assumption_40(initial_positions, leader_position, formation_offsets, R,
                           period=period, samples=samples, times=times)
    if not status.holds:
        raise InputError(status.message)
    return status


def theorem42_status(formulas: str = "corrected") -> Guarantee:
    """The status of Theorem 42 (collision-free practical formation tracking under (3.15)).

    Not established under either formula set (read from the verdicts the proof checker
    computes, :mod:`synth.guarantees`): even with every other step corrected, the proof in
    Appendix D does not follow (erratum E-D.11); only simulations support collision avoidance.

    Returns
    -------
    synth.guarantees.Guarantee

    Examples
    --------
    >>> g = theorem42_status()
    >>> g.established, g.errata
    (False, ('E-D.11',))
    """
    return guarantee("Theorem 42", formulas)


def theorem42_line(min_distance: float | None, r: float,
                   lower_bound: float | None = None) -> str:
    """The one-line Theorem 42 status printed next to a simulated run.

    Parameters
    ----------
    min_distance : float or None
        The smallest simulated inter-agent distance (m).
    r : float
        Safety radius; agents touch at ``2r``.
    lower_bound : float, optional
        A certified lower bound on the simulated minimum.

    Examples
    --------
    >>> theorem42_line(0.8911, 0.25)
    "collision avoidance: not established by the thesis's proof (E-D.11); simulated minimum \
distance 0.8911 m vs 2r = 0.5 m"
    """
    status = theorem42_status()
    errata = ", ".join(status.errata)
    head = ("collision avoidance: " + ("established" if status.established else
                                       f"not established by the thesis's proof ({errata})"))
    if min_distance is None:
        return head + "; no simulated distance"
    bound = "" if lower_bound is None else f" (certified >= {lower_bound:.6g} m)"
    return (f"{head}; simulated minimum distance {min_distance:.4g} m{bound} vs "
            f"2r = {2 * r:g} m")
