"""Collision avoidance end to end: the ``collision`` section, the fast repulsive loop, the
certified minimum distance and the §3.3.3 scenarios.

* the embedded scenarios of §3.3.3 (square and circle, each with a static leader and with the
  leader input (0.03, 0.02) m/s^2; 60 s each): with the repulsion (3.15) the minimum distance and
  its certified lower bound stay above 2r; without it (3.7 alone) agents come closer than 2r;
  the final formation error of the static-leader runs is below 1e-5 m;
* the fast integrator (exact flow where no pair can be within R, DOP853 elsewhere) against the
  reference ``solve_ivp`` path with the repulsion (``method="ode"``);
* the certificate against a fine resampling of the trajectory around the minimum;
* Assumption 40 and radii errors in scenario files, ``force: true``, the CLI summary and exit
  statuses.
"""

import json

import numpy as np
import pytest
import yaml

from sim_validate.cli import main
from sim_validate.collision import (
    CollisionSettings,
    gradient,
    pairwise_distances,
    repulsion,
    run_loop,
    total_potential,
)
from sim_validate.collision.loop import _outputs
from sim_validate.collision.pairs import _Pairs
from sim_validate.exact import _agent_flow, _link_flow
from sim_validate.exact import flow_coefficients as _flow_coefficients
from sim_validate.examples import load_example_scenario, scenario_names, scenario_text
from sim_validate.exceptions import ScenarioError
from sim_validate.model import LoopModel
from sim_validate.scenario import parse_scenario
from sim_validate.simulate import build_schedule, simulate

R, r = 2.0, 0.25
SQUARE_STATIC = "thesis-fig-3.20-square-static"
SQUARE_INPUT = "thesis-fig-3.24-square-input"
CIRCLE_STATIC = "thesis-fig-3.26-circle-static"
CIRCLE_INPUT = "thesis-fig-3.28-circle-input"
WITH_REPULSION = [SQUARE_STATIC, SQUARE_INPUT, CIRCLE_STATIC, CIRCLE_INPUT]
#: Final position error (max over followers, m) of the static-leader runs after 60 s: the
#: formation error decays like exp(-0.34 t) (about 1e-7 m at 60 s); the tolerance leaves 100x.
FINAL_ERROR_TOL = 1e-5
#: Fast integrator against the reference path: max |Δx| / problem scale.  Both are accurate to
#: about 1e-10 relative (the reference's own error, by tightening its tolerances, is ~1e-10 on
#: these runs); 1e-7 is a generous but meaningful margin (the brief asks for < 1e-6).
REFERENCE_RTOL = 1e-7
#: Simulated time of the reference comparisons (every close encounter starts before 1 s).
REFERENCE_DURATION = 3.0
#: The certificate's distances (``np.linalg.norm`` of incidence products of the piece-end
#: states) and the sampled ones (``pairwise_distances`` of the output positions) are the same
#: geometric quantity along different floating-point paths, each rounded to a few ulps of the
#: coordinates (|r| up to 60 m here, the leader input moving the formation: ulp ~ 7e-15).
#: 1e-12 relative to the larger of the distance and the coordinates' magnitude is ~100x that,
#: and far below every physical margin tested (>= 1.8e-6 m on these runs).
SAME_QUANTITY_RTOL = 1e-12


@pytest.fixture(scope="module")
def runs():
    """The eight embedded §3.3.3 runs (60 s), simulated once."""
    return {name: simulate(load_example_scenario(name))
            for name in WITH_REPULSION + [n + "-no-repulsion" for n in WITH_REPULSION]}


def _sampled_min(result):
    d, _ = pairwise_distances(result.r)
    return float(d.min())


def _same_quantity_tol(result, distance):
    """Rounding allowance between two computations of one distance (SAME_QUANTITY_RTOL)."""
    return SAME_QUANTITY_RTOL * max(distance, float(np.nanmax(np.abs(result.r))))


# ------------------------------------------------------------------ the embedded scenarios
def test_embedded_scenarios_are_listed():
    names = set(scenario_names())
    for name in WITH_REPULSION:
        assert {name, name + "-no-repulsion"} <= names
        for variant, repulsive in ((name, True), (name + "-no-repulsion", False)):
            sc = load_example_scenario(variant)
            assert sc.collision == CollisionSettings(R, r, repulsive, False,
                                                     sc.collision.assumption_40)
            assert sc.collision.assumption_40.holds
            assert sc.thesis["section"] == "3.3.3" and sc.thesis["figures"]
            assert sc.network.name == "thesis-fig-3.18" and sc.duration == 60
            assert (sc.gains.theta, sc.gains.lam, sc.gains.cbar) == (10, 0.6, 1)
            assert (sc.tau_m, sc.tau_M) == (0.01, 0.2)
    assert "kind: constant, value: [0.03, 0.02]" in scenario_text(SQUARE_INPUT)
    circle = load_example_scenario(CIRCLE_STATIC)
    assert np.array_equal(circle.leader_r0, [3.0, 3.0])
    assert circle.formation.params["radius"] == 5 and circle.formation.params["rate"] == 0.1


@pytest.mark.parametrize("name", WITH_REPULSION)
def test_repulsion_keeps_agents_apart(runs, name):
    res = runs[name]
    e, c = res.extra, res.extra["collision"]
    assert res.method == "exact+dop853" and not res.diverged
    assert c["integrator"]["integrated_intervals"] > 0
    assert c["integrator"]["bootstrap_failures"] == 0
    assert total_potential(res.r, R, r).max() > 0  # the repulsion acted
    # the achieved minimum and its certified lower bound are above 2r = 0.5 m ...
    assert e["min_distance_lower_bound"] > 2 * r and e["min_distance"] > 2 * r
    assert c["certified_collision_free"] and not c["collided"]
    # ... the bound is tight (CERT_RTOL = 1e-9) and below every sampled distance; the first
    # inequality is exact: the certificate returns min(its bounds, the achieved minimum)
    assert 0 <= e["min_distance"] - e["min_distance_lower_bound"] <= 1e-8 * e["min_distance"]
    sampled = _sampled_min(res)
    assert e["min_distance_lower_bound"] <= sampled + _same_quantity_tol(res, sampled)
    assert sampled - e["min_distance"] < 0.01  # the samples are 0.01 s apart
    i, j = e["min_distance_pair"]
    assert 0 <= i < j <= 4 and 0 < e["min_distance_time"] < 2.0
    # the numbers of this seed (regression; 0.8831 m for the squares, 0.8996 m and 0.9008 m for
    # the circles: the leader input changes the circle's closest approach, not the square's)
    expect = {CIRCLE_STATIC: 0.899585, CIRCLE_INPUT: 0.900778}.get(name, 0.883129)
    assert e["min_distance"] == pytest.approx(expect, abs=2e-6)


@pytest.mark.parametrize("name", WITH_REPULSION)
def test_without_repulsion_agents_collide(runs, name):
    res = runs[name + "-no-repulsion"]
    e, c = res.extra, res.extra["collision"]
    assert res.method == "exact" and not res.diverged
    assert e["min_distance"] < 2 * r and c["collided"] and not c["certified_collision_free"]
    sampled = _sampled_min(res)
    # lower bound <= achieved is exact (see above); achieved vs sampled: two paths
    assert e["min_distance_lower_bound"] <= e["min_distance"] \
        <= sampled + _same_quantity_tol(res, sampled)
    assert e["min_distance"] - e["min_distance_lower_bound"] <= 1e-8
    # the certificate's own closed-form propagation reproduces the exact path
    assert c["trajectory_check"] < 1e-12
    assert c["integrator"]["integrated_intervals"] == 0


@pytest.mark.parametrize("name", [SQUARE_STATIC, CIRCLE_STATIC])
def test_final_formation_error_static_leader(runs, name):
    for variant in (name, name + "-no-repulsion"):
        s = runs[variant].summary()
        assert s["final_position_error"] < FINAL_ERROR_TOL, variant
        assert s["final_velocity_error"] < FINAL_ERROR_TOL, variant


def test_leader_input_gives_practical_tracking(runs):
    """Constant leader acceleration: only practical formation tracking (Remark 37)."""
    for name in (SQUARE_INPUT, CIRCLE_INPUT):
        for variant in (name, name + "-no-repulsion"):
            s = runs[variant].summary()
            assert 0.05 < s["final_position_error"] < 1.0, variant
        # once the transient is over the repulsion is off: both runs end in the same state
        a, b = runs[name], runs[name + "-no-repulsion"]
        assert np.abs(a.r[-1] - b.r[-1]).max() < 1e-5


# ------------------------------------------------------------------ the fast integrator
@pytest.mark.parametrize("name", WITH_REPULSION)
def test_fast_integrator_matches_reference(name):
    sc = load_example_scenario(name).with_changes(duration=REFERENCE_DURATION)
    fast = simulate(sc)
    reference = simulate(sc, method="ode")
    assert reference.method == "ode" and fast.method == "exact+dop853"
    assert fast.extra["collision"]["integrator"]["integrated_intervals"] > 0
    assert total_potential(reference.r, R, r).max() > 0
    scale = max(1.0, float(np.abs(reference.r).max()))
    for field in ("r", "v", "r_hat", "v_hat"):
        deviation = np.abs(getattr(fast, field) - getattr(reference, field)).max() / scale
        assert deviation < REFERENCE_RTOL, (field, deviation)
    # the reference has output samples only: its minimum is an upper bound of the certified one
    assert reference.extra["min_distance_lower_bound"] is None
    assert fast.extra["min_distance_lower_bound"] <= reference.extra["min_distance"] + 1e-9


def test_flow_coefficients_match_exact_module():
    rng = np.random.default_rng(1)
    state = rng.normal(size=(6, 5))
    links = rng.normal(size=(6, 3))
    for s in (1e-6, 0.013, 0.2, 1.7):
        C, (c_rv, c_rp, c_vp, q) = _flow_coefficients(s, 10.0, 0.36, 1.2)
        expect = _agent_flow(state, s, 10.0, 0.6, 1.0)
        assert np.allclose(state @ C.T, expect[:, :2], rtol=1e-14, atol=1e-14)
        link = _link_flow(links, s, 10.0)
        mine = np.stack([links[:, 0] + c_rv * links[:, 1] + c_rp * links[:, 2],
                         links[:, 1] + c_vp * links[:, 2], q * links[:, 2]], axis=1)
        assert np.allclose(mine, link, rtol=1e-14, atol=1e-14)


def test_fast_repulsion_kernel_matches_3_14():
    rng = np.random.default_rng(4)
    pairs = _Pairs(5, R, r)
    for _ in range(50):
        pos = rng.uniform(-2.0, 2.0, size=(5, 2))
        assert np.allclose(pairs.accel(pos)[1:], repulsion(pos, R, r), rtol=1e-12,
                           atol=1e-12)
    # the gradient norm bound of the bootstrap is |(3.12)| and decreasing on (2r, R)
    d = np.linspace(2 * r + 1e-3, R - 1e-3, 400)
    g = pairs.gradient_norm(d)
    exact = np.linalg.norm(gradient(np.stack([d, 0 * d], axis=1), R, r), axis=1)
    assert np.allclose(g, exact, rtol=1e-12) and np.all(np.diff(g) < 0)
    assert pairs.gradient_norm(2 * r) == np.inf and pairs.gradient_norm(R) == 0


def test_exact_intervals_never_have_a_pair_within_R():
    """Soundness of the skip test: on a fine grid, every instant of an interval propagated
    exactly has all pairs at least R apart (and the repulsion is zero there)."""
    sc = load_example_scenario(SQUARE_STATIC).with_changes(duration=4.0)
    model = LoopModel(sc.networks, sc.gains)
    schedule = build_schedule(model, sc.tau_m, sc.tau_M, sc.duration, sc.seed)
    run = run_loop(sc, model, schedule, R, r)
    t = np.linspace(0.0, 4.0, 40001)
    positions = _outputs(run, sc, t)[0]
    interval = np.clip(np.searchsorted(run.interval_t, t, side="right") - 1, 0, None)
    exact = ~run.integrated[interval]
    d, _ = pairwise_distances(positions)
    assert exact.any() and (~exact).any()
    assert d[exact].min() >= R
    assert d[~exact].min() < R  # the integrated intervals are where the pairs come close


def test_pieces_are_contiguous_and_evaluate_their_ends():
    """The certificate's pieces tile [0, T]; evaluating a piece (closed form or DOP853 dense
    output) at its ends gives the logged boundary states; the acceleration bounds are finite."""
    sc = load_example_scenario(CIRCLE_STATIC).with_changes(duration=2.0)
    model = LoopModel(sc.networks, sc.gains)
    schedule = build_schedule(model, sc.tau_m, sc.tau_M, sc.duration, sc.seed)
    run = run_loop(sc, model, schedule, R, r)
    t0 = np.array([p.t0 for p in run.pieces])
    t1 = np.array([p.t1 for p in run.pieces])
    # exact: a piece starts at the float its predecessor ends at (the same schedule instant)
    assert t0[0] == 0.0 and t1[-1] == 2.0 and np.array_equal(t0[1:], t1[:-1])
    assert run.pos.shape == (len(run.pieces) + 1, 5, 2) and np.all(np.isfinite(run.A))
    dense = [k for k, p in enumerate(run.pieces) if p.dense is not None]
    exact = [k for k, p in enumerate(run.pieces) if p.dense is None]
    assert dense and exact
    for k in dense[::7] + exact[::50]:
        for t, row in ((t0[k], k), (t1[k], k + 1)):
            pos, vel = run.state(run.pieces[k], t)
            assert np.allclose(pos, run.pos[row], rtol=0, atol=1e-12)
            assert np.allclose(vel, run.vel[row], rtol=0, atol=1e-12)


def test_certificate_against_fine_resampling():
    """The certified interval [lower bound, achieved] contains the minimum over a 1e-5 s grid
    around the closest approach, and the achieved minimum is within 1e-9 m of it."""
    sc = load_example_scenario(SQUARE_STATIC).with_changes(duration=2.0)
    coarse = simulate(sc)
    e = coarse.extra
    t_min = e["min_distance_time"]
    t = np.r_[np.arange(0.0, 2.0, 0.01), np.linspace(t_min - 0.005, t_min + 0.005, 1001)]
    fine = simulate(sc, times=np.unique(np.clip(t, 0.0, 2.0)))
    d, pairs = pairwise_distances(fine.r)
    k, p = np.unravel_index(int(np.argmin(d)), d.shape)
    assert list(pairs[p]) == e["min_distance_pair"]
    assert e["min_distance_lower_bound"] <= d.min() + _same_quantity_tol(fine, d.min())
    assert e["min_distance"] <= d.min() + 1e-12
    assert d.min() - e["min_distance"] < 1e-9  # the grid is 1e-5 s: O(1e-10) above the min
    assert fine.extra["min_distance"] == pytest.approx(e["min_distance"], abs=1e-12)


# ------------------------------------------------------------------ scenario file checks
def _square(**changes):
    data = yaml.safe_load(scenario_text(SQUARE_STATIC))
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    return data


#: Follower 3 moved to 0.9434 m from follower 2 (sqrt(0.5² + 0.8²)).
CLOSE_START = {"r": [[-8, -5.5], [-6, 0], [-5.5, 0.8], [-6, 8]],
               "v": [[0.3, 0.1], [-0.2, 0.1], [0.3, -0.1], [0.2, 0]]}


def test_assumption_40_initial_violation_is_an_error():
    with pytest.raises(ScenarioError, match=r"^bad\.yaml: Assumption 40: followers 2 and 3 start "
                       r"0\.9434 m apart, within R = 2 m \(set collision\.force: true to run "
                       r"anyway\)$") as info:
        parse_scenario(_square(initial=CLOSE_START), source="bad.yaml")
    assert info.value.exit_code == 2


@pytest.mark.parametrize("change, message", [
    ({"leader": {"r0": [-6.0, 1.0]}}, "the leader and follower 2 start 1 m apart"),
    ({"formation": {"kind": "constant", "offsets": [[6, 6], [6, -6], [-6, 6], [-6, 7.5]]}},
     r"followers 3 and 4 are 1\.5 m apart in the desired formation, within R = 2 m"),
    ({"formation": {"kind": "circular", "radius": 1.2, "rate": 0.1}},
     r"the leader and follower 1 are 1\.2 m apart in the desired formation at t = 0 s"),
    ({"formation": None}, r"the leader and follower 1 are 0 m apart in the desired formation"),
    ({"collision": {"R": 3.4}}, r"followers 3 and 4 start 3\.354 m apart, within R = 3\.4 m"),
])
def test_assumption_40_other_violations(change, message):
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(_square(**change))


def test_assumption_40_forced_run_is_flagged(tmp_path, capsys):
    data = _square(initial=CLOSE_START, collision={"force": True}, duration=1.5)
    sc = parse_scenario(data)
    a40 = sc.collision.assumption_40
    assert not a40.holds and a40.pair == (2, 3) and a40.distance == pytest.approx(0.9434, 1e-4)
    res = simulate(sc)
    flagged = res.extra["collision"]["assumption_40"]
    assert flagged["holds"] is False and flagged["pair"] == [2, 3]
    assert res.extra["min_distance_lower_bound"] > 2 * r  # the repulsion still separates them
    path = tmp_path / "forced.yaml"
    path.write_text(yaml.safe_dump(data))
    code = main(["run", str(path), "--json", "--no-plots", "--out", str(tmp_path / "o")])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0
    assert summary["assumption_40"]["holds"] is False
    assert summary["assumption_40"]["pair"] == [2, 3]
    assert summary["assumption_40"]["distance"] == pytest.approx(0.9434, rel=1e-4)
    code = main(["run", str(path), "--no-plots", "--out", str(tmp_path / "o")])
    out = capsys.readouterr().out
    assert code == 0 and "WARNING: run forced past a violated assumption: Assumption 40: " \
        "followers 2 and 3 start 0.9434 m apart" in out


@pytest.mark.parametrize("collision, message", [
    ({"R": 0.5, "r": 0.25}, r"collision: need R > 2r for the potential \(3\.11\), got R = 0\.5, "
     r"r = 0\.25 \(2r = 0\.5\)"),
    ({"R": 0.4, "r": 0.25}, "need R > 2r"),
    ({"R": 2, "r": -0.1}, "collision: safety radius r must be finite and > 0, got -0.1"),
    ({"R": -2, "r": 0.25}, "collision: detection radius R must be finite and > 0"),
    ({"R": "2", "r": 0.25}, "collision.R must be a number, got '2'"),
    ({"R": 2, "r": [0.25]}, r"collision.r must be a number, got \[0.25\]"),
    ({"R": 2, "r": 0.25, "repulsion": "yes"}, "collision.repulsion must be true or false"),
    ({"R": 2, "r": 0.25, "force": 1}, "collision.force must be true or false"),
    ({"R": 2}, "collision: missing 'r'"),
    ({"R": 2, "r": 0.25, "radius": 1}, r"collision: unknown key 'radius' \(allowed: R, force, "
     r"r, repulsion\)"),
    ([2, 0.25], "'collision' must be a mapping"),
])
def test_collision_section_errors(collision, message):
    data = _square()
    data["collision"] = collision
    with pytest.raises(ScenarioError, match=message) as info:
        parse_scenario(data, source="c.yaml")
    assert str(info.value).startswith("c.yaml: ") and "\n" not in str(info.value)


def test_collision_section_defaults_and_other_behaviour_unchanged():
    data = _square()
    data["collision"] = {"R": 2, "r": 0.25}
    sc = parse_scenario(data)
    assert sc.collision.repulsion is True and sc.collision.force is False
    plain = _square()
    del plain["collision"]
    sc_plain = parse_scenario(plain)
    assert sc_plain.collision is None
    short = sc_plain.with_changes(duration=1.0)
    res = simulate(short)
    assert res.method == "exact" and "collision" not in res.extra and res.extra == {}
    # with_changes re-checks Assumption 40
    with pytest.raises(ScenarioError, match="Assumption 40"):
        sc.with_changes(leader_r0=np.array([-6.0, 1.0]))


# ------------------------------------------------------------------ command line
def test_cli_run_json(tmp_path, capsys):
    code = main(["run", SQUARE_STATIC, "--json", "--no-plots", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0
    s = json.loads(out)
    assert s["method"] == "exact+dop853" and s["duration"] == 60.0
    assert s["min_distance"] == pytest.approx(0.883129, abs=2e-6)
    assert s["min_distance_pair"] == [3, 4] and 0 < s["min_distance_time"] < 1
    assert 2 * r < s["min_distance_lower_bound"] <= s["min_distance"]
    assert s["assumption_40"] == {"holds": True, "pair": None, "distance": None,
                                  "message": ""}
    assert s["collision"]["theorem_42"]["established"] is False
    assert s["collision"]["certified_collision_free"] is True
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["min_distance"] == s["min_distance"]  # the same float, through JSON (repr)


def test_cli_run_human_summary(tmp_path, capsys):
    code = main(["run", CIRCLE_STATIC + "-no-repulsion", "--no-plots", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0  # no repulsion: the collision is reported, not a failure
    assert "no repulsion ((3.7) alone); minimum distance 0.309959 m" in out
    assert "COLLISION (within 2r)" in out
    assert ("collision avoidance: not established by the thesis's proof (E-D.11); simulated "
            "minimum distance 0.31 m vs 2r = 0.5 m") in out


def test_cli_exit_3_when_repulsion_does_not_separate(tmp_path, capsys):
    """Forced past Assumption 40 with two followers already within 2r: (3.11) is zero there,
    so the repulsion cannot act and the run fails (exit 3)."""
    inside = {"r": [[-8, -5.5], [-6, 0], [-6, 0.3], [-6, 8]], "v": CLOSE_START["v"]}
    path = tmp_path / "inside.yaml"
    path.write_text(yaml.safe_dump(_square(initial=inside, collision={"force": True},
                                           duration=1.0)))
    code = main(["run", str(path), "--json", "--no-plots", "--out", str(tmp_path / "o")])
    s = json.loads(capsys.readouterr().out)
    assert code == 3
    assert s["min_distance"] < 2 * r and s["collision"]["collided"]
    assert s["assumption_40"]["holds"] is False
