"""The worst-case sampling search (synth.attack).

* The monodromy of a pattern is the simulator's loop: the exact simulation of sim_validate,
  sampled at the cycle boundaries, follows ``ξ_{k+1} = (Φ [ξ_k; 0])_ξ`` (relative 1e-8: the
  two propagate the same linear loop along different paths, expm against closed forms).
* A destabilising schedule found on the default example replays through ``sim-validate run``
  and diverges.
* Decay attack: no schedule may decay slower than a certified rate (the default example and
  random small graphs); a rate above the true one is refuted.
"""

import json
import math

import numpy as np
import pytest
from cli_runner import run_cli

from synth.attack import (
    Pattern,
    attack,
    growth_rate,
    min_destabilising_tau,
    monodromy,
    pattern_schedule,
    write_schedule_csv,
)
from synth.certify.loop import consensus_loop, link_weights
from synth.certify.network import certify_network
from synth.cli import main
from synth.examples import load_example
from synth.exceptions import InputError
from synth.graph import Network

DEFAULT = (13.0, 1.2, 1.0)


@pytest.fixture(scope="module")
def default_loop():
    net = load_example("thesis-fig-2.3")
    return net, consensus_loop(net, *DEFAULT, structure="full")


@pytest.fixture(scope="module")
def destabilising(default_loop):
    """Synchronous cyclic patterns at τ_M = 0.19 s, where synchronous periodic sampling is
    still stable (limit 0.1954 s): measured 0.073 1/s, smallest τ_M 0.186 s."""
    _, system = default_loop
    return attack(system, 0.19, 0.01, families=("periodic", "cyclic"), min_tau=True)


def test_periodic_sampling_is_stable_but_a_pattern_is_not(destabilising):
    r = destabilising
    assert r.by_kind["synchronous periodic"] < 0
    assert r.destabilising and r.pattern.kind.startswith("synchronous cyclic")
    assert r.pattern.admissible(0.01, 0.19)
    assert 0.17 < r.min_tau < 0.19
    # the bisection's end points: the scaled pattern grows at min_tau, not 0.1 % below
    assert growth_rate(load_loop(), r.min_tau_pattern) > 0
    assert growth_rate(load_loop(), r.min_tau_pattern.scaled(0.999)) < 0


def load_loop():
    return consensus_loop(load_example("thesis-fig-2.3"), *DEFAULT, structure="full")


def test_monodromy_is_the_simulators_loop():
    """Two followers, a synchronous pattern of three intervals: the exact simulation at the
    cycle boundaries against powers of the monodromy."""
    from sim_validate.model import Gains
    from sim_validate.scenario import Scenario
    from sim_validate.schedule import Schedule
    from sim_validate.signals import LeaderInput
    from sim_validate.simulate import simulate

    net = Network.from_edges(2, [(1, 2)], [1], name="pair")
    system = consensus_loop(net, 10.0, 0.7, 1.6, structure="full")
    links = sorted(link_weights(net))
    pattern = Pattern(0.45, [np.array([0.0, 0.2, 0.32]) for _ in links], "test")
    instants = {link: np.r_[0.0, 0.0 + 0.1 + np.add.outer(0.45 * np.arange(12),
                                                           [0.0, 0.2, 0.32]).ravel()]
                for link in links}
    sched = Schedule(instants)
    cycles = 0.1 + 0.45 * np.arange(11)   # every link samples at each of these instants
    sc = Scenario([net], Gains(10.0, 0.7, 1.6), 0.01, 0.25, 5.0, 0.05, [0.3], [0.2],
                  LeaderInput.zero(), np.array([[1.0], [-2.0]]), np.array([[0.5], [0.1]]),
                  schedule=sched)
    res = simulate(sc, times=cycles)
    index = {link: k for k, link in enumerate(res.model.links)}

    def xi(k):
        r, v = res.r[k, :, 0], res.v[k, :, 0]
        parts = []
        for i in (1, 2):
            parts += [r[i] - r[0], v[i] - v[0]]
        for link in links:
            kl = index[link]
            parts += [res.r_hat[k, kl, 0] - r[link[1]], res.v_hat[k, kl, 0] - v[link[1]]]
        return np.array(parts)

    Phi = monodromy(system, pattern)
    n = system.n
    for k in range(len(cycles) - 1):
        predicted = (Phi @ np.r_[xi(k), np.zeros(system.p)])[:n]
        np.testing.assert_allclose(xi(k + 1), predicted, rtol=1e-8,
                                   atol=1e-8 * np.abs(xi(k)).max())


def test_the_schedule_replays_and_diverges(destabilising, tmp_path):
    from sim_validate.scenario import load_scenario
    from sim_validate.simulate import simulate

    links = sorted(link_weights(load_example("thesis-fig-2.3")))
    instants = pattern_schedule(destabilising.pattern, links, 60.0, 0.01, 0.19)
    write_schedule_csv(instants, tmp_path / "attack.csv")
    (tmp_path / "sc.yaml").write_text(
        "graph: thesis-fig-2.3\ngains: {theta: 13, lambda: 1.2, cbar: 1}\n"
        "sampling: {tau_m: 0.01, tau_M: 0.19, schedule: attack.csv}\ninitial: {seed: 1}\n"
        "duration: 60\n")
    res = simulate(load_scenario(tmp_path / "sc.yaml"))
    error = res.total_tracking_error()
    # the pattern grows at 0.073 1/s (times a polynomial factor of the 7-deep cascade):
    # measured from about 10 to 2.5e7 over 60 s
    assert error[-1] > 1e4 * error[0]


def test_no_schedule_decays_slower_than_certified(default_loop):
    net, system = default_loop
    cert = certify_network(net, *DEFAULT, 0.1, 0.01, decay=True)
    assert cert.certified and cert.decay_rate > 0.5  # measured 0.61 1/s
    # every family but the per-link cycles (the costliest: found nothing beyond the
    # synchronous patterns on this acyclic graph, measured at 0.19 s and 0.1 s)
    r = attack(system, 0.1, 0.01, families=("periodic", "cyclic", "phased"))
    # the rate of a repeated pattern is exact; a certified α bounds every schedule's rate
    assert r.growth_rate <= -cert.decay_rate * (1 - 1e-9)
    # ... and it is not far off: the slowest decay found is within a factor 2 of α
    assert -r.growth_rate < 2 * cert.decay_rate


@pytest.mark.parametrize("seed", [1, 3])  # seeds 2, 4, 5: 16-20 s each, cyclic LMIs
def test_decay_attack_on_random_small_graphs(seed):
    rng = np.random.default_rng(seed)
    N = int(rng.integers(3, 5))
    edges = {(int(j), int(i)) for i, j in rng.integers(1, N + 1, (2 * N, 2)) if i != j}
    edges |= {(k, k + 1) for k in range(1, N)}  # a chain from the pinned follower 1
    net = Network.from_edges(N, sorted(edges), [1], name=f"random-{seed}")
    gains, tau = (8.0, 0.8, 0.5), 0.05
    cert = certify_network(net, *gains, tau, 0.005, decay=True)
    if not cert.certified:
        pytest.skip(f"not certified: {cert.status}")
    # both graphs have a cycle of three followers: per-link phases included
    r = attack(consensus_loop(net, *gains, structure="full"), tau, 0.005,
               families=("periodic", "cyclic", "phased"))
    assert r.growth_rate <= -cert.decay_rate * (1 - 1e-9)


def test_min_tau_needs_a_growing_pattern(default_loop):
    _, system = default_loop
    stable = Pattern(0.1, [np.array([0.0]) for _ in range(system.L)])
    assert growth_rate(system, stable) < 0
    with pytest.raises(InputError, match="does not grow"):
        min_destabilising_tau(system, stable)


def test_schedule_outside_the_bounds_is_refused():
    """tau_M < 2 tau_m: the extra first sample at half the first gap would fall below tau_m;
    bad input (exit 2), not an internal error."""
    from synth.attack import pattern_schedule

    pattern = Pattern(0.95, [np.array([0.5])])
    assert pattern.admissible(0.8, 1.0)
    with pytest.raises(InputError, match=r"leaves \(tau_m, tau_M\)"):
        pattern_schedule(pattern, [(1, 0)], 5.0, 0.8, 1.0)


def test_cli_attack_json_and_refuted_decay(capsys):
    """A two-follower chain (fast): the decay attack refutes a rate above the true one."""
    code, out, _ = run_cli(main, capsys, "attack", "thesis-fig-2.16-g1", "--theta", "10",
                           "--lambda", "0.7", "--cbar", "1.6", "--json")
    assert code == 0
    d = json.loads(out)
    assert {"growth_rate", "pattern", "by_kind", "min_tau", "schedule"} <= set(d)
    slowest = -d["growth_rate"]
    assert slowest > 0 and d["tau_M"] == 0.2
    code, out, _ = run_cli(main, capsys, "attack", "thesis-fig-2.16-g1", "--theta", "10",
                           "--lambda", "0.7", "--cbar", "1.6", "--decay",
                           f"{1.5 * slowest:.6g}")
    assert code == 3 and "REFUTED" in out
    code, out, _ = run_cli(main, capsys, "attack", "thesis-fig-2.16-g1", "--theta", "10",
                           "--lambda", "0.7", "--cbar", "1.6", "--decay",
                           f"{0.5 * slowest:.6g}")
    assert code == 0 and "not refuted" in out


@pytest.mark.parametrize("argv, message", [
    (["--tau-M", "0.1", "--tau-m", "0.1"], "tau_m"),
    (["--tau-M", "0.1", "--duration", "0"], "--duration"),
])
def test_cli_attack_bad_input(capsys, argv, message):
    code, _, err = run_cli(main, capsys, "attack", "thesis-fig-2.16-g1", "--theta", "10",
                           "--lambda", "0.7", "--cbar", "1.6", *argv)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_growth_rate_closed_form():
    """One state, one clock: ẋ = -a x + b x(t_k) (z = x(t_k) - x): over a period h the
    state is multiplied by e^{-ah} + (b/a)(1 - e^{-ah}); growth rate ln|that| / h."""
    from synth.certify.loop import SampledDataSystem

    a, b, h = 1.0, 3.0, 0.7
    system = SampledDataSystem([[b - a]], [[b]], [[a - b]], [[-b]], [[0.0]], [[0]])
    expected = math.log(abs(math.exp(-a * h) + (b / a) * (1 - math.exp(-a * h)))) / h
    assert growth_rate(system, Pattern(h, [np.array([0.0])])) == pytest.approx(expected,
                                                                               rel=1e-12)


def test_cli_certify_bracket(capsys):
    """synth certify --max-tau-M --attack: certified <= smallest destabilising tau_M found."""
    code, out, _ = run_cli(main, capsys, "certify", "thesis-fig-2.16-g1", "--theta", "10",
                           "--lambda", "0.7", "--cbar", "1.6", "--max-tau-M", "--attack",
                           "--json")
    assert code == 0
    b = json.loads(out)["bracket"]
    assert b["certified"] == json.loads(out)["tau_M_max"]
    assert b["min_tau"] is not None and b["certified"] < b["min_tau"]
    assert b["ratio"] == pytest.approx(b["certified"] / b["min_tau"]) and 0 < b["ratio"] < 1
    code, _, err = run_cli(main, capsys, "certify", "thesis-fig-2.16-g1", "--theta", "10",
                           "--lambda", "0.7", "--cbar", "1.6", "--attack")
    assert code == 2 and "--max-tau-M" in err


def test_lifted_network_certificate_is_below_the_attack(destabilising, default_loop):
    """--method lifted on the default example (acyclic: one clock per block): at least the
    issue's 0.15 s (measured 0.1598 s), and below the smallest destabilising τ_M found."""
    from synth.certify.network import certify_network_lifted

    net, system = default_loop
    cert = certify_network_lifted(net, *DEFAULT, 0.1, 0.01, max_tau=True)
    assert cert.certified and cert.method == "lifted"
    assert 0.15 <= cert.tau_M_max < destabilising.min_tau
    assert len(cert.components) == 24 and all(r["clocks"] == 1 for r in cert.components)
    # synchronous periodic sampling at the certified interval: stable (exact monodromy)
    sync = Pattern(cert.tau_M_max, [np.array([0.0]) for _ in range(system.L)])
    assert growth_rate(system, sync) < 0


def test_lifted_refuses_a_cyclic_graph(capsys):
    ring = Network.from_edges(3, [(1, 2), (2, 3), (3, 1)], [1], name="ring")
    from synth.certify.loop import link_components
    from synth.certify.network import certify_network_lifted
    from synth.exceptions import InputError

    assert link_components(ring, consensus_loop(ring, 8, 0.8, 1, structure="full")) is None
    with pytest.raises(InputError, match="ring: --method lifted needs an acyclic"):
        certify_network_lifted(ring, 8, 0.8, 1, 0.05)


def test_cli_attack_range(capsys):
    """The worst growth rate found at three τ_M: below 0 at 0.3 and 0.35 s, above at 0.4 s,
    consistent with the smallest destabilising τ_M of test_cli_certify_bracket (0.3603 s)."""
    code, out, _ = run_cli(main, capsys, "attack", "thesis-fig-2.16-g1", "--theta", "10",
                           "--lambda", "0.7", "--cbar", "1.6", "--range", "0.3", "0.4",
                           "--points", "3", "--json")
    assert code == 0
    rows = json.loads(out)["range"]
    assert [r["tau_M"] for r in rows] == pytest.approx([0.3, 0.35, 0.4])
    assert [r["destabilising"] for r in rows] == [False, False, True]
    code, _, err = run_cli(main, capsys, "attack", "thesis-fig-2.16-g1", "--theta", "10",
                           "--lambda", "0.7", "--cbar", "1.6", "--range", "0.4", "0.3")
    assert code == 2 and "LO < HI" in err
