"""What a robot run returns: :class:`RobotResult`."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .scenario import RobotScenario

__all__ = ["RobotResult"]


@dataclass(eq=False)
class RobotResult:
    """A simulated robot run, at the output instants (index 0 of the agent axis: the leader).

    Attributes
    ----------
    t : ndarray, shape (K,)
    positions : ndarray, shape (K, N + 1, 2)
    headings : ndarray, shape (K, N + 1)
        Wrapped to [-π, π].
    speeds, turn_rates : ndarray, shape (K, N + 1)
        The applied ``v`` and ``ω`` (saturated).
    accelerations : ndarray, shape (K, N, 2)
        The desired accelerations ``u_i`` of (3.15) (formation law plus repulsion).
    repulsion : ndarray, shape (K, N, 2)
        The repulsion part ``u_i^r``.
    desired_velocities : ndarray, shape (K, N, 2)
        ``v_d,i``.
    desired_headings, heading_estimates, heading_errors : ndarray, shape (K, N)
        ``φ_d`` (4.5), ``φ̂`` and the wrapped ``e_φ`` (``φ_d = φ̂``, ``e_φ = 0`` under
        Remark 44).
    links : list of (int, int)
    r_hat, v_hat : ndarray, shape (K, L, 2)
        Observer estimates per link.
    formation_offsets : ndarray, shape (K, N, 2)
        ``f_i,r``.
    formation_errors : ndarray, shape (K, N)
        ``||r_i - f_i,r - r_0||``.
    distances : ndarray, shape (K, P)
        ``||r_a - r_b||`` for the pairs ``pairs`` (leader included).
    pairs : list of (int, int)
    path_lengths : ndarray, shape (K, N)
        ``∫_0^t |v_i| ds`` (integrated with the state).
    path_deviation : ndarray, shape (K, N) or None
        ``∫_0^t ||r_i - r_i^base|| ds`` against a baseline run (see :func:`path_deviation`),
        when :func:`simulate_robots` was given one.
    diverged_at : float or None
    message : str
    schedule : Schedule
    scenario : RobotScenario
    seconds : float
        Wall-clock time of the simulation.
    closest_approach : (float, (int, int), float)
        The smallest inter-robot distance at *any* breakpoint of the integration (every
        sampling instant and output instant, a few ms apart), its pair and time — finer than
        :meth:`min_distance`, which looks at the output instants only.
    closest_approach_lower_bound : float or None
        A lower bound of the inter-agent distance over the whole run, between breakpoints
        too: from the distances at consecutive breakpoints and the bounds on the relative
        speed and acceleration that the limits ``v_max, ω_max, a_max`` imply (see
        ``_distance_lower_bound``).  None when a limit is infinite.  It bounds the motion that
        the limits allow between the computed breakpoint states; the RK4 error of those states
        (about 1e-3 m at the default step, see the tests) is not included.
    """

    t: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    speeds: np.ndarray
    turn_rates: np.ndarray
    accelerations: np.ndarray
    repulsion: np.ndarray
    desired_velocities: np.ndarray
    desired_headings: np.ndarray
    heading_estimates: np.ndarray
    heading_errors: np.ndarray
    links: list
    r_hat: np.ndarray
    v_hat: np.ndarray
    formation_offsets: np.ndarray
    formation_errors: np.ndarray
    distances: np.ndarray
    pairs: list
    path_lengths: np.ndarray
    diverged_at: float | None
    message: str
    schedule: object
    scenario: RobotScenario
    seconds: float = 0.0
    path_deviation: np.ndarray | None = None
    closest_approach: tuple = (math.nan, (0, 0), math.nan)
    closest_approach_lower_bound: float | None = None

    @property
    def N(self) -> int:
        return self.positions.shape[1] - 1

    @property
    def success(self) -> bool:
        """Whether the run reached the end without diverging."""
        return self.diverged_at is None

    @property
    def status(self) -> str:
        return "success" if self.success else "diverged"

    @property
    def final_formation_error(self) -> float:
        """``max_i ||r_i - f_i,r - r_0||`` at the last output instant."""
        return float(self.formation_errors[-1].max()) if self.t.size else math.nan

    def min_distance(self, include_leader: bool = True) -> tuple[float, tuple[int, int], float]:
        """The smallest inter-robot distance over the output instants, its pair and time."""
        cols = [c for c, (a, _) in enumerate(self.pairs) if include_leader or a > 0]
        if not cols or not self.t.size:
            return math.nan, (0, 0), math.nan
        d = self.distances[:, cols]
        k, c = np.unravel_index(int(np.argmin(d)), d.shape)
        return float(d[k, c]), self.pairs[cols[c]], float(self.t[k])

    @property
    def max_speed(self) -> float:
        """``max |v_i|`` over the followers and output instants."""
        return float(np.abs(self.speeds[:, 1:]).max())

    @property
    def max_turn_rate(self) -> float:
        """``max |ω_i|`` over the followers and output instants."""
        return float(np.abs(self.turn_rates[:, 1:]).max())

    def write_trajectory_csv(self, path: str | os.PathLike) -> None:
        """Write ``t,agent,x,y,heading,speed,turn_rate`` rows (agent 0 = leader) at the output
        instants (SI units, radians).

        ``path`` is a file name, written atomically (:func:`synth.fileio.atomic_open`: an
        interrupted write leaves no file, or the old one), or an open text file (opened with
        ``newline=""``), which is written and left open.
        """
        import csv

        from synth.fileio import atomic_open

        def rows(fh):
            writer = csv.writer(fh)
            writer.writerow(["t", "agent", "x", "y", "heading", "speed", "turn_rate"])
            for k, tk in enumerate(self.t):
                for a in range(self.N + 1):
                    writer.writerow([repr(float(tk)), a,
                                     *(repr(float(x)) for x in self.positions[k, a]),
                                     repr(float(self.headings[k, a])),
                                     repr(float(self.speeds[k, a])),
                                     repr(float(self.turn_rates[k, a]))])

        if hasattr(path, "write"):
            rows(path)
            return
        with atomic_open(path, "w", newline="") as fh:
            rows(fh)

    def summary(self) -> dict:
        """A JSON-ready summary of the run."""
        d_min, pair, t_min = self.closest_approach
        out = {
            "name": self.scenario.name,
            "status": self.status,
            "message": self.message,
            "duration": float(self.t[-1]) if self.t.size else 0.0,
            "final_formation_error": self.final_formation_error,
            "min_distance": d_min,
            "min_distance_pair": list(pair),
            "min_distance_time": t_min,
            "min_distance_lower_bound": self.closest_approach_lower_bound,
            "max_speed": self.max_speed,
            "max_turn_rate": self.max_turn_rate,
            "path_lengths": self.path_lengths[-1].tolist(),
            "seconds": self.seconds,
        }
        if self.path_deviation is not None:
            out["path_deviation"] = float(self.path_deviation[-1].sum())
        return out
