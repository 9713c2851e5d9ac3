"""The limits, gains and choices of the Chapter 4 robot loop (:mod:`sim_validate.robots`)."""

from __future__ import annotations

__all__ = ["V_MAX", "OMEGA_MAX", "PID_GAINS", "SPEED_EPS", "COLLISION_MODES", "MOTIONS",
           "HEADING_ESTIMATES", "SPEED_LAWS", "OBSERVER_INITS", "METHODS"]

#: Speed limit ``|v| <= V_MAX`` (m/s): "limited to about 1 m/s in the experiments" (§4.2).
V_MAX = 1.0
#: Turn-rate limit ``|ω| <= OMEGA_MAX`` (rad/s); not given by the thesis (see the module notes).
OMEGA_MAX = 2.0
#: Limit ||u_i|| <= A_MAX (m/s²) of the desired acceleration (see the module notes).
A_MAX = 10.0
#: PID gains (P, I, D) of the heading loop, §4.10 and §4.11.
PID_GAINS = (1.6, 0.3, 0.6)
#: Remark 44: below this desired speed (m/s) the turn rate is scaled down (0 at rest).
SPEED_EPS = 0.05
#: Collision-avoidance modes: none, plain APF (3.14), APF gated by the velocity cone (4.9).
COLLISION_MODES = ("none", "apf", "cone")
#: Motions: planar unicycles, or the 1-D motion of §4.7 (heading 0, y fixed).
MOTIONS = ("planar", "x-only")
#: Sources of the heading φ̂ of the PID: the estimated velocity v̂_ii (thesis) or the truth.
HEADING_ESTIMATES = ("observer", "true")
#: Speed laws: ||v_d|| (4.6), or v_d projected on the current heading (>= 0).
SPEED_LAWS = ("norm", "projection")
#: Observer initial values: r̂_ij(0) = r_j(0), v̂_ij(0) = 0 ("sample"), or all zero ("zero").
OBSERVER_INITS = ("sample", "zero")
#: Integration methods of :func:`simulate_robots`.
METHODS = ("rk4", "dop853")

#: The anti-windup of v_d ramps in between this fraction of v_max and v_max.
_CLAMP_START = 0.95
#: Relative and absolute tolerance of the DOP853 reference (absolute scaled by the problem).
_DOP853_TOL = 1e-10
#: A state beyond this multiple of the problem scale counts as divergence.
_DIVERGENCE_FACTOR = 1e8
