"""The result of a simulation: trajectories at the output instants and derived metrics."""

import csv
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SimulationResult", "estimate_decay_rate"]


def estimate_decay_rate(t, error):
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

    t: np.ndarray
    r: np.ndarray
    v: np.ndarray
    links: list
    r_hat: np.ndarray
    v_hat: np.ndarray
    predictor: np.ndarray
    f_r: np.ndarray
    f_v: np.ndarray
    u0: np.ndarray
    schedule: object
    diverged_at: float | None
    method: str
    scenario: object = None
    model: object = None
    switching: object = None
    packet_loss_violations: list = field(default_factory=list)
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def N(self):
        return self.r.shape[1] - 1

    @property
    def m(self):
        return self.r.shape[2]

    @property
    def diverged(self):
        return self.diverged_at is not None

    def tracking_errors(self, kind="state"):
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

    def total_tracking_error(self):
        """``Σ_i ||e_i(t)||`` — the left-hand side of (2.23)."""
        return self.tracking_errors().sum(axis=1)

    def estimation_errors(self):
        """``||x̂_ij - x_j||`` per link, shape (K, L) (NaN while inactive)."""
        senders = np.array([j for _, j in self.links])
        er = self.r_hat - self.r[:, senders, :]
        ev = self.v_hat - self.v[:, senders, :]
        return np.sqrt(np.sum(er**2, axis=2) + np.sum(ev**2, axis=2))

    def decay_rate(self):
        """Estimated decay rate of ``Σ ||e_i||`` (see :func:`estimate_decay_rate`)."""
        return estimate_decay_rate(self.t, self.total_tracking_error())

    def summary(self):
        """A JSON-ready summary of the run."""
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
            "decay_rate": self.decay_rate(),
            "packet_loss_violations": len(self.packet_loss_violations),
            "seconds": self.seconds,
        }

    def write_trajectory_csv(self, path):
        """Write ``t,agent,r1..rm,v1..vm`` rows (agent 0 = leader) at the output instants."""
        m = self.m
        header = ["t", "agent"] + [f"r{c + 1}" for c in range(m)] + [f"v{c + 1}" for c in range(m)]
        with open(path, "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            for k, tk in enumerate(self.t):
                for a in range(self.N + 1):
                    writer.writerow([repr(float(tk)), a]
                                    + [repr(float(x)) for x in self.r[k, a]]
                                    + [repr(float(x)) for x in self.v[k, a]])
