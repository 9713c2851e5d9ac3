"""Scenario files, embedded scenarios, signals, Lyapunov functions and validation runs."""

import json

import numpy as np
import pytest
import yaml

from sim_validate.examples import load_example_scenario, resolve_scenario, scenario_names
from sim_validate.exceptions import ScenarioError, ScheduleError
from sim_validate.lyapunov import bound_2_23, bound_constants, lyapunov_series
from sim_validate.model import Gains, LoopModel, links_and_weights
from sim_validate.scenario import load_scenario, parse_scenario
from sim_validate.schedule import links_of, random_schedule
from sim_validate.signals import Formation, LeaderInput
from sim_validate.simulate import simulate
from sim_validate.validate import run_seeds, validate
from synth.examples import load_example
from synth.theorem24 import theorem24

ISSUE_EXAMPLE = """
graph: thesis-fig-2.3            # an embedded example's name, or a graph file
gains: {theta: 13, lambda: 1.2, cbar: 1}
sampling: {tau_m: 0.01, tau_M: 0.1, seed: 1}      # or: schedule: recorded.csv
leader: {r0: [0], v0: [5], input: {kind: sinusoid, amplitude: 0.0625, frequency: 0.25}}
initial: {seed: 3}               # or: r: [[...], ...], v: [[...], ...]  (one row per follower)
duration: 60
output_dt: 0.01
"""


def test_the_issue_example_parses_in_yaml_and_json(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(ISSUE_EXAMPLE)
    sc = load_scenario(path)
    assert sc.N == 10 and sc.m == 1 and sc.gains == Gains(13, 1.2, 1)
    assert sc.tau_M == 0.1 and sc.seed == 1 and sc.duration == 60 and sc.output_dt == 0.01
    assert sc.leader_input.kind == "sinusoid" and sc.delta0 == pytest.approx(0.0625)
    assert np.array_equal(sc.leader_v0, [5.0])
    as_json = tmp_path / "s.json"
    as_json.write_text(json.dumps(yaml.safe_load(ISSUE_EXAMPLE)))
    other = load_scenario(as_json)
    assert np.array_equal(other.r_init, sc.r_init) and np.array_equal(other.v_init, sc.v_init)


def test_explicit_initial_states_and_estimates(tmp_path):
    data = yaml.safe_load(ISSUE_EXAMPLE)
    data["graph"] = "thesis-sec-4.7"
    data["initial"] = {"r": [[1.0], [2.0]], "v": [[0.0], [-1.0]], "r_hat": {"2,1": [0.5]}}
    sc = parse_scenario(data)
    assert np.array_equal(sc.r_init, [[1.0], [2.0]])
    k = LoopModel(sc.networks, sc.gains).index[(2, 1)]
    assert sc.rhat_init[k, 0] == 0.5


@pytest.mark.parametrize("change, message", [
    ({"colour": 1}, "unknown key 'colour'"),
    ({"gains": {"theta": 13, "lambda": 1.2}}, "gains: missing 'cbar'"),
    ({"gains": {"theta": -1, "lambda": 1.2, "cbar": 1}}, "gain theta must be finite and > 0"),
    ({"gains": {"theta": "x", "lambda": 1.2, "cbar": 1}}, "gains.theta must be a number"),
    ({"sampling": {"tau_m": 0.2, "tau_M": 0.1}}, "need 0 <= tau_m < tau_M"),
    ({"sampling": {"tau_m": 0.01}}, "sampling: missing 'tau_M'"),
    ({"sampling": {"tau_M": 0.1, "packet_loss": 1.5}}, "packet_loss must be in [0, 1)"),
    ({"leader": {"r0": [0, 0], "v0": [1]}},
     "leader.r0 has 2 components but leader.v0 has 1 component"),
    ({"leader": {"input": {"kind": "square"}}}, "unknown kind 'square'"),
    ({"leader": {"input": {"kind": "sinusoid", "amplitude": 1, "frequency": -1}}},
     "frequency must be > 0"),
    ({"initial": {"r": [[0]] * 10}}, "give both 'r' and 'v'"),
    ({"initial": {"r": [[0]] * 9, "v": [[0]] * 9}}, "one row per follower (10 rows)"),
    ({"duration": -5}, "duration must be finite and > 0"),
    ({"graph": "no-such-graph"}, "neither a graph file nor an embedded example"),
    ({"formation": {"kind": "circular", "radius": 1}}, "circular formation needs dimension m = 2"),
    ({"switching": {"dwell": 1.0}}, "switching needs at least two graphs"),
])
def test_bad_scenarios(change, message):
    data = yaml.safe_load(ISSUE_EXAMPLE)
    data.update(change)
    with pytest.raises(ScenarioError) as info:
        sc = parse_scenario(data, source="bad.yaml")
        sc.formation.offsets(0.0, sc.N, sc.m)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_recorded_schedule_errors(tmp_path):
    net = load_example("thesis-fig-2.3")
    sched = random_schedule(links_of(net), 0.01, 0.1, 2.0, 1)
    path = tmp_path / "rec.csv"
    sched.to_csv(path)
    lines = path.read_text().splitlines()
    # drop every sample of link (8, 9): the graph has that link, the file does not
    (tmp_path / "missing.csv").write_text("\n".join(x for x in lines if not x.startswith("8,9,")))
    data = yaml.safe_load(ISSUE_EXAMPLE)
    data["duration"] = 2.0
    data["sampling"] = {"tau_m": 0.01, "tau_M": 0.1, "schedule": "missing.csv"}
    sc = parse_scenario(data, base=tmp_path)
    with pytest.raises(ScheduleError, match=r"missing link \(8, 9\)"):
        simulate(sc)
    # an interval outside the bounds: tau_M smaller than what the file has
    data["sampling"] = {"tau_m": 0.01, "tau_M": 0.05, "schedule": "rec.csv"}
    with pytest.raises(ScheduleError, match=r"link \(\d+, \d+\): interval .* outside"):
        simulate(parse_scenario(data, base=tmp_path))


def test_recorded_round_trip_is_bit_exact(tmp_path):
    net = load_example("thesis-fig-2.3")
    sched = random_schedule(links_of(net), 0.01, 0.1, 2.0, 5)
    sched.to_csv(tmp_path / "rec.csv")
    data = yaml.safe_load(ISSUE_EXAMPLE)
    data.update(duration=2.0, sampling={"tau_m": 0.01, "tau_M": 0.1, "schedule": "rec.csv"})
    recorded = simulate(parse_scenario(data, base=tmp_path))
    data["sampling"] = {"tau_m": 0.01, "tau_M": 0.1, "seed": 5}
    generated = simulate(parse_scenario(data))
    assert np.array_equal(recorded.r, generated.r)
    assert np.array_equal(recorded.v_hat, generated.v_hat)


def test_seed_override(tmp_path):
    a = load_example_scenario("thesis-fig-2.8", seed=9)
    b = load_example_scenario("thesis-fig-2.8")
    assert a.seed == 9 and not np.array_equal(a.r_init, b.r_init)


@pytest.mark.parametrize("name", scenario_names())
def test_every_embedded_scenario_loads(name):
    sc = resolve_scenario(name)
    assert sc.name == name and sc.thesis.get("figures")
    assert sc.duration > 0 and sc.gains.theta > 0


def test_weights_match_the_control_law(fig23):
    w = links_and_weights(fig23)
    # follower 5: receives from 4 and the leader -> w(5,5) = 2, w(5,4) = w(5,0) = -1
    assert w[(5, 5)] == 2 and w[(5, 4)] == -1 and w[(5, 0)] == -1
    assert sum(1 for (i, j) in w if i == j) == 10 and len(w) == 24


def test_leader_closed_forms_against_quadrature():
    from scipy.integrate import solve_ivp

    for leader in (LeaderInput.constant([0.3]), LeaderInput.sinusoid(0.0625, 0.25, 0.4)):
        t = np.linspace(0, 20, 41)
        r, v = leader.trajectory(t, [1.0], [2.0])
        sol = solve_ivp(lambda s, y: [y[1], leader(s, 1)[0]], (0, 20), [1.0, 2.0], t_eval=t,
                        rtol=1e-12, atol=1e-12)
        assert np.allclose(r[:, 0], sol.y[0], rtol=1e-9, atol=1e-9)
        assert np.allclose(v[:, 0], sol.y[1], rtol=1e-9, atol=1e-9)


def test_callable_leader_input_matches_closed_form():
    net = load_example("thesis-fig-2.3")
    base = load_example_scenario("thesis-fig-2.12").with_changes(duration=3.0)
    fn = LeaderInput.callable(lambda t: np.array([0.0625 * np.sin(0.25 * t)]), 0.0625)
    a = simulate(base)
    b = simulate(base.with_changes(leader_input=fn))
    assert net.N == a.N
    # the callable's leader is integrated at rtol 1e-12: agreement far below 1e-8
    assert np.abs(a.r - b.r).max() < 1e-8 * np.abs(a.r).max()


def test_formation_consistency_check():
    good = Formation.callable(lambda t: np.full((2, 1), t**2), lambda t: np.full((2, 1), 2 * t))
    good.check_consistency(2, 1, 10.0)
    bad = Formation.callable(lambda t: np.full((2, 1), t**2), lambda t: np.full((2, 1), t))
    with pytest.raises(ScenarioError, match="not the derivative"):
        bad.check_consistency(2, 1, 10.0)


def test_lyapunov_derivatives_match_finite_differences():
    sc = load_example_scenario("thesis-fig-2.12").with_changes(duration=1.5, output_dt=1e-4)
    res = simulate(sc)
    thm = theorem24(sc.network, 0.1, delta0=sc.delta0)
    S = lyapunov_series(res, thm.omega.omega)
    events = res.schedule.events()[0]
    t = res.t
    away = np.min(np.abs(t[:, None] - events[None, :]), axis=1) > 3e-4
    for V, dV in ((S.Vc, S.dVc), (S.Vo, S.dVo)):
        fd = np.gradient(V, t)
        # central differences: error O(dt^2 |V'''|); 1e-4 s steps give about 1e-6 relative
        assert np.max(np.abs(fd[away] - dV[away])) < 1e-4 * np.max(np.abs(dV[away]))
    assert np.all(S.Vc >= 0) and np.all(S.Vo >= 0)
    # the delay integral over [t - tau_M, t] of sqrt(V_o), checked at one instant
    k = np.searchsorted(t, 1.2)
    window = (t >= t[k] - 0.1) & (t <= t[k])
    assert S.delay_integral[k] == pytest.approx(np.trapezoid(np.sqrt(S.Vo[window]), t[window]),
                                                rel=1e-3)


def test_bound_2_23_right_hand_side(fig23_result):
    """The claimed right-hand side, recomputed from (A.40), (A.44), (A.46), (A.51)-(A.52)."""
    thm = fig23_result
    sc = load_example_scenario("thesis-fig-2.12").with_changes(duration=2.0)
    res = simulate(sc)
    check = bound_2_23(res, thm)
    assert not check.applies  # the thesis's gains are far outside the certified region
    S = lyapunov_series(res, thm.omega.omega)
    theta, lam = 13.0, 1.2
    eps = lam / theta
    v = thm.values
    W0 = np.sqrt(S.Vc[0]) + eps**1.5 * theta**2 * np.sqrt(S.Vo[0])
    # corrected (A.40) (E-step5-k); (A.45) needs no correction for lambda >= 1 (E-A.45)
    k = (v["k2_bar"] + np.sqrt(eps) * v["k6"]) * eps * theta * 0.0625
    sigma = lam / 8
    alpha = (W0 - k / sigma) / (lam * v["l1"])
    beta = 8 * (v["k2_bar"] + np.sqrt(eps) * v["k6"]) / v["l1"]
    rhs = alpha * np.exp(-lam * res.t / 8) + beta * 0.0625 / lam
    assert np.allclose(check.claimed, rhs, rtol=1e-12)
    assert np.allclose(check.observed, res.total_tracking_error(), rtol=0)


def test_bound_2_23_as_printed_fails_at_t0_when_lambda_is_below_one():
    """Regression for an erratum of Step 6: (A.45) uses lambda ||e_i|| <= ||Gamma_lambda e_i||,
    which needs lambda >= 1 (Gamma_lambda = diag(lambda^2, lambda)).  With the certified
    gains (lambda ~ 2e-10) the printed bound is violated already at t = 0."""
    net = load_example("thesis-fig-2.3")
    thm = theorem24(net, 0.1, delta0=0.0625, formulas="thesis")
    g = thm.gains
    base = load_example_scenario("thesis-fig-2.12")
    sc = base.with_changes(gains=Gains(g["theta"], g["lambda"], g["cbar"]), duration=1.0)
    res = simulate(sc)
    check = bound_2_23(res, thm)
    assert check.applies
    assert check.worst_ratio > 1.0 and check.worst_time == 0.0
    # the corrected formula set (the default) repairs it
    corrected = bound_2_23(res, theorem24(net, 0.1, delta0=0.0625))
    assert corrected.applies and corrected.worst_ratio <= 1.0


def test_validate_statistics_do_not_depend_on_jobs(fig23):
    gains = Gains(13, 1.2, 1.0)
    one = validate(fig23, gains, 0.1, 0.01, runs=4, duration=20.0, seed=3, jobs=1)
    two = validate(fig23, gains, 0.1, 0.01, runs=4, duration=20.0, seed=3, jobs=2)
    assert one.passed == two.passed == 4
    # exact: the same seeded runs of the same function, in this process or in workers (which
    # inherit the BLAS threading environment), so the floats are bit-identical
    assert [r["final_error"] for r in one.per_run] == [r["final_error"] for r in two.per_run]
    assert run_seeds(3, 2) == (5, 1_000_008)
    bad = validate(fig23, Gains(0.3, 1.2, 1.0), 0.1, 0.01, runs=2, duration=60.0, jobs=1)
    assert bad.passed == 0 and len(bad.failures) == 2


def test_validate_certified_gains_check_the_bound(fig23):
    thm = theorem24(fig23, 0.1)
    g = thm.gains
    gains = Gains(g["theta"], g["lambda"], g["cbar"])
    report = validate(fig23, gains, 0.1, 0.01, runs=2, duration=2.0, jobs=1,
                      bound=bound_constants(thm, gains), tolerance=1.0)
    assert report.bound["applies"]
    assert report.bound["violations"] == 0 and report.bound["worst_ratio"] <= 1
    # with the formulas as printed every run violates (2.23) at t = 0: the (A.45) erratum of
    # test_bound_2_23_as_printed_fails_at_t0_when_lambda_is_below_one
    printed = theorem24(fig23, 0.1, formulas="thesis")
    report = validate(fig23, gains, 0.1, 0.01, runs=2, duration=2.0, jobs=1,
                      bound=bound_constants(printed, gains), tolerance=1.0)
    assert report.bound["violations"] == 2 and report.bound["worst_ratio"] > 1
