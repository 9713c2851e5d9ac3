"""Exogenous signals: the leader input u0(t) of (2.10) and the formation offsets f_i(t) of (3.2).

Leader input (Assumption 17, ``||u0(t)|| <= δ0``)
-------------------------------------------------
``LeaderInput.zero()``, ``.constant(a)``, ``.sinusoid(amplitude, frequency, phase=0)`` (the
thesis's ``u0(t) = 0.0625 sin(0.25 t)`` is ``sinusoid(0.0625, 0.25)``; ``frequency`` is the
*angular* frequency in rad/s) and ``.callable(f, delta0)``.  For the first three the leader
trajectory ``(r0(t), v0(t))`` is evaluated in closed form; for a callable it is integrated once
with DOP853 at ``rtol = 1e-12`` (dense output), the only place where the "exact" simulator is not
exact.

Formation offsets (§3.2.1, ``f_i = [f_{i,r}; f_{i,v}]`` with ``ḟ_{i,r} = f_{i,v}`` (3.3))
-------------------------------------------------------------------------------------------
``Formation.none()``, ``.constant(offsets)`` (zero velocity offsets), ``.circular(radius,
rate, phases)`` (the thesis's ``f_i(t) = [R cos φ_i, R sin φ_i, -Rω sin φ_i, Rω cos φ_i]`` with
``φ_i = ω t + φ_i(0)``, m = 2) and ``.callable(position, velocity)``.  The simulator works in the
coordinates ``x'_i = x_i - f_i(t)``, ``x̂'_ij = x̂_ij - f_j(t)`` in which the formation loop
(3.5)–(3.7) is exactly the consensus loop (2.17)–(2.19) (this is the substitution of Appendix C;
it needs ``ḟ_{i,r} = f_{i,v}``, which :meth:`Formation.check_consistency` tests numerically for
callables).  ``acceleration(t)`` (ḟ_{i,v}) is provided for the built-in kinds, for the reference
integrator that simulates (3.5)–(3.7) in the original coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from synth.exceptions import InternalError

from .exceptions import ScenarioError

__all__ = ["LeaderInput", "Formation"]


class LeaderInput:
    """The leader's input ``u0(t)`` (dimension m) and its closed-form trajectory.

    Use the constructors :meth:`zero`, :meth:`constant`, :meth:`sinusoid`, :meth:`callable`.

    Attributes
    ----------
    kind : str
    delta0 : float
        A bound ``sup_t ||u0(t)||`` (exact for the built-in kinds, user-given for callables).
    """

    def __init__(self, kind: str, params: dict[str, Any], delta0: float,
                 function: Callable[[float], ArrayLike] | None = None) -> None:
        self.kind = kind
        self.params = params
        self.delta0 = float(delta0)
        # None unless kind == "callable", the only kind that calls it
        self._function: Callable[[float], ArrayLike] = function  # type: ignore[assignment]
        self._dense: tuple[Any, Any] | None = None

    # -------------------------------------------------------------------- constructors
    @classmethod
    def zero(cls) -> LeaderInput:
        """``u0 = 0`` (stationary leader or constant velocity)."""
        return cls("zero", {}, 0.0)

    @classmethod
    def constant(cls, acceleration: ArrayLike) -> LeaderInput:
        """``u0 = a`` for a constant vector ``a``."""
        a = _vector(acceleration, "leader input acceleration")
        return cls("constant", {"acceleration": a}, float(np.linalg.norm(a)))

    @classmethod
    def sinusoid(cls, amplitude: ArrayLike, frequency: float, phase: float = 0.0) -> LeaderInput:
        """``u0(t) = amplitude · sin(frequency · t + phase)`` componentwise.

        ``amplitude`` is a scalar or a vector (one per dimension); ``frequency`` (rad/s, > 0)
        and ``phase`` (rad) are scalars.  ``δ0 = ||amplitude||``.
        """
        amp = _vector(amplitude, "leader input amplitude")
        w = _finite(frequency, "leader input frequency")
        if w <= 0:
            raise ScenarioError(f"leader input frequency must be > 0 rad/s, got {w!r}")
        ph = _finite(phase, "leader input phase")
        return cls("sinusoid", {"amplitude": amp, "frequency": w, "phase": ph},
                   float(np.linalg.norm(amp)))

    @classmethod
    def callable(cls, function: Callable[[float], ArrayLike], delta0: float) -> LeaderInput:
        """Any ``function(t) -> array (m,)`` with a user-given bound ``δ0``."""
        if not callable(function):
            raise ScenarioError("leader input: expected a callable u0(t)")
        d = _finite(delta0, "delta0")
        if d < 0:
            raise ScenarioError(f"delta0 must be >= 0, got {d!r}")
        return cls("callable", {}, d, function)

    # -------------------------------------------------------------------- evaluation
    @property
    def is_closed_form(self) -> bool:
        """Whether the leader trajectory is evaluated in closed form (not integrated)."""
        return self.kind != "callable"

    def __call__(self, t: float, m: int) -> NDArray[np.float64]:
        """``u0(t)`` as an array of shape (m,)."""
        if self.kind == "zero":
            return np.zeros(m)
        if self.kind == "constant":
            return _broadcast(self.params["acceleration"], m)
        if self.kind == "sinusoid":
            p = self.params
            return _broadcast(p["amplitude"], m) * math.sin(p["frequency"] * t + p["phase"])
        return np.asarray(self._function(t), dtype=float).reshape(m)

    def values(self, t: ArrayLike, m: int) -> NDArray[np.float64]:
        """``u0`` at many times ``t`` (shape (K,)), as an array of shape (K, m)."""
        t = np.asarray(t, dtype=float)
        if self.kind == "zero":
            return np.zeros((t.size, m))
        if self.kind == "constant":
            return np.tile(_broadcast(self.params["acceleration"], m), (t.size, 1))
        if self.kind == "sinusoid":
            p = self.params
            return _broadcast(p["amplitude"], m) * np.sin(p["frequency"] * t + p["phase"])[:, None]
        return np.array([self(float(s), m) for s in t]).reshape(t.size, m)

    def trajectory(self, t: ArrayLike, r0: ArrayLike,
                   v0: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The leader state ``(r0(t), v0(t))`` for scalar or array ``t`` (shape (..., m)).

        Closed form for the built-in kinds:

        * constant ``a``: ``v = v0 + a t``, ``r = r0 + v0 t + a t^2/2``;
        * sinusoid ``a sin(ω t + φ)``: ``v = v0 + (a/ω)(cos φ - cos(ω t + φ))``,
          ``r = r0 + v0 t + (a/ω) t cos φ - (a/ω^2)(sin(ω t + φ) - sin φ)``.
        """
        t = np.asarray(t, dtype=float)
        r0 = np.asarray(r0, dtype=float)
        v0 = np.asarray(v0, dtype=float)
        m = r0.size
        tt = t[..., None]
        if self.kind == "zero":
            return r0 + v0 * tt, v0 + 0.0 * tt
        if self.kind == "constant":
            a = _broadcast(self.params["acceleration"], m)
            return r0 + v0 * tt + a * tt**2 / 2, v0 + a * tt
        if self.kind == "sinusoid":
            p = self.params
            a, w, ph = _broadcast(p["amplitude"], m), p["frequency"], p["phase"]
            v = v0 + (a / w) * (math.cos(ph) - np.cos(w * tt + ph))
            r = r0 + v0 * tt + (a / w) * tt * math.cos(ph) - (a / w**2) * (
                np.sin(w * tt + ph) - math.sin(ph))
            return r, v
        return self._integrated(t, r0, v0)

    def _integrated(self, t, r0, v0):
        if self._dense is None or self._dense[0] is not None and (
                not np.array_equal(self._dense[0], np.r_[r0, v0])):
            raise InternalError("call prepare(horizon, r0, v0) before evaluating a callable input")
        y = self._dense[1](np.atleast_1d(t).ravel()).T
        m = r0.size
        y = y.reshape(np.shape(t) + (2 * m,))
        return y[..., :m], y[..., m:]

    def prepare(self, horizon: float, r0: ArrayLike, v0: ArrayLike) -> None:
        """Integrate the leader once over ``[0, horizon]`` (callable inputs only)."""
        if self.kind != "callable":
            return
        from scipy.integrate import solve_ivp

        r0 = np.asarray(r0, dtype=float)
        v0 = np.asarray(v0, dtype=float)
        m = r0.size

        def rhs(t, y):
            return np.r_[y[m:], self(t, m)]

        sol = solve_ivp(rhs, (0.0, horizon), np.r_[r0, v0], method="DOP853", rtol=1e-12,
                        atol=1e-12, dense_output=True)
        if not sol.success:
            raise ScenarioError(f"leader input: integration failed: {sol.message}")
        self._dense = (np.r_[r0, v0], sol.sol)

    def describe(self) -> str:
        """A short text description."""
        if self.kind == "sinusoid":
            p = self.params
            return (f"sinusoid {_fmt(p['amplitude'])} sin({p['frequency']:g} t"
                    + (f" + {p['phase']:g}" if p["phase"] else "") + ")")
        if self.kind == "constant":
            return f"constant {_fmt(self.params['acceleration'])}"
        return self.kind


class Formation:
    """Formation offsets ``f_i(t) = [f_{i,r}(t); f_{i,v}(t)]`` for followers 1..N.

    Use the constructors :meth:`none`, :meth:`constant`, :meth:`circular`, :meth:`callable`.
    """

    def __init__(self, kind: str, params: dict[str, Any],
                 position: Callable[[float], ArrayLike] | None = None,
                 velocity: Callable[[float], ArrayLike] | None = None,
                 acceleration: Callable[[float], ArrayLike] | None = None) -> None:
        self.kind = kind
        self.params = params
        # None unless kind == "callable", the only kind that calls them
        self._position: Callable[[float], ArrayLike] = position  # type: ignore[assignment]
        self._velocity: Callable[[float], ArrayLike] = velocity  # type: ignore[assignment]
        self._acceleration = acceleration

    @classmethod
    def none(cls) -> Formation:
        """No formation: consensus, ``f_i = 0``."""
        return cls("none", {})

    @classmethod
    def constant(cls, offsets: ArrayLike) -> Formation:
        """Fixed offsets ``f_{i,r}`` (an (N, m) array), ``f_{i,v} = 0``."""
        off = np.asarray(offsets, dtype=float)
        if off.ndim != 2 or not np.all(np.isfinite(off)):
            raise ScenarioError("formation offsets must be a finite list of [x, ...] rows")
        return cls("constant", {"offsets": off})

    @classmethod
    def circular(cls, radius: float, rate: float, phases: ArrayLike) -> Formation:
        """Rotating offsets of §3.2.3.2 (m = 2): ``f_{i,r} = R [cos φ_i, sin φ_i]``,
        ``f_{i,v} = R ω [-sin φ_i, cos φ_i]``, ``φ_i = ω t + phases[i]``."""
        R = _finite(radius, "formation radius")
        w = _finite(rate, "formation rate")
        ph = np.asarray(phases, dtype=float)
        if R <= 0 or ph.ndim != 1 or not np.all(np.isfinite(ph)):
            raise ScenarioError("circular formation: need radius > 0 and one finite phase per "
                                "follower")
        return cls("circular", {"radius": R, "rate": w, "phases": ph})

    @classmethod
    def callable(cls, position: Callable[[float], ArrayLike],
                 velocity: Callable[[float], ArrayLike],
                 acceleration: Callable[[float], ArrayLike] | None = None) -> Formation:
        """User functions ``position(t), velocity(t) -> (N, m)`` (velocity = d/dt position)."""
        if not (callable(position) and callable(velocity)):
            raise ScenarioError("formation: expected callables position(t) and velocity(t)")
        return cls("callable", {}, position, velocity, acceleration)

    @property
    def active(self) -> bool:
        return self.kind != "none"

    def offsets(self, t: float, N: int, m: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(f_r, f_v)`` at time ``t`` (scalar), each of shape (N, m)."""
        if self.kind == "none":
            return np.zeros((N, m)), np.zeros((N, m))
        if self.kind == "constant":
            off = self.params["offsets"]
            self._check_shape(off, N, m)
            return off.copy(), np.zeros((N, m))
        if self.kind == "circular":
            p = self.params
            self._check_circular(N, m)
            phi = p["rate"] * t + p["phases"]
            fr = p["radius"] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
            fv = p["radius"] * p["rate"] * np.stack([-np.sin(phi), np.cos(phi)], axis=1)
            return fr, fv
        fr = np.asarray(self._position(t), dtype=float).reshape(N, m)
        fv = np.asarray(self._velocity(t), dtype=float).reshape(N, m)
        return fr, fv

    def offsets_many(self, t: ArrayLike, N: int,
                     m: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(f_r, f_v)`` at many times, shapes (K, N, m)."""
        t = np.asarray(t, dtype=float)
        if self.kind == "none":
            z = np.zeros((t.size, N, m))
            return z, z.copy()
        if self.kind == "circular":
            p = self.params
            self._check_circular(N, m)
            phi = p["rate"] * t[:, None] + p["phases"][None, :]
            fr = p["radius"] * np.stack([np.cos(phi), np.sin(phi)], axis=2)
            fv = p["radius"] * p["rate"] * np.stack([-np.sin(phi), np.cos(phi)], axis=2)
            return fr, fv
        pairs = [self.offsets(float(s), N, m) for s in t]
        return np.array([a for a, _ in pairs]), np.array([b for _, b in pairs])

    def acceleration(self, t: float, N: int, m: int) -> NDArray[np.float64]:
        """``ḟ_{i,v}(t)``, shape (N, m) (for the reference integrator)."""
        if self.kind in ("none", "constant"):
            return np.zeros((N, m))
        if self.kind == "circular":
            p = self.params
            phi = p["rate"] * t + p["phases"]
            return -p["radius"] * p["rate"] ** 2 * np.stack([np.cos(phi), np.sin(phi)], axis=1)
        if self._acceleration is not None:
            return np.asarray(self._acceleration(t), dtype=float).reshape(N, m)
        h = 1e-6  # central difference; only the reference integrator needs this
        return (self.offsets(t + h, N, m)[1] - self.offsets(t - h, N, m)[1]) / (2 * h)

    def check_consistency(self, N: int, m: int, horizon: float, points: int = 7,
                          rtol: float = 1e-5) -> None:
        """Check (3.3), ``ḟ_{i,r} = f_{i,v}``, by central differences at a few times."""
        if self.kind in ("none", "constant", "circular"):
            return
        h = 1e-5 * max(1.0, horizon)
        for t in np.linspace(h, horizon - h, points):
            fr_p, _ = self.offsets(t + h, N, m)
            fr_m, _ = self.offsets(t - h, N, m)
            _, fv = self.offsets(t, N, m)
            deriv = (fr_p - fr_m) / (2 * h)
            scale = max(1.0, float(np.abs(fv).max()))
            if np.abs(deriv - fv).max() > rtol * scale + 1e-6:
                raise ScenarioError(
                    f"formation: velocity offsets are not the derivative of the position "
                    f"offsets at t = {t:.4g} ((3.3) requires f_v = d f_r / dt)")

    def _check_shape(self, off, N, m):
        if off.shape != (N, m):
            raise ScenarioError(f"formation offsets have shape {off.shape}, expected ({N}, {m}) "
                                f"(one row of {m} numbers per follower)")

    def _check_circular(self, N, m):
        if m != 2:
            raise ScenarioError(f"a circular formation needs dimension m = 2, got {m}")
        if self.params["phases"].size != N:
            raise ScenarioError(f"circular formation: {self.params['phases'].size} phases for "
                                f"{N} followers")

    def describe(self) -> str:
        if self.kind == "circular":
            p = self.params
            return f"circular, radius {p['radius']:g}, rate {p['rate']:g} rad/s"
        return self.kind


def _finite(value, name):
    if isinstance(value, bool):
        raise ScenarioError(f"{name} must be a number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value):
        raise ScenarioError(f"{name} must be finite, got {value!r}")
    return value


def _vector(value, name):
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be a number or a list of numbers, got {value!r}") \
            from None
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{name} must be a finite number or list, got {value!r}")
    return arr


def _broadcast(vec, m):
    if vec.size == 1:
        return np.full(m, vec[0])
    if vec.size != m:
        raise ScenarioError(f"a leader-input vector has {vec.size} components but the "
                            f"dimension is m = {m}")
    return vec


def _fmt(vec):
    return "[" + ", ".join(f"{v:g}" for v in vec) + "]" if vec.size > 1 else f"{vec[0]:g}"
