"""The certified collision tube (synth.tube, sim_validate.checks.tube): sound against simulation,
never certifying a scenario that collides, homogeneous in the initial errors, bad input."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from sim_validate.checks.tube import collision_tube
from sim_validate.inheritance import resolve_extends
from sim_validate.model import Gains, LoopModel
from sim_validate.scenario import load_scenario, parse_scenario
from sim_validate.simulate import simulate
from synth.exceptions import InputError
from synth.graph import Network
from synth.tube import tube_certificate

SCENARIOS = Path(__file__).resolve().parents[2] / "sim_validate" / "data" / "scenarios"


def near_slots(deviation, repulsion=True, duration=20.0,
               name="thesis-fig-3.20-square-static"):
    """A §3.3.3 scenario (graph, gains, sampling, radii; the square of Fig. 3.20 by default),
    started within ``deviation`` (m, per coordinate) of its slots at t = 0, with observers at
    the true states."""
    data = resolve_extends(yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text()), SCENARIOS,
                           f"{name}: ")
    N = len(data["initial"]["r"])
    sc0 = parse_scenario(data, base=SCENARIOS)
    slots, slot_v = sc0.formation.offsets(0.0, N, sc0.r_init.shape[1])
    slots = slots + sc0.leader_r0
    rng = np.random.default_rng(0)
    data["initial"] = {"r": (slots + deviation * rng.uniform(-1, 1, slots.shape)).tolist(),
                       "v": (sc0.leader_v0 + slot_v
                             + 0.1 * deviation * rng.uniform(-1, 1, slots.shape)).tolist()}
    data["collision"]["repulsion"] = repulsion
    data["duration"] = duration
    return observers_at_truth(parse_scenario(data, base=SCENARIOS))


def observers_at_truth(sc):
    """``sc`` with every observer started at the true state of its sender."""
    model = LoopModel(sc.networks, sc.gains)
    r_all = np.vstack([sc.leader_r0, sc.r_init])
    v_all = np.vstack([sc.leader_v0, sc.v_init])
    return dataclasses.replace(sc, rhat_init=r_all[model.senders].copy(),
                               vhat_init=v_all[model.senders].copy())


@pytest.mark.parametrize("name", ["thesis-fig-3.20-square-static",
                                  "thesis-fig-3.26-circle-static"])
@pytest.mark.parametrize("repulsion", [True, False])
def test_certified_tube_holds_along_the_simulated_run(repulsion, name):
    """Started within 0.5 m of its slots, the square (constant offsets) and the rotating
    circle (offsets with ḟ_v ≠ 0: the reduction holds because (3.6)–(3.7) feed ḟ_v forward)
    are certified collision-free; the exact simulation (repulsion on or off) keeps every
    follower inside its certified radius of its moving slot and every pair at least the
    certified distance apart (to 1e-9 m: both are computed in double precision on numbers of
    size 10)."""
    sc = near_slots(0.5, repulsion, name=name)
    tube = collision_tube(sc)
    assert tube.certified, tube.status
    assert tube.min_distance_bound > sc.collision.R
    result = simulate(sc)
    slots = result.r[:, :1, :] + result.f_r                 # leader + offsets
    deviation = np.linalg.norm(result.r[:, 1:, :] - slots, axis=2).max(axis=0)
    assert np.all(deviation <= tube.radii + 1e-9)
    assert result.extra["min_distance"] >= tube.min_distance_bound - 1e-9
    # the bound is not vacuous: the radii are within a factor 10 of the deviations reached
    assert np.all(tube.radii <= 10 * np.maximum(deviation, 0.05))


@pytest.mark.parametrize("name", ["thesis-fig-3.20-square-static-no-repulsion",
                                  "thesis-fig-3.24-square-input-no-repulsion",
                                  "thesis-fig-3.26-circle-static-no-repulsion",
                                  "thesis-fig-3.28-circle-input-no-repulsion"])
def test_scenarios_that_collide_are_not_certified(name):
    """The four "-no-repulsion" scenarios come within 2r in simulation (0.14–0.31 m): none may
    be certified collision-free."""
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    tube = collision_tube(sc)
    assert not tube.certified and tube.status
    if tube.min_distance_bound is not None:
        assert tube.min_distance_bound <= 2 * sc.collision.r


def test_tube_is_homogeneous_in_the_initial_errors():
    """With a leader without input, V(0) is quadratic in the initial errors and the certificate
    does not depend on them: doubling the errors doubles every radius (relative 1e-12)."""
    sc = near_slots(0.5)
    one = collision_tube(sc)
    N, m = sc.r_init.shape
    f_r = sc.formation.offsets(0.0, N, m)[0]
    doubled = observers_at_truth(dataclasses.replace(sc, r_init=f_r + 2 * (sc.r_init - f_r),
                                                     v_init=2 * sc.v_init))
    two = collision_tube(doubled)
    np.testing.assert_allclose(two.radii, 2 * one.radii, rtol=1e-12)


def test_bad_input_is_refused():
    sc = near_slots(0.5)
    net, g = sc.networks[0], sc.gains
    N = net.N
    L = LoopModel([net], g).n_links
    e0, xt0, f = np.zeros((N, 2, 2)), np.zeros((L, 2, 2)), np.zeros((N, 2))
    with pytest.raises(InputError, match="R > 2r"):
        tube_certificate(net, g.theta, g.lam, g.cbar, 0.2, 0.01, e0, xt0, f, 0.5, 0.25)
    with pytest.raises(InputError, match="offsets"):
        tube_certificate(net, g.theta, g.lam, g.cbar, 0.2, 0.01, e0, xt0, f[:-1], 2.0, 0.25)
    with pytest.raises(InputError, match="initial errors"):
        tube_certificate(net, g.theta, g.lam, g.cbar, 0.2, 0.01, e0[:, :1], xt0, f, 2.0, 0.25)


def test_one_loop_certificate_serves_every_scenario_of_the_loop(monkeypatch):
    """The whole-loop certificate is searched once per loop (synth.tube._LOOP_CACHE): a second
    scenario of the same loop (other initial errors and offsets) solves nothing, and its tube
    is the one a fresh search gives, to the bit; another τ_M is a new search."""
    import synth.tube as tube

    net = Network.from_edges(2, [(1, 2)], leader=[1])
    searches = []
    search = tube._search_loop_certificate

    def counted(*args):
        searches.append(args[1])
        return search(*args)

    monkeypatch.setattr(tube, "_search_loop_certificate", counted)
    monkeypatch.setattr(tube, "_LOOP_CACHE", type(tube._LOOP_CACHE)(tube._LOOP_CACHE.size))
    L = LoopModel([net], Gains(10, 1, 1)).n_links
    e0, xt0 = 0.1 * np.ones((2, 2, 2)), 0.05 * np.ones((L, 2, 2))
    f1, f2 = np.array([[5.0, 0.0], [0.0, 5.0]]), np.array([[8.0, 0.0], [-8.0, 0.0]])
    args = (net, 10, 1, 1, 0.1, 0.01)
    first = tube_certificate(*args, e0, xt0, f1, 2.0, 0.25, delta0=0.03)
    second = tube_certificate(*args, 2 * e0, xt0, f2, 2.0, 0.25, delta0=0.03)
    assert searches == [0.1] and first.certified
    tube._LOOP_CACHE.clear()
    fresh = tube_certificate(*args, 2 * e0, xt0, f2, 2.0, 0.25, delta0=0.03)
    assert searches == [0.1, 0.1] and fresh.as_dict() == second.as_dict()
    tube_certificate(net, 10, 1, 1, 0.05, 0.01, e0, xt0, f1, 2.0, 0.25, delta0=0.03)
    assert searches == [0.1, 0.1, 0.05]
