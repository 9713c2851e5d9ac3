"""The sparse LMI builder of the monolithic methods: ``vec(Φ) = Σ_k x_k C_k`` over one vector
``x`` of decision variables with named structured blocks, assembled as scipy sparse matrices
and handed to cvxpy (:mod:`synth.certify.lkf`, :mod:`synth.certify.clock`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sps

__all__: list[str] = []

#: Strictness imposed in the solver, relative to the normalisation P ⪰ I: every strict LMI is
#: imposed as ``Φ ⪯ -_STRICT · I``, a hundred times the verification floor at unit scale, so that
#: an interior solution passes the re-verification (which asks for ``VERIFY_TOLERANCE`` relative
#: to ``||Φ||``).
_STRICT = 1e-7
#: Strictness of the looped method's positivity ``[[P, N], [N^T, S/τ + e U/τ²]] ⪰ _POS_STRICT I``
#: in the solver (relative to ``P ⪰ I``; the verification asks for ``VERIFY_TOLERANCE``).
_POS_STRICT = 1e-6


class _Affine:
    """Accumulates ``vec(Φ) = Σ_k x_k C_k`` (row-major, m x m) for groups of coefficients."""

    def __init__(self, m):
        self.m = m
        self.rows, self.cols, self.data = [], [], []

    def add(self, k, rows, cols, vals):
        m = self.m
        self.rows.append(np.asarray(rows) * m + np.asarray(cols))
        self.cols.append(np.full(len(vals), k))
        self.data.append(np.asarray(vals, dtype=float))

    def matrix(self, nvar):
        if not self.rows:
            return sps.csr_matrix((self.m * self.m, nvar))
        T = sps.csr_matrix((np.concatenate(self.data), (np.concatenate(self.rows),
                                                         np.concatenate(self.cols))),
                           shape=(self.m * self.m, nvar))
        T.sum_duplicates()
        return T


def _outer_sym(acc, k, u_idx, u_val, v_idx, v_val, scale=1.0):
    """Add ``scale (u v^T + v u^T)`` for sparse vectors u, v to coefficient k."""
    if len(u_idx) == 0 or len(v_idx) == 0:
        return
    r = np.repeat(u_idx, len(v_idx))
    c = np.tile(v_idx, len(u_idx))
    val = scale * np.outer(u_val, v_val).ravel()
    acc.add(k, np.r_[r, c], np.r_[c, r], np.r_[val, val])


def _sparse_rows(M):
    rows = []
    for r in np.asarray(M):
        idx = np.flatnonzero(r)
        rows.append((idx, r[idx]))
    return rows


class _Vars:
    """Decision variables as one vector, with named structured blocks."""

    def __init__(self):
        self.size = 0
        self.blocks = {}

    def sym(self, name, indices):
        """A symmetric matrix variable supported on ``indices`` (basis of pairs a <= b)."""
        indices = np.asarray(indices)
        pairs = [(int(indices[a]), int(indices[b])) for a in range(len(indices))
                 for b in range(a, len(indices))]
        start = self.size
        self.size += len(pairs)
        self.blocks.setdefault(name, []).append(("sym", start, pairs))
        return start, pairs

    def general(self, name, rows, cols):
        pairs = [(int(r), int(c)) for r in rows for c in cols]
        start = self.size
        self.size += len(pairs)
        self.blocks.setdefault(name, []).append(("gen", start, pairs))
        return start, pairs

    def scalar(self, name):
        start = self.size
        self.size += 1
        self.blocks.setdefault(name, []).append(("scalar", start, None))
        return start

    def value(self, x, name, shape, index=0):
        kind, start, pairs = self.blocks[name][index]
        if kind == "scalar":
            return float(x[start])
        M = np.zeros(shape)
        for k, (a, b) in enumerate(pairs):
            M[a, b] += x[start + k]
            if kind == "sym" and a != b:
                M[b, a] += x[start + k]
        return M


def _structure(system):
    return system.blocks if system.blocks is not None else [np.arange(system.n)]



def _psd_block(block, comps, x, nvar):
    """``X ⪰ 0`` for a symmetric variable block of :class:`_Vars` supported on ``comps``."""
    import cvxpy as cp

    kind, start, pairs = block
    X = _Affine(len(comps))
    local = {int(c): j for j, c in enumerate(comps)}
    for k, (c, d) in enumerate(pairs):
        if c == d:
            X.add(start + k, [local[c]], [local[c]], [1.0])
        else:
            X.add(start + k, [local[c], local[d]], [local[d], local[c]], [1.0, 1.0])
    if len(comps) == 1:
        return X.matrix(nvar) @ x >= 0
    return cp.reshape(X.matrix(nvar) @ x, (len(comps), len(comps)), order="C") >> 0


def _He(X):
    return X + X.T


def _parameters() -> dict[str, Any]:
    """The τ- and α-dependent coefficients of every monolithic problem, as cvxpy Parameters
    (DPP: the problem is compiled once and re-solved with new values, see
    :func:`synth.certify.search._set`)."""
    import cvxpy as cp

    return {"tau": cp.Parameter(nonneg=True), "tau2": cp.Parameter(nonneg=True),
            "pen": cp.Parameter(nonneg=True), "two_alpha": cp.Parameter(nonneg=True),
            "inv_tau": cp.Parameter(nonneg=True), "u_pen": cp.Parameter(nonneg=True),
            "u_pos": cp.Parameter(nonneg=True), "h_two_alpha": cp.Parameter(nonneg=True),
            "tau_two_alpha": cp.Parameter(nonneg=True)}
