"""The tuner's feasibility phase (issue 26, item 3): a ranked exact-screen grid, certified
most robust first, and an exact reason when no triple of the grid can work."""

import math

import numpy as np
import pytest

from synth.certify.network import certify_network, verify_network
from synth.certify.outcome import CertificateStatus
from synth.certify.split import ModeScreen, block_data, mode_screen, synchronous_screen
from synth.certify.tune import (
    GRID_CBAR,
    GRID_LAMBDA_RATIO,
    feasibility_grid,
    infeasibility_reason,
    screen,
    tune,
)
from synth.exceptions import CertificateError
from synth.graph import Network, random_network


def ring(N):
    """Directed ring i -> i+1 (mod N), follower 1 pinned."""
    pins = np.zeros(N)
    pins[0] = 1.0
    return Network(list(range(N)), [(k + 1) % N for k in range(N)], np.ones(N), pins,
                   name=f"ring-{N}")


def test_mode_screen_agrees_with_the_whole_loop():
    """The vectorised modal screen against an independent computation on the whole loop
    (2N + 2L states, not the modal reduction): its abscissa is the largest real part of the
    continuous-time loop's eigenvalues (to 1e-9 relative: well-separated eigenvalues of
    condition below 1e3 on this 6-follower loop, rounding ~1e-13), and its first unstable
    period on a grid is the first at which the synchronous monodromy of the whole loop grows
    (an exact decision at each period unless a radius sits within rounding of 1)."""
    from synth.attack import Pattern, growth_rate
    from synth.certify.loop import consensus_loop

    net = random_network(6, 2, 1)
    blk = block_data(net, range(6))
    periods = [k * 0.01 for k in range(1, 41)]
    for gains in ((8, 0.8, 1), (6, 0.5, 1), (20, 0.1, 3)):
        r = mode_screen(blk, *gains, periods)
        system = consensus_loop(net, *gains, structure="full")
        whole = np.linalg.eigvals(system.A).real.max()
        assert r.abscissa == pytest.approx(whole, rel=1e-9)
        first = next((h for h in periods if growth_rate(
            system, Pattern(h, [np.array([0.0])] * system.L, "synchronous")) >= 0), math.inf)
        assert r.limit == first
        assert synchronous_screen(blk, *gains, periods) == (r.abscissa, r.limit)


def test_mode_screen_names_the_blocking_mode():
    """The mode it names is the one whose 5-state reduction is unstable: checked on the
    mode alone (a one-follower block with H = [[μ]] has that mode only)."""
    net = random_network(15, 3, 1)
    blk = block_data(net, range(15))
    r = mode_screen(blk, 8, 0.8, 1, [0.05, 0.1, 0.2])
    assert math.isfinite(r.limit) and r.limit_mode is not None
    single = Network([], [], [], [r.limit_mode.real], name="one") if r.limit_mode.imag == 0 \
        else None
    if single is not None:  # a real mode: the one-follower loop with that pinning fails there
        alone = mode_screen(block_data(single, [0]), 8, 0.8, 1, [r.limit])
        assert alone.limit == r.limit


def test_directed_ring_gets_certified_gains():
    """The issue's case: a directed 12-ring with one pin at τ_M = 0.05 s had no certified
    gains (the classic start c̄ = 1 is not even stable in continuous time); the feasibility
    grid reaches c̄ >= 3, and the tuned gains' certificate re-verifies."""
    net = ring(12)
    assert screen(net, 1.3 / 0.05, 0.13 / 0.05, 1.0, 0.05)[0] >= 0  # the classic start
    result = tune(net, 0.05, method="auto", budget=8)
    g = result.gains
    assert g["cbar"] > 1 and result.decay_rate > 0
    assert result.certificate.certified
    assert verify_network(net, result.certificate).outcome is CertificateStatus.CERTIFIED


def test_feasibility_ranking_is_most_robust_first():
    net = ring(12)
    candidates, screens = feasibility_grid(net, 0.05)
    assert len(screens) == 6 * len(GRID_LAMBDA_RATIO) * len(GRID_CBAR)
    limits = [screen(net, *c, 0.05)[1] for c in candidates]
    assert all(math.isinf(h) or h > 0.05 for h in limits)  # every candidate passes the screen
    # the ring needs c̄ >= 2: no candidate with c̄ <= 1 passes
    assert all(c[2] > 1 for c in candidates)


def test_no_triple_can_work_names_the_mode():
    """Two followers, the second receiving the first with weight 10⁴: the mode μ = 10⁴ makes
    the observer's own-input loop unstable in continuous time for every triple of the grid
    (``A_o + μ c̄ B K`` has trace ``2(μ c̄ λ - θ) >= 0`` there); the error says so."""
    net = Network([0], [1], [1e4], np.array([1.0, 0.0]), name="stiff")
    with pytest.raises(CertificateError) as err:
        tune(net, 0.05, budget=4)
    text = str(err.value)
    assert "no triple of the grid can work" in text
    assert "continuous-time loop" in text and "mu = 1e+04" in text


def test_reason_periodic_sampling():
    """Pure logic: every continuous-time stable triple fails periodic sampling at τ_M."""
    screens = [ModeScreen(-1.0, 2.0, 0.04, 3.0 + 1j), ModeScreen(-0.5, 2.0, 0.05, 3.0 + 1j),
               ModeScreen(0.2, 1.0, 0.01, None)]
    text = infeasibility_reason(screens, 0.05, 0.0)
    assert "periodic sampling" in text and "3+1j" in text and "(2 of 3)" in text
    # one triple stable up to beyond τ_M: no reason (something may still certify)
    screens.append(ModeScreen(-0.5, 2.0, math.inf, None))
    assert infeasibility_reason(screens, 0.05, 0.0) is None
    # a period at or below τ_m is not admissible, so it proves nothing
    assert infeasibility_reason(screens[:2], 0.05, 0.045) is None


def test_start_that_certifies_keeps_the_old_search():
    """On the default example the classic start certifies: the feasibility phase is not run
    (the first candidate evaluated is the classic start)."""
    from synth.examples import load_example

    net = load_example("thesis-fig-2.3")
    result = tune(net, 0.1, 0.01, budget=3)
    first = result.evaluated[0]
    assert first["theta"] == pytest.approx(13.0) and first["decay_rate"] > 0
    cert = certify_network(net, result.gains["theta"], result.gains["lambda"],
                           result.gains["cbar"], 0.1, 0.01, "auto")
    assert cert.certified
