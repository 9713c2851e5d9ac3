"""Certificates and gain tuning for the consensus loop of a network (``synth certify/tune``).

:func:`certify_network` builds the loop (2.17)–(2.19) for given gains
(:func:`synth.sampled.consensus_loop`), splits it along the strongly connected components of
the follower graph when it is block-triangular (:func:`synth.sampled.consensus_components`; a
directed acyclic graph such as Figure 2.3 splits into one small block per follower), and
certifies every block with a method of :mod:`synth.certify` (one monolithic LMI over the block's
states and clocks) or with the scalable certificate of :mod:`synth.spectral` (one link LMI and
one small LMI per eigenvalue of the block's H; it never forms the loop's matrices).  ``auto``
chooses by size (:func:`_blocks`) and the report names the method of every block: the
monolithic LMI with a full Lyapunov matrix is tight on small blocks (it certifies τ_M =
0.041 s on the cyclic 5-follower block of a 10-follower random digraph whose periodic limit is
0.074 s), but one solve of it costs 6-17 s there and it cannot reach fleets; the spectral
certificate's dense form (:mod:`synth.dense`) reaches 0.0404 s on that block with one solve of
about 1 s per step.  The whole
loop is certified when every block is; its certified decay rate is the smallest block rate
(any smaller rate holds for the cascade) and its largest certified ``τ_M`` the smallest block
value.  The ultimate bound for a bounded leader input is certified on the whole loop.  A
:class:`NetworkCertificate` keeps its blocks' certificates, and :func:`verify_network`
re-verifies it from them alone: the decomposition (exact zero couplings) and every block's
strict conditions with their stated margins.

:func:`tune` searches (θ, λ, c̄) for the largest certified decay rate: a pattern search in
``(log θ, log(λ/θ), log c̄)`` from ``θ = 1.3/τ_M``, ``λ = 0.1 θ``, ``c̄ = 1`` with steps that halve
when no neighbour improves, within a budget of candidates and an optional time limit.  Every
candidate is first screened in milliseconds (:func:`screen`: the continuous-time loop must be
Hurwitz and synchronous periodic sampling stable at the periods up to ``τ_M``, both exact
necessary conditions); while no candidate is certified, the search climbs towards gains that
pass the screen (:func:`_surrogate`).  A candidate that passes is first asked only whether it
beats the best rate so far (one LMI per block at
``α = (1 + IMPROVEMENT) · best``; the first block that fails ends the question); only a
candidate that beats it is scored by a bisection (to 10 %) started from the best rate.  The
winner is certified again, from scratch, by :func:`certify_network`.

Identical blocks
----------------
Followers with the same in-neighbourhood (the same number of incoming links with the same
weights, pinned or not) give *identical* diagonal blocks: the same matrices, so the same LMI and
the same verdict.  Each distinct block is certified once (the blocks are compared by the bytes
of their matrices, so only exactly equal data share a certificate); on Figure 2.3, 6 distinct
blocks stand for 10 followers.
"""

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .certify import (
    CertificateStatus,
    Verification,
    certify,
    decay_rate,
    max_tau_M,
    ultimate_bound,
    verify_values,
)
from .exceptions import CertificateError, InputError
from .sampled import consensus_components, consensus_loop, link_weights, scc_order
from .spectral import SPECTRAL_LIMIT

__all__ = ["NetworkCertificate", "certify_network", "certify_network_lifted", "verify_network",
           "TuneResult", "tune",
           "FULL_LIMIT", "IMPROVEMENT", "NETWORK_METHODS", "check_size", "loop_size"]

#: Methods for a network: the monolithic LMIs of :mod:`synth.certify` (``clock`` handles one
#: clock only), the scalable certificate of :mod:`synth.spectral`, and ``auto``.
NETWORK_METHODS = ("jensen", "wirtinger", "looped", "spectral", "auto")
#: ``auto`` builds the whole loop (dense) only up to this many states (a 600-state loop's
#: dense matrices take about 10 MB); beyond, every block is certified by ``spectral``.
DENSE_LOOP_LIMIT = 600
#: ``auto`` certifies a block with the monolithic ``wirtinger`` LMI up to this many states,
#: with ``spectral`` beyond: the largest block of the default example has 10 states (the
#: monolithic LMI is the tighter one there), the cyclic block of a 10-follower random digraph
#: 48 to 70 states (one monolithic solve 7 to 39 s with a full Lyapunov matrix, and the
#: per-follower structure infeasible; see :mod:`synth.spectral`).
AUTO_BLOCK_LIMIT = 40
#: Largest LMI (rows) of one block a monolithic method accepts: 207 rows took 98 s.
MONOLITHIC_LIMIT = 300
#: Largest dense loop (bytes) a monolithic method builds.
DENSE_BYTES_LIMIT = 2 * 10**9

#: Blocks with at most this many states are retried with an unstructured Lyapunov matrix when
#: the per-follower structure fails (on cyclic blocks it is often infeasible even for the
#: continuous-time loop, see :mod:`synth.spectral`).  One solve with a full matrix took 6-17 s
#: for 48 states and 39 s for 70 (Clarabel factors the dense PSD block of its KKT system); the
#: 10-follower random digraphs of the scaling benchmark have blocks of up to 88 states.
FULL_LIMIT = 120
#: A tuning candidate replaces the best one only when it certifies a rate this much larger
#: (relative): below the 10 % resolution of the scoring bisection a "gain" is noise.
IMPROVEMENT = 0.02


def _signature(system):
    """Bytes identifying a block's LMI data exactly (equal signatures: equal certificates):
    :meth:`synth.sampled.SampledDataSystem.signature`."""
    return system.signature()


def _distinct(comps):
    """``(unique, index)``: the distinct blocks and, for each block, its unique block's index."""
    seen, unique, index = {}, [], []
    for comp in comps:
        key = comp.signature() if isinstance(comp, _Block) else _signature(comp)
        if key not in seen:
            seen[key] = len(unique)
            unique.append(comp)
        index.append(seen[key])
    return unique, index


@dataclass
class NetworkCertificate:
    """The certificate of one gain triple on a network (see the module docstring).

    ``bracket`` (``synth certify --attack``, :func:`synth.attack.bracket`) holds the smallest
    destabilising ``τ_M`` found above the largest certified one.

    ``cascade_depth`` is the number of blocks on the longest chain of the block-triangular
    loop (1 when it is certified whole).  Its claim: each block decays at its certified rate
    when its inputs vanish, so the loop decays at every rate below ``decay_rate``; blocks with
    equal rates along a chain of ``d`` blocks add a transient factor up to ``(1 + t)^{d-1}``
    (repeated exponentials convolved), which a finite simulation window sees as a lower slope.
    """

    certified: bool
    method: str
    gains: dict
    tau_M: float
    tau_m: float
    margin: float | None
    solve_seconds: float
    decomposed: bool
    components: list = field(default_factory=list)
    decay_rate: float | None = None
    tau_M_max: float | None = None
    ultimate_bound: float | None = None
    delta0: float | None = None
    status: str = ""
    cascade_depth: int = 1
    formation: str | None = None
    bracket: dict | None = None
    #: :class:`synth.certify.CertificateStatus` of the verdict (``status`` is its report text):
    #: the first uncertified block's, derived from ``certified`` when not given.
    outcome: CertificateStatus | None = None
    #: Per component (the order of ``components``): the block's certificate object
    #: (:class:`synth.certify.Certificate` or :class:`synth.splitloop.BlockCertificate`), what
    #: :func:`verify_network` re-verifies; not written to JSON.
    certificates: list = field(default_factory=list, repr=False)
    #: The ``method`` and ``structure`` arguments the certificate was computed with (to rebuild
    #: its blocks).
    request: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        if self.outcome is None:
            self.outcome = (CertificateStatus.CERTIFIED if self.certified
                            else CertificateStatus.NOT_CERTIFIED)

    def as_dict(self):
        d = {"certified": self.certified, "method": self.method, "gains": dict(self.gains),
             "tau_M": self.tau_M, "tau_m": self.tau_m, "margin": self.margin,
             "solve_seconds": self.solve_seconds, "decomposed": self.decomposed,
             "cascade_depth": self.cascade_depth,
             "components": self.components, "status": self.status}
        if self.decay_rate is not None or "decay" in self.status:
            d["decay_rate"] = self.decay_rate
        if self.tau_M_max is not None:
            d["tau_M_max"] = self.tau_M_max
        if self.delta0 is not None:
            d["ultimate_bound"] = self.ultimate_bound
            d["delta0"] = self.delta0
        if self.formation is not None:
            d["formation"] = self.formation
        if self.bracket is not None:
            d["bracket"] = self.bracket
        return d


def _pieces(network, theta, lam, cbar, structure, decompose):
    system = consensus_loop(network, theta, lam, cbar, structure)
    comps = consensus_components(network, system) if decompose else None
    return system, (comps if comps else [system]), bool(comps and len(comps) > 1)


def loop_size(network):
    """``(n, p)``: states ξ and clocks of the whole loop (2.17)–(2.19), from the graph alone."""
    links = len(link_weights(network))
    return 2 * network.N + 2 * links, links


def _block_sizes(network, order):
    """Per strongly connected block: followers and observer links (incoming ones)."""
    links_of = np.zeros(network.N, dtype=int)
    for (i, _j) in link_weights(network):
        links_of[i - 1] += 1
    return [(len(g), int(sum(links_of[v] for v in g))) for g in order]


def check_size(network, method, decompose=True):
    """Refuse, before anything is allocated, a graph too large for ``method``.

    Monolithic methods: the largest block's LMI (``2N_b + 3L_b`` rows) may have at most
    :data:`MONOLITHIC_LIMIT` rows, and the dense loop at most :data:`DENSE_BYTES_LIMIT` bytes.
    ``spectral``: a block may have at most :data:`synth.spectral.SPECTRAL_LIMIT` followers.

    Raises
    ------
    InputError
        One line naming the method, the size and the estimated memory (exit status 2).
    """
    order = scc_order(network) if decompose else [list(range(network.N))]
    sizes = _block_sizes(network, order)
    n, p = loop_size(network)
    dense = 8 * (n + p) ** 2 * 3  # flow, and the A/G/E blocks copied into the problem data
    if method == "spectral" or (method == "auto" and n > DENSE_LOOP_LIMIT):
        worst = max(f for f, _ in sizes)
        if worst > SPECTRAL_LIMIT:
            raise InputError(f"method {method!r}: a strongly connected block of {worst} "
                             f"followers exceeds the limit of {SPECTRAL_LIMIT} (estimated "
                             f"memory {48 * worst**2 / 1e9:.1f} GB for its eigendecomposition)")
        return
    if method == "auto":
        return  # small loop: blocks above AUTO_BLOCK_LIMIT go to the spectral method
    rows = max(2 * f + 3 * links for f, links in sizes)
    if rows > MONOLITHIC_LIMIT or dense > DENSE_BYTES_LIMIT:
        raise InputError(f"method {method!r}: the loop has {n} states and {p} clocks, its largest "
                         f"block an LMI of {rows} rows (limit {MONOLITHIC_LIMIT}); estimated "
                         f"memory {dense / 1e9:.2g} GB for the dense loop alone — use "
                         f"--method spectral or auto")


@dataclass
class _Block:
    """One diagonal block of the (block-triangular) loop, with the method that certifies it."""

    name: str
    method: str
    system: object = None       # SampledDataSystem (monolithic methods)
    data: object = None         # synth.spectral.BlockData (spectral)

    def signature(self):
        if self.method == "spectral":
            return "spectral:" + self.data.signature()
        return self.method + ":" + _signature(self.system)

    def size(self):
        if self.method == "spectral":
            followers, links = len(self.data.nodes), int(self.data.links)
            return {"followers": followers, "states": 2 * followers + 2 * links,
                    "clocks": links}
        return {"states": int(self.system.n), "clocks": int(self.system.L)}


def _blocks(network, theta, lam, cbar, method, structure="agent", decompose=True):
    """The loop's blocks, in dependency order, each with its method; and ``decomposed``.

    ``auto``: when the whole loop has at most :data:`DENSE_LOOP_LIMIT` states it is built and
    split, and each block with at most :data:`AUTO_BLOCK_LIMIT` states goes to the tight
    monolithic ``wirtinger`` LMI, larger ones to ``spectral``; a larger loop is never built
    (every block ``spectral``).
    """
    from .spectral import block_data

    n, _ = loop_size(network)
    order = scc_order(network) if decompose else [list(range(network.N))]
    names = [f"agents {', '.join(str(a + 1) for a in g)}" if len(g) <= 8 else
             f"{len(g)} agents ({g[0] + 1}, ..., {g[-1] + 1})" for g in order]
    if method == "spectral" or (method == "auto" and n > DENSE_LOOP_LIMIT):
        blocks = [_Block(name, "spectral", data=block_data(network, g))
                  for name, g in zip(names, order)]
        return blocks, len(blocks) > 1
    system, comps, decomposed = _pieces(network, theta, lam, cbar, structure, decompose)
    if not decomposed:
        order, names = [list(range(network.N))], ["the whole loop"]
    blocks = []
    for comp, g, name in zip(comps, order, names):
        if method == "auto":
            if comp.n <= AUTO_BLOCK_LIMIT:
                blocks.append(_Block(name, "wirtinger", system=comp))
            else:
                blocks.append(_Block(name, "spectral", data=block_data(network, g)))
        else:
            blocks.append(_Block(name, method, system=comp))
    return blocks, decomposed


def _certify_block(block, theta, lam, cbar, tau_M, tau_m, alpha=0.0, progress=None):
    """``(certified, margin, status, extra, certificate)`` for one block at ``(τ_M, α)``."""
    from .spectral import certify_block

    if block.method == "spectral":
        c = certify_block(block.data, theta, lam, cbar, tau_M, alpha, progress=progress)
        extra = {"structure": c.form, "kappa": _finite(c.kappa),
                 "checked": {k: _finite(v) for k, v in c.checks.items()
                             if k not in ("failed", "outcome")}}
        return c.certified, c.margin, c.status, extra, c
    comp = block.system
    cert = certify(comp, tau_M, tau_m, block.method, alpha)
    structure_used = "agent" if comp.blocks is not None else "full"
    if not cert.certified and comp.blocks is not None and comp.n <= FULL_LIMIT:
        full = dataclasses.replace(comp, blocks=None, supports=None)
        retry = certify(full, tau_M, tau_m, block.method, alpha)
        if retry.certified:
            block.system, cert, structure_used = full, retry, "full"
    return cert.certified, cert.margin, cert.status, {"structure": structure_used}, cert


def _finite(value):
    """A JSON-safe number: plain float or int, None when absent or not finite."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return int(value)
    value = float(value)
    return value if math.isfinite(value) else None


def _block_rate(block, theta, lam, cbar, tau_M, tau_m, rel_tol=2e-2, lower=None,
                progress=None):
    from .spectral import block_decay_rate

    if block.method == "spectral":
        return block_decay_rate(block.data, theta, lam, cbar, tau_M, rel_tol, lower,
                                progress)[0]
    return decay_rate(block.system, tau_M, tau_m, block.method, rel_tol=rel_tol, lower=lower,
                      progress=progress)[0]


def _block_max_tau(block, theta, lam, cbar, tau_M, tau_m, certified, progress=None):
    from .spectral import block_max_tau

    if block.method == "spectral":
        return block_max_tau(block.data, theta, lam, cbar, progress=progress)[0]
    return max_tau_M(block.system, tau_m, block.method, rel_tol=5e-3,
                     start=tau_M if certified else None, progress=progress)[0]


def _method_label(method, blocks):
    if method != "auto":
        return method
    used = sorted({b.method for b in blocks})
    counts = ", ".join(f"{m} for {sum(b.method == m for b in blocks)} block(s)" for m in used)
    return f"auto ({counts})"


def certify_network(network, theta, lam, cbar, tau_M, tau_m=0.0, method="wirtinger",
                    decay=False, max_tau=False, delta0=None, structure="agent",
                    decompose=True, progress=None, formation=None):
    """Certify the consensus loop of ``network`` with gains (θ, λ, c̄) for intervals <= τ_M.

    Parameters
    ----------
    network : Network
    theta, lam, cbar : float
    tau_M, tau_m : float
    method : {"jensen", "wirtinger", "looped", "spectral", "auto"}
        A monolithic LMI of :mod:`synth.certify` per block, the scalable certificate of
        :mod:`synth.spectral`, or ``auto`` (by size: see :func:`_blocks`; the report names
        the method of every block).
    decay : bool
        Also compute the largest certified decay rate (bisection).
    max_tau : bool
        Also compute the largest certified τ_M (bisection).
    delta0 : float, optional
        Leader-input bound: also certify an ultimate bound on ``Σ ||e_i||`` (with a
        monolithic method on the whole loop, or, when a block is ``spectral``, with
        :func:`synth.spectral.ultimate_bound` on the whole network).
    structure : {"agent", "full"}
        Structure of the Lyapunov matrix (see :func:`synth.sampled.consensus_loop`).
    formation : synth.formation.FormationSpec, optional
        The certificate is then reported as that of the formation error of (3.5)–(3.7): the
        same loop (:mod:`synth.formation`), so the same numbers.
    decompose : bool
        Split along strongly connected components when the loop is block-triangular.
    progress : synth.progress.Progress, optional
        Advanced once per LMI solved; its status shows the block and the bisection bracket.

    Returns
    -------
    NetworkCertificate
    """
    if method not in NETWORK_METHODS:
        raise InputError(f"unknown method {method!r} for a network (valid: "
                         f"{', '.join(NETWORK_METHODS)})")
    check_size(network, method, decompose)
    start = time.perf_counter()
    blocks, decomposed = _blocks(network, theta, lam, cbar, method, structure, decompose)
    unique, index = _distinct(blocks)
    for blk in unique:
        if blk.method == "looped" and blk.system.L > 3:
            raise InputError(f"method 'looped' handles at most 3 clocks per block; a block of "
                             f"{blk.system.name} has {blk.system.L} (use 'wirtinger')")
    done = []  # per distinct block: (certified, margin, status, extra, seconds, certificate)
    for k, blk in enumerate(unique):
        if progress is not None:
            progress.update(1, status=f"block {k + 1}/{len(unique)}: certify ({blk.method})")
        t0 = time.perf_counter()
        ok, margin, status, extra, cert = _certify_block(blk, theta, lam, cbar, tau_M, tau_m,
                                                         progress=progress)
        done.append((ok, margin, status, extra, time.perf_counter() - t0, cert))
    results = []
    for blk, u in zip(blocks, index):
        ok, margin, status, extra, seconds, _ = done[u]
        row = {"name": blk.name, "method": unique[u].method, **unique[u].size(),
               "certified": ok, "margin": margin, "status": status, "solve_seconds": seconds,
               "same_as": index.index(u)}
        row.update(extra)
        results.append(row)
    certified = all(r["certified"] for r in results)
    margins = [r["margin"] for r in results if r["margin"] is not None]
    failing = next((done[u][5] for u in index if not done[u][0]), None)
    out = NetworkCertificate(certified, _method_label(method, unique),
                             {"theta": theta, "lambda": lam, "cbar": cbar},
                             tau_M, tau_m, min(margins) if certified and margins else None, 0.0,
                             decomposed, results,
                             status="certified" if certified else next(
                                 r["status"] for r in results if not r["certified"]),
                             cascade_depth=_depth(network) if decomposed else 1,
                             outcome=CertificateStatus.CERTIFIED if certified
                             else failing.outcome,
                             certificates=[done[u][5] for u in index],
                             request={"method": method, "structure": structure,
                                      "decompose": decompose})
    if decay and certified:
        rates = []
        for k, blk in enumerate(unique):
            if progress is not None:
                progress.describe(f"decay rate, block {k + 1}/{len(unique)}")
            rate = _block_rate(blk, theta, lam, cbar, tau_M, tau_m, progress=progress)
            rates.append(rate if rate is not None else 0.0)
        for r, u in zip(results, index):
            r["decay_rate"] = rates[u]
        out.decay_rate = min(rates)
    if max_tau:
        taus = []
        for k, blk in enumerate(unique):
            if progress is not None:
                progress.describe(f"largest tau_M, block {k + 1}/{len(unique)}")
            tau = _block_max_tau(blk, theta, lam, cbar, tau_M, tau_m, done[k][0], progress)
            taus.append(tau if tau is not None else 0.0)
        for r, u in zip(results, index):
            r["tau_M_max"] = taus[u]
        out.tau_M_max = min(taus) if taus else None
    if formation is not None:  # the same loop (synth.formation): the same certificate
        out.formation = formation.description
    if delta0 is not None:
        out.delta0 = float(delta0)
        if certified:
            if progress is not None:
                progress.describe("ultimate bound")
            if all(b.method != "spectral" for b in unique):
                system = consensus_loop(network, theta, lam, cbar, structure)
                mono = method if method in ("jensen", "wirtinger") else "wirtinger"
                out.ultimate_bound, _ = ultimate_bound(system, tau_M, delta0, tau_m, mono)
            else:  # the whole network as one spectral block (synth.spectral.ultimate_bound)
                from .spectral import ultimate_bound as spectral_bound

                out.ultimate_bound, _ = spectral_bound(network, theta, lam, cbar, tau_M,
                                                       delta0, progress)
    out.solve_seconds = time.perf_counter() - start
    return out


def verify_network(network, cert, tau_M=None):
    """Re-verify a network certificate from the certificates of its blocks.

    The blocks are built again from ``network`` and the gains (not taken from the
    certificate): the decomposition must hold again exactly (the loop block-triangular with
    the same blocks: :func:`synth.sampled.cascade_components` compares the couplings with 0
    exactly), and every block's certificate must pass its own re-verification at ``τ_M``
    (default the certificate's): :func:`synth.certify.verify_values` for a monolithic block,
    :func:`synth.spectral.verify_block` for a spectral one, :func:`synth.lifted.lifted_verification`
    for the lifted method's blocks; each strict condition with the margin those functions
    state.  The cascade theorem of :func:`synth.sampled.cascade_components` then gives the
    loop.

    Parameters
    ----------
    network : Network
    cert : NetworkCertificate
        As returned by :func:`certify_network` or :func:`certify_network_lifted`.
    tau_M : float, optional
        Re-check the same matrices at another ``τ_M``.

    Returns
    -------
    synth.certify.Verification
        The first refuted (else undecided) block's verdict, prefixed by its name.
    """
    tau_M = cert.tau_M if tau_M is None else float(tau_M)
    g = cert.gains
    theta, lam, cbar = g["theta"], g["lambda"], g["cbar"]
    rows, certs = cert.components, cert.certificates
    if len(certs) != len(rows) or not rows:
        return _network_refusal("the certificate carries no block certificates")
    if cert.method == "lifted":
        from .lifted import lifted_verification
        from .sampled import link_components

        blocks = link_components(network, consensus_loop(network, theta, lam, cbar, "full"))
        if blocks is None or len(blocks) != len(rows):
            return _network_refusal("the loop does not split into the certificate's blocks")
        verdicts = [lifted_verification(blk, c.values.get("P"), tau_M, cert.tau_m)
                    for blk, c in zip(blocks, certs)]
    else:
        request = cert.request or {"method": cert.method.split(" ")[0], "structure": "agent",
                                   "decompose": cert.decomposed}
        blocks, decomposed = _blocks(network, theta, lam, cbar, request["method"],
                                     request["structure"], request["decompose"])
        if decomposed != cert.decomposed or len(blocks) != len(rows):
            return _network_refusal("the loop does not split into the certificate's blocks")
        verdicts = [_verify_block(blk, c, theta, lam, cbar, tau_M, cert.tau_m)
                    for blk, c in zip(blocks, certs)]
    for kind in (CertificateStatus.NOT_CERTIFIED, CertificateStatus.MARGIN_BELOW_TOLERANCE):
        for row, v in zip(rows, verdicts):
            if v.outcome is kind:
                return Verification(kind, v.margin, f"{row['name']}: {v.detail}", v.checks)
    margins = [v.margin for v in verdicts if v.margin is not None]
    return Verification(CertificateStatus.CERTIFIED, min(margins) if margins else None, "",
                        [c for v in verdicts for c in v.checks])


def _network_refusal(why):
    return Verification(CertificateStatus.NOT_CERTIFIED, None, why)


def _verify_block(block, cert, theta, lam, cbar, tau_M, tau_m):
    """One block's re-verification (:func:`verify_network`) as a Verification."""
    from .splitloop import BlockCertificate

    if block.method == "spectral":
        from .spectral import verify_block

        if not isinstance(cert, BlockCertificate):
            return _network_refusal("a spectral block needs a spectral certificate")
        if tau_M != cert.tau_M:
            link = (None if cert.link is None
                    else dataclasses.replace(cert.link, tau_M=tau_M))
            cert = dataclasses.replace(cert, tau_M=tau_M, link=link)
        ok, checks = verify_block(block.data, theta, lam, cbar, cert)
        if ok:
            return Verification(CertificateStatus.CERTIFIED, checks.get("margin"))
        return Verification(checks.get("outcome", CertificateStatus.NOT_CERTIFIED), None,
                            checks["failed"])
    if isinstance(cert, BlockCertificate) or cert.method != block.method:
        return _network_refusal(f"a {block.method} block needs a {block.method} certificate")
    return verify_values(block.system, block.method, cert.values, tau_M, tau_m, cert.alpha)


def _depth(network):
    """Blocks on the longest chain of the follower graph's condensation."""
    import networkx as nx

    G = nx.DiGraph()
    G.add_nodes_from(range(network.N))
    G.add_edges_from((j - 1, i - 1) for j, i, _ in network.edges)
    return int(nx.dag_longest_path_length(nx.condensation(G))) + 1


@dataclass
class TuneResult:
    """The outcome of :func:`tune`.

    Attributes
    ----------
    gains : dict
        The best certified ``{"theta", "lambda", "cbar"}``.
    decay_rate : float
        Its certified decay rate (from the final, fresh certificate).
    certificate : NetworkCertificate
        The final certificate of ``gains`` (certified again from scratch, with ``decay=True``).
    evaluated : list of dict
        Every candidate: gains and ``decay_rate`` (``None``: not scored because it does not beat
        the best so far; ``-1``: not certified at all), the :func:`screen` values
        ``abscissa`` and ``periodic_limit`` (``None``: stable at every screened period), and
        ``screened`` (ruled out by the screen, without an LMI).
    seconds : float
    stopped : str
        Why the search ended: ``"converged"``, ``"budget"`` or ``"time limit"``.
    """

    gains: dict
    decay_rate: float
    certificate: NetworkCertificate
    evaluated: list
    seconds: float
    stopped: str = "converged"

    @property
    def screened(self):
        """Candidates the screen ruled out without an LMI."""
        return sum(bool(e["screened"]) for e in self.evaluated)

    def as_dict(self, timings=True):
        d = {"gains": self.gains, "decay_rate": self.decay_rate,
             "certificate": self.certificate.as_dict(), "evaluated": self.evaluated,
             "stopped": self.stopped, "search": "pattern search in (log theta, "
             "log(lambda/theta), log cbar) maximising the certified decay rate"}
        if timings:
            d["seconds"] = self.seconds
        else:
            d["certificate"].pop("solve_seconds", None)
            for comp in d["certificate"].get("components", []):
                comp.pop("solve_seconds", None)
        return d


def _beats(network, theta, lam, cbar, tau_M, tau_m, method, best):
    """The certified rate of a candidate if it beats ``best`` by :data:`IMPROVEMENT`, else
    ``None`` (it may still be certified), or ``-1.0`` when it is not even stable-certified
    (only decided when ``best < 0``)."""
    blocks = _blocks(network, theta, lam, cbar, method)[0]
    unique, _ = _distinct(blocks)
    if best >= 0:
        target = best * (1 + IMPROVEMENT) if best > 0 else 1e-6
        for blk in unique:  # cheap question first: does every block certify the target?
            if not _certify_block(blk, theta, lam, cbar, tau_M, tau_m, target)[0]:
                return None
        rates = [_block_rate(b, theta, lam, cbar, tau_M, tau_m, rel_tol=0.1, lower=target)
                 for b in unique]
    else:
        rates = [_block_rate(b, theta, lam, cbar, tau_M, tau_m, rel_tol=0.1) for b in unique]
        if any(r is None for r in rates):
            return -1.0
    rates = [r or 0.0 for r in rates]
    return min(rates)


#: Periods of the tune screen, as multiples of τ_M: those up to 1 decide (exactly) that a
#: candidate cannot be certified; the larger ones only grade how far from it the candidate is.
SCREEN_PERIODS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0)
#: Candidates the screen alone may reject, per unit of :func:`tune`'s budget (a screen costs
#: milliseconds against seconds for a candidate that needs an LMI).
SCREEN_FACTOR = 10


def screen(network, theta, lam, cbar, tau_M, tau_m=0.0):
    """Cheap necessary conditions for a certificate at ``τ_M``, exact where they fail.

    Returns ``(abscissa, limit)``: the largest real part of an eigenvalue of the loop under
    continuous measurement (:func:`synth.splitloop.continuous_abscissa`, over the strongly
    connected blocks of the follower graph, whose synchronous loops form a cascade) and the first
    period of :data:`SCREEN_PERIODS` ``· τ_M`` at which synchronous periodic sampling is
    unstable (:func:`synth.splitloop.first_unstable_period`; ``inf`` if none).  Synchronous
    periodic sampling with a period in ``(τ_m, τ_M]`` is one admissible sampling, so
    ``tau_m < limit <= tau_M`` proves that no method can certify the gains at ``τ_M``, and a
    continuous-time loop that is not Hurwitz (``abscissa >= 0``) cannot be certified at any.
    """
    from .splitloop import block_data, synchronous_screen

    periods = [f * tau_M for f in SCREEN_PERIODS]
    abscissa, limit = -math.inf, math.inf
    for nodes in scc_order(network):
        a, h = synchronous_screen(block_data(network, nodes), theta, lam, cbar, periods)
        abscissa, limit = max(abscissa, a), min(limit, h)
    return abscissa, limit


def _screened_out(abscissa, limit, tau_M, tau_m):
    return abscissa >= 0 or tau_m < limit <= tau_M


def _surrogate(abscissa, limit, tau_M, theta):
    """The search value of a candidate that is not certified, in ``(-3, -1)`` (every certified
    rate is >= 0): closer to stabilising (a smaller abscissa relative to θ: scaling θ and λ by
    the same factor scales time, and the abscissa with it), then a larger synchronous periodic
    limit relative to ``τ_M``, is better."""
    if abscissa >= 0:
        return -2.0 - (abscissa / theta) / (1.0 + abscissa / theta)
    ratio = min(limit / tau_M, SCREEN_PERIODS[-1] + 1.0)  # inf: beyond the screen's periods
    return -1.0 - 1.0 / (1.0 + ratio)


def _evaluate(network, theta, lam, cbar, tau_M, tau_m, method, best):
    """One candidate of :func:`tune`: ``(rate, abscissa, limit)``, where ``rate`` is that of
    :func:`_beats`, or ``-1.0`` without any LMI when :func:`screen` already rules it out (only
    asked while nothing is certified: afterwards a screened-out candidate cannot beat ``best``
    either, and gets ``None`` without a solve)."""
    abscissa, limit = screen(network, theta, lam, cbar, tau_M, tau_m)
    if _screened_out(abscissa, limit, tau_M, tau_m):
        return (-1.0 if best < 0 else None), abscissa, limit
    return _beats(network, theta, lam, cbar, tau_M, tau_m, method, best), abscissa, limit


def _evaluate_task(context, args):
    """One candidate of :func:`tune` as a campaign task (:class:`synth.campaign.Engine`)."""
    return _evaluate(*args)


_UNSET = object()


def tune(network, tau_M, tau_m=0.0, method="wirtinger", budget=24, start=None,
         time_limit=None, progress=None, max_tau=False, jobs=1, scheduler=None):
    """Search (θ, λ, c̄) maximising the certified decay rate at ``τ_M`` (module docstring).

    Parameters
    ----------
    method : str
        One of :data:`NETWORK_METHODS`.
    jobs : int
        Worker processes.  With more than one, the (up to 6) neighbours of a pattern-search
        step are evaluated at once, all against the best rate at the start of the step; the
        step then takes the first improving neighbour in the fixed order, exactly as the
        one-process search does (whose evaluations of the neighbours before that one see the
        same best rate).  Neighbours evaluated beyond it are discarded, so the result, the
        list of evaluated candidates and the budget count do not depend on ``jobs``.  The
        candidates are the tasks of a campaign engine (:class:`synth.campaign.Engine`): with
        ``jobs > 1`` a local Dask cluster of fresh worker processes (spawned, not forked: a
        fork taken while the solver's or BLAS's threads hold locks deadlocks the child), so a
        script calling ``tune(..., jobs > 1)`` needs the usual ``if __name__ == "__main__":``
        guard of :mod:`multiprocessing`.
    scheduler : str, optional
        Evaluate the candidates on the Dask scheduler at this address instead (default
        ``$DASK_SCHEDULER_ADDRESS`` when set); the result does not depend on it either.
    budget : int
        Number of gain triples that need an LMI.  Candidates that :func:`screen` rules out
        (continuous-time loop not Hurwitz, or synchronous periodic sampling unstable at a
        period in ``(τ_m, τ_M]``) cost no LMI and do not count, up to :data:`SCREEN_FACTOR`
        ``· budget`` of them.  While nothing is certified the search climbs the screen's
        surrogate (:func:`_surrogate`) instead of the rate, so that it walks from a start that
        does not stabilise the loop (on a directed ring, ``λ = 0.1 θ``) towards one that does.
    start : (θ, λ, c̄), optional
    time_limit : float, optional
        Seconds after which no new candidate is started; the best certified candidate found
        so far is then certified again and returned.
    progress : synth.progress.Progress, optional
        Advanced once per candidate; its status shows the best certified candidate so far.
    max_tau : bool
        Also bisect the winner's largest certified τ_M in its final certification.

    Raises
    ------
    CertificateError
        When no candidate could be certified (exit status 3 on the command line).
    """
    if method not in NETWORK_METHODS:
        raise InputError(f"unknown method {method!r} for a network (valid: "
                         f"{', '.join(NETWORK_METHODS)})")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"jobs must be an integer >= 1, got {jobs!r}")
    check_size(network, method)
    t0 = time.perf_counter()
    theta0, lam0, cbar0 = start or (1.3 / tau_M, 0.13 / tau_M, 1.0)  # θτ_M = 1.3, λ = 0.1 θ
    point = [math.log(theta0), math.log(lam0 / theta0), math.log(cbar0)]
    cache, evaluated = {}, []
    state = {"best": -math.inf, "stopped": "converged"}

    def gains_of(u):
        theta, ratio, cbar = math.exp(u[0]), math.exp(u[1]), math.exp(u[2])
        return theta, theta * min(ratio, 0.9), cbar

    def out_of_time():
        if time_limit is not None and time.perf_counter() - t0 >= time_limit:
            state["stopped"] = "time limit"
            return True
        return False

    def key_of(u):
        return tuple(round(v, 6) for v in u)

    def attempts():
        return sum(not e["screened"] for e in evaluated)

    def spent():
        """The budget is spent: ``budget`` candidates needed an LMI, or the screen alone
        rejected :data:`SCREEN_FACTOR` times as many (each costs milliseconds)."""
        return (attempts() >= budget
                or len(evaluated) - attempts() >= SCREEN_FACTOR * budget)

    def score(u, answer=_UNSET):
        key = key_of(u)
        if key in cache:
            return cache[key]
        theta, lam, cbar = gains_of(u)
        if answer is _UNSET:
            answer = _evaluate(network, theta, lam, cbar, tau_M, tau_m, method, state["best"])
        rate, abscissa, limit = answer
        screened = _screened_out(abscissa, limit, tau_M, tau_m)
        evaluated.append({"theta": theta, "lambda": lam, "cbar": cbar, "decay_rate": rate,
                          "screened": screened, "abscissa": abscissa,
                          "periodic_limit": _finite(limit)})
        if rate is None:
            value = -math.inf
        elif rate < 0:
            value = _surrogate(abscissa, limit, tau_M, theta)
        else:
            value = rate
        cache[key] = value
        if value > state["best"]:
            state["best"] = value
            if value >= 0:
                state["label"] = (f"best certified: {value:.4g} 1/s at theta = {theta:.4g}, "
                                  f"lambda = {lam:.4g}, cbar = {cbar:.4g}")
        if progress is not None:
            progress.update(1, status=state.get("label", "none certified yet"))
        return value

    from .campaign import Engine, one_blas_thread

    # candidates evaluated here run with one BLAS thread, as on the workers: the same
    # arithmetic whatever ``jobs`` (see synth.campaign.one_blas_thread)
    limit, engine = one_blas_thread(), None
    try:
        best = score(point)
        step = [0.5, 0.5, 0.5]
        engine = Engine(jobs, scheduler, preload=(__name__,))
        parallel = engine.dask is not None
        while max(step) > 0.05:
            if spent():
                state["stopped"] = "budget"
                break
            if out_of_time():
                break
            improved = False
            cands = []
            for k in range(3):
                for sign in (1, -1):
                    cand = list(point)
                    cand[k] += sign * step[k]
                    if not (k == 1 and cand[1] > math.log(0.9)):
                        cands.append(cand)
            speculative = {}
            if parallel:  # evaluate the step's new neighbours at once (see ``jobs``)
                fresh, seen = [], set()
                for cand in cands:
                    key = key_of(cand)
                    if key not in cache and key not in seen:
                        seen.add(key)
                        fresh.append(cand)
                args = [(network, *gains_of(c), tau_M, tau_m, method, state["best"])
                        for c in fresh]
                answers = engine.map(_evaluate_task, None, args, name="synth tune")
                for cand, answer in zip(fresh, answers):
                    speculative[key_of(cand)] = answer
            for cand in cands:
                if spent() or (not parallel and out_of_time()):
                    break
                val = score(cand, speculative.get(key_of(cand), _UNSET))
                if val > best:
                    best, point, improved = val, cand, True
                    break
            if not improved:
                step = [s / 2 for s in step]
    finally:
        if engine is not None:
            engine.close()
        limit.unregister()
    if best < 0:
        raise CertificateError(f"tune: none of the {len(evaluated)} gain triples tried could be "
                               f"certified at tau_M = {tau_M:g} s ({attempts()} needed an LMI, "
                               f"{len(evaluated) - attempts()} were ruled out by the "
                               f"synchronous screen; {state['stopped']})")
    theta, lam, cbar = gains_of(point)
    if progress is not None:
        progress.describe("tune: certifying the winner again")
    cert = certify_network(network, theta, lam, cbar, tau_M, tau_m, method, decay=True,
                           max_tau=max_tau, progress=progress)
    if not cert.certified:  # cannot happen unless the solver is not deterministic
        raise CertificateError("tune: the best candidate failed its final certification")
    return TuneResult({"theta": theta, "lambda": lam, "cbar": cbar}, cert.decay_rate, cert,
                      evaluated, time.perf_counter() - t0, state["stopped"])


def certify_network_lifted(network, theta, lam, cbar, tau_M, tau_m=0.0, max_tau=False,
                           progress=None):
    """The lifted certificate of an acyclic network's loop, block by block.

    The loop splits into single-clock blocks (:func:`synth.sampled.link_components`: each
    observer link, then each follower with its self-link), each certified by
    :func:`synth.lifted.certify_lifted`; identical blocks (the same matrices, compared by
    bytes) share one certificate.  A cascade of blocks that are each uniformly exponentially
    stable for every admissible sampling sequence is itself uniformly exponentially stable
    (variation of
    constants: each block's inputs are earlier blocks' states, entering its flow), so the loop
    is certified when every block is; the certified decay rate is the smallest block rate, up
    to the polynomial factor of chains of blocks with equal rates.

    Returns
    -------
    NetworkCertificate
        ``method = "lifted"``; ``components`` lists every block with its verdict, margin and
        (with ``max_tau``) its largest certified ``τ_M``.

    Raises
    ------
    InputError
        When the follower graph has a cycle (its blocks would have several clocks).
    """
    from .lifted import certify_lifted, max_tau_lifted
    from .sampled import link_components

    system = consensus_loop(network, theta, lam, cbar, structure="full")
    blocks = link_components(network, system)
    if blocks is None:
        raise InputError(f"{network.name}: --method lifted needs an acyclic follower graph "
                         "(a cycle joins several sampling clocks in one block)")
    start = time.perf_counter()
    done, rows, certificates = {}, [], []
    for k, blk in enumerate(blocks):
        key = (blk.A.tobytes(), blk.G.tobytes(), blk.E.tobytes(), blk.F.tobytes())
        if key not in done:
            if progress is not None:
                progress.update(1, status=f"block {k + 1}/{len(blocks)}")
            c = certify_lifted(blk, tau_M, tau_m)
            best = max_tau_lifted(blk, tau_m, hi=tau_M)[0] if max_tau else None
            done[key] = (c, best, k)
        c, best, first = done[key]
        row = {"name": blk.name, "method": "lifted", "states": blk.n, "clocks": blk.L,
               "certified": c.certified, "margin": c.margin, "status": c.status,
               "decay_rate": c.values.get("decay_rate") if c.certified else None,
               "same_as": first}
        if max_tau:
            row["tau_M_max"] = best
        rows.append(row)
        certificates.append(c)
    certified = all(r["certified"] for r in rows)
    out = NetworkCertificate(
        certified, "lifted", {"theta": theta, "lambda": lam, "cbar": cbar}, tau_M, tau_m,
        min(r["margin"] for r in rows) if certified else None, time.perf_counter() - start,
        True, rows, status="certified" if certified else next(
            r["status"] for r in rows if not r["certified"]),
        cascade_depth=2 * _depth(network),
        outcome=CertificateStatus.CERTIFIED if certified else next(
            c.outcome for c in certificates if not c.certified),
        certificates=certificates, request={"method": "lifted"})
    if certified:
        out.decay_rate = min(r["decay_rate"] for r in rows)
    if max_tau:
        values = [r["tau_M_max"] for r in rows]
        out.tau_M_max = None if any(v is None for v in values) else min(values)
    return out
