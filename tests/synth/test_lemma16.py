"""ϱ of Lemma 16, computed from (2.6)-(2.7)."""

import math

import numpy as np
import pytest

from synth.lemma16 import exp_linear_root, largest_varrho, varrho_limit_2_6, varrho_limit_2_7


def test_exp_linear_root():
    x = exp_linear_root()
    assert math.exp(x) == pytest.approx(1 + 2 * x, rel=1e-14)
    assert x == pytest.approx(1.2564312086261696, rel=1e-12)


def test_varrho_is_the_2_6_limit():
    assert largest_varrho() == pytest.approx((2 - math.sqrt(2)) / 4, rel=1e-15)
    assert varrho_limit_2_6() < varrho_limit_2_7()


def test_varrho_is_tight():
    """At ϱ every admissible δ satisfies (2.6)-(2.7); just past it (2.6) fails."""
    rho = largest_varrho()
    # kappa ranges over (1 - 2 rho, 1) as delta ranges over the admissible interval (2.4)
    kappas = 1 - 2 * rho * np.linspace(1e-9, 1 - 1e-9, 1001)
    assert np.all(kappas > 1 / math.sqrt(2))
    # (2.7) for x = nu kappa delta in (0, sqrt 2 rho)
    xs = math.sqrt(2) * rho * np.linspace(1e-9, 1, 1001)
    assert np.all(np.exp(xs) <= 1 + 2 * xs)
    bigger = rho * (1 + 1e-6)
    assert 1 - 2 * bigger < 1 / math.sqrt(2)  # some admissible kappa violates (2.6)
