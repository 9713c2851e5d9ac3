"""Certificates that cannot be fooled (issue 14): every method's re-verification rejects a
tampered certificate, and accepts the untampered one.

For each certificate method a certificate is computed at (or within the bisection tolerance
of) the method's largest certified τ_M on a small case, then re-verified from its numbers:

(a) the same matrices at ``1.1 τ_M``;
(b) one multiplier scaled where a tight condition must break (the case names it and why);
(c) two blocks exchanged (two entries or blocks of P, two nodes, two links, two modes, two
    network blocks).

Each must be rejected, and the untampered certificate accepted (so that each test can fail
both ways).  Methods, from :data:`synth.certify.verify.METHODS`, ``synth certify --method`` and the
other certificate modules:

=================  =====================================================================
case               certificate (verifier)
=================  =====================================================================
jensen, wirtinger  :func:`synth.certify.verify.verify_values` on the standard benchmark
looped, clock      the same (``synth certify --loop --method looped|clock``)
lifted             :func:`synth.certify.lifted.lifted_verification` on the standard benchmark
lifted-network     :func:`synth.certify.network.verify_network` of ``--method lifted`` on a path
modal              :func:`synth.certify.spectral.verify_block` (modal form of ``--method spectral``)
dense              :func:`synth.certify.spectral.verify_block` (dense form of ``--method spectral``)
polynomial         the same verifier, the polynomial form (:mod:`synth.certify.polynomial`)
network            :func:`synth.certify.network.verify_network`: the cascade of monolithic blocks
                   (``--method wirtinger``; ``auto`` assigns the default example's blocks to
                   the same wirtinger LMI, and its spectral blocks are the modal/dense cases)
switched           :func:`synth.switched.verify_switching` (a switching set)
=================  =====================================================================

Left out, with the reason:

* the input-to-state certificates (``with_input=True``: ``--delta0``, the collision tube of
  :mod:`synth.tube`): the wirtinger/jensen functional with one more scalar μ, verified by the
  same :func:`synth.certify.verify.verify_values` (the jensen and wirtinger cases); they certify a
  bound at a given τ_M, not a largest τ_M, and the tube has no matrices of its own (it
  evaluates the loop certificate's P);
* ``synth attack``: a falsification search (destabilising schedules), not a certificate;
* Theorem 24/29 (``synth gains``): closed-form analytic conditions, not numerical certificates
  (the proof checker decides them).

Runtime: 11.5 s for the whole module on the unloaded 2-core machine (30 s with it loaded).
"""

import dataclasses
import functools
import json
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pytest

from synth.certify import CertificateStatus, certify, max_tau_M, verify_values
from synth.certify import checks as checks_module
from synth.certify import search as certify_module
from synth.certify.loop import zoh_loop
from synth.examples import load_example
from synth.graph import Network

BENCH = zoh_loop([[0, 1], [0, -0.1]], [[0], [0.1]], [[-3.75, -11.5]])
#: τ_M factor of tamper (a).
LONGER = 1.1
#: Multiplier factor of tamper (b).
SCALE = 1.01


@dataclass
class Case:
    """A certificate near its method's largest τ_M, with its verifier and tamperings."""

    tau: float
    cert: object
    verify: Callable  # verify(cert, tau) -> (ok, message)
    scale: Callable   # tamper (b)
    swap: Callable    # tamper (c)
    tight: str        # which condition tamper (b) breaks, and why it is tight


BUILDERS = {}


def _builder(name):
    def register(fn):
        BUILDERS[name] = fn
        return fn
    return register


def _scaled(values, name, factor):
    out = dict(values)
    v = values[name]
    out[name] = [x * factor for x in v] if isinstance(v, list) else v * factor
    return out


def _swap_diagonal(values):
    """P's two diagonal entries (1 x 1 blocks: the benchmark's P is 2 x 2) exchanged."""
    P = np.array(values["P"], dtype=float)
    P[0, 0], P[1, 1] = P[1, 1], P[0, 0]
    return dict(values, P=P)


def _monolithic(method, rel_tol, multiplier, tight):
    tau, cert = max_tau_M(BENCH, method=method, rel_tol=rel_tol)
    assert cert.certified, cert.status

    def verify(values, tau_M):
        v = verify_values(BENCH, method, values, tau_M)
        return v.ok, v.message

    return Case(tau, cert.values, verify, lambda v: _scaled(v, multiplier, SCALE),
                _swap_diagonal, tight)


# rel_tol 1e-4: with the default 1e-3 the jensen and wirtinger certificates keep a relative
# margin of 2.5e-3, which a 1 % change of one multiplier does not use up
@_builder("jensen")
def _jensen():
    return _monolithic("jensen", 1e-4, "W", "the LMI is homogeneous in (P, W) and singular at "
                       "the largest tau_M: W alone scaled leaves the ray of solutions")


@_builder("wirtinger")
def _wirtinger():
    return _monolithic("wirtinger", 1e-4, "W", "as jensen: the Wirtinger weight against P")


@_builder("looped")
def _looped():
    return _monolithic("looped", 1e-3, "W", "the vertex LMI at d = tau_M (relative margin "
                       "1.6e-4 at the largest tau_M): its Wirtinger cost tau_M^2 W grows")


@_builder("clock")
def _clock():
    tau, cert = max_tau_M(BENCH, method="clock", rel_tol=1e-3)
    assert cert.certified, cert.status

    def verify(values, tau_M):
        v = verify_values(BENCH, "clock", values, tau_M)
        return v.ok, v.message

    def scale(values):  # P(tau_M) x 1.01
        nodes = list(values["P_nodes"])
        nodes[-1] = nodes[-1] * SCALE
        return {"P_nodes": nodes}

    def swap(values):  # P(0) and P(tau_M) exchanged
        nodes = list(values["P_nodes"])
        nodes[0], nodes[-1] = nodes[-1], nodes[0]
        return {"P_nodes": nodes}

    return Case(tau, cert.values, verify, scale, swap,
                "the jump J P(tau_M) J <= P(0) after the longest interval, tight at the "
                "largest tau_M")


@_builder("lifted")
def _lifted():
    from synth.certify.lifted import lifted_verification, max_tau_lifted

    # rel_tol 1e-5 (1.72941 s against the exact 1.729414 s): at 1e-4 the certificate keeps a
    # margin that a 1 % change of one entry of P does not use up
    tau, cert = max_tau_lifted(BENCH, hi=1.72, rel_tol=1e-5)
    assert cert.certified, cert.status

    def verify(P, tau_M):
        v = lifted_verification(BENCH, P, tau_M)
        return v.ok, v.message

    def scale(P):
        P = np.array(P)
        P[1, 1] *= SCALE
        return P

    return Case(tau, cert.values["P"], verify, scale,
                lambda P: _swap_diagonal({"P": P})["P"],
                "the vertex LMIs of the last cells (h -> tau_M), whose decrease vanishes at the "
                "limit; P's (2, 2) entry moves P off the nearly unique solution")


def _network_case(net, cert, verify_network, scale, swap, tight):
    def verify(c, tau_M):
        v = verify_network(net, c, tau_M)
        return v.ok, v.message

    return Case(cert.tau_M, cert, verify, scale, swap, tight)


def _binding_and_pair(cert):
    """The row with the smallest margin (the binding block) and two rows of distinct blocks
    with the same sizes (the binding one's size when possible)."""
    rows = cert.components
    k = min(range(len(rows)), key=lambda i: rows[i]["margin"])
    size = (rows[k]["states"], rows[k]["clocks"])
    same = [i for i, r in enumerate(rows) if (r["states"], r["clocks"]) == size]
    other = next(i for i in same if rows[i]["same_as"] != rows[k]["same_as"])
    return k, other


def _replace_certificate(cert, index, new):
    certs = list(cert.certificates)
    certs[index] = new
    return dataclasses.replace(cert, certificates=certs)


def _swap_certificates(cert, i, j):
    certs = list(cert.certificates)
    certs[i], certs[j] = certs[j], certs[i]
    return dataclasses.replace(cert, certificates=certs)


@_builder("network")
def _network():
    from synth.certify.network import certify_network, verify_network

    net = load_example("thesis-fig-2.3")
    gains = (13.0, 1.2, 1.0)
    tau = certify_network(net, *gains, 0.1, method="wirtinger", max_tau=True).tau_M_max
    cert = certify_network(net, *gains, tau, method="wirtinger")
    assert cert.certified and cert.decomposed, cert.status
    k, other = _binding_and_pair(cert)

    def scale(c):
        block = c.certificates[k]
        return _replace_certificate(c, k, dataclasses.replace(
            block, values=_scaled(block.values, "W", SCALE)))

    return _network_case(net, cert, verify_network, scale,
                         lambda c: _swap_certificates(c, k, other),
                         "the binding block's wirtinger LMI (relative margin 2e-8 at the "
                         "network's largest tau_M, the smallest over its blocks)")


@_builder("lifted-network")
def _lifted_network():
    from synth.certify.lifted import certify_lifted
    from synth.certify.loop import consensus_loop, link_components
    from synth.certify.network import certify_network_lifted, verify_network

    # leader -> 1 -> 2 with weight 0.5: the two followers' blocks differ, the two links' agree
    net = Network.from_edges(2, [(1, 2)], [1], weights=[0.5], name="path")
    gains = (8.0, 0.8, 1.0)
    blocks = link_components(net, consensus_loop(net, *gains, structure="full"))
    distinct = list({blk.signature(): blk for blk in blocks}.values())

    def largest(blk, lo, hi, rel_tol):  # bisection, certified at lo, not at hi
        while hi - lo > rel_tol * lo:
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if certify_lifted(blk, mid).certified else (lo, mid)
        return lo, hi

    # the largest tau_M of the cascade is the smallest block value (0.316 s, the others 0.356
    # and 0.393 s, all in [0.25, 0.45]): 3 % brackets for all, then 1e-3 for the binding one
    brackets = [largest(blk, 0.25, 0.45, 0.03) for blk in distinct]
    binding = min(range(len(distinct)), key=lambda i: brackets[i][0])
    tau = largest(distinct[binding], *brackets[binding], 1e-3)[0]
    assert all(b[0] > brackets[binding][1] for i, b in enumerate(brackets) if i != binding)
    cert = certify_network_lifted(net, *gains, tau)
    assert cert.certified, cert.status
    rows = cert.components
    k = min(range(len(rows)), key=lambda i: rows[i]["margin"])
    other = next(i for i, r in enumerate(rows) if r["states"] == rows[k]["states"]
                 and r["same_as"] != rows[k]["same_as"])

    def scale(c):
        block = c.certificates[k]
        P = np.array(block.values["P"])
        P[-1, -1] *= SCALE
        return _replace_certificate(c, k, dataclasses.replace(block, values={"P": P}))

    return _network_case(net, cert, verify_network, scale,
                         lambda c: _swap_certificates(c, k, other),
                         "the binding block's vertex LMIs at the last cells, as lifted")


def _spectral_block():
    from synth.certify.spectral import block_data

    # a directed 6-ring with a chord, pinned at followers 1 and 4 (tests/synth/test_spectral)
    net = Network(list(range(6)) + [1], [(k + 1) % 6 for k in range(6)] + [4], np.ones(7),
                  np.array([1.0, 0, 0, 1.0, 0, 0]), name="ring-6")
    return block_data(net, range(6))


GAINS = (8.0, 0.8, 1.0)


def _block_verify(block):
    from synth.certify.spectral import verify_block

    def verify(cert, tau_M):
        if tau_M != cert.tau_M:
            link = None if cert.link is None else dataclasses.replace(cert.link, tau_M=tau_M)
            cert = dataclasses.replace(cert, tau_M=tau_M, link=link)
        ok, checks = verify_block(block, *GAINS, cert)
        return ok, checks["failed"]

    return verify


@_builder("modal")
def _modal():
    from synth.certify.spectral import block_max_tau

    block = _spectral_block()
    tau, cert = block_max_tau(block, *GAINS, form="modal")
    assert cert.certified and cert.form == "modal", cert.status

    def scale(c):  # the link gain gamma / 1.01
        return dataclasses.replace(c, link=dataclasses.replace(c.link,
                                                               gamma=c.link.gamma / SCALE))

    def swap(c):  # the first and last modes' X exchanged
        modes = list(c.modes)
        (m0, X0), (m1, X1) = modes[0], modes[-1]
        return dataclasses.replace(c, modes=[(m0, X1)] + modes[1:-1] + [(m1, X0)])

    return Case(tau, cert, _block_verify(block), scale, swap,
                "the link LMI: its gain is the minimal one inflated by 1 % (gamma^2 x 1.01), "
                "so gamma / 1.01 must break it (a larger gamma only loosens the link LMI and "
                "the mode LMIs keep 2 % of room at the modal search's tau_M)")


@_builder("dense")
def _dense():
    from synth.certify.dense import dense_max_tau
    from synth.certify.spectral import block_data

    net = Network(list(range(3)), [(k + 1) % 3 for k in range(3)], np.ones(3),
                  np.array([1.0, 0, 0]), name="ring-3")
    block = block_data(net, range(3))
    tau, cert = dense_max_tau(block, *GAINS)
    assert cert.certified and cert.form == "dense", cert.status
    d = cert.network

    def scale(c):  # every supply weight rho_l x 1.01
        return dataclasses.replace(c, network=dataclasses.replace(d, rho=d.rho * SCALE))

    def swap(c):  # two links with different senders exchanged
        senders = [s for _, s, _ in block.link_list]
        i = next(k for k in range(len(senders)) if senders[k] >= 0)
        j = next(k for k in range(len(senders)) if senders[k] >= 0
                 and senders[k] != senders[i])
        order = list(range(len(senders)))
        order[i], order[j] = j, i
        return dataclasses.replace(c, network=dataclasses.replace(
            d, rho=d.rho[order], g=d.g[order], b=d.b[order], link_P=d.link_P[order],
            link_W=d.link_W[order]))

    return Case(tau, cert, _block_verify(block), scale, swap,
                "each link LMI absorbs its supply -rho_l z^2; at the largest tau_M a link "
                "LMI is tight, so raising every rho_l breaks it")


@_builder("polynomial")
def _polynomial():
    from synth.certify.dense import dense_max_tau
    from synth.certify.spectral import block_data

    net = Network(list(range(3)), [(k + 1) % 3 for k in range(3)], np.ones(3),
                  np.array([1.0, 0, 0]), name="ring-3")
    block = block_data(net, range(3))
    tau, cert = dense_max_tau(block, *GAINS, structure="polynomial")
    assert cert.certified and cert.form == "polynomial", cert.status
    d = cert.network

    def scale(c):  # every supply weight rho_l x 1.01
        return dataclasses.replace(c, network=dataclasses.replace(d, rho=d.rho * SCALE))

    def swap(c):  # the network P of followers 1 and 2 exchanged (rows and columns)
        order = np.r_[6:12, 0:6, 12:18]
        return dataclasses.replace(c, network=dataclasses.replace(
            d, P=d.P[np.ix_(order, order)]))

    return Case(tau, cert, _block_verify(block), scale, swap,
                "as for the dense form (P = P(Z) is one of its Lyapunov matrices): at the "
                "largest tau_M a link LMI is tight, so raising every rho_l breaks it; the "
                "pinned follower and the others are not interchangeable in P")


@_builder("switched")
def _switched():
    from synth.switched import MU_MAX, _joint_problem, _try, switching_set, verify_switching

    a = Network.from_edges(2, [(1, 2)], [1], name="a")
    b = Network.from_edges(2, [(2, 1)], [2], name="b")
    sset = switching_set([a, b], 10.0, 0.7, 1.6)
    alpha = 0.3  # fixed rate between switchings

    def at(tau):
        return _try(_joint_problem(sset, tau), sset, alpha, MU_MAX, {"solves": 0,
                                                                       "seconds": 0.0})

    lo, hi = 0.2, 0.3  # certified, not certified (0.216 s is the limit at this rate)
    point = at(lo)
    assert point is not None and at(hi) is None
    while hi - lo > 1e-3 * lo:  # the largest tau_M with a joint certificate at this rate
        mid = (lo + hi) / 2
        found = at(mid)
        lo, hi, point = (mid, hi, found) if found is not None else (lo, mid, point)
    mu = point.mu
    p, q = max(point.verified.mu_pairs, key=point.verified.mu_pairs.get)

    def verify(cert, tau_M):
        P, W = cert
        v = verify_switching(sset, P, W, tau_M, alpha, mu=mu)
        return v.ok, v.reason

    def scale(cert):  # mode q's functional (P_q, W_q) x 1.01: its own LMI still holds
        P, W = list(cert[0]), list(cert[1])
        P[q], W[q] = P[q] * SCALE, W[q] * SCALE
        return P, W

    def swap(cert):  # the two modes' P exchanged
        P, W = cert
        return [P[1], P[0]], W

    return Case(lo, (point.P, point.W), verify, scale, swap,
                f"the jump {sset.names[p]} -> {sset.names[q]}: mu is the largest of the "
                "pairs' bounds, so with the certificate's mu the jump J^T P_q J <= mu P_p is "
                "tight; scaling mode q's whole functional keeps its LMI (homogeneous) and "
                "breaks only the jump")


@functools.lru_cache(maxsize=None)
def _case(name):
    """The case ``name``, built once per test session."""
    return BUILDERS[name]()


@pytest.fixture(scope="module", params=sorted(BUILDERS))
def case(request):
    return _case(request.param)


def test_untampered_certificate_is_accepted(case):
    ok, message = case.verify(case.cert, case.tau)
    assert ok, message


@pytest.mark.parametrize("tamper", ["tau_M x 1.1", "multiplier", "block swap"])
def test_tampered_certificate_is_rejected(case, tamper):
    if tamper == "tau_M x 1.1":
        ok, message = case.verify(case.cert, LONGER * case.tau)
    elif tamper == "multiplier":
        ok, message = case.verify(case.scale(case.cert), case.tau)
    else:
        ok, message = case.verify(case.swap(case.cert), case.tau)
    assert not ok, f"{tamper} accepted ({case.tight})"
    assert message


def test_switched_multiplier_breaks_the_jump_not_the_modes():
    """The switched case's tamper (b) is rejected by the jump bound (the claimed μ), not by a
    mode LMI: the check of a claimed μ is what it exercises."""
    case = _case("switched")
    ok, message = case.verify(case.scale(case.cert), case.tau)
    assert not ok and message.startswith("jump ") and "fails" in message


# ------------------------------------------------------------- the outcome when undecided
def test_margin_below_tolerance_is_not_certified(monkeypatch, capsys, tmp_path):
    """A certificate whose every margin is positive but not above the tolerance is reported
    "not certified (margin below tolerance)", by the library and by the command line."""
    cert = certify(BENCH, 1.0, method="wirtinger")
    assert cert.certified and 0 < cert.margin < 0.5
    monkeypatch.setattr(checks_module, "VERIFY_TOLERANCE", 0.5)  # above every margin
    check = verify_values(BENCH, "wirtinger", cert.values, 1.0)
    assert check.outcome is CertificateStatus.MARGIN_BELOW_TOLERANCE and not check.ok
    again = certify(BENCH, 1.0, method="wirtinger")
    assert not again.certified
    assert again.outcome is CertificateStatus.MARGIN_BELOW_TOLERANCE
    assert again.status.startswith("not certified (margin below tolerance)")
    from synth.cli import main

    path = tmp_path / "bench.yaml"
    path.write_text("A: [[0, 1], [0, -0.1]]\nB: [[0], [0.1]]\nK: [[-3.75, -11.5]]\n"
                    "tau_M: 1.0\n")
    code = main(["certify", "--loop", str(path), "--method", "wirtinger", "--json"])
    row = json.loads(capsys.readouterr().out)["methods"][0]
    assert code == 3 and not row["certified"]
    assert row["status"].startswith("not certified (margin below tolerance)")


def test_status_values_are_the_report_texts():
    assert [s.value for s in CertificateStatus] == [
        "certified", "not certified", "not certified (margin below tolerance)",
        "not certified (solver failure)"]
    assert str(CertificateStatus.CERTIFIED) == "certified"
    cert = certify(BENCH, 1.0)
    assert cert.outcome is CertificateStatus.CERTIFIED and cert.status == "certified"
    assert json.loads(json.dumps(cert.as_dict()))["status"] == "certified"


# ------------------------------------------------------------- the solve cache
def test_solve_cache_is_keyed_on_content_not_identity():
    """Regression (issue 14): the cache of built problems was keyed on ``id(system)``, so a
    system changed in place re-used the problem built from its old matrices.  It is keyed on
    the content now: an equal copy shares the problem, a changed system does not."""
    system = zoh_loop([[0, 1], [0, -0.1]], [[0], [0.1]], [[-3.75, -11.5]])
    built = certify_module._built(system, "wirtinger", False, 32)
    twin = dataclasses.replace(system)  # another object, the same content
    assert certify_module._built(twin, "wirtinger", False, 32) is built
    system.A[0, 0] = -0.5  # changed in place: another problem
    assert certify_module._built(system, "wirtinger", False, 32) is not built
    cert = certify(system, 1.0)
    assert cert.certified and verify_values(system, "wirtinger", cert.values, 1.0).ok
    assert math.isfinite(cert.margin)
