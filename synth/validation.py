"""Validation helpers shared by the entry points of :mod:`synth`.

Each helper raises :class:`~synth.exceptions.InputError` with a message that names the
offending quantity and value.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from .exceptions import InputError

_T = TypeVar("_T")

__all__ = [
    "real_number",
    "positive_number",
    "nonnegative_number",
    "positive_integer",
    "sampling_bounds",
    "TAU_M_RANGE",
    "is_integer",
    "short_repr",
    "call_as",
]


def is_integer(value: object) -> bool:
    """True for Python and numpy integers (booleans excluded)."""
    return isinstance(value, (numbers.Integral, np.integer)) and not isinstance(value, bool)


def short_repr(obj: object, limit: int = 60) -> str:
    """A one-line, shortened ``repr`` of ``obj`` for messages."""
    text = " ".join(repr(obj).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def call_as(error: type[Exception], helper: Callable[..., _T], *args: Any) -> _T:
    """Call ``helper(*args)``, re-raising its :class:`InputError` as ``error`` (a subclass of
    :class:`InputError` or :class:`ValueError` of a calling package); ``error`` passes through."""
    try:
        return helper(*args)
    except error:
        raise
    except InputError as exc:
        raise error(str(exc)) from None


def real_number(value: object, name: str) -> float:
    """Return ``value`` as a finite ``float`` or raise :class:`InputError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise InputError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{name} must be finite, got {value!r}")
    return value


def positive_number(value: object, name: str) -> float:
    """Return ``value`` as a finite ``float`` > 0."""
    value = real_number(value, name)
    if value <= 0:
        raise InputError(f"{name} must be > 0, got {value!r}")
    return value


def nonnegative_number(value: object, name: str) -> float:
    """Return ``value`` as a finite ``float`` >= 0."""
    value = real_number(value, name)
    if value < 0:
        raise InputError(f"{name} must be >= 0, got {value!r}")
    return value


def positive_integer(value: object, name: str) -> int:
    """Return ``value`` as an ``int`` >= 1 (booleans and non-integral floats are refused)."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)):
        raise InputError(f"{name} must be a positive integer, got {value!r}")
    if value < 1:
        raise InputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


#: Supported range of the largest sampling interval τ_M, seconds.  Below a nanosecond the
#: region of Theorem 24 (θ_max = ϱ̄/τ_M, constants growing like θ²) and the certificates'
#: gains leave double precision (θ² overflows near τ_M = 1e-154 s, and far earlier the LMI
#: data lose every digit); above 10⁶ s (11.6 days) exponentials such as e^{2θτ_M} overflow for
#: any usable gain.  Neither end is a sampling period a consensus network runs at.
TAU_M_RANGE = (1e-9, 1e6)


def sampling_bounds(tau_m: object, tau_M: object) -> tuple[float, float]:
    """Validate the sampling bounds of (2.12), ``0 <= tau_m < tau_M``, with τ_M in
    :data:`TAU_M_RANGE`.

    Returns
    -------
    tau_m, tau_M : float
    """
    tau_M = positive_number(tau_M, "tau_M")
    tau_m = nonnegative_number(tau_m, "tau_m")
    low, high = TAU_M_RANGE
    if not low <= tau_M <= high:
        raise InputError(f"tau_M = {tau_M!r} s is outside the supported range [{low:g}, "
                         f"{high:g}] s (the constants and certificates leave double precision)")
    if tau_m >= tau_M:
        raise InputError(f"tau_m must be < tau_M, got tau_m = {tau_m!r} >= tau_M = {tau_M!r}")
    return tau_m, tau_M
