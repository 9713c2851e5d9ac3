"""The switching certificate (synth.switched): jump map, verification, soundness, CLI.

The issue's target on thesis-fig-2.16 (an ADT threshold below 10 s at the thesis's gains, against
9.25e8 s) is asserted by the README's console block (``synth certify thesis-fig-2.16 ... --alpha
0.25``: 3.87 s, tests/test_readme.py) and by notebooks/04-switching.ipynb; it is not solved a
third time here (about 50 s each).

Reference values: the jump map is checked against the simulator's Assumption 27 (exact copies,
so exact equality); the verified μ against an independent generalised symmetric eigensolver
(scipy ``eigh(A, B)``; relative 1e-8: two factorisations of matrices with condition below 1e7
differ by about 1e-9); instability against the exact synchronous monodromy.
"""

import json
import math

import numpy as np
import pytest
import scipy.linalg
from cli_runner import run_cli

from synth.cli import main
from synth.exceptions import InputError
from synth.graph import Network
from synth.switched import (
    MU_ROUNDING,
    certify_switching,
    jump_map,
    switching_set,
    verify_switching,
)

GAINS = (10.0, 0.7, 1.6)  # the thesis's gains for §2.5.2
TAU_M = 0.2


def _pair():
    """Two followers: leader -> 1 -> 2, then leader -> 2 -> 1 (every link changes but the
    self-links)."""
    a = Network.from_edges(2, [(1, 2)], [1], name="a")
    b = Network.from_edges(2, [(2, 1)], [2], name="b")
    return [a, b]


@pytest.fixture(scope="module")
def pair_cert():
    cert = certify_switching(_pair(), *GAINS, TAU_M)
    assert cert.certified, cert.status
    return cert


def test_jump_map_of_assumption_27():
    links_a = [(1, 0), (1, 1), (2, 1), (2, 2)]
    links_b = [(1, 1), (1, 2), (2, 0), (2, 2)]
    J = jump_map(links_a, links_b, 2)
    assert J.shape == (12, 12)
    np.testing.assert_array_equal(J[:4, :4], np.eye(4))  # e is continuous
    blocks = {k: J[4 + 2 * k:6 + 2 * k, 4:] for k in range(4)}
    # (1,1) and (2,2) persist; new (1,2) starts from x~_(2,2); new leader link (2,0) from 0
    np.testing.assert_array_equal(blocks[0][:, 2:4], np.eye(2))
    np.testing.assert_array_equal(blocks[1][:, 6:8], np.eye(2))
    np.testing.assert_array_equal(blocks[2], np.zeros((2, 8)))
    np.testing.assert_array_equal(blocks[3][:, 6:8], np.eye(2))
    assert J.sum() == 4 + 3 * 2


def test_jump_map_is_what_the_simulator_does():
    """At a switching instant the simulator gives every new link the sender's self-estimate
    (the leader's true state for a leader link) and samples it (predictor = output error,
    z = 0): the rows of J_pq and the zero Wirtinger term of the proof."""
    from sim_validate.model import Gains
    from sim_validate.scenario import Scenario
    from sim_validate.signals import LeaderInput
    from sim_validate.simulate import simulate
    from sim_validate.switching import SwitchingSignal

    nets = _pair()
    sig = SwitchingSignal([0.0, 1.0, 2.5], [0, 1, 0], 2)
    sc = Scenario(nets, Gains(*GAINS), 0.01, TAU_M, 4.0, 0.05, [0.3], [0.2],
                  LeaderInput.zero(), np.array([[1.0], [-2.0]]), np.array([[0.5], [0.1]]),
                  seed=3, switching=sig)
    res = simulate(sc)
    index = {link: k for k, link in enumerate(res.model.links)}
    for t_switch, new_links in ((1.0, [(1, 2), (2, 0)]), (2.5, [(1, 0), (2, 1)])):
        k = int(np.flatnonzero(np.isclose(res.t, t_switch, rtol=0, atol=1e-12))[0])
        for i, j in new_links:
            kl = index[(i, j)]
            if j == 0:
                expected = (res.r[k, 0, 0], res.v[k, 0, 0])
            else:
                expected = (res.r_hat[k, index[(j, j)], 0], res.v_hat[k, index[(j, j)], 0])
            # the copies are exact at the event; the output instants are rebuilt from each
            # link's and agent's own logged state by the closed-form flow, which rounds
            # differently per link (measured 4e-16): 1e-12 of the state's scale
            np.testing.assert_allclose((res.r_hat[k, kl, 0], res.v_hat[k, kl, 0]), expected,
                                       rtol=0, atol=1e-12)
            # sampled at the activation: predictor = r^_ij - r_j, i.e. z_l = 0
            assert res.predictor[k, kl, 0] == pytest.approx(
                res.r_hat[k, kl, 0] - res.r[k, j, 0], abs=1e-12)


def test_mu_is_the_generalised_eigenvalue(pair_cert):
    sset = switching_set(_pair(), *GAINS)
    check = verify_switching(sset, pair_cert.P, pair_cert.W, TAU_M, pair_cert.alpha)
    assert check.ok
    for (p, q), mu in check.mu_pairs.items():
        J = sset.jump(p, q)
        eig = scipy.linalg.eigh(J.T @ pair_cert.P[q] @ J, pair_cert.P[p], eigvals_only=True)
        ratios = [pair_cert.W[q][kq] / pair_cert.W[p][sset.links[p].index(link)]
                  for kq, link in enumerate(sset.links[q]) if link in sset.links[p]]
        independent = max(eig[-1], *ratios)
        assert mu / (1 + MU_ROUNDING) == pytest.approx(independent, rel=1e-8)
    assert pair_cert.mu == max(check.mu_pairs.values())
    assert pair_cert.adt_threshold == pytest.approx(math.log(pair_cert.mu)
                                                    / (2 * pair_cert.alpha), rel=1e-12)


def _first_unstable_period(system, hmax=2.0, steps=400):
    """Synchronous periodic sampling of every link: the exact monodromy ``J e^{Mh}``."""
    M = system.flow
    J = system.synchronous().reset(0)
    for h in np.linspace(hmax / steps, hmax, steps):
        if max(abs(np.linalg.eigvals(J @ scipy.linalg.expm(M * h)))) > 1:
            return h
    return math.inf


def test_tampered_certificates_are_rejected(pair_cert):
    sset = switching_set(_pair(), *GAINS)
    P, W, a = pair_cert.P, pair_cert.W, pair_cert.alpha
    assert verify_switching(sset, P, W, TAU_M, a).ok
    # no Wirtinger weight: the z block of the LMI is zero, never negative definite
    assert not verify_switching(sset, P, [np.zeros_like(w) for w in W], TAU_M, a).ok
    # P negated
    assert not verify_switching(sset, [-P[0], P[1]], W, TAU_M, a).ok
    # a negative weight
    bad = [w.copy() for w in W]
    bad[1][0] = -1e-3
    assert not verify_switching(sset, P, bad, TAU_M, a).ok
    # a rate at the continuous-time abscissa of a mode cannot be certified by any P
    cap = -max(np.linalg.eigvals(s.A).real.max() for s in sset.systems)
    assert not verify_switching(sset, P, W, TAU_M, cap).ok
    # beyond the first unstable synchronous period of mode a no certificate can hold
    h = _first_unstable_period(sset.systems[0])
    assert h > TAU_M
    assert not verify_switching(sset, P, W, h, a).ok
    # scaling one mode's functional keeps its LMI but changes mu, recomputed from P
    scaled = verify_switching(sset, [3 * P[0], P[1]], [3 * W[0], W[1]], TAU_M, a)
    assert scaled.ok and scaled.mu_pairs[(1, 0)] == pytest.approx(
        3 * verify_switching(sset, P, W, TAU_M, a).mu_pairs[(1, 0)], rel=1e-9)


def test_unstable_gains_and_long_intervals_are_not_certified():
    # θ = 0.5, λ = 2: the loop is unstable even under continuous measurement
    cert = certify_switching(_pair(), 0.5, 2.0, 1.0, TAU_M)
    assert not cert.certified and "continuous measurement" in cert.status
    # τ_M beyond the first unstable synchronous period of a mode
    sset = switching_set(_pair(), *GAINS)
    h = _first_unstable_period(sset.systems[0])
    cert = certify_switching(_pair(), *GAINS, 1.05 * h)
    assert not cert.certified and cert.solves > 0


def test_rate_at_an_average_dwell_time(pair_cert):
    tau_a = 2 * pair_cert.adt_threshold
    rate = pair_cert.rate_at(tau_a)
    assert rate == pytest.approx(pair_cert.alpha / 2, rel=1e-12)  # α - ln μ/(4 ln μ/(2α))
    assert pair_cert.rate_at(pair_cert.adt_threshold) is None


def test_bad_sets():
    a, b = _pair()
    with pytest.raises(InputError, match="at least two graphs"):
        switching_set([a], *GAINS)
    three = Network.from_edges(3, [(1, 2), (2, 3)], [1], name="three")
    with pytest.raises(InputError, match="three: 3 followers, but a has 2"):
        switching_set([a, three], *GAINS)
    orphan = Network.from_edges(2, [(2, 1)], [1], name="orphan")  # follower 2 hears no one
    with pytest.raises(InputError, match="orphan: no directed spanning tree"):
        switching_set([a, orphan], *GAINS)


def run(capsys, *argv):
    return run_cli(main, capsys, *argv)


def _files(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps(
        {"name": "a", "followers": 2, "edges": [[1, 2]], "leader": [1]}))
    (tmp_path / "b.json").write_text(json.dumps(
        {"name": "b", "followers": 2, "edges": [[2, 1]], "leader": [2]}))
    return str(tmp_path / "a.json"), str(tmp_path / "b.json")


def test_cli_certify_set_json(capsys, tmp_path, pair_cert):
    a, b = _files(tmp_path)
    code, out, _ = run(capsys, "certify", a, b, "--theta", "10", "--lambda", "0.7", "--cbar",
                       "1.6", "--tau-M", "0.2", "--average-dwell", "10", "--json")
    assert code == 0
    d = json.loads(out)
    assert {"per_mode", "mu", "adt_threshold", "dwell_threshold", "common",
            "decay_rate"} <= set(d)
    assert d["graphs"] == ["a", "b"] and d["common"] is False
    # the same search as the fixture: the same bits (fresh solves, no warm start)
    assert d["mu"] == pair_cert.mu and d["adt_threshold"] == pair_cert.adt_threshold
    assert d["decay_rate"] == pytest.approx(pair_cert.rate_at(10.0), rel=1e-12)
    assert "solve_seconds" not in d


def test_cli_certify_set_not_certified(capsys, tmp_path):
    a, b = _files(tmp_path)
    code, out, _ = run(capsys, "certify", a, b, "--theta", "0.5", "--lambda", "2", "--cbar",
                       "1", "--tau-M", "0.2")
    assert code == 3 and "NOT CERTIFIED" in out


@pytest.mark.parametrize("extra, message", [
    (["--formation", "x.yaml"], "--formation is not available for a switching set"),
    (["--max-tau-M"], "--max-tau-M is not available for a switching set"),
    (["--method", "spectral"], "wirtinger functional, not --method spectral"),
])
def test_cli_certify_set_bad_options(capsys, tmp_path, extra, message):
    a, b = _files(tmp_path)
    code, _, err = run(capsys, "certify", a, b, "--theta", "10", "--lambda", "0.7", "--cbar",
                       "1.6", "--tau-M", "0.2", *extra)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_cli_certify_set_bad_graphs(capsys, tmp_path):
    a, _ = _files(tmp_path)
    code, _, err = run(capsys, "certify", a, "thesis-fig-2.3", "--theta", "10", "--lambda",
                       "0.7", "--cbar", "1.6", "--tau-M", "0.2")
    assert code == 2 and "same followers" in err and len(err.strip().splitlines()) == 1
    code, _, err = run(capsys, "certify", "thesis-fig-2.3", "--theta", "10", "--lambda",
                       "0.7", "--cbar", "1.6", "--alpha", "0.1")
    assert code == 2 and "apply to a switching set" in err


def test_same_links_other_weights_share_a_functional():
    """Two graphs with the same links (J = I): one P serves both, so the smallest μ is 1 and
    the verified μ exceeds it only by the rounding allowance MU_ROUNDING."""
    a = Network.from_edges(2, [(1, 2)], [1], name="a")
    b = Network.from_edges(2, [(1, 2)], [1], weights=[0.8], name="b")
    cert = certify_switching([a, b], *GAINS, TAU_M)
    assert cert.certified
    assert 1.0 <= cert.mu <= (1 + MU_ROUNDING) ** 2
    assert cert.adt_threshold < 1e-5
