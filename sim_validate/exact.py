"""Exact event-driven propagation of the closed loop (2.17)–(2.19) / (3.5)–(3.7).

Why it is exact
---------------
Between two sampling events the closed loop is linear with exponential inputs, and better: it
is *triangular*.  In the formation coordinates of :mod:`sim_validate.model` a link's observer
``(r̂', v̂', p)`` obeys ``ṗ = -2θ p``, ``v̂̇' = -θ² p``, ``r̂̇' = v̂' - 2θ p`` — it sees the rest of
the loop only when it is sampled — and follower ``i`` obeys ``ṙ' = v'``,
``v̇' = -c̄ (λ² R + 2 λ V)``, where ``(R, V, P) = Σ_l w_l (r̂'_l, v̂'_l, p_l)`` over ``i``'s links
evolves like a single observer.  With ``z = -2θ s`` and the exponential-integrator functions
``φ_k(z) = Σ_n z^n/(n+k)!`` (``I_k(s) = s^k φ_k(z) = ∫_0^s (s-σ)^{k-1}/(k-1)! e^{-2θσ} dσ``)
the exact flow over a step ``s`` is

.. math::

    P(s) &= e^{z} P_0,\\quad V(s) = V_0 - θ^2 I_1 P_0,\\quad
    R(s) = R_0 + s V_0 - (2θ I_1 + θ^2 I_2) P_0,\\\\
    v(s) &= v_0 - c̄λ^2 [R_0 s + V_0 s^2/2 - (2θ I_2 + θ^2 I_3) P_0]
           - 2c̄λ [V_0 s - θ^2 I_2 P_0],\\\\
    r(s) &= r_0 + v_0 s - c̄λ^2 [R_0 s^2/2 + V_0 s^3/6 - (2θ I_3 + θ^2 I_4) P_0]
           - 2c̄λ [V_0 s^2/2 - θ^2 I_3 P_0].

The double-integrator and observer blocks are defective (Jordan blocks), so no eigenvector
decomposition is used: the ``φ_k`` are evaluated by a Taylor series (``|z| < 1/2``, upward
recurrence ``φ_k = 1/k! + z φ_{k+1}``, which is stable there) or from ``expm1`` with the
downward recurrence ``φ_{k+1} = (φ_k - 1/k!)/z`` (``|z| >= 1/2``).  They are accurate
to a few ulps for every θ s, including the tiny θ that Theorem 24 certifies.

A sample of link ``(i, j)`` touches one predictor only: ``p ← r̂'_ij - r'_j`` and, through the
aggregate, ``P_i += w_l Δp`` — a rank-one update of the state.  Each event therefore costs the
propagation of the receiver and of the sampled link to the event time (two closed-form updates)
and one evaluation of the sender's position ``r'_j(t)`` by the same closed form (the sender does
not jump, so its state is not committed); agents that are not involved are left alone and brought
up to date lazily.  States at the output instants are reconstructed afterwards, vectorised, from
the logged post-event states by the same closed form.  The spatial components are independent
(everything is ``⊗ I_m``) and are propagated one after the other.

No drift: the aggregates are re-summed from the link states
-----------------------------------------------------------
What is propagated is, per follower, ``[r', v']`` and its aggregate ``(R, V, P)`` and, per link,
``[r̂', v̂', p]``.  The aggregate is carried from event to event (its own closed-form flow, plus
``w_l Δp`` at each sample of a link), and every :data:`_RESUM_ROUNDS` rounds of a follower's
links it is re-summed, ``(R, V, P) ← Σ_l w_l (r̂'_l, v̂'_l, p_l)``, from the link states brought
to the event time.  Carried alone, the aggregate accumulates the rounding of every event in the
difference ``(R, V) - Σ_l w_l (r̂'_l, v̂'_l)``, which no sample corrects: it obeys the observer
flow without reset, so it never decays, and it acts on the followers as a constant input.  On
the default example (Figure 2.3, gains (13, 1.2, 1), sampling in (0.01, 0.1) s, leader at rest)
the tracking error ``Σ ||e_i||`` then stopped decaying at about 1e-13 of its initial value (45 s)
and grew linearly afterwards (3e-13 at 200 s, 9e-13 at 600 s).  Re-summed, the difference only
holds the rounding of the last few rounds, relative to the size of the state then, so a
converging run keeps its decay rate down to the floating-point floor of its *own* magnitude:
the same example decays to about 1e-160 of its initial error in 600 s, and its states stay
within 2e-14 (relative) of an 80-bit extended-precision propagation (120 s compared; carried,
the difference grew to 3e-12 absolute, i.e. 1e17 times the state).  In these formation
coordinates that floor is a few ulps of the largest of ``|r'|``, ``|v'|``: a leader at rest at
the origin leaves no floor but underflow; a leader far from the origin, or moving, floors the
tracking error at a few ulps of ``|x_0|``, which the output ``x_i - x_0`` (formed from the
absolute states) could not resolve anyway.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from .model import LoopModel

__all__ = ["phi_functions", "phi_functions_array", "flow_coefficients", "ExactLog", "run_exact",
           "DIVERGENCE_FACTOR"]

#: A state whose magnitude exceeds this multiple of the initial scale is declared diverged.
DIVERGENCE_FACTOR = 1e10

#: Samples per active link between two re-summations of a follower's aggregate ``(R, V, P)``
#: from its links' states (the follower's period in events is this times its number of active
#: links).  Often enough that the aggregate carries only the rounding of a stretch short against
#: the decay time: 16 rounds of the default example's mean sampling interval (0.055 s) last
#: 0.9 s, against 1/α ≈ 1.6 s, and its states then agree with an 80-bit extended-precision
#: propagation to 2e-14 (relative) over 120 s, as with a re-summation at every event (64
#: rounds: 6e-13, 256 rounds: 2e-9).  Rarely enough that bringing the other links to the event
#: time costs 1 to 3 % of a run (measured on the default example and on random graphs).
_RESUM_ROUNDS = 16


def _phi_series(z):
    """``(e^z, φ_1, φ_2, φ_3, φ_4)`` by the Taylor series, for ``|z| < 1/2`` (float or array).

    φ_4 is the Taylor polynomial of degree 11 (remainder below ``2^-12 / 16! < 2e-17``, i.e.
    under an ulp of ``φ_4 >= 1/30``), evaluated by Horner's rule, and
    ``φ_k = 1/k! + z φ_{k+1}`` is recurred upward, which is stable for ``|z| < 1/2``.
    """
    # Horner's rule on the coefficients 1/15!, 1/14!, ..., 1/4! of φ_4 (literals: this runs once
    # per sampling event in run_exact; test_exact checks them against 1/k!)
    p4 = (((((((((((7.647163731819816e-13
        ) * z + 1.1470745597729725e-11
        ) * z + 1.6059043836821613e-10
        ) * z + 2.08767569878681e-09
        ) * z + 2.505210838544172e-08
        ) * z + 2.755731922398589e-07
        ) * z + 2.7557319223985893e-06
        ) * z + 2.48015873015873e-05
        ) * z + 0.0001984126984126984
        ) * z + 0.001388888888888889
        ) * z + 0.008333333333333333
        ) * z + 0.041666666666666664
    p3 = 0.16666666666666666 + z * p4  # 1/3!
    p2 = 0.5 + z * p3
    p1 = 1.0 + z * p2
    return 1.0 + z * p1, p1, p2, p3, p4


def _phi_recurrence(z, em1, ez):
    """``(e^z, φ_1, φ_2, φ_3, φ_4)`` from ``em1 = expm1(z)`` and ``ez = e^z``, for
    ``|z| >= 1/2`` (float or array): ``φ_1 = expm1(z)/z``, ``φ_{k+1} = (φ_k - 1/k!)/z``.

    The cancellation in the downward recurrence costs at most ~50 ulps in φ_4, which enters the
    flow multiplied by ``θ² s⁴``.
    """
    p1 = em1 / z
    p2 = (p1 - 1.0) / z
    p3 = (p2 - 0.5) / z
    p4 = (p3 - 0.16666666666666666) / z  # 1/3!
    return ez, p1, p2, p3, p4


def phi_functions_array(z: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    """``(e^z, φ_1(z), φ_2(z), φ_3(z), φ_4(z))``, ``φ_k(z) = Σ_n z^n/(n+k)!``, for ``z <= 0``.

    The exponential-integrator functions of the exact flow, ``I_k(s) = s^k φ_k(-2θs)`` in the
    closed form of the module notes, elementwise over an array: the Taylor series for
    ``|z| < 1/2`` (:func:`_phi_series`), the downward recurrence from ``expm1`` otherwise
    (:func:`_phi_recurrence`).  Accurate to a few ulps in ``e^z``, φ_1, φ_2 and to ~50 ulps in
    φ_4 near ``|z| = 1/2``.

    Parameters
    ----------
    z : array_like
        Arguments ``z = -2θs <= 0``.

    Returns
    -------
    tuple of five ndarray
        ``e^z, φ_1, φ_2, φ_3, φ_4``, each of the shape of ``z``.

    See Also
    --------
    phi_functions : the same at one ``z``, as Python floats (the per-event path of
        :func:`run_exact`).

    Examples
    --------
    >>> z = np.array([-1e-3, -2.0])
    >>> q, p1, p2, p3, p4 = phi_functions_array(z)
    >>> bool(np.allclose(q, np.exp(z)) and np.allclose(p1, np.expm1(z) / z))
    True
    """
    z = np.asarray(z, dtype=float)
    small = z > -0.5
    series = _phi_series(np.where(small, z, 0.0))
    zl = np.where(small, -0.5, z)
    recurrence = _phi_recurrence(zl, np.expm1(zl), np.exp(zl))
    return tuple(np.where(small, a, b) for a, b in zip(series, recurrence))


def phi_functions(z: float) -> tuple[float, float, float, float, float]:
    """:func:`phi_functions_array` at one real ``z <= 0``, in Python floats (``math`` functions).

    The same two formulas, without NumPy's per-call overhead: :func:`run_exact` calls it about
    once per sampling event.

    Examples
    --------
    >>> phi_functions(0.0) == (1.0, 1.0, 0.5, 1 / 6, 1 / 24)
    True
    >>> bool(np.allclose(phi_functions(-2.0), [a[0] for a in phi_functions_array([-2.0])]))
    True
    """
    if z > -0.5:
        return _phi_series(z)
    return _phi_recurrence(z, math.expm1(z), math.exp(z))


def _observer_terms(s, phi, theta):
    """``(c_rv, c_rp, c_vp, q)`` of the observer flow from ``phi = (e^z, φ_1, ..., φ_4)``:
    ``r̂'(s) = r̂' + c_rv v̂' + c_rp p``, ``v̂'(s) = v̂' + c_vp p``, ``p(s) = q p``."""
    q, p1, p2 = phi[0], phi[1], phi[2]
    I1, I2 = s * p1, s * s * p2
    th2 = theta * theta
    return s, -(2 * theta * I1 + th2 * I2), -th2 * I1, q  # P, V, R rows of the module notes


def _flow_terms(s, phi, theta, a_gain, b_gain):
    """The exact flow over a step ``s`` (float or array) from ``phi`` at ``z = -2θs``.

    Returns ``(rows, link)``: ``rows`` are the two rows of the (2, 5) map of a follower's
    ``[r', v', R, V, P]`` to ``[r'(s), v'(s)]`` (the closed form of the module notes with
    ``I_k = s^k φ_k``, ``a_gain = c̄λ²``, ``b_gain = 2c̄λ``); ``link`` is the
    ``(c_rv, c_rp, c_vp, q)`` of :func:`_observer_terms` (which also carries the aggregate
    ``(R, V, P)``).
    """
    q, p1, p2, p3, p4 = phi
    ss = s * s
    sss = ss * s
    I2, I3, I4 = ss * p2, sss * p3, sss * s * p4
    th2 = theta * theta
    rows = ((1.0, s, -a_gain * ss / 2, -a_gain * sss / 6 - b_gain * ss / 2,
             a_gain * (2 * theta * I3 + th2 * I4) + b_gain * th2 * I3),   # r'(s)
            (0.0, 1.0, -a_gain * s, -a_gain * ss / 2 - b_gain * s,
             a_gain * (2 * theta * I2 + th2 * I3) + b_gain * th2 * I2))   # v'(s)
    return rows, _observer_terms(s, phi, theta)


def flow_coefficients(s: float | ArrayLike, theta: float, a_gain: float,
                      b_gain: float) -> tuple[NDArray[np.float64], tuple[Any, Any, Any, Any]]:
    """The exact flow of the module notes over a step ``s``, as coefficients.

    .. math::

        \\begin{bmatrix} r'(s) \\\\ v'(s) \\end{bmatrix} = C(s)
        \\begin{bmatrix} r' & v' & R & V & P \\end{bmatrix}^T, \\qquad
        C(s) = \\begin{bmatrix}
        1 & s & -a s^2/2 & -a s^3/6 - b s^2/2 & a (2θ I_3 + θ^2 I_4) + b θ^2 I_3 \\\\
        0 & 1 & -a s & -a s^2/2 - b s & a (2θ I_2 + θ^2 I_3) + b θ^2 I_2
        \\end{bmatrix}

    with ``a = c̄λ²``, ``b = 2c̄λ`` and ``I_k = s^k φ_k(-2θs)``; an observer (or an aggregate)
    ``[r̂', v̂', p]`` goes to ``[r̂' + c_rv v̂' + c_rp p, v̂' + c_vp p, q p]`` with
    ``c_rv = s``, ``c_rp = -(2θ I_1 + θ² I_2)``, ``c_vp = -θ² I_1``, ``q = e^{-2θs}``.
    The one closed form of the exact flow: :func:`run_exact`'s outputs, the fast repulsive
    loop of :mod:`sim_validate.collision` and the tests use it.

    Parameters
    ----------
    s : float or array_like, shape (K,)
        Step(s), ``s >= 0``.  A scalar is evaluated with :func:`phi_functions` (Python
        floats), an array with :func:`phi_functions_array`.
    theta, a_gain, b_gain : float
        ``θ``, ``c̄λ²`` and ``2c̄λ``.

    Returns
    -------
    C : ndarray, shape (2, 5) or (K, 2, 5)
    link : tuple of four floats or ndarray, shape (K,)
        ``(c_rv, c_rp, c_vp, q)``.

    References
    ----------
    Ajwad (2020), the loop (2.17)–(2.19) / (3.5)–(3.7) between two sampling events.

    Examples
    --------
    >>> C, (c_rv, c_rp, c_vp, q) = flow_coefficients(0.1, 10.0, 0.36, 1.2)
    >>> Cs, link = flow_coefficients(np.array([0.1, 0.0]), 10.0, 0.36, 1.2)
    >>> bool(np.allclose(Cs[0], C) and np.allclose(Cs[1], [[1, 0, 0, 0, 0], [0, 1, 0, 0, 0]]))
    True
    >>> bool(np.isclose(q, np.exp(-2.0)) and np.isclose(link[3][0], q))
    True
    """
    if isinstance(s, float) or np.ndim(s) == 0:
        s = float(s)  # type: ignore[arg-type]  # a 0-d array or a NumPy scalar
        rows, link = _flow_terms(s, phi_functions(-2.0 * theta * s), theta, a_gain, b_gain)
        return np.array(rows), link
    s = np.asarray(s, dtype=float)
    rows, link = _flow_terms(s, phi_functions_array(-2.0 * theta * s), theta, a_gain, b_gain)
    C = np.stack([np.stack(np.broadcast_arrays(*row), -1) for row in rows], axis=1)
    return C, link


class ExactLog:
    """Post-event states logged by :func:`run_exact` for one spatial component.

    Attributes
    ----------
    agent_t, agent_state : list of ndarray
        Per follower: times (non-decreasing) and states ``[r', v', R, V, P]`` (shape (K, 5)).
    link_t, link_state : list of ndarray
        Per link: reset times and states ``[r̂', v̂', p]`` right after each reset.
    diverged_at : float or None
    """

    def __init__(self, agent_t: list[NDArray[np.float64]],
                 agent_state: list[NDArray[np.float64]], link_t: list[NDArray[np.float64]],
                 link_state: list[NDArray[np.float64]], diverged_at: float | None) -> None:
        self.agent_t = agent_t
        self.agent_state = agent_state
        self.link_t = link_t
        self.link_state = link_state
        self.diverged_at = diverged_at


def _agent_flow(state, s, theta, lam, cbar):
    """Vectorised exact flow of follower states ``[r, v, R, V, P]`` (shape (K, 5)) over ``s``
    (:func:`flow_coefficients`)."""
    r, v, R, V, P = state.T
    phi = phi_functions_array(-2.0 * theta * s)
    rows, (c_rv, c_rp, c_vp, q) = _flow_terms(s, phi, theta, cbar * lam * lam, 2.0 * cbar * lam)
    (_, c_r_v, c_r_R, c_r_V, c_r_P), (_, _, c_v_R, c_v_V, c_v_P) = rows
    return np.stack([r + c_r_v * v + c_r_R * R + c_r_V * V + c_r_P * P,
                     v + c_v_R * R + c_v_V * V + c_v_P * P,
                     R + c_rv * V + c_rp * P, V + c_vp * P, q * P], axis=1)


def _link_flow(state, s, theta):
    """Vectorised exact flow of link states ``[r̂, v̂, p]`` (shape (K, 3)) over ``s``
    (:func:`flow_coefficients`)."""
    rh, vh, p = state.T
    c_rv, c_rp, c_vp, q = _observer_terms(s, phi_functions_array(-2.0 * theta * s), theta)
    return np.stack([rh + c_rv * vh + c_rp * p, vh + c_vp * p, q * p], axis=1)


def reconstruct(times, log_t, log_state, flow):
    """States at ``times`` from a log of exact states (the last logged state at or before)."""
    idx = np.searchsorted(log_t, times, side="right") - 1
    idx = np.clip(idx, 0, None)
    s = times - log_t[idx]
    return flow(log_state[idx], s)


# ======================================================= run_exact: the per-event propagation
class _Component:
    """The state :func:`run_exact` propagates for one spatial component, in Python lists (the
    per-event updates are scalar): per follower ``i`` its time ``at``, ``[r', v']`` (``ar``,
    ``av``) and aggregate ``(R, V, P)`` (``aR``, ``aV``, ``aP``); per link ``k`` its time
    ``lt`` and observer ``[r̂', v̂', p]`` (``lr``, ``lv``, ``lp``); the logs; and per follower
    the ``(link, weight)`` of its links active in the current topology and the countdown of
    samples to the next re-summation of its aggregate."""

    def __init__(self, model, agent0, link0):
        N, L = model.N, model.n_links
        self.recv = [int(i) - 1 for i in model.receivers]
        self.send = [int(j) for j in model.senders]
        self.ar = [float(x) for x in agent0[:, 0]]
        self.av = [float(x) for x in agent0[:, 1]]
        self.at = [0.0] * N
        self.aR, self.aV, self.aP = [0.0] * N, [0.0] * N, [0.0] * N
        self.lr = [float(x) for x in link0[:, 0]]
        self.lv = [float(x) for x in link0[:, 1]]
        self.lp = [0.0] * L
        self.lt = [0.0] * L
        self.agent_log = [[] for _ in range(N)]
        self.link_log = [[] for _ in range(L)]
        for k in range(L):
            self.link_log[k].extend((0.0, self.lr[k], self.lv[k], 0.0))
        self.link_of_agent = [[] for _ in range(N)]
        for k in range(L):
            self.link_of_agent[self.recv[k]].append(k)
        self.active_links = [[] for _ in range(N)]
        self.resum_period = [0] * N
        self.until_resum = [0] * N

    def log_agent(self, i):
        self.agent_log[i].extend((self.at[i], self.ar[i], self.av[i], self.aR[i], self.aV[i],
                                  self.aP[i]))

    def result(self, diverged_at):
        agent_rows = [np.array(log, dtype=float).reshape(-1, 6) for log in self.agent_log]
        link_rows = [np.array(log, dtype=float).reshape(-1, 4) for log in self.link_log]
        return ExactLog([rows[:, 0].copy() for rows in agent_rows],
                        [rows[:, 1:].copy() for rows in agent_rows],
                        [rows[:, 0].copy() for rows in link_rows],
                        [rows[:, 1:].copy() for rows in link_rows], diverged_at)


def _closed_form_steps(st, theta, lam, cbar):
    """``(advance_agent, sender_position, advance_link)``: the exact flow of the module notes
    applied in place to the lists of ``st`` (a :class:`_Component`).

    A deliberate second implementation of :func:`flow_coefficients` and of the φ_k of
    :func:`_phi_series` / :func:`_phi_recurrence`: each step runs about once per sampling
    event, and a function call there costs 7-9 % of a whole run (measured on the default
    example and on a random N = 100 graph); evaluating every step beforehand with
    :func:`phi_functions_array` was 1.5 to 2 times slower, and so was, by about 20 %, computing
    the steps of a whole topology segment from the event structure first and all their
    coefficients in one vectorised call (bit-identical, but the conversion to Python floats
    costs more than the φ_k it saves).  tests/sim_validate/test_exact.py
    ties the inlined coefficients to _phi_series literal by literal, and the test suite the
    states to :func:`flow_coefficients` (through the outputs).
    """
    ar, av, at, aR, aV, aP = st.ar, st.av, st.at, st.aR, st.aV, st.aP
    lr, lv, lp, lt = st.lr, st.lv, st.lp, st.lt
    a_gain, b_gain = cbar * lam * lam, 2.0 * cbar * lam
    two_theta, th2 = 2.0 * theta, theta * theta
    expm1, exp = math.expm1, math.exp
    c3 = 1.0 / 6.0

    def advance_agent(i, t):
        s = t - at[i]
        if s <= 0.0:
            return
        z = -two_theta * s
        if z > -0.5:
            p4 = (((((((((((7.647163731819816e-13
                ) * z + 1.1470745597729725e-11
                ) * z + 1.6059043836821613e-10
                ) * z + 2.08767569878681e-09
                ) * z + 2.505210838544172e-08
                ) * z + 2.755731922398589e-07
                ) * z + 2.7557319223985893e-06
                ) * z + 2.48015873015873e-05
                ) * z + 0.0001984126984126984
                ) * z + 0.001388888888888889
                ) * z + 0.008333333333333333
                ) * z + 0.041666666666666664
            p3 = c3 + z * p4
            p2 = 0.5 + z * p3
            p1 = 1.0 + z * p2
            q = 1.0 + z * p1
        else:
            p1 = expm1(z) / z
            p2 = (p1 - 1.0) / z
            p3 = (p2 - 0.5) / z
            p4 = (p3 - c3) / z
            q = exp(z)
        ss = s * s
        sss = ss * s
        I1, I2, I3, I4 = s * p1, ss * p2, sss * p3, sss * s * p4
        R, V, P = aR[i], aV[i], aP[i]
        vi = av[i]
        av[i] = vi - a_gain * (R * s + V * ss * 0.5 - (two_theta * I2 + th2 * I3) * P) \
            - b_gain * (V * s - th2 * I2 * P)
        ar[i] += vi * s - a_gain * (R * ss * 0.5 + V * sss * c3
                                    - (two_theta * I3 + th2 * I4) * P) \
            - b_gain * (V * ss * 0.5 - th2 * I3 * P)
        aR[i] = R + s * V - (two_theta * I1 + th2 * I2) * P
        aV[i] = V - th2 * I1 * P
        aP[i] = q * P
        at[i] = t

    def sender_position(j, t):
        """Position ``r'_j(t)`` of follower ``j`` by the closed form, its state left at ``at[j]``
        (a sender does not jump: there is nothing to commit)."""
        s = t - at[j]
        if s <= 0.0:
            return ar[j]
        z = -two_theta * s
        if z > -0.5:
            p4 = (((((((((((7.647163731819816e-13
                ) * z + 1.1470745597729725e-11
                ) * z + 1.6059043836821613e-10
                ) * z + 2.08767569878681e-09
                ) * z + 2.505210838544172e-08
                ) * z + 2.755731922398589e-07
                ) * z + 2.7557319223985893e-06
                ) * z + 2.48015873015873e-05
                ) * z + 0.0001984126984126984
                ) * z + 0.001388888888888889
                ) * z + 0.008333333333333333
                ) * z + 0.041666666666666664
            p3 = c3 + z * p4
        else:
            p1 = expm1(z) / z
            p2 = (p1 - 1.0) / z
            p3 = (p2 - 0.5) / z
            p4 = (p3 - c3) / z
        ss = s * s
        sss = ss * s
        I3, I4 = sss * p3, sss * s * p4
        R, V, P = aR[j], aV[j], aP[j]
        return ar[j] + av[j] * s - a_gain * (R * ss * 0.5 + V * sss * c3
                                             - (two_theta * I3 + th2 * I4) * P) \
            - b_gain * (V * ss * 0.5 - th2 * I3 * P)

    def advance_link(k, t):
        s = t - lt[k]
        if s <= 0.0:
            return
        z = -two_theta * s
        if z > -0.5:
            p4 = (((((((((((7.647163731819816e-13
                ) * z + 1.1470745597729725e-11
                ) * z + 1.6059043836821613e-10
                ) * z + 2.08767569878681e-09
                ) * z + 2.505210838544172e-08
                ) * z + 2.755731922398589e-07
                ) * z + 2.7557319223985893e-06
                ) * z + 2.48015873015873e-05
                ) * z + 0.0001984126984126984
                ) * z + 0.001388888888888889
                ) * z + 0.008333333333333333
                ) * z + 0.041666666666666664
            p2 = 0.5 + z * (c3 + z * p4)
            p1 = 1.0 + z * p2
            q = 1.0 + z * p1
        else:
            p1 = expm1(z) / z
            p2 = (p1 - 1.0) / z
            q = exp(z)
        I1 = s * p1
        p = lp[k]
        lr[k] += s * lv[k] - (two_theta * I1 + th2 * s * s * p2) * p
        lv[k] -= th2 * I1 * p
        lp[k] = q * p
        lt[k] = t

    return advance_agent, sender_position, advance_link


def _resum_aggregate(st, advance_link, i, t):
    """``(R, V, P)`` of follower ``i`` afresh from its active links, brought to ``t``."""
    lr, lv, lp = st.lr, st.lv, st.lp
    R = V = P = 0.0
    for k, wk in st.active_links[i]:
        advance_link(k, t)
        R += wk * lr[k]
        V += wk * lv[k]
        P += wk * lp[k]
    st.aR[i], st.aV[i], st.aP[i] = R, V, P


def _switch_topology(st, steps, model, t, active, previous, leader_switch, seg_index):
    """Bring every agent and link to the switching instant ``t`` and start the links that
    become active from the sender's own estimate (Assumption 27 needs ``x̂_jj(t_l)``); a
    leader link starts from the leader's ``leader_switch[seg_index]``."""
    advance_agent, _, advance_link = steps
    lr, lv, lp = st.lr, st.lv, st.lp
    for i in range(len(st.ar)):
        advance_agent(i, t)
    for k in range(len(lr)):
        advance_link(k, t)
    for k in range(len(lr)):
        if active[k] and not previous[k]:
            j = st.send[k]
            if j == 0:
                # the leader sends its own state (f_0 = 0: primed = true state)
                lr[k], lv[k] = leader_switch[seg_index]
            else:
                self_link = model.index[(j, j)]
                lr[k], lv[k] = lr[self_link], lv[self_link]
            lp[k] = 0.0
            st.link_log[k].extend((t, lr[k], lv[k], lp[k]))


def _start_segment(st, advance_link, w, active, t):
    """The aggregates of every follower with this topology's weights ``w``, from the link
    states at the segment start ``t``, and the re-summation countdowns."""
    for i in range(len(st.ar)):
        st.active_links[i] = [(k, w[k]) for k in st.link_of_agent[i] if active[k]]
        st.resum_period[i] = st.until_resum[i] = _RESUM_ROUNDS * len(st.active_links[i])
        _resum_aggregate(st, advance_link, i, t)
        st.log_agent(i)


def _segment_events(st, steps, w, times, elinks, lead, first, end, limit):
    """Process the events ``first..end-1`` of one topology segment (the hot loop of
    :func:`run_exact`); returns the time of divergence, or None."""
    advance_agent, sender_position, advance_link = steps
    recv, send = st.recv, st.send
    ar, av, at, aR, aV, aP = st.ar, st.av, st.at, st.aR, st.aV, st.aP
    lr, lv, lp = st.lr, st.lv, st.lp
    until_resum, resum_period = st.until_resum, st.resum_period
    agent_log, link_log = st.agent_log, st.link_log
    for e in range(first, end):
        t = times[e]
        k = elinks[e]
        i = recv[k]
        j = send[k]
        advance_agent(i, t)
        advance_link(k, t)
        if j == 0:
            rj = lead[e]
        elif j - 1 == i:
            rj = ar[i]
        else:
            rj = sender_position(j - 1, t)
        p_new = lr[k] - rj
        aP[i] += w[k] * (p_new - lp[k])
        lp[k] = p_new
        until_resum[i] -= 1
        if not until_resum[i]:
            until_resum[i] = resum_period[i]
            _resum_aggregate(st, advance_link, i, t)
        agent_log[i].extend((at[i], ar[i], av[i], aR[i], aV[i], aP[i]))
        link_log[k].extend((t, lr[k], lv[k], p_new))
        if not (abs(ar[i]) < limit and abs(av[i]) < limit):
            return t
    return None


def run_exact(model: LoopModel, events_t: NDArray[np.float64], events_link: NDArray[np.int64],
              segments: Sequence[tuple[float, int, int, int]], leader_r: NDArray[np.float64],
              agent0: NDArray[np.float64], link0: NDArray[np.float64], limit: float,
              leader_switch: Sequence[tuple[float, float]] | None = None) -> ExactLog:
    """Propagate one spatial component exactly through all sampling events.

    What is propagated: per follower ``[r', v']`` and its aggregate ``(R, V, P)``, per link the
    observer ``[r̂', v̂', p]``, each at its own time and brought to an event's time when the
    event involves it.  The aggregate of a follower is re-summed from its links' states every
    :data:`_RESUM_ROUNDS` rounds of its samples, so that it carries no rounding from earlier
    than that (see "No drift" in the module notes).

    Parameters
    ----------
    model : LoopModel
    events_t, events_link : ndarray
        Sampling events sorted by time (link indices into ``model.links``).
    segments : list of (t_start, mode, first_event, end_event)
        Topology segments; ``t_start = 0`` for the first.  Events ``first..end-1`` fall in it.
    leader_r : ndarray, shape (E,)
        The leader's position (this component) at every event time (used for leader links).
    agent0 : ndarray, shape (N, 2)
        Initial ``[r', v']`` of the followers (formation coordinates).
    link0 : ndarray, shape (L, 2)
        Initial ``[r̂', v̂']`` of every link.
    limit : float
        Divergence threshold on ``|r'|``, ``|v'|``.
    leader_switch : list of (float, float), optional
        The leader's ``(r, v)`` (this component) at each segment start (switching only).

    Returns
    -------
    ExactLog
    """
    g = model.gains
    st = _Component(model, agent0, link0)
    steps = _closed_form_steps(st, float(g.theta), float(g.lam), float(g.cbar))
    times, elinks, lead = events_t.tolist(), events_link.tolist(), leader_r.tolist()
    diverged_at = None
    prev_mode = segments[0][1]
    for seg_index, (seg_start, mode, first, end) in enumerate(segments):
        w = model.weights[mode].tolist()
        active = model.active[mode].tolist()
        if seg_start > 0.0:
            _switch_topology(st, steps, model, seg_start, active,
                             model.active[prev_mode].tolist(), leader_switch, seg_index)
        _start_segment(st, steps[2], w, active, seg_start)
        diverged_at = _segment_events(st, steps, w, times, elinks, lead, first, end, limit)
        if diverged_at is not None:
            break
        prev_mode = mode
    return st.result(diverged_at)
