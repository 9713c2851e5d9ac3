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
when no neighbour improves, each candidate scored by its certified decay rate (bisection to
10 %), within a budget of candidates; the winner is certified again at its rate.
"""

import dataclasses
import math
import time
from dataclasses import dataclass, field

from .certify import certify, decay_rate, max_tau_M, ultimate_bound
from .exceptions import InputError
from .sampled import consensus_components, consensus_loop

__all__ = ["NetworkCertificate", "certify_network", "TuneResult", "tune", "FULL_LIMIT"]

#: Blocks with at most this many states are retried with an unstructured Lyapunov matrix when
#: the per-follower structure fails (it cannot represent some cyclic couplings).
FULL_LIMIT = 80


@dataclass
class NetworkCertificate:
    """The certificate of one gain triple on a network (see the module docstring)."""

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

    def as_dict(self):
        d = {"certified": self.certified, "method": self.method, "gains": dict(self.gains),
             "tau_M": self.tau_M, "tau_m": self.tau_m, "margin": self.margin,
             "solve_seconds": self.solve_seconds, "decomposed": self.decomposed,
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
                    decompose=True):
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

    Returns
    -------
    NetworkCertificate
    """
    if method not in ("jensen", "wirtinger", "looped"):
        raise ValueError(f"unknown method {method!r} for a network (valid: jensen, wirtinger, "
                         "looped)")
    start = time.perf_counter()
    system, comps, decomposed = _pieces(network, theta, lam, cbar, structure, decompose)
    results = []
    chosen = []
    for comp in comps:
        if method == "looped" and comp.L > 3:
            raise InputError(f"method 'looped' handles at most 3 clocks per block; a block of "
                             f"{comp.name} has {comp.L} (use 'wirtinger')")
        cert = certify(comp, tau_M, tau_m, method)
        structure_used = "agent" if comp.blocks is not None else "full"
        if not cert.certified and comp.blocks is not None and comp.n <= FULL_LIMIT:
            full = dataclasses.replace(comp, blocks=None, supports=None)
            retry = certify(full, tau_M, tau_m, method)
            if retry.certified:
                comp, cert, structure_used = full, retry, "full"
        chosen.append(comp)
        results.append({"name": comp.name, "states": comp.n, "clocks": comp.L,
                        "structure": structure_used, "certified": cert.certified,
                        "margin": cert.margin, "status": cert.status,
                        "solve_seconds": cert.solve_seconds})
    comps = chosen
    certified = all(r["certified"] for r in results)
    margins = [r["margin"] for r in results if r["margin"] is not None]
    out = NetworkCertificate(certified, method, {"theta": theta, "lambda": lam, "cbar": cbar},
                             tau_M, tau_m, min(margins) if certified and margins else None, 0.0,
                             decomposed, results,
                             status="certified" if certified else next(
                                 r["status"] for r in results if not r["certified"]))
    if decay and certified:
        rates = []
        for comp, r in zip(comps, results):
            rate, _ = decay_rate(comp, tau_M, tau_m, method)
            r["decay_rate"] = rate
            rates.append(rate if rate is not None else 0.0)
        out.decay_rate = min(rates)
    if max_tau:
        taus = []
        for comp, r in zip(comps, results):
            tau, _ = max_tau_M(comp, tau_m, method, rel_tol=5e-3)
            r["tau_M_max"] = tau
            taus.append(tau if tau is not None else 0.0)
        out.tau_M_max = min(taus) if taus else None
    if delta0 is not None:
        out.delta0 = float(delta0)
        if certified:
            bound, _ = ultimate_bound(system, tau_M, delta0, tau_m,
                                      method if method != "looped" else "wirtinger")
            out.ultimate_bound = bound
    out.solve_seconds = time.perf_counter() - start
    return out


@dataclass
class TuneResult:
    """The outcome of :func:`tune`."""

    gains: dict
    decay_rate: float
    certificate: NetworkCertificate
    evaluated: list
    seconds: float

    def as_dict(self):
        return {"gains": self.gains, "decay_rate": self.decay_rate,
                "certificate": self.certificate.as_dict(), "evaluated": self.evaluated,
                "seconds": self.seconds, "search": "pattern search in (log theta, "
                "log(lambda/theta), log cbar) maximising the certified decay rate"}


def tune(network, tau_M, tau_m=0.0, method="wirtinger", budget=24, start=None):
    """Search (θ, λ, c̄) maximising the certified decay rate at ``τ_M`` (module docstring).

    Parameters
    ----------
    budget : int
        Number of gain triples evaluated (each costs a decay-rate bisection).
    start : (θ, λ, c̄), optional
    """
    t0 = time.perf_counter()
    theta0, lam0, cbar0 = start or (1.3 / tau_M, 0.13 / tau_M, 1.0)
    point = [math.log(theta0), math.log(lam0 / theta0), math.log(cbar0)]
    cache, evaluated = {}, []

    def score(u):
        key = tuple(round(v, 6) for v in u)
        if key in cache:
            return cache[key]
        theta, ratio, cbar = math.exp(u[0]), math.exp(u[1]), math.exp(u[2])
        lam = theta * min(ratio, 0.9)
        cert = certify_network(network, theta, lam, cbar, tau_M, tau_m, method)
        rate = -1.0
        if cert.certified:
            comps = _pieces(network, theta, lam, cbar, "agent", True)[1]
            rates = [decay_rate(c, tau_M, tau_m, method, rel_tol=0.1)[0] or 0.0 for c in comps]
            rate = min(rates)
        evaluated.append({"theta": theta, "lambda": lam, "cbar": cbar, "decay_rate": rate})
        cache[key] = rate
        return rate

    best = score(point)
    step = [0.5, 0.5, 0.5]
    while len(evaluated) < budget and max(step) > 0.05:
        improved = False
        for k in range(3):
            for sign in (1, -1):
                if len(evaluated) >= budget:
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
    theta, ratio, cbar = math.exp(point[0]), math.exp(point[1]), math.exp(point[2])
    lam = theta * min(ratio, 0.9)
    if best < 0:
        raise InputError(f"tune: no gain triple among the {len(evaluated)} tried could be "
                         f"certified at tau_M = {tau_M:g}")
    cert = certify_network(network, theta, lam, cbar, tau_M, tau_m, method, decay=True)
    return TuneResult({"theta": theta, "lambda": lam, "cbar": cbar},
                      cert.decay_rate if cert.decay_rate is not None else best, cert,
                      evaluated, time.perf_counter() - t0)
