"""Tests of the robot layer of Chapter 4: :mod:`sim_validate.robots` and
:mod:`sim_validate.robots.examples`.

The long closed-loop runs are simulated once per module, as batches that share one sampling
schedule (:func:`simulate_robot_batch`), and shared by several tests; their durations (40 s)
are chosen so that the whole file stays well under a minute on a 2-core machine while every
transient is over (formation errors of a few cm at the end, see the tolerances below).
"""

import math

import numpy as np
import pytest

from sim_validate.exceptions import ScenarioError
from sim_validate.model import Gains
from sim_validate.plots import write_robot_plots
from sim_validate.robots import (
    OMEGA_MAX,
    V_MAX,
    RobotScenario,
    collision_predicted,
    compare_collision_modes,
    cone_angles,
    desired_heading,
    desired_speed,
    extra_path_length,
    integrate_unicycle,
    path_deviation,
    simulate_robot_batch,
    simulate_robots,
    unicycle_arc,
    unicycle_rhs,
    wrap_angle,
)
from sim_validate.robots.examples import (
    SEC_4_10_POSITIONS,
    SEC_4_11_POSITIONS,
    SQUARE_OFFSETS,
    describe_robot_scenario,
    load_robot_scenario,
    robot_scenario_names,
)
from sim_validate.signals import Formation
from synth.graph import Network

#: Simulated time of the long runs (s).
T_LONG = 40.0
#: Tolerance on the final formation error ||r_i - f_i,r - r_0|| of the §4.10 runs (m).
FORMATION_TOL = 0.2
#: Tolerance on the limits |v| <= v_max, |ω| <= ω_max.
LIMIT_TOL = 1e-9

SEC_4_10 = ["thesis-sec-4.10-triangle-static", "thesis-sec-4.10-triangle-moving",
            "thesis-sec-4.10-circle-static", "thesis-sec-4.10-circle-moving"]
SEC_4_11_CASES = ["thesis-sec-4.11-square-moving", "thesis-sec-4.11-circle-moving"]


def _single_robot(heading, leader_position=(2.0, 1.0), offset=(-2.0, -1.0), **kw):
    """One follower pinned to a stationary leader (a 1-follower network)."""
    net = Network.from_edges(1, [], [1])
    return RobotScenario(net, [[0.0, 0.0]], [heading], leader_position=leader_position,
                         formation=Formation.constant([offset]), **kw)


# ---------------------------------------------------------------------- module-wide runs
@pytest.fixture(scope="module")
def sec_4_10_runs():
    scenarios = [load_robot_scenario(name, duration=T_LONG) for name in SEC_4_10]
    return dict(zip(SEC_4_10, simulate_robot_batch(scenarios)))


@pytest.fixture(scope="module")
def sec_4_11_runs():
    """For each case: the runs without repulsion, with plain APF and with the cone."""
    scenarios, keys = [], []
    for name in SEC_4_11_CASES:
        for mode in ("none", "apf", "cone"):
            scenarios.append(load_robot_scenario(name, duration=T_LONG, collision=mode))
            keys.append((name, mode))
    return dict(zip(keys, simulate_robot_batch(scenarios)))


@pytest.fixture(scope="module")
def sec_4_7_runs():
    names = ["thesis-sec-4.7", "thesis-sec-4.7-ramp"]
    return dict(zip(names, simulate_robot_batch(
        [load_robot_scenario(name, duration=T_LONG) for name in names])))


# ---------------------------------------------------------------------- kinematics (4.4)
@pytest.mark.parametrize("v, omega", [(1.0, 0.5), (0.8, -2.0), (0.3, 0.0), (-0.6, 1.3)])
def test_unicycle_matches_circle_arc(v, omega):
    t = np.linspace(0.0, 10.0, 41)
    q0 = [1.0, -2.0, 0.4]
    q = integrate_unicycle(q0, v, omega, t)
    assert np.allclose(q, unicycle_arc(q0, v, omega, t), rtol=0, atol=1e-8)
    # the nonholonomic constraint (4.2): ṙ_x sin φ - ṙ_y cos φ = 0
    dq = unicycle_rhs(q, v, omega)
    assert np.abs(dq[:, 0] * np.sin(q[:, 2]) - dq[:, 1] * np.cos(q[:, 2])).max() < 1e-15


def test_unicycle_arc_radius():
    q = unicycle_arc([0.0, 0.0, 0.0], 2.0, 0.5, np.linspace(0, 4 * np.pi, 50))
    assert np.allclose(np.hypot(q[:, 0], q[:, 1] - 4.0), 4.0, atol=1e-12)  # radius v/ω


# ---------------------------------------------------------------------- velocity cone
def test_cone_head_on_predicts_collision():
    beta, alpha = cone_angles([0, 0], [4, 0], [1, 0], [-1, 0], 0.5)
    assert beta == pytest.approx(0.0, abs=1e-15)
    assert alpha == pytest.approx(math.asin(2 * 0.5 / 4.0), rel=1e-15)  # (4.8)
    assert collision_predicted([0, 0], [4, 0], [1, 0], [-1, 0], 0.5)


def test_cone_moving_apart_predicts_nothing():
    beta, _ = cone_angles([0, 0], [4, 0], [-1, 0], [1, 0], 0.5)
    assert abs(beta) == pytest.approx(math.pi, rel=1e-15)
    assert not collision_predicted([0, 0], [4, 0], [-1, 0], [1, 0], 0.5)
    # robots that keep their distance: zero relative velocity
    assert not collision_predicted([0, 0], [4, 0], [1, 1], [1, 1], 0.5)


@pytest.mark.parametrize("d", [1.5, 2.5, 4.0])
def test_cone_is_tight_at_alpha(d):
    """Predicted just inside the cone half-angle α = arcsin(2r/d), not just outside."""
    r = 0.5
    alpha = math.asin(2 * r / d)
    for delta, expected in ((1e-9, True), (-1e-9, False)):
        angle = math.pi + alpha - delta  # direction of v_j - v_i; r_i - r_j points at π
        v_j = [math.cos(angle), math.sin(angle)]
        assert bool(collision_predicted([0, 0], [d, 0], [0, 0], v_j, r)) is expected


def test_cone_means_closest_approach_below_2r():
    """For approaching pairs, |β| <= α iff the straight relative path passes within 2r."""
    rng = np.random.default_rng(7)
    r = 0.5
    r_i = rng.uniform(-5, 5, (2000, 2))
    r_j = r_i + rng.uniform(1.2, 3.0, (2000, 1)) * np.exp(1j * rng.uniform(-np.pi, np.pi, (
        2000, 1))).view(float).reshape(2000, 2)
    v_i = rng.normal(size=(2000, 2))
    v_j = rng.normal(size=(2000, 2))
    beta, _ = cone_angles(r_i, r_j, v_i, v_j, r)
    d = np.linalg.norm(r_i - r_j, axis=1)
    approaching = np.cos(beta) > 0
    passes_within = d * np.abs(np.sin(beta)) <= 2 * r
    predicted = collision_predicted(r_i, r_j, v_i, v_j, r)
    # the two sides are decided along different floating-point paths (the cone gate vs this
    # closed form), so compare them only away from the boundaries, where rounding (~1e-15)
    # cannot flip a case: a band of 1e-9 (these seeded samples are all >= 5e-4 away, so the
    # band excludes none of them; it keeps the test sound for other seeds and sizes)
    clear = (np.abs(d * np.abs(np.sin(beta)) - 2 * r) > 1e-9) & (np.abs(np.cos(beta)) > 1e-9)
    assert clear.sum() >= 1990
    assert np.array_equal(predicted[approaching & clear], passes_within[approaching & clear])
    assert not predicted[~approaching & clear].any()


def test_cone_inside_contact_distance():
    _, alpha = cone_angles([0, 0], [0.8, 0], [0, 0], [-1, 0], 0.5)
    assert alpha == pytest.approx(math.pi / 2)  # min(1, 2r/d) = 1 for d < 2r


# ---------------------------------------------------------------------- heading and speed
def test_wrap_angle():
    a = wrap_angle([3 * np.pi / 2, -3 * np.pi / 2, 0.25, 2 * np.pi + 0.1])
    assert np.allclose(a, [-np.pi / 2, np.pi / 2, 0.25, 0.1], atol=1e-15)


def test_desired_heading_uses_atan2_y_x_and_keeps_last_at_rest():
    # (4.5) with the standard argument order: v_d along +y is heading π/2, not 0
    assert desired_heading([0.0, 1e3], 0.0) == pytest.approx(np.pi / 2, abs=1e-4)
    assert desired_heading([1e3, 0.0], 2.0) == pytest.approx(0.0, abs=1e-4)
    # Remark 44: zero desired speed keeps the last heading, exactly
    assert desired_heading([0.0, 0.0], 0.7) == 0.7


def test_desired_speed_laws():
    vd = [[0.3, 0.4], [3.0, 4.0], [0.3, 0.4]]
    # ||(0.3, 0.4)|| of the binary neighbours of 0.3 and 0.4: 0.5 to a few ulps (rel 1e-15);
    # the 1.0 is the clamp to v_max, exact
    assert desired_speed(vd, [0.0, 0.0, np.pi], law="norm").tolist() == pytest.approx(
        [0.5, 1.0, 0.5], rel=1e-15)
    assert np.allclose(desired_speed(vd, [0.0, np.arctan2(4, 3), np.pi]), [0.3, 1.0, 0.0])


def test_zero_desired_speed_keeps_heading():
    """Remark 44: a robot at rest on its slot does not turn (no spinning)."""
    res = simulate_robots(_single_robot(0.7, duration=5.0))
    assert res.success
    assert np.abs(res.headings[:, 1] - 0.7).max() < 1e-12
    assert np.abs(res.turn_rates[:, 1]).max() < 1e-12
    assert np.abs(res.positions[:, 1]).max() < 1e-12


def test_heading_error_is_wrapped():
    """Heading 3.0 rad, target direction -3.0027 rad: the short way is +0.28 rad (through π)."""
    sc = _single_robot(3.0, leader_position=(-10.0, -1.4), offset=(0.0, 0.0), duration=1.5,
                       output_dt=0.05, heading_estimate="true")
    res = simulate_robots(sc)
    k = np.searchsorted(res.t, 0.2)
    assert np.all(res.turn_rates[1:k, 1] > 0)  # turns counter-clockwise, not by -6 rad
    assert res.headings[-1, 1] < 0  # crossed π: wrapped heading went from 3.0 to about -3.0
    assert abs(wrap_angle(res.headings[-1, 1] - math.atan2(-1.4, -10.0))) < 0.1


# ---------------------------------------------------------------------- limits
def _all_runs(*groups):
    for group in groups:
        yield from group.values()


def test_speed_and_turn_rate_limits(sec_4_10_runs, sec_4_11_runs, sec_4_7_runs):
    for res in _all_runs(sec_4_10_runs, sec_4_11_runs, sec_4_7_runs):
        sc = res.scenario
        assert res.success, res.message
        assert np.abs(res.speeds[:, 1:]).max() <= sc.v_max + LIMIT_TOL
        assert np.abs(res.turn_rates[:, 1:]).max() <= sc.omega_max + LIMIT_TOL
        speed_d = np.linalg.norm(res.desired_velocities, axis=2)
        assert speed_d.max() <= sc.v_max + LIMIT_TOL  # anti-windup of v_d
        if sc.motion == "planar":
            assert res.speeds[:, 1:].min() >= 0.0  # the projection law never reverses
    assert sc.v_max == V_MAX and sc.omega_max == OMEGA_MAX


# ---------------------------------------------------------------------- §4.7 and §4.10
def test_sec_4_7_reduces_to_1d_consensus(sec_4_7_runs):
    for res in sec_4_7_runs.values():
        assert np.array_equal(res.positions[:, 1:, 1], np.broadcast_to([1.0, 2.0], (
            res.t.size, 2)))  # the lanes y are kept exactly
        assert np.all(res.headings == 0) and np.all(res.turn_rates == 0)
        assert res.final_formation_error < 0.01  # x-consensus error (m)


@pytest.mark.parametrize("name", SEC_4_10)
def test_sec_4_10_formation_converges(sec_4_10_runs, name):
    res = sec_4_10_runs[name]
    assert res.success, res.message
    assert res.formation_errors[0].max() > 3.0  # starts far from the formation
    assert res.final_formation_error < FORMATION_TOL
    assert res.closest_approach[0] > 1.0  # no pair of robots closer than 1 m


def test_sec_4_10_moving_leader_is_tracked(sec_4_10_runs):
    res = sec_4_10_runs["thesis-sec-4.10-triangle-moving"]
    heading = np.arctan2(*np.diff(res.positions[-2:, 0], axis=0)[0][::-1])
    assert heading == pytest.approx(math.radians(20.0), abs=1e-9)
    assert np.allclose(res.speeds[-20:, 1:], 0.15, atol=0.02)  # followers move with it


# ---------------------------------------------------------------------- §4.11
@pytest.mark.parametrize("name", SEC_4_11_CASES)
def test_cone_reduces_path_deviation(sec_4_11_runs, name):
    """D = Σ_i ∫ ||r_i^{rep}(t) - r_i^{none}(t)|| dt: cone-gated < plain APF; also the extra
    path length Σ_i (L_i^{rep} - L_i^{none})."""
    none, apf, cone = (sec_4_11_runs[(name, mode)] for mode in ("none", "apf", "cone"))
    d_apf, d_cone = path_deviation(apf, none).sum(), path_deviation(cone, none).sum()
    assert 0 <= d_cone < d_apf
    assert extra_path_length(cone, none).sum() < extra_path_length(apf, none).sum()
    # the gate: repulsion acts at fewer output instants with the cone
    active = [np.mean(np.abs(r.repulsion).sum(axis=(1, 2)) > 0) for r in (apf, cone)]
    assert active[1] < active[0]


@pytest.mark.parametrize("name", SEC_4_11_CASES)
def test_repulsion_keeps_distance_above_2r(sec_4_11_runs, name):
    for mode in ("apf", "cone"):
        res = sec_4_11_runs[(name, mode)]
        sc = res.scenario
        assert res.closest_approach[0] > 2 * sc.r, (mode, res.closest_approach)
        assert res.final_formation_error < 0.5


def test_circle_needs_collision_avoidance(sec_4_11_runs):
    """Without repulsion the circle run brings robot 3 within 2r of the leader."""
    res = sec_4_11_runs[("thesis-sec-4.11-circle-moving", "none")]
    assert res.closest_approach[0] < 2 * res.scenario.r


def test_compare_collision_modes_matches_batch():
    sc = load_robot_scenario("thesis-sec-4.11-square-moving", duration=6.0)
    runs = compare_collision_modes(sc)
    assert list(runs) == ["none", "apf", "cone"]
    dev = runs["apf"].path_deviation[-1].sum()
    assert dev == pytest.approx(path_deviation(runs["apf"], runs["none"]).sum(), rel=1e-12)
    assert dev > 0
    assert runs["none"].path_deviation is None


# ---------------------------------------------------------------------- integration accuracy
def test_rk4_matches_dop853_with_repulsion():
    """The RK4 scheme against solve_ivp DOP853 (rtol 1e-10) over 1 s with active repulsion."""
    positions = np.array(SEC_4_11_POSITIONS)
    positions[3] = (-5.0, 2.0)  # robots 2 and 4 start 2 m apart, inside R = 3 m
    sc = load_robot_scenario("thesis-sec-4.11-square-moving-apf", duration=1.0,
                             initial_positions=positions)
    ref = simulate_robots(sc.replace(method="dop853"))
    coarse = simulate_robots(sc)  # max_step = 0.01 s
    fine = simulate_robots(sc.replace(max_step=0.0025))
    assert np.abs(coarse.accelerations).max() == pytest.approx(sc.a_max)  # ||u|| saturated
    # measured: 6.8e-4 m at the default step, 3.4e-6 m at a quarter of it
    assert np.abs(coarse.positions - ref.positions).max() < 2e-3
    assert np.abs(fine.positions - ref.positions).max() < 2e-5
    assert np.abs(wrap_angle(fine.headings - ref.headings)).max() < 1e-4


def test_batch_rows_do_not_interact():
    sc = load_robot_scenario("thesis-sec-4.10-circle-moving", duration=2.0)
    other = sc.replace(leader_speed=0.0, formation=Formation.constant(SQUARE_OFFSETS[:3]))
    single = simulate_robots(sc)
    batched = simulate_robot_batch([sc, other])[0]
    assert np.allclose(single.positions, batched.positions, rtol=0, atol=1e-12)
    assert np.allclose(single.headings, batched.headings, rtol=0, atol=1e-12)


def test_divergence_is_reported_not_raised():
    """θ = 1000 makes RK4 unstable (2θh = 20); the run stops, its batch sibling goes on."""
    good = load_robot_scenario("thesis-sec-4.10-triangle-static", duration=2.0)
    bad = good.replace(gains=Gains(1000.0, 0.4, 1.0), name="unstable")
    res_good, res_bad = simulate_robot_batch([good, bad])
    assert not res_bad.success and res_bad.status == "diverged"
    assert res_bad.message.startswith("diverged at t = ")
    assert res_bad.diverged_at < 2.0 and res_bad.t[-1] <= res_bad.diverged_at
    assert res_good.success and res_good.t[-1] == 2.0
    alone = simulate_robots(good)
    assert np.allclose(res_good.positions, alone.positions, rtol=0, atol=1e-9)


# ---------------------------------------------------------------------- scenarios and input
def test_scenario_registry():
    names = robot_scenario_names()
    assert len(names) == 14 and len(set(names)) == 14
    for name in names:
        sc = load_robot_scenario(name, seed=5)
        assert sc.name == name and sc.seed == 5 and sc.tau_m == 0.01 and sc.tau_M == 0.1
        assert "(§4." in describe_robot_scenario(name)
    sc = load_robot_scenario("thesis-sec-4.10-triangle-moving")
    assert np.array_equal(sc.initial_positions, SEC_4_10_POSITIONS)
    assert sc.leader_speed == 0.15 and sc.leader_heading == pytest.approx(math.radians(20))
    sc = load_robot_scenario("thesis-sec-4.11-circle-moving-apf")
    assert (sc.collision, sc.R, sc.r, sc.N) == ("apf", 3.0, 0.5, 4)
    assert sc.formation.params["radius"] == 4.0 and sc.formation.params["rate"] == 0.1


def _base(**kw):
    return RobotScenario("thesis-sec-4.10", SEC_4_10_POSITIONS, [0.0, 0.0, 0.0], **kw)


@pytest.mark.parametrize("kw, match", [
    (dict(R=1.0, r=0.5), r"need R > 2r .*R = 1, r = 0.5"),
    (dict(R=0.9, r=0.5), r"need R > 2r"),
    (dict(r=-0.5), r"safety radius r must be finite and > 0, got -0.5"),
    (dict(R=-3.0), r"detection radius R must be finite and > 0"),
    (dict(collision="potential"), r"unknown collision mode 'potential' \(valid: none, apf"),
    (dict(tau_m=0.1, tau_M=0.1), r"tau_m must be < tau_M"),
    (dict(initial_speeds=[0.0, 2.0, 0.0]), r"initial speed of robot 2 is 2 m/s, above v_max"),
    (dict(motion="x-only"), None),
    (dict(v_max=0.0), r"v_max must be > 0"),
    (dict(leader_position=[0.0]), r"leader_position must have shape \(2,\)"),
    (dict(formation=Formation.constant(SQUARE_OFFSETS)), r"formation offsets have shape"),
])
def test_bad_input(kw, match):
    if kw.get("motion") == "x-only":
        with pytest.raises(ScenarioError, match=r"motion 'x-only' needs heading 0, robot 1"):
            RobotScenario("thesis-sec-4.10", SEC_4_10_POSITIONS, [0.3, 0.0, 0.0], **kw)
        return
    with pytest.raises(ScenarioError, match=match):
        _base(**kw)


def test_bad_input_shapes_and_names():
    with pytest.raises(ScenarioError, match=r"initial_positions \(3 followers\) must have shape"):
        RobotScenario("thesis-sec-4.10", [[0.0, 0.0]], [0.0, 0.0, 0.0])
    with pytest.raises(ScenarioError, match=r"graph: .*no-such-graph"):
        RobotScenario("no-such-graph", [[0.0, 0.0]], [0.0])
    with pytest.raises(ScenarioError, match=r"unknown robot scenario 'thesis-sec-9' \(valid: "
                                            r"thesis-sec-4.7, "):
        load_robot_scenario("thesis-sec-9")
    with pytest.raises(ScenarioError, match=r"robot scenario 'thesis-sec-4.7'"):
        load_robot_scenario("thesis-sec-4.7", no_such_field=1)
    with pytest.raises(ValueError, match=r"unknown method 'euler' \(valid: rk4, dop853\)"):
        load_robot_scenario("thesis-sec-4.7", method="euler")
    sc = load_robot_scenario("thesis-sec-4.10-triangle-static", duration=1.0)
    with pytest.raises(ScenarioError, match=r"has seed = 1, .* has 0 \(must be shared\)"):
        simulate_robot_batch([sc, sc.replace(seed=1)])


# ---------------------------------------------------------------------- plots
def test_write_robot_plots(tmp_path):
    res = simulate_robots(load_robot_scenario("thesis-sec-4.11-square-apf", duration=2.0))
    paths = write_robot_plots(res, tmp_path, prefix="sq-")
    assert [p.name for p in paths] == ["sq-plane.png", "sq-formation_errors.png",
                                       "sq-distances.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------- distance lower bound
def test_distance_lower_bound_is_exact_for_a_straight_passage():
    """Relative motion r_ab(t) = (t - 1/2, 1) on [0, 1]: the end distances are sqrt(5/4), the
    true minimum 1 at t = 1/2.  With V = 1 (the relative speed) and A = 0, the bound
    sqrt(5/4 - 2 V² h²/8) = 1 is attained: the g'' bound 2V² is exact for straight motion."""
    from sim_validate.robots.simulation import _distance_lower_bound

    d = np.full((1, 1), math.sqrt(1.25))
    V, A = np.ones((1, 1)), np.zeros((1, 1))
    assert _distance_lower_bound(d, d, 1.0, V, A)[0] == pytest.approx(1.0, rel=1e-15)
    # an infinite bound (no limit) gives no bound, a positive A a smaller one
    assert np.isnan(_distance_lower_bound(d, d, 1.0, V, np.full((1, 1), np.inf))[0])
    assert _distance_lower_bound(d, d, 1.0, V, np.ones((1, 1)))[0] < 1.0


def test_distance_lower_bound_holds_on_circular_motion():
    """Two robots on circles (speeds 1 m/s, turn rate 0.8 rad/s, so accelerations 0.8 m/s²),
    sampled every 0.05 s: the bound is below the true minimum on a 100x finer grid and
    within G h²/8 of it."""
    from sim_validate.robots.simulation import _distance_lower_bound

    def positions(t):
        a = np.stack([np.cos(0.8 * t), np.sin(0.8 * t)], -1) / 0.8
        b = np.stack([3.0 - np.cos(0.8 * t), np.sin(0.8 * t)], -1) / 0.8
        return np.linalg.norm(a - b, axis=-1)

    t = np.arange(0.0, 8.0 + 1e-12, 0.05)
    d = positions(t)
    V, A = np.full((1, 1), 2.0), np.full((1, 1), 1.6)
    bounds = [_distance_lower_bound(d[k:k + 1, None], d[k + 1:k + 2, None], 0.05, V, A)[0]
              for k in range(t.size - 1)]
    true_min = positions(np.linspace(0.0, 8.0, 80001)).min()
    assert min(bounds) <= true_min
    G = 2 * 2.0**2 + 2 * d.max() * 1.6
    assert true_min - min(bounds) < G * 0.05**2 / 8 / (2 * true_min) * 1.01 + 1e-12


@pytest.mark.parametrize("name", SEC_4_11_CASES)
def test_closest_approach_lower_bound(sec_4_11_runs, name):
    for mode in ("none", "apf", "cone"):
        res = sec_4_11_runs[(name, mode)]
        bound, closest = res.closest_approach_lower_bound, res.closest_approach[0]
        # below every recorded distance, and tight: breakpoints are ms apart (G h²/8 ~ 1e-3).
        # bound <= closest is exact: both come from the same breakpoint distances, the bound as
        # sqrt(max(0, d² - G h²/8)) <= d.  closest and res.distances are the same geometric
        # quantity along two floating-point paths (complex abs of the batch state vs
        # pairwise_distances of the collected planar positions), each rounded to a few ulps of
        # the coordinates' magnitude (~1e-15 relative): they may differ in the last bits
        # (1.000234073323656 vs 1.0002340733236559 on thesis-sec-4.11-circle-moving).
        # Tolerance 1e-12 relative to the larger of the distance and the coordinates: ~1000x
        # that rounding, 1e9x below the bound's tightness 5e-3, so it hides no real gap.
        tol = 1e-12 * max(closest, float(np.abs(res.positions).max()))
        assert bound <= closest <= res.distances.min() + tol, (mode, closest, tol)
        assert closest - bound < 5e-3, (mode, closest, bound)
        assert res.summary()["min_distance_lower_bound"] == bound  # the same float, copied


# ---------------------------------------------------------------------- the CLI
def test_cli_lists_and_prints_robot_scenarios(capsys):
    import json

    from sim_validate.cli import main

    assert main(["examples", "--json"]) == 0
    rows = {row["name"]: row for row in json.loads(capsys.readouterr().out)}
    assert set(robot_scenario_names()) <= set(rows)
    assert rows["thesis-sec-4.11-circle"]["kind"] == "unicycle robots"
    assert rows["thesis-sec-4.11-circle"]["graph"] == ["thesis-sec-4.11"]
    assert main(["examples", "thesis-sec-4.10-triangle-static"]) == 0
    text = capsys.readouterr().out
    assert "source: §4.10, Figure 4.19" in text and "pid: [1.6, 0.3, 0.6]" in text


def test_cli_runs_a_robot_scenario_with_the_comparison(tmp_path, capsys):
    import json

    from sim_validate.cli import main

    out = tmp_path / "square"
    traj = tmp_path / "square.csv"
    code = main(["run", "thesis-sec-4.11-square-moving", "--duration", "6", "--out", str(out),
                 "--json", "--trajectory", str(traj)])
    s = json.loads(capsys.readouterr().out)
    assert code == 0 and s["status"] == "success" and s["limits_respected"]
    assert s["collision_mode"] == "cone" and set(s["comparison"]) == {"none", "apf", "cone"}
    # the comparison's cone run is the main run (the same result object: exact)
    assert s["comparison"]["cone"]["min_distance"] == s["min_distance"]
    assert s["contact_excluded"] and s["min_distance_lower_bound"] > 2 * s["r"]
    assert s["comparison"]["apf"]["path_deviation"] > 0
    names = {p.rsplit("/", 1)[-1] for p in s["written"]}
    assert {"plane.png", "formation_errors.png", "distances.png", "summary.json"} <= names
    assert json.loads((out / "summary.json").read_text())["scenario"] == s["scenario"]
    rows = traj.read_text().splitlines()
    assert rows[0] == "t,agent,x,y,heading,speed,turn_rate"
    assert len(rows) == 1 + 61 * 5  # 0.1 s output step over 6 s, leader + 4 robots


def test_cli_robot_errors(capsys):
    from sim_validate.cli import main

    assert main(["run", "thesis-sec-4.7", "--method", "ode"]) == 2
    assert "--method does not apply to thesis-sec-4.7" in capsys.readouterr().err
    assert main(["run", "thesis-fig-2.8", "--no-compare"]) == 2
    assert "--no-compare applies to the robot scenarios" in capsys.readouterr().err
    assert main(["run", "thesis-sec-4.99"]) == 2
    err = capsys.readouterr().err
    assert "thesis-sec-4.99" in err and "thesis-sec-4.11-circle" in err


def test_doctests():
    """The examples in the docstrings of both modules run and print what they show."""
    import doctest

    from sim_validate import robots
    from sim_validate.robots import examples as robot_scenarios
    from sim_validate.robots import kinematics, loop, result, scenario, settings, simulation

    tried = {}
    for module in (robots, kinematics, loop, result, scenario, settings, simulation,
                   robot_scenarios):
        failures, tried[module.__name__] = doctest.testmod(module)
        assert failures == 0, module.__name__
    assert tried["sim_validate.robots.examples"] > 0
    assert sum(n for name, n in tried.items() if name.startswith("sim_validate.robots")) > 0
