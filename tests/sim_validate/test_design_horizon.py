"""A slow certified rate is judged by what it claims, and a rate the runs contradict still
fails (issue 26, item 4): :func:`sim_validate.validate.adapted_run`, the envelope rate, and the
design card's simulation check."""

import math

import numpy as np
import pytest

from sim_validate.checks.design import run_duration, validate_design
from sim_validate.model import Gains
from sim_validate.result import estimate_decay_rate, estimate_envelope_rate
from sim_validate.validate import DECAY_RTOL, MAX_ADAPTED_DURATION, adapted_run, validate
from synth.certify.network import certify_network
from synth.design import ValidationRequest
from synth.graph import Network


def test_adapted_run_closed_forms():
    # a fast rate: unchanged (the default example's 0.613 1/s over 23 s falls by e^-14)
    assert adapted_run(0.613, 23.0) == (23.0, 1e-3)
    assert adapted_run(0.613, 20.0) == (20.0, 1e-3)
    # a slow rate: five time constants, and the fall the claim less 20 % implies
    d, tol = adapted_run(0.0124, 60.0)
    assert d == math.ceil(5 / 0.0124) == 404
    assert tol == pytest.approx(math.exp(-(1 - DECAY_RTOL) * 0.0124 * 404), rel=1e-12)
    # cascade depth d: the claim's transient (1 + T)^(d-1) is allowed; above 1, no fall
    _, tol3 = adapted_run(0.05, 60.0, cascade_depth=3)
    assert tol3 == pytest.approx(min(1.0, 101.0**2 * math.exp(-0.8 * 0.05 * 100)), rel=1e-12)
    assert adapted_run(0.05, 60.0, cascade_depth=8)[1] == 1.0
    # very slow: capped
    assert adapted_run(1e-4, 60.0)[0] == MAX_ADAPTED_DURATION
    # no rate: nothing changes
    assert adapted_run(None, 20.0) == (20.0, 1e-3) and adapted_run(0.0, 20.0) == (20.0, 1e-3)
    assert run_duration(0.613) == 23.0 and run_duration(0.0124) == 404.0


def test_envelope_rate():
    t = np.linspace(0, 400, 4001)
    monotone = 3.0 * np.exp(-0.02 * t)
    assert estimate_envelope_rate(t, monotone) == estimate_decay_rate(t, monotone)
    # a lightly damped mode: the envelope's rate is the decay rate, the plain slope is not
    wavy = np.exp(-0.02 * t) * np.abs(np.cos(0.04 * t)) + 1e-12
    assert estimate_envelope_rate(t, wavy) == pytest.approx(0.02, rel=0.05)
    assert abs(estimate_decay_rate(t, wavy) - 0.02) > abs(estimate_envelope_rate(t, wavy) - 0.02)
    # a divergence stays visible
    assert estimate_envelope_rate(t, np.exp(0.01 * t)) <= 0


@pytest.fixture(scope="module")
def slow():
    """One pinned follower at (4, 0.03, 2): distinct real closed-loop roots, the slowest at
    ``-(2 - √2) λ = -0.0176`` 1/s; certified at τ_M = 0.05 s with a rate just below it."""
    net = Network([], [], [], np.array([1.0]), name="one")
    cert = certify_network(net, 4.0, 0.03, 2.0, 0.05, 0.0, "auto", decay=True)
    assert cert.certified and 0.8 * 0.0176 < cert.decay_rate <= (2 - math.sqrt(2)) * 0.03
    return net, cert.decay_rate


def _request(net, rate):
    return ValidationRequest(net, {"theta": 4.0, "lambda": 0.03, "cbar": 2.0}, 0.0, 0.05, rate,
                             runs=2)


def test_slow_certified_rate_passes(slow):
    net, rate = slow
    v = validate_design(_request(net, rate))
    assert v["passed"], v["verdict"]
    assert v["duration"] == math.ceil(5 / rate) and v["tolerance"] > 1e-3
    # the old check (60 s, a fall to 1e-3) failed this honest certificate
    old = validate(net, Gains(4.0, 0.03, 2.0), 0.05, runs=2, duration=60.0, jobs=1)
    assert old.passed < old.runs


@pytest.mark.parametrize("factor", [1.5, 3.0])
def test_contradicted_rate_fails(slow, factor):
    net, rate = slow
    v = validate_design(_request(net, factor * rate))
    assert not v["passed"] and v["verdict"].startswith("FAIL")
