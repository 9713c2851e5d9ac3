"""The switching certificate along simulated runs (sim_validate.checks.switching).

The envelope ``V(t) <= (Π μ_pq) e^{-2αt} V(0)`` of synth.switched holds for *every* switching
signal (the average dwell time only decides whether it decays), so it is checked above and
far below the threshold; a certificate claiming a faster rate than the loop has must fail it.
"""

import dataclasses
import json

import pytest
from cli_runner import run_cli

from sim_validate.checks.switching import ENVELOPE_RTOL, validate_switching
from sim_validate.cli import main
from synth.graph import Network
from synth.switched import certify_switching

GAINS = (10.0, 0.7, 1.6)
TAU_M, TAU_m = 0.2, 0.01


def _pair():
    return [Network.from_edges(2, [(1, 2)], [1], name="a"),
            Network.from_edges(2, [(2, 1)], [2], name="b")]


@pytest.fixture(scope="module")
def cert():
    c = certify_switching(_pair(), *GAINS, TAU_M)
    assert c.certified, c.status
    return c


def test_runs_above_the_threshold_stay_in_the_envelope(cert):
    report = validate_switching(_pair(), cert, TAU_M, TAU_m, runs=30, duration=40.0)
    assert report.average_dwell == pytest.approx(1.05 * cert.adt_threshold, rel=1e-12)
    assert report.passed == report.runs == 30
    assert 0 < report.worst_ratio <= 1 + ENVELOPE_RTOL
    assert report.switchings >= 30 * 5  # N0 = 2 bursts every ~2 tau_a over 40 s
    assert report.certified_rate == pytest.approx(cert.rate_at(report.average_dwell))
    assert report.worst_measured_rate >= report.certified_rate and report.decay_consistent


def test_the_envelope_holds_far_below_the_threshold(cert):
    report = validate_switching(_pair(), cert, TAU_M, TAU_m, runs=10, duration=30.0,
                                average_dwell=cert.adt_threshold / 8)
    assert report.certified_rate is None  # no decay is claimed there
    assert report.passed == report.runs and report.worst_ratio <= 1 + ENVELOPE_RTOL


def test_a_false_rate_is_caught(cert):
    """Three times the certified α: the loop does not decay that fast (its slowest rate is
    about 0.35 1/s, measured) and the envelope is crossed."""
    false = dataclasses.replace(cert, alpha=3 * cert.alpha)
    report = validate_switching(_pair(), false, TAU_M, TAU_m, runs=5, duration=30.0)
    assert report.passed < report.runs and report.worst_ratio > 10


def test_seeded_runs_are_reproducible(cert):
    one = validate_switching(_pair(), cert, TAU_M, TAU_m, runs=3, duration=20.0, seed=7)
    two = validate_switching(_pair(), cert, TAU_M, TAU_m, runs=3, duration=20.0, seed=7)
    assert one.rows == two.rows


def test_cli_validate_switching_set(capsys, tmp_path):
    for name, edges, leader in (("a", [[1, 2]], [1]), ("b", [[2, 1]], [2])):
        (tmp_path / f"{name}.json").write_text(json.dumps(
            {"name": name, "followers": 2, "edges": edges, "leader": leader}))
    code, out, err = run_cli(main, capsys, "validate", str(tmp_path / "a.json"),
                             str(tmp_path / "b.json"), "--theta", "10", "--lambda", "0.7",
                             "--cbar", "1.6", "--tau-M", "0.2", "--tau-m", "0.01", "--runs",
                             "4", "--duration", "20", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["certificate"]["certified"] and d["validation"]["passed"] == 4
    assert d["validation"]["worst_ratio"] <= 1 + ENVELOPE_RTOL
