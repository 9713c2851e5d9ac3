"""synth.collision: the radii of (3.11), Assumption 40 and the status of Theorem 42.

* ``check_radii``: R > 2r > 0, finite, numbers; tightness at R = 2r;
* ``check_assumption_40``: the §3.3.3 data satisfy it; violations raise one line naming the
  closest pair (0 = leader) and its distance; strict inequality (a distance of exactly R fails);
  fixed formations, sampled and callable time-varying ones;
* ``theorem42_status``: not established (E-D.11), under both formula sets;
* the module does not import the simulator.
"""

import doctest
import subprocess
import sys

import numpy as np
import pytest

import synth.collision as collision
from synth.collision import (
    Assumption40,
    assumption_40,
    check_assumption_40,
    check_radii,
    pair_name,
    theorem42_line,
    theorem42_status,
)
from synth.exceptions import EXIT_INPUT, InputError

#: §3.3.3: initial follower positions, the square offsets, R.
X0 = np.array([[-8.0, -5.5], [-6.0, 0.0], [-4.5, 5.0], [-6.0, 8.0]])
SQUARE = np.array([[6.0, 6.0], [6.0, -6.0], [-6.0, 6.0], [-6.0, -6.0]])
R = 2.0


def test_doctests():
    failures, tried = doctest.testmod(collision)
    assert tried > 0 and failures == 0


# ---------------------------------------------------------------------------- radii
@pytest.mark.parametrize("R_bad, r_bad, message", [
    (0.5, 0.25, r"need R > 2r for the potential \(3.11\), got R = 0.5, r = 0.25 \(2r = 0.5\)"),
    (0.4, 0.25, r"need R > 2r"),
    (2.0, 0.0, r"safety radius r must be finite and > 0, got 0.0"),
    (2.0, -0.1, r"safety radius r must be finite and > 0, got -0.1"),
    (-2.0, 0.25, r"detection radius R must be finite and > 0"),
    (np.inf, 0.25, r"detection radius R must be finite"),
    (2.0, np.nan, r"safety radius r must be finite"),
    ("2", 0.25, r"detection radius R must be a number, got '2'"),
    (True, 0.25, r"detection radius R must be a number"),
    (2.0, None, r"safety radius r must be a number"),
])
def test_check_radii_rejects(R_bad, r_bad, message):
    with pytest.raises(InputError, match=message) as info:
        check_radii(R_bad, r_bad)
    assert info.value.exit_code == EXIT_INPUT
    assert "\n" not in str(info.value)


def test_check_radii_accepts_and_is_tight():
    assert check_radii(2, 0.25) == (2.0, 0.25)
    assert check_radii(np.float32(3.0), np.int64(1)) == (3.0, 1.0)
    assert check_radii(0.5 + 1e-12, 0.25) == (0.5 + 1e-12, 0.25)  # just above 2r
    with pytest.raises(InputError):
        check_radii(0.5, 0.25)  # exactly 2r


# ---------------------------------------------------------------------------- Assumption 40
def test_thesis_data_satisfy_assumption_40():
    status = check_assumption_40(X0, [0.0, 0.0], SQUARE, R)
    assert isinstance(status, Assumption40) and status.holds and status.message == ""
    # closest initial pair: followers 3 and 4, sqrt(1.5² + 3²); closest desired: leader and
    # any follower, 6 sqrt(2)
    assert status.min_initial_distance == pytest.approx(np.hypot(1.5, 3.0), rel=1e-15)
    assert status.min_formation_distance == pytest.approx(6 * np.sqrt(2), rel=1e-15)
    d = status.as_dict()
    assert d["holds"] is True and d["pair"] is None and d["message"] == ""


def test_initial_violation_names_the_closest_pair():
    x0 = X0.copy()
    x0[2] = [-6.0, 1.2]  # follower 3 is 1.2 m from follower 2
    with pytest.raises(InputError, match=r"^Assumption 40: followers 2 and 3 start 1\.2 m "
                       r"apart, within R = 2 m$") as info:
        check_assumption_40(x0, [0.0, 0.0], SQUARE, R)
    assert info.value.exit_code == EXIT_INPUT
    status = assumption_40(x0, [0.0, 0.0], SQUARE, R)
    assert not status.holds and status.pair == (2, 3) and status.kind == "initial"
    assert status.distance == pytest.approx(1.2, rel=1e-12)


def test_leader_pair_is_named():
    with pytest.raises(InputError, match=r"^Assumption 40: the leader and follower 2 start "
                       r"1\.5 m apart, within R = 2 m$"):
        check_assumption_40(X0, [-6.0, 1.5], SQUARE, R)


def test_initial_configuration_is_checked_before_the_formation():
    x0 = X0.copy()
    x0[3] = [-4.5, 6.0]   # 1 m from follower 3
    bad_square = SQUARE.copy()
    bad_square[3] = [-6.0, 4.5]  # 1.5 m from follower 3's offset
    with pytest.raises(InputError, match="followers 3 and 4 start 1 m apart"):
        check_assumption_40(x0, [0.0, 0.0], bad_square, R)
    with pytest.raises(InputError, match=r"^Assumption 40: followers 3 and 4 are 1\.5 m apart "
                       r"in the desired formation, within R = 2 m$"):
        check_assumption_40(X0, [0.0, 0.0], bad_square, R)


def test_formation_against_the_leader():
    small = SQUARE / 6.0 * 1.2  # offsets of length 1.2 sqrt(2) = 1.697 m from the leader
    with pytest.raises(InputError, match=r"the leader and follower 1 are 1\.697 m apart in the "
                       r"desired formation"):
        check_assumption_40(X0, [0.0, 0.0], small, R)


def test_strict_inequality_tightness():
    """Assumption 40 asks ``> R``: exactly R fails, R (1 + 1e-12) passes."""
    leader = [20.0, 20.0]
    at_R = np.array([[0.0, 0.0], [R, 0.0]])
    offsets = np.array([[10.0, 0.0], [-10.0, 0.0]])
    with pytest.raises(InputError, match="followers 1 and 2 start 2 m apart"):
        check_assumption_40(at_R, leader, offsets, R)
    assert check_assumption_40(at_R * (1 + 1e-12), leader, offsets, R).holds
    close_offsets = np.array([[R / 2, 0.0], [-R / 2, 0.0]]) * 3  # leader pair at 1.5 R
    assert check_assumption_40(at_R * 2, leader, close_offsets, R).holds
    with pytest.raises(InputError, match="in the desired formation"):
        check_assumption_40(at_R * 2, leader, np.array([[R, 0.0], [-R, 0.0]]), R)


def test_time_varying_formation_callable_and_sampled():
    """A formation whose followers 1 and 2 come within 1 m of each other at t = 2.5 s."""
    period = 10.0

    def offsets(t):
        gap = 1.0 + 4.0 * abs(t - 2.5) / period  # 1 m at t = 2.5, 3 m at t = 7.5
        return np.array([[gap / 2, 5.0], [-gap / 2, 5.0], [0.0, -5.0]])

    x0 = np.array([[5.0, 5.0], [-5.0, 5.0], [0.0, -5.0]])
    with pytest.raises(InputError, match=r"^Assumption 40: followers 1 and 2 are 1 m apart in "
                       r"the desired formation at t = 2\.5 s, within R = 2 m$"):
        check_assumption_40(x0, [20.0, 0.0], offsets, R, period=period, samples=400)
    times = np.linspace(0.0, period, 9)
    grid = np.array([offsets(t) for t in times])
    status = assumption_40(x0, [20.0, 0.0], grid, R, times=times)
    assert status.kind == "formation" and status.time == 2.5 and status.pair == (1, 2)
    assert status.distance == pytest.approx(1.0, rel=1e-12)
    # sampled without times: no instant in the message
    assert "at t" not in assumption_40(x0, [20.0, 0.0], grid, R).message
    # far apart at every sample: holds
    assert check_assumption_40(x0, [20.0, 0.0], grid * 3, R).holds


def test_rigid_rotation_reports_the_first_instant():
    """Equal distances at every grid point (to rounding) are reported at t = 0."""
    phases = 2 * np.pi * np.arange(4) / 4

    def circle(t):
        phi = 0.1 * t + phases
        return 1.2 * np.stack([np.cos(phi), np.sin(phi)], axis=1)

    status = assumption_40(X0, [3.0, 3.0], circle, R, period=2 * np.pi / 0.1)
    assert status.pair[0] == 0 and status.time == 0.0
    assert status.distance == pytest.approx(1.2, rel=1e-12)


@pytest.mark.parametrize("args, kwargs, message", [
    ((X0[:, 0], [0, 0], SQUARE, R), {}, r"initial positions must have shape \(N, m\)"),
    ((X0, [0, 0, 0], SQUARE, R), {}, "the leader position has 3 components"),
    ((X0, [0, 0], SQUARE[:3], R), {}, r"formation offsets must have shape \(4, 2\)"),
    ((X0, [0, 0], lambda t: SQUARE, R), {}, "needs its period"),
    ((X0, [0, 0], lambda t: SQUARE, R), {"period": -1.0}, "period must be finite and > 0"),
    ((X0, [0, 0], lambda t: SQUARE[:2], R), {"period": 1.0}, r"shape \(4, 2\)"),
    ((X0, [0, 0], SQUARE, 0.0), {}, "detection radius R must be finite and > 0"),
    ((np.full((4, 2), np.nan), [0, 0], SQUARE, R), {}, "initial positions must be finite"),
    ((X0, [0, 0], np.stack([SQUARE] * 3), R), {"times": [0.0, 1.0]},
     "times must have one entry per offset sample"),
])
def test_assumption_40_input_errors(args, kwargs, message):
    with pytest.raises(InputError, match=message):
        check_assumption_40(*args, **kwargs)


def test_pair_names():
    assert pair_name(3, 2) == "followers 2 and 3"
    assert pair_name(0, 4) == pair_name(4, 0) == "the leader and follower 4"


# ---------------------------------------------------------------------------- Theorem 42
@pytest.mark.parametrize("formulas", ["thesis", "corrected"])
def test_theorem42_is_not_established(formulas):
    # the verdict table itself is regenerated from the checks and compared in
    # tests/proofs_check/test_verdicts.py; here: what synth reports reads it, and E-D.11 (the
    # refuted step with no correction) decides Theorem 42 under both formula sets
    status = theorem42_status(formulas)
    assert status.established is False and status.status.value == "not established"
    assert "E-D.11" in status.errata
    assert "collision.D.11-conclusion refuted" in status.reason
    assert "collision.D.11-conclusion" in status.refuted
    if formulas == "corrected":   # every other refuted step has a verified correction
        assert status.errata == ("E-D.11",) and "no verified correction" in status.reason


def test_theorem42_line():
    line = theorem42_line(0.8831, 0.25)
    assert line == ("collision avoidance: not established by the thesis's proof (E-D.11); "
                    "simulated minimum distance 0.8831 m vs 2r = 0.5 m")
    assert "certified >= 0.883 m" in theorem42_line(0.8831, 0.25, lower_bound=0.883)
    assert theorem42_line(None, 0.25).endswith("no simulated distance")


def test_synth_collision_does_not_import_the_simulator():
    code = ("import sys, synth.collision; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('sim_validate', "
            "'proofs_check')]; print(bad); sys.exit(1 if bad else 0)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
