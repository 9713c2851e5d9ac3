"""Sampled-data certificates (synth certify / tune): benchmark, soundness, default example."""

import importlib.util
import json
from pathlib import Path

import control
import numpy as np
import pytest
from periodic_helpers import A_BENCH, B_BENCH, K_BENCH, periodic_limit, zoh_radius
from scipy.linalg import expm

from synth.certify import certify, decay_rate, max_tau_M, ultimate_bound
from synth.certify import search as certify_module
from synth.certify.loop import consensus_components, consensus_loop, lift, zoh_loop
from synth.certify.network import certify_network
from synth.cli import main
from synth.examples import load_example
from synth.exceptions import InputError
from synth.graph import Network


def periodic_limit_zoh(A, B, K, hmax=3.0, steps=6000):
    """First grid period at which the ZOH loop (A, B, K) stops being stable (the grid point,
    not refined: the conservatism tests compare with a grid step of 5e-4 s)."""
    return periodic_limit(zoh_radius(A, B, K), hmax, steps)[1]


@pytest.fixture(scope="module")
def benchmark_limits():
    system = zoh_loop(A_BENCH, B_BENCH, K_BENCH)
    return {m: max_tau_M(system, method=m, rel_tol=1e-3)[0]
            for m in ("jensen", "wirtinger", "looped", "clock")}


def test_benchmark_methods_in_order_of_conservatism(benchmark_limits):
    periodic = periodic_limit_zoh(A_BENCH, B_BENCH, K_BENCH)
    assert periodic == pytest.approx(1.7298, abs=2e-3)  # the exact periodic limit
    t = benchmark_limits
    # Fridman et al. (2004): 0.869 — reproduced to 1e-2
    assert t["jensen"] == pytest.approx(0.869, abs=1e-2)
    assert t["jensen"] < t["wirtinger"] < t["looped"] < t["clock"] < periodic
    assert t["clock"] >= 1.6


def test_the_benchmark_script_has_the_same_periodic_limit(monkeypatch):
    """``benchmarks/bench_certify.py`` keeps its own copy of the periodic limit (a script cannot
    import ``tests/``), through :mod:`synth.certify.loop`'s lifted flow: it finds the same first
    unstable period on the same grid as the independent ZOH monodromy here."""
    folder = Path(__file__).resolve().parents[2] / "benchmarks"
    monkeypatch.syspath_prepend(str(folder))  # the script imports benchmarks/_common.py
    spec = importlib.util.spec_from_file_location("bench_certify", folder / "bench_certify.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    system = zoh_loop(A_BENCH, B_BENCH, K_BENCH)
    assert bench.periodic_limit(system, 3.0, 6000) == periodic_limit_zoh(A_BENCH, B_BENCH,
                                                                         K_BENCH)


def test_clock_grid_refinement(benchmark_limits):
    """The clock-dependent function on a finer grid certifies more (a piecewise-linear function
    on 32 segments is one on 64), still below the exact periodic limit."""
    tau64 = max_tau_M(zoh_loop(A_BENCH, B_BENCH, K_BENCH), method="clock", segments=64,
                      rel_tol=1e-3)[0]
    assert benchmark_limits["clock"] < tau64 < periodic_limit_zoh(A_BENCH, B_BENCH, K_BENCH)


def test_benchmark_tightness(benchmark_limits):
    """Certified just below the reported limit, not at 1.05 times it (bisection tolerance)."""
    system = zoh_loop(A_BENCH, B_BENCH, K_BENCH)
    tau = benchmark_limits["wirtinger"]
    assert certify(system, tau * 0.99).certified
    assert not certify(system, tau * 1.05).certified


def test_default_example_certified_at_thesis_operating_points():
    net = load_example("thesis-fig-2.3")
    for gains in ((8.0, 0.8, 1.0), (13.0, 1.2, 1.0)):
        whole = certify(consensus_loop(net, *gains), 0.1)
        assert whole.certified and whole.margin > 1e-9, gains
        split = certify_network(net, *gains, 0.1)
        assert split.certified and split.decomposed and len(split.components) == 10


def test_decomposition_needs_block_triangular_structure():
    cyc = load_example("thesis-sec-4.10")  # a cycle 3 -> 1 -> 2 -> 3: one component
    system = consensus_loop(cyc, 5.0, 0.4, 1.0)
    comps = consensus_components(cyc, system)
    assert len(comps) == 1 and comps[0].n == system.n


def test_verification_rejects_tampered_solutions():
    """The solver's own values go through the same re-verification as a stored certificate
    (every method's tampering matrix: tests/synth/test_tamper.py)."""
    system = zoh_loop(A_BENCH, B_BENCH, K_BENCH)
    built = certify_module._built(system, "wirtinger", False, 32)
    certify_module._set(built, 1.0, 0.0, 0.0)
    status, _ = certify_module._solve(built)
    assert status == "optimal"
    check = certify_module._verify(system, built, 1.0, 0.0, 0.0)
    assert check.ok and check.margin > 0
    built["x"].value = -built["x"].value  # P negative definite now
    check = certify_module._verify(system, built, 1.0, 0.0, 0.0)
    assert not check.ok and check.outcome is certify_module.CertificateStatus.NOT_CERTIFIED
    assert "positive semidefinite fails" in check.detail  # W = -W: refuted first


def test_every_method_builds_a_dpp_problem():
    """Each certificate problem is built once and re-solved with new τ, α (bisections): that
    needs cvxpy's DPP form, or every solve recompiles the problem (15x slower for 'clock')."""
    system = consensus_loop(Network.from_edges(1, [], [1]), 5.0, 1.0, 1.0)
    for method in ("jensen", "wirtinger", "looped"):
        for with_input in (False, True):
            built = certify_module._built(system, method, with_input, 32)
            assert built["problem"].is_dpp(), (method, with_input)
            if with_input:
                assert built["minimise"].is_dpp(), method
    bench = zoh_loop(A_BENCH, B_BENCH, K_BENCH)
    assert certify_module._built(bench, "clock", False, 8)["problem"].is_dpp()


def test_inaccurate_status_is_not_certified(monkeypatch):
    system = zoh_loop(A_BENCH, B_BENCH, K_BENCH)
    monkeypatch.setattr(certify_module, "_solve", lambda built: ("optimal_inaccurate", 0.0))
    cert = certify(system, 0.5)
    assert not cert.certified and "optimal_inaccurate" in cert.status


def test_dimension_m_lifts_the_certificate():
    """A certificate for m = 1 lifted by Kronecker products certifies m = 2 (the LMI of the
    lifted system, assembled in numpy, is the m = 1 LMI ⊗ I_2)."""
    net = load_example("thesis-sec-4.7")
    s1 = consensus_loop(net, 5.0, 0.4, 1.0)
    cert = certify(s1, 0.1)
    assert cert.certified
    s2 = lift(s1, 2)
    P1, W1 = cert.values["P"], cert.values["W"]
    P2 = np.kron(P1, np.eye(2))
    n2, p2 = s2.n, s2.p
    Mx = np.hstack([s2.A, s2.G])
    Mz = np.hstack([s2.E, s2.F])
    Jx, Jz = np.eye(n2 + p2)[:n2], np.eye(n2 + p2)[n2:]
    Phi = Jx.T @ P2 @ Mx + Mx.T @ P2 @ Jx
    for k, comps in enumerate(s2.clocks):
        W2 = np.kron(W1[k], np.eye(2))
        Phi += 0.1**2 * Mz.T @ W2 @ Mz - (np.pi**2 / 4) * Jz.T @ W2 @ Jz
    e1 = np.linalg.eigvalsh(_phi(s1, P1, W1, 0.1))
    e2 = np.linalg.eigvalsh((Phi + Phi.T) / 2)
    assert e2[-1] < 0
    assert np.allclose(np.sort(np.repeat(e1, 2)), e2, rtol=1e-9, atol=1e-9 * abs(e1).max())


def _phi(s, P, W, tau):
    Mx = np.hstack([s.A, s.G])
    Mz = np.hstack([s.E, s.F])
    Jx, Jz = np.eye(s.n + s.p)[:s.n], np.eye(s.n + s.p)[s.n:]
    Phi = Jx.T @ P @ Mx + Mx.T @ P @ Jx
    for k in range(s.L):
        Phi += tau**2 * Mz.T @ W[k] @ Mz - (np.pi**2 / 4) * Jz.T @ W[k] @ Jz
    return (Phi + Phi.T) / 2


def _synchronous_radius(system, h):
    E = expm(system.flow * h)
    n = system.n
    return max(abs(np.linalg.eigvals(E[:n, :n])))


def test_soundness_against_exact_periodic_sampling():
    """Random small graphs and gains: whenever the loop is certified at tau_M, synchronous
    periodic sampling with any period h <= tau_M is stable (exact monodromy test).  The random
    gains include unstable loops, so the test can fail."""
    rng = np.random.default_rng(2024)
    certified = unstable_somewhere = 0
    for trial in range(40):
        N = int(rng.integers(2, 4))
        edges = [[k, k + 1] for k in range(1, N)]
        if rng.random() < 0.5:
            edges.append([N, 1])
        net = Network.from_edges(N, edges, [1])
        theta = float(10 ** rng.uniform(0, 1.5))
        lam = theta * float(rng.uniform(0.05, 0.6))
        cbar = float(10 ** rng.uniform(-0.5, 0.5))
        tau = float(10 ** rng.uniform(-2, -0.3))
        system = consensus_loop(net, theta, lam, cbar)
        radii = [_synchronous_radius(system, h) for h in np.linspace(tau / 20, tau, 20)]
        unstable_somewhere += max(radii) >= 1
        if certify(system, tau).certified:
            certified += 1
            assert max(radii) < 1, (trial, theta, lam, cbar, tau)
    assert certified >= 5 and unstable_somewhere >= 5


def test_looped_soundness_two_clocks():
    """The looped method (with its integral term and the tangent bound that uses
    s_l + d_l <= τ_M) on random one-follower loops, which have two clocks (own position and
    the leader's): whenever certified at tau_M, synchronous periodic sampling with any period
    h <= tau_M is stable.  Some random loops are unstable, so the test can fail."""
    rng = np.random.default_rng(7)
    net = Network.from_edges(1, [], [1])
    certified = unstable_somewhere = 0
    for trial in range(25):
        theta = float(10 ** rng.uniform(0, 1.5))
        lam = theta * float(rng.uniform(0.05, 0.6))
        cbar = float(10 ** rng.uniform(-0.5, 0.5))
        tau = float(10 ** rng.uniform(-1.5, -0.2))
        system = consensus_loop(net, theta, lam, cbar)
        assert system.L == 2
        radii = [_synchronous_radius(system, h) for h in np.linspace(tau / 20, tau, 20)]
        unstable_somewhere += max(radii) >= 1
        if certify(system, tau, method="looped").certified:
            certified += 1
            assert max(radii) < 1, (trial, theta, lam, cbar, tau)
    assert certified >= 5 and unstable_somewhere >= 3


def test_looped_certifies_beyond_wirtinger_below_periodic_limit_random_zoh():
    """Random stabilised second-order ZOH loops: the looped interval is at least the Wirtinger
    one (it contains the Wirtinger functional: N = S = U = 0) and below the exact periodic
    limit."""
    rng = np.random.default_rng(3)
    for trial in range(6):
        A = rng.normal(size=(2, 2))
        B = rng.normal(size=(2, 1))
        K = -control.place(A, B, -rng.uniform(0.5, 2.0, 2))  # eig(A + BK) stable
        system = zoh_loop(A, B, K)
        periodic = periodic_limit_zoh(A, B, K, hmax=4.0, steps=2000)
        tau_w = max_tau_M(system, method="wirtinger", rel_tol=1e-3)[0]
        tau_l = max_tau_M(system, method="looped", rel_tol=1e-3)[0]
        assert tau_w * (1 - 2e-3) <= tau_l < periodic, (trial, tau_w, tau_l, periodic)


def test_certified_loop_converges_under_asynchronous_sampling():
    from sim_validate.model import Gains
    from sim_validate.scenario import Scenario, random_initial_state
    from sim_validate.signals import LeaderInput
    from sim_validate.simulate import simulate

    net = load_example("thesis-fig-2.3")
    cert = certify_network(net, 8.0, 0.8, 1.0, 0.1, decay=True)
    assert cert.certified and cert.decay_rate > 0.1
    r, v = random_initial_state(net.N, 1, 7)
    res = simulate(Scenario([net], Gains(8.0, 0.8, 1.0), 0.01, 0.1, 20.0, 0.05, [0.0], [1.0],
                            LeaderInput.zero(), r, v, seed=11))
    # the simulated decay is at least the certified rate (up to the transient constant)
    assert res.decay_rate() >= cert.decay_rate


def test_decay_and_ultimate_bound_small_graph():
    net = load_example("thesis-sec-4.7")
    system = consensus_loop(net, 5.0, 0.4, 1.0)
    rate, cert = decay_rate(system, 0.1)
    assert rate > 0 and cert.certified
    assert not certify(system, 0.1, alpha=rate * 1.5).certified or rate * 1.5 < 1e-9
    bound, c = ultimate_bound(system, 0.1, 0.05)
    assert bound is not None and bound > 0 and c.certified and c.mu > 0
    # the bound scales linearly with delta0
    bound2, _ = ultimate_bound(system, 0.1, 0.1)
    assert bound2 == pytest.approx(2 * bound, rel=1e-6)


def test_ultimate_bound_dominates_simulation():
    from sim_validate.model import Gains
    from sim_validate.scenario import Scenario, random_initial_state
    from sim_validate.signals import LeaderInput
    from sim_validate.simulate import simulate

    net = load_example("thesis-sec-4.7")
    bound, _ = ultimate_bound(consensus_loop(net, 5.0, 0.4, 1.0), 0.1, 0.05)
    r, v = random_initial_state(2, 1, 1)
    res = simulate(Scenario([net], Gains(5.0, 0.4, 1.0), 0.01, 0.1, 80.0, 0.05, [0.0], [0.0],
                            LeaderInput.sinusoid(0.05, 0.25), r, v, seed=2))
    tail = res.total_tracking_error()[res.t > 60]
    assert tail.max() <= bound


def test_bad_input():
    """Bad input is an InputError (exit status 2 on the command line; a ValueError too)."""
    system = zoh_loop(A_BENCH, B_BENCH, K_BENCH)
    with pytest.raises(InputError, match="unknown method 'nope'"):
        certify(system, 0.5, method="nope")
    with pytest.raises(InputError, match="tau_M must be finite and > 0"):
        certify(system, -1.0)
    with pytest.raises(InputError, match="need 0 <= tau_m < tau_M"):
        certify(system, 0.5, tau_m=0.6)
    with pytest.raises(InputError, match="method 'clock' needs a single clock"):
        certify(consensus_loop(load_example("thesis-sec-4.7"), 5, 0.4, 1), 0.1, method="clock")
    with pytest.raises(InputError, match="input certificate is implemented for the jensen"):
        certify(system, 0.5, method="looped", with_input=True)
    with pytest.raises(InputError, match="unknown structure 'nope'"):
        consensus_loop(load_example("thesis-sec-4.7"), 5, 0.4, 1, structure="nope")


def test_cli_certify(capsys):
    code = main(["certify", "thesis-fig-2.3", "--theta", "8", "--lambda", "0.8", "--cbar", "1",
                 "--tau-M", "0.1", "--max-tau-M", "--decay", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in ("certified", "method", "margin", "decay_rate", "tau_M_max", "sampling"):
        assert key in d
    # result files hold results only: timings would make identical runs differ
    assert "solve_seconds" not in d and all("solve_seconds" not in c for c in d["components"])
    assert d["certified"] and d["tau_M_max"] > 0.1 and d["decay_rate"] > 0
    # one rule for the sampling bounds: the example's tau_m = 0.01 s when --tau-m is not given
    assert d["sampling"]["tau_m"] == 0.01 and d["sampling"]["tau_m_source"].startswith("example")
    code = main(["certify", "thesis-fig-2.3", "--theta", "13", "--lambda", "1.2", "--cbar",
                 "1", "--tau-M", "5"])
    out = capsys.readouterr().out
    assert code == 3 and "NOT CERTIFIED" in out
    with pytest.raises(SystemExit) as info:
        main(["certify", "thesis-fig-2.3", "--theta", "-1", "--lambda", "1.2", "--cbar", "1",
              "--tau-M", "0.1"])
    assert info.value.code == 2
    assert "argument --theta: must be > 0" in capsys.readouterr().err


def test_cli_certify_ultimate_bound_and_tune(capsys):
    code = main(["certify", "thesis-sec-4.7", "--theta", "5", "--lambda", "0.4", "--cbar", "1",
                 "--tau-M", "0.1", "--delta0", "0.05", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["ultimate_bound"] > 0
    code = main(["tune", "thesis-sec-4.7", "--tau-M", "0.1", "--budget", "4", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["decay_rate"] > 0 and d["certificate"]["certified"]
    assert len(d["evaluated"]) <= 4 + 1
