r"""A worst-case sampling search: schedules that make a sampled-data loop grow (``synth attack``).

A certificate says "stable for every schedule with intervals in ``(τ_m, τ_M)``"; a schedule
under which the loop grows says "not for this one".  Together they bracket the true limit:
``certified τ_M <= true limit <= smallest τ_M at which a destabilising schedule was found``.

Cyclic patterns and their growth rate
-------------------------------------
For a :class:`synth.certify.loop.SampledDataSystem` (``ζ = [ξ; z]``, ``ζ̇ = M ζ`` between resets,
clock ``l``'s instants zero its components of ``z``), a *cyclic pattern* (:class:`Pattern`)
gives every clock its instants within one cycle ``[0, T)``, repeated forever.  The state after
one cycle is ``Φ ζ(0)`` with the monodromy

.. math::

    Φ = e^{M (T - s_K)} R_K e^{M (s_K - s_{K-1})} \cdots R_1 e^{M s_1},

``s_1 < ... < s_K`` the distinct instants of the cycle and ``R_k`` the reset of every clock
sampled at ``s_k`` (:func:`monodromy`).  Under the repeated pattern ``||ζ(kT)||`` grows like
``ρ(Φ)^k``: the **growth rate** ``g = ln ρ(Φ) / T`` (:func:`growth_rate`) is the exact
asymptotic exponential rate of that schedule.  ``g > 0`` is a destabilising schedule; for a
certified decay rate ``α`` every schedule has ``g <= -α``, so a pattern with ``g > -α`` refutes
the certificate.  Every cyclic gap ``s_{k+1} - s_k`` of every clock (with the wrap-around
``T - s_last + s_first``) must lie strictly inside ``(τ_m, τ_M)``.

The search
----------
All instants lie on a grid ``δ = τ_M^- / Q`` (``τ_M^-`` just below ``τ_M``), so that every
factor ``e^{M kδ}`` is a power of one matrix (cached).  :func:`attack` climbs, in this order
and keeping the best pattern found:

1. synchronous periodic sampling, every admissible period on the grid;
2. synchronous cyclic patterns of 2–4 interval lengths (every clock together), by coordinate
   ascent from "long then short" starts;
3. per-clock phases of periodic sampling with the best period (clocks sampling at different
   times), by coordinate ascent and random restarts;
4. per-clock cyclic patterns of two interval lengths with phases (each clock its own pattern,
   one common cycle), by coordinate ascent from the best so far.

The search is a heuristic lower bound on the worst growth rate: it never proves stability.
:func:`min_destabilising_tau` scales the best pattern's intervals down (bisection on the
scale) to the smallest ``τ_M`` at which it still grows, and :func:`pattern_schedule` unrolls a
pattern into the instants of every link from ``t = 0`` (every link samples at 0, (2.11)) for
a recorded schedule that ``sim-validate run`` replays.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .exceptions import InputError

if TYPE_CHECKING:
    from .certify.loop import SampledDataSystem
    from .graph import Network
    from .progress import Progress

__all__ = ["Pattern", "AttackResult", "monodromy", "growth_rate", "attack", "FAMILIES", "bracket",
           "attack_range",
           "ATTACK_STATE_LIMIT",
           "min_destabilising_tau", "pattern_schedule", "write_schedule_csv", "GRID"]

#: Grid points per τ_M of the instants (``δ = τ_M^- / GRID``).
GRID = 16
#: States of the loop (``2N + 3L``) above which the search is refused: one evaluation costs a
#: few products of matrices of this size per sampling instant (measured: 92 states, 2.4 ms).
ATTACK_STATE_LIMIT = 400
#: Relative margin that keeps every interval strictly inside ``(τ_m, τ_M)`` (2.12).
BOUND_MARGIN = 1e-9


@dataclass
class Pattern:
    """One cycle of a periodic schedule: clock ``l`` samples at ``instants[l]`` (sorted, in
    ``[0, period)``), then again every ``period``.

    Attributes
    ----------
    period : float
    instants : list of ndarray
    kind : str
        Which family of the search found it.
    """

    period: float
    instants: list[NDArray[np.float64]]
    kind: str = "pattern"

    def gaps(self, clock: int) -> NDArray[np.float64]:
        """The cyclic intervals of one clock (the last one wraps around the cycle)."""
        s = np.asarray(self.instants[clock], dtype=float)
        return np.diff(np.r_[s, s[0] + self.period])

    def admissible(self, tau_m: float, tau_M: float) -> bool:
        """Every cyclic interval strictly inside ``(τ_m, τ_M)``."""
        for clock in range(len(self.instants)):
            g = self.gaps(clock)
            if g.size == 0 or np.any(g <= tau_m) or np.any(g >= tau_M):
                return False
        return True

    def scaled(self, factor: float) -> Pattern:
        """The pattern with every instant (and the cycle) multiplied by ``factor``."""
        return Pattern(self.period * factor, [np.asarray(s) * factor for s in self.instants],
                       self.kind)

    def longest_gap(self) -> float:
        """The longest cyclic interval of any clock."""
        return max(float(self.gaps(c).max()) for c in range(len(self.instants)))

    def shortest_gap(self) -> float:
        """The shortest cyclic interval of any clock."""
        return min(float(self.gaps(c).min()) for c in range(len(self.instants)))

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return {"kind": self.kind, "period": self.period,
                "instants": [[float(x) for x in s] for s in self.instants]}


class _Flow:
    """``e^{M s}`` with a cache keyed by the exact float ``s`` (grid steps repeat)."""

    def __init__(self, system: SampledDataSystem) -> None:
        self.M: NDArray[np.float64] = system.flow
        self.n: int = self.M.shape[0]
        self.zcols = [system.n + np.asarray(c) for c in system.clocks]
        self.cache: dict[float, NDArray[np.float64]] = {}

    def expm(self, s: float) -> NDArray[np.float64]:
        E = self.cache.get(s)
        if E is None:
            if len(self.cache) > 4096:
                self.cache.clear()
            E = scipy.linalg.expm(self.M * s)
            self.cache[s] = E
        return E


def monodromy(system: SampledDataSystem, pattern: Pattern,
              flow: _Flow | None = None) -> NDArray[np.float64]:
    """``Φ`` of the module docstring (the state after one cycle, ``ζ(T) = Φ ζ(0)``)."""
    flow = flow if flow is not None else _Flow(system)
    events: dict[float, list[int]] = {}
    for clock, s in enumerate(pattern.instants):
        for t in np.asarray(s, dtype=float):
            events.setdefault(float(t), []).append(clock)
    Phi = np.eye(flow.n)
    now = 0.0
    for t in sorted(events):
        if t > now:
            Phi = flow.expm(t - now) @ Phi
            now = t
        for clock in events[t]:
            Phi[flow.zcols[clock], :] = 0.0  # the reset zeroes the clock's z components
    if pattern.period > now:
        Phi = flow.expm(pattern.period - now) @ Phi
    return Phi


def growth_rate(system: SampledDataSystem, pattern: Pattern, flow: _Flow | None = None) -> float:
    """``g = ln ρ(Φ) / T`` (``-inf`` when ``Φ`` is nilpotent to rounding)."""
    rho = float(np.max(np.abs(np.linalg.eigvals(monodromy(system, pattern, flow)))))
    return math.log(rho) / pattern.period if rho > 0 else -math.inf


@dataclass
class AttackResult:
    """The outcome of :func:`attack`.

    Attributes
    ----------
    tau_m, tau_M : float
    growth_rate : float
        The largest growth rate found (``> 0``: a destabilising schedule).
    pattern : Pattern
        The schedule that gives it.
    by_kind : dict
        The best growth rate of each family of the search.
    evaluations : int
    seconds : float
    min_tau : float or None
        :func:`min_destabilising_tau` of the best pattern, when asked and destabilising.
    min_tau_pattern : Pattern or None
    min_tau_note : str
    """

    tau_m: float
    tau_M: float
    growth_rate: float
    pattern: Pattern
    by_kind: dict[str, float] = field(default_factory=dict)
    evaluations: int = 0
    seconds: float = 0.0
    min_tau: float | None = None
    min_tau_pattern: Pattern | None = None
    min_tau_note: str = ""

    @property
    def destabilising(self) -> bool:
        """A growth rate above 0: the pattern makes the loop grow."""
        return self.growth_rate > 0

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return {"tau_m": self.tau_m, "tau_M": self.tau_M, "growth_rate": self.growth_rate,
                "destabilising": self.destabilising, "pattern": self.pattern.as_dict(),
                "by_kind": self.by_kind, "evaluations": self.evaluations,
                "seconds": self.seconds, "min_tau": self.min_tau,
                "min_tau_pattern": (None if self.min_tau_pattern is None
                                    else self.min_tau_pattern.as_dict()),
                "min_tau_note": self.min_tau_note}


class _Search:
    def __init__(self, system: SampledDataSystem, tau_m: float, tau_M: float,
                 rng: np.random.Generator, deadline: float | None,
                 progress: Progress | None) -> None:
        self.system = system
        self.tau_m, self.tau_M = tau_m, tau_M
        self.top = tau_M * (1 - BOUND_MARGIN)
        self.delta = self.top / GRID
        self.kmin = max(1, int(math.floor(tau_m / self.delta)) + 1)  # k δ > τ_m
        while self.kmin * self.delta <= tau_m * (1 + BOUND_MARGIN):
            self.kmin += 1
        if self.kmin > GRID:
            raise InputError(f"no grid interval lies strictly inside (tau_m, tau_M) = "
                             f"({tau_m:g}, {tau_M:g})")
        self.flow = _Flow(system)
        self.rng = rng
        self.deadline = deadline
        self.progress = progress
        self.evaluations = 0
        self.best: tuple[float, Pattern | None] = (-math.inf, None)
        self.by_kind: dict[str, float] = {}
        self.L: int = system.L

    def out_of_time(self) -> bool:
        return self.deadline is not None and time.perf_counter() > self.deadline

    def score(self, pattern: Pattern) -> float:
        if not pattern.admissible(self.tau_m, self.tau_M):
            return -math.inf
        self.evaluations += 1
        g = growth_rate(self.system, pattern, self.flow)
        if g > self.best[0]:
            self.best = (g, pattern)
        if g > self.by_kind.get(pattern.kind, -math.inf):
            self.by_kind[pattern.kind] = g
        if self.progress is not None and self.evaluations % 50 == 0:
            self.progress.update(50, status=f"best growth {self.best[0]:.4g} 1/s")
        return g

    # -- the families -----------------------------------------------------------------------
    def synchronous(self, ks: Sequence[int], kind: str) -> Pattern:
        """All clocks sample together at the cumulative sums of ``ks`` (grid steps)."""
        t = np.cumsum([0] + list(ks[:-1])) * self.delta
        return Pattern(sum(ks) * self.delta, [t.copy() for _ in range(self.L)], kind)

    def periodic_scan(self) -> None:
        for k in range(self.kmin, GRID + 1):
            self.score(self.synchronous([k], "synchronous periodic"))

    def cyclic(self) -> None:
        grid = list(range(self.kmin, GRID + 1))
        for n in (2, 3, 4):
            for start in self._starts(n, grid):
                self._ascend_synchronous(list(start), grid, n)
                if self.out_of_time():
                    return

    def _starts(self, n: int, grid: list[int]) -> Iterator[list[int]]:
        lo, hi = grid[0], grid[-1]
        yield [hi] * (n - 1) + [lo]
        yield [hi] * (n // 2 + n % 2) + [lo] * (n // 2)
        yield [int(self.rng.choice(grid)) for _ in range(n)]

    def _ascend_synchronous(self, ks: list[int], grid: list[int], n: int) -> float:
        best = self.score(self.synchronous(ks, f"synchronous cyclic ({n} intervals)"))
        for _ in range(4):
            improved = False
            for i in range(n):
                for k in grid:
                    if k == ks[i]:
                        continue
                    trial = ks[:i] + [k] + ks[i + 1:]
                    g = self.score(self.synchronous(trial, f"synchronous cyclic ({n} "
                                                           "intervals)"))
                    if g > best:
                        best, ks, improved = g, trial, True
            if not improved or self.out_of_time():
                break
        return best

    def phased(self) -> None:
        """Periodic sampling with the best synchronous period, each clock its own phase."""
        periods = sorted(range(self.kmin, GRID + 1), reverse=True)[:3]
        for k in periods:
            for restart in range(3):
                phases = ([0] * self.L if restart == 0
                          else [int(x) for x in self.rng.integers(0, k, self.L)])
                self._ascend_phases(k, phases)
                if self.out_of_time():
                    return

    def _phased_pattern(self, k: int, phases: list[int]) -> Pattern:
        T = k * self.delta
        return Pattern(T, [np.array([p * self.delta]) for p in phases], "per-link phases")

    def _ascend_phases(self, k: int, phases: list[int]) -> float:
        best = self.score(self._phased_pattern(k, phases))
        for _ in range(3):
            improved = False
            for clock in range(self.L):
                for p in range(k):
                    if p == phases[clock]:
                        continue
                    trial = phases[:clock] + [p] + phases[clock + 1:]
                    g = self.score(self._phased_pattern(k, trial))
                    if g > best:
                        best, phases, improved = g, trial, True
                if self.out_of_time():
                    return best
            if not improved:
                break
        return best

    def per_clock(self) -> None:
        """Each clock: two intervals (a, c - a) and a phase, one common cycle of c steps."""
        grid = range(self.kmin, GRID + 1)
        for c in sorted({2 * GRID, GRID + self.kmin, 2 * GRID - 2}, reverse=True):
            splits = [a for a in grid if self.kmin <= c - a <= GRID]
            if splits and self._ascend_per_clock(c, splits):
                return

    def _ascend_per_clock(self, c: int, splits: list[int]) -> bool:
        """Coordinate ascent over the clocks' ``(a, phase)`` on a cycle of ``c`` steps, from
        every clock at ``(splits[-1], 0)``; True when the time ran out."""
        state = [(splits[-1], 0) for _ in range(self.L)]
        best = self.score(self._per_clock_pattern(c, state))
        for _ in range(2):
            improved = False
            for clock in range(self.L):
                best, state, better = self._improve_clock(c, splits, state, clock, best)
                improved = improved or better
                if self.out_of_time():
                    return True
            if not improved:
                break
        return False

    def _improve_clock(self, c: int, splits: list[int], state: list[tuple[int, int]],
                       clock: int, best: float) -> tuple[float, list[tuple[int, int]], bool]:
        """Try every ``(a, phase)`` of one clock, keeping each improvement: ``(best, state,
        improved)``."""
        improved = False
        for a in splits:
            for phase in range(0, c, max(1, c // 8)):
                if (a, phase) == state[clock]:
                    continue
                trial = state[:clock] + [(a, phase)] + state[clock + 1:]
                g = self.score(self._per_clock_pattern(c, trial))
                if g > best:
                    best, state, improved = g, trial, True
        return best, state, improved

    def _per_clock_pattern(self, c: int, state: list[tuple[int, int]]) -> Pattern:
        T = c * self.delta
        inst = []
        for a, phase in state:
            s = np.sort(np.mod(np.array([phase, phase + a]), c)) * self.delta
            inst.append(s)
        return Pattern(T, inst, "per-link cyclic")


def _check_bounds(tau_m: float, tau_M: float) -> None:
    if not (np.isfinite(tau_M) and tau_M > 0):
        raise InputError(f"tau_M must be finite and > 0, got {tau_M!r}")
    if not (np.isfinite(tau_m) and 0 <= tau_m < tau_M):
        raise InputError(f"need 0 <= tau_m < tau_M, got tau_m = {tau_m!r}, tau_M = {tau_M!r}")


#: The families of the search, in the order they run.
FAMILIES = ("periodic", "cyclic", "phased", "per-link")


def attack(system: SampledDataSystem, tau_M: float, tau_m: float = 0.0, seed: int = 0,
           time_limit: float | None = None, min_tau: bool = False,
           families: Sequence[str] = FAMILIES, progress: Progress | None = None) -> AttackResult:
    """Search cyclic schedules with intervals in ``(τ_m, τ_M)`` for the largest growth rate.

    Parameters
    ----------
    system : SampledDataSystem
    tau_M, tau_m : float
    seed : int
        Seed of the random restarts (the result is reproducible bit for bit).
    time_limit : float, optional
        Seconds after which no new family or restart is started.
    min_tau : bool
        Also scale the best destabilising pattern down to the smallest ``τ_M`` at which it
        still grows (:func:`min_destabilising_tau`).
    families : sequence of str
        Which families of the module docstring to run (default: all, :data:`FAMILIES`).
    progress : synth.progress.Progress, optional

    Returns
    -------
    AttackResult
    """
    _check_bounds(tau_m, tau_M)
    start = time.perf_counter()
    deadline = None if time_limit is None else start + time_limit
    search = _Search(system, tau_m, tau_M, np.random.default_rng(seed), deadline, progress)
    unknown = set(families) - set(FAMILIES)
    if unknown or not families:
        raise InputError(f"unknown search families {sorted(unknown)} (valid: "
                         f"{', '.join(FAMILIES)})")
    runs: Mapping[str, Callable[[], None]] = {
        "periodic": search.periodic_scan, "cyclic": search.cyclic, "phased": search.phased,
        "per-link": search.per_clock}
    for name in FAMILIES:
        if name in families and not (name != "periodic" and search.out_of_time()):
            runs[name]()
    g, pattern = search.best
    assert pattern is not None   # every family scores an admissible pattern first
    result = AttackResult(tau_m, tau_M, g, pattern, dict(search.by_kind), search.evaluations)
    if min_tau and g > 0:
        result.min_tau, result.min_tau_pattern, result.min_tau_note = min_destabilising_tau(
            system, pattern, tau_m, flow=search.flow)
    result.seconds = time.perf_counter() - start
    return result


def attack_range(system: SampledDataSystem, taus: Sequence[float], tau_m: float = 0.0,
                 seed: int = 0, families: Sequence[str] = FAMILIES,
                 progress: Progress | None = None) -> list[AttackResult]:
    """:func:`attack` at every ``τ_M`` of ``taus`` (each above ``τ_m``): the worst growth rate
    found as a function of the largest interval.  Returns the list of :class:`AttackResult`."""
    taus = [float(t) for t in taus]
    if not taus:
        raise InputError("the range of tau_M is empty")
    for t in taus:
        _check_bounds(tau_m, t)
    return [attack(system, t, tau_m, seed=seed, families=families, progress=progress)
            for t in taus]


def min_destabilising_tau(system: SampledDataSystem, pattern: Pattern, tau_m: float = 0.0,
                          rel_tol: float = 1e-4,
                          flow: _Flow | None = None) -> tuple[float, Pattern, str]:
    """The smallest ``τ_M`` at which ``pattern``, scaled, still grows: a bisection on the scale
    ``s`` of every interval (``g(s) > 0``), from ``s = 1`` down to the scale at which the
    shortest interval reaches ``τ_m``.

    Returns ``(τ, scaled pattern, note)`` with ``τ`` just above the scaled pattern's longest
    interval (so the pattern is admissible for every ``τ_M >= τ``).
    """
    flow = flow if flow is not None else _Flow(system)
    if growth_rate(system, pattern, flow) <= 0:
        raise InputError("min_destabilising_tau: the pattern does not grow (growth rate <= 0)")
    hi = 1.0
    lo = tau_m / pattern.shortest_gap() * (1 + 2 * BOUND_MARGIN) if tau_m > 0 else 0.0
    note = "bisection on the scale of the best pattern"
    if lo > 0 and growth_rate(system, pattern.scaled(lo), flow) > 0:
        hi, note = lo, "limited by tau_m: the pattern still grows at its shortest scale"
    else:
        while hi - lo > rel_tol * hi:
            mid = (lo + hi) / 2
            if mid > 0 and growth_rate(system, pattern.scaled(mid), flow) > 0:
                hi = mid
            else:
                lo = mid
    best = pattern.scaled(hi)
    return best.longest_gap() * (1 + 2 * BOUND_MARGIN), best, note


def pattern_schedule(pattern: Pattern, links: Sequence[tuple[int, int]], duration: float,
                     tau_m: float, tau_M: float) -> dict[tuple[int, int], NDArray[np.float64]]:
    """Unroll ``pattern`` into every link's instants on ``[0, duration]``.

    Every link samples at ``t = 0`` (2.11); the pattern starts at ``t_s`` (just above ``τ_m``)
    and link ``l``'s first pattern instant gets an extra sample halfway when the gap from 0
    reaches ``τ_M``.  Each link also gets its first instant after ``duration``.

    Returns
    -------
    dict
        ``{(receiver, sender): ndarray of instants}``.
    """
    start = tau_m * (1 + 1e-6) + 1e-12
    out: dict[tuple[int, int], NDArray[np.float64]] = {}
    for link, inst in zip(links, pattern.instants):
        inst = np.asarray(inst, dtype=float)
        cycles = int(math.ceil(duration / pattern.period)) + 2
        t = (start + (inst[None, :] + pattern.period * np.arange(cycles)[:, None])).ravel()
        t = np.sort(t)
        first = t[0]
        head = [0.0]
        if first >= tau_M:
            head.append(first / 2)
        t = np.r_[head, t]
        after = np.flatnonzero(t > duration)
        out[link] = t[:after[0] + 1] if after.size else t
        gaps = np.diff(out[link])
        if np.any(gaps <= tau_m) or np.any(gaps >= tau_M):
            # e.g. tau_M < 2 tau_m: the extra first sample at half the first gap falls below
            # tau_m; no schedule of this pattern starting with every link at t = 0 exists
            raise InputError(f"link {link}: the unrolled pattern leaves (tau_m, tau_M) = "
                             f"({tau_m:g}, {tau_M:g}) s; no schedule can be written")
    return out


def write_schedule_csv(instants: Mapping[tuple[int, int], Sequence[float] | NDArray[np.float64]],
                       path: str | PathLike[str]) -> None:
    """Write ``{(receiver, sender): times}`` as ``receiver,sender,time`` rows (the recorded
    schedule of ``sim-validate``, :mod:`sim_validate.schedule`), atomically."""
    from .fileio import atomic_open

    with atomic_open(path, "w") as fh:
        fh.write("receiver,sender,time\n")
        for (i, j), times in sorted(instants.items()):
            for t in times:
                fh.write(f"{i},{j},{float(t)!r}\n")


def bracket(network: Network, theta: float, lam: float, cbar: float, tau_m: float,
            certified: float | None, seed: int = 0, refinements: int = 3,
            progress: Progress | None = None) -> dict[str, Any] | None:
    """The bracket ``certified τ_M <= true limit <= smallest destabilising τ_M found``.

    The synchronous families run at ``τ = 1.1, 1.25, 1.5, 2, 3 x certified`` until a
    destabilising pattern is found and scaled down (:func:`min_destabilising_tau`); then every
    family searches again just below the smallest ``τ_M`` found so far (the grid of the
    instants is then finer, and the per-link families get their turn), up to ``refinements``
    times while that lowers it by more than 0.5 %.  The ratio ``certified / found`` (at most
    1) measures what the certificate leaves on the table.
    """
    from .certify.loop import consensus_loop

    if certified is None or not certified > 0:
        return None
    system = consensus_loop(network, theta, lam, cbar, structure="full")
    if system.n + system.p > ATTACK_STATE_LIMIT:
        raise InputError(f"{network.name}: the loop has {system.n + system.p} states, above the "
                         f"{ATTACK_STATE_LIMIT} the schedule search accepts")
    best, tau = _first_destabilising(system, tau_m, certified, seed, progress)
    if best is None:
        return {"certified": certified, "min_tau": None, "ratio": None, "kind": None,
                "searched_up_to": tau}
    best = _refine_bracket(system, best, tau_m, certified, seed, refinements, progress)
    min_tau = _min_tau(best)
    return {"certified": certified, "min_tau": min_tau,
            "ratio": certified / min_tau, "kind": best.pattern.kind,
            "searched_at": best.tau_M, "growth_rate": best.growth_rate,
            "note": best.min_tau_note}


def _min_tau(result: AttackResult) -> float:
    """The scaled-down ``τ_M`` of a destabilising result of ``attack(..., min_tau=True)``."""
    assert result.min_tau is not None   # set by attack for every destabilising pattern
    return result.min_tau


def _first_destabilising(system: SampledDataSystem, tau_m: float, certified: float, seed: int,
                         progress: Progress | None) -> tuple[AttackResult | None, float]:
    """The synchronous families at ``1.1 ... 3 x certified`` (those above ``τ_m``) until one
    is destabilising: ``(its result or None, the last τ_M tried)``."""
    tau = certified
    for factor in (1.1, 1.25, 1.5, 2.0, 3.0):
        tau = factor * certified
        if tau <= tau_m:
            continue
        result = attack(system, tau, tau_m, seed=seed, min_tau=True,
                        families=("periodic", "cyclic"), progress=progress)
        if result.destabilising:
            return result, tau
    return None, tau


def _refine_bracket(system: SampledDataSystem, best: AttackResult, tau_m: float,
                    certified: float, seed: int, refinements: int,
                    progress: Progress | None) -> AttackResult:
    """Every family just below the smallest destabilising ``τ_M`` found, up to
    ``refinements`` times while that lowers it by more than 0.5 %."""
    for _ in range(refinements):
        tau = _min_tau(best) * (1 - 5e-3)
        if tau <= max(tau_m, certified):
            break
        result = attack(system, tau, tau_m, seed=seed, min_tau=True, progress=progress)
        if not result.destabilising or _min_tau(result) >= _min_tau(best) * (1 - 5e-3):
            if result.destabilising and _min_tau(result) < _min_tau(best):
                best = result
            break
        best = result
    return best
