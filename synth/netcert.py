"""Certificates and gain tuning for the consensus loop of a network (``synth certify/tune``).

:func:`certify_network` builds the loop (2.17)–(2.19) for given gains
(:func:`synth.sampled.consensus_loop`), splits it along the strongly connected components of
the follower graph when it is block-triangular (:func:`synth.sampled.consensus_components`; a
directed acyclic graph such as Figure 2.3 splits into one small block per follower), and
certifies every block with a method of :mod:`synth.certify`.  The whole loop is certified when
every block is; its certified decay rate is the smallest block rate (any smaller rate holds for
the cascade) and its largest certified ``τ_M`` the smallest block value.  The ultimate bound for a
bounded leader input is certified on the whole loop.

:func:`tune` searches (θ, λ, c̄) for the largest certified decay rate: a pattern search in
``(log θ, log(λ/θ), log c̄)`` from ``θ = 1.3/τ_M``, ``λ = 0.1 θ``, ``c̄ = 1`` with steps that halve
when no neighbour improves, within a budget of candidates and an optional time limit.  A
candidate is first asked only whether it beats the best rate so far (one LMI per block at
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
import hashlib
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .certify import certify, decay_rate, max_tau_M, ultimate_bound
from .exceptions import CertificateError, InputError
from .sampled import consensus_components, consensus_loop

__all__ = ["NetworkCertificate", "certify_network", "TuneResult", "tune", "FULL_LIMIT",
           "IMPROVEMENT"]

#: Blocks with at most this many states are retried with an unstructured Lyapunov matrix when
#: the per-follower structure fails (it cannot represent some cyclic couplings).
FULL_LIMIT = 80
#: A tuning candidate replaces the best one only when it certifies a rate this much larger
#: (relative): below the 10 % resolution of the scoring bisection a "gain" is noise.
IMPROVEMENT = 0.02


def _signature(system):
    """Bytes identifying a block's LMI data exactly (equal signatures: equal certificates)."""
    h = hashlib.sha256()
    for M in (system.A, system.G, system.E, system.F, system.D):
        M = np.ascontiguousarray(M, dtype=float)
        h.update(repr(M.shape).encode())
        h.update(M.tobytes())
    h.update(repr([np.asarray(c).tolist() for c in system.clocks]).encode())
    blocks = None if system.blocks is None else [np.asarray(b).tolist() for b in system.blocks]
    h.update(repr(blocks).encode())
    return h.hexdigest()


def _distinct(comps):
    """``(unique, index)``: the distinct blocks and, for each block, its unique block's index."""
    seen, unique, index = {}, [], []
    for comp in comps:
        key = _signature(comp)
        if key not in seen:
            seen[key] = len(unique)
            unique.append(comp)
        index.append(seen[key])
    return unique, index


@dataclass
class NetworkCertificate:
    """The certificate of one gain triple on a network (see the module docstring).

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
        return d


def _pieces(network, theta, lam, cbar, structure, decompose):
    system = consensus_loop(network, theta, lam, cbar, structure)
    comps = consensus_components(network, system) if decompose else None
    return system, (comps if comps else [system]), bool(comps and len(comps) > 1)


def certify_network(network, theta, lam, cbar, tau_M, tau_m=0.0, method="wirtinger",
                    decay=False, max_tau=False, delta0=None, structure="agent",
                    decompose=True, progress=None):
    """Certify the consensus loop of ``network`` with gains (θ, λ, c̄) for intervals <= τ_M.

    Parameters
    ----------
    network : Network
    theta, lam, cbar : float
    tau_M, tau_m : float
    method : {"jensen", "wirtinger", "looped"}
    decay : bool
        Also compute the largest certified decay rate (bisection).
    max_tau : bool
        Also compute the largest certified τ_M (bisection).
    delta0 : float, optional
        Leader-input bound: also certify an ultimate bound on ``Σ ||e_i||``.
    structure : {"agent", "full"}
        Structure of the Lyapunov matrix (see :func:`synth.sampled.consensus_loop`).
    decompose : bool
        Split along strongly connected components when the loop is block-triangular.
    progress : synth.progress.Progress, optional
        Advanced once per LMI solved; its status shows the block and the bisection bracket.

    Returns
    -------
    NetworkCertificate
    """
    if method not in ("jensen", "wirtinger", "looped"):
        raise ValueError(f"unknown method {method!r} for a network (valid: jensen, wirtinger, "
                         "looped)")
    start = time.perf_counter()
    system, comps, decomposed = _pieces(network, theta, lam, cbar, structure, decompose)
    unique, index = _distinct(comps)
    for comp in unique:
        if method == "looped" and comp.L > 3:
            raise InputError(f"method 'looped' handles at most 3 clocks per block; a block of "
                             f"{comp.name} has {comp.L} (use 'wirtinger')")
    done = []  # per distinct block: (block used, its certificate, structure)
    for k, comp in enumerate(unique):
        if progress is not None:
            progress.update(1, status=f"block {k + 1}/{len(unique)}: certify")
        cert = certify(comp, tau_M, tau_m, method)
        structure_used = "agent" if comp.blocks is not None else "full"
        if not cert.certified and comp.blocks is not None and comp.n <= FULL_LIMIT:
            full = dataclasses.replace(comp, blocks=None, supports=None)
            retry = certify(full, tau_M, tau_m, method)
            if retry.certified:
                comp, cert, structure_used = full, retry, "full"
        done.append((comp, cert, structure_used))
    results = []
    for comp, u in zip(comps, index):
        used, cert, structure_used = done[u]
        results.append({"name": comp.name, "states": used.n, "clocks": used.L,
                        "structure": structure_used, "certified": cert.certified,
                        "margin": cert.margin, "status": cert.status,
                        "solve_seconds": cert.solve_seconds, "same_as": index.index(u)})
    certified = all(r["certified"] for r in results)
    margins = [r["margin"] for r in results if r["margin"] is not None]
    out = NetworkCertificate(certified, method, {"theta": theta, "lambda": lam, "cbar": cbar},
                             tau_M, tau_m, min(margins) if certified and margins else None, 0.0,
                             decomposed, results,
                             status="certified" if certified else next(
                                 r["status"] for r in results if not r["certified"]),
                             cascade_depth=_depth(network) if decomposed else 1)
    if decay and certified:
        rates = []
        for k, (comp, _, _) in enumerate(done):
            if progress is not None:
                progress.describe(f"decay rate, block {k + 1}/{len(done)}")
            rate, _ = decay_rate(comp, tau_M, tau_m, method, progress=progress)
            rates.append(rate if rate is not None else 0.0)
        for r, u in zip(results, index):
            r["decay_rate"] = rates[u]
        out.decay_rate = min(rates)
    if max_tau:
        taus = []
        for k, (comp, cert, _) in enumerate(done):
            if progress is not None:
                progress.describe(f"largest tau_M, block {k + 1}/{len(done)}")
            tau, _ = max_tau_M(comp, tau_m, method, rel_tol=5e-3,
                               start=tau_M if cert.certified else None, progress=progress)
            taus.append(tau if tau is not None else 0.0)
        for r, u in zip(results, index):
            r["tau_M_max"] = taus[u]
        out.tau_M_max = min(taus) if taus else None
    if delta0 is not None:
        out.delta0 = float(delta0)
        if certified:
            if progress is not None:
                progress.describe("ultimate bound")
            bound, _ = ultimate_bound(system, tau_M, delta0, tau_m,
                                      method if method != "looped" else "wirtinger")
            out.ultimate_bound = bound
    out.solve_seconds = time.perf_counter() - start
    return out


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
        the best so far; ``-1``: not certified at all).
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
    comps = _pieces(network, theta, lam, cbar, "agent", True)[1]
    unique, _ = _distinct(comps)
    if best >= 0:
        target = best * (1 + IMPROVEMENT) if best > 0 else 1e-6
        for comp in unique:  # cheap question first: does every block certify the target?
            if not certify(comp, tau_M, tau_m, method, target).certified:
                return None
        rates = [decay_rate(c, tau_M, tau_m, method, rel_tol=0.1, lower=target)[0]
                 for c in unique]
    else:
        rates = [decay_rate(c, tau_M, tau_m, method, rel_tol=0.1)[0] for c in unique]
        if any(r is None for r in rates):
            return -1.0
    rates = [r or 0.0 for r in rates]
    return min(rates)


def tune(network, tau_M, tau_m=0.0, method="wirtinger", budget=24, start=None,
         time_limit=None, progress=None, max_tau=False):
    """Search (θ, λ, c̄) maximising the certified decay rate at ``τ_M`` (module docstring).

    Parameters
    ----------
    budget : int
        Number of gain triples evaluated.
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
    t0 = time.perf_counter()
    theta0, lam0, cbar0 = start or (1.3 / tau_M, 0.13 / tau_M, 1.0)
    point = [math.log(theta0), math.log(lam0 / theta0), math.log(cbar0)]
    cache, evaluated = {}, []
    state = {"best": -1.0, "stopped": "converged"}

    def gains_of(u):
        theta, ratio, cbar = math.exp(u[0]), math.exp(u[1]), math.exp(u[2])
        return theta, theta * min(ratio, 0.9), cbar

    def out_of_time():
        if time_limit is not None and time.perf_counter() - t0 >= time_limit:
            state["stopped"] = "time limit"
            return True
        return False

    def score(u):
        key = tuple(round(v, 6) for v in u)
        if key in cache:
            return cache[key]
        theta, lam, cbar = gains_of(u)
        rate = _beats(network, theta, lam, cbar, tau_M, tau_m, method, state["best"])
        evaluated.append({"theta": theta, "lambda": lam, "cbar": cbar, "decay_rate": rate})
        value = -math.inf if rate is None else rate
        cache[key] = value
        if value > state["best"]:
            state["best"] = value
            state["label"] = (f"best certified: {value:.4g} 1/s at theta = {theta:.4g}, "
                              f"lambda = {lam:.4g}, cbar = {cbar:.4g}")
        if progress is not None:
            progress.update(1, status=state.get("label", "none certified yet"))
        return value

    best = score(point)
    step = [0.5, 0.5, 0.5]
    while max(step) > 0.05:
        if len(evaluated) >= budget:
            state["stopped"] = "budget"
            break
        if out_of_time():
            break
        improved = False
        for k in range(3):
            for sign in (1, -1):
                if len(evaluated) >= budget or out_of_time():
                    break
                cand = list(point)
                cand[k] += sign * step[k]
                if k == 1 and cand[1] > math.log(0.9):
                    continue
                val = score(cand)
                if val > best:
                    best, point, improved = val, cand, True
                    break
        if not improved:
            step = [s / 2 for s in step]
    if best < 0:
        raise CertificateError(f"tune: none of the {len(evaluated)} gain triples tried could be "
                               f"certified at tau_M = {tau_M:g} s ({state['stopped']})")
    theta, lam, cbar = gains_of(point)
    if progress is not None:
        progress.describe("tune: certifying the winner again")
    cert = certify_network(network, theta, lam, cbar, tau_M, tau_m, method, decay=True,
                           max_tau=max_tau, progress=progress)
    if not cert.certified:  # cannot happen unless the solver is not deterministic
        raise CertificateError("tune: the best candidate failed its final certification")
    return TuneResult({"theta": theta, "lambda": lam, "cbar": cbar}, cert.decay_rate, cert,
                      evaluated, time.perf_counter() - t0, state["stopped"])
