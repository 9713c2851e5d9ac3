"""The minimum inter-agent distance of a run, achieved and certified, and the collision report.

Every stretch of a run of :func:`~sim_validate.collision.loop.run_loop` (an exact interval or
an integrator step) carries a certified bound on each agent's acceleration, so the distance of
every pair between the two ends of a stretch is bounded below by Taylor expansions from both
ends (:func:`~sim_validate.collision.pairs._two_sided_bound`).  Where that bound falls below
the smallest distance found, the local minimum is located by Brent's method on
``d/dt ||r_ij||²`` (closed form or dense output) and the stretch is bisected until the bound is
within :data:`CERT_RTOL` of it.  :func:`min_distance_report` reports the achieved minimum
(attained by the computed trajectory), its pair and instant, and the certified lower bound;
:func:`attach_report` puts it, with the collision settings and the Theorem 42 status, into a
result's ``extra``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import brentq

from synth.collision import theorem42_line, theorem42_status

from ..exceptions import ScenarioError
from ..model import LoopModel
from ..result import SimulationResult
from ..scenario import CollisionSettings, Scenario
from ..schedule import Schedule
from .loop import RepulsiveRun, _outputs, run_loop
from .pairs import _two_sided_bound
from .potential_field import pairwise_distances

__all__ = ["min_distance_report", "simulate_repulsive", "attach_report",
           "collision_report_exact", "collision_report_samples", "CERT_RTOL", "MAX_DEPTH",
           "MAX_CANDIDATES"]

#: The minimum distance is refined until its certified lower bound is within this fraction of
#: the achieved minimum (or :data:`MAX_DEPTH` bisections).
CERT_RTOL = 1e-9
#: Bisection depth limit of the min-distance refinement.
MAX_DEPTH = 40
#: At most this many (piece, pair) candidates are refined.
MAX_CANDIDATES = 512


def _settings(sc: Scenario) -> CollisionSettings:
    """The ``collision`` section of ``sc`` (these functions are called only when it has one)."""
    if sc.collision is None:
        raise ScenarioError(f"{sc.name}: the scenario has no collision section")
    return sc.collision


def simulate_repulsive(sc: Scenario, model: LoopModel, schedule: Schedule,
                       t_out: np.ndarray) -> SimulationResult:
    """The loop (3.15) of ``sc`` (which has a ``collision`` section) by
    :func:`~sim_validate.collision.loop.run_loop`.

    Called by :func:`sim_validate.simulate.simulate` for scenarios with ``collision.repulsion``;
    returns a :class:`~sim_validate.result.SimulationResult` with ``method = "exact+dop853"``
    and the inter-agent distance report of :func:`min_distance_report` in ``extra``.
    """
    col = _settings(sc)
    run = run_loop(sc, model, schedule, col.R, col.r, repulsion=True)
    if run.diverged_at is not None:
        t_out = t_out[t_out <= run.diverged_at]
        if t_out.size == 0:
            t_out = np.zeros(1)
    r, v, r_hat, v_hat, pred, fr, fv = _outputs(run, sc, t_out)
    result = SimulationResult(t_out, r, v, list(model.links), r_hat, v_hat, pred, fr, fv,
                              sc.leader_input.values(t_out, sc.m), None, run.diverged_at,
                              "exact+dop853")
    attach_report(result, sc, min_distance_report(run), run.stats)
    return result


def attach_report(result: SimulationResult, sc: Scenario, report: dict[str, Any],
                  stats: dict[str, Any] | None = None) -> SimulationResult:
    """Put the distance report and the collision settings into ``result.extra``."""
    col = _settings(sc)
    result.extra.update({key: report[key] for key in
                         ("min_distance", "min_distance_pair", "min_distance_time",
                          "min_distance_lower_bound")})
    info = dict(report)
    info.update(col.as_dict())
    info["theorem_42"] = theorem42_status().as_dict()
    info["theorem_42_line"] = theorem42_line(report["min_distance"], col.r)
    if stats is not None:
        info["integrator"] = dict(stats)
    result.extra["collision"] = info
    return result


def collision_report_exact(result: SimulationResult, sc: Scenario, model: LoopModel,
                           schedule: Schedule) -> SimulationResult:
    """The distance report of a run of (3.7) without repulsion (``collision.repulsion:
    false``), certified on the same closed form by
    :func:`~sim_validate.collision.loop.run_loop` with ``repulsion=False``.

    The trajectory of that second propagation is compared with ``result`` at the output
    instants (``extra["collision"]["trajectory_check"]``, the largest position difference
    relative to the problem scale; both are closed forms, so it is at rounding level).
    """
    col = _settings(sc)
    run = run_loop(sc, model, schedule, col.R, col.r, repulsion=False)
    report = min_distance_report(run)
    t = result.t[result.t <= run.end]
    r = _outputs(run, sc, t)[0]
    report["trajectory_check"] = float(np.abs(r - result.r[:t.size]).max() / run.scale) \
        if t.size else None
    return attach_report(result, sc, report, run.stats)


def collision_report_samples(result: SimulationResult, sc: Scenario) -> SimulationResult:
    """A distance report from the output samples only (for ``method="ode"``): the achieved
    minimum over the samples, no certified lower bound."""
    col = _settings(sc)
    d, pairs = pairwise_distances(result.r)
    finite = np.where(np.isfinite(d), d, np.inf)
    k, p = np.unravel_index(int(np.argmin(finite)), finite.shape)
    best = float(finite[k, p])
    report = {"min_distance": best, "min_distance_pair": list(pairs[p]),
              "min_distance_time": float(result.t[k]), "min_distance_lower_bound": None,
              "contact_distance": 2 * col.r, "certified_collision_free": False,
              "collided": best <= 2 * col.r,
              "min_distance_method": "output samples only (no certificate)"}
    return attach_report(result, sc, report)


# ================================================================ the certified minimum distance
class _Best:
    """The smallest distance found so far, its instant and its pair index."""

    def __init__(self):
        self.d, self.t, self.pair = np.inf, None, None

    def offer(self, d, t, pp):
        if d < self.d:
            self.d, self.t, self.pair = float(d), float(t), int(pp)


def _pair_state(run, piece, pp, t):
    """``(p, w)``: relative position and velocity of pair ``pp`` at ``t`` in ``piece``."""
    pos, vel = run.state(piece, t)
    i, j = run.pairs.I[pp], run.pairs.J[pp]
    return pos[i] - pos[j], vel[i] - vel[j]


def _ends(run, kk, pp):
    """``(p, w)`` of pair ``pp`` at both ends of piece ``kk``."""
    i, j = run.pairs.I[pp], run.pairs.J[pp]
    return ((run.pos[kk, i] - run.pos[kk, j], run.vel[kk, i] - run.vel[kk, j]),
            (run.pos[kk + 1, i] - run.pos[kk + 1, j], run.vel[kk + 1, i] - run.vel[kk + 1, j]))


def _coarse_pass(run, t0, t1, best, keep):
    """The ``keep`` smallest two-sided bounds over every (piece, pair), in chunks of pieces
    (memory O(chunk x pairs)), offering the distances at the piece ends to ``best``.

    Returns ``(lb, piece, pair)`` of the kept entries, unsorted.
    """
    pairs = run.pairs
    first, second = pairs.I, pairs.J
    n_pieces, n_pairs = t0.size, first.size
    top_lb, top_piece, top_pair = np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64)
    chunk = max(1, 2_000_000 // max(1, n_pairs * run.m))
    boundary_t = np.r_[t0, t1[-1]]
    for c0 in range(0, n_pieces, chunk):
        c1 = min(n_pieces, c0 + chunk)
        p = np.matmul(pairs.incidence, run.pos[c0:c1 + 1])  # (k + 1, P, m)
        w = np.matmul(pairs.incidence, run.vel[c0:c1 + 1])
        d = np.linalg.norm(p, axis=-1)
        k, pp = np.unravel_index(int(np.argmin(d)), d.shape)
        best.offer(d[k, pp], boundary_t[c0 + k], pp)
        A = run.A[c0:c1, first] + run.A[c0:c1, second]  # relative acceleration bound
        with np.errstate(invalid="ignore"):
            lb = _two_sided_bound(p[:-1], w[:-1], p[1:], w[1:], (t1 - t0)[c0:c1, None], A)
        lb = np.where(np.isnan(lb), -np.inf, lb).ravel()
        part = np.argpartition(lb, keep)[:keep] if lb.size > keep else np.arange(lb.size)
        top_lb = np.r_[top_lb, lb[part]]
        top_piece = np.r_[top_piece, c0 + part // n_pairs]
        top_pair = np.r_[top_pair, part % n_pairs]
        if top_lb.size > keep:
            sel = np.argpartition(top_lb, keep)[:keep]
            top_lb, top_piece, top_pair = top_lb[sel], top_piece[sel], top_pair[sel]
    return top_lb, top_piece, top_pair


def _locate_roots(run, candidates, t0, t1, best):
    """Brent's method on ``d/dt ||r_ij||² = 2 p·w`` on every candidate piece where it changes
    sign from negative to positive (a local minimum inside); returns the number located."""
    roots = 0
    for kk, pp, _ in candidates:
        (pa, wa), (pb, wb) = _ends(run, kk, pp)
        if pa @ wa < 0 < pb @ wb:
            piece = run.pieces[kk]

            def g(t, piece=piece, pp=pp):
                p, w = _pair_state(run, piece, pp, t)
                return float(p @ w)

            try:
                t_star = brentq(g, t0[kk], t1[kk], xtol=1e-15 * max(1.0, t1[kk]), rtol=1e-15)
            except ValueError:  # no sign change on the interpolant (rounding at an end)
                continue
            roots += 1
            best.offer(np.linalg.norm(_pair_state(run, piece, pp, t_star)[0]), t_star, pp)
    return roots


def _bisect(run, kk, pp, a, b, A_pair, best, tol):
    """The lower bound of pair ``pp`` over piece ``kk`` (``[a, b]``), bisected until every
    part's two-sided bound is within ``tol`` of ``best`` (or :data:`MAX_DEPTH`)."""
    piece = run.pieces[kk]
    sa, sb = _ends(run, kk, pp)
    stack = [(a, b, sa, sb, 0)]
    low = np.inf
    while stack:
        a, b, sa, sb, depth = stack.pop()
        node = float(_two_sided_bound(sa[0], sa[1], sb[0], sb[1], b - a, A_pair))
        if np.isnan(node):
            node = -np.inf
        if node >= best.d - tol or depth >= MAX_DEPTH:
            low = min(low, node)
            continue
        tm = 0.5 * (a + b)
        sm = _pair_state(run, piece, pp, tm)
        best.offer(np.linalg.norm(sm[0]), tm, pp)
        stack.append((a, tm, sa, sm, depth + 1))
        stack.append((tm, b, sm, sb, depth + 1))
    return low


def _refine(run, candidates, top_lb, top_piece, top_pair, t0, t1, best, rtol):
    """Bisect the candidates whose bound is not yet within ``rtol`` of the achieved minimum;
    returns the refined bounds of the kept entries and how many were refined."""
    first, second = run.pairs.I, run.pairs.J
    refined = 0
    final = top_lb.copy()  # the bounds of the kept (piece, pair) entries, refined in place
    where = {(int(kk), int(pp)): n for n, (kk, pp) in enumerate(zip(top_piece, top_pair))}
    for kk, pp, bound in candidates:
        tol = rtol * best.d + 1e-15 * run.scale
        A_pair = float(run.A[kk, first[pp]] + run.A[kk, second[pp]])
        if bound >= best.d - tol or not np.isfinite(A_pair):
            continue
        refined += 1
        low = _bisect(run, kk, pp, t0[kk], t1[kk], A_pair, best, tol)
        final[where[(kk, pp)]] = max(low, bound)
    return final, refined


def _empty_report(two_r):
    return {"min_distance": None, "min_distance_pair": None, "min_distance_time": None,
            "min_distance_lower_bound": None, "contact_distance": two_r,
            "certified_collision_free": False, "collided": False, "pieces": 0,
            "candidates": 0, "roots": 0, "refined": 0}


def min_distance_report(run: RepulsiveRun, rtol: float = CERT_RTOL) -> dict[str, Any]:
    """The minimum inter-agent distance of a run, achieved and certified.

    Every piece ``[t0, t1]`` of the run (one per exact interval, one or more per integrator
    step) carries the positions and velocities at both ends and a bound ``A_i`` on every
    agent's acceleration over it (linear part from the aggregates, repulsion from the
    bootstrap of :meth:`~sim_validate.collision.pairs._Pairs.accel_bound`).  Per pair,
    :func:`~sim_validate.collision.pairs._two_sided_bound` gives a lower bound on the distance
    over the piece.  The pieces whose bound falls below the smallest distance found are
    examined further: where ``d/dt ||r_ij||²`` changes sign from negative to positive the local
    minimum is located by Brent's method on the closed form (or the DOP853 dense output), and
    the piece is bisected until its bound is within ``rtol`` of the achieved minimum.

    Returns
    -------
    dict
        ``min_distance`` (achieved: attained by the computed trajectory),
        ``min_distance_pair`` ([i, j], 0 the leader), ``min_distance_time``,
        ``min_distance_lower_bound`` (certified for the computed trajectory: rigorous given the
        states at the piece ends, which are exact closed forms where the loop is linear and
        DOP853 values where it is not; None when a callable formation gives no acceleration
        bound), ``certified_collision_free`` (lower bound > 2r), ``collided`` (achieved
        minimum <= 2r), and the search statistics.
    """
    two_r = 2 * run.pairs.r
    if not run.pieces:
        return _empty_report(two_r)
    t0 = np.array([p.t0 for p in run.pieces])
    t1 = np.array([p.t1 for p in run.pieces])
    best = _Best()
    top_lb, top_piece, top_pair = _coarse_pass(run, t0, t1, best, MAX_CANDIDATES + 1)
    order = np.argsort(top_lb, kind="stable")
    top_lb, top_piece, top_pair = top_lb[order], top_piece[order], top_pair[order]
    rest = top_lb[MAX_CANDIDATES] if top_lb.size > MAX_CANDIDATES else np.inf
    top_lb, top_piece, top_pair = (x[:MAX_CANDIDATES] for x in (top_lb, top_piece, top_pair))
    candidates = [(int(kk), int(pp), float(bound))
                  for kk, pp, bound in zip(top_piece, top_pair, top_lb) if bound < best.d]
    roots = _locate_roots(run, candidates, t0, t1, best)
    final, refined = _refine(run, candidates, top_lb, top_piece, top_pair, t0, t1, best, rtol)
    lowest = min(rest, final.min() if final.size else np.inf)
    lower = float(min(lowest, best.d))
    certifiable = run.certifiable and np.isfinite(lower)
    lower_out = max(lower, 0.0) if certifiable else None
    i, j = run.pairs.pairs[best.pair]
    return {"min_distance": best.d, "min_distance_pair": [int(i), int(j)],
            "min_distance_time": best.t, "min_distance_lower_bound": lower_out,
            "contact_distance": two_r,
            "certified_collision_free": bool(certifiable and lower > two_r),
            "collided": bool(best.d <= two_r), "pieces": len(run.pieces),
            "candidates": len(candidates), "roots": roots, "refined": refined}
