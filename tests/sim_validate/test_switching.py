"""Tests of sim_validate.switching: switching signals, dwell and average dwell time (§2.5).

Convention: the switchings are t_1, t_2, ...; t_0 = 0 is not one.  N_sigma(t1, t2) counts the
switchings in [t1, t2) (Definition 26).
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sim_validate.exceptions import SwitchingError
from sim_validate.switching import (
    SwitchingCheck,
    SwitchingSignal,
    check_switching,
    generate_switching,
    require_switching,
)

#: Relative tolerance of float comparisons of the ADT supremum (its float evaluation has an
#: error of a few eps times n + s_n / tau_a, far below this).
RTOL = 1e-9


@st.composite
def signals(draw, max_switchings=25):
    """Random switching signals: increments in [1e-3, 5], modes changing at every instant."""
    n_modes = draw(st.integers(2, 4))
    steps = draw(st.lists(st.floats(1e-3, 5.0), max_size=max_switchings))
    times = np.concatenate(([0.0], np.cumsum(steps))) if steps else np.zeros(1)
    assume(np.all(np.diff(times) > 0))
    mode = draw(st.integers(0, n_modes - 1))
    modes = [mode]
    for _ in steps:
        mode = (mode + draw(st.integers(1, n_modes - 1))) % n_modes
        modes.append(mode)
    return SwitchingSignal(times, modes, n_modes)


def brute_count(signal, t1, t2):
    return sum(1 for s in signal.switching_times.tolist() if t1 <= s < t2)


def brute_adt_sup(signal, tau_a):
    """sup N_sigma(t1, t2) - (t2 - t1)/tau_a over windows t1 = 0 or a switching, t2 just above a
    switching (O(n^2)); N from count() at t2 = nextafter(s_b, inf), the time term at t2 = s_b."""
    s = signal.switching_times.tolist()
    best = 0.0  # windows without switchings: -(t2 - t1)/tau_a -> 0
    for t1 in [0.0] + s:
        for sb in s:
            if sb >= t1:
                n = signal.count(t1, np.nextafter(sb, math.inf))
                best = max(best, n - (sb - t1) / tau_a)
    return best


# ---------------------------------------------------------------------- construction
def test_signal_basics():
    sig = SwitchingSignal([0.0, 1.0, 2.5, 4.0], [2, 0, 1, 0], horizon=5.0)
    assert sig.n_modes == 3 and sig.n_switchings == 3 and sig.horizon == 5.0
    np.testing.assert_array_equal(sig.switching_times, [1.0, 2.5, 4.0])
    np.testing.assert_array_equal(sig.intervals(), [1.0, 1.5, 1.5])
    assert sig.times.dtype == np.float64 and sig.modes.dtype == np.int64
    assert not sig.times.flags.writeable and not sig.modes.flags.writeable
    assert repr(sig) == "SwitchingSignal(3 switchings, 3 modes, horizon=5)"


def test_mode_at():
    sig = SwitchingSignal([0.0, 1.0, 2.5], [2, 0, 1], n_modes=4)
    assert sig.n_modes == 4
    assert [sig.mode_at(t) for t in (0.0, 0.999, 1.0, 2.4, 2.5, 100.0)] == [2, 2, 0, 0, 1, 1]
    np.testing.assert_array_equal(sig.mode_at([[0.0, 1.0], [2.5, 3.0]]), [[2, 0], [1, 1]])
    assert isinstance(sig.mode_at(0.5), int)
    with pytest.raises(SwitchingError, match=r"t = -1\.0 must be a finite time >= 0"):
        sig.mode_at(-1.0)
    with pytest.raises(SwitchingError, match=r"t = nan must be a finite time >= 0"):
        sig.mode_at([0.0, math.nan])


def test_count_definition_26_conventions():
    sig = SwitchingSignal([0.0, 1.0, 2.0, 3.0], [0, 1, 0, 1])
    assert sig.count(0.0, 1.0) == 0  # t_0 is not a switching; [0, 1) excludes t_1
    assert sig.count(1.0, 2.0) == 1  # [1, 2) includes t_1
    assert sig.count(0.0, 3.0) == 2
    assert sig.count(0.0, np.nextafter(3.0, 4.0)) == 3
    assert sig.count(2.0, 2.0) == 0
    np.testing.assert_array_equal(sig.count([0.0, 1.5], [10.0, 2.5]), [3, 1])
    with pytest.raises(SwitchingError, match="count.*needs t1 <= t2"):
        sig.count(2.0, 1.0)


@settings(max_examples=100, deadline=None)
@given(signals(), st.floats(0, 120), st.floats(0, 120))
def test_count_against_brute_force(sig, a, b):
    t1, t2 = min(a, b), max(a, b)
    assert sig.count(t1, t2) == brute_count(sig, t1, t2)
    for s in sig.switching_times.tolist()[:5]:  # the endpoints themselves
        assert sig.count(min(s, t2), t2) == brute_count(sig, min(s, t2), t2)
        assert sig.count(t1, max(t1, s)) == brute_count(sig, t1, max(t1, s))


@pytest.mark.parametrize(
    "times, modes, kwargs, match",
    [
        ([0.5, 1.0], [0, 1], {}, r"the first instant is t_0 = 0\.5, it must be 0"),
        ([0.0, 2.0, 1.5], [0, 1, 0], {}, r"instant t_2 = 1\.5 does not increase \(t_1 = 2\)"),
        ([0.0, 1.0, 1.0], [0, 1, 0], {}, r"instant t_2 = 1 does not increase \(t_1 = 1\)"),
        ([0.0, 1.0], [0, 1, 0], {}, "there are 2 instants but 3 modes"),
        ([0.0, 1.0], [0, 3], dict(n_modes=3), r"mode 3 at t_1 = 1 is outside 0\.\.2"),
        ([0.0, 1.0], [-1, 0], {}, r"mode -1 at t_0 = 0 is outside 0\.\.0"),
        ([0.0, 1.0, 2.0], [0, 1, 1], {}, r"t_2 = 2 is not a switching: modes\[1\] = modes\[2\]"),
        ([0.0, 1.0], [0.0, 1.0], {}, "modes must be a 1-D sequence of integers"),
        ([0.0, 1.0], [True, False], {}, "modes must be a 1-D sequence of integers"),
        ([], [], {}, "switching times must be a non-empty 1-D sequence"),
        ([0.0, math.inf], [0, 1], {}, "instant t_1 = inf is not finite"),
        ([0.0, 1.0], [0, 1], dict(n_modes=0), "n_modes must be a positive integer"),
        ([0.0, 1.0], [0, 1], dict(horizon=1.0), r"horizon 1 must be > the last instant t_1 = 1"),
        ([0.0, 1.0], [0, 1], dict(horizon=-1.0), "horizon must be > 0"),
    ],
)
def test_signal_errors(times, modes, kwargs, match):
    with pytest.raises(SwitchingError, match=match):
        SwitchingSignal(times, modes, **kwargs)


def test_switching_error_is_value_error():
    assert issubclass(SwitchingError, ValueError)


def test_restricted():
    sig = SwitchingSignal([0.0, 1.0, 2.0, 3.0], [0, 1, 0, 1], horizon=10.0)
    r = sig.restricted(2.0)
    np.testing.assert_array_equal(r.times, [0.0, 1.0])  # a switching at t_end is dropped
    np.testing.assert_array_equal(r.modes, [0, 1])
    assert r.horizon == 2.0 and r.n_modes == 2
    assert sig.restricted(2.5).n_switchings == 2


# ---------------------------------------------------------------------- checks
def test_check_detects_a_violating_signal():
    """Hand-built: dwell 0.5 is broken twice, and 3 switchings in 0.4 s break tau_a = 1, N0 = 2."""
    sig = SwitchingSignal([0.0, 1.0, 1.2, 1.4, 5.0], [0, 1, 2, 1, 0])
    res = check_switching(sig, dwell=0.5, average_dwell=1.0, chatter=2)
    assert isinstance(res, SwitchingCheck)
    assert not res.ok
    assert res.min_dwell == pytest.approx(0.2, rel=1e-12)
    # worst window [1, 1.4+): 3 - 0.4 / 1 = 2.6
    assert res.worst_adt_excess == pytest.approx(2.6, rel=1e-12)
    assert len(res.violations) == 3
    assert res.violations[0] == (
        "dwell time 0.5 s violated: interval [t_1, t_2) = [1, 1.2) lasts 0.2 s"
    )
    assert res.violations[1].startswith("dwell time 0.5 s violated: interval [t_2, t_3)")
    assert "the 3 switchings t_1..t_3 in [1, 1.4]" in res.violations[2]
    assert "-> 2.6 > N0" in res.violations[2]
    with pytest.raises(SwitchingError, match=r"dwell time 0\.5 s violated: interval \[t_1, t_2\)"):
        require_switching(sig, dwell=0.5, average_dwell=1.0, chatter=2)
    with pytest.raises(SwitchingError, match=r"average dwell time tau_a = 1 s with N0 = 2"):
        require_switching(sig, average_dwell=1.0, chatter=2)
    # N0 = 3 tolerates the burst; the dwell time alone still fails
    assert check_switching(sig, average_dwell=1.0, chatter=3).ok
    # up to t = 1.1 only one switching counts
    assert check_switching(sig, dwell=0.5, average_dwell=1.0, chatter=1, horizon=1.1).ok


def test_check_without_switchings():
    sig = SwitchingSignal([0.0], [1], n_modes=2)
    res = check_switching(sig, dwell=1.0, average_dwell=1.0, chatter=0)
    assert res == SwitchingCheck(True, math.inf, 0.0, [])
    assert res.message == "ok"


def test_check_without_average_dwell_reports_nan():
    sig = SwitchingSignal([0.0, 1.0], [0, 1])
    res = check_switching(sig, dwell=1.0)
    assert res.ok and res.min_dwell == 1.0 and math.isnan(res.worst_adt_excess)


def test_adt_is_tight_at_n0():
    """Switchings exactly tau_a apart: S = 1 is not attained, so (2.29) holds with N0 = 1;
    moving one switching earlier by 2^-40 breaks it (S = 1 + 2^-40 > 1)."""
    sig = SwitchingSignal([0.0, 1.0, 2.0, 3.0, 4.0], [0, 1, 0, 1, 0])
    res = check_switching(sig, dwell=1.0, average_dwell=1.0, chatter=1)
    assert res.ok and res.worst_adt_excess == 1.0 and res.min_dwell == 1.0
    early = SwitchingSignal([0.0, 1.0, 2.0, 3.0 - 2.0**-40, 4.0], [0, 1, 0, 1, 0])
    res = check_switching(early, average_dwell=1.0, chatter=1)
    assert not res.ok and res.worst_adt_excess == 1.0 + 2.0**-40
    assert check_switching(early, average_dwell=1.0, chatter=2).ok


def test_adt_decided_exactly_on_the_given_floats():
    """0.1, 0.2, 0.3 are not exactly 0.1 apart: 0.3 - 0.1 < 2 * 0.1 in exact arithmetic, so
    three switchings in [0.1, 0.3+) exceed N0 + 0.2/0.1 = 1 + 2 (exact rational re-check)."""
    sig = SwitchingSignal([0.0, 0.1, 0.2, 0.3], [0, 1, 0, 1])
    res = check_switching(sig, average_dwell=0.1, chatter=1)
    assert not res.ok and res.worst_adt_excess > 1.0
    # switchings at binary-exact instants 0.125 apart sit exactly on the bound: accepted
    sig = SwitchingSignal([0.0, 0.125, 0.25, 0.375], [0, 1, 0, 1])
    assert check_switching(sig, dwell=0.125, average_dwell=0.125, chatter=1).ok


def test_regression_adt_excess_rounding_to_n0_reported_consistently():
    """1.001 - 0.001 < 1 exactly, so S = 2 - (1.001 - 0.001) is just above N0 = 1 but its
    float rounds to 1.0: the reported excess must still be > N0 when ok is False."""
    sig = SwitchingSignal([0.0, 0.001, 1.001], [0, 1, 0])
    res = check_switching(sig, average_dwell=1.0, chatter=1)
    assert not res.ok
    assert res.worst_adt_excess == np.nextafter(1.0, 2.0)
    assert "-> 1.0000000000000002 > N0" in res.violations[0]


def test_dwell_is_tight():
    assert check_switching(SwitchingSignal([0.0, 0.5, 1.0], [0, 1, 0]), dwell=0.5).ok
    early = SwitchingSignal([0.0, 0.5, np.nextafter(1.0, 0.0)], [0, 1, 0])
    res = check_switching(early, dwell=0.5)
    assert not res.ok
    assert res.violations == [
        "dwell time 0.5 s violated: interval [t_1, t_2) = [0.5, 1) lasts 0.4999999999999999 s"
    ]


def test_dwell_exact_when_the_difference_rounds_to_the_dwell_time():
    """fl(1 - 2^-60) == 1.0, but the interval [2^-60, 1) is shorter than 1 s exactly."""
    sig = SwitchingSignal([0.0, 2.0**-60, 1.0], [0, 1, 0])
    assert sig.intervals()[1] == 1.0
    res = check_switching(sig, dwell=1.0)
    assert len(res.violations) == 2
    assert res.violations[1].startswith("dwell time 1 s violated: interval [t_1, t_2)")
    assert "shorter than 1 s in exact arithmetic" in res.violations[1]
    assert check_switching(SwitchingSignal([0.0, 1.0, 2.0], [0, 1, 0]), dwell=1.0).ok


@settings(max_examples=100, deadline=None)
@given(signals(), st.floats(0.01, 10.0))
def test_worst_adt_excess_against_brute_force(sig, tau_a):
    res = check_switching(sig, average_dwell=tau_a, chatter=1)
    ref = brute_adt_sup(sig, tau_a)
    scale = 1.0 + sig.n_switchings + sig.times[-1] / tau_a
    assert res.worst_adt_excess == pytest.approx(ref, rel=RTOL, abs=RTOL * scale)
    assert res.ok == (res.worst_adt_excess <= 1.0)


@settings(max_examples=100, deadline=None)
@given(signals(), st.floats(0.01, 10.0), st.floats(0, 120), st.floats(0, 120))
def test_worst_adt_excess_is_an_upper_bound(sig, tau_a, a, b):
    """No window exceeds the supremum (it is approached only as t2 -> s_b+)."""
    t1, t2 = min(a, b), max(a, b)
    assume(t2 > t1)
    S = check_switching(sig, average_dwell=tau_a, chatter=1).worst_adt_excess
    scale = 1.0 + sig.n_switchings + sig.times[-1] / tau_a
    assert sig.count(t1, t2) - (t2 - t1) / tau_a <= S + RTOL * scale


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(dwell=0.0), "dwell must be > 0"),
        (dict(average_dwell=-1.0), "average_dwell must be > 0"),
        (dict(average_dwell=1.0, chatter=-1), "chatter must be an integer >= 0"),
        (dict(average_dwell=1.0, chatter=1.5), "chatter must be an integer >= 0"),
        (dict(chatter=1), r"chatter \(N0\) is given without average_dwell"),
        (dict(horizon=0.0), "horizon must be > 0"),
    ],
)
def test_check_argument_errors(kwargs, match):
    with pytest.raises(SwitchingError, match=match):
        check_switching(SwitchingSignal([0.0, 1.0], [0, 1]), **kwargs)
    with pytest.raises(SwitchingError, match="expected a SwitchingSignal"):
        check_switching([0.0, 1.0])


# ---------------------------------------------------------------------- generator
@settings(max_examples=60, deadline=None)
@given(
    n_modes=st.integers(2, 5),
    horizon=st.floats(0.5, 200.0),
    dwell=st.floats(0.05, 2.0),
    average_dwell=st.none() | st.floats(0.01, 10.0),
    chatter=st.integers(1, 4),
    seed=st.integers(0, 2**32),
)
def test_generator_satisfies_dwell_and_adt(n_modes, horizon, dwell, average_dwell, chatter,
                                           seed):
    sig = generate_switching(n_modes, horizon, dwell, average_dwell, chatter, seed)
    assert sig.n_modes == n_modes and sig.horizon == horizon
    assert sig.times[0] == 0.0 and np.all(sig.switching_times < horizon)
    assert np.all(sig.modes[1:] != sig.modes[:-1])
    assert np.all((sig.modes >= 0) & (sig.modes < n_modes))
    res = check_switching(sig, dwell=dwell, average_dwell=average_dwell,
                          chatter=chatter if average_dwell is not None else None)
    assert res.ok, res.violations
    assert res.min_dwell >= dwell
    if average_dwell is not None:
        assert res.worst_adt_excess <= chatter
        if sig.n_switchings <= 40:  # independent O(n^2) reference
            ref = brute_adt_sup(sig, average_dwell)
            assert ref <= chatter + RTOL * (1 + sig.n_switchings + horizon / average_dwell)


def test_generator_is_a_token_bucket():
    """tau_d = 0.1 s would allow ~5 switchings/s; tau_a = 5 s, N0 = 3 caps the count at
    N0 + T/tau_a and, the bucket being always refilled, the count is close to that cap."""
    T, tau_a, N0 = 500.0, 5.0, 3
    sig = generate_switching(3, T, 0.1, tau_a, N0, seed=1)
    assert sig.count(0.0, T) < N0 + T / tau_a
    assert sig.count(0.0, T) >= T / tau_a - 1
    res = check_switching(sig, 0.1, tau_a, N0)
    assert res.ok and res.worst_adt_excess == pytest.approx(N0, abs=1e-6)
    # bursts of N0 switchings close to the dwell time exist
    assert res.min_dwell < 0.5


def test_generator_average_dwell_below_dwell_adds_nothing():
    """With N0 >= 1 a dwell time tau_d implies (2.29) for every tau_a <= tau_d."""
    a = generate_switching(3, 100.0, 1.0, None, seed=8)
    b = generate_switching(3, 100.0, 1.0, 0.5, 1, seed=8)
    np.testing.assert_array_equal(a.times, b.times)
    assert check_switching(a, 1.0, average_dwell=1.0, chatter=1).ok


def test_generator_reproducible():
    a = generate_switching(4, 50.0, 0.3, 1.0, 2, seed=3)
    b = generate_switching(4, 50.0, 0.3, 1.0, 2, seed=3)
    c = generate_switching(4, 50.0, 0.3, 1.0, 2, seed=np.random.default_rng(3))
    d = generate_switching(4, 50.0, 0.3, 1.0, 2, seed=4)
    assert a.times.tobytes() == b.times.tobytes() == c.times.tobytes()
    assert np.array_equal(a.modes, b.modes)
    assert not np.array_equal(a.times[:5], d.times[:5])


def test_generator_modes_uniform_among_the_others():
    """Transitions m -> m' (m' != m) uniform: each of the 3 * 2 = 6 transitions of M = 3 has
    frequency 1/6 given the source; with n ~ 10 000 the standard error of a frequency is
    sqrt(p(1-p)/n_m) ~ 0.008 for n_m ~ 3 300: tolerance 0.05 (6 standard errors)."""
    sig = generate_switching(3, 20_000.0, 1.0, seed=5)
    m = sig.modes
    for src in range(3):
        nxt = m[1:][m[:-1] == src]
        for dst in set(range(3)) - {src}:
            assert abs(np.mean(nxt == dst) - 0.5) < 0.05


@pytest.mark.parametrize(
    "args, match",
    [
        ((1, 10.0, 1.0), "n_modes must be an integer >= 2"),
        ((2.0, 10.0, 1.0), "n_modes must be an integer >= 2"),
        ((2, 0.0, 1.0), "horizon must be > 0"),
        ((2, 10.0, 0.0), "dwell must be > 0"),
        ((2, 10.0, math.inf), "dwell must be finite"),
        ((2, 10.0, 1.0, -2.0), "average_dwell must be > 0"),
        ((2, 10.0, 1.0, 2.0, 0), r"chatter \(N0\) must be an integer >= 1"),
        ((2, 10.0, 1.0, 2.0, 1.5), r"chatter \(N0\) must be an integer >= 1"),
        ((2, 10.0, 1.0, None, 1, -3), "seed must be an integer >= 0"),
        ((2, 1e9, 1e-3), "exceeds 10000000 switchings"),
    ],
)
def test_generator_argument_errors(args, match):
    with pytest.raises(SwitchingError, match=match):
        generate_switching(*args)
