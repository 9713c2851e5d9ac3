"""The result of a simulation: trajectories at the output instants and derived metrics."""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from synth.fileio import atomic_open

if TYPE_CHECKING:  # for the annotations only: these modules need nothing of this one
    from .model import LoopModel
    from .scenario import Scenario
    from .schedule import Schedule
    from .switching import SwitchingSignal

__all__ = ["SimulationResult", "RateEstimate", "estimate_decay_rate", "estimate_envelope_rate",
           "estimate_rates",
           "VIOLATIONS_SHOWN"]

#: Packet-loss violations listed (earliest first) in :meth:`SimulationResult.summary`.
VIOLATIONS_SHOWN = 5


def estimate_decay_rate(t: ArrayLike, error: ArrayLike) -> float:
    """Estimate the exponential decay rate of a positive error signal.

    The rate is the negative slope of a least-squares line through ``log(error)`` over the
    window that starts when the error first falls below ``1/e`` of its maximum and ends when it
    first reaches the floor ``max(1e-9 max, 2 · plateau)``, where the plateau is the median of
    the last 10 % of the run (the ultimate bound of practical consensus, or rounding level).
    Returns 0 when the error never decays below ``1/e`` of its maximum, and ``nan`` for fewer
    than three points in the window.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(error, dtype=float)
    good = np.isfinite(e) & (e > 0)
    t, e = t[good], e[good]
    if e.size < 3:
        return math.nan
    peak_index = int(np.argmax(e))
    peak = e[peak_index]
    tail = e[int(0.9 * e.size):]
    floor = max(1e-9 * peak, 2.0 * float(np.median(tail)))
    after = np.flatnonzero((np.arange(e.size) > peak_index) & (e < peak / math.e))
    if after.size == 0:
        return 0.0
    start = after[0]
    below = np.flatnonzero((np.arange(e.size) > start) & (e <= floor))
    stop = below[0] if below.size else e.size
    if stop - start < 3:
        return math.nan
    slope = np.polyfit(t[start:stop], np.log(e[start:stop]), 1)[0]
    return float(-slope)


def estimate_envelope_rate(t: ArrayLike, error: ArrayLike) -> float:
    """:func:`estimate_decay_rate` of the error's upper envelope ``max_{s >= t} error(s)``.

    A certificate ``error(t) <= c e^{-αt}`` bounds the envelope as well, and the envelope does
    not dip with an oscillating mode: a lightly damped slow consensus mode (e.g. the
    ``-0.019 ± 0.037j`` 1/s mode of a 5 x 5 grid at ``(23, 0.089, 10)``) makes ``log error``
    plunge twice per period, which moved the plain least-squares slope of 8 runs between 0.013
    and 0.020 1/s against a true rate of 0.0189 1/s; the envelope gave 0.0185-0.0186.  On a
    monotone error the two are the same number.
    """
    e = np.asarray(error, dtype=float)
    finite = np.where(np.isfinite(e), e, np.inf)  # a divergence stays in the envelope
    return estimate_decay_rate(t, np.maximum.accumulate(finite[::-1])[::-1])


@dataclass(frozen=True)
class RateEstimate:
    """Exponential rate of an error signal: a decay rate, or a growth rate, or neither.

    Attributes
    ----------
    decay_rate : float or None
        ``> 0`` when the error decays (see :func:`estimate_rates`), else None.
    growth_rate : float or None
        ``> 0`` when the error grows (a diverging run), else None.
    reason : str
        Why ``decay_rate`` is None ("" when it is defined).
    """

    decay_rate: float | None
    growth_rate: float | None
    reason: str = ""

    def as_dict(self) -> dict[str, Any]:
        """``decay_rate``, ``decay_rate_reason`` (None when defined) and ``growth_rate``."""
        return {"decay_rate": self.decay_rate, "decay_rate_reason": self.reason or None,
                "growth_rate": self.growth_rate}


def _log_slope(t, e):
    return float(np.polyfit(t, np.log(e), 1)[0])


def estimate_rates(t: ArrayLike, error: ArrayLike) -> RateEstimate:
    """Estimate the exponential decay rate, or the growth rate, of a positive error signal.

    Decay: the rate of :func:`estimate_decay_rate` (the negative slope of a least-squares line
    through ``log(error)`` from the first instant below ``1/e`` of the maximum to the floor).
    Growth: when the error never falls below ``1/e`` of its maximum after reaching it and the
    maximum is at least ``e`` times the smallest value before it, the slope of the line through
    ``log(error)`` from that smallest value to the maximum (``> 0``) -- a diverging run.

    Never returns NaN: an undefined rate is None with the reason.

    Parameters
    ----------
    t, error : array_like, shape (K,)
        Instants and error values (non-finite and non-positive values are ignored).

    Returns
    -------
    RateEstimate

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> est = estimate_rates(t, np.exp(0.5 * t))
    >>> est.decay_rate is None and bool(np.isclose(est.growth_rate, 0.5))
    True
    >>> bool(np.isclose(estimate_rates(t, np.exp(-0.5 * t) + 1e-12).decay_rate, 0.5))
    True
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(error, dtype=float)
    good = np.isfinite(e) & (e > 0)
    t, e = t[good], e[good]
    if e.size < 3:
        return RateEstimate(None, None, f"only {e.size} positive finite output instant"
                            f"{'' if e.size == 1 else 's'} (fewer than 3)")
    peak_index = int(np.argmax(e))
    peak = e[peak_index]
    after = np.flatnonzero((np.arange(e.size) > peak_index) & (e < peak / math.e))
    if after.size == 0:
        low = int(np.argmin(e[:peak_index + 1]))
        if peak >= math.e * e[low] and peak_index - low >= 2:
            growth = _log_slope(t[low:peak_index + 1], e[low:peak_index + 1])
            if growth > 0:
                return RateEstimate(None, growth, f"the error grows (growth rate {growth:.4g}"
                                    " 1/s)")
        return RateEstimate(None, None, "the error does not fall below 1/e of its maximum "
                            "within the run")
    rate = estimate_decay_rate(t, e)
    if not math.isfinite(rate):
        return RateEstimate(None, None, "fewer than 3 output instants between 1/e of the "
                            "maximum and the floor (output_dt too coarse for the run)")
    if rate <= 0:
        return RateEstimate(None, -rate if rate < 0 else None,
                            "the error does not decay over the fitted window")
    return RateEstimate(rate, None)


@dataclass
class SimulationResult:
    """Trajectories of one simulated run.

    Attributes
    ----------
    t : ndarray, shape (K,)
        Output instants (multiples of ``output_dt``, up to the duration or the divergence).
    r, v : ndarray, shape (K, N + 1, m)
        Positions and velocities; index 0 is the leader, 1..N the followers.
    links : list of (int, int)
        Observer links ``(i, j)`` (follower i's estimate of agent j).
    r_hat, v_hat, predictor : ndarray, shape (K, L, m)
        Estimates ``r̂_ij``, ``v̂_ij`` and predictor states ``p_ij`` (NaN while a link is
        inactive under switching).
    f_r, f_v : ndarray, shape (K, N, m)
        Formation offsets (zeros without a formation).
    u0 : ndarray, shape (K, m)
        The leader input at the output instants.
    schedule : Schedule
        The sampling instants actually used.
    diverged_at : float or None
    method : str
        ``"exact"`` or ``"ode"``.
    """

    t: NDArray[np.float64]
    r: NDArray[np.float64]
    v: NDArray[np.float64]
    links: list[tuple[int, int]]
    r_hat: NDArray[np.float64]
    v_hat: NDArray[np.float64]
    predictor: NDArray[np.float64]
    f_r: NDArray[np.float64]
    f_v: NDArray[np.float64]
    u0: NDArray[np.float64]
    schedule: Schedule | None
    diverged_at: float | None
    method: str
    # set by sim_validate.simulate.simulate on every result it returns
    scenario: Scenario = None  # type: ignore[assignment]
    model: LoopModel = None  # type: ignore[assignment]
    switching: SwitchingSignal | None = None
    packet_loss_violations: list[Any] = field(default_factory=list)
    seconds: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def N(self) -> int:
        """The number of followers."""
        return self.r.shape[1] - 1

    @property
    def m(self) -> int:
        """The spatial dimension."""
        return self.r.shape[2]

    @property
    def diverged(self) -> bool:
        """Whether the run stopped at a divergence."""
        return self.diverged_at is not None

    def tracking_errors(self, kind: str = "state") -> NDArray[np.float64]:
        """``||e_i(t)||`` with ``e_i = x_i - f_i - x_0`` (Definition 20 / (3.4)), shape (K, N).

        ``kind="position"`` uses positions only, ``"velocity"`` velocities only.
        """
        er = self.r[:, 1:, :] - self.f_r - self.r[:, :1, :]
        ev = self.v[:, 1:, :] - self.f_v - self.v[:, :1, :]
        if kind == "position":
            return np.linalg.norm(er, axis=2)
        if kind == "velocity":
            return np.linalg.norm(ev, axis=2)
        return np.sqrt(np.sum(er**2, axis=2) + np.sum(ev**2, axis=2))

    def total_tracking_error(self) -> NDArray[np.float64]:
        """``Σ_i ||e_i(t)||`` — the left-hand side of (2.23)."""
        return self.tracking_errors().sum(axis=1)

    def estimation_errors(self) -> NDArray[np.float64]:
        """``||x̂_ij - x_j||`` per link, shape (K, L) (NaN while inactive)."""
        senders = np.array([j for _, j in self.links])
        er = self.r_hat - self.r[:, senders, :]
        ev = self.v_hat - self.v[:, senders, :]
        return np.sqrt(np.sum(er**2, axis=2) + np.sum(ev**2, axis=2))

    def decay_rate(self) -> float:
        """Estimated decay rate of ``Σ ||e_i||`` (see :func:`estimate_decay_rate`)."""
        return estimate_decay_rate(self.t, self.total_tracking_error())

    def rates(self) -> RateEstimate:
        """Decay or growth rate of ``Σ ||e_i||``, never NaN (see :func:`estimate_rates`)."""
        return estimate_rates(self.t, self.total_tracking_error())

    def first_violations(self, count: int = VIOLATIONS_SHOWN) -> list[dict[str, Any]]:
        """The earliest ``count`` packet-loss violations as JSON-ready dicts.

        Each is ``{"link": [i, j], "t": start, "interval": end - start}``: the observer of link
        ``(i, j)`` received nothing for ``interval >= tau_M`` seconds after ``t`` (Remark 23).
        """
        rows = sorted(self.packet_loss_violations, key=lambda v: (v[1], tuple(v[0])))
        return [{"link": [int(x) for x in link], "t": float(start),
                 "interval": float(end - start)} for link, start, end in rows[:count]]

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary of the run, free of NaN and infinity.

        ``decay_rate`` is None when undefined, with ``decay_rate_reason``; ``growth_rate`` is
        ``> 0`` for a growing (diverging) run (:meth:`rates`).  ``packet_loss_violations`` is
        the count of intervals ``>= tau_M`` without a sample, ``packet_loss_violations_first``
        the earliest :data:`VIOLATIONS_SHOWN` of them (:meth:`first_violations`).  ``seconds``
        is the wall-clock time of :func:`~sim_validate.simulate.simulate` (the only entry that
        differs between identical runs).
        """
        e = self.tracking_errors()
        total = e.sum(axis=1)
        est = self.estimation_errors()
        finite = np.isfinite(total)
        final = float(total[finite][-1]) if finite.any() else None
        with np.errstate(invalid="ignore"):
            est_final = float(np.nanmax(est[-1])) if np.isfinite(est[-1]).any() else None
            est_max = float(np.nanmax(est)) if np.isfinite(est).any() else None
        return {
            "method": self.method,
            "followers": self.N,
            "dimension": self.m,
            "duration": float(self.t[-1]) if self.t.size else 0.0,
            "samples": int(len(self.schedule)) if self.schedule is not None else None,
            "diverged": self.diverged,
            "diverged_at": self.diverged_at,
            "final_tracking_error": final,
            "max_tracking_error": float(np.nanmax(total)) if finite.any() else None,
            "final_position_error": float(self.tracking_errors("position")[-1].max()),
            "final_velocity_error": float(self.tracking_errors("velocity")[-1].max()),
            "final_estimation_error": est_final,
            "max_estimation_error": est_max,
            **self.rates().as_dict(),
            "packet_loss_violations": len(self.packet_loss_violations),
            "packet_loss_violations_first": self.first_violations(),
            "seconds": self.seconds,
        }

    def write_trajectory_csv(self, path: str | os.PathLike | IO[str]) -> None:
        """Write ``t,agent,r1..rm,v1..vm`` rows (agent 0 = leader) at the output instants.

        ``path`` is a file name, written atomically (:func:`synth.fileio.atomic_open`: an
        interrupted write leaves no file, or the old one), or an open text file (opened with
        ``newline=""``), which is written and left open.
        """
        if hasattr(path, "write"):
            self._write_trajectory_rows(path)
            return
        with atomic_open(path, "w", newline="") as fh:
            self._write_trajectory_rows(fh)

    def _write_trajectory_rows(self, fh):
        m = self.m
        header = ["t", "agent"] + [f"r{c + 1}" for c in range(m)] + [f"v{c + 1}" for c in range(m)]
        writer = csv.writer(fh)
        writer.writerow(header)
        for k, tk in enumerate(self.t):
            for a in range(self.N + 1):
                writer.writerow([repr(float(tk)), a]
                                + [repr(float(x)) for x in self.r[k, a]]
                                + [repr(float(x)) for x in self.v[k, a]])
