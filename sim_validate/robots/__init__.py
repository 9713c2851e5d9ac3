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


from .kinematics import (
    collision_predicted,
    cone_angles,
    desired_heading,
    desired_speed,
    integrate_unicycle,
    unicycle_arc,
    unicycle_rhs,
    wrap_angle,
)
from .result import RobotResult
from .scenario import RobotScenario
from .settings import (
    COLLISION_MODES,
    HEADING_ESTIMATES,
    METHODS,
    MOTIONS,
    OBSERVER_INITS,
    OMEGA_MAX,
    PID_GAINS,
    SPEED_EPS,
    SPEED_LAWS,
    V_MAX,
)
from .simulation import (
    compare_collision_modes,
    extra_path_length,
    path_deviation,
    simulate_robot_batch,
    simulate_robots,
)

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
