"""The main job, ``synth gains`` on the default example: certified usable gains first.

Regression tests for issue 10, item 2: the report used to recommend Theorem 24's gains
(decay rate 2.5e-11 1/s, failing every simulation) without mentioning the certificate engine.
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from sim_validate.checks.design import validate_design
from sim_validate.validate import DECAY_RTOL
from synth.certify.loop import consensus_loop
from synth.certify.network import certify_network
from synth.certify.tune import tune
from synth.cli import main
from synth.design import SECONDS_PER_YEAR, ValidationRequest, card_status
from synth.examples import load_example


def _periodic_rate(network, gains, h):
    """Exact decay rate of synchronous periodic sampling with period h (monodromy matrix):
    an admissible sampling sequence, so no certified rate at tau_M >= h may exceed it."""
    system = consensus_loop(network, gains["theta"], gains["lambda"], gains["cbar"])
    n = system.n
    rho = max(abs(np.linalg.eigvals(expm(system.flow * h)[:n, :n])))
    return -math.log(rho) / h


def test_certified_object(default_json):
    c = default_json["certified"]
    assert set(c) >= {"gains", "method", "margin", "decay_rate", "tau_M_max", "verified"}
    assert c["verified"] is True and c["margin"] > 1e-9
    assert c["method"] == "auto (wirtinger for 6 block(s))"  # every block is small
    assert c["tau_M_max"] >= 0.1  # certified at the example's tau_M
    # usable: a time constant of seconds, not Theorem 24's 1,300 years
    assert c["decay_rate"] > 0.5
    # sound against an exact computation: periodic sampling at tau_M is one admissible
    # sequence, its exact rate (monodromy eigenvalue) bounds every certified rate from above
    net = load_example("thesis-fig-2.3")
    assert c["decay_rate"] <= _periodic_rate(net, c["gains"], 0.1)


def test_thesis_gains_on_the_card(default_json):
    rows = [r for r in default_json["design"]["rows"] if r["role"] == "thesis"]
    assert [(r["gains"]["theta"], r["gains"]["lambda"]) for r in rows] == [(13, 1.2), (8, 0.8)]
    net = load_example("thesis-fig-2.3")
    for r in rows:
        assert r["certified"] and r["verified"]
        # the certified rate is a lower bound of the exact periodic rate (0.615 1/s for
        # (13, 1.2, 1)); the bisection stops within 2 % of the certified supremum
        exact = _periodic_rate(net, r["gains"], 0.1)
        assert 0.8 * exact <= r["decay_rate"] <= exact
        assert r["tau_M_max"] > 0.1
    # the same numbers as 'synth certify' (one engine): (13, 1.2, 1) up to 0.135 s (README)
    assert rows[0]["tau_M_max"] == pytest.approx(0.135, rel=0.01)


def test_simulation_check_on_the_card(default_json):
    v = default_json["certified"]["simulation"]
    assert v["runs"] == 8 and v["converged"] == 8 and v["passed"]
    assert v["tau_m"] == 0.01 and v["tau_M"] == 0.1
    assert v["worst_adjusted_rate"] >= (1 - DECAY_RTOL) * v["certified_rate"]
    assert v["alpha_2_23"] > 0 and math.isfinite(v["alpha_2_23"])


def test_sampling_rule_is_printed(default_json):
    s = default_json["sampling"]
    assert (s["tau_m"], s["tau_M"]) == (0.01, 0.1)
    assert s["tau_m_source"] == s["tau_M_source"] == "example thesis-fig-2.3"


def test_human_report_leads_with_certified_gains(capsys):
    code = main(["gains", "--quiet"])
    out = capsys.readouterr().out
    assert code == 0
    first_screen = out.split("=" * 78)[0]
    assert "Certified gains" in first_screen and "CERTIFIED" in first_screen
    assert "Recommended (*)" in first_screen and "PASS" in first_screen
    assert "Theorem 24" not in first_screen  # the analytic region comes after the card
    analytic = out.split("=" * 78)[1]
    assert "analytic guarantee, not a design" in analytic
    # its decay time in seconds and years: lambda/8 = 2.49815e-11 1/s -> 8/lambda = 4.0e10 s
    assert "= 4e+10 s = 1.27e+03 years" in analytic
    assert 1 / 2.49815e-11 / SECONDS_PER_YEAR == pytest.approx(1.27e3, rel=5e-3)
    assert "alpha (A.51) = " in analytic and "initial states" in analytic


def test_analytic_only_is_the_theorem_24_report(capsys):
    code = main(["gains", "--analytic-only"])
    out = capsys.readouterr().out
    assert code == 0
    assert out.startswith("synth gains: Theorem 24 (fixed topology), formula set 'corrected'")
    assert "Certified gains" not in out


def test_validator_fails_a_tampered_claim():
    """The simulation check must be able to fail: a certified rate 5x above the truth."""
    net = load_example("thesis-fig-2.3")
    gains = {"theta": 13.0, "lambda": 1.2, "cbar": 1.0}
    request = ValidationRequest(net, gains, 0.01, 0.1, certified_rate=5.0, runs=2,
                                cascade_depth=7)
    v = validate_design(request)
    assert not v["passed"] and v["verdict"].startswith("FAIL")
    honest = validate_design(ValidationRequest(net, gains, 0.01, 0.1, certified_rate=0.6133,
                                               runs=2, cascade_depth=7))
    assert honest["passed"], honest["verdict"]


def test_validator_fails_an_unstable_loop():
    """Gains certified at 0.1 s, simulated at 0.6 s (beyond their certified 0.135 s): they
    diverge, and the check says so."""
    net = load_example("thesis-fig-2.3")
    request = ValidationRequest(net, {"theta": 13.0, "lambda": 1.2, "cbar": 1.0}, 0.5, 0.6,
                                certified_rate=0.6, runs=2, cascade_depth=7)
    v = validate_design(request)
    assert not v["passed"] and v["converged"] < 2 and "did not converge" in v["verdict"]


def test_card_status():
    class Card:
        recommended = object()
        validation = {"passed": True}

    card = Card()
    assert card_status(card) == 0
    card.validation = {"passed": False}
    assert card_status(card) == 3
    card.validation, card.recommended = None, None
    assert card_status(card) == 3


def test_tune_time_limit_returns_best_so_far():
    net = load_example("thesis-fig-2.3")
    result = tune(net, 0.1, 0.01, budget=500, time_limit=1e-9)
    assert result.stopped == "time limit" and len(result.evaluated) == 1
    # the candidate kept is certified again from scratch
    again = certify_network(net, result.gains["theta"], result.gains["lambda"],
                            result.gains["cbar"], 0.1, 0.01)
    assert again.certified and result.certificate.certified


def test_tune_none_certified_exits_3(capsys):
    # jensen (the most conservative method) cannot certify the tuner's starting triple on
    # Figure 2.3, and a budget of 1 allows no other: nothing certified is exit 3, one line
    code = main(["tune", "thesis-fig-2.3", "--budget", "1", "--method", "jensen", "--quiet"])
    out, err = capsys.readouterr()
    assert code == 3 and out == ""
    assert err.count("\n") == 1 and "none of the 1 gain triples tried could be certified" in err
