"""Unicycle kinematics (4.4), the desired heading and speed (4.5)-(4.6) and the velocity
cone (4.7)-(4.9) of Chapter 4."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from synth.exceptions import InputError

from .settings import SPEED_EPS, SPEED_LAWS, V_MAX

__all__ = ["unicycle_rhs", "unicycle_arc", "integrate_unicycle", "wrap_angle", "desired_heading",
           "desired_speed", "cone_angles", "collision_predicted"]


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
    diff, rel_v = _relative(r_i, r_j, v_i, v_j)
    return _cone_gate(diff, rel_v, r)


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
