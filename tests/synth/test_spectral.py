"""The scalable (spectral) certificate: closed forms, soundness against exact periodic limits,
re-verification of tampered certificates, size limits and the tuner's worker independence."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from synth.certify.loop import consensus_loop
from synth.certify.network import certify_network, check_size
from synth.certify.spectral import (
    block_data,
    block_max_tau,
    certify_block,
    certify_link,
    mode_gains,
    mode_matrices,
    periodic_limit,
    verify_block,
    verify_link,
)
from synth.certify.tune import screen, tune
from synth.exceptions import InputError
from synth.graph import Network


def ring(N, pinned=(0,), chord=None):
    """A directed ring 1 -> 2 -> ... -> N -> 1 (0-based arrays), optionally with a chord."""
    s = list(range(N))
    r = [(k + 1) % N for k in range(N)]
    if chord is not None:
        s.append(chord[0])
        r.append(chord[1])
    pins = np.zeros(N)
    pins[list(pinned)] = 1.0
    return Network(s, r, np.ones(len(s)), pins, name=f"ring-{N}")


def undirected_ring(N, pinned=(0,)):
    s = list(range(N)) + [(k + 1) % N for k in range(N)]
    r = [(k + 1) % N for k in range(N)] + list(range(N))
    pins = np.zeros(N)
    pins[list(pinned)] = 1.0
    return Network(s, r, np.ones(len(s)), pins, name=f"undirected-ring-{N}")


def undirected_path(N):
    s = list(range(N - 1)) + list(range(1, N))
    r = list(range(1, N)) + list(range(N - 1))
    pins = np.zeros(N)
    pins[0] = 1.0
    return Network(s, r, np.ones(len(s)), pins, name=f"path-{N}")


def monodromy_radius(system, h, phases):
    """Spectral radius of one period ``h`` of the loop when link l is sampled at the times
    ``phases[l] + k h`` (synchronous when every phase is 0): an exact computation on the whole
    loop, independent of the modal reduction."""
    n, p = system.n, system.p
    flow = system.flow
    events = sorted(set(float(f) for f in phases))
    Phi = np.eye(n + p)
    t = 0.0
    for ev in events + [h]:
        Phi = expm(flow * (ev - t)) @ Phi
        t = ev
        if ev < h:
            J = np.eye(n + p)
            for li, f in enumerate(phases):
                if float(f) == ev:
                    J[n + li, n + li] = 0.0
            Phi = J @ Phi
    return float(np.max(np.abs(np.linalg.eigvals(Phi))))


# --------------------------------------------------------------------------- closed forms
def test_mode_transfer_matches_its_closed_form():
    """mode_gains' closed form T_k(s) = c̄ g_r k_L / (1 + c̄ μ q) against the state space of
    mode_matrices, at several complex μ and s (relative 1e-10: both are a few flops of double
    precision on well-scaled numbers)."""
    theta, lam, cbar = 8.0, 0.8, 0.7
    for mu in (0.3, 1.0 + 0.5j, 2.4 - 0.9j):
        A, B, C = mode_matrices(mu, theta, lam, cbar)
        for s in (0.7j - 0.1, 3.0j, 40.0j - 0.3):
            T = (C @ np.linalg.solve(s * np.eye(6) - A, B))[0, 0]
            q = ((2 * lam * s + lam**2) / s**2
                 - (lam**2 + 2 * lam * (s + 2 * theta)) / (s + theta)**2)
            kl = (lam**2 * (2 * theta * s + theta**2) + 2 * lam * theta**2 * s) / (s + theta)**2
            closed = cbar * (s + 2 * theta) / (s + theta)**2 * kl / (1 + cbar * mu * q)
            assert abs(T - closed) <= 1e-10 * abs(closed)


def test_mode_gain_is_infinite_for_an_unstable_mode():
    # a large eigenvalue of H with a large cbar destabilises the observer-based loop (the
    # consensus gain c̄ μ λ approaches the observer's θ)
    assert np.isinf(mode_gains([60.0], 8.0, 0.8, 1.0)[0])
    assert np.isfinite(mode_gains([1.0], 8.0, 0.8, 1.0)[0])


@pytest.mark.parametrize("net", [ring(5), ring(6, pinned=(0, 3), chord=(1, 4)),
                                 undirected_path(4)], ids=["ring5", "ring6-chord", "path4"])
def test_reduced_periodic_limit_is_the_monodromy_limit(net):
    """The modal reduction of the synchronous monodromy gives the same first unstable period
    as the whole loop's monodromy, on the same grid (an exact identity up to the grid)."""
    theta, lam, cbar = 8.0, 0.8, 1.0
    system = consensus_loop(net, theta, lam, cbar)
    grid = np.linspace(0.005, 1.0, 200)
    direct = next((h for h in grid if monodromy_radius(system, h, [0.0] * system.L) >= 1),
                  math.inf)
    assert periodic_limit(block_data(net, range(net.N)), theta, lam, cbar, 1.0, 200) == \
        pytest.approx(direct, rel=1e-12)


# ------------------------------------------------------------------------------ soundness
@st.composite
def small_networks(draw):
    N = draw(st.integers(3, 6))
    pairs = set()
    order = list(range(N))
    for k in range(1, N):  # a spanning tree from follower 0, then extra edges (cycles)
        pairs.add((draw(st.integers(0, k - 1)), k))
    for _ in range(draw(st.integers(1, N))):
        j, i = draw(st.integers(0, N - 1)), draw(st.integers(0, N - 1))
        if i != j:
            pairs.add((j, i))
    pins = np.zeros(N)
    pins[0] = 1.0
    if draw(st.booleans()):
        pins[draw(st.integers(1, N - 1))] = 1.0
    s, r = zip(*sorted(pairs))
    return Network(s, r, np.ones(len(s)), pins, name="hyp"), order


@pytest.mark.parametrize("form", ["modal", "dense"])
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.function_scoped_fixture])
@given(case=small_networks(),
       gains=st.sampled_from([(8.0, 0.8, 1.0), (12.0, 1.0, 0.5), (6.0, 0.5, 1.0)]))
def test_spectral_never_certifies_an_unstable_periodic_pattern(form, case, gains):
    """At the largest τ_M the spectral certificate claims (both forms of condition 2),
    synchronous periodic sampling with period τ_M and a per-link pattern (half of the links
    sampled half a period later) are both stable: the exact monodromy of the whole loop has
    spectral radius < 1."""
    net, _ = case
    theta, lam, cbar = gains
    block = block_data(net, range(net.N))
    tau, cert = block_max_tau(block, theta, lam, cbar, form=form)
    if tau is None:
        return
    assert cert.certified and verify_block(block, theta, lam, cbar, cert)[0]
    system = consensus_loop(net, theta, lam, cbar)
    for phases in ([0.0] * system.L, [0.5 * tau * (k % 2) for k in range(system.L)]):
        assert monodromy_radius(system, tau, phases) < 1
    assert tau <= periodic_limit(block, theta, lam, cbar, 2.0, 2000)


def test_unstable_gains_are_not_certified():
    """(8, 0.8, 30): the consensus gain swamps the observers; the continuous-time loop itself is
    unstable (checked on the whole loop), so nothing may be certified at any τ_M."""
    net = ring(5)
    system = consensus_loop(net, 8.0, 0.8, 30.0)
    assert np.linalg.eigvals(system.A).real.max() > 0
    cert = certify_block(block_data(net, range(5)), 8.0, 0.8, 30.0, 1e-4, form="modal")
    assert not cert.certified and "Hurwitz" in cert.status
    for form in ("modal", "dense"):
        assert block_max_tau(block_data(net, range(5)), 8.0, 0.8, 30.0, form=form) == \
            (None, None)
        assert not certify_block(block_data(net, range(5)), 8.0, 0.8, 30.0, 1e-4,
                                 form=form).certified


# --------------------------------------------------------------------- re-verification
@pytest.fixture(scope="module")
def certified_ring():
    net = ring(6, pinned=(0, 3), chord=(1, 4))
    block = block_data(net, range(net.N))
    cert = certify_block(block, 8.0, 0.8, 1.0, 0.004, form="modal")
    assert cert.certified, cert.status
    return net, block, cert


def test_the_certificate_reverifies(certified_ring):
    net, block, cert = certified_ring
    ok, checks = verify_block(block, 8.0, 0.8, 1.0, cert)
    assert ok and checks["failed"] is None
    assert checks["modes"] == net.N and checks["link"] > 0 and checks["residual"] >= 0


def test_link_certificate_at_a_longer_interval_is_rejected(certified_ring):
    _, block, cert = certified_ring
    longer = dataclasses.replace(cert.link, tau_M=cert.link.tau_M * 1.1)
    assert not verify_link(longer)[0]
    # and a block certificate carrying it claims another τ_M than its link: rejected
    assert not verify_block(block, 8.0, 0.8, 1.0, dataclasses.replace(cert, link=longer))[0]


@pytest.mark.parametrize("factor", [0.5, 3.0])
def test_scaled_link_multiplier_is_rejected(certified_ring, factor):
    _, block, cert = certified_ring
    tampered = dataclasses.replace(cert.link, Wz=cert.link.Wz * factor)
    assert not verify_link(tampered)[0]


def test_smaller_link_gain_is_rejected(certified_ring):
    _, block, cert = certified_ring
    assert not verify_link(dataclasses.replace(cert.link, gamma=cert.link.gamma * 0.9))[0]


def test_mode_certificates_swapped_between_modes_are_rejected(certified_ring):
    _, block, cert = certified_ring
    modes = list(cert.modes)
    (m0, X0), (m1, X1) = modes[0], modes[-1]
    swapped = [(m0, X1)] + modes[1:-1] + [(m1, X0)]
    assert not verify_block(block, 8.0, 0.8, 1.0, dataclasses.replace(cert, modes=swapped))[0]


def test_missing_mode_certificate_is_rejected(certified_ring):
    _, block, cert = certified_ring
    ok, checks = verify_block(block, 8.0, 0.8, 1.0, dataclasses.replace(cert,
                                                                       modes=cert.modes[1:]))
    assert not ok and "no certificate" in checks["failed"]


def test_certificate_for_another_graph_is_rejected(certified_ring):
    net, _, cert = certified_ring
    other = block_data(ring(6, pinned=(0,)), range(6))
    assert not verify_block(other, 8.0, 0.8, 1.0, cert)[0]


def test_certificate_for_other_gains_is_rejected(certified_ring):
    _, block, cert = certified_ring
    assert not verify_block(block, 8.0, 0.8, 2.0, cert)[0]


@pytest.fixture(scope="module")
def dense_ring():
    net = ring(6, pinned=(0, 3), chord=(1, 4))
    block = block_data(net, range(net.N))
    # 0.094 s lies between the dense form's limits without (0.0921 s) and with (0.0957 s) the
    # phase terms, so that every certificate there needs them (notebook 03, section 7)
    cert = certify_block(block, 8.0, 0.8, 1.0, 0.094, form="dense")
    assert cert.certified and cert.form == "dense", cert.status
    return block, cert


def test_dense_form_is_tighter_than_the_modal_one(dense_ring):
    """On this non-normal 6-follower block the modal tie loses the eigenvector conditioning
    (it reaches 0.043 s): the modal form cannot certify τ_M = 0.06 s, the dense form certifies
    0.094 s (it reaches 0.0957 s; the synchronous periodic limit 0.189 s is checked against it
    below)."""
    block, cert = dense_ring
    assert not certify_block(block, 8.0, 0.8, 1.0, 0.06, form="modal").certified
    assert periodic_limit(block, 8.0, 0.8, 1.0, 1.0, 1000) > 0.094
    assert verify_block(block, 8.0, 0.8, 1.0, cert)[0]


@pytest.mark.parametrize("tamper", ["P", "rho", "no-phase", "phase", "link", "swap", "tau",
                                    "gains", "graph"])
def test_tampered_dense_certificates_are_rejected(dense_ring, tamper):
    """Each part of a dense certificate is re-checked: the network's P, a link's supply weight
    ρ_l scaled by 0.1, the phase multipliers b_l removed or scaled by 10, one link's storage
    P_l scaled, the certificates of two links with different senders swapped, the certificate
    re-checked at τ_M x 1.1, for other gains, or for another graph."""
    block, cert = dense_ring
    d = cert.network
    gains = (8.0, 0.8, 1.0)
    if tamper == "P":
        P = d.P * np.diag([1.0] * (len(d.P) - 1) + [0.2])
        cert = dataclasses.replace(cert, network=dataclasses.replace(d, P=P))
    elif tamper == "rho":
        rho = d.rho.copy()
        rho[0] *= 0.1
        cert = dataclasses.replace(cert, network=dataclasses.replace(d, rho=rho))
    elif tamper == "no-phase":  # at 0.094 s every certificate needs its phase terms
        cert = dataclasses.replace(cert, network=dataclasses.replace(d, b=0 * d.b))
    elif tamper == "phase":
        cert = dataclasses.replace(cert, network=dataclasses.replace(d, b=10 * d.b))
    elif tamper == "link":
        link_P = d.link_P.copy()
        link_P[1] *= 0.5
        cert = dataclasses.replace(cert, network=dataclasses.replace(d, link_P=link_P))
    elif tamper == "swap":
        senders = [s for _, s, _ in block.link_list]
        i = next(k for k in range(len(senders)) if senders[k] >= 0)
        j = next(k for k in range(len(senders)) if senders[k] >= 0 and senders[k] != senders[i]
                 and abs(d.g[k] - d.g[i]) > 1e-3 * abs(d.g[i]))
        order = list(range(len(senders)))
        order[i], order[j] = j, i
        swapped = dataclasses.replace(d, rho=d.rho[order], g=d.g[order], b=d.b[order],
                                      link_P=d.link_P[order], link_W=d.link_W[order])
        cert = dataclasses.replace(cert, network=swapped)
    elif tamper == "tau":
        cert = dataclasses.replace(cert, tau_M=1.1 * 0.094)
    elif tamper == "gains":
        gains = (8.0, 0.8, 1.5)
    else:
        block = block_data(ring(6, pinned=(0,)), range(6))
    assert not verify_block(block, *gains, cert)[0]


# --------------------------------------------------------------------------- integration
def test_auto_names_the_method_of_every_block():
    """An undirected 10-follower ring is one cyclic block of 82 states: ``auto`` certifies it
    with the spectral certificate (H symmetric: κ = 1) and says so."""
    net = undirected_ring(10)
    cert = certify_network(net, 8.0, 0.8, 1.0, 0.01, method="auto")
    assert cert.certified and cert.method == "auto (spectral for 1 block(s))"
    comp = cert.components[0]
    assert comp["method"] == "spectral" and comp["followers"] == 10 and comp["clocks"] == 31
    assert comp["checked"]["modes"] == 10 and comp["kappa"] == pytest.approx(1.0, abs=1e-9)


def test_link_gain_grows_with_the_interval():
    """γ(τ) of the link is increasing and γ(τ)/τ tends to a constant (the sampling error is
    O(τ)): γ at 0.02 s between 1.9 and 2.1 times γ at 0.01 s."""
    g1, g2 = certify_link(8.0, 0.8, 0.01).gamma, certify_link(8.0, 0.8, 0.02).gamma
    assert 1.9 * g1 < g2 < 2.1 * g1


def test_monolithic_method_refuses_a_large_graph_before_allocating():
    N = 1000
    s = list(range(N))
    r = [(k + 1) % N for k in range(N)]
    pins = np.zeros(N)
    pins[0] = 1.0
    net = Network(s, r, np.ones(N), pins, name="ring-1000")
    with pytest.raises(InputError, match=r"method 'wirtinger'.*6002 states.*8003 rows.*GB"):
        check_size(net, "wirtinger")
    check_size(net, "spectral")  # fine
    check_size(net, "auto")


def test_tune_result_does_not_depend_on_jobs():
    net = undirected_ring(10)  # one block of 10 followers: the modal form (fast)
    one = tune(net, 0.01, method="spectral", budget=7, start=(8.0, 0.8, 1.0), jobs=1)
    two = tune(net, 0.01, method="spectral", budget=7, start=(8.0, 0.8, 1.0), jobs=2)
    assert sum(not e["screened"] for e in one.evaluated) == 7 and one.decay_rate > 0
    assert one.gains == two.gains and one.evaluated == two.evaluated
    assert one.decay_rate == two.decay_rate  # same computations in the same order


def test_screen_decisions_are_exact_on_the_whole_loop():
    """What the tuner's screen rules out is truly not certifiable, checked on the whole loop
    (not the modal reduction): on the directed 6-ring with (26, 5, 1) the continuous-time
    loop has an eigenvalue in the right half plane (c̄ μ λ too large against θ); with
    (12, 1.2, 1) it is Hurwitz but synchronous periodic sampling is unstable at the screened
    period 0.0375 s < τ_M = 0.05 s.  Both abscissae agree
    with the whole loop's to 1e-9 relative (one 6 x 6 and one 46 x 46 eigenproblem; the
    eigenvalue condition numbers are below 12, so the first-order rounding bound
    cond · ||A|| · eps / |λ| is below 1e-11 on any IEEE machine)."""
    net = ring(6)
    a_bad, _ = screen(net, 26.0, 5.0, 1.0, 0.05)
    whole = np.linalg.eigvals(consensus_loop(net, 26.0, 5.0, 1.0).A).real.max()
    assert a_bad > 0 and a_bad == pytest.approx(whole, rel=1e-9)
    a, limit = screen(net, 12.0, 1.2, 1.0, 0.05)
    system = consensus_loop(net, 12.0, 1.2, 1.0)
    assert a < 0 and a == pytest.approx(np.linalg.eigvals(system.A).real.max(), rel=1e-9)
    assert limit <= 0.05
    assert monodromy_radius(system, limit, [0.0] * system.L) >= 1
    # and a loop it lets through is stable at every period it screened up to tau_M
    a, limit = screen(net, 12.0, 0.4, 1.0, 0.05)
    system = consensus_loop(net, 12.0, 0.4, 1.0)
    assert a < 0 and limit > 0.05
    assert all(monodromy_radius(system, f * 0.05, [0.0] * system.L) < 1
               for f in (0.25, 0.5, 0.75, 1.0))


def test_tune_walks_from_an_unstable_start_to_certified_gains(monkeypatch):
    """On the directed 10-ring the default start (θ τ_M = 1.3, λ = 0.1 θ, c̄ = 1) does not
    stabilise even the continuous-time loop: the search climbs the screen's surrogate until a
    candidate passes, then certifies.  No LMI is solved for a screened-out candidate."""
    import synth.certify.tune as netcert

    net = ring(10)
    solved = []
    beats = netcert._beats

    def counting(network, theta, lam, cbar, *rest):
        solved.append((theta, lam, cbar))
        return beats(network, theta, lam, cbar, *rest)

    monkeypatch.setattr(netcert, "_beats", counting)
    result = tune(net, 0.05, method="spectral", budget=6)
    first = result.evaluated[0]
    assert first["screened"] and first["abscissa"] > 0 and first["decay_rate"] == -1.0
    assert result.decay_rate > 0 and result.certificate.certified
    attempted = [(e["theta"], e["lambda"], e["cbar"]) for e in result.evaluated
                 if not e["screened"]]
    assert solved == attempted and 0 < len(solved) <= 6
    assert result.screened == len(result.evaluated) - len(solved)
    g = result.gains
    assert screen(net, g["theta"], g["lambda"], g["cbar"], 0.05)[0] < 0


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_tune_refuses_bad_jobs(jobs):
    with pytest.raises(InputError, match="jobs"):
        tune(ring(4), 0.01, method="spectral", budget=2, jobs=jobs)


# ------------------------------------------------------------------------------ the CLI
@pytest.mark.parametrize("jobs", ["0", "-2", "1.5", "two"])
def test_cli_refuses_bad_jobs(jobs, capsys):
    from synth.cli import main

    with pytest.raises(SystemExit) as exc:  # argparse refuses it, exit status 2
        main(["tune", "thesis-fig-2.3", "--jobs", jobs, "--quiet"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--jobs" in err[0]


def test_cli_refuses_a_graph_too_large_for_the_method(tmp_path, capsys):
    import json

    from synth.cli import main

    N = 600
    graph = {"name": "ring-600", "followers": N,
             "edges": [[k + 1, (k + 1) % N + 1] for k in range(N)], "leader": [1]}
    path = tmp_path / "ring.json"
    path.write_text(json.dumps(graph))
    code = main(["certify", str(path), "--theta", "8", "--lambda", "0.8", "--cbar", "1",
                 "--tau-M", "0.01", "--method", "wirtinger", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "method 'wirtinger'" in err[0] and "3602 states" in err[0] and "GB" in err[0]


def test_ultimate_bound_holds_along_a_sampled_trajectory():
    """The spectral ultimate bound for |u0| <= 1 on an undirected 4-path, (8, 0.8, 1),
    τ_M = 0.01 s, against the exact sampled trajectory (synchronous period 0.01 s, one of the
    sampling sequences it covers) driven by u0 = +1 then a square wave: Σ||e_i|| stays below
    it (the simulated plateau is about 47; the bound is conservative, several hundred)."""
    from synth.certify.spectral import ultimate_bound

    net = undirected_path(4)
    bound, rate = ultimate_bound(net, 8.0, 0.8, 1.0, 0.01, 1.0)
    assert bound is not None and rate > 0
    system = consensus_loop(net, 8.0, 0.8, 1.0)
    n, p = system.n, system.p
    M = np.zeros((n + p + 1, n + p + 1))
    M[:n + p, :n + p] = system.flow
    M[:n, -1] = system.D[:, 0]
    Phi = expm(M * 0.01)
    J = np.eye(n + p + 1)
    J[n:n + p, n:n + p] = 0.0
    x = np.zeros(n + p + 1)
    worst = 0.0
    for k in range(6000):
        x[-1] = 1.0 if k < 3000 or (k // 300) % 2 else -1.0
        x = J @ (Phi @ x)
        worst = max(worst, sum(np.linalg.norm(x[2 * i:2 * i + 2]) for i in range(4)))
    assert 10 < worst < bound


def test_certify_network_reports_the_spectral_ultimate_bound():
    cert = certify_network(undirected_path(4), 8.0, 0.8, 1.0, 0.01, method="spectral",
                           delta0=0.5)
    assert cert.certified and cert.ultimate_bound is not None and cert.ultimate_bound > 0


def test_solutions_do_not_depend_on_the_call_history():
    """The cached problems are solved along one path whatever came before (see
    synth.certify.split._solve_fresh): the same network LMI gives the same bits when solved first
    in a process or after another one — what makes ``tune`` independent of ``jobs``."""
    import subprocess
    import sys

    code = ("import hashlib, numpy as np\n"
            "from synth.graph import Network\n"
            "from synth.certify.dense import solve_dense\n"
            "from synth.certify.spectral import block_data\n"
            "net = Network([0, 1, 2, 3, 4, 5, 1], [1, 2, 3, 4, 5, 0, 4], np.ones(7),"
            " np.array([1.0, 0, 0, 1, 0, 0]))\n"
            "b = block_data(net, range(6))\n"
            "if {first}: solve_dense(b, 8, .8, 1, 0.04, 0.2)\n"
            "d = solve_dense(b, 8, .8, 1, 0.05, 0.1)\n"
            "print(hashlib.sha256(d.P.tobytes() + d.rho.tobytes() + d.b.tobytes())"
            ".hexdigest())\n")
    outs = [subprocess.run([sys.executable, "-c", code.format(first=first)], check=True,
                           capture_output=True, text=True).stdout for first in (False, True)]
    assert outs[0] == outs[1] and len(outs[0].strip()) == 64


def test_cli_json_with_a_spectral_block(tmp_path, capsys):
    """The JSON report of a spectral certificate is plain JSON (no numpy scalars, no NaN or
    infinity), names the method of the block and what was re-checked."""
    import json

    from synth.cli import main

    N = 10
    edges = [[k + 1, (k + 1) % N + 1] for k in range(N)] + [[(k + 1) % N + 1, k + 1]
                                                           for k in range(N)]
    path = tmp_path / "ring.json"
    path.write_text(json.dumps({"name": "uring", "followers": N, "edges": edges,
                                "leader": [1]}))
    code = main(["certify", str(path), "--theta", "8", "--lambda", "0.8", "--cbar", "1",
                 "--tau-M", "0.01", "--json", "--quiet"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["certified"] is True
    comp = data["components"][0]
    assert comp["method"] == "spectral" and comp["structure"] == "modal"
    assert comp["checked"]["modes"] == N and comp["states"] == 2 * N + 2 * comp["clocks"]
