"""Exact propagation against independent computations.

* the restarted ``solve_ivp`` reference integrator (original coordinates, no shared algebra);
* the monodromy matrix of synchronous periodic sampling, built here from (2.17)-(2.19);
* the closed-form steady state under a constant leader acceleration;
* high-precision values of the φ functions.
"""

import math

import numpy as np
import pytest
from mpmath import expm1 as mp_expm1
from mpmath import mp, mpf
from scipy.linalg import expm

from sim_validate.exact import _phi_series, phi_functions, phi_functions_array
from sim_validate.model import Gains
from sim_validate.scenario import Scenario, random_initial_state
from sim_validate.schedule import links_of, random_schedule, read_schedule_csv, synchronous_schedule
from sim_validate.signals import Formation, LeaderInput
from sim_validate.simulate import simulate
from synth.examples import load_example, resolve_graphs


def _scenario(net, gains=(13.0, 1.2, 1.0), duration=3.0, output_dt=0.01, m=1, v0=5.0,
              leader=None, seed=1, **kw):
    r, v = random_initial_state(net.N, m, 3)
    return Scenario([net], Gains(*gains), 0.01, 0.1, duration, output_dt, [0.0] * m, [v0] * m,
                    leader or LeaderInput.sinusoid(0.0625, 0.25), r, v, seed=seed, **kw)


def _max_relative_deviation(a, b):
    """max |a - b| / max |b| over positions, velocities and estimates."""
    worst = 0.0
    for name in ("r", "v", "r_hat", "v_hat"):
        x, y = getattr(a, name), getattr(b, name)
        worst = max(worst, float(np.nanmax(np.abs(x - y)) / np.nanmax(np.abs(y))))
    return worst


def test_phi_functions_against_mpmath():
    mp.dps = 60

    def reference(z):
        z = mpf(z)
        p1 = mp_expm1(z) / z
        p2 = (p1 - 1) / z
        p3 = (p2 - mpf(1) / 2) / z
        return [mp.e**z, p1, p2, p3, (p3 - mpf(1) / 6) / z]

    zs = -np.logspace(-9, 3, 300)
    vector = phi_functions_array(zs)
    for n, z in enumerate(zs):
        exact = [float(x) for x in reference(z)]
        for k, (scalar, ref) in enumerate(zip(phi_functions(z), exact)):
            # the downward recurrence near |z| = 1/2 costs phi_3, phi_4 a few dozen ulps
            # (measured worst: 1, 1, 1.3, 7 and 50 ulps for e^z, phi_1..phi_4)
            tol = (1e-15, 1e-15, 1e-15, 4e-15, 3e-14)[k]
            assert abs(scalar - ref) <= tol * abs(ref) + 1e-300, (z, k)
            assert abs(vector[k][n] - ref) <= tol * abs(ref) + 1e-300, (z, k)


def test_phi_series_coefficients_are_inverse_factorials():
    """The Horner literals of the Taylor branch are 1/4!, ..., 1/15! (and 1/3!), to the bit."""
    literals = {c for c in _phi_series.__code__.co_consts if isinstance(c, float)}
    assert {1.0 / math.factorial(k) for k in range(3, 16)} <= literals


def test_run_exact_inlines_the_same_phi_coefficients():
    """run_exact inlines the φ_k (a deliberate second implementation, for speed): every Horner
    chain in its source carries _phi_series's coefficients in the same order, and its 1/3! is
    the same float, so the copies cannot drift from the one formula."""
    import ast
    import inspect

    import sim_validate.exact as exact

    def chain(node):   # the float literals of a Horner chain ``((c * z + c') * z + ...)``
        return [n.value for n in ast.walk(node)
                if isinstance(n, ast.Constant) and isinstance(n.value, float)]

    reference = [c for c in chain(ast.parse(inspect.getsource(exact._phi_series)))
                 if c < 0.05]                      # the φ_4 polynomial: 1/15! ... 1/4!
    assert len(reference) == 12
    tree = ast.parse(inspect.getsource(exact._closed_form_steps))  # run_exact's steps
    chains = [chain(n.value) for n in ast.walk(tree)
              if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "p4"
              and isinstance(n.value, ast.BinOp) and len(chain(n.value)) > 1]
    assert len(chains) == 3                        # advance_agent, sender_position, advance_link
    assert all(c == reference for c in chains), (chains, reference)


def test_scalar_and_array_phi_share_the_formulas():
    """phi_functions and phi_functions_array agree on both branches and at the switch
    (z = -1/2 goes to the recurrence); the Taylor branch is the same arithmetic, to the bit."""
    zs = np.array([0.0, -1e-12, -0.1, -0.4999999, -0.5, -0.5000001, -3.0, -700.0])
    vector = phi_functions_array(zs)
    for n, z in enumerate(zs):
        scalar = phi_functions(float(z))
        assert all(isinstance(x, float) for x in scalar)
        for k in range(5):
            if z > -0.5:
                assert scalar[k] == vector[k][n], (z, k)
            else:  # math.expm1 against np.expm1: a few ulps of phi_1, carried down
                assert scalar[k] == pytest.approx(vector[k][n], rel=1e-13, abs=1e-300), (z, k)


def test_agrees_with_reference_integrator_on_recorded_schedule(tmp_path):
    """Default example, a recorded (CSV) schedule, sinusoidal leader input: the exact
    propagation and solve_ivp (rtol = 1e-12, restarted at every event) agree to 1e-8."""
    net = load_example("thesis-fig-2.3")
    path = tmp_path / "recorded.csv"
    random_schedule(links_of(net), 0.01, 0.1, 3.0, 11).to_csv(path)
    sc = _scenario(net, schedule=read_schedule_csv(path))
    exact = simulate(sc)
    reference = simulate(sc, method="ode")
    assert exact.schedule is not None and len(exact.schedule) > 1000
    assert _max_relative_deviation(exact, reference) < 1e-8


def test_agrees_with_reference_formation_m2():
    """Circular time-varying formation (m = 2), constant leader input: the formation
    coordinates of the exact path against (3.5)-(3.7) integrated in original coordinates."""
    net = load_example("thesis-fig-3.2")
    r, v = random_initial_state(6, 2, 4)
    sc = Scenario([net], Gains(11.0, 1.0, 1.0), 0.01, 0.13, 2.0, 0.01, [0.0, 0.0], [1.0, 1.0],
                  LeaderInput.constant([0.03, 0.02]), r, v, seed=2,
                  formation=Formation.circular(10.0, 0.1, 2 * np.pi * np.arange(6) / 6))
    assert _max_relative_deviation(simulate(sc), simulate(sc, method="ode")) < 1e-8


def test_agrees_with_reference_under_switching():
    from sim_validate.switching import SwitchingSignal

    nets = [n for n, _ in resolve_graphs("thesis-fig-2.16")]
    r, v = random_initial_state(4, 1, 5)
    signal = SwitchingSignal([0.0, 0.7, 1.5], [0, 2, 1], 3)
    sc = Scenario(nets, Gains(10.0, 0.7, 1.6), 0.01, 0.2, 2.5, 0.01, [0.0], [2.0],
                  LeaderInput.zero(), r, v, seed=3, switching=signal)
    exact = simulate(sc)
    reference = simulate(sc, method="ode")
    assert _max_relative_deviation(exact, reference) < 1e-8
    # links of G2 only (2 <- 0) are inactive before the first switch into G2 (t = 1.5)
    k = exact.links.index((2, 0))
    assert np.isnan(exact.r_hat[exact.t < 1.5, k]).all()
    assert np.isfinite(exact.r_hat[exact.t > 1.5, k]).all()


def test_seeded_runs_are_bit_identical():
    net = load_example("thesis-fig-2.3")
    a = simulate(_scenario(net, duration=2.0))
    b = simulate(_scenario(net, duration=2.0))
    for name in ("t", "r", "v", "r_hat", "v_hat", "predictor"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    c = simulate(_scenario(net, duration=2.0, seed=2))
    assert not np.array_equal(a.r, c.r)


def _monodromy(net, gains, h):
    """One-period map of synchronous sampling, built from (2.17)-(2.19) with the leader at 0.

    State: [r (N), v (N), r_hat (L), v_hat (L), p (L)] over the links of ``links_of``.
    """
    theta, lam, cbar = gains
    N = net.N
    links = links_of(net)
    L = len(links)
    idx = {link: k for k, link in enumerate(links)}
    n = 2 * N + 3 * L
    F = np.zeros((n, n))
    R, V = slice(0, N), slice(N, 2 * N)
    rh = lambda k: 2 * N + k  # noqa: E731
    vh = lambda k: 2 * N + L + k  # noqa: E731
    pp = lambda k: 2 * N + 2 * L + k  # noqa: E731
    F[R, V] = np.eye(N)
    A = net.A
    b = net.pinning
    for i in range(1, N + 1):
        row = N + i - 1
        own = idx[(i, i)]
        neighbours = [(j, A[i - 1, j - 1]) for j in range(1, N + 1) if A[i - 1, j - 1]]
        if b[i - 1]:
            neighbours.append((0, b[i - 1]))
        for j, a in neighbours:  # u_i of (2.17)
            other = idx[(i, j)]
            F[row, rh(own)] -= cbar * lam**2 * a
            F[row, rh(other)] += cbar * lam**2 * a
            F[row, vh(own)] -= 2 * cbar * lam * a
            F[row, vh(other)] += 2 * cbar * lam * a
    for k in range(L):  # observer (2.18)-(2.19) with the predictor state
        F[rh(k), vh(k)] = 1
        F[rh(k), pp(k)] = -2 * theta
        F[vh(k), pp(k)] = -theta**2
        F[pp(k), pp(k)] = -2 * theta
    J = np.eye(n)  # reset p_ij = r_hat_ij - r_j (r_0 = 0)
    for (i, j), k in idx.items():
        J[pp(k), pp(k)] = 0
        J[pp(k), rh(k)] = 1
        if j > 0:
            J[pp(k), j - 1] = -1
    return J @ expm(F * h), links


def test_synchronous_sampling_decays_like_the_monodromy_matrix():
    net = load_example("thesis-fig-2.3")
    gains = (13.0, 1.2, 1.0)
    h = 0.05
    M, links = _monodromy(net, gains, h)
    rho = max(abs(np.linalg.eigvals(M)))
    assert rho < 1
    periods = 400
    schedule = synchronous_schedule(links, h, periods * h)
    r, v = random_initial_state(net.N, 1, 3)
    sc = Scenario([net], Gains(*gains), 0.01, 0.1, periods * h, h, [0.0], [0.0],
                  LeaderInput.zero(), r, v, schedule=schedule)
    res = simulate(sc)
    state = np.concatenate([res.r[:, 1:, 0], res.v[:, 1:, 0], res.r_hat[:, :, 0],
                            res.v_hat[:, :, 0]], axis=1)
    norms = np.linalg.norm(state, axis=1)
    k = np.arange(norms.size)
    window = (k >= 150) & (k <= 350)  # past the transients, above rounding
    assert norms[350] > 1e-12 * norms[0]
    slope = np.polyfit(k[window], np.log(norms[window]), 1)[0]
    # the per-period decay factor matches the spectral radius to 1 % of log(rho)
    assert slope == pytest.approx(math.log(rho), rel=1e-2)


def test_constant_leader_acceleration_steady_state():
    """Closed form: with u0 = a constant, every agent ends up accelerating at a with
    v_i = v_0.  If all observers carry the same bias x̃*, the bias cancels from (2.17)
    ((Σ_k H_ik - b_i) x̃* = (L 1)_i x̃* = 0), so u_i = -c̄ λ² Σ_k H_ik (r_k - r_0) = a, i.e.

        r_i - r_0 -> -(a / (c̄ λ²)) (H^{-1} 1)_i.

    With sampling the biases differ by O(a τ²), which averages out; the time average over the
    last 20 s must match to 1 %."""
    net = load_example("thesis-fig-2.3")
    a = 0.5
    sc = _scenario(net, duration=60.0, v0=0.0, leader=LeaderInput.constant([a]))
    res = simulate(sc)
    tail = res.t > 40
    error = (res.r[tail, 1:, 0] - res.r[tail, :1, 0]).mean(axis=0)
    predicted = -a / (1.0 * 1.2**2) * np.linalg.solve(net.H, np.ones(net.N))
    assert np.allclose(error, predicted, rtol=1e-2)
    assert np.abs(res.v[tail, 1:, 0] - res.v[tail, :1, 0]).mean() < 1e-2 * a


def test_thesis_gains_converge_and_second_set_errs_more():
    net = load_example("thesis-fig-2.3")
    step = simulate(_scenario(net, duration=30.0, v0=0.0, leader=LeaderInput.zero()))
    assert step.total_tracking_error()[-1] < 1e-5 * step.total_tracking_error().max()
    first = simulate(_scenario(net, duration=60.0, v0=0.0))
    second = simulate(_scenario(net, gains=(8.0, 0.8, 1.0), duration=60.0, v0=0.0))
    tail = first.t > 40
    final_first = first.total_tracking_error()[tail].mean()
    assert second.total_tracking_error()[tail].mean() > 1.5 * final_first


def test_divergence_is_reported_not_raised():
    # theta far too small for tau_M: the observers cannot follow and the loop is unstable
    net = load_example("thesis-fig-2.3")
    res = simulate(_scenario(net, gains=(0.3, 1.2, 1.0), duration=200.0, v0=0.0,
                             leader=LeaderInput.zero()))
    assert res.diverged and 0 < res.diverged_at < 200
    assert res.t[-1] <= res.diverged_at
    assert np.all(np.isfinite(res.r))


def test_packet_loss_reports_long_gaps():
    net = load_example("thesis-fig-2.3")
    res = simulate(_scenario(net, duration=5.0, packet_loss=0.3))
    full = simulate(_scenario(net, duration=5.0))
    assert len(res.schedule) < len(full.schedule)
    assert res.packet_loss_violations  # with p = 0.3 some gaps exceed tau_M
    for link, start, end in res.packet_loss_violations:
        assert end - start >= 0.1
