"""Switching signals σ(t) for switching topologies (thesis §2.5): dwell and average dwell time.

Conventions (those of the thesis, §2.5):

* Followers are numbered 1..N and the leader is 0; a *link* ``(i, j)`` means follower ``i``
  receives agent ``j``'s position (``j = 0`` the leader, ``j = i`` a self-measurement), as in
  :mod:`sim_validate.schedule`.  The graphs ``G^1, ..., G^M`` of the thesis are indexed here by
  a *mode* ``0..M-1`` (an index into a list of graphs).
* σ is piecewise constant with instants ``0 = t_0 < t_1 < t_2 < ...``; on ``[t_l, t_{l+1})``
  the active graph is ``modes[l]``, and consecutive modes differ.  The initial instant t_0 = 0
  is *not* a switching: the switchings are t_1, t_2, ...
* Dwell time τ_d: ``t_{l+1} - t_l >= τ_d`` for every l >= 0 (the first interval included).
* Definition 26 (average dwell time τ_a, chatter bound N0): for all ``t2 > t1 >= 0``,

      N_σ(t1, t2) < N0 + (t2 - t1) / τ_a                            (2.29)

  where ``N_σ(t1, t2)`` is the number of switchings in ``[t1, t2)``.

:func:`check_switching` evaluates both exactly (the supremum in (2.29) in O(n), with an
exact rational re-check near the boundary); :func:`generate_switching` builds random signals
that satisfy them by construction.

References
----------
.. [HM99] J. P. Hespanha and A. S. Morse, "Stability of switched systems with average
   dwell-time", Proc. 38th IEEE CDC, 1999 (reference [171] of the thesis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike

from synth import validation
from synth.exceptions import InternalError
from synth.validation import call_as
from synth.validation import is_integer as _is_int
from synth.validation import short_repr as _short

from .exceptions import SwitchingError

__all__ = [
    "SwitchingSignal",
    "SwitchingCheck",
    "check_switching",
    "require_switching",
    "generate_switching",
]

_EPS = float(np.finfo(float).eps)
#: Largest horizon / dwell accepted by :func:`generate_switching` (switchings generated).
_MAX_SWITCHINGS = 10_000_000


def _fmt(x):
    """A number in messages: 12 significant digits."""
    return f"{float(x):.12g}"


def _fmt_vs(x, ref):
    """Format ``x`` so that it reads differently from ``ref`` when the values differ."""
    sx = _fmt(x)
    return repr(float(x)) if sx == _fmt(ref) and x != ref else sx


def _checked(helper, *args):
    """Call a :mod:`synth.validation` helper, re-raising its error as :class:`SwitchingError`."""
    return call_as(SwitchingError, helper, *args)


def _nonnegative_integer(value, name):
    if not _is_int(value) or value < 0:
        raise SwitchingError(f"{name} must be an integer >= 0, got {_short(value)}")
    return int(value)


def _checked_instants(times):
    """The switching instants as a float64 array: 1-D, non-empty, finite, from 0, increasing."""
    try:
        t = np.array(times, dtype=np.float64)
    except (TypeError, ValueError):
        raise SwitchingError(f"switching times must be numbers, got {_short(times)}") from None
    if t.ndim != 1 or t.size == 0:
        raise SwitchingError(
            f"switching times must be a non-empty 1-D sequence, got shape {t.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise SwitchingError(f"instant t_{bad[0]} = {t[bad[0]]} is not finite")
    if t[0] != 0.0:
        raise SwitchingError(f"the first instant is t_0 = {_fmt(t[0])}, it must be 0")
    t += 0.0  # -0.0 -> 0.0
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        k = bad[0] + 1
        raise SwitchingError(
            f"instant t_{k} = {_fmt(t[k])} does not increase (t_{k - 1} = {_fmt(t[k - 1])})"
        )
    return t


def _checked_modes(modes, t, n_modes):
    """``(modes as int64, n_modes)``: one integer mode per instant in ``0..n_modes-1``,
    consecutive ones different (``n_modes`` defaults to ``max(modes) + 1``)."""
    m = np.array(modes)
    if m.ndim != 1 or m.dtype.kind not in "iu":
        raise SwitchingError(f"modes must be a 1-D sequence of integers, got {_short(modes)}")
    if m.size != t.size:
        raise SwitchingError(
            f"there are {t.size} instants but {m.size} modes (one mode per instant)"
        )
    m = m.astype(np.int64)
    if n_modes is None:
        n_modes = int(m.max()) + 1
    elif not _is_int(n_modes) or n_modes < 1:
        raise SwitchingError(f"n_modes must be a positive integer, got {_short(n_modes)}")
    n_modes = int(n_modes)
    bad = np.flatnonzero((m < 0) | (m >= n_modes))
    if bad.size:
        k = bad[0]
        raise SwitchingError(
            f"mode {m[k]} at t_{k} = {_fmt(t[k])} is outside 0..{n_modes - 1}"
        )
    bad = np.flatnonzero(m[1:] == m[:-1])
    if bad.size:
        k = bad[0] + 1
        raise SwitchingError(
            f"t_{k} = {_fmt(t[k])} is not a switching: modes[{k - 1}] = modes[{k}] = "
            f"{m[k]} (consecutive modes must differ)"
        )
    return m, n_modes


# ---------------------------------------------------------------------- the signal
class SwitchingSignal:
    """A piecewise-constant switching signal σ(t) (immutable).

    Parameters
    ----------
    times : array_like of float, shape (n,)
        The instants ``0 = t_0 < t_1 < ... < t_{n-1}``; ``t_1, ...`` are the switchings.
    modes : array_like of int, shape (n,)
        ``modes[l]`` is active on ``[t_l, t_{l+1})`` (the last one from ``t_{n-1}`` on);
        integers in ``0..n_modes-1``, consecutive ones different.
    n_modes : int, optional
        The number M of graphs (default ``max(modes) + 1``).
    horizon : float, optional
        Keyword only: the end T of the run, ``T > t_{n-1}``; :func:`check_switching` uses it
        by default.

    Raises
    ------
    SwitchingError
        Naming the offending instant or mode.

    Examples
    --------
    >>> s = SwitchingSignal([0.0, 1.0, 2.5], [0, 2, 1])
    >>> s.mode_at(0.5), s.mode_at(1.0), s.mode_at(7.0), s.count(0.0, 2.5)
    (0, 2, 1, 1)
    """

    __slots__ = ("_times", "_modes", "_n_modes", "_horizon")

    def __init__(
        self,
        times: ArrayLike,
        modes: ArrayLike,
        n_modes: int | None = None,
        *,
        horizon: float | None = None,
    ) -> None:
        t = _checked_instants(times)
        m, n_modes = _checked_modes(modes, t, n_modes)
        if horizon is not None:
            horizon = _checked(validation.positive_number, horizon, "horizon")
            if not horizon > t[-1]:
                raise SwitchingError(
                    f"horizon {_fmt(horizon)} must be > the last instant t_{t.size - 1} = "
                    f"{_fmt(t[-1])}"
                )
        self._init(t, m, n_modes, horizon)

    def _init(self, times, modes, n_modes, horizon):
        times.setflags(write=False)
        modes.setflags(write=False)
        self._times, self._modes = times, modes
        self._n_modes, self._horizon = n_modes, horizon

    # ------------------------------------------------------------------ data
    @property
    def times(self) -> np.ndarray:
        """The instants ``t_0 = 0, t_1, ...`` (read-only float64 array)."""
        return self._times

    @property
    def modes(self) -> np.ndarray:
        """``modes[l]``, active on ``[t_l, t_{l+1})`` (read-only int64 array)."""
        return self._modes

    @property
    def n_modes(self) -> int:
        """The number M of graphs."""
        return self._n_modes

    @property
    def horizon(self) -> float | None:
        """The end of the run (``None`` when unknown)."""
        return self._horizon

    @property
    def switching_times(self) -> np.ndarray:
        """The switchings ``t_1, t_2, ...`` (t_0 = 0 is not one)."""
        return self._times[1:]

    @property
    def n_switchings(self) -> int:
        """The number of switchings."""
        return self._times.size - 1

    def __repr__(self):
        horizon = "" if self._horizon is None else f", horizon={_fmt(self._horizon)}"
        return (
            f"SwitchingSignal({self.n_switchings} switchings, {self._n_modes} modes{horizon})"
        )

    def _instants(self, t, name):
        arr = np.asarray(t, dtype=np.float64)
        bad = ~np.isfinite(arr) | (arr < 0)
        if np.any(bad):
            value = arr[bad].flat[0] if arr.ndim else arr
            raise SwitchingError(f"{name} = {value} must be a finite time >= 0")
        return arr

    def mode_at(self, t: float | ArrayLike) -> int | np.ndarray:
        """σ(t): the mode active at time(s) ``t >= 0`` (the last mode after the last instant).

        Parameters
        ----------
        t : float or array_like of float

        Returns
        -------
        int or ndarray of int64
            The same shape as ``t``.
        """
        arr = self._instants(t, "t")
        mode = self._modes[np.searchsorted(self._times, arr, side="right") - 1]
        return int(mode) if mode.ndim == 0 else mode

    def count(self, t1: float | ArrayLike, t2: float | ArrayLike) -> int | np.ndarray:
        """N_σ(t1, t2) of Definition 26: the number of switchings ``t_l`` (l >= 1) in [t1, t2).

        Parameters
        ----------
        t1, t2 : float or array_like of float
            ``0 <= t1 <= t2`` (broadcast together).

        Returns
        -------
        int or ndarray of int64
        """
        a, b = self._instants(t1, "t1"), self._instants(t2, "t2")
        if np.any(b < a):
            raise SwitchingError("count(t1, t2) needs t1 <= t2")
        sw = self.switching_times
        n = np.searchsorted(sw, b, side="left") - np.searchsorted(sw, a, side="left")
        return int(n) if np.ndim(n) == 0 else n

    def intervals(self) -> np.ndarray:
        """The lengths ``t_{l+1} - t_l`` of the completed intervals (the last one is open)."""
        return np.diff(self._times)

    def restricted(self, t_end: float) -> SwitchingSignal:
        """σ on [0, t_end): the switchings ``< t_end`` are kept and the horizon becomes t_end.

        A switching at ``t_end`` itself has no effect on [0, t_end) and is dropped.
        """
        t_end = _checked(validation.positive_number, t_end, "t_end")
        n = int(np.searchsorted(self._times, t_end, side="left"))
        out = SwitchingSignal.__new__(SwitchingSignal)
        out._init(self._times[:n].copy(), self._modes[:n].copy(), self._n_modes, t_end)
        return out


# ---------------------------------------------------------------------- checks
@dataclass(frozen=True)
class SwitchingCheck:
    """The result of :func:`check_switching`.

    Attributes
    ----------
    ok : bool
        True when no requested bound is violated.
    min_dwell : float
        The shortest interval ``t_{l+1} - t_l`` (``inf`` without switchings).
    worst_adt_excess : float
        ``sup_{t2 > t1 >= 0} N_σ(t1, t2) - (t2 - t1)/τ_a``; (2.29) holds iff it is ``<= N0``.
        ``nan`` when no average dwell time was given.
    violations : list of str
        One line per violation: the dwell-time ones in time order, then the average dwell time.
    """

    ok: bool
    min_dwell: float
    worst_adt_excess: float
    violations: list[str] = field(default_factory=list)

    @property
    def message(self) -> str:
        """``"ok"`` or the violations joined by ``"; "``."""
        return "ok" if self.ok else "; ".join(self.violations)


def _adt_sup(s, tau_a):
    """``S = sup N_σ - (t2 - t1)/τ_a`` over the switchings ``s`` in float64, with its window.

    Returns ``(S, a, b)`` with 0-based indices ``a <= b`` of the switchings counted in the
    worst window (``a = b = -1`` without switchings).
    """
    n = s.size
    if n == 0:
        return 0.0, -1, -1
    g = np.arange(1, n + 1) - s / tau_a  # g_k = k - s_k / tau_a
    running_min = np.minimum.accumulate(g)
    b = int(np.argmax(g - running_min))
    a = int(np.argmin(g[: b + 1]))
    return 1.0 + float(g[b] - g[a]), a, b


def _adt_sup_exact(s, tau_a):
    """:func:`_adt_sup` in exact rational arithmetic on the given floats."""
    tau = Fraction(tau_a)
    best, best_a, best_b = None, -1, -1
    low, low_k = None, -1
    for k, value in enumerate(s.tolist()):
        g = (k + 1) - Fraction(value) / tau
        if low is None or g < low:
            low, low_k = g, k
        if best is None or g - low > best:
            best, best_a, best_b = g - low, low_k, k
    if best is None:
        return Fraction(0), -1, -1
    return 1 + best, best_a, best_b


def _dwell_violations(t, dwell):
    """The intervals ``[t_k, t_{k+1})`` shorter than τ_d, decided in exact arithmetic where
    the floats tie."""
    d = np.diff(t)
    violations = []
    for k in np.flatnonzero(d <= dwell):
        if d[k] == dwell and Fraction(t[k + 1]) - Fraction(t[k]) >= Fraction(dwell):
            continue
        length = (
            f"lasts {_fmt_vs(d[k], dwell)} s" if d[k] < dwell
            else f"rounds to {_fmt(d[k])} s but is shorter than {_fmt(dwell)} s in exact "
            "arithmetic"
        )
        violations.append(
            f"dwell time {_fmt(dwell)} s violated: interval [t_{k}, t_{k + 1}) = "
            f"[{_fmt(t[k])}, {_fmt(t[k + 1])}) {length}"
        )
    return violations


def _adt_violation(s, average_dwell, chatter):
    """``(S, message or None)``: the supremum S of (2.29)'s left-hand side over the
    switchings ``s`` and, when S > N0, the window that attains it.  Within rounding of N0 the
    decision is made in exact arithmetic (:func:`_adt_sup_exact`)."""
    worst, a, b = _adt_sup(s, average_dwell)
    bad = worst > chatter
    scale = s.size + (s[-1] / average_dwell if s.size else 0.0) + chatter + 1
    if abs(worst - chatter) <= 8.0 * _EPS * scale:
        exact, a, b = _adt_sup_exact(s, average_dwell)
        worst, bad = float(exact), exact > chatter
        # round towards the decision, so that worst <= N0 iff (2.29) holds
        worst = max(worst, math.nextafter(chatter, math.inf)) if bad else min(worst, chatter)
    if not bad:
        return worst, None
    return worst, (
        f"average dwell time tau_a = {_fmt(average_dwell)} s with N0 = {chatter} "
        f"violated (Definition 26): the {b - a + 1} switchings t_{a + 1}..t_{b + 1} in "
        f"[{_fmt(s[a])}, {_fmt(s[b])}] give N_sigma(t1, t2) - (t2 - t1)/tau_a -> "
        f"{_fmt_vs(worst, chatter)} > N0 for t1 = {_fmt(s[a])}, t2 -> {_fmt(s[b])}+"
    )


def check_switching(
    signal: SwitchingSignal,
    dwell: float | None = None,
    average_dwell: float | None = None,
    chatter: int | None = None,
    horizon: float | None = None,
) -> SwitchingCheck:
    """Check the dwell time τ_d and the average dwell time (Definition 26) of ``signal``.

    Parameters
    ----------
    signal : SwitchingSignal
    dwell : float, optional
        τ_d > 0: every interval ``t_{l+1} - t_l`` (l >= 0) must be ``>= τ_d``.
    average_dwell : float, optional
        τ_a > 0 of (2.29).
    chatter : int, optional
        N0 >= 0 of (2.29); default 1 when ``average_dwell`` is given (it needs one).
    horizon : float, optional
        Only the switchings ``< horizon`` count (the definitions are applied for
        ``t2 <= horizon``); default ``signal.horizon``, else all switchings.

    Returns
    -------
    SwitchingCheck

    Raises
    ------
    SwitchingError
        For invalid arguments (not for violations: see :func:`require_switching`).

    Notes
    -----
    Let ``s_1 < ... < s_n`` be the switchings.  A window ``[t1, t2)`` that counts exactly the
    switchings ``s_a, ..., s_b`` (``a <= b``) has ``s_{a-1} < t1 <= s_a`` and
    ``s_b < t2 <= s_{b+1}``, so ``t2 - t1 > s_b - s_a`` and

        N_σ(t1, t2) - (t2 - t1)/τ_a < (b - a + 1) - (s_b - s_a)/τ_a = 1 + g_b - g_a,

    with ``g_k = k - s_k/τ_a``; the bound is approached (not attained) with ``t1 = s_a`` and
    ``t2 -> s_b+``.  A window without switchings gives ``-(t2 - t1)/τ_a < 0``.  Hence

        S = sup N_σ(t1, t2) - (t2 - t1)/τ_a = 1 + max_{a <= b} (g_b - g_a)

    (``S = 0`` without switchings), which one pass computes with a running minimum of g:
    O(n).  Because the supremum over windows with switchings is not attained, (2.29) holds
    for all ``t2 > t1`` *if and only if* ``S <= N0`` (not ``S < N0``): e.g. switchings
    exactly τ_a apart satisfy (2.29) with N0 = 1.

    S is computed in float64; when it lies within the rounding bound
    ``8 eps (n + s_n/τ_a + N0 + 1)`` of N0, it is recomputed in exact rational arithmetic on
    the given floats, which decides; the reported float is then rounded towards the decision,
    so that ``worst_adt_excess <= N0`` exactly when (2.29) holds.  The dwell time is compared
    exactly too: rounding is monotone, so ``fl(t_{l+1} - t_l) < τ_d`` proves a violation and
    only a difference that rounds to τ_d itself is re-checked with fractions.

    Examples
    --------
    >>> s = SwitchingSignal([0.0, 1.0, 2.0, 3.0], [0, 1, 0, 1])
    >>> check_switching(s, dwell=1.0, average_dwell=1.0, chatter=1).ok
    True
    >>> r = check_switching(s, average_dwell=1.5, chatter=1)
    >>> r.ok, bool(np.isclose(r.worst_adt_excess, 3 - 2 / 1.5))  # window [1, 3+)
    (False, True)
    """
    if not isinstance(signal, SwitchingSignal):
        raise SwitchingError(f"expected a SwitchingSignal, got {type(signal).__name__}")
    if dwell is not None:
        dwell = _checked(validation.positive_number, dwell, "dwell")
    if average_dwell is not None:
        average_dwell = _checked(validation.positive_number, average_dwell, "average_dwell")
        chatter = 1 if chatter is None else _nonnegative_integer(chatter, "chatter")
    elif chatter is not None:
        raise SwitchingError("chatter (N0) is given without average_dwell (tau_a)")
    if horizon is None:
        horizon = signal.horizon
    if horizon is not None:
        horizon = _checked(validation.positive_number, horizon, "horizon")
        n = int(np.searchsorted(signal.times, horizon, side="left"))
    else:
        n = signal.times.size
    t = signal.times[:n]
    d = np.diff(t)
    min_dwell = float(d.min()) if d.size else math.inf
    violations = [] if dwell is None else _dwell_violations(t, dwell)
    worst = math.nan
    if average_dwell is not None:
        worst, violation = _adt_violation(t[1:], average_dwell, chatter)
        violations += [violation] if violation else []
    return SwitchingCheck(not violations, min_dwell, worst, violations)


def require_switching(
    signal: SwitchingSignal,
    dwell: float | None = None,
    average_dwell: float | None = None,
    chatter: int | None = None,
    horizon: float | None = None,
) -> SwitchingCheck:
    """:func:`check_switching`, raising on the first violation.

    Returns
    -------
    SwitchingCheck
        When every requested bound holds.

    Raises
    ------
    SwitchingError
        With the first violation (dwell-time ones first, in time order).
    """
    result = check_switching(signal, dwell, average_dwell, chatter, horizon)
    if not result.ok:
        raise SwitchingError(result.violations[0])
    return result


# ---------------------------------------------------------------------- generator
def _rng(seed):
    if isinstance(seed, np.random.Generator):
        return seed
    if not _is_int(seed) or seed < 0:
        raise SwitchingError(
            f"seed must be an integer >= 0 or a numpy Generator, got {_short(seed)}"
        )
    return np.random.default_rng(int(seed))


def _generation_arguments(n_modes, horizon, dwell, average_dwell, chatter):
    """The arguments of :func:`generate_switching`, checked and converted."""
    if not _is_int(n_modes) or n_modes < 2:
        raise SwitchingError(f"n_modes must be an integer >= 2, got {_short(n_modes)}")
    n_modes = int(n_modes)
    horizon = _checked(validation.positive_number, horizon, "horizon")
    dwell = _checked(validation.positive_number, dwell, "dwell")
    if average_dwell is not None:
        average_dwell = _checked(validation.positive_number, average_dwell, "average_dwell")
    if not _is_int(chatter) or chatter < 1:
        raise SwitchingError(
            f"chatter (N0) must be an integer >= 1 (N0 = 0 forbids any switching), "
            f"got {_short(chatter)}"
        )
    chatter = int(chatter)
    if horizon / dwell > _MAX_SWITCHINGS:
        raise SwitchingError(
            f"horizon / dwell = {_fmt(horizon / dwell)} exceeds {_MAX_SWITCHINGS} switchings"
        )
    return n_modes, horizon, dwell, average_dwell, chatter


def _draw_switchings(rng, n_modes, horizon, dwell, tau_a, chatter):
    """The switching instants and modes of :func:`generate_switching` (its Notes: the
    construction and its floating-point margins), drawn from ``rng``."""
    step = dwell + 8.0 * _EPS * (horizon + dwell)  # dwell margin
    if tau_a is not None:
        delta = 16.0 * _EPS * (horizon + dwell + (horizon / dwell + chatter + 2) * tau_a)

    mode = int(rng.integers(n_modes))
    times, modes = [0.0], [mode]
    q = [None]  # q[a] = s_a - a tau_a, 1-based
    q_max = -math.inf
    block = 256  # draws taken from the generator this many at a time (fewer calls)
    extras, offsets, used = (), (), block
    b = 0
    while True:
        if used == block:
            extras = rng.exponential(dwell, block).tolist()
            offsets = rng.integers(1, n_modes, block).tolist()
            used = 0
        b += 1
        s_b = times[-1] + step + extras[used]
        if tau_a is not None and b - chatter >= 1:
            q_max = max(q_max, q[b - chatter])
            s_b = max(s_b, (b + 1 - chatter) * tau_a + q_max + delta)
        if not s_b < horizon:
            break
        mode = (mode + offsets[used]) % n_modes
        used += 1
        times.append(s_b)
        modes.append(mode)
        if tau_a is not None:
            q.append(s_b - b * tau_a)
    return times, modes


def generate_switching(
    n_modes: int,
    horizon: float,
    dwell: float,
    average_dwell: float | None = None,
    chatter: int = 1,
    seed: int | np.random.Generator = 0,
) -> SwitchingSignal:
    """A random switching signal on [0, horizon) with dwell time τ_d and, optionally, ADT τ_a.

    Parameters
    ----------
    n_modes : int
        M >= 2 graphs.
    horizon : float
        T > 0; the switchings are ``< T`` and the result has ``horizon = T``.
    dwell : float
        τ_d > 0.
    average_dwell : float, optional
        τ_a > 0 of (2.29).  It need not exceed τ_d: with N0 >= 1 the dwell time alone gives
        (2.29) for every τ_a <= τ_d (below), so such a τ_a adds no constraint.
    chatter : int
        N0 >= 1 of (2.29) (with N0 = 0 no switching at all is allowed); used only with
        ``average_dwell``.
    seed : int or numpy.random.Generator

    Returns
    -------
    SwitchingSignal
        It satisfies ``check_switching(sig, dwell, average_dwell, chatter).ok`` (re-verified
        before returning).

    Raises
    ------
    SwitchingError
        Invalid arguments, or more than 10^7 potential switchings (``T / τ_d``).

    Notes
    -----
    *Construction.*  The initial mode is uniform on 0..M-1 and each next one uniform on the
    M - 1 other modes.  The switchings ``s_1 < s_2 < ...`` (``s_0 = t_0 = 0``) are built one by
    one: with ``X_b`` exponential of mean τ_d,

        s_b = max(s_{b-1} + τ_d + X_b,  max_{1 <= a <= b-N0} s_a + (b - a + 1 - N0) τ_a),

    the second term present only with τ_a and ``b > N0``; it is
    ``(b + 1 - N0) τ_a + max_{a <= b-N0} (s_a - a τ_a)``, a running maximum, so each step is
    O(1).  It stops at the first ``s_b >= T`` (not kept).  Each step advances by at least τ_d,
    so there are at most ``T/τ_d`` steps: no retries.  The intervals are ``τ_d`` plus an
    exponential, except where the ADT bound holds a switching back (a token bucket: at most N0
    switchings in a burst, refilled at rate 1/τ_a).

    *Proof that the constraints hold.*  Dwell: ``s_b - s_{b-1} >= τ_d`` for every b >= 1.
    ADT: for ``a <= b - N0`` the construction gives ``s_b - s_a >= (b - a + 1 - N0) τ_a``; for
    ``b - N0 < a <= b`` the right-hand side is ``<= 0 <= s_b - s_a``.  Hence
    ``(b - a + 1) - (s_b - s_a)/τ_a <= N0`` for all ``a <= b``, i.e. the supremum S of
    :func:`check_switching` is ``<= N0``, which is equivalent to (2.29) for all ``t2 > t1``.

    *Why τ_a <= τ_d adds nothing.*  A window ``[t1, t2)`` holding ``n >= 1`` switchings
    ``s_a..s_b`` has ``t2 - t1 > s_b - s_a >= (n - 1) τ_d``, so
    ``n - (t2 - t1)/τ_a < n - (n - 1) τ_d/τ_a <= 1 <= N0``.

    *Floating point.*  The dwell bound is raised by ``8 eps (T + τ_d)`` and the ADT bound by
    ``delta = 16 eps K``, with ``K = T + τ_d + (T/τ_d + N0 + 2) τ_a`` bounding the magnitudes
    involved; each exceeds the rounding error of the few operations per step, so the
    inequalities hold exactly for the returned floats.  The margins are of order 1e-15 K and
    change nothing else (a τ_a <= τ_d gives the same signal as no τ_a).

    Examples
    --------
    >>> sig = generate_switching(3, horizon=50.0, dwell=0.5, average_dwell=2.0, chatter=2,
    ...                          seed=4)
    >>> check_switching(sig, dwell=0.5, average_dwell=2.0, chatter=2).ok
    True
    """
    n_modes, horizon, dwell, average_dwell, chatter = _generation_arguments(
        n_modes, horizon, dwell, average_dwell, chatter)
    times, modes = _draw_switchings(_rng(seed), n_modes, horizon, dwell, average_dwell, chatter)
    signal = SwitchingSignal(times, np.array(modes, dtype=np.int64), n_modes, horizon=horizon)
    result = check_switching(
        signal, dwell, average_dwell, chatter if average_dwell is not None else None
    )
    if not result.ok:  # cannot happen (see Notes)
        raise InternalError(f"generate_switching: internal error: {result.violations[0]}")
    return signal
