"""Asynchronous sampling schedules: the instants t_k^{i,j} of (2.11)–(2.12), per link.

Conventions (those of the thesis, §2.3.1):

* Followers are numbered 1..N and the leader is 0.
* A *link* is a pair ``(i, j)`` of Python ints, receiver first: follower ``i`` receives
  follower ``j``'s position (an edge ``j -> i`` of :class:`synth.graph.Network`); ``j = 0`` is
  the leader (``i`` is pinned); ``j = i`` is ``i``'s measurement of its own position.  The
  leader receives nothing, so ``i >= 1`` always.
* Every link ``l`` has its own sampling instants, which must satisfy, with *strict*
  inequalities,

      0 = t_0 < t_1 < ... < t_k < ...                (2.11)
      tau_m < t_{k+1} - t_k < tau_M   for all k      (2.12)

  An interval is the floating-point difference ``numpy.diff(times)``, which is what a
  simulation sees.

A :class:`Schedule` is an immutable container of such instants; :meth:`Schedule.validate`
checks (2.11)–(2.12) against a network's links and names the first offending link and time.
The generators (:func:`random_schedule`, :func:`periodic_schedule`,
:func:`synchronous_schedule`) cover a *horizon* T: each link receives every instant ``<= T``
and, in addition, the first instant ``> T``, so that the interval containing T is complete and
``validate(..., duration=T)`` holds.

CSV format (:func:`read_schedule_csv`, :meth:`Schedule.to_csv`)::

    receiver,sender,time
    1,1,0.0
    1,0,0.0
    2,1,0.0
    1,1,0.0473

one row per sample; sender 0 is the leader and ``receiver == sender`` a self-measurement.  Rows
may come in any order; within a link the times must strictly increase in file order.

Packet loss (Remark 23): :func:`with_packet_loss` drops samples at random and lists the
intervals of the thinned schedule that reach τ_M, where the observer's guarantee is lost.
"""

from __future__ import annotations

import io
import math
import os
import re
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TypeGuard

import numpy as np
from numpy.typing import ArrayLike, NDArray

from synth import validation
from synth.exceptions import InternalError
from synth.graph import Network
from synth.validation import call_as
from synth.validation import is_integer as _is_int
from synth.validation import short_repr as _short

from .exceptions import ScheduleError
from .model import LoopModel

__all__ = [
    "Schedule",
    "links_of",
    "random_schedule",
    "periodic_schedule",
    "synchronous_schedule",
    "read_schedule_csv",
    "with_packet_loss",
    "event_arrays",
]

#: A link (receiver i, sender j).
Link = tuple[int, int]
#: What the functions accept as the links to serve.
Links = Network | Iterable[Link]
#: A seed: an int >= 0 or a numpy Generator.
Seed = int | np.random.Generator

#: The CSV header, fields in this order.
CSV_FIELDS = ("receiver", "sender", "time")
_INT_RE = re.compile(r"[+-]?[0-9]+")


# ---------------------------------------------------------------------- validation helpers
def _fmt(x):
    """A number in messages: 12 significant digits (0.15, not 0.1499999999999999)."""
    return f"{float(x):.12g}"


def _fmt_two(a, b):
    """Format two numbers so that they differ in the message when they differ in value."""
    sa, sb = _fmt(a), _fmt(b)
    if sa == sb and a != b:
        sa, sb = repr(float(a)), repr(float(b))
    return sa, sb


def _checked(helper, *args):
    """Call a :mod:`synth.validation` helper, re-raising its error as :class:`ScheduleError`."""
    return call_as(ScheduleError, helper, *args)


def _link(obj):
    """Normalise ``obj`` into a link ``(i, j)`` of Python ints or raise :class:`ScheduleError`."""
    if (
        not isinstance(obj, (tuple, list))
        or len(obj) != 2
        or not all(_is_int(x) for x in obj)
    ):
        raise ScheduleError(
            f"invalid link {_short(obj)}: expected a pair (receiver i, sender j) of integers"
        )
    i, j = int(obj[0]), int(obj[1])
    if i < 1:
        raise ScheduleError(
            f"invalid link ({i}, {j}): the receiver must be a follower >= 1 "
            "(the leader 0 receives nothing)"
        )
    if j < 0:
        raise ScheduleError(f"invalid link ({i}, {j}): the sender must be >= 0 (0 is the leader)")
    return (i, j)


def _is_network(obj: object) -> TypeGuard[Network]:
    return all(hasattr(obj, name) for name in ("N", "edges", "pinned"))


def _as_links(links: Links) -> list[Link]:
    """A sorted list of distinct links from a :class:`~synth.graph.Network` or an iterable."""
    if _is_network(links):
        return links_of(links)
    if isinstance(links, (str, bytes)) or not hasattr(links, "__iter__"):
        raise ScheduleError(
            f"links must be a Network or a sequence of (i, j) pairs, got {_short(links)}"
        )
    seen = set()
    for obj in links:
        link = _link(obj)
        if link in seen:
            raise ScheduleError(f"duplicate link {link}")
        seen.add(link)
    return sorted(seen)


def _rng(seed):
    """``numpy.random.default_rng(seed)`` for an int >= 0 or a Generator (used as is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if not _is_int(seed) or seed < 0:
        raise ScheduleError(
            f"seed must be an integer >= 0 or a numpy Generator, got {_short(seed)}"
        )
    return np.random.default_rng(int(seed))


def _per_link(value, links, name, check):
    """Expand a float or a dict ``link -> float`` into a dict over ``links``, each checked."""
    if isinstance(value, Mapping):
        given = {}
        for key, v in value.items():
            given[_link(key)] = v
        for link in links:
            if link not in given:
                raise ScheduleError(f"{name}: missing link {link}")
        known = set(links)
        for link in sorted(given):
            if link not in known:
                raise ScheduleError(f"{name}: unknown link {link}")
        return {link: check(given[link], f"{name} of link {link}") for link in links}
    v = check(value, name)
    return dict.fromkeys(links, v)


# ---------------------------------------------------------------------- links
def links_of(network: Network) -> list[Link]:
    """Every link of ``network``, sorted.

    For each follower ``i``: the self-measurement ``(i, i)``, one link ``(i, j)`` per
    in-neighbour ``j`` (edge ``j -> i``) and ``(i, 0)`` when ``i`` is pinned to the leader.

    Parameters
    ----------
    network : synth.graph.Network

    Returns
    -------
    list of tuple of int
        The links ``(receiver, sender)`` in increasing order.

    Examples
    --------
    >>> from synth.graph import Network
    >>> net = Network.from_edges(3, [[1, 2], [2, 3]], [1])
    >>> links_of(net) == [(1, 0), (1, 1), (2, 1), (2, 2), (3, 2), (3, 3)]
    True
    """
    if not _is_network(network):
        raise ScheduleError(f"expected a synth.graph.Network, got {_short(network)}")
    links = {(i, i) for i in range(1, int(network.N) + 1)}
    links.update((int(i), int(j)) for j, i, _ in network.edges)
    links.update((int(i), 0) for i in network.pinned)
    return sorted(links)


# ---------------------------------------------------------------------- the container
class Schedule:
    """Per-link sampling instants ``t_k^{i,j}`` (immutable).

    Parameters
    ----------
    instants : dict
        ``{(i, j): array_like of float, shape (n_l,)}``; the times of link ``(i, j)``.  They are
        stored as read-only float64 copies, in the given order (an order that violates (2.11)
        is kept and reported by :meth:`validate`).
    horizon : float, optional
        The duration ``T >= 0`` the schedule is meant to cover (informative; the generators set
        it).

    Raises
    ------
    ScheduleError
        A key that is not a link, times that are not a finite 1-D array, a bad horizon.

    Examples
    --------
    >>> s = Schedule({(1, 1): [0.0, 0.05, 0.11], (1, 0): [0.0, 0.07]})
    >>> s.links, len(s)
    ([(1, 0), (1, 1)], 5)
    >>> t, i, j = s.events()
    >>> bool(np.array_equal(t, [0.0, 0.0, 0.05, 0.07, 0.11])) and j.tolist() == [0, 1, 1, 0, 1]
    True
    """

    __slots__ = ("_times", "_links", "_horizon", "_events")

    def __init__(self, instants: Mapping[Link, ArrayLike], horizon: float | None = None) -> None:
        if not isinstance(instants, Mapping):
            raise ScheduleError(
                f"instants must be a mapping {{(i, j): times}}, got {type(instants).__name__}"
            )
        times = {}
        for key, values in instants.items():
            link = _link(key)
            if link in times:
                raise ScheduleError(f"duplicate link {link}")
            try:
                arr = np.array(values, dtype=np.float64)
            except (TypeError, ValueError):
                raise ScheduleError(f"link {link}: the times are not numbers") from None
            if arr.ndim != 1:
                raise ScheduleError(
                    f"link {link}: the times must be a 1-D sequence, got shape {arr.shape}"
                )
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise ScheduleError(f"link {link}: time #{bad[0]} is not finite ({arr[bad[0]]})")
            arr += 0.0  # -0.0 -> 0.0
            times[link] = arr
        if horizon is not None:
            horizon = _checked(validation.nonnegative_number, horizon, "horizon")
        self._init(times, horizon)

    def _init(self, times, horizon):
        for arr in times.values():
            arr.setflags(write=False)
        self._times = times
        self._links = tuple(sorted(times))
        self._horizon = horizon
        self._events = None

    @classmethod
    def _trusted(cls, times, horizon):
        """Build from already validated float64 arrays (no copy, no checks)."""
        self = cls.__new__(cls)
        self._init(times, horizon)
        return self

    # ------------------------------------------------------------------ data
    @property
    def links(self) -> list[Link]:
        """The links of the schedule (sorted list of ``(i, j)``)."""
        return list(self._links)

    @property
    def horizon(self) -> float | None:
        """The duration the schedule covers (``None`` when unknown)."""
        return self._horizon

    def _get(self, link):
        link = _link(link)
        try:
            return self._times[link]
        except KeyError:
            raise ScheduleError(f"unknown link {link}: the schedule has no such link") from None

    def times(self, link: Link) -> np.ndarray:
        """The sampling instants of ``link`` (read-only float64 array).

        Raises
        ------
        ScheduleError
            When ``link`` is not in the schedule.
        """
        return self._get(link)

    def intervals(self, link: Link) -> np.ndarray:
        """The sampling intervals ``t_{k+1} - t_k`` of ``link`` (float64 array, one shorter)."""
        return np.diff(self._get(link))

    def __len__(self) -> int:
        """The total number of samples over all links."""
        return sum(arr.size for arr in self._times.values())

    def __contains__(self, link):
        try:
            return _link(link) in self._times
        except ScheduleError:
            return False

    def __repr__(self):
        horizon = "" if self._horizon is None else f", horizon={_fmt(self._horizon)}"
        return f"Schedule({len(self._links)} links, {len(self)} samples{horizon})"

    def events(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All samples merged in time order.

        Returns
        -------
        time : ndarray of float64, shape (n,)
        receiver, sender : ndarray of int64, shape (n,)
            Sample ``k`` is link ``(receiver[k], sender[k])`` at ``time[k]``.  Ties are broken
            by receiver, then sender (a stable lexicographic sort on (time, receiver, sender)),
            so the order is deterministic.  The arrays are read-only.
        """
        if self._events is None:
            sizes = [self._times[link].size for link in self._links]
            if self._links:
                time = np.concatenate([self._times[link] for link in self._links])
            else:
                time = np.empty(0)
            receiver = np.repeat(np.array([i for i, _ in self._links], dtype=np.int64), sizes)
            sender = np.repeat(np.array([j for _, j in self._links], dtype=np.int64), sizes)
            order = np.lexsort((sender, receiver, time))  # last key is the primary one
            events = (time[order], receiver[order], sender[order])
            for arr in events:
                arr.setflags(write=False)
            self._events = events
        return self._events

    def restricted(self, t_end: float) -> Schedule:
        """The schedule without the samples after ``t_end`` (samples ``<= t_end`` are kept).

        The horizon becomes ``t_end`` (or stays, when it is already smaller).
        """
        t_end = _checked(validation.nonnegative_number, t_end, "t_end")
        times = {}
        for link, arr in self._times.items():
            n = int(np.searchsorted(arr, t_end, side="right")) if _is_sorted(arr) else None
            times[link] = arr[:n].copy() if n is not None else arr[arr <= t_end]
        horizon = t_end if self._horizon is None else min(self._horizon, t_end)
        return Schedule._trusted(times, horizon)

    # ------------------------------------------------------------------ checks
    def validate(
        self,
        links: Links,
        tau_m: float,
        tau_M: float,
        duration: float | None = None,
        source: str | None = None,
    ) -> None:
        """Check (2.11)–(2.12) for every link of ``links``; raise on the first violation.

        Parameters
        ----------
        links : synth.graph.Network or sequence of (i, j)
            The links the schedule must serve (a network stands for :func:`links_of`).
        tau_m, tau_M : float
            The sampling bounds of (2.12), ``0 <= tau_m < tau_M``.
        duration : float, optional
            When given, the run length T: the last sample of every link must be
            ``> T - tau_M``, otherwise the next sample (after T) would come at least tau_M later.
        source : str, optional
            Prefix of the messages (e.g. the CSV file name).

        Raises
        ------
        ScheduleError
            Naming the link and time: a missing link (no samples), a link that is not in
            ``links``, a first sample not at t = 0 (2.11), times that do not strictly increase
            (2.11), an interval not strictly inside (tau_m, tau_M) (2.12), a last sample that
            leaves ``>= tau_M`` uncovered before ``duration``.  Checked in this order; links in
            increasing order.
        """
        where = f"{source}: " if source else ""
        try:
            tau_m, tau_M = _checked(validation.sampling_bounds, tau_m, tau_M)
            if duration is not None:
                duration = _checked(validation.nonnegative_number, duration, "duration")
            expected = _as_links(links)
        except ScheduleError as exc:
            raise ScheduleError(f"{where}{exc}") from None
        self._check_links(expected, where)
        for link in expected:
            _check_link_times(self._times[link], link, tau_m, tau_M, duration, where)

    def _check_links(self, expected, where):
        """Every link of ``expected`` has samples, and the schedule has no other link."""
        expected_set = set(expected)
        for link in expected:
            if link not in self._times or self._times[link].size == 0:
                raise ScheduleError(f"{where}missing link {link}: the schedule has no samples")
        for link in self._links:
            if link not in expected_set:
                raise ScheduleError(f"{where}unknown link {link}: not a link of the network")

    # ------------------------------------------------------------------ I/O
    def to_csv(self, path: str | os.PathLike) -> None:
        """Write the schedule as CSV (see the module docstring).

        Rows are sorted by (receiver, sender, time); times are written with ``repr``, the
        shortest decimal that reads back to the same float, so :func:`read_schedule_csv` returns
        bit-identical arrays for any schedule whose times strictly increase per link.  Links
        without samples and the horizon are not stored.  The file is written atomically
        (:func:`synth.fileio.atomic_write_text`): an interrupted write leaves no file, or the
        old one.

        Raises
        ------
        ScheduleError
            When the file cannot be written.
        """
        parts = [",".join(CSV_FIELDS), "\n"]
        for link in self._links:
            prefix = f"{link[0]},{link[1]},"
            values = np.sort(self._times[link]).tolist()
            if values:
                parts.extend((prefix, f"\n{prefix}".join(map(repr, values)), "\n"))
        from synth.fileio import atomic_write_text

        try:
            atomic_write_text(Path(path), "".join(parts))
        except OSError as exc:
            reason = exc.strerror or exc
            raise ScheduleError(f"{path}: cannot write the schedule: {reason}") from None


def _check_link_times(t, link, tau_m, tau_M, duration, where):
    """(2.11)–(2.12) for the sampling times ``t`` of one link, and the coverage of
    ``duration``; raise on the first violation (in the order of :meth:`Schedule.validate`)."""
    if t[0] != 0.0:
        raise ScheduleError(
            f"{where}link {link}: first sample at t = {_fmt(t[0])} s, "
            "but (2.11) requires t_0 = 0"
        )
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        k = bad[0]
        now, prev = _fmt_two(t[k + 1], t[k])
        raise ScheduleError(
            f"{where}link {link}: time {now} does not increase (previous {prev})"
        )
    bad = np.flatnonzero((d <= tau_m) | (d >= tau_M))  # (2.12), strict
    if bad.size:
        k = bad[0]
        length = _fmt_two(d[k], tau_m if d[k] <= tau_m else tau_M)[0]
        raise ScheduleError(
            f"{where}link {link}: interval {length} s from t = {_fmt(t[k])} to "
            f"{_fmt(t[k + 1])} is outside ({_fmt(tau_m)}, {_fmt(tau_M)}), "
            "violating (2.12)"
        )
    if duration is not None and duration - t[-1] >= tau_M:
        raise ScheduleError(
            f"{where}link {link}: last sample at t = {_fmt(t[-1])} s leaves "
            f"{_fmt(duration - t[-1])} s >= tau_M = {_fmt(tau_M)} s uncovered before "
            f"the end t = {_fmt(duration)} s"
        )


def _is_sorted(arr):
    return arr.size < 2 or bool(np.all(arr[1:] >= arr[:-1]))


# ---------------------------------------------------------------------- generators
def _horizon(horizon):
    return _checked(validation.positive_number, horizon, "horizon")


def _random_instants(rng, lo, hi, horizon):
    """``0, t_1, ...`` with intervals uniform on [lo, hi], up to the first instant > horizon."""
    mean = 0.5 * (lo + hi)
    expected = horizon / mean
    spread = (hi - lo) / (mean * math.sqrt(12.0))  # coefficient of variation of one interval
    n = int(math.ceil(expected + 4.0 * spread * math.sqrt(expected))) + 8
    pieces = [np.zeros(1)]
    last = 0.0
    while last <= horizon:
        d = rng.uniform(lo, hi, n)
        np.clip(d, lo, hi, out=d)
        d[0] += last
        t = np.cumsum(d)  # sequential sums t_{k+1} = fl(t_k + d_k), as in the error bound
        pieces.append(t)
        last = float(t[-1])
        n = int(math.ceil((horizon - last) / mean * 1.1)) + 8 if last <= horizon else 0
    t = np.concatenate(pieces)
    stop = int(np.searchsorted(t, horizon, side="right"))  # the first instant > horizon
    return t[: stop + 1]


def random_schedule(
    links: Links, tau_m: float, tau_M: float, horizon: float, seed: Seed
) -> Schedule:
    """Independent random sampling on every link, intervals uniform on (τ_m, τ_M).

    Each link starts at ``t_0 = 0`` (2.11) and its intervals are i.i.d. uniform on the open
    interval (τ_m, τ_M) (2.12); links are drawn one after the other in increasing order from
    one generator, so a seed reproduces the schedule bit for bit.  Every link gets all its
    instants ``<= horizon`` and the first instant ``> horizon``.

    Parameters
    ----------
    links : synth.graph.Network or sequence of (i, j)
    tau_m, tau_M : float
        ``0 <= tau_m < tau_M``.
    horizon : float
        The duration T > 0 to cover.
    seed : int or numpy.random.Generator
        An int seeds :func:`numpy.random.default_rng`; a Generator is used (and advanced) as is.

    Returns
    -------
    Schedule
        With ``horizon = T``; it satisfies ``validate(links, tau_m, tau_M, duration=T)``.

    Raises
    ------
    ScheduleError
        Bad bounds, horizon, seed or links.

    Notes
    -----
    The instants are the sequential floating-point sums ``t_{k+1} = fl(t_k + d_k)``.  Each
    rounding moves the difference ``fl(t_{k+1} - t_k)`` away from ``d_k`` by at most
    ``ulp(T')/2 + ulp(tau_M)/2 <= ulp(T')``, with ``T' = T + tau_M`` the largest instant.  The
    ``d_k`` are therefore drawn uniform on ``[tau_m + delta, tau_M - delta]`` with
    ``delta = 2 ulp(T')`` (about 3e-14 for T = 60 s), so that the intervals, as computed, never
    reach an endpoint; the change of distribution is below any statistical resolution.

    Examples
    --------
    >>> s = random_schedule([(1, 1), (1, 0)], 0.01, 0.1, horizon=5.0, seed=1)
    >>> s.validate([(1, 0), (1, 1)], 0.01, 0.1, duration=5.0)
    >>> bool(s.times((1, 1))[-1] > 5.0 >= s.times((1, 1))[-2])
    True
    """
    links = _as_links(links)
    tau_m, tau_M = _checked(validation.sampling_bounds, tau_m, tau_M)
    horizon = _horizon(horizon)
    rng = _rng(seed)
    delta = 2.0 * float(np.spacing(horizon + tau_M))
    lo, hi = tau_m + delta, tau_M - delta
    if not hi - lo > 2.0 * delta:
        raise ScheduleError(
            f"(tau_m, tau_M) = ({tau_m!r}, {tau_M!r}) is too narrow to sample a horizon of "
            f"{horizon!r} s in floating point"
        )
    times = {}
    for link in links:
        t = _random_instants(rng, lo, hi, horizon)
        d = np.diff(t)
        if not (np.all(d > tau_m) and np.all(d < tau_M)):  # cannot happen (see Notes)
            raise InternalError(f"link {link}: internal error, an interval left (tau_m, tau_M)")
        times[link] = t
    return Schedule._trusted(times, horizon)


def _periodic_instants(period, phase, horizon):
    """0, then ``phase + k period > 0`` (k >= 0), up to the first instant > horizon."""
    n = int(math.floor((horizon - phase) / period)) + 3
    while True:
        t = phase + np.arange(n) * period
        if t[-1] > horizon:
            break
        n *= 2
    t = t[t > 0]
    stop = int(np.searchsorted(t, horizon, side="right"))
    return np.concatenate(([0.0], t[: stop + 1]))


def periodic_schedule(
    links: Links,
    period: float | Mapping[Link, float],
    phase: float | Mapping[Link, float] = 0.0,
    *,
    horizon: float,
) -> Schedule:
    """Periodic sampling with a per-link period and phase.

    The instants of a link are ``t_0 = 0`` and then ``phase + k * period`` for the integers
    ``k >= 0`` that give an instant ``> 0``, with ``0 <= phase < period``.  When ``phase > 0``
    the first interval is therefore ``phase`` (so (2.12) requires ``tau_m < phase``), and the
    following ones are ``period``.

    Parameters
    ----------
    links : synth.graph.Network or sequence of (i, j)
    period : float or dict
        ``> 0``; one value for all links or a dict ``link -> period`` covering every link.
    phase : float or dict, optional
        In ``[0, period)``; one value or a dict ``link -> phase`` covering every link.
    horizon : float
        The duration T > 0 to cover (keyword only): each link gets every instant ``<= T`` and
        the first instant ``> T``.

    Returns
    -------
    Schedule

    Raises
    ------
    ScheduleError
        A bad period, phase or horizon, or a dict that misses a link or names an unknown one.

    Examples
    --------
    >>> s = periodic_schedule([(1, 1)], 0.1, phase=0.03, horizon=0.25)
    >>> expected = [0.0, 0.03, 0.03 + 0.1, 0.03 + 2 * 0.1, 0.03 + 3 * 0.1]
    >>> bool(np.array_equal(s.times((1, 1)), expected))
    True
    """
    links = _as_links(links)
    horizon = _horizon(horizon)
    periods = _per_link(period, links, "period", lambda v, name: _checked(
        validation.positive_number, v, name))
    phases = _per_link(phase, links, "phase", lambda v, name: _checked(
        validation.nonnegative_number, v, name))
    times = {}
    for link in links:
        if not phases[link] < periods[link]:
            raise ScheduleError(
                f"link {link}: phase {phases[link]!r} must be < period {periods[link]!r}"
            )
        times[link] = _periodic_instants(periods[link], phases[link], horizon)
    return Schedule._trusted(times, horizon)


def synchronous_schedule(links: Links, period: float, horizon: float) -> Schedule:
    """Every link sampled at the same instants ``k * period``, k = 0, 1, ...

    The synchronous, periodic special case of (2.11)–(2.12) (it satisfies (2.12) when
    ``tau_m < period < tau_M``).  Each link gets every instant ``<= horizon`` and the first one
    ``> horizon``.

    Parameters
    ----------
    links : synth.graph.Network or sequence of (i, j)
    period : float
        ``> 0``.
    horizon : float
        ``> 0``.

    Returns
    -------
    Schedule

    Examples
    --------
    >>> s = synchronous_schedule([(1, 1), (2, 1)], 0.5, horizon=1.0)
    >>> s.times((2, 1)).tolist()
    [0.0, 0.5, 1.0, 1.5]
    """
    return periodic_schedule(links, period, 0.0, horizon=horizon)


# ---------------------------------------------------------------------- CSV
def _parse_agent(text, name, where):
    if not _INT_RE.fullmatch(text):
        raise ScheduleError(f"{where}{name} {text!r} is not an integer")
    value = int(text)
    if value < 0:
        raise ScheduleError(
            f"{where}{name} {value} is negative: agents are 0 (the leader) and 1..N (followers)"
        )
    return value


def read_schedule_csv(path: str | os.PathLike) -> Schedule:
    """Read a schedule written in the CSV format of the module docstring.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Schedule
        With ``horizon = None``; call :meth:`Schedule.validate` to check it against a network.

    Raises
    ------
    ScheduleError
        Naming the file and line: a missing or unreadable file, a header other than
        ``receiver,sender,time`` (surrounding whitespace allowed), a row without exactly three
        fields, a receiver or sender that is not an integer or is negative, receiver 0 (the
        leader receives nothing), a time that is not a finite number or is negative, and a time
        that does not strictly increase within its link (in file order).  Blank lines are
        skipped.
    """
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            text = fh.read()
    except OSError as exc:
        reason = exc.strerror or exc
        raise ScheduleError(f"{path}: cannot read the schedule file: {reason}") from None
    except UnicodeDecodeError as exc:
        raise ScheduleError(f"{path}: cannot read the schedule file: not UTF-8 ({exc.reason}, "
                            f"byte {exc.start})") from None
    lines = text.split("\n")
    header = lines[0].rstrip("\r")
    if not text.strip():
        raise ScheduleError(f"{path}: empty file, expected the header {','.join(CSV_FIELDS)!r}")
    if tuple(field.strip() for field in header.split(",")) != CSV_FIELDS:
        raise ScheduleError(
            f"{path}, line 1: the header must be {','.join(CSV_FIELDS)!r}, got {header.strip()!r}"
        )
    times = _fast_rows(lines[1:])
    if times is None:
        times = _checked_rows(lines, path)
    return Schedule._trusted(times, None)


def _fast_rows(rows):
    """Parse well-formed rows with :func:`numpy.loadtxt`; ``None`` when anything is unusual.

    It accepts a subset of what :func:`_checked_rows` accepts and gives the same result
    (both parse floats with correct rounding); everything else, errors included, goes to the
    row-by-row parser, which names the offending line.
    """
    if not any(row.strip() for row in rows):
        return {}
    dtype = [("receiver", np.int64), ("sender", np.int64), ("time", np.float64)]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            data = np.loadtxt(io.StringIO("\n".join(rows)), delimiter=",", dtype=dtype,
                              ndmin=1, comments=None)
    except Exception:  # any failure: the checked parser explains it
        return None
    receiver, sender, time = data["receiver"], data["sender"], data["time"] + 0.0
    if (
        np.any(receiver < 1)
        or np.any(sender < 0)
        or not np.all(np.isfinite(time))
        or np.any(time < 0)
    ):
        return None
    order = np.lexsort((sender, receiver))  # stable: file order within a link
    receiver, sender, time = receiver[order], sender[order], time[order]
    new_link = np.flatnonzero((np.diff(receiver) != 0) | (np.diff(sender) != 0)) + 1
    same_link = np.ones(time.size - 1, dtype=bool)
    same_link[new_link - 1] = False
    if np.any(same_link & (np.diff(time) <= 0)):
        return None
    starts = np.concatenate(([0], new_link))
    return {
        (int(receiver[k]), int(sender[k])): part
        for k, part in zip(starts, np.split(time, new_link))
    }


def _checked_rows(lines, path):
    """Parse the rows one by one; raise :class:`ScheduleError` naming the file and line."""
    samples = {}  # link -> list of times, in file order
    last = {}  # link -> (time, line)
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        where = f"{path}, line {number}: "
        fields = [field.strip() for field in line.rstrip("\r").split(",")]
        if len(fields) != 3:
            raise ScheduleError(
                f"{where}expected 3 fields ({','.join(CSV_FIELDS)}), got {len(fields)}"
            )
        receiver = _parse_agent(fields[0], "receiver", where)
        sender = _parse_agent(fields[1], "sender", where)
        if receiver == 0:
            raise ScheduleError(f"{where}receiver 0 is the leader, which receives nothing")
        try:
            time = float(fields[2])
        except ValueError:
            raise ScheduleError(f"{where}time {fields[2]!r} is not a number") from None
        if not math.isfinite(time):
            raise ScheduleError(f"{where}time {fields[2]!r} is not finite")
        if time < 0:
            raise ScheduleError(f"{where}time {fields[2]} is negative")
        time += 0.0  # -0.0 -> 0.0
        link = (receiver, sender)
        if link in last and not time > last[link][0]:
            now, prev = _fmt_two(time, last[link][0])
            raise ScheduleError(
                f"{where}link {link}: time {now} does not increase "
                f"(previous {prev} on line {last[link][1]})"
            )
        last[link] = (time, number)
        samples.setdefault(link, []).append(time)
    return {link: np.array(values, dtype=np.float64) for link, values in samples.items()}


# ---------------------------------------------------------------------- packet loss
def with_packet_loss(
    schedule: Schedule, probability: float, seed: Seed, tau_M: float
) -> tuple[Schedule, list[tuple[Link, float, float]]]:
    """Drop samples at random and list the intervals where the observer loses its guarantee.

    Every sample except the first one of each link (``t_0 = 0`` in a schedule that satisfies
    (2.11)) is dropped independently with ``probability``.  By Remark 23 the observer still
    works across a lost packet if the next sample arrives within τ_M of the last one received;
    the intervals of the thinned schedule that are ``>= tau_M`` are returned as violations.

    Parameters
    ----------
    schedule : Schedule
    probability : float
        ``0 <= probability < 1``.
    seed : int or numpy.random.Generator
        Links are processed in increasing order, one uniform draw per droppable sample, so a
        seed reproduces the result.
    tau_M : float
        ``> 0``, the maximum sampling interval of (2.12).

    Returns
    -------
    thinned : Schedule
        The kept samples (same links and horizon).
    violations : list of (link, t_start, t_end)
        Every interval ``[t_start, t_end]`` between consecutive kept samples of ``link`` with
        ``t_end - t_start >= tau_M``, by link then time.  The stretch after a link's last kept
        sample is not an interval; check it with ``validate(..., duration=T)``.

    Raises
    ------
    ScheduleError
        A probability outside [0, 1), a bad ``tau_M`` or seed.
    """
    if not isinstance(schedule, Schedule):
        raise ScheduleError(f"expected a Schedule, got {type(schedule).__name__}")
    probability = _checked(validation.real_number, probability, "packet-loss probability")
    if not 0.0 <= probability < 1.0:
        raise ScheduleError(f"packet-loss probability must be in [0, 1), got {probability!r}")
    tau_M = _checked(validation.positive_number, tau_M, "tau_M")
    rng = _rng(seed)
    times, violations = {}, []
    for link in schedule.links:
        t = schedule.times(link)
        if t.size > 1:
            keep = np.ones(t.size, dtype=bool)
            keep[1:] = rng.random(t.size - 1) >= probability
            t = t[keep]
        times[link] = t
        for k in np.flatnonzero(np.diff(t) >= tau_M):
            violations.append((link, float(t[k]), float(t[k + 1])))
    return Schedule._trusted(times, schedule.horizon), violations


def event_arrays(model: LoopModel,
                 schedule: Schedule) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """All samples as ``(times, link indices)`` sorted by time (ties: receiver, sender)."""
    times, receivers, senders = schedule.events()
    receivers = np.asarray(receivers, dtype=np.int64)
    senders = np.asarray(senders, dtype=np.int64)
    table = np.full((model.N + 1, model.N + 1), -1, dtype=np.int64)
    table[model.receivers, model.senders] = np.arange(model.n_links)
    inside = (receivers >= 0) & (receivers <= model.N) & (senders >= 0) & (senders <= model.N)
    links = np.full(receivers.size, -1, dtype=np.int64)
    links[inside] = table[receivers[inside], senders[inside]]
    if np.any(links < 0):
        bad = int(np.flatnonzero(links < 0)[0])
        raise ScheduleError(f"unknown link ({int(receivers[bad])}, {int(senders[bad])}) in the "
                            "schedule")
    return np.asarray(times, dtype=float), links
