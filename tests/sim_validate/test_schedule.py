"""Tests of sim_validate.schedule: links, generators, validation, CSV and packet loss.

Convention: a link (i, j) means follower i receives agent j's position; j = 0 is the leader,
j = i a self-measurement.
"""

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from sim_validate.exceptions import ScheduleError
from sim_validate.schedule import (
    Schedule,
    links_of,
    periodic_schedule,
    random_schedule,
    read_schedule_csv,
    synchronous_schedule,
    with_packet_loss,
)
from synth.examples import load_example
from synth.graph import Network

TAU_m, TAU_M = 0.01, 0.1


@pytest.fixture(scope="module")
def small():
    """1 -> 2 -> 3, follower 1 pinned."""
    return Network.from_edges(3, [[1, 2], [2, 3]], [1])


@pytest.fixture(scope="module")
def fig23():
    return load_example("thesis-fig-2.3")


@pytest.fixture(scope="module")
def fig23_schedule(fig23):
    return random_schedule(fig23, TAU_m, TAU_M, 60.0, seed=2020)


# ---------------------------------------------------------------------- links
def test_links_of_small(small):
    assert links_of(small) == [(1, 0), (1, 1), (2, 1), (2, 2), (3, 2), (3, 3)]


def test_links_of_fig23(fig23):
    links = links_of(fig23)
    assert (fig23.N, fig23.n_edges, len(fig23.pinned)) == (10, 12, 2)
    assert len(links) == 24 == 10 + 12 + 2
    assert links == sorted(set(links))
    assert all(type(i) is int and type(j) is int for i, j in links)
    assert {(i, i) for i in range(1, 11)} <= set(links)
    assert {(i, j) for j, i, _ in fig23.edges} <= set(links)
    assert sorted(i for i, j in links if j == 0) == fig23.pinned


def test_links_of_rejects_non_network():
    with pytest.raises(ScheduleError, match="expected a synth.graph.Network"):
        links_of([(1, 1)])


# ---------------------------------------------------------------------- container
def test_schedule_container():
    s = Schedule({(2, 1): [0, 0.05, 0.12], (1, 1): np.array([0.0, 0.07])}, horizon=0.1)
    assert s.links == [(1, 1), (2, 1)]
    assert len(s) == 5
    assert s.horizon == 0.1
    assert s.times((2, 1)).dtype == np.float64
    assert not s.times((2, 1)).flags.writeable
    np.testing.assert_array_equal(s.intervals((2, 1)), np.diff([0, 0.05, 0.12]))
    assert (2, 1) in s and (3, 1) not in s
    with pytest.raises(ScheduleError, match=r"unknown link \(3, 1\)"):
        s.times((3, 1))
    assert repr(s) == "Schedule(2 links, 5 samples, horizon=0.1)"


def test_schedule_copies_its_input():
    data = np.array([0.0, 0.05])
    s = Schedule({(1, 1): data})
    data[1] = 7.0
    assert s.times((1, 1))[1] == 0.05


@pytest.mark.parametrize(
    "instants, match",
    [
        ({(0, 1): [0.0]}, r"invalid link \(0, 1\): the receiver must be a follower"),
        ({(1, -1): [0.0]}, r"invalid link \(1, -1\): the sender must be >= 0"),
        ({(1, 2, 3): [0.0]}, r"invalid link \(1, 2, 3\)"),
        ({(1, True): [0.0]}, r"invalid link \(1, True\)"),
        ({(1, 1): [0.0, math.inf]}, r"link \(1, 1\): time #1 is not finite"),
        ({(1, 1): [[0.0, 1.0]]}, r"link \(1, 1\): the times must be a 1-D sequence"),
        ({(1, 1): ["a"]}, r"link \(1, 1\): the times are not numbers"),
    ],
)
def test_schedule_constructor_errors(instants, match):
    with pytest.raises(ScheduleError, match=match):
        Schedule(instants)


def test_schedule_bad_horizon():
    with pytest.raises(ScheduleError, match="horizon must be >= 0"):
        Schedule({(1, 1): [0.0]}, horizon=-1.0)


def test_events_merge_and_tie_break():
    s = Schedule({(2, 2): [0.0, 0.3], (1, 0): [0.0, 0.1, 0.3], (1, 1): [0.0, 0.3], (2, 1): [0.2]})
    t, i, j = s.events()
    expected = sorted(
        (tk, a, b) for (a, b) in s.links for tk in s.times((a, b)).tolist()
    )
    assert list(zip(t.tolist(), i.tolist(), j.tolist())) == expected
    assert t.dtype == np.float64 and i.dtype == np.int64 and j.dtype == np.int64
    assert not t.flags.writeable


def test_events_of_random_schedule(fig23_schedule):
    t, i, j = fig23_schedule.events()
    assert t.size == len(fig23_schedule)
    assert np.all(np.diff(t) >= 0)
    # ties broken by (receiver, sender): the 24 samples at t = 0 come in link order
    assert list(zip(i[:24].tolist(), j[:24].tolist())) == fig23_schedule.links
    for link in fig23_schedule.links[:3]:
        mask = (i == link[0]) & (j == link[1])
        np.testing.assert_array_equal(t[mask], fig23_schedule.times(link))


def test_restricted(fig23, fig23_schedule):
    r = fig23_schedule.restricted(10.0)
    assert r.horizon == 10.0
    for link in r.links:
        full = fig23_schedule.times(link)
        np.testing.assert_array_equal(r.times(link), full[full <= 10.0])
    r.validate(fig23, TAU_m, TAU_M, duration=10.0)


# ---------------------------------------------------------------------- random schedules
@pytest.mark.parametrize(
    "tau_m, tau_M, horizon",
    [(0.01, 0.1, 60.0), (0.0, 0.05, 3.0), (0.2, 0.3, 7.5), (1e-3, 2e-3, 0.5), (0.5, 2.0, 0.1)],
)
def test_random_schedule_satisfies_2_11_and_2_12(small, tau_m, tau_M, horizon):
    s = random_schedule(small, tau_m, tau_M, horizon, seed=7)
    assert s.links == links_of(small)
    assert s.horizon == horizon
    for link in s.links:
        t = s.times(link)
        d = np.diff(t)
        assert t[0] == 0.0
        assert np.all(d > tau_m) and np.all(d < tau_M)
        # coverage: every instant <= horizon plus the first one beyond it
        assert t[-1] > horizon and (t.size == 1 or t[-2] <= horizon)
    s.validate(small, tau_m, tau_M, duration=horizon)
    s.validate(small, tau_m, tau_M, duration=float(min(s.times(lk)[-1] for lk in s.links)))


def test_random_schedule_narrow_bounds_never_reach_an_endpoint():
    """Width 1e-12 s: the rounding of the cumulative sums must not push an interval out."""
    tau_m = 0.1
    tau_M = tau_m + 1e-12
    s = random_schedule([(1, 1), (1, 0)], tau_m, tau_M, 50.0, seed=3)
    for link in s.links:
        d = s.intervals(link)
        assert np.all(d > tau_m) and np.all(d < tau_M)
    s.validate([(1, 0), (1, 1)], tau_m, tau_M, duration=50.0)


def test_random_schedule_too_narrow():
    with pytest.raises(ScheduleError, match="too narrow"):
        random_schedule([(1, 1)], 0.1, 0.1 + 1e-14, 100.0, seed=0)


def test_random_schedule_reproducible(fig23):
    a = random_schedule(fig23, TAU_m, TAU_M, 20.0, seed=11)
    b = random_schedule(fig23, TAU_m, TAU_M, 20.0, seed=11)
    c = random_schedule(fig23, TAU_m, TAU_M, 20.0, seed=np.random.default_rng(11))
    d = random_schedule(fig23, TAU_m, TAU_M, 20.0, seed=12)
    for link in a.links:
        assert a.times(link).tobytes() == b.times(link).tobytes()
        assert a.times(link).tobytes() == c.times(link).tobytes()
        assert not np.array_equal(a.times(link), d.times(link))


def test_random_schedule_links_are_independent_of_input_order():
    links = [(2, 1), (1, 1), (2, 2), (1, 0)]
    a = random_schedule(links, TAU_m, TAU_M, 5.0, seed=5)
    b = random_schedule(sorted(links), TAU_m, TAU_M, 5.0, seed=5)
    assert all(np.array_equal(a.times(lk), b.times(lk)) for lk in links)
    # and the links get different instants
    assert not np.array_equal(a.times((1, 0))[:5], a.times((1, 1))[:5])


def test_random_schedule_statistics(fig23_schedule):
    """Intervals i.i.d. uniform on (0.01, 0.1).

    n ~ 26 000 intervals (24 links x 60 s / 0.055 s).  The uniform law has mean 0.055 and
    standard deviation 0.09 / sqrt(12) = 0.026, so the sample mean has standard error
    0.026 / sqrt(n) ~ 1.6e-4 (CLT); a tolerance of 5 standard errors (8e-4) is exceeded with
    probability < 1e-6.  The sample variance 0.09^2 / 12 = 6.75e-4 has standard error
    sqrt((mu4 - sigma^4) / n) = 0.09^2 sqrt((1/80 - 1/144) / n) ~ 3.7e-6: tolerance 5 of them.
    """
    d = np.concatenate([fig23_schedule.intervals(lk) for lk in fig23_schedule.links])
    n = d.size
    assert 24 * 60 / 0.055 * 0.95 < n < 24 * 60 / 0.055 * 1.05
    width = TAU_M - TAU_m
    se_mean = width / math.sqrt(12 * n)
    assert abs(d.mean() - (TAU_m + TAU_M) / 2) < 5 * se_mean
    se_var = width**2 * math.sqrt((1 / 80 - 1 / 144) / n)
    assert abs(d.var() - width**2 / 12) < 5 * se_var
    # the whole law: Kolmogorov-Smirnov against U(0.01, 0.1)
    assert stats.kstest(d, stats.uniform(TAU_m, width).cdf).pvalue > 1e-4
    # both ends of the interval are approached: min and max within 20/n of the width
    assert d.min() - TAU_m < 20 * width / n and TAU_M - d.max() < 20 * width / n


def test_random_schedule_fast(fig23):
    links = links_of(fig23) + [(11, 0)]
    assert len(set(links)) == 25
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        random_schedule(links, TAU_m, TAU_M, 60.0, seed=1)
        best = min(best, time.perf_counter() - start)
    assert best < 0.05


def test_random_schedule_1000_links():
    links = [(i, j) for i in range(1, 101) for j in range(10)]
    s = random_schedule(links, TAU_m, TAU_M, 5.0, seed=9)
    assert len(s.links) == 1000
    s.validate(links, TAU_m, TAU_M, duration=5.0)
    t, _, _ = s.events()
    assert t.size == len(s) and np.all(np.diff(t) >= 0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(tau_m=0.1, tau_M=0.1), "tau_m must be < tau_M"),
        (dict(tau_m=-0.1), "tau_m must be >= 0"),
        (dict(horizon=0.0), "horizon must be > 0"),
        (dict(horizon=math.nan), "horizon must be finite"),
        (dict(seed=-1), "seed must be an integer >= 0"),
        (dict(seed=1.5), "seed must be an integer >= 0"),
        (dict(links=[(1, 1), (1, 1)]), r"duplicate link \(1, 1\)"),
        (dict(links="11"), "links must be a Network"),
    ],
)
def test_random_schedule_argument_errors(kwargs, match):
    args = dict(links=[(1, 1)], tau_m=0.01, tau_M=0.1, horizon=1.0, seed=0) | kwargs
    with pytest.raises(ScheduleError, match=match):
        random_schedule(**args)


# ---------------------------------------------------------------------- periodic
def test_periodic_schedule_exact_instants():
    s = periodic_schedule([(1, 1), (2, 1)], 0.05, phase={(1, 1): 0.0, (2, 1): 0.02},
                          horizon=0.2)
    np.testing.assert_array_equal(s.times((1, 1)), np.arange(6) * 0.05)  # 0 .. 0.25 > 0.2
    np.testing.assert_array_equal(
        s.times((2, 1)), np.concatenate(([0.0], 0.02 + np.arange(5) * 0.05))  # .. 0.22
    )
    # the first interval equals the phase, the next ones the period
    assert s.intervals((2, 1))[0] == 0.02
    np.testing.assert_allclose(s.intervals((2, 1))[1:], 0.05, rtol=0, atol=1e-15)
    s.validate([(1, 1), (2, 1)], 0.01, 0.06, duration=0.2)


def test_periodic_schedule_per_link_periods():
    s = periodic_schedule([(1, 1), (1, 0)], {(1, 1): 0.3, (1, 0): 0.25}, horizon=1.0)
    # exact: the instants are defined as k * period, one correctly rounded IEEE product
    # (3 * 0.3 = 0.8999999999999999 on every machine), not a cumulative sum
    np.testing.assert_array_equal(s.times((1, 1)), [0.0, 0.3, 0.6, 0.8999999999999999, 1.2])
    np.testing.assert_array_equal(s.times((1, 0)), [0.0, 0.25, 0.5, 0.75, 1.0, 1.25])


def test_periodic_schedule_period_equal_tau_M_is_rejected_by_validate():
    """(2.12) is strict: a period of exactly tau_M fails, tau_M - eps passes."""
    s = periodic_schedule([(1, 1)], 0.5, horizon=2.0)
    with pytest.raises(ScheduleError, match=r"interval 0.5 s from t = 0 to 0.5 is outside"):
        s.validate([(1, 1)], 0.1, 0.5)
    s.validate([(1, 1)], 0.1, np.nextafter(0.5, 1.0))


@pytest.mark.parametrize(
    "period, phase, match",
    [
        (0.1, 0.1, r"link \(1, 1\): phase 0.1 must be < period 0.1"),
        (-0.1, 0.0, "period must be > 0"),
        (0.1, -0.01, "phase must be >= 0"),
        ({(1, 1): 0.1}, 0.0, r"period: missing link \(2, 1\)"),
        ({(1, 1): 0.1, (2, 1): 0.1, (3, 3): 0.1}, 0.0, r"period: unknown link \(3, 3\)"),
        (0.1, {(1, 1): 0.0, (2, 1): 0.2}, r"link \(2, 1\): phase 0.2 must be < period"),
        ({(1, 1): 0.1, (2, 1): math.inf}, 0.0, r"period of link \(2, 1\) must be finite"),
    ],
)
def test_periodic_schedule_errors(period, phase, match):
    with pytest.raises(ScheduleError, match=match):
        periodic_schedule([(1, 1), (2, 1)], period, phase, horizon=1.0)


def test_synchronous_schedule(small):
    s = synchronous_schedule(small, 0.25, 1.0)
    for link in links_of(small):
        np.testing.assert_array_equal(s.times(link), [0.0, 0.25, 0.5, 0.75, 1.0, 1.25])
    t, i, j = s.events()
    assert list(zip(i[:6].tolist(), j[:6].tolist())) == links_of(small)
    s.validate(small, 0.2, 0.3, duration=1.0)


# ---------------------------------------------------------------------- validation errors
def _valid():
    return {(3, 2): [0.0, 0.05, 0.1], (3, 3): [0.0, 0.06, 0.12]}


@pytest.mark.parametrize(
    "change, duration, match",
    [
        (lambda d: d.pop((3, 2)), None, r"^missing link \(3, 2\)"),
        (lambda d: d.update({(3, 2): []}), None, r"^missing link \(3, 2\)"),
        (lambda d: d.update({(4, 7): [0.0]}), None, r"^unknown link \(4, 7\)"),
        (
            lambda d: d.update({(3, 2): [0.05, 0.1]}),
            None,
            r"^link \(3, 2\): first sample at t = 0\.05 s, but \(2\.11\) requires t_0 = 0$",
        ),
        (
            lambda d: d.update({(3, 2): [0.0, 1.3, 1.2]}),
            None,
            r"^link \(3, 2\): time 1\.2 does not increase \(previous 1\.3\)$",
        ),
        (
            lambda d: d.update({(3, 2): [0.0, 0.05, 0.05]}),
            None,
            r"^link \(3, 2\): time 0\.05 does not increase \(previous 0\.05\)$",
        ),
        (
            lambda d: d.update({(3, 2): [0.0, 0.05, 0.055]}),
            None,
            r"^link \(3, 2\): interval 0\.005 s from t = 0\.05 to 0\.055 is outside "
            r"\(0\.01, 0\.1\)",
        ),
        (
            lambda d: d.update({(3, 2): [0.0, 0.05, 0.16]}),
            None,
            r"^link \(3, 2\): interval 0\.11 s from t = 0\.05 to 0\.16 is outside \(0\.01, 0\.1\)",
        ),
        (
            lambda d: d.update({(3, 2): [0.0, 0.05, 0.06]}),  # 0.06 - 0.05 < 0.01 in floats
            None,
            r"^link \(3, 2\): interval 0\.009999999999999995 s from t = 0\.05 to 0\.06 is "
            r"outside \(0\.01, 0\.1\)",
        ),
        (
            lambda d: None,
            0.2,
            r"^link \(3, 2\): last sample at t = 0\.1 s leaves 0\.1 s >= tau_M = 0\.1 s "
            r"uncovered before the end t = 0\.2 s$",
        ),
    ],
)
def test_validate_errors(change, duration, match):
    data = _valid()
    change(data)
    with pytest.raises(ScheduleError, match=match):
        Schedule(data).validate([(3, 2), (3, 3)], TAU_m, TAU_M, duration=duration)


def test_validate_interval_example_of_the_docs():
    t = (np.arange(31) * 0.08).tolist() + [2.55]  # 0.08 s steps up to 2.4, then 0.15 s
    with pytest.raises(ScheduleError, match=r"^link \(3, 2\): interval 0\.15 s from t = 2\.4 to "
                                            r"2\.55 is outside \(0\.01, 0\.1\)"):
        Schedule({(3, 2): t}).validate([(3, 2)], TAU_m, TAU_M)


def test_validate_coverage_is_tight():
    """The last sample must be > duration - tau_M: passes just inside, fails at the boundary."""
    s = Schedule({(1, 1): [0.0, 0.05, 0.1]})
    s.validate([(1, 1)], TAU_m, TAU_M, duration=np.nextafter(0.2, 0.0))
    with pytest.raises(ScheduleError, match=r"link \(1, 1\): last sample at t = 0\.1 s"):
        s.validate([(1, 1)], TAU_m, TAU_M, duration=0.2)


def test_validate_with_source_prefix_and_network(small):
    s = Schedule({link: [0.0, 0.05] for link in links_of(small) if link != (2, 1)})
    with pytest.raises(ScheduleError, match=r"^sched\.csv: missing link \(2, 1\)"):
        s.validate(small, TAU_m, TAU_M, source="sched.csv")
    with pytest.raises(ScheduleError, match=r"^sched\.csv: tau_m must be < tau_M"):
        s.validate(small, 0.2, 0.1, source="sched.csv")


def test_schedule_error_is_value_error():
    assert issubclass(ScheduleError, ValueError)


# ---------------------------------------------------------------------- CSV
def test_csv_round_trip_bit_exact(tmp_path, fig23_schedule):
    path = tmp_path / "s.csv"
    fig23_schedule.to_csv(path)
    lines = path.read_text().splitlines()
    assert lines[0] == "receiver,sender,time"
    assert len(lines) == 1 + len(fig23_schedule)
    rows = [tuple(map(float, line.split(","))) for line in lines[1:]]
    assert rows == sorted(rows)
    back = read_schedule_csv(path)
    assert back.links == fig23_schedule.links
    assert back.horizon is None
    for link in back.links:
        assert back.times(link).tobytes() == fig23_schedule.times(link).tobytes()


@settings(max_examples=50, deadline=None)
@given(
    st.dictionaries(
        st.tuples(st.integers(1, 20), st.integers(0, 20)),
        st.lists(
            st.floats(0, 1e6, allow_nan=False, allow_infinity=False, allow_subnormal=True),
            min_size=1, max_size=8, unique=True,
        ),
        min_size=1, max_size=5,
    )
)
def test_csv_round_trip_any_floats(tmp_path_factory, data):
    s = Schedule({link: sorted(v) for link, v in data.items()})
    path = tmp_path_factory.mktemp("csv") / "s.csv"
    s.to_csv(path)
    back = read_schedule_csv(path)
    assert back.links == s.links
    for link in s.links:
        assert back.times(link).tobytes() == s.times(link).tobytes()


def test_csv_rows_in_any_order_and_whitespace(tmp_path):
    text = (
        "  receiver , sender ,time  \n"
        "2,1,0.0\n"
        " 1 , 1 , 0.0 \n"
        "\n"
        "2,1,0.05\r\n"
        "1,0,0\n"
        "1,1,6.5e-2\n"
        "+2,1,.1\n"
    )
    path = tmp_path / "s.csv"
    path.write_text(text)
    s = read_schedule_csv(path)
    assert s.links == [(1, 0), (1, 1), (2, 1)]
    assert s.times((2, 1)).tolist() == [0.0, 0.05, 0.1]
    assert s.times((1, 1)).tolist() == [0.0, 0.065]
    # a whitespace-only line takes the row-by-row parser: same result
    path.write_text(text.replace("\n\n", "\n   \n"))
    t = read_schedule_csv(path)
    assert t.links == s.links
    assert all(np.array_equal(t.times(lk), s.times(lk)) for lk in s.links)


def test_csv_header_only_is_an_empty_schedule(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("receiver,sender,time\n")
    s = read_schedule_csv(path)
    assert s.links == [] and len(s) == 0


def test_csv_negative_zero_time_reads_as_zero(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("receiver,sender,time\n1,1,-0.0\n1,1,0.05\n")
    t = read_schedule_csv(path).times((1, 1))
    assert t[0] == 0.0 and math.copysign(1.0, t[0]) == 1.0


@pytest.mark.parametrize(
    "body, match",
    [
        ("receiver,time,sender\n1,1,0\n", r"s\.csv, line 1: the header must be "
                                          r"'receiver,sender,time', got 'receiver,time,sender'"),
        ("1,1,0\n", r"s\.csv, line 1: the header must be"),
        ("receiver,sender,time\n1,1,0\n1,1\n", r"s\.csv, line 3: expected 3 fields .*got 2"),
        ("receiver,sender,time\n1,1,0,4\n", r"s\.csv, line 2: expected 3 fields .*got 4"),
        ("receiver,sender,time\nx,1,0\n", r"s\.csv, line 2: receiver 'x' is not an integer"),
        ("receiver,sender,time\n1,1.0,0\n", r"s\.csv, line 2: sender '1\.0' is not an integer"),
        ("receiver,sender,time\n1,,0\n", r"s\.csv, line 2: sender '' is not an integer"),
        ("receiver,sender,time\n1,-2,0\n", r"s\.csv, line 2: sender -2 is negative"),
        ("receiver,sender,time\n-1,2,0\n", r"s\.csv, line 2: receiver -1 is negative"),
        ("receiver,sender,time\n0,1,0\n", r"s\.csv, line 2: receiver 0 is the leader, "
                                          "which receives nothing"),
        ("receiver,sender,time\n1,1,abc\n", r"s\.csv, line 2: time 'abc' is not a number"),
        ("receiver,sender,time\n1,1,inf\n", r"s\.csv, line 2: time 'inf' is not finite"),
        ("receiver,sender,time\n1,1,nan\n", r"s\.csv, line 2: time 'nan' is not finite"),
        ("receiver,sender,time\n1,1,1e400\n", r"s\.csv, line 2: time '1e400' is not finite"),
        ("receiver,sender,time\n1,1,-0.5\n", r"s\.csv, line 2: time -0\.5 is negative"),
        (
            "receiver,sender,time\n3,2,0\n3,2,1.3\n1,1,0\n3,2,1.2\n",
            r"s\.csv, line 5: link \(3, 2\): time 1\.2 does not increase "
            r"\(previous 1\.3 on line 3\)",
        ),
        ("receiver,sender,time\n1,1,0\n1,1,0\n", r"s\.csv, line 3: link \(1, 1\): time 0 does "
                                                 r"not increase \(previous 0 on line 2\)"),
        ("", r"s\.csv: empty file, expected the header 'receiver,sender,time'"),
    ],
)
def test_csv_errors(tmp_path, body, match):
    path = tmp_path / "s.csv"
    path.write_text(body)
    with pytest.raises(ScheduleError, match=match) as info:
        read_schedule_csv(path)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


def test_csv_missing_file(tmp_path):
    path = tmp_path / "nowhere.csv"
    with pytest.raises(ScheduleError, match=r"nowhere\.csv: cannot read the schedule file: "
                                            r"No such file"):
        read_schedule_csv(path)


def test_csv_not_utf8(tmp_path):
    path = tmp_path / "s.csv"
    path.write_bytes(b"receiver,sender,time\n1,1,\xff\n")
    with pytest.raises(ScheduleError, match=r"s\.csv: cannot read the schedule file: not UTF-8"):
        read_schedule_csv(path)


def test_csv_then_validate_names_the_file(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("receiver,sender,time\n1,1,0\n1,1,0.2\n")
    s = read_schedule_csv(path)
    with pytest.raises(ScheduleError, match=r"s\.csv: link \(1, 1\): interval 0\.2 s from"):
        s.validate([(1, 1)], TAU_m, TAU_M, source=str(path))


def test_to_csv_unwritable(tmp_path):
    with pytest.raises(ScheduleError, match="cannot write the schedule"):
        Schedule({(1, 1): [0.0]}).to_csv(tmp_path / "missing-dir" / "s.csv")


# ---------------------------------------------------------------------- packet loss
def _long_gaps(schedule, tau_M):
    """Independent reference: every interval >= tau_M, by link then time (plain Python).

    Compared exactly with the module's list: ``b - a`` is the same correctly rounded IEEE
    subtraction of the same stored floats in both, so the same gaps are selected."""
    out = []
    for link in schedule.links:
        t = schedule.times(link).tolist()
        out += [(link, a, b) for a, b in zip(t, t[1:]) if b - a >= tau_M]
    return out


def test_packet_loss_reproducible(fig23_schedule):
    a, va = with_packet_loss(fig23_schedule, 0.3, 5, TAU_M)
    b, vb = with_packet_loss(fig23_schedule, 0.3, 5, TAU_M)
    c, _ = with_packet_loss(fig23_schedule, 0.3, 6, TAU_M)
    assert va == vb
    assert all(a.times(lk).tobytes() == b.times(lk).tobytes() for lk in a.links)
    assert any(not np.array_equal(a.times(lk), c.times(lk)) for lk in a.links)


def test_packet_loss_zero_probability_keeps_everything(fig23_schedule):
    thinned, violations = with_packet_loss(fig23_schedule, 0.0, 1, TAU_M)
    assert violations == []
    assert thinned.horizon == fig23_schedule.horizon
    for link in fig23_schedule.links:
        assert thinned.times(link).tobytes() == fig23_schedule.times(link).tobytes()


@pytest.mark.parametrize("p", [0.05, 0.3, 0.7])
def test_packet_loss_violations_are_the_long_gaps(fig23_schedule, p):
    thinned, violations = with_packet_loss(fig23_schedule, p, 42, TAU_M)
    assert violations == _long_gaps(thinned, TAU_M)
    assert len(violations) > 0  # one drop merges two intervals of mean 0.055 s
    kept = dropped = 0
    for link in fig23_schedule.links:
        full, thin = fig23_schedule.times(link), thinned.times(link)
        assert thin[0] == 0.0
        assert np.all(np.isin(thin, full)) and np.all(np.diff(thin) > 0)
        kept += thin.size - 1
        dropped += full.size - thin.size
    # the dropped fraction is binomial: within 5 standard errors of p
    n = kept + dropped
    assert abs(dropped / n - p) < 5 * math.sqrt(p * (1 - p) / n)


def test_packet_loss_violation_is_tight_at_tau_M():
    """Remark 23: the next sample must come within tau_M; an interval of exactly tau_M fails."""
    # binary-exact times: intervals 0.125, 0.125 and 0.125 - 2^-54 (one ulp of 0.375 less)
    s = Schedule({(1, 1): [0.0, 0.125, 0.25, np.nextafter(0.375, 0.0)], (1, 0): [0.0]})
    assert s.intervals((1, 1))[-1] < 0.125
    thinned, violations = with_packet_loss(s, 0.0, 0, 0.125)
    assert violations == [((1, 1), 0.0, 0.125), ((1, 1), 0.125, 0.25)]


def test_packet_loss_keeps_t0():
    s = Schedule({(1, 1): [0.0, 0.04, 0.08, 0.12]})
    thinned, violations = with_packet_loss(s, 0.999999, np.random.default_rng(0), 0.1)
    assert thinned.times((1, 1)).tolist() == [0.0]
    assert violations == []  # a single sample: no interval (the tail is validate's job)


@pytest.mark.parametrize(
    "p, tau_M, match",
    [
        (1.0, 0.1, r"packet-loss probability must be in \[0, 1\), got 1\.0"),
        (-0.1, 0.1, r"packet-loss probability must be in \[0, 1\)"),
        (math.nan, 0.1, "packet-loss probability must be finite"),
        (0.1, 0.0, "tau_M must be > 0"),
    ],
)
def test_packet_loss_errors(fig23_schedule, p, tau_M, match):
    with pytest.raises(ScheduleError, match=match):
        with_packet_loss(fig23_schedule, p, 0, tau_M)
