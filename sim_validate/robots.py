"""Unicycle robots driven by the observer-based formation controller: Chapter 4, §4.7–§4.11.

Conventions
-----------
* Agents are indexed ``0..N``: the leader robot is 0, the follower robots are ``1..N``.  A link
  ``(i, j)`` means that follower ``i`` receives samples of robot ``j``'s position (``j = 0``:
  the leader, ``i`` is pinned; ``j = i``: ``i``'s own position measurement), as in
  :mod:`sim_validate.schedule` and :mod:`sim_validate.model`; an edge ``j -> i`` of
  :class:`synth.graph.Network` gives ``a[i, j] = 1``.
* Headings are in radians, counter-clockwise from the x axis; positions in m, speeds in m/s,
  turn rates in rad/s, accelerations in m/s².

The model (§4.8)
----------------
Each follower is a unicycle (4.4), ``ṙ_x = v cos φ``, ``ṙ_y = v sin φ``, ``φ̇ = ω``, with
``|v| <= v_max`` (default :data:`V_MAX` = 1 m/s: the Mini-Lab's top speed is 1.5 m/s, "limited
to about 1 m/s in the experiments") and ``|ω| <= ω_max`` (default :data:`OMEGA_MAX` = 2 rad/s:
the thesis gives no value; 2 rad/s is a typical limit of a small differential-drive robot and
turns it around in about 1.6 s).  The leader moves at a constant speed ``v_0 >= 0`` along a
constant heading ``φ_0`` (or stands still, ``v_0 = 0``).

The control scheme (§4.9, Figure 4.16)
---------------------------------------
*Outer loop* — the formation controller for double integrators.  Follower ``i`` runs one
observer (3.5)–(3.6) per link, fed with samples of the robots' *true* positions at the link's
own asynchronous instants (2.11)–(2.12); between samples the output error is predicted by
``p_ij(t) = e^{-2θ(t - t_k)} (r̂_ij(t_k) - r_j(t_k))`` (``ṗ_ij = -2θ p_ij``, restarted at
every sample of the link).  From the estimates it computes the desired acceleration
``u_i = u_i^f + u_i^r`` of (3.15): the formation law (3.7) plus, when enabled, the repulsion
(3.14) (plain APF, or gated by the velocity cone (4.7)–(4.9) as in Algorithm 3), limited to
``||u_i|| <= a_max`` (default :data:`A_MAX` = 10 m/s²; the gradient (3.12) is unbounded as
``||r_ij|| -> 2r`` and an unbounded input makes the loop infinitely stiff, while 10 m/s² still
reverses ``v_d`` in 0.2 s, much faster than the robot can turn).  The desired velocity is the
controller state ``v_d,i`` with ``v̇_d,i = u_i``, initialised to the robot's initial velocity.
Anti-windup of this integrator (``clamp_desired_velocity``, default on): between 0.95 v_max and
``v_max`` the part of ``u_i`` that increases ``||v_d,i||`` is progressively removed (fully at
``v_max``), and ``||v_d,i|| <= v_max`` is enforced after every integration step; the robot
cannot go faster, and a wound-up ``v_d`` would overshoot.

*Flatness* — the desired heading and speed, (4.5)–(4.6).  ``φ_d`` is the heading of ``v_d``,
``atan2(v_d,y, v_d,x)`` (see Remark 44 below for ``v_d ≈ 0``).  The speed is
``v = max(0, v_d,x cos φ + v_d,y sin φ)`` (``speed_law="projection"``, the default): the second
form of (4.6) evaluated at the robot's *current* heading ``φ`` rather than at ``φ_d``; it equals
``||v_d||`` once the robot is aligned and slows the robot down while it is turned away from
``v_d``.  ``speed_law="norm"`` is (4.6) as printed, ``v = ||v_d||`` whatever the heading; with it
a robot drives at full desired speed while it is still turning, and in the §4.11 circle runs
the cone-gated avoidance then fails (robots closer than ``2r``, formation lost), which is why it
is not the default.  Either is saturated at ``v_max``.

*Inner loop* — a PID on the wrapped heading error
``e_φ = atan2(sin(φ_d - φ̂), cos(φ_d - φ̂))`` gives ``ω``, saturated at ``ω_max``.  ``φ̂`` is,
as in the thesis, the heading of the *estimated* own velocity ``v̂_ii``
(``heading_estimate="observer"``, default), or the true heading (``"true"``, an ideal compass).
The derivative of the error is computed analytically, ``ė_φ = φ̇_d - φ̂̇`` with
``φ̇_d = Im(conj(z_d) v̇_d)/|z_d|²`` and ``φ̂̇ = Im(conj(ẑ) v̂̇_ii)/|ẑ|²`` (``z_d, ẑ`` below;
for the true heading ``φ̂̇ = ω``, an algebraic loop solved in closed form), so no derivative
filter is needed.  The integral term has back-calculation anti-windup,
``İ = K_I e_φ + (ω - ω_cmd)/T_t`` with ``T_t = sqrt(T_i T_d) = sqrt(K_D/K_I)`` (Åström and
Hägglund's rule).

*Remark 44* — the headings of ``v_d`` and ``v̂_ii`` are undefined at zero speed, and the
thesis keeps "the angle computed at the last instant".  Here
``φ_d = arg(v_d + ε e^{iφ_d⁻})`` and ``φ̂ = arg(v̂_ii + ε e^{iφ̂⁻})``, where ``φ_d⁻, φ̂⁻`` are the
values computed at follower i's last own position sample (initially the robot's initial
heading) and ``ε = speed_eps`` (default :data:`SPEED_EPS` = 0.05 m/s).  At zero speed the last
heading is kept exactly (a robot at rest on its slot does not turn); well above ``ε`` these are
the headings of (4.5) (the bias is at most ``ε/||v||`` rad and points to the last heading).  A
hard switch at a speed threshold would make the right-hand side discontinuous at every start
from rest; this regularised form keeps it continuous, so the integration converges (see
below).

The velocity cone (§4.11.1)
---------------------------
For a pair (i, j) within the detection radius ``R``,
``β_ij = arg(v_j - v_i) - arg(r_i - r_j)`` (4.7), wrapped to [-π, π], and
``α_ij = arcsin(min(1, 2r/||r_ij||))`` (4.8).  A collision is predicted when ``|β_ij| <= α_ij``
(the negation of the no-collision condition (4.9)); in the ``"cone"`` mode the repulsion term
of the pair acts only then.  Relative positions and velocities are the true ones (proximity
sensing, Assumption 38).

Thesis inconsistencies handled here
-----------------------------------
* (4.5) is printed ``φ_d = atan2(ṙ_x, ṙ_y)``: with the usual ``atan2(y, x)`` this is the angle
  from the *y* axis, which contradicts (4.4) and the second form of (4.6).  The standard
  heading ``atan2(ṙ_y, ṙ_x)`` is used.
* Algorithm 3 computes the repulsion "if ``|β_ij| > α_ij``", which by (4.9) is the *no-collision*
  case; the text says the repulsion acts "only when the velocity cone predicts a possible
  collision".  The text is followed: repulsion when ``|β_ij| <= α_ij``.
* (4.6) allows ``v_d = ±||ṙ_d||``; with ``φ_d = atan2(v_d,y, v_d,x)`` its two forms agree with
  the + sign only.
* Algorithm 3 cites the observer "(3.5)-(2.19)"; (3.5)–(3.6) is used.

Integration
-----------
The closed loop (robots, observers, ``v_d``, PID integrals, path lengths) is integrated between
consecutive breakpoints (sampling events and output instants), at which the predictors restart.
``method="rk4"`` (default) takes classical Runge–Kutta steps of at most ``max_step`` (default
0.01 s, ``2θ h = 0.1`` for the thesis's θ = 5) inside each interval; ``method="dop853"`` uses
``solve_ivp`` (DOP853, ``rtol = 1e-10``) restarted at every breakpoint, a slow reference.
Saturations and the cone gate make the right-hand side only piecewise smooth.  Measured on a
§4.11 start with two robots inside ``R`` (repulsion saturating ``||u||`` at ``a_max``), RK4
agrees with DOP853 to 7e-4 m over 1 s at the default step and to 3e-6 m at ``max_step =
0.0025``; on the plain §4.11 start halving the default step changes positions by about 1e-4 m
over 6 s (see the tests).  Several variants of one scenario
(same graph, seed and time grid) can be integrated together, one row of the state matrix
each, by :func:`simulate_robot_batch`: numpy's per-call overhead is then shared.

References
----------
Ajwad (2020), §3.2 ((3.5)–(3.7)), §3.3 ((3.11)–(3.15)), §4.8 ((4.2)–(4.4)), §4.9 ((4.5)–(4.6),
Remark 44, Figure 4.16), §4.10 (Algorithm 2), §4.11 ((4.7)–(4.9), Algorithm 3).
"""

from __future__ import annotations

import math
import numbers
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from synth import validation
from synth.exceptions import InputError
from synth.graph import Network

from .collision import check_radii, gradient, pairwise_distances
from .exceptions import ScenarioError
from .model import Gains, links_and_weights
from .schedule import random_schedule
from .signals import Formation

__all__ = [
    "V_MAX",
    "OMEGA_MAX",
    "PID_GAINS",
    "SPEED_EPS",
    "COLLISION_MODES",
    "MOTIONS",
    "HEADING_ESTIMATES",
    "SPEED_LAWS",
    "OBSERVER_INITS",
    "METHODS",
    "RobotScenario",
    "RobotResult",
    "unicycle_rhs",
    "unicycle_arc",
    "integrate_unicycle",
    "wrap_angle",
    "desired_heading",
    "desired_speed",
    "cone_angles",
    "collision_predicted",
    "simulate_robots",
    "simulate_robot_batch",
    "compare_collision_modes",
    "path_deviation",
    "extra_path_length",
]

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


# ---------------------------------------------------------------------- kinematics
def unicycle_rhs(q: ArrayLike, v: ArrayLike, omega: ArrayLike) -> np.ndarray:
    """The unicycle kinematics (4.4), ``q̇ = [v cos φ, v sin φ, ω]``.

    Parameters
    ----------
    q : array_like, shape (..., 3)
        Configurations ``[r_x, r_y, φ]``.
    v, omega : array_like, shape (...)
        Linear speeds and turn rates.

    Returns
    -------
    ndarray, shape (..., 3)

    References
    ----------
    Ajwad (2020), eq. (4.4); it satisfies the nonholonomic constraint (4.2),
    ``ṙ_x sin φ - ṙ_y cos φ = 0``.

    Examples
    --------
    >>> import numpy as np
    >>> dq = unicycle_rhs([0.0, 0.0, np.pi / 2], 2.0, 0.5)
    >>> bool(np.allclose(dq, [0.0, 2.0, 0.5]))
    True
    """
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    phi = q[..., 2]
    return np.stack(np.broadcast_arrays(v * np.cos(phi), v * np.sin(phi),
                                        np.asarray(omega, dtype=float)), axis=-1)  # (4.4)


def unicycle_arc(q0: ArrayLike, v: float, omega: float, t: ArrayLike) -> np.ndarray:
    """Closed-form solution of (4.4) for constant ``v`` and ``ω``: a circular arc.

    ``φ(t) = φ0 + ω t``, ``r(t) = r0 + (v/ω) [sin φ(t) - sin φ0, cos φ0 - cos φ(t)]``
    (a straight line ``r0 + v t [cos φ0, sin φ0]`` when ``ω = 0``).

    Parameters
    ----------
    q0 : array_like, shape (3,)
    v, omega : float
    t : array_like, shape (K,)

    Returns
    -------
    ndarray, shape (K, 3)

    Examples
    --------
    >>> import numpy as np
    >>> q = unicycle_arc([0.0, 0.0, 0.0], 1.0, 1.0, [np.pi])
    >>> bool(np.allclose(q, [[0.0, 2.0, np.pi]]))
    True
    """
    x0, y0, phi0 = (float(c) for c in np.asarray(q0, dtype=float))
    t = np.atleast_1d(np.asarray(t, dtype=float))
    phi = phi0 + omega * t
    if omega == 0:
        return np.stack([x0 + v * t * math.cos(phi0), y0 + v * t * math.sin(phi0), phi], axis=1)
    rho = v / omega
    return np.stack([x0 + rho * (np.sin(phi) - math.sin(phi0)),
                     y0 + rho * (math.cos(phi0) - np.cos(phi)), phi], axis=1)


def _rk4(fun, t0, t1, y, max_step, project=None):
    """Classical RK4 from ``t0`` to ``t1`` in equal steps of at most ``max_step``.

    ``project(y)``, when given, is applied after every step (a projection onto a constraint
    set that the exact flow leaves invariant).
    """
    n = max(1, math.ceil((t1 - t0) / max_step - 1e-9))
    h = (t1 - t0) / n
    t = t0
    for _ in range(n):
        k1 = fun(t, y)
        k2 = fun(t + h / 2, y + (h / 2) * k1)
        k3 = fun(t + h / 2, y + (h / 2) * k2)
        k4 = fun(t + h, y + h * k3)
        y = y + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
        if project is not None:
            y = project(y)
        t = t0 + (t1 - t0) * (_ + 1) / n
    return y


def integrate_unicycle(q0: ArrayLike, v: float, omega: float, t: ArrayLike,
                       max_step: float = 0.01) -> np.ndarray:
    """Integrate (4.4) with constant inputs by the RK4 scheme of :func:`simulate_robots`.

    Parameters
    ----------
    q0 : array_like, shape (3,)
    v, omega : float
    t : array_like, shape (K,)
        Increasing output instants, ``t[0]`` the initial time.
    max_step : float
        Largest RK4 step (s).

    Returns
    -------
    ndarray, shape (K, 3)
        Compare with :func:`unicycle_arc`.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 5.0, 6)
    >>> q = integrate_unicycle([1.0, -1.0, 0.3], 0.8, -0.4, t)
    >>> bool(np.allclose(q, unicycle_arc([1.0, -1.0, 0.3], 0.8, -0.4, t), atol=1e-9))
    True
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q0, dtype=float).copy()
    out = [q]
    for a, b in zip(t[:-1], t[1:]):
        q = _rk4(lambda _t, y: unicycle_rhs(y, v, omega), float(a), float(b), q, max_step)
        out.append(q)
    return np.array(out)


# ---------------------------------------------------------------------- heading and speed
def wrap_angle(angle: ArrayLike) -> np.ndarray:
    """``atan2(sin a, cos a)``: the angle wrapped to [-π, π], as the PID error of §4.9.

    Examples
    --------
    >>> import numpy as np
    >>> bool(np.allclose(wrap_angle([3 * np.pi / 2, -3 * np.pi / 2, 0.5]),
    ...                  [-np.pi / 2, np.pi / 2, 0.5]))
    True
    """
    a = np.asarray(angle, dtype=float)
    return np.arctan2(np.sin(a), np.cos(a))


def desired_heading(v_d: ArrayLike, last: ArrayLike, eps: float = SPEED_EPS) -> np.ndarray:
    """The desired heading (4.5) with Remark 44: ``φ_d = arg(v_d + ε e^{i φ_last})``.

    Well above ``ε`` this is the heading of ``v_d``, ``atan2(v_d,y, v_d,x)`` — the thesis prints
    ``atan2(ṙ_x, ṙ_y)``, the arguments swapped; the standard ``atan2(y, x)``, consistent with
    (4.4) and (4.6), is used.  At ``v_d = 0``, where the heading is undefined, it is ``last``
    (Remark 44: keep the angle computed at the last instant), and in between it turns
    continuously from one to the other.  :func:`simulate_robots` uses this form, with ``last``
    updated at each own position sample.

    Parameters
    ----------
    v_d : array_like, shape (..., 2)
        Desired velocities.
    last : array_like, shape (...)
        The last desired heading (rad).
    eps : float
        The regularising speed ``ε`` (m/s), > 0.

    Returns
    -------
    ndarray, shape (...)
        In [-π, π].

    Examples
    --------
    >>> import numpy as np
    >>> phi = desired_heading([[0.0, 100.0], [0.0, 0.0]], [0.0, 0.7])
    >>> bool(np.allclose(phi, [np.pi / 2, 0.7], atol=1e-3))
    True
    """
    v_d = np.asarray(v_d, dtype=float)
    z = v_d[..., 0] + 1j * v_d[..., 1] + eps * np.exp(1j * np.asarray(last, dtype=float))
    return np.angle(z)  # (4.5) with atan2(y, x), regularised for Remark 44


def desired_speed(v_d: ArrayLike, heading: ArrayLike, v_max: float = V_MAX,
                  law: str = "projection") -> np.ndarray:
    """The linear speed commanded to the robot, (4.6), saturated at ``v_max``.

    ``law="projection"`` (default): ``v = max(0, v_d,x cos φ + v_d,y sin φ)``, the second form of
    (4.6) at the robot's current heading ``φ`` (``heading``); ``law="norm"``: (4.6) as printed,
    ``v = v_d,x cos φ_d + v_d,y sin φ_d = ||v_d||`` (``φ_d`` of (4.5), ``heading`` ignored).

    Examples
    --------
    >>> import numpy as np
    >>> bool(np.allclose(desired_speed([[3.0, 4.0], [0.3, 0.4]], [0.0, np.pi], 1.0, "norm"),
    ...                  [1.0, 0.5]))
    True
    >>> desired_speed([[0.3, 0.4], [0.3, 0.4]], [0.0, np.pi]).tolist()
    [0.3, 0.0]
    """
    v_d = np.asarray(v_d, dtype=float)
    if law == "norm":
        v = np.hypot(v_d[..., 0], v_d[..., 1])  # (4.6)
    elif law == "projection":
        phi = np.asarray(heading, dtype=float)
        v = np.maximum(0.0, v_d[..., 0] * np.cos(phi) + v_d[..., 1] * np.sin(phi))
    else:
        raise InputError(f"unknown speed law {law!r} (valid: {', '.join(SPEED_LAWS)})")
    return np.minimum(v, v_max)


# ---------------------------------------------------------------------- velocity cone
def cone_angles(r_i: ArrayLike, r_j: ArrayLike, v_i: ArrayLike, v_j: ArrayLike,
                r: float) -> tuple[np.ndarray, np.ndarray]:
    """The angles ``β_ij`` (4.7) and ``α_ij`` (4.8) of the velocity cone.

    .. math:: β_{ij} = \\arg(v_j - v_i) - \\arg(r_i - r_j), \\qquad
              α_{ij} = \\arcsin\\big(\\min\\{1, 2r/\\|r_{ij}\\|\\}\\big)

    ``β`` is wrapped to [-π, π]; the ``min`` (not in the thesis) keeps ``α = π/2`` for pairs
    already closer than ``2r``, where (4.8) is undefined.

    Parameters
    ----------
    r_i, r_j, v_i, v_j : array_like, shape (..., 2)
        Positions and velocities of the two robots (broadcast together).
    r : float
        Radius of the protection disc of each robot.

    Returns
    -------
    beta, alpha : ndarray, shape (...)
        ``alpha = π/2`` where the robots coincide; ``beta = 0`` where the relative velocity
        or the relative position is zero.

    Examples
    --------
    >>> import numpy as np
    >>> beta, alpha = cone_angles([0, 0], [4, 0], [1, 0], [-1, 0], 0.5)
    >>> bool(np.isclose(beta, 0) and np.isclose(alpha, np.arcsin(0.25)))
    True
    """
    diff, rel_v = _relative(r_i, r_j, v_i, v_j)
    beta, alpha, _ = _cone_angles(diff, rel_v, r)
    return beta, alpha


def collision_predicted(r_i: ArrayLike, r_j: ArrayLike, v_i: ArrayLike, v_j: ArrayLike,
                        r: float) -> np.ndarray:
    """Whether the velocity cone predicts a collision of robots i and j: ``|β_ij| <= α_ij``.

    This is the negation of the no-collision condition (4.9), ``|β_ij| > α_ij``: the relative
    velocity ``v_j - v_i`` points into the cone of half-angle ``α_ij`` around the direction
    from j to i, so that j, moving relative to i on a straight line, would come within ``2r``
    of i.  A zero relative velocity (constant distance) and coinciding positions predict no
    collision.

    Parameters
    ----------
    r_i, r_j, v_i, v_j : array_like, shape (..., 2)
    r : float
        Protection radius.

    Returns
    -------
    ndarray of bool, shape (...)

    References
    ----------
    Ajwad (2020), §4.11.1, eqs. (4.7)–(4.9).  Algorithm 3 prints the opposite test
    ("if ``|β_ij| > α_ij`` then compute ``u^r``"); the text of §4.11 is followed.

    Examples
    --------
    >>> bool(collision_predicted([0, 0], [4, 0], [1, 0], [-1, 0], 0.5))   # head-on
    True
    >>> bool(collision_predicted([0, 0], [4, 0], [-1, 0], [1, 0], 0.5))   # moving apart
    False
    """
    return _cone_gate(*_relative(r_i, r_j, v_i, v_j), r)


def _relative(r_i, r_j, v_i, v_j):
    """``r_i - r_j`` and ``v_j - v_i`` of planar (..., 2) arrays, as complex numbers."""
    r_i, r_j, v_i, v_j = (np.asarray(a, dtype=float) for a in (r_i, r_j, v_i, v_j))
    for name, a in (("r_i", r_i), ("r_j", r_j), ("v_i", v_i), ("v_j", v_j)):
        if a.ndim == 0 or a.shape[-1] != 2:
            raise InputError(f"{name} must have a last axis of 2 components, got {a.shape}")
    diff = r_i - r_j
    rel_v = v_j - v_i
    return diff[..., 0] + 1j * diff[..., 1], rel_v[..., 0] + 1j * rel_v[..., 1]


def _cone_angles(diff, rel_v, r):
    """``β`` (4.7), ``α`` (4.8) and the distance for complex ``diff = r_i - r_j``,
    ``rel_v = v_j - v_i``; ``β = arg(v_j - v_i) - arg(r_i - r_j) = arg(rel_v conj(diff))``."""
    beta = np.angle(rel_v * diff.conj())  # (4.7), wrapped to [-π, π]
    d = np.abs(diff)
    with np.errstate(divide="ignore"):
        alpha = np.arcsin(np.minimum(1.0, 2.0 * r / d))  # (4.8)
    return beta, alpha, d


def _cone_gate(diff, rel_v, r):
    """The collision prediction ``|β| <= α`` (not (4.9)) for complex relative vectors."""
    beta, alpha, d = _cone_angles(diff, rel_v, r)
    return (np.abs(beta) <= alpha) & (rel_v != 0) & (d > 0)


# ---------------------------------------------------------------------- scenario
def _number(value, name, kind="real"):
    helper = {"real": validation.real_number, "positive": validation.positive_number,
              "nonnegative": validation.nonnegative_number}[kind]
    try:
        return helper(value, name)
    except InputError as exc:
        raise ScenarioError(str(exc)) from None


def _array(value, shape, name):
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be numbers, got {value!r}") from None
    if arr.shape != shape:
        raise ScenarioError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _choice(value, valid, name):
    if not isinstance(value, str) or value not in valid:
        raise ScenarioError(f"unknown {name} {value!r} (valid: {', '.join(valid)})")
    return value


@dataclass(frozen=True, eq=False)
class RobotScenario:
    """A multi-robot run of Chapter 4: graph, gains, robots, formation, collision avoidance.

    Parameters
    ----------
    graph : synth.graph.Network or str
        The communication graph, or the name of an embedded example
        (:func:`synth.examples.load_example`), e.g. ``"thesis-sec-4.10"``.
    initial_positions : array_like, shape (N, 2)
        ``r_i(0)`` of followers 1..N (m).
    initial_headings : array_like, shape (N,)
        ``φ_i(0)`` (rad).
    gains : Gains
        θ, λ, c̄ of (3.5)–(3.7); default the §4.10 values θ = 5, λ = 0.4, c̄ = 1.
    pid : (float, float, float)
        ``(K_P, K_I, K_D)`` of the heading loop, default :data:`PID_GAINS` = (1.6, 0.3, 0.6);
        ``K_P > 0``, ``K_I, K_D >= 0``.
    tau_m, tau_M : float
        Sampling bounds (2.12), ``0 <= tau_m < tau_M``; the thesis gives none for the robots,
        default 0.01 s and 0.1 s.
    seed : int
        Seed of the random sampling schedule (:func:`~sim_validate.schedule.random_schedule`).
    leader_position : array_like, shape (2,)
        ``r_0(0)``.
    leader_speed : float
        ``v_0 >= 0`` (m/s), constant; 0 for a stationary leader.
    leader_heading : float
        ``φ_0`` (rad), constant.
    initial_speeds : array_like, shape (N,), optional
        ``v_i(0)`` with ``|v_i(0)| <= v_max`` (default 0: robots at rest); the robot moves
        along its heading, and ``v_d,i(0) = v_i(0) [cos φ_i(0), sin φ_i(0)]``.
    formation : Formation
        Offsets ``f_i`` (:class:`~sim_validate.signals.Formation`: ``none``, ``constant`` or
        ``circular``), planar.
    collision : {"none", "apf", "cone"}
        Repulsion (3.14): off, whenever a robot is within ``R`` (plain APF), or only when the
        velocity cone predicts a collision (Algorithm 3).
    R, r : float
        Detection radius and protection radius, ``R > 2r > 0`` (checked even when
        ``collision = "none"``, by :func:`~sim_validate.collision.check_radii`).
    leader_obstacle : bool
        Whether the followers are repelled by the leader too (the ``j = 0`` term of (3.14)).
    v_max, omega_max : float
        Limits ``|v| <= v_max`` (m/s), ``|ω| <= ω_max`` (rad/s).
    a_max : float
        Limit ``||u_i|| <= a_max`` (m/s²) of the desired acceleration, default :data:`A_MAX`;
        ``inf`` for none.
    motion : {"planar", "x-only"}
        ``"x-only"`` is §4.7: every robot keeps its y and a heading of 0, moves along x with
        the signed speed ``v = sat(v_d,x)`` and ``ω = 0``, so that it is the double integrator
        (4.1) ``ṙ_x = v``, ``v̇ = u_x`` while ``|v| < v_max``; ``u_y`` is set to zero.  Needs
        all headings (leader's included) equal to 0.
    heading_estimate : {"observer", "true"}
        Source of ``φ̂`` in the PID: the heading of the estimated velocity ``v̂_ii`` (§4.9) or
        the true heading.
    speed_law : {"norm", "projection"}
        See :func:`desired_speed`; default ``"projection"`` (see the module notes).
    clamp_desired_velocity : bool
        Anti-windup of ``v_d`` at ``||v_d|| = v_max`` (see the module notes).
    observer_init : {"sample", "zero"}
        ``r̂_ij(0) = r_j(0)`` (the first sample, at t = 0) and ``v̂_ij(0) = 0``, or all zero.
    duration, output_dt : float
        Simulated time and output step (s).
    method : {"rk4", "dop853"}
        Integration method of :func:`simulate_robots`.
    max_step : float
        Largest RK4 step (s).
    speed_eps : float
        The speed ``ε`` (m/s) of the Remark 44 regularisation (see the module notes).
    name, description : str

    Raises
    ------
    ScenarioError
        A one-line message naming the offending value: shapes, non-finite numbers, an unknown
        example or mode, ``R <= 2r`` or a radius ``<= 0``, ``tau_m >= tau_M``, an initial speed
        above ``v_max``, nonzero headings with ``motion = "x-only"``.
    """

    graph: Network | str
    initial_positions: ArrayLike
    initial_headings: ArrayLike
    gains: Gains = field(default_factory=lambda: Gains(5.0, 0.4, 1.0))
    pid: tuple = PID_GAINS
    tau_m: float = 0.01
    tau_M: float = 0.1
    seed: int = 0
    leader_position: ArrayLike = (0.0, 0.0)
    leader_speed: float = 0.0
    leader_heading: float = 0.0
    initial_speeds: ArrayLike | None = None
    formation: Formation = field(default_factory=Formation.none)
    collision: str = "none"
    R: float = 3.0
    r: float = 0.5
    leader_obstacle: bool = True
    v_max: float = V_MAX
    omega_max: float = OMEGA_MAX
    a_max: float = A_MAX
    motion: str = "planar"
    heading_estimate: str = "observer"
    speed_law: str = "projection"
    clamp_desired_velocity: bool = True
    observer_init: str = "sample"
    duration: float = 60.0
    output_dt: float = 0.1
    method: str = "rk4"
    max_step: float = 0.01
    speed_eps: float = SPEED_EPS
    name: str = "robots"
    description: str = ""

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        graph = self.graph
        if isinstance(graph, str):
            from synth.examples import load_example

            try:
                graph = load_example(graph)
            except InputError as exc:
                raise ScenarioError(f"graph: {exc}") from None
        elif not isinstance(graph, Network):
            raise ScenarioError(f"graph must be a synth.graph.Network or an example name, got "
                                f"{type(graph).__name__}")
        put("graph", graph)
        N = graph.N
        put("initial_positions", _array(self.initial_positions, (N, 2),
                                        f"initial_positions ({N} followers)"))
        put("initial_headings", _array(self.initial_headings, (N,),
                                       f"initial_headings ({N} followers)"))
        if not isinstance(self.gains, Gains):
            raise ScenarioError(f"gains must be a sim_validate.model.Gains, got {self.gains!r}")
        if not isinstance(self.pid, (tuple, list)) or len(self.pid) != 3:
            raise ScenarioError(f"pid must be (P, I, D), got {self.pid!r}")
        pid = (_number(self.pid[0], "PID gain P", "positive"),
               _number(self.pid[1], "PID gain I", "nonnegative"),
               _number(self.pid[2], "PID gain D", "nonnegative"))
        put("pid", pid)
        try:
            tau_m, tau_M = validation.sampling_bounds(self.tau_m, self.tau_M)
        except InputError as exc:
            raise ScenarioError(str(exc)) from None
        put("tau_m", tau_m)
        put("tau_M", tau_M)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (numbers.Integral,)) \
                or self.seed < 0:
            raise ScenarioError(f"seed must be an integer >= 0, got {self.seed!r}")
        put("seed", int(self.seed))
        put("leader_position", _array(self.leader_position, (2,), "leader_position"))
        put("leader_speed", _number(self.leader_speed, "leader_speed", "nonnegative"))
        put("leader_heading", _number(self.leader_heading, "leader_heading"))
        put("v_max", _number(self.v_max, "v_max", "positive"))
        put("omega_max", _number(self.omega_max, "omega_max", "positive"))
        a_max = self.a_max
        if not (isinstance(a_max, (int, float, np.floating)) and not isinstance(a_max, bool)
                and a_max > 0 and not math.isnan(a_max)):
            raise ScenarioError(f"a_max must be a number > 0 (inf for no limit), got {a_max!r}")
        put("a_max", float(a_max))
        speeds = np.zeros(N) if self.initial_speeds is None else _array(
            self.initial_speeds, (N,), f"initial_speeds ({N} followers)")
        too_fast = np.flatnonzero(np.abs(speeds) > self.v_max)
        if too_fast.size:
            i = int(too_fast[0])
            raise ScenarioError(f"initial speed of robot {i + 1} is {speeds[i]:g} m/s, above "
                                f"v_max = {self.v_max:g} m/s")
        put("initial_speeds", speeds)
        if not isinstance(self.formation, Formation):
            raise ScenarioError(f"formation must be a sim_validate.signals.Formation, got "
                                f"{type(self.formation).__name__}")
        self.formation.offsets(0.0, N, 2)  # raises ScenarioError on a shape mismatch
        _choice(self.collision, COLLISION_MODES, "collision mode")
        R, r = check_radii(self.R, self.r)
        put("R", R)
        put("r", r)
        put("leader_obstacle", bool(self.leader_obstacle))
        _choice(self.motion, MOTIONS, "motion")
        _choice(self.heading_estimate, HEADING_ESTIMATES, "heading estimate")
        _choice(self.speed_law, SPEED_LAWS, "speed law")
        _choice(self.observer_init, OBSERVER_INITS, "observer init")
        if self.method not in METHODS:
            raise InputError(f"unknown method {self.method!r} (valid: {', '.join(METHODS)})")
        put("clamp_desired_velocity", bool(self.clamp_desired_velocity))
        put("duration", _number(self.duration, "duration", "positive"))
        put("output_dt", _number(self.output_dt, "output_dt", "positive"))
        put("max_step", _number(self.max_step, "max_step", "positive"))
        put("speed_eps", _number(self.speed_eps, "speed_eps", "positive"))
        self.formation.check_consistency(N, 2, self.duration)  # (3.3) for callables
        if self.motion == "x-only":
            bad = np.flatnonzero(self.initial_headings != 0)
            if bad.size:
                raise ScenarioError(f"motion 'x-only' needs heading 0, robot {int(bad[0]) + 1} "
                                    f"has {self.initial_headings[bad[0]]:g} rad")
            if self.leader_heading != 0:
                raise ScenarioError(f"motion 'x-only' needs leader heading 0, got "
                                    f"{self.leader_heading:g} rad")

    @property
    def N(self) -> int:
        """The number of follower robots."""
        return int(self.graph.N)

    @property
    def leader_velocity(self) -> np.ndarray:
        """``v_0 [cos φ_0, sin φ_0]``."""
        return self.leader_speed * np.array([math.cos(self.leader_heading),
                                             math.sin(self.leader_heading)])

    def leader_state(self, t: ArrayLike) -> np.ndarray:
        """The leader's position ``r_0(t) = r_0(0) + v_0 t`` (shape (..., 2))."""
        t = np.asarray(t, dtype=float)
        return self.leader_position + t[..., None] * self.leader_velocity

    def replace(self, **changes) -> RobotScenario:
        """A copy with some fields changed (validated again)."""
        import dataclasses

        return dataclasses.replace(self, **changes)


# ---------------------------------------------------------------------- the closed loop
#: Scenario fields that the members of a batch must share (one schedule, one time grid).
_SHARED_FIELDS = ("tau_m", "tau_M", "seed", "duration", "output_dt", "method", "max_step")


def _column(values, dtype=float):
    """Per-member parameters as a (B, 1) column, broadcasting against (B, N) arrays."""
    return np.array(values, dtype=dtype).reshape(-1, 1)


class _Loop:
    """Right-hand side, resets and outputs of the robot closed loop, for a batch of B runs.

    The members share the graph, the sampling schedule and the time grid and may differ in
    everything else (gains, limits, formation, leader, initial state, collision mode...);
    they are integrated together, one row of the state matrix each, which amortises the cost
    of numpy's per-call overhead over the batch.

    Planar vectors are complex numbers ``x + i y`` (a heading is ``e^{iφ}``, a cross product
    ``Im(conj(a) b)``, a wrapped angle difference ``arg(a conj(b))``).  A state row is real:
    the complex block ``[r_i, v_d,i, r̂_l, v̂_l, p_l]`` stored as (real, imag) pairs, then the
    real block ``[φ_i, I_i, s_i]`` (heading, PID integral term, path length).
    """

    def __init__(self, scenarios):
        self.scenarios = scs = list(scenarios)
        B = self.B = len(scs)
        sc0 = scs[0]
        N = self.N = sc0.N
        weights = links_and_weights(sc0.graph)
        for sc in scs[1:]:
            if sc.N != N or links_and_weights(sc.graph) != weights:
                raise ScenarioError(f"batch: scenario {sc.name!r} has another graph than "
                                    f"{sc0.name!r}")
            for name in _SHARED_FIELDS:
                if getattr(sc, name) != getattr(sc0, name):
                    raise ScenarioError(f"batch: scenario {sc.name!r} has {name} = "
                                        f"{getattr(sc, name)!r}, {sc0.name!r} has "
                                        f"{getattr(sc0, name)!r} (must be shared)")
        self.links = sorted(weights)
        L = self.L = len(self.links)
        self.index = {link: k for k, link in enumerate(self.links)}
        self.send = np.array([j for _, j in self.links])
        # u_i - ḟ_i,v = -c̄ Σ_l W[i, l] (λ² (r̂_l - f_j,r) + 2λ (v̂_l - f_j,v))   (3.7)
        W = np.zeros((N, L))
        G = np.zeros((L, N))  # G[l, j - 1] = 1: link l observes follower j
        for k, (i, j) in enumerate(self.links):
            W[i - 1, k] = weights[(i, j)]
            if j > 0:
                G[k, j - 1] = 1.0
        self.Wt, self.WGt, self.Gt = W.T.copy(), (W @ G).T.copy(), G.T.copy()
        self.own = np.array([self.index[(i, i)] for i in range(1, N + 1)])
        theta = _column([s.gains.theta for s in scs])
        lam = _column([s.gains.lam for s in scs])
        cbar = _column([s.gains.cbar for s in scs])
        self.theta2, self.theta_sq = 2.0 * theta, theta**2
        self.k_r, self.k_v = cbar * lam**2, 2.0 * cbar * lam  # c̄λ², 2c̄λ of (3.7)
        self.shared_gains = len({(s.gains.theta, s.gains.lam, s.gains.cbar) for s in scs}) == 1
        if self.shared_gains:
            k_r, k_v, th = float(self.k_r[0, 0]), float(self.k_v[0, 0]), float(theta[0, 0])
            # -c̄ Σ_l W_il (λ² r̂_l + 2λ v̂_l) = -[r̂, v̂] @ M
            self.M = np.vstack([k_r * self.Wt, k_v * self.Wt])
            # the observer block [r̂, v̂, p] evolves as [r̂, v̂, p] @ A (+ G ḟ_v on v̂)
            A = np.zeros((3 * L, 3 * L))
            ks = np.arange(L)
            A[L + ks, ks] = 1.0  # (3.5): d r̂ = v̂ - 2θ p
            A[2 * L + ks, ks] = -2.0 * th
            A[2 * L + ks, L + ks] = -th * th  # (3.6): d v̂ = ḟ_v - θ² p
            A[2 * L + ks, 2 * L + ks] = -2.0 * th  # d p = -2θ p
            self.A_obs = A
        pid = np.array([s.pid for s in scs])
        self.KP, self.KI, self.KD = (_column(pid[:, k]) for k in range(3))
        Tt = [math.sqrt(kd / ki) if ki > 0 and kd > 0 else (kp / ki if ki > 0 else 1.0)
              for kp, ki, kd in pid]  # T_t = sqrt(T_i T_d), T_i = K_P/K_I, T_d = K_D/K_P
        self.inv_Tt = 1.0 / _column(Tt)
        self.v_max = _column([s.v_max for s in scs])
        self.omega_max = _column([s.omega_max for s in scs])
        self.a_max = _column([s.a_max for s in scs])
        self.any_a_max = bool(np.isfinite(self.a_max).any())
        self.eps = _column([s.speed_eps for s in scs])
        self.r0 = _column([complex(*s.leader_position) for s in scs], complex)
        self.v0 = _column([complex(*s.leader_velocity) for s in scs], complex)
        self.x_only = _column([s.motion == "x-only" for s in scs], bool)
        self.any_x_only = bool(self.x_only.any())
        self.all_x_only = bool(self.x_only.all())
        self.observer = _column([s.heading_estimate == "observer" for s in scs], bool)
        self.norm = _column([s.speed_law == "norm" for s in scs], bool)
        self.clamp = _column([s.clamp_desired_velocity for s in scs], bool)
        # formations: f_r = base e^{i w t} covers "none", "constant" and "circular"
        self.closed_form = all(s.formation.kind in ("none", "constant", "circular")
                               for s in scs)
        base = np.zeros((B, N), complex)
        rate = np.zeros((B, 1))
        for b, s in enumerate(scs):
            form = s.formation
            if form.kind == "constant":
                off = form.params["offsets"]
                base[b] = off[:, 0] + 1j * off[:, 1]
            elif form.kind == "circular":
                base[b] = form.params["radius"] * np.exp(1j * form.params["phases"])
                rate[b] = form.params["rate"]
        self.f_base, self.f_rate = base, rate
        self.f_static = self.closed_form and not rate.any()
        # formation terms of (3.7): c̄ Σ_j a_ij (λ² f_j,r + 2λ f_j,v) = (c̄λ² f_r + 2c̄λ f_v) @ WG^T
        self.f_term = (self.k_r * base) @ self.WGt  # constant offsets
        self.f_coef = self.k_r + 1j * rate * self.k_v  # circular: f_v = i w f_r
        self.all_norm = bool(self.norm.all())
        self.any_observer = bool(self.observer.any())
        self.all_observer = bool(self.observer.all())
        self.any_clamp = bool(self.clamp.any())
        # collision avoidance
        self.repel = np.array([s.collision != "none" for s in scs])
        self.any_repel = bool(self.repel.any())
        self.cone = np.array([s.collision == "cone" for s in scs])
        self.any_cone = bool(self.cone.any())
        self.radii = [(s.R, s.r) for s in scs]
        self.same_radii = len(set(self.radii)) == 1
        self.R_sq = np.array([R * R for R, _ in self.radii]).reshape(B, 1, 1)
        self.r_col = np.array([r for _, r in self.radii]).reshape(B, 1, 1)
        pairs = np.ones((B, N, N + 1), bool)  # which (i, j) the repulsion may use
        pairs[:, np.arange(N), np.arange(1, N + 1)] = False  # j ≠ i
        for b, s in enumerate(scs):
            pairs[b, :, 0] = s.leader_obstacle
            if s.collision == "none":
                pairs[b] = False
        self.pair_mask = pairs
        self.nc = 2 * N + 3 * L
        self.size = 2 * self.nc + 3 * N
        self.pairs = [(a, b) for a in range(N + 1) for b in range(a + 1, N + 1)]
        self.pair_a = np.array([a for a, _ in self.pairs])
        self.pair_b = np.array([b for _, b in self.pairs])
        # Remark 44: the headings computed at the last own sample, φ_d and φ̂
        self.hold_d = np.array([s.initial_headings for s in scs])
        self.hold_hat = self.hold_d.copy()
        self.own_of_link = {int(k): i for i, k in enumerate(self.own)}
        self.alive = np.ones(B, bool)

    # ------------------------------------------------------------------ state
    def parts(self, Y):
        """Views ``pos, vd, rh, vh, p`` (complex) and ``phi, integ, path`` (real) of ``Y``."""
        N, L, nc = self.N, self.L, self.nc
        c = Y[:, :2 * nc].view(np.complex128)
        re = Y[:, 2 * nc:]
        return (c[:, :N], c[:, N:2 * N], c[:, 2 * N:2 * N + L], c[:, 2 * N + L:2 * N + 2 * L],
                c[:, 2 * N + 2 * L:], re[:, :N], re[:, N:2 * N], re[:, 2 * N:])

    def initial_state(self):
        Y = np.zeros((self.B, self.size))
        pos, vd, rh, _, _, phi, _, _ = self.parts(Y)
        for b, sc in enumerate(self.scenarios):
            pos[b] = sc.initial_positions[:, 0] + 1j * sc.initial_positions[:, 1]
            phi[b] = sc.initial_headings
            vd[b] = sc.initial_speeds * np.exp(1j * sc.initial_headings)
            if sc.observer_init == "sample":
                rh[b] = np.r_[self.r0[b], pos[b]][self.send]
        return Y

    def formation(self, t):
        """``f_r``, ``ḟ_v`` (None when zero) and the formation term of (3.7) at ``t``."""
        if self.f_static:
            return self.f_base, None, self.f_term
        if self.closed_form:
            w = self.f_rate
            fr = self.f_base * np.exp(1j * w * t)
            return fr, -(w * w) * fr, (fr * self.f_coef) @ self.WGt
        out = []
        for sc in self.scenarios:
            fr, fv = sc.formation.offsets(t, self.N, 2)
            fa = sc.formation.acceleration(t, self.N, 2)
            out.append([a[:, 0] + 1j * a[:, 1] for a in (fr, fv, fa)])
        fr, fv, fa = (np.array([o[k] for o in out]) for k in range(3))
        return fr, fa, (self.k_r * fr + self.k_v * fv) @ self.WGt

    # ------------------------------------------------------------------ pieces
    def repulsion(self, r0, pos, vel):
        """``u_i^r`` of (3.14) (B, N), gated by the velocity cone for the ``"cone"`` runs."""
        pos_all = np.concatenate([r0, pos], axis=1)
        diff = pos[:, :, None] - pos_all[:, None, :]  # r_ij = r_i - r_j, (B, N, N + 1)
        near = self.pair_mask & (diff.real**2 + diff.imag**2 < self.R_sq)
        if not near.any():
            return np.zeros_like(pos)
        planar = np.stack([diff.real, diff.imag], axis=-1)
        if self.same_radii:
            grad = gradient(planar, *self.radii[0])  # (3.12); 0 outside 2r < d < R
        else:
            grad = np.array([gradient(planar[b], R, r) for b, (R, r) in enumerate(self.radii)])
        grad = grad[..., 0] + 1j * grad[..., 1]
        if self.any_cone:
            vel_all = np.concatenate([self.v0, vel], axis=1)
            rel_v = vel_all[:, None, :] - vel[:, :, None]  # v_j - v_i
            near &= _cone_gate(diff, rel_v, self.r_col) | ~self.cone[:, None, None]
        return -np.where(near, grad, 0.0).sum(axis=2)  # (3.14), Algorithm 3

    def evaluate(self, t, Y, full=False):
        """``Ẏ`` (and, with ``full``, a dict of the signals at ``(t, Y)``)."""
        pos, vd, rh, vh, p, phi, integ, _ = self.parts(Y)
        N, L = self.N, self.L
        fr, fa, f_term = self.formation(t)
        # formation law (3.7), in the weighted-link form of sim_validate.model
        obs = Y[:, 4 * N:2 * self.nc].view(np.complex128)  # [r̂, v̂, p]
        if self.shared_gains:
            u_f = f_term - obs[:, :2 * L] @ self.M
        else:
            u_f = f_term - (self.k_r * rh + self.k_v * vh) @ self.Wt
        if fa is not None:
            u_f = u_f + fa
        # speeds (4.6) and true velocities (4.4)
        speed_d = np.abs(vd)
        heading = np.exp(1j * phi)
        if self.all_norm:
            v = np.minimum(speed_d, self.v_max)  # (4.6)
        else:
            projected = np.minimum(np.maximum((vd * heading.conj()).real, 0.0), self.v_max)
            v = np.where(self.norm, np.minimum(speed_d, self.v_max), projected)
        if self.any_x_only:  # §4.7: heading 0, signed speed along x
            v = np.where(self.x_only, np.minimum(np.maximum(vd.real, -self.v_max),
                                                 self.v_max), v)
        vel = v * heading
        r0 = self.r0 + t * self.v0
        u_r = self.repulsion(r0, pos, vel) if self.any_repel else None
        u = u_f if u_r is None else u_f + u_r  # (3.15)
        if self.any_x_only:
            u = np.where(self.x_only, u.real + 0j, u)
        if self.any_a_max:  # ||u_i|| <= a_max
            u_abs = np.abs(u)
            u = u * np.minimum(1.0, self.a_max / np.where(u_abs > 0, u_abs, 1.0))
        vd_dot = u
        if self.any_clamp:  # anti-windup of the velocity integrator
            ramp = self.clamp * np.minimum(np.maximum(
                (speed_d - _CLAMP_START * self.v_max) / ((1.0 - _CLAMP_START) * self.v_max),
                0.0), 1.0)
            if ramp.any():
                radial = np.maximum((vd.conj() * u).real, 0.0)
                vd_dot = u - ramp * radial / np.where(ramp > 0, speed_d, 1.0) ** 2 * vd
        # heading loop (§4.9); Remark 44: φ_d = arg(v_d + ε e^{iφ_d,last}) is the heading of
        # v_d (4.5) when ||v_d|| >> ε and the last desired heading when v_d = 0
        zd = vd + self.eps * np.exp(1j * self.hold_d)
        zd_abs = np.abs(zd)
        zd_abs = np.where(zd_abs > 0, zd_abs, 1.0)
        phi_d_dot = (zd.conj() * vd_dot).imag / zd_abs**2  # d/dt arg(z_d)
        KP, KD, w_max = self.KP, self.KD, self.omega_max
        if self.any_observer:
            # φ̂ = arg(v̂_ii + ε e^{iφ̂_last}): the heading of v̂_ii, the last φ̂ at v̂_ii = 0
            vo = vh[:, self.own] + self.eps * np.exp(1j * self.hold_hat)
            vo_dot = -self.theta_sq * p[:, self.own]  # (3.6) on the own link
            if fa is not None:
                vo_dot = vo_dot + fa
            so = np.abs(vo)
            so = np.where(so > 0, so, 1.0)
            direction = vo / so
            phi_hat_dot = (vo.conj() * vo_dot).imag / so**2
            z = zd * direction.conj()
            e = np.arctan2(z.imag, z.real)  # wrapped φ_d - φ̂
            command = KP * e + integ + KD * (phi_d_dot - phi_hat_dot)
            omega = np.minimum(np.maximum(command, -w_max), w_max)
        if not self.all_observer:
            z = zd * heading.conj()
            e_t = np.arctan2(z.imag, z.real)
            # ω = sat(K_P e + I + K_D (φ̇_d - ω)) has the unique solution sat(ω*)
            omega_t = np.minimum(np.maximum((KP * e_t + integ + KD * phi_d_dot) / (1.0 + KD),
                                            -w_max), w_max)
            command_t = KP * e_t + integ + KD * (phi_d_dot - omega_t)
            if self.any_observer:
                sel = self.observer
                direction = np.where(sel, direction, heading)
                e = np.where(sel, e, e_t)
                omega = np.where(sel, omega, omega_t)
                command = np.where(sel, command, command_t)
            else:
                direction, e, omega, command = heading, e_t, omega_t, command_t
        integ_dot = self.KI * e + (omega - command) * self.inv_Tt  # back-calculation
        if self.any_x_only:
            omega = np.where(self.x_only, 0.0, omega)
            integ_dot = np.where(self.x_only, 0.0, integ_dot)
            e = np.where(self.x_only, 0.0, e)
        # observers (3.5)-(3.6) with the predictor p = e^{-2θ(t - t_k)} (r̂(t_k) - r_j(t_k))
        dY = np.empty_like(Y)
        dc = dY[:, :2 * self.nc].view(np.complex128)
        dc[:, :N] = vel  # (4.4)
        dc[:, N:2 * N] = vd_dot
        if self.shared_gains:
            dc[:, 2 * N:] = obs @ self.A_obs  # (3.5)-(3.6) and ṗ = -2θ p
        else:
            dc[:, 2 * N:2 * N + L] = vh - self.theta2 * p  # (3.5)
            dc[:, 2 * N + L:2 * N + 2 * L] = -self.theta_sq * p  # (3.6)
            dc[:, 2 * N + 2 * L:] = -self.theta2 * p
        if fa is not None:
            dc[:, 2 * N + L:2 * N + 2 * L] += fa @ self.Gt  # the feed-forward ḟ_j,v of (3.6)
        dr = dY[:, 2 * self.nc:]
        dr[:, :N] = omega
        dr[:, N:2 * N] = integ_dot
        dr[:, 2 * N:] = np.abs(v)
        if not self.alive.all():
            dY[~self.alive] = 0.0
        if not full:
            return dY
        phi_hat = np.angle(direction)
        phi_d = np.angle(zd)
        return dY, {"u": u, "u_r": np.zeros_like(u) if u_r is None else u_r, "v": v,
                    "omega": omega, "phi_d": phi_d, "phi_hat": phi_hat, "e_phi": e,
                    "f_r": np.broadcast_to(fr, u.shape), "r0": r0[:, 0]}

    def project(self, Y):
        """``v_d <- v_d min(1, v_max/||v_d||)`` for the runs with ``clamp_desired_velocity``.

        The clamped flow keeps ``||v_d|| <= v_max``; a single step with a very large ``u``
        (the repulsion near ``||r_ij|| = 2r``) could still overshoot, so the bound is enforced
        after every step.
        """
        if not self.any_clamp:
            return Y
        vd = self.parts(Y)[1]
        speed = np.abs(vd)
        over = self.clamp & (speed > self.v_max)
        if over.any():
            vd *= np.where(over, self.v_max / np.where(over, speed, 1.0), 1.0)
        return Y

    def reset(self, t, Y, link_indices):
        """Predictor restarts ``p_l = r̂_l - r_j(t_k)`` (true sampled positions)."""
        Y = Y.copy()
        pos, _, rh, _, p, _, _, _ = self.parts(Y)
        pos_all = np.concatenate([self.r0 + t * self.v0, pos], axis=1)
        p[:, link_indices] = rh[:, link_indices] - pos_all[:, self.send[link_indices]]
        return Y

    def distances(self, t, Y):
        """``||r_a - r_b||`` for every pair of agents, shape (B, P)."""
        pos_all = np.concatenate([self.r0 + t * self.v0, self.parts(Y)[0]], axis=1)
        return np.abs(pos_all[:, self.pair_a] - pos_all[:, self.pair_b])

    def closest(self, t, Y):
        """The smallest distance over the pairs of agents and its pair index, per member."""
        d = self.distances(t, Y)
        k = np.argmin(d, axis=1)
        return d[np.arange(self.B), k], k

    def pair_motion_bounds(self, scenarios):
        """Bounds ``(V, A)`` of ``||ṙ_a - ṙ_b||`` and ``||r̈_a - r̈_b||`` per member and pair,
        shape (B, P) each, from the limits of each scenario (``inf`` where there is none).

        A robot's velocity is ``v e_φ`` with ``|v| <= v_max``, ``|φ̇| = |ω| <= ω_max``; its
        acceleration ``v̇ e_φ + v ω e_φ⊥`` has ``|v ω| <= v_max ω_max`` and ``|v̇|`` bounded by
        ``|u| <= a_max`` (``law="norm"``: ``v = min(||v_d||, v_max)``; ``"x-only"``: ``ω = 0``)
        plus ``||v_d|| ω_max <= v_max ω_max`` for the projection law (``v_d · e_φ``), which
        needs the anti-windup clamp ``||v_d|| <= v_max``; ``||v̇_d|| <= ||u||`` (the clamp
        only removes a radial part).  The leader moves at constant velocity.
        """
        V_robot, A_robot, v_leader = [], [], []
        for sc in scenarios:
            turn = 0.0 if sc.motion == "x-only" else sc.v_max * sc.omega_max
            if sc.speed_law == "projection" and sc.motion != "x-only":
                v_dot = sc.a_max + turn if sc.clamp_desired_velocity else math.inf
            else:
                v_dot = sc.a_max
            V_robot.append(sc.v_max)
            A_robot.append(math.hypot(v_dot, turn))
            v_leader.append(sc.leader_speed)
        V_robot, A_robot, v_leader = (_column(x) for x in (V_robot, A_robot, v_leader))
        with_leader = (self.pair_a == 0)[None, :]
        V = np.where(with_leader, V_robot + v_leader, 2.0 * V_robot)
        A = np.where(with_leader, A_robot, 2.0 * A_robot)
        return V, A

    def update_hold(self, Y, link_indices):
        """Remark 44: at a sample of its own position, follower i stores ``φ_d`` and ``φ̂``."""
        followers = [self.own_of_link[int(k)] for k in link_indices if int(k) in self.own_of_link]
        if not followers:
            return
        _, vd, _, vh, _, _, _, _ = self.parts(Y)
        i = np.array(followers)
        zd = vd[:, i] + self.eps * np.exp(1j * self.hold_d[:, i])
        self.hold_d[:, i] = np.where(np.abs(zd) > 0, np.angle(zd), self.hold_d[:, i])
        vo = vh[:, self.own[i]] + self.eps * np.exp(1j * self.hold_hat[:, i])
        self.hold_hat[:, i] = np.where(np.abs(vo) > 0, np.angle(vo), self.hold_hat[:, i])


def _output_times(duration, dt):
    n = int(math.floor(duration / dt + 1e-9))
    t = np.minimum(np.arange(n + 1) * dt, duration)
    if duration - t[-1] > 1e-9 * dt:
        t = np.r_[t, duration]
    return t


# ---------------------------------------------------------------------- result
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


# ---------------------------------------------------------------------- simulation
def simulate_robots(scenario: RobotScenario, baseline: RobotResult | None = None) -> RobotResult:
    """Simulate the unicycle fleet of ``scenario`` under the scheme of Figure 4.16.

    Parameters
    ----------
    scenario : RobotScenario
    baseline : RobotResult, optional
        A run on the same output grid (typically the same scenario with ``collision =
        "none"``); the result then carries ``path_deviation`` against it.

    Returns
    -------
    RobotResult
        A diverged run (non-finite states, or states beyond 1e8 times the scale of the
        problem) is returned up to the last output instant before the divergence, with
        ``diverged_at`` and the message ``"diverged at t = ..."``; divergence never raises.

    Raises
    ------
    ScenarioError
        If ``scenario`` is not a :class:`RobotScenario`.

    Notes
    -----
    The sampling schedule is :func:`~sim_validate.schedule.random_schedule` over the links
    of the graph (intervals uniform on (τ_m, τ_M), seeded by ``scenario.seed``).  The loop is
    integrated from breakpoint to breakpoint (the union of the sampling instants and the
    output instants): RK4 steps of at most ``max_step`` (``method="rk4"``) or
    ``solve_ivp(method="DOP853", rtol=1e-10)`` (``"dop853"``).  At a sampling instant the
    predictors of the sampled links restart from the true sampled position; at every
    breakpoint the Remark-44 memory of ``φ̂`` is updated.  See :func:`simulate_robot_batch`
    to run several variants of one scenario at once.

    Examples
    --------
    >>> sc = RobotScenario("thesis-sec-4.7", [[0.0, 0.5], [0.0, 1.0]], [0.0, 0.0],
    ...                    leader_position=[1.0, 0.0], motion="x-only",
    ...                    formation=Formation.constant([[0.0, 0.5], [0.0, 1.0]]),
    ...                    duration=2.0)
    >>> res = simulate_robots(sc)
    >>> bool(res.success and res.max_speed <= sc.v_max and res.formation_errors[-1, 0] < 1)
    True
    """
    result = simulate_robot_batch([scenario])[0]
    if baseline is not None:
        result.path_deviation = _cumulative_deviation(result, baseline)
    return result


def simulate_robot_batch(scenarios: Iterable[RobotScenario]) -> list[RobotResult]:
    """Simulate several scenarios that share one sampling schedule, in one vectorised loop.

    The scenarios must have the same graph and the same ``tau_m, tau_M, seed, duration,
    output_dt, method, max_step`` (hence the same sampling instants); everything else may
    differ — typically the collision mode (none / APF / cone), the leader or the formation.
    Each member is integrated exactly as by :func:`simulate_robots` (the rows of the state
    matrix do not interact); the batch only shares numpy's per-call overhead, so B runs cost
    far less than B times one run.  A member that diverges is frozen at its last good state
    and its result ends there; the others go on.

    Parameters
    ----------
    scenarios : sequence of RobotScenario

    Returns
    -------
    list of RobotResult
        One per scenario, in order; ``seconds`` is the batch's wall-clock time divided by B.

    Raises
    ------
    ScenarioError
        No scenario, an element that is not a :class:`RobotScenario`, or scenarios that do not
        share the graph or one of the fields above (the message names it).
    """
    scenarios = list(scenarios)
    if not scenarios:
        raise ScenarioError("no scenario to simulate")
    for sc in scenarios:
        if not isinstance(sc, RobotScenario):
            raise ScenarioError(f"expected a RobotScenario, got {type(sc).__name__}")
    start_clock = time.perf_counter()
    loop = _Loop(scenarios)
    sc0 = scenarios[0]
    schedule, ev_link, breaks, starts, ends, is_output = _robot_events(loop, sc0)
    scale = np.array([max(1.0, float(np.abs(sc.initial_positions).max()),
                          float(np.abs(sc.leader_position).max()), sc.R,
                          sc.v_max * sc.duration) for sc in scenarios])
    limit = _DIVERGENCE_FACTOR * scale
    advance = _advancer(loop, sc0, float(scale.min()))
    Y = loop.initial_state()
    records = []
    diverged_at = [None] * loop.B
    closest_d, closest_k = loop.closest(0.0, Y)
    closest_t = np.zeros(loop.B)
    V_pair, A_pair = loop.pair_motion_bounds(scenarios)
    d_prev = loop.distances(0.0, Y)
    lower = closest_d.copy()
    t_now = 0.0
    for b, tb in enumerate(breaks):
        tb = float(tb)
        if tb > t_now:
            t_prev = t_now
            Y = _freeze_diverged(loop, Y, advance(t_now, tb, Y), limit, tb, diverged_at)
            t_now = tb
            if not loop.alive.any():
                break
            d_all = loop.distances(tb, Y)
            lower = np.where(loop.alive, np.minimum(
                lower, _distance_lower_bound(d_prev, d_all, tb - t_prev, V_pair, A_pair)),
                lower)
            d_prev = d_all
            k = np.argmin(d_all, axis=1)
            d = d_all[np.arange(loop.B), k]
            closer = loop.alive & (d < closest_d)
            if closer.any():
                closest_d = np.where(closer, d, closest_d)
                closest_k = np.where(closer, k, closest_k)
                closest_t = np.where(closer, tb, closest_t)
        if ends[b] > starts[b]:
            Y = loop.reset(tb, Y, ev_link[starts[b]:ends[b]])
            loop.update_hold(Y, ev_link[starts[b]:ends[b]])
        if is_output[b]:
            _, aux = loop.evaluate(tb, Y, full=True)
            records.append((tb, Y.copy(), aux, loop.alive.copy()))
    seconds = (time.perf_counter() - start_clock) / loop.B
    results = []
    for k, sc in enumerate(scenarios):
        result = _collect(sc, loop, k, [rec for rec in records if rec[3][k]], schedule,
                          diverged_at[k])
        result.seconds = seconds
        result.closest_approach = (float(closest_d[k]), loop.pairs[int(closest_k[k])],
                                   float(closest_t[k]))
        result.closest_approach_lower_bound = (float(lower[k]) if np.isfinite(lower[k])
                                               else None)
        results.append(result)
    return results


def _freeze_diverged(loop, Y, Y_new, limit, tb, diverged_at):
    """``Y_new``, where the members that diverged at ``tb`` (a non-finite state or one beyond
    ``limit``) are frozen at their last good state ``Y``, marked dead and their time
    recorded in ``diverged_at``."""
    bad = loop.alive & ~(np.isfinite(Y_new).all(axis=1) & (np.abs(Y_new).max(axis=1) <= limit))
    if bad.any():
        for k in np.flatnonzero(bad):
            diverged_at[k] = tb
        Y_new[bad] = Y[bad]  # frozen at the last good state
        loop.alive &= ~bad
    return Y_new


def _robot_events(loop, sc):
    """The batch's sampling schedule and the instants the integration stops at.

    Returns ``(schedule, ev_link, breaks, starts, ends, is_output)``: the link of each
    sample up to the duration, the sorted union of sampling and output instants, for each of
    those the range ``starts[b]:ends[b]`` of its samples, and whether it is an output instant.
    """
    schedule = random_schedule(loop.links, sc.tau_m, sc.tau_M, sc.duration, sc.seed)
    ev_t, ev_i, ev_j = schedule.events()
    keep = ev_t <= sc.duration
    ev_t = ev_t[keep]
    ev_link = np.array([loop.index[(int(i), int(j))] for i, j in zip(ev_i[keep], ev_j[keep])],
                       dtype=np.int64)
    t_out = _output_times(sc.duration, sc.output_dt)
    breaks = np.unique(np.r_[ev_t, t_out])
    starts = np.searchsorted(ev_t, breaks, side="left")
    ends = np.searchsorted(ev_t, breaks, side="right")
    is_output = np.zeros(breaks.size, dtype=bool)
    is_output[np.searchsorted(breaks, t_out)] = True
    return schedule, ev_link, breaks, starts, ends, is_output


def _advancer(loop, sc, scale):
    """``advance(t0, t1, Y)``: the batch's state integrated over ``[t0, t1]`` (no sample
    inside), with the scenario's method: DOP853 to :data:`_DOP853_TOL` (absolute tolerance
    relative to ``scale``; NaN on failure) or fixed-step RK4 of at most ``max_step``."""
    shape = (loop.B, loop.size)
    if sc.method == "dop853":
        from scipy.integrate import solve_ivp

        atol = _DOP853_TOL * scale

        def flat(t, y):
            return loop.evaluate(t, y.reshape(shape)).ravel()

        def advance(t0, t1, Y):
            with np.errstate(all="ignore"):
                sol = solve_ivp(flat, (t0, t1), Y.ravel(), method="DOP853", rtol=_DOP853_TOL,
                                atol=atol)
            if not sol.success:
                return np.full(shape, np.nan)
            return loop.project(sol.y[:, -1].reshape(shape).copy())
    else:
        def advance(t0, t1, Y):
            with np.errstate(all="ignore"):
                return _rk4(loop.evaluate, t0, t1, Y, sc.max_step, loop.project)
    return advance


def _distance_lower_bound(d0, d1, h, V, A):
    """A lower bound of ``min ||r_a(t) - r_b(t)||`` over ``[t0, t0 + h]`` per member, from the
    end distances ``d0, d1`` (B, P) and the bounds ``V, A`` of the relative speed and
    acceleration (B, P).

    ``g = ||r_ab||²`` has ``|g''| = |2 ||ṙ_ab||² + 2 r_ab · r̈_ab| <= 2 V² + 2 d_max A`` with
    ``d_max = (d0 + d1 + V h) / 2`` the largest distance the speed bound allows on the
    interval; at an interior minimum ``g'(t*) = 0``, so ``min(g(t0), g(t1)) <= g(t*) + G h²/8``
    (Taylor from the nearer end).  Returns ``sqrt(max(0, min(d0², d1²) - G h²/8))`` minimised
    over the pairs, shape (B,); ``nan`` for a member whose bounds are infinite (no bound).
    """
    with np.errstate(invalid="ignore"):
        G = 2.0 * V**2 + (d0 + d1 + V * h) * A
        g = np.minimum(d0, d1) ** 2 - G * h * h / 8.0
        bound = np.sqrt(np.maximum(g, 0.0))
    bound = np.where(np.isfinite(G), bound, np.nan)
    return np.min(bound, axis=1)


def _planar(z):
    """Complex array ``(..., n)`` as real ``(..., n, 2)``."""
    return np.stack([z.real, z.imag], axis=-1)


def _collect(sc, loop, member, records, schedule, diverged_at):
    """The :class:`RobotResult` of batch member ``member`` from the output records."""
    N, L, nc = loop.N, loop.L, loop.nc
    K = len(records)
    t = np.array([rec[0] for rec in records])
    ys = np.array([rec[1][member] for rec in records]).reshape(K, loop.size)
    aux = [rec[2] for rec in records]

    def stack(key, shape, dtype=float):
        return np.array([a[key][member] for a in aux], dtype=dtype).reshape((K,) + shape)

    c = np.ascontiguousarray(ys[:, :2 * nc]).view(np.complex128)
    pos = _planar(c[:, :N])
    r0 = _planar(stack("r0", (), complex))
    positions = np.concatenate([r0[:, None, :], pos], axis=1)
    real = ys[:, 2 * nc:]
    headings = np.empty((K, N + 1))
    headings[:, 0] = wrap_angle(sc.leader_heading)
    headings[:, 1:] = wrap_angle(real[:, :N])
    speeds = np.empty((K, N + 1))
    speeds[:, 0] = sc.leader_speed
    speeds[:, 1:] = stack("v", (N,))
    turn_rates = np.zeros((K, N + 1))
    turn_rates[:, 1:] = stack("omega", (N,))
    f_r = _planar(stack("f_r", (N,), complex))
    errors = np.linalg.norm(pos - f_r - r0[:, None, :], axis=2)
    distances, pairs = pairwise_distances(positions.reshape(K, N + 1, 2))
    if diverged_at is not None:
        message = f"diverged at t = {diverged_at:.6g} s"
    else:
        message = f"completed {sc.duration:g} s"
    return RobotResult(
        t=t, positions=positions, headings=headings, speeds=speeds, turn_rates=turn_rates,
        accelerations=_planar(stack("u", (N,), complex)),
        repulsion=_planar(stack("u_r", (N,), complex)),
        desired_velocities=_planar(c[:, N:2 * N]),
        desired_headings=wrap_angle(stack("phi_d", (N,))),
        heading_estimates=wrap_angle(stack("phi_hat", (N,))),
        heading_errors=stack("e_phi", (N,)), links=list(loop.links),
        r_hat=_planar(c[:, 2 * N:2 * N + L]), v_hat=_planar(c[:, 2 * N + L:2 * N + 2 * L]),
        formation_offsets=f_r, formation_errors=errors, distances=distances, pairs=pairs,
        path_lengths=real[:, 2 * N:].copy(), diverged_at=diverged_at, message=message,
        schedule=schedule, scenario=sc)


# ---------------------------------------------------------------------- path deviation
def _common_grid(result, baseline):
    K = min(result.t.size, baseline.t.size)
    if K == 0 or not np.allclose(result.t[:K], baseline.t[:K], rtol=0, atol=1e-9):
        raise InputError("the run and its baseline must share the output instants")
    return K


def _cumulative_deviation(result, baseline):
    K = _common_grid(result, baseline)
    gap = np.linalg.norm(result.positions[:K, 1:] - baseline.positions[:K, 1:], axis=2)
    dt = np.diff(result.t[:K])[:, None]
    out = np.zeros((result.t.size, result.N))
    out[1:K] = np.cumsum(0.5 * (gap[1:] + gap[:-1]) * dt, axis=0)
    out[K:] = np.nan
    return out


def path_deviation(result: RobotResult, baseline: RobotResult) -> np.ndarray:
    """The deviation caused by the repulsion: ``D_i = ∫_0^T ||r_i(t) - r_i^base(t)|| dt``.

    ``baseline`` is the same scenario without repulsion (same seed, hence the same sampling
    instants, same output grid); the integral is the trapezoidal rule on the output instants
    (with the default ``output_dt = 0.1`` s its error is far below the deviations measured).
    The total deviation of the fleet is ``D_i.sum()``.

    Parameters
    ----------
    result, baseline : RobotResult

    Returns
    -------
    ndarray, shape (N,)
        ``D_i`` in m·s for followers 1..N.

    Raises
    ------
    InputError
        When the two runs do not share their output instants (a ``ValueError``).
    """
    K = _common_grid(result, baseline)
    return _cumulative_deviation(result, baseline)[K - 1]


def extra_path_length(result: RobotResult, baseline: RobotResult) -> np.ndarray:
    """``L_i - L_i^base``: the extra distance travelled by each follower (m), shape (N,)."""
    K = _common_grid(result, baseline)
    return result.path_lengths[K - 1] - baseline.path_lengths[K - 1]


def compare_collision_modes(scenario: RobotScenario,
                            modes: tuple[str, ...] = ("apf", "cone")) -> dict:
    """Run ``scenario`` without repulsion and with each of ``modes``; measure the deviation.

    The runs share the sampling schedule (same seed) and are simulated as one batch
    (:func:`simulate_robot_batch`).

    Returns
    -------
    dict
        ``{"none": RobotResult, mode: RobotResult, ...}``; each repulsion run carries
        ``path_deviation`` against the ``"none"`` run (see :func:`path_deviation`).
    """
    modes = [_choice(mode, COLLISION_MODES, "collision mode") for mode in modes]
    names = ["none", *dict.fromkeys(m for m in modes if m != "none")]
    results = simulate_robot_batch([scenario.replace(collision=m) for m in names])
    runs = dict(zip(names, results))
    for mode in names[1:]:
        runs[mode].path_deviation = _cumulative_deviation(runs[mode], runs["none"])
    return runs
