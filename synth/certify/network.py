"""Certificates and gain tuning for the consensus loop of a network (``synth certify/tune``).

:func:`certify_network` builds the loop (2.17)–(2.19) for given gains
(:func:`synth.certify.loop.consensus_loop`), splits it along the strongly connected components of
the follower graph when it is block-triangular (:func:`synth.certify.loop.consensus_components`; a
directed acyclic graph such as Figure 2.3 splits into one small block per follower), and
certifies every block with a method of :mod:`synth.certify` (one monolithic LMI over the block's
states and clocks) or with the scalable certificate of :mod:`synth.certify.spectral` (one link LMI
and one small LMI per eigenvalue of the block's H; it never forms the loop's matrices).  ``auto``
chooses by size (:func:`_blocks`) and the report names the method of every block: the
monolithic LMI with a full Lyapunov matrix is tight on small blocks (it certifies τ_M =
0.041 s on the cyclic 5-follower block of a 10-follower random digraph whose periodic limit is
0.074 s), but one solve of it costs 6-17 s there and it cannot reach fleets; the spectral
certificate's dense form (:mod:`synth.certify.dense`) reaches 0.0404 s on that block with one solve
of about 1 s per step.  The whole
loop is certified when every block is; its certified decay rate is the smallest block rate
(any smaller rate holds for the cascade) and its largest certified ``τ_M`` the smallest block
value.  The ultimate bound for a bounded leader input is certified on the whole loop.  A
:class:`NetworkCertificate` keeps its blocks' certificates, and :func:`verify_network`
re-verifies it from them alone: the decomposition (exact zero couplings) and every block's
strict conditions with their stated margins.

The gain search built on it is :func:`synth.certify.tune.tune`.

Identical blocks
----------------
Followers with the same in-neighbourhood (the same number of incoming links with the same
weights, pinned or not) give *identical* diagonal blocks: the same matrices, so the same LMI and
the same verdict.  Each distinct block is certified once (the blocks are compared by the bytes
of their matrices, so only exactly equal data share a certificate); on Figure 2.3, 6 distinct
blocks stand for 10 followers.
"""


from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..exceptions import InputError
from .checks import Verification
from .loop import SampledDataSystem, consensus_components, consensus_loop, link_weights, scc_order
from .outcome import Certificate, CertificateStatus
from .search import certify, decay_rate, max_tau_M, ultimate_bound
from .split import SPECTRAL_LIMIT, BlockCertificate, BlockData
from .verify import verify_values

if TYPE_CHECKING:
    from ..formation import FormationSpec
    from ..graph import Network
    from ..progress import Progress

__all__ = ["NetworkCertificate", "certify_network", "certify_network_lifted", "verify_network",
           "FULL_LIMIT", "NETWORK_METHODS", "check_size", "loop_size"]


#: Methods for a network: the monolithic LMIs of :mod:`synth.certify` (``clock`` handles one
#: clock only), the scalable certificate of :mod:`synth.certify.spectral`, and ``auto``.
NETWORK_METHODS = ("jensen", "wirtinger", "looped", "spectral", "auto")
#: ``auto`` builds the whole loop (dense) only up to this many states (a 600-state loop's
#: dense matrices take about 10 MB); beyond, every block is certified by ``spectral``.
DENSE_LOOP_LIMIT = 600
#: ``auto`` certifies a block with the monolithic ``wirtinger`` LMI up to this many states,
#: with ``spectral`` beyond: the largest block of the default example has 10 states (the
#: monolithic LMI is the tighter one there), the cyclic block of a 10-follower random digraph
#: 48 to 70 states (one monolithic solve 7 to 39 s with a full Lyapunov matrix, and the
#: per-follower structure infeasible; see :mod:`synth.certify.spectral`).
AUTO_BLOCK_LIMIT = 40
#: Largest LMI (rows) of one block a monolithic method accepts: 207 rows took 98 s.
MONOLITHIC_LIMIT = 300
#: Largest dense loop (bytes) a monolithic method builds.
DENSE_BYTES_LIMIT = 2 * 10**9

#: Blocks with at most this many states are retried with an unstructured Lyapunov matrix when
#: the per-follower structure fails (on cyclic blocks it is often infeasible even for the
#: continuous-time loop, see :mod:`synth.certify.spectral`).  One solve with a full matrix took
#: 6-17 s for 48 states and 39 s for 70 (Clarabel factors the dense PSD block of its KKT
#: system); a 10-follower strongly connected block (about 80 states) ran more than 4 minutes
#: and reached 8 GB (issue 26), so the retry stops at 72 states (the spectral forms, which
#: ``auto`` falls back to, take such blocks in seconds).
FULL_LIMIT = 72


def _signature(system):
    """Bytes identifying a block's LMI data exactly (equal signatures: equal certificates):
    :meth:`synth.certify.loop.SampledDataSystem.signature`."""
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
    gains: dict[str, float]
    tau_M: float
    tau_m: float
    margin: float | None
    solve_seconds: float
    decomposed: bool
    components: list[dict[str, Any]] = field(default_factory=list)
    decay_rate: float | None = None
    tau_M_max: float | None = None
    ultimate_bound: float | None = None
    delta0: float | None = None
    status: str = ""
    cascade_depth: int = 1
    formation: str | None = None
    bracket: dict[str, Any] | None = None
    #: :class:`synth.certify.outcome.CertificateStatus` of the verdict (``status`` is its report
    #: text): the first uncertified block's, derived from ``certified`` when not given.
    outcome: CertificateStatus | None = None
    #: Per component (the order of ``components``): the block's certificate object
    #: (:class:`synth.certify.outcome.Certificate` or
    #: :class:`synth.certify.split.BlockCertificate`), what :func:`verify_network` re-verifies; not
    #: written to JSON.
    certificates: list[Certificate | BlockCertificate] = field(default_factory=list,
                                                               repr=False)
    #: The ``method`` and ``structure`` arguments the certificate was computed with (to rebuild
    #: its blocks).
    request: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.outcome is None:
            self.outcome = (CertificateStatus.CERTIFIED if self.certified
                            else CertificateStatus.NOT_CERTIFIED)

    def as_dict(self) -> dict[str, Any]:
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


def loop_size(network: Network) -> tuple[int, int]:
    """``(n, p)``: states ξ and clocks of the whole loop (2.17)–(2.19), from the graph alone."""
    links = len(link_weights(network))
    return 2 * network.N + 2 * links, links


def _block_sizes(network, order):
    """Per strongly connected block: followers and observer links (incoming ones)."""
    links_of = np.zeros(network.N, dtype=int)
    for (i, _j) in link_weights(network):
        links_of[i - 1] += 1
    return [(len(g), int(sum(links_of[v] for v in g))) for g in order]


def check_size(network: Network, method: str, decompose: bool = True) -> None:
    """Refuse, before anything is allocated, a graph too large for ``method``.

    Monolithic methods: the largest block's LMI (``2N_b + 3L_b`` rows) may have at most
    :data:`MONOLITHIC_LIMIT` rows, and the dense loop at most :data:`DENSE_BYTES_LIMIT` bytes.
    ``spectral``: a block may have at most :data:`synth.certify.spectral.SPECTRAL_LIMIT` followers.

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
    system: SampledDataSystem | None = None   # monolithic methods
    data: BlockData | None = None              # spectral
    #: The spectral forms tried (:func:`synth.certify.spectral.forms_for`): ``auto``, or
    #: ``cheap`` (the modal form first) for the tuner's candidates.
    form: str = "auto"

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


def _blocks(network, theta, lam, cbar, method, structure="agent", decompose=True,
            form="auto"):
    """The loop's blocks, in dependency order, each with its method; and ``decomposed``.

    ``form``: the spectral forms every block tries (:attr:`_Block.form`).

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
        blocks = [_Block(name, "spectral", data=block_data(network, g), form=form)
                  for name, g in zip(names, order)]
        return blocks, len(blocks) > 1
    system, comps, decomposed = _pieces(network, theta, lam, cbar, structure, decompose)
    if not decomposed:
        order, names = [list(range(network.N))], ["the whole loop"]
    blocks = []
    for comp, g, name in zip(comps, order, names):
        if method == "auto":
            if comp.n <= AUTO_BLOCK_LIMIT:  # the spectral forms are its fallback
                blocks.append(_Block(name, "wirtinger", system=comp,
                                     data=block_data(network, g), form=form))
            else:
                blocks.append(_Block(name, "spectral", data=block_data(network, g), form=form))
        else:
            blocks.append(_Block(name, method, system=comp))
    return blocks, decomposed


def _certify_block(block, theta, lam, cbar, tau_M, tau_m, alpha=0.0, progress=None):
    """``(certified, margin, status, extra, certificate)`` for one block at ``(τ_M, α)``."""
    from .spectral import certify_block

    if block.method == "spectral":
        c = certify_block(block.data, theta, lam, cbar, tau_M, alpha, progress=progress,
                          form=block.form)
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
    if not cert.certified and block.data is not None:
        # auto's fallback: a spectral form of the same block (its certificate holds for every
        # interval up to tau_M, so for every tau_m too)
        fallback = _Block(block.name, "spectral", data=block.data, form=block.form)
        found = _certify_block(fallback, theta, lam, cbar, tau_M, tau_m, alpha, progress)
        if found[0]:
            block.method, block.system = "spectral", None
            return found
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
                                progress, form=block.form)[0]
    return decay_rate(block.system, tau_M, tau_m, block.method, rel_tol=rel_tol, lower=lower,
                      progress=progress)[0]


def _block_max_tau(block, theta, lam, cbar, tau_M, tau_m, certified, progress=None):
    from .spectral import block_max_tau

    if block.method == "spectral":
        return block_max_tau(block.data, theta, lam, cbar, progress=progress,
                             start=tau_M if certified else None, form=block.form)[0]
    return max_tau_M(block.system, tau_m, block.method, rel_tol=5e-3,
                     start=tau_M if certified else None, progress=progress)[0]


def _method_label(method, blocks):
    if method != "auto":
        return method
    used = sorted({b.method for b in blocks})
    counts = ", ".join(f"{m} for {sum(b.method == m for b in blocks)} block(s)" for m in used)
    return f"auto ({counts})"



def certify_network(network: Network, theta: float, lam: float, cbar: float, tau_M: float,
                    tau_m: float = 0.0, method: str = "wirtinger", decay: bool = False,
                    max_tau: bool = False, delta0: float | None = None,
                    structure: str = "agent", decompose: bool = True,
                    progress: Progress | None = None,
                    formation: FormationSpec | None = None,
                    spectral_form: str = "auto",
                    decay_lower: float | None = None) -> NetworkCertificate:
    """Certify the consensus loop of ``network`` with gains (θ, λ, c̄) for intervals <= τ_M.

    Parameters
    ----------
    network : Network
    theta, lam, cbar : float
    tau_M, tau_m : float
    method : {"jensen", "wirtinger", "looped", "spectral", "auto"}
        A monolithic LMI of :mod:`synth.certify` per block, the scalable certificate of
        :mod:`synth.certify.spectral`, or ``auto`` (by size: see :func:`_blocks`; the report names
        the method of every block).
    decay : bool
        Also compute the largest certified decay rate (bisection).
    max_tau : bool
        Also compute the largest certified τ_M (bisection).
    delta0 : float, optional
        Leader-input bound: also certify an ultimate bound on ``Σ ||e_i||`` (with a
        monolithic method on the whole loop, or, when a block is ``spectral``, with
        :func:`synth.certify.spectral.ultimate_bound` on the whole network).
    structure : {"agent", "full"}
        Structure of the Lyapunov matrix (see :func:`synth.certify.loop.consensus_loop`).
    formation : synth.formation.FormationSpec, optional
        The certificate is then reported as that of the formation error of (3.5)–(3.7): the
        same loop (:mod:`synth.formation`), so the same numbers.
    decompose : bool
        Split along strongly connected components when the loop is block-triangular.
    progress : synth.progress.Progress, optional
        Advanced once per LMI solved; its status shows the block and the bisection bracket.
    spectral_form : {"auto", "cheap"}
        The forms a spectral block tries (:func:`synth.certify.spectral.forms_for`): ``auto``
        (the tightest the size allows first), or ``cheap`` (the modal form first, the
        polynomial form as its degree-1 scout), what :func:`synth.certify.tune.tune` scores
        its candidates and certifies its winner with.
    decay_lower : float, optional
        A decay rate the blocks are expected to reach (the tuner's score of the winner): each
        block's rate search starts from it, and a form that stays below it hands over to the
        next (:func:`synth.certify.spectral.block_decay_rate`).

    Returns
    -------
    NetworkCertificate
    """
    if method not in NETWORK_METHODS:
        raise InputError(f"unknown method {method!r} for a network (valid: "
                         f"{', '.join(NETWORK_METHODS)})")
    check_size(network, method, decompose)
    start = time.perf_counter()
    blocks, decomposed = _blocks(network, theta, lam, cbar, method, structure, decompose,
                                 spectral_form)
    unique, index = _distinct(blocks)
    _check_looped(unique)
    done = _certify_distinct(unique, theta, lam, cbar, tau_M, tau_m, progress)
    results = _component_rows(blocks, unique, index, done)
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
                             outcome=CertificateStatus.CERTIFIED if failing is None
                             else failing.outcome,
                             certificates=[done[u][5] for u in index],
                             request={"method": method, "structure": structure,
                                      "decompose": decompose})
    gains = (theta, lam, cbar)
    if decay and certified:
        _add_decay_rates(out, unique, index, gains, tau_M, tau_m, progress, decay_lower)
    if max_tau:
        _add_max_tau(out, unique, index, done, gains, tau_M, tau_m, progress)
    if formation is not None:  # the same loop (synth.formation): the same certificate
        out.formation = formation.description
    if delta0 is not None:
        _add_ultimate_bound(out, network, unique, gains, (tau_M, tau_m, method, structure),
                            delta0, progress)
    out.solve_seconds = time.perf_counter() - start
    return out


def _check_looped(unique):
    """Refuse a looped block of more than 3 clocks (before any solve)."""
    for blk in unique:
        if blk.method == "looped" and blk.system.L > 3:
            raise InputError(f"method 'looped' handles at most 3 clocks per block; a block of "
                             f"{blk.system.name} has {blk.system.L} (use 'wirtinger')")


def _certify_distinct(unique, theta, lam, cbar, tau_M, tau_m, progress):
    """Per distinct block: ``(certified, margin, status, extra, seconds, certificate)``."""
    done = []
    for k, blk in enumerate(unique):
        if progress is not None:
            progress.update(1, status=f"block {k + 1}/{len(unique)}: certify ({blk.method})")
        t0 = time.perf_counter()
        ok, margin, status, extra, cert = _certify_block(blk, theta, lam, cbar, tau_M, tau_m,
                                                         progress=progress)
        done.append((ok, margin, status, extra, time.perf_counter() - t0, cert))
    return done


def _component_rows(blocks, unique, index, done):
    """The report row of every block (its distinct block's verdict)."""
    results = []
    for blk, u in zip(blocks, index):
        ok, margin, status, extra, seconds, _ = done[u]
        row = {"name": blk.name, "method": unique[u].method, **unique[u].size(),
               "certified": ok, "margin": margin, "status": status, "solve_seconds": seconds,
               "same_as": index.index(u)}
        row.update(extra)
        results.append(row)
    return results


def _add_decay_rates(out, unique, index, gains, tau_M, tau_m, progress, lower=None):
    """Every distinct block's certified decay rate (bisection, from ``lower`` when given); the
    loop's is the smallest."""
    rates = []
    for k, blk in enumerate(unique):
        if progress is not None:
            progress.describe(f"decay rate, block {k + 1}/{len(unique)}")
        # the floor serves the spectral forms' hand-over; a monolithic block's search is
        # the one it always was (the same bisection points, the same figures)
        floor = lower if lower and blk.method == "spectral" else None
        rate = _block_rate(blk, *gains, tau_M, tau_m, progress=progress, lower=floor)
        rates.append(rate if rate is not None else 0.0)
    for r, u in zip(out.components, index):
        r["decay_rate"] = rates[u]
    out.decay_rate = min(rates)


def _add_max_tau(out, unique, index, done, gains, tau_M, tau_m, progress):
    """Every distinct block's largest certified τ_M (bisection); the loop's is the smallest."""
    taus = []
    for k, blk in enumerate(unique):
        if progress is not None:
            progress.describe(f"largest tau_M, block {k + 1}/{len(unique)}")
        tau = _block_max_tau(blk, *gains, tau_M, tau_m, done[k][0], progress)
        taus.append(tau if tau is not None else 0.0)
    for r, u in zip(out.components, index):
        r["tau_M_max"] = taus[u]
    out.tau_M_max = min(taus) if taus else None


def _add_ultimate_bound(out, network, unique, gains, request, delta0, progress):
    """The ultimate bound for ``||u_0|| <= δ0``, on the whole loop (monolithic, or the whole
    network as one spectral block)."""
    tau_M, tau_m, method, structure = request
    out.delta0 = float(delta0)
    if not out.certified:
        return
    if progress is not None:
        progress.describe("ultimate bound")
    if all(b.method != "spectral" for b in unique):
        system = consensus_loop(network, *gains, structure)
        mono = method if method in ("jensen", "wirtinger") else "wirtinger"
        out.ultimate_bound, _ = ultimate_bound(system, tau_M, delta0, tau_m, mono)
    else:  # the whole network as one spectral block (synth.certify.spectral.ultimate_bound)
        from .spectral import ultimate_bound as spectral_bound

        out.ultimate_bound, _ = spectral_bound(network, *gains, tau_M, delta0, progress)




def verify_network(network: Network, cert: NetworkCertificate, tau_M: float | None = None
                   ) -> Verification:
    """Re-verify a network certificate from the certificates of its blocks.

    The blocks are built again from ``network`` and the gains (not taken from the
    certificate): the decomposition must hold again exactly (the loop block-triangular with
    the same blocks: :func:`synth.certify.loop.cascade_components` compares the couplings with 0
    exactly), and every block's certificate must pass its own re-verification at ``τ_M``
    (default the certificate's): :func:`synth.certify.verify.verify_values` for a monolithic block,
    :func:`synth.certify.spectral.verify_block` for a spectral one,
    :func:`synth.certify.lifted.lifted_verification` for the lifted method's blocks; each strict
    condition with the margin those functions state.  The cascade theorem of
    :func:`synth.certify.loop.cascade_components` then gives the loop.

    Parameters
    ----------
    network : Network
    cert : NetworkCertificate
        As returned by :func:`certify_network` or :func:`certify_network_lifted`.
    tau_M : float, optional
        Re-check the same matrices at another ``τ_M``.

    Returns
    -------
    synth.certify.checks.Verification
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
        from .loop import link_components

        blocks = link_components(network, consensus_loop(network, theta, lam, cbar, "full"))
        if blocks is None or len(blocks) != len(rows):
            return _network_refusal("the loop does not split into the certificate's blocks")
        verdicts = [lifted_verification(blk, cast(Any, c).values.get("P"), tau_M, cert.tau_m)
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
    if isinstance(cert, BlockCertificate) and block.data is not None:
        # auto fell back to a spectral form for this block (see _certify_block)
        return _verify_block(_Block(block.name, "spectral", data=block.data), cert, theta, lam,
                             cbar, tau_M, tau_m)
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



def certify_network_lifted(network: Network, theta: float, lam: float, cbar: float,
                           tau_M: float, tau_m: float = 0.0, max_tau: bool = False,
                           progress: Progress | None = None) -> NetworkCertificate:
    """The lifted certificate of an acyclic network's loop, block by block.

    The loop splits into single-clock blocks (:func:`synth.certify.loop.link_components`: each
    observer link, then each follower with its self-link), each certified by
    :func:`synth.certify.lifted.certify_lifted`; identical blocks (the same matrices, compared by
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
    from .loop import link_components

    system = consensus_loop(network, theta, lam, cbar, structure="full")
    blocks = link_components(network, system)
    if blocks is None:
        raise InputError(f"{network.name}: --method lifted needs an acyclic follower graph "
                         "(a cycle joins several sampling clocks in one block)")
    start = time.perf_counter()
    done: dict[tuple[bytes, ...], Any] = {}
    rows: list[dict[str, Any]] = []
    certificates: list[Certificate | BlockCertificate] = []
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
