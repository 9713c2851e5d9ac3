"""The pairs of agents of the repulsive loop and the bounds on them.

:class:`_Pairs` holds every pair ``i < j`` of the agents ``0..N`` (leader 0) with its incidence
matrix, evaluates the repulsion (3.14) over them, decides whether an interval can be
propagated exactly (no pair can come within ``R``, :meth:`_Pairs.safe`) and bootstraps a
certified acceleration bound where it cannot (:meth:`_Pairs.accel_bound`);
:func:`_two_sided_bound` bounds a pair's distance over a stretch from both ends.  Used by
:mod:`sim_validate.collision.loop` and :mod:`sim_validate.collision.report`.
"""

import itertools

import numpy as np

__all__: list[str] = []


class _Pairs:
    """Every pair ``i < j`` of the agents ``0..N`` and the repulsion (3.14) over them."""

    def __init__(self, n_agents, R, r):
        self.R, self.r = float(R), float(r)
        self.R2, self.r4 = self.R**2, 4 * self.r**2
        self.pairs = list(itertools.combinations(range(n_agents), 2))
        self.I = np.array([i for i, _ in self.pairs], dtype=np.int64)
        self.J = np.array([j for _, j in self.pairs], dtype=np.int64)
        P = len(self.pairs)
        self.incidence = np.zeros((P, n_agents))
        self.incidence[np.arange(P), self.I] = 1.0
        self.incidence[np.arange(P), self.J] = -1.0
        self.touch = np.abs(self.incidence).T.copy()  # (n_agents, P): agent in pair

    def accel(self, pos):
        """``u_i^r`` of (3.14) for every agent (row 0, the leader's share, is not applied)."""
        diff = self.incidence @ pos  # r_ij = r_i - r_j
        d2 = np.einsum("pc,pc->p", diff, diff)
        inside = np.flatnonzero((d2 > self.r4) & (d2 < self.R2))
        if inside.size == 0:
            return np.zeros_like(pos)
        d2 = d2[inside]
        factor = 4 * (d2 - self.R2) * (self.R2 - self.r4) / (d2 - self.r4) ** 3  # eq. (3.12)
        return -(self.incidence[inside].T @ (factor[:, None] * diff[inside]))  # eq. (3.14)

    def gradient_norm(self, d):
        """``||∂q_ij/∂r_i||`` of (3.12) at distance ``d`` (decreasing on (2r, R)); inf at or
        below 2r, 0 from R on."""
        d = np.asarray(d, dtype=float)
        inside = (d > 2 * self.r) & (d < self.R)
        d2 = np.where(inside, d * d, 2 * self.R2)
        g = 4 * (self.R2 - d2) * (self.R2 - self.r4) * np.abs(d) / (d2 - self.r4) ** 3
        return np.where(inside, g, np.where(d >= self.R, 0.0, np.inf))

    def safe(self, pos, vel, A, h):
        """Whether no pair can come within R during ``[0, h]`` when the loop is linear.

        ``||r_ij(s)|| >= ||r_ij(0)|| - ||w_ij(0)|| s - (A_i + A_j) s²/2`` with the relative
        velocity ``w_ij`` and the acceleration bounds ``A``; if this exceeds R at ``s = h``
        for every pair, the repulsion stays zero on the interval (if a pair reached R first at
        some ``t*``, the loop would be linear on ``[0, t*]`` and the bound would hold there).
        """
        p = self.incidence @ pos
        w = self.incidence @ vel
        d = np.sqrt(np.einsum("pc,pc->p", p, p))
        speed = np.sqrt(np.einsum("pc,pc->p", w, w))
        return bool((d - speed * h - (self.touch.T @ A) * (0.5 * h * h)).min() > self.R)

    def accel_bound(self, pos, vel, A_lin, h, repelled):
        """A certified bound on ``||r̈_i||`` over ``[0, h]`` with repulsion, or None.

        Bootstrap: assume ``||r̈_i|| < A_i``; then every pair keeps
        ``dlow_ij <= ||r_ij(s)|| <= dhigh_ij`` with ``dlow_ij = min_s ||r_ij(0) + s w_ij(0)||
        - (A_i + A_j) h²/2`` (and ``dhigh`` the maximum plus the same), and, the gradient norm
        (3.12) being decreasing on (2r, R) and zero below 2r,
        ``||r̈_i|| <= A_lin_i + Σ_j G_ij =: A'_i`` with ``G_ij = ||(3.12)||(dlow_ij)``, or 0
        when ``dhigh_ij < 2r``; a pair whose range straddles 2r has no finite bound.  If
        ``A' < A`` the assumption holds on the whole interval (it holds at 0, and the first
        instant where it failed would contradict ``A' < A`` by continuity), and ``A'`` is
        returned.  ``repelled`` masks the agents the repulsion acts on (not the leader).
        """
        p = self.incidence @ pos
        w = self.incidence @ vel
        d_line = _segment_min(p, w, h)
        d_far = np.maximum(np.linalg.norm(p, axis=1), np.linalg.norm(p + h * w, axis=1))
        now = np.linalg.norm(self.accel(pos), axis=1)
        A = (A_lin + 1.25 * now) * (1 + 1e-9) + 1e-300
        two_r = 2 * self.r
        for _ in range(16):
            spread = (self.touch.T @ A) * (0.5 * h * h)
            dlow, dhigh = d_line - spread, d_far + spread
            below = dhigh < two_r  # all of [dlow, dhigh] below 2r: (3.12) is zero there
            if np.any((dlow <= two_r) & ~below):
                return None
            G = np.where(below, 0.0, self.gradient_norm(np.where(below, self.R, dlow)))
            A_new = A_lin + np.where(repelled, self.touch @ G, 0.0)
            if np.all(A_new < A):
                return A_new
            A = np.maximum(A, A_new) * 1.5 + 1e-300
        return None


def _segment_min(p, w, T):
    """``min_{0 <= s <= T} ||p + s w||`` (last axis the components; ``T`` broadcasts)."""
    ww = np.einsum("...c,...c->...", w, w)
    pw = np.einsum("...c,...c->...", p, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(ww > 0, np.clip(-pw / np.where(ww > 0, ww, 1.0), 0.0, T), 0.0)
    return np.linalg.norm(p + s[..., None] * w, axis=-1)


def _two_sided_bound(p0, w0, p1, w1, h, A):
    """Lower bound on ``min ||r_ij||`` over a piece of length ``h`` from both ends.

    For ``s <= h/2``: ``||r(s)|| >= ||p0 + s w0|| - A s²/2``; for ``s >= h/2`` the same from
    the end, backwards; hence ``min >= min(seg(p0, w0), seg(p1, -w1)) - A h²/8`` over half
    the piece each, with ``A`` a bound on the relative acceleration.
    """
    half = 0.5 * h
    return np.minimum(_segment_min(p0, w0, half), _segment_min(p1, -w1, half)) \
        - A * (h * h / 8.0)
