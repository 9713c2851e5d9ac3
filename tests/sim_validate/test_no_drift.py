"""No drift: a converging run of the exact propagation keeps its decay rate to the end.

The run is run 0 of the default validation, ``sim-validate validate thesis-fig-2.3 --theta 13
--lambda 1.2 --cbar 1`` (the Figure 2.3 graph, the example's gains and sampling bounds
``(τ_m, τ_M) = (0.01, 0.1)`` s, a leader at rest at the origin, seeded schedule and initial
state), lengthened to 600 s.  Its tracking error ``Σ ||e_i||`` decays by about 160 decades over
the run, far below any rounding floor *of the initial size*: the propagation may only round
relative to the current size of the state (see "No drift" in :mod:`sim_validate.exact`).

How the rate is measured
------------------------
A rate is the negative least-squares slope of ``log Σ ||e_i||`` against time over a window,
fitted at every output instant of the window (every 0.05 s: hundreds to thousands of points,
over which the ripple between sampling instants averages out).  The sampling intervals are
random, so a local rate fluctuates: over 10 s windows it moved by ±5 % on this example (six
seeds measured), over 100 s windows by at most 1.5 % (0.600 … 0.612 1/s).  Two comparisons are
made:

* *steady*: the rate of every 100 s window from 100 s to 600 s is within 2 % of the rate over
  [30, 600] s.  2 % is fair because the windows are long (each spans about 26 decades of decay
  and 1800 samples of every link), so their rates agree to 1.5 % at worst, and not looser:
  drift, even one that only sets in late, flattens the last windows far more (a rounding floor
  makes their slope ~0);
* *first 30 s*: the rate over [30, 600] s lies within ``[-10 %, +2 %]`` of the rate measured on
  the first 30 s (the window [10, 30] s: the first 10 s hold the peak of the error).  The band is
  asymmetric because faster modes are still present in the first 30 s and can only steepen that
  slope (the effect described at :data:`sim_validate.validate.DECAY_RTOL`): it was +2.5 … +14 %
  above the late rate over six seeds, +6 % for this run; a late rate *above* the early one by
  more than the fluctuation (2 %) would be as wrong as one below the band.

Finally the error keeps decreasing on the late part: below ``1e-12`` of its initial value at the
end, and the maxima over consecutive 30 s windows fall by at least half the first-30-s rate.
"""

import math

import numpy as np
import pytest

from sim_validate.model import Gains
from sim_validate.scenario import Scenario, random_initial_state
from sim_validate.signals import LeaderInput
from sim_validate.simulate import simulate
from sim_validate.validate import run_seeds
from synth.examples import DEFAULT_EXAMPLE, get_example, load_example

DURATION = 600.0
#: The output step of ``sim-validate validate``.
OUTPUT_DT = 0.05
#: The first 30 s, less the first 10 s where the error peaks.
FIRST_WINDOW = (10.0, 30.0)
#: Everything after the first 30 s.
LATE_WINDOW = (30.0, DURATION)
#: Long windows for the steady-rate check (100 s each, from 100 s to the end).
LONG_WINDOWS = [(start, start + 100.0) for start in (100.0, 200.0, 300.0, 400.0, 500.0)]
#: Agreement of the long windows' rates (module docstring: they agree to 1.5 % at worst).
STEADY_RTOL = 0.02
#: How far the late rate may lie below the first-30-s rate (faster modes steepen the latter:
#: +2.5 … +14 % over six seeds, +6 % on this run) and above it (the fluctuation, as above).
FIRST_BELOW_RTOL = 0.10
FIRST_ABOVE_RTOL = 0.02
#: Length of the windows whose maxima must keep falling.
MAXIMA_WINDOW = 30.0


@pytest.fixture(scope="module")
def decay():
    """``(t, Σ ||e_i||)`` of run 0 of the default validation, 600 s long."""
    example = get_example(DEFAULT_EXAMPLE)
    net = load_example(DEFAULT_EXAMPLE)
    gains = example.gains[0]
    sampling_seed, initial_seed = run_seeds(0, 0)
    r, v = random_initial_state(net.N, 1, initial_seed)
    sc = Scenario([net], Gains(gains["theta"], gains["lambda"], gains["cbar"]), example.tau_m,
                  example.tau_M, DURATION, OUTPUT_DT, [0.0], [0.0], LeaderInput.zero(), r, v,
                  seed=sampling_seed)
    result = simulate(sc)
    assert not result.diverged
    return result.t, result.total_tracking_error()


def _rate(t, error, window):
    """Negative least-squares slope of ``log error`` against ``t`` over ``window``."""
    inside = (t >= window[0]) & (t <= window[1])
    slope = np.polyfit(t[inside], np.log(error[inside]), 1)[0]
    return -float(slope)


def test_the_rate_is_steady_over_long_windows(decay):
    t, error = decay
    late = _rate(t, error, LATE_WINDOW)
    rates = [_rate(t, error, window) for window in LONG_WINDOWS]
    for window, rate in zip(LONG_WINDOWS, rates):
        assert abs(rate - late) <= STEADY_RTOL * late, (window, rate, late)


def test_the_late_rate_is_the_rate_of_the_first_30_s(decay):
    t, error = decay
    first = _rate(t, error, FIRST_WINDOW)
    late = _rate(t, error, LATE_WINDOW)
    assert (1.0 - FIRST_BELOW_RTOL) * first <= late <= (1.0 + FIRST_ABOVE_RTOL) * first, \
        (first, late)


def test_the_error_keeps_decreasing_to_the_end(decay):
    t, error = decay
    assert error[-1] < 1e-12 * error[0]
    first = _rate(t, error, FIRST_WINDOW)
    # at least half the first-30-s rate between consecutive window maxima, to the end
    least_ratio = math.exp(-0.5 * first * MAXIMA_WINDOW)
    starts = np.arange(LATE_WINDOW[0], DURATION, MAXIMA_WINDOW)
    maxima = [float(error[(t >= a) & (t < a + MAXIMA_WINDOW)].max()) for a in starts]
    for a, before, after in zip(starts[1:], maxima, maxima[1:]):
        assert after <= least_ratio * before, (a, before, after)
    assert maxima[-1] < 1e-12 * error[0]
