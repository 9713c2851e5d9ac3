"""Shared fixtures."""

import pytest

from synth.examples import load_example
from synth.theorem24 import theorem24


@pytest.fixture(scope="session")
def fig23():
    """The default example network (Figure 2.3)."""
    return load_example("thesis-fig-2.3")


@pytest.fixture(scope="session")
def fig23_result(fig23):
    """Theorem 24 on the default example, tau_M = 0.1 s, delta0 = 0.0625 (the thesis's bound
    on the sinusoidal leader input 0.0625 sin(0.25 t))."""
    return theorem24(fig23, 0.1, tau_m=0.01, delta0=0.0625)
