"""The potential (3.11), its gradient (3.12)-(3.13), the repulsion (3.14) and the §3.3.3 run.

* the gradient against central finite differences and against sympy's derivative of (3.11);
* the three regions of (3.11) as printed (zero beyond R, positive on (2r, R), infinite at 2r,
  zero again below 2r);
* the antisymmetry (3.13), Newton's third law for follower-follower repulsion, and the
  repulsion as the negative gradient of the potential part of V2 (Appendix D);
* the square scenario of §3.3.3.1: without repulsion agents come closer than 2r, with (3.15)
  they do not.
"""

import doctest

import numpy as np
import pytest
import sympy as sp

import sim_validate.collision.potential_field as collision
from sim_validate.collision import (
    THESIS_R,
    THESIS_r,
    check_radii,
    gradient,
    make_repulsion,
    pairwise_distances,
    potential,
    repulsion,
    square_scenario,
    total_potential,
)
from sim_validate.exceptions import ScenarioError
from sim_validate.simulate import simulate

R, r = THESIS_R, THESIS_r
#: Simulated time of the end-to-end runs (s): every close encounter happens before 5 s.
DURATION = 15.0
#: Sampling seed of the end-to-end runs.
SEED = 2


def _points_in_region(rng, m, count, R=R, r=r):
    """Random relative positions with 2r < ||r_ij|| < R (kept 1 % away from both ends)."""
    directions = rng.normal(size=(count, m))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    distances = rng.uniform(2 * r * 1.01, R * 0.99, size=count)
    return directions * distances[:, None]


def test_doctests():
    failures, tried = doctest.testmod(collision)
    assert tried > 0 and failures == 0


@pytest.mark.parametrize("m", [1, 2, 3])
def test_gradient_matches_finite_differences(m):
    rng = np.random.default_rng(m)
    h = 1e-6
    for x in _points_in_region(rng, m, 50):
        fd = np.array([(potential(x + h * e, R, r) - potential(x - h * e, R, r)) / (2 * h)
                       for e in np.eye(m)])
        g = gradient(x, R, r)
        # central differences: truncation O(h²) (relative), rounding ~ eps q / h
        tol = 1e-6 * np.abs(g).max() + 1e-13 * potential(x, R, r) / h + 1e-9
        assert np.abs(g - fd).max() <= tol


def test_gradient_matches_sympy_derivative():
    a = sp.symbols("a0:2", real=True)
    Rs, rs = sp.symbols("R r", positive=True)
    s = a[0] ** 2 + a[1] ** 2
    q = sp.Min(0, (s - Rs**2) / (s - 4 * rs**2)) ** 2  # (3.11) with r_j = 0
    derivative = sp.lambdify((*a, Rs, rs), [sp.diff(q, x) for x in a], "numpy")
    rng = np.random.default_rng(7)
    for _ in range(40):
        r_val = rng.uniform(0.05, 1.0)
        R_val = 2 * r_val * rng.uniform(1.1, 5.0)
        x = _points_in_region(rng, 2, 1, R_val, r_val)[0]
        expect = np.array(derivative(*x, R_val, r_val), dtype=float)
        assert np.allclose(gradient(x, R_val, r_val), expect, rtol=1e-10, atol=1e-12)


def test_potential_regions():
    d = np.array([0.0, 0.1, 0.3, 0.49, 0.5, 0.5 + 1e-6, 0.51, 1.0, 1.99, 2.0, 3.0, 100.0])
    q = potential(np.stack([d, np.zeros_like(d)], axis=1), R, r)
    below, at, inside, beyond = d < 2 * r, d == 2 * r, (d > 2 * r) & (d < R), d >= R
    assert np.all(q[below] == 0)                # numerator and denominator both negative
    assert np.all(np.isinf(q[at]))              # the singularity is at 2r, not at r
    assert np.all(q[inside] > 0) and np.all(np.isfinite(q[inside]))
    assert np.all(q[beyond] == 0)
    # q decreases from +inf at 2r+ to 0 at R
    assert np.all(np.diff(q[inside]) < 0)
    assert q[d == 0.5 + 1e-6][0] > 1e10
    # at d = r (where the thesis puts the singularity) q and its gradient vanish
    assert potential([r, 0.0], R, r) == 0
    assert np.all(gradient([r, 0.0], R, r) == 0)


def test_gradient_zero_outside_region_and_continuous_at_R():
    for d in (0.0, 0.2, 2 * r, R, 2.5, 10.0):
        assert np.all(gradient([d, 0.0], R, r) == 0)
    near = gradient([R * (1 - 1e-9), 0.0], R, r)
    assert np.abs(near).max() < 1e-6


def test_symmetry_3_13():
    rng = np.random.default_rng(3)
    ri, rj = rng.normal(size=(2, 200, 2)) * 1.2
    d_ij_ri = gradient(ri - rj, R, r)
    d_ij_rj = -gradient(ri - rj, R, r)   # q_ij depends on r_i - r_j only
    d_ji_ri = -gradient(rj - ri, R, r)   # ∂q_ji/∂r_i = -∂q_ji/∂r_j
    d_ji_rj = gradient(rj - ri, R, r)
    assert np.any(np.abs(d_ij_ri) > 0)
    assert np.allclose(d_ij_ri, -d_ij_rj)
    assert np.allclose(d_ij_ri, d_ji_ri)
    assert np.allclose(d_ij_ri, -d_ji_rj)
    assert np.allclose(potential(ri - rj, R, r), potential(rj - ri, R, r))


def _crowd(rng, N=6, m=2):
    """N + 1 agents packed so that many pairs are within R, none within 2r."""
    while True:
        pos = rng.uniform(-2.0, 2.0, size=(N + 1, m))
        d, _ = pairwise_distances(pos[None])
        if d.min() > 2 * r * 1.05 and np.sum(d < R) >= 3:
            return pos


def test_repulsion_newtons_third_law_without_leader():
    rng = np.random.default_rng(11)
    for _ in range(20):
        pos = _crowd(rng)
        u = repulsion(pos, R, r, include_leader=False)
        assert np.abs(u).max() > 0
        assert np.allclose(u.sum(axis=0), 0, atol=1e-9 * np.abs(u).max())
        # with the leader as an obstacle the followers' repulsions sum to -(leader's share)
        u_all = repulsion(pos, R, r)
        leader_share = gradient(pos[1:] - pos[0], R, r).sum(axis=0)
        assert np.allclose(u_all.sum(axis=0), -leader_share, atol=1e-9 * np.abs(u_all).max())


def test_repulsion_is_minus_gradient_of_total_potential():
    rng = np.random.default_rng(5)
    pos = _crowd(rng, N=4)
    u = repulsion(pos, R, r)
    h = 1e-6
    for i in range(1, pos.shape[0]):
        for c in range(pos.shape[1]):
            step = np.zeros_like(pos)
            step[i, c] = h
            fd = (total_potential(pos + step, R, r) - total_potential(pos - step, R, r)) / (2 * h)
            assert u[i - 1, c] == pytest.approx(-fd, rel=1e-6, abs=1e-6)


def test_repulsion_formula_3_14_and_shapes():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.5], [9.0, 9.0]])
    u = repulsion(pos, R, r)
    assert u.shape == (3, 2)
    expect1 = -(gradient(pos[1] - pos[0], R, r) + gradient(pos[1] - pos[2], R, r))
    assert np.allclose(u[0], expect1)
    assert np.all(u[2] == 0)  # the far agent feels nothing
    extra = make_repulsion(R, r)
    assert np.allclose(extra(0.3, pos, np.zeros_like(pos)), u)


def test_total_potential_counts_each_pair_once():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.5]])
    expect = (potential(pos[1] - pos[0], R, r) + potential(pos[2] - pos[0], R, r)
              + potential(pos[2] - pos[1], R, r))
    assert total_potential(pos, R, r) == pytest.approx(expect)
    trajectory = np.stack([pos, pos + 5 * np.arange(3)[:, None]])
    assert total_potential(trajectory, R, r).shape == (2,)


def test_pairwise_distances():
    pos = np.random.default_rng(0).normal(size=(4, 5, 3))
    d, pairs = pairwise_distances(pos)
    assert d.shape == (4, 10) and len(pairs) == 10 and pairs[0] == (0, 1) and pairs[-1] == (3, 4)
    k = pairs.index((1, 3))
    assert np.allclose(d[:, k], np.linalg.norm(pos[:, 1] - pos[:, 3], axis=1))
    with pytest.raises(ScenarioError, match=r"shape \(K, N \+ 1, m\)"):
        pairwise_distances(np.zeros((5, 2)))


@pytest.mark.parametrize("R_bad, r_bad, message", [
    (0.5, 0.25, r"need R > 2r .* R = 0.5, r = 0.25"),
    (0.4, 0.25, r"need R > 2r"),
    (2.0, 0.0, r"safety radius r must be finite and > 0, got 0.0"),
    (2.0, -0.1, r"safety radius r must be finite and > 0"),
    (-2.0, 0.25, r"detection radius R must be finite and > 0"),
    (np.inf, 0.25, r"detection radius R must be finite"),
    (2.0, np.nan, r"safety radius r must be finite"),
    ("2", 0.25, r"detection radius R must be a number"),
    (True, 0.25, r"detection radius R must be a number"),
])
def test_radii_validation(R_bad, r_bad, message):
    with pytest.raises(ScenarioError, match=message):
        check_radii(R_bad, r_bad)
    with pytest.raises(ValueError, match=message):  # ScenarioError is a ValueError
        make_repulsion(R_bad, r_bad)


def test_check_radii_tightness():
    assert check_radii(0.5 + 1e-12, 0.25) == (0.5 + 1e-12, 0.25)
    with pytest.raises(ScenarioError):
        check_radii(0.5, 0.25)


# --------------------------------------------------------------------- §3.3.3, end to end
@pytest.fixture(scope="module")
def square():
    return square_scenario(DURATION, SEED)


@pytest.fixture(scope="module")
def with_repulsion(square):
    return simulate(square, method="ode", extra_acceleration=make_repulsion(R, r))


@pytest.fixture(scope="module")
def without_repulsion(square):
    return simulate(square, method="exact")


def test_square_initial_positions_outside_R(square):
    initial = np.vstack([square.leader_r0, square.r_init])
    d, _ = pairwise_distances(initial[None])
    assert d.min() > R  # Assumption 40


def test_square_collides_without_repulsion(without_repulsion):
    d, pairs = pairwise_distances(without_repulsion.r)
    assert d.min() < 2 * r
    followers = [k for k, (i, j) in enumerate(pairs) if i > 0]
    assert d[:, followers].min() < 2 * r  # two followers collide as well (Fig. 3.16)


def test_square_collision_free_with_repulsion(with_repulsion):
    res = with_repulsion
    assert not res.diverged
    d, _ = pairwise_distances(res.r)
    assert d.min() > 2 * r
    assert total_potential(res.r, R, r).max() > 0  # the repulsion did act
    # and the formation is still reached (leader stationary, fixed offsets)
    assert res.tracking_errors("position")[-1].max() < 0.5
