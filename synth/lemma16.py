"""The constant ϱ of Lemma 16, computed from the conditions (2.6)–(2.7) of its proof.

Lemma 16 asserts that some ``ϱ > 0`` independent of ``a, b, c, k`` makes the delay inequality
(2.1) imply the bound (2.2) whenever ``δ < ϱ min(b/c, 1/σ)``.  The proof needs, for every such
``δ``,

* (2.6) ``κ = 1 - 2cδ/b ∈ (1/√2, 1)``; by (2.4) ``κ > 1 - 2ϱ``, so it suffices that
  ``1 - 2ϱ >= 1/√2``, i.e. ``ϱ <= (1 - 1/√2)/2``;
* (2.7) ``exp(νκδ) <= 1 + 2νκδ``; by (2.5) ``νκδ < √2 ϱ``, and ``exp(x) <= 1 + 2x`` holds
  exactly on ``[0, x*]`` where ``x* > 0`` is the root of ``exp(x) = 1 + 2x``, so it suffices
  that ``√2 ϱ <= x*``.

The largest admissible ϱ is the smaller of the two limits.  Because the hypotheses are strict
(``δ < ϱ min(...)``), the supremum itself is admissible.  ``x*`` has the closed form
``x* = -1/2 - W_{-1}(-exp(-1/2)/2)`` (Lambert W, lower branch); it is computed here by
bracketed root finding and checked against that form.
"""

from __future__ import annotations

import math

from scipy import optimize, special

from .exceptions import VerificationError

__all__ = ["exp_linear_root", "varrho_limit_2_6", "varrho_limit_2_7", "largest_varrho"]


def exp_linear_root() -> float:
    """The positive root ``x*`` of ``exp(x) = 1 + 2x`` (≈ 1.2564), the limit of (2.7)."""

    def g(x):
        return math.exp(x) - 1.0 - 2.0 * x

    # g(1) < 0 < g(2): the positive root is bracketed by [1, 2]
    root = optimize.brentq(g, 1.0, 2.0, xtol=1e-15, rtol=8.9e-16)  # rtol: brentq minimum
    closed = float(-0.5 - special.lambertw(-math.exp(-0.5) / 2.0, k=-1).real)
    if abs(root - closed) > 1e-12:
        raise VerificationError(f"root of exp(x) = 1 + 2x disagrees with Lambert W: {root} vs "
                                     f"{closed}")
    return root


def varrho_limit_2_6() -> float:
    """Largest ϱ with ``1 - 2ϱ >= 1/√2``, which (2.4) turns into (2.6): ``(2 - √2)/4``."""
    return (1.0 - 1.0 / math.sqrt(2.0)) / 2.0


def varrho_limit_2_7() -> float:
    """Largest ϱ with ``√2 ϱ <= x*``, which (2.5) turns into (2.7): ``x*/√2``."""
    return exp_linear_root() / math.sqrt(2.0)


def largest_varrho() -> float:
    """The largest ϱ that the proof of Lemma 16 admits, ``min`` of the limits of (2.6), (2.7).

    Returns
    -------
    float
        ``(2 - √2)/4 ≈ 0.146447``: condition (2.6) is the binding one.

    Examples
    --------
    >>> abs(largest_varrho() - (2 - 2 ** 0.5) / 4) < 1e-15
    True
    """
    return min(varrho_limit_2_6(), varrho_limit_2_7())
