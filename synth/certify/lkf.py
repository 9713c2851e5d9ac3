"""The Lyapunov–Krasovskii methods ``"jensen"``, ``"wirtinger"`` and ``"looped"``: their LMIs
for the solver (cvxpy, built once per system, DPP in τ_M and α) and their re-verification in
numpy from the returned variables.

The functionals and the LMIs are those of the package docstring (:mod:`synth.certify`): the
jensen and wirtinger LMI ``He(J_ξ^T P M_ξ) + 2α J_ξ^T P J_ξ + Σ_l (c M_{z,l}^T W_l M_{z,l} -
g e^{-2ατ_M} J_{z,l}^T W_l J_{z,l}) ≺ 0`` (:func:`lkf_matrix`), and for looped the same
matrix plus the looped terms, imposed at the ``2^L`` vertices ``d ∈ {0, τ_M}^L`` of the clocks'
ages (up to :data:`VERTEX_LIMIT` clocks), with the positivity ``[[P, N], [N^T, S/τ_M +
e^{-2ατ_M} U/τ_M²]] ≻ 0``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from .checks import (
    _finite_matrix,
    _Malformed,
    negative_definite,
    positive_definite,
    semidefinite_part,
    verdict,
)
from .lmi import (
    _POS_STRICT,
    _STRICT,
    _Affine,
    _He,
    _outer_sym,
    _psd_block,
    _sparse_rows,
    _structure,
    _Vars,
)
from .loop import SampledDataSystem

__all__ = ["lkf_matrix", "lkf_scale", "VERTEX_LIMIT"]

#: Up to this many clocks the looped method imposes its LMI at every vertex (2^L of them).
VERTEX_LIMIT = 3


# ------------------------------------------------------------------------------ the LMIs
def _lkf_problem(system, method, with_input, par):
    """Build the cvxpy problem of a Lyapunov–Krasovskii method once; the τ- and α-dependent
    coefficients are the Parameters ``par`` (DPP)."""
    n, p = system.n, system.p
    q = system.D.shape[1] if with_input else 0
    m = n + p + q
    Mx = np.hstack([system.A, system.G, system.D if with_input else np.zeros((n, 0))])
    Mz = np.hstack([system.E, system.F, np.zeros((p, q))])
    vars_ = _Vars()
    mx_rows = _sparse_rows(Mx)
    mz_rows = _sparse_rows(Mz)
    base, alpha_part, Pmat = _lyapunov_parts(system, vars_, mx_rows, m)
    cost, penalty = _weight_parts(system, vars_, mz_rows, m)
    extra = {}
    mu_index = None
    if with_input:
        mu_index = vars_.scalar("mu")
        w_idx = np.arange(n + p, m)
        penalty_mu = _Affine(m)
        penalty_mu.add(mu_index, w_idx, w_idx, np.ones(q))
        extra["mu"] = penalty_mu
    if method == "looped":
        extra.update(_looped_terms(system, vars_, m, Mx, Mz, mx_rows, mz_rows))
    parts = (base, alpha_part, cost, penalty, Pmat)
    return _lkf_constraints(system, method, with_input, par, vars_, parts, extra, mu_index,
                            (m, Mx, Mz))


def _lyapunov_parts(system, vars_, mx_rows, m):
    """``P`` on the structure blocks: the pieces ``He(J_ξ^T P M_ξ)`` (τ-independent), ``J_ξ^T P
    J_ξ`` (multiplied by 2α) and ``P`` itself (for ``P ⪰ I``)."""
    n = system.n
    P_parts = [vars_.sym("P", blk) for blk in _structure(system)]
    base = _Affine(m)        # τ-independent part of Φ_0
    alpha_part = _Affine(m)  # multiplied by 2α
    Pmat = _Affine(n)        # P itself, for P ⪰ I
    for start, pairs in P_parts:
        for k, (a, b) in enumerate(pairs):
            idx = start + k
            ia, va = mx_rows[a]
            ib, vb = mx_rows[b]
            # He(J_ξ^T P M_ξ): basis e_a e_b^T + e_b e_a^T
            if a == b:
                _outer_sym(base, idx, [a], [1.0], ia, va)
                alpha_part.add(idx, [a], [a], [1.0])
                Pmat.add(idx, [a], [a], [1.0])
            else:
                _outer_sym(base, idx, [a], [1.0], ib, vb)
                _outer_sym(base, idx, [b], [1.0], ia, va)
                alpha_part.add(idx, [a, b], [b, a], [1.0, 1.0])
                Pmat.add(idx, [a, b], [b, a], [1.0, 1.0])
    return base, alpha_part, Pmat


def _weight_parts(system, vars_, mz_rows, m):
    """The per-clock multiplier ``W_l`` (Jensen ``R_l``): its cost ``M_z,li^T W M_z,li``
    (multiplied by τ² for wirtinger, τ for jensen) and its penalty ``J_z,li^T W J_z,li``
    (multiplied by ``-pen``)."""
    n = system.n
    cost = _Affine(m)
    penalty = _Affine(m)
    for comps in system.clocks:
        start, pairs = vars_.sym("W", comps)
        for k, (c, d) in enumerate(pairs):
            idx = start + k
            ic, vc = mz_rows[c]
            id_, vd = mz_rows[d]
            scale = 0.5 if c == d else 1.0
            _outer_sym(cost, idx, ic, vc, id_, vd, scale)
            _add_sym(penalty, idx, n + c, n + d)
    return cost, penalty


def _add_sym(acc, idx, a, b, value=1.0):
    """Add the symmetric basis matrix of the pair ``(a, b)`` (``e_a e_a^T`` when ``a = b``,
    else ``e_a e_b^T + e_b e_a^T``), times ``value``, to coefficient ``idx``."""
    if a == b:
        acc.add(idx, [a], [a], [value])
    else:
        acc.add(idx, [a, b], [b, a], [value, value])


def _lkf_constraints(system, method, with_input, par, vars_, parts, extra, mu_index, data):
    """The constraints and the problem dictionary of :func:`_lkf_problem`."""
    import cvxpy as cp

    base, alpha_part, cost, penalty, Pmat = parts
    m, Mx, Mz = data
    n = system.n
    nvar = vars_.size
    x = cp.Variable(nvar)
    T_base, T_alpha = base.matrix(nvar), alpha_part.matrix(nvar)
    T_cost, T_pen = cost.matrix(nvar), penalty.matrix(nvar)
    cost_coef = par["tau2"] if method != "jensen" else par["tau"]
    Phi0 = (T_base @ x + par["two_alpha"] * (T_alpha @ x) + cost_coef * (T_cost @ x)
            - par["pen"] * (T_pen @ x))
    if with_input:
        Phi0 = Phi0 - extra["mu"].matrix(nvar) @ x
    cons = [cp.reshape(Pmat.matrix(nvar) @ x, (n, n), order="C") >> np.eye(n)]
    for i, comps in enumerate(system.clocks):  # W_l ⪰ 0
        cons.append(_psd_block(vars_.blocks["W"][i], comps, x, nvar))
    strict = _STRICT * np.eye(m)
    if method != "looped":
        cons.append(cp.reshape(Phi0, (m, m), order="C") << -strict)
    else:
        cons += _looped_constraints(system, vars_, extra, x, Phi0, par, m, nvar, strict)
    out = {"problem": cp.Problem(cp.Minimize(0), cons), "x": x, "vars": vars_, "par": par,
           "m": m, "Mx": Mx, "Mz": Mz, "with_input": with_input, "method": method}
    if with_input:
        # stage 1 minimises mu (a boundary point); stage 2 is the feasibility problem with
        # mu <= 1.2 mu*, whose interior-point solution has a verifiable margin
        par["mu_bound"] = cp.Parameter(nonneg=True)
        out["minimise"] = cp.Problem(cp.Minimize(x[mu_index]), cons)
        out["problem"] = cp.Problem(cp.Minimize(0), cons + [x[mu_index] <= par["mu_bound"]])
        out["mu_index"] = mu_index
    return out


def _looped_terms(system, vars_, m, Mx, Mz, mx_rows, mz_rows):
    """Sparse pieces of the looped terms: constant part (-q_l), d-parts Φ_l, positivity."""
    n = system.n
    const = _Affine(m)
    alpha_const = _Affine(m)
    dparts, upens = [], []
    supports = system.supports or [np.arange(n)] * system.L
    for li, comps in enumerate(system.clocks):
        phi = _Affine(m)
        _looped_cross(vars_, n, supports[li], comps, (const, alpha_const, phi), mx_rows,
                      mz_rows)
        _looped_s(vars_, n, comps, (const, alpha_const, phi), mz_rows)
        # the integral term d_l ∫ ż^T U ż: Φ_l gets M_z^T U M_z; its Jensen penalty J_z^T U J_z
        # enters with the coefficient e^{-2ατ}/τ in Φ_0 and again at the vertex d_l = τ
        upen = _Affine(m)
        ustart, upairs = vars_.sym("U", comps)
        for k, (c, d) in enumerate(upairs):
            idx = ustart + k
            ic, vc = mz_rows[c]
            id_, vd = mz_rows[d]
            _outer_sym(phi, idx, ic, vc, id_, vd, 0.5 if c == d else 1.0)
            _add_sym(upen, idx, n + c, n + d)
        dparts.append(phi)
        upens.append(upen)
    return {"const": const, "dalpha": alpha_const, "dparts": dparts, "upen": upens}


def _looped_cross(vars_, n, support, comps, accs, mx_rows, mz_rows):
    """The cross term ``N_l`` of one clock: ``-q: -He(J_ξ^T N J_z)``; ``Φ_l: He(M_ξ^T N J_z) +
    He(J_ξ^T N M_z) + 2α He(J_ξ^T N J_z)``."""
    const, alpha_const, phi = accs
    start, pairs = vars_.general("N", support, comps)
    for k, (a, c) in enumerate(pairs):
        idx = start + k
        _outer_sym(const, idx, [a], [-1.0], [n + c], [1.0])
        ia, va = mx_rows[a]
        _outer_sym(phi, idx, ia, va, [n + c], [1.0])
        ic, vc = mz_rows[c]
        _outer_sym(phi, idx, [a], [1.0], ic, vc)
        _outer_sym(alpha_const, idx, [a], [1.0], [n + c], [1.0])


def _looped_s(vars_, n, comps, accs, mz_rows):
    """The term ``S_l`` of one clock: ``-q: -J_z^T S J_z``; ``Φ_l: He(J_z^T S M_z) + 2α J_z^T S
    J_z``."""
    const, alpha_const, phi = accs
    sstart, spairs = vars_.sym("S", comps)
    for k, (c, d) in enumerate(spairs):
        idx = sstart + k
        _add_sym(const, idx, n + c, n + d, -1.0)
        _add_sym(alpha_const, idx, n + c, n + d)
        ic, vc = mz_rows[c]
        id_, vd = mz_rows[d]
        _outer_sym(phi, idx, [n + c], [1.0], id_, vd)
        if c != d:
            _outer_sym(phi, idx, [n + d], [1.0], ic, vc)


def _looped_constraints(system, vars_, extra, x, Phi0, par, m, nvar, strict):
    """The looped method's vertex LMIs, its ``U_l ⪰ 0`` and its positivity."""
    const = extra["const"].matrix(nvar) @ x
    # the 2α part of the d-coefficient: 2α (He(J_ξ^T N J_z) + J_z^T S J_z), per clock; it is
    # included in each Φ_l below through "dalpha" restricted to the clock's variables
    dalpha = extra["dalpha"].matrix(nvar)
    phis = []
    for li, phi in enumerate(extra["dparts"]):
        T = phi.matrix(nvar)
        mask = np.zeros(nvar)
        for kind, start, pairs in (vars_.blocks["N"][li], vars_.blocks["S"][li]):
            mask[start:start + len(pairs)] = 1.0
        Da = dalpha @ sps.diags(mask)
        phis.append((T @ x, Da @ x))
    upens = [U.matrix(nvar) @ x for U in extra["upen"]]
    base = Phi0 + const - par["u_pen"] * sum(upens)
    cons = _vertex_constraints(system.L, base, phis, upens, par, m, strict)
    return cons + _looped_positivity(system, vars_, x, par, nvar)


def _vertex_constraints(L, base, phis, upens, par, m, strict):
    """The looped LMI at every vertex ``d ∈ {0, τ_M}^L`` (at most :data:`VERTEX_LIMIT`
    clocks)."""
    import cvxpy as cp

    if L > VERTEX_LIMIT:
        raise InputError(f"method 'looped' is implemented for at most {VERTEX_LIMIT} clocks "
                         f"(the system has {L}); use 'wirtinger' for more")
    cons = []
    for vertex in itertools.product((0.0, 1.0), repeat=L):
        expr = base
        for li, on in enumerate(vertex):
            if on:
                # τ Φ_l, with τ·2α one parameter so that the problem stays DPP
                expr = (expr + par["tau"] * phis[li][0] + par["tau_two_alpha"] * phis[li][1]
                        - par["u_pen"] * upens[li])
        cons.append(cp.reshape(expr, (m, m), order="C") << -strict)
    return cons


def _looped_positivity(system, vars_, x, par, nvar):
    """``U_l ⪰ 0`` per clock and the positivity ``[[P, N], [N^T, S/τ + e U/τ²]] ≻ 0`` (so
    ``V >= ||ξ||²_P - ... >= 0`` for d in [0, τ])."""
    import cvxpy as cp

    n = system.n
    size = n + system.p
    pos = _Affine(size)
    for kind, start, pairs in vars_.blocks["P"]:
        for k, (a, b) in enumerate(pairs):
            _add_sym(pos, start + k, a, b)
    for li, comps in enumerate(system.clocks):
        kind, start, pairs = vars_.blocks["N"][li]
        for k, (a, c) in enumerate(pairs):
            pos.add(start + k, [a, n + c], [n + c, a], [1.0, 1.0])
    Tpos = pos.matrix(nvar)
    spos, upos = _Affine(size), _Affine(size)
    cons = []
    for li, comps in enumerate(system.clocks):
        for name, acc in (("S", spos), ("U", upos)):
            kind, start, pairs = vars_.blocks[name][li]
            for k, (c, d) in enumerate(pairs):
                _add_sym(acc, start + k, n + c, n + d)
        cons.append(_psd_block(vars_.blocks["U"][li], comps, x, nvar))  # U_l ⪰ 0
    cons.append(cp.reshape(Tpos @ x + par["inv_tau"] * (spos.matrix(nvar) @ x)
                           + par["u_pos"] * (upos.matrix(nvar) @ x), (size, size),
                           order="C") >> _POS_STRICT * np.eye(size))
    return cons


def _set_lkf(built, tau_M, alpha):
    """Set the Parameters of a Lyapunov–Krasovskii problem for ``(τ_M, α)``."""
    par = built["par"]
    par["tau"].value = tau_M
    par["tau2"].value = tau_M**2
    par["inv_tau"].value = 1.0 / tau_M
    par["two_alpha"].value = 2 * alpha
    par["tau_two_alpha"].value = tau_M * 2 * alpha
    gamma = 1.0 / tau_M if built["method"] == "jensen" else math.pi**2 / 4
    par["pen"].value = gamma * math.exp(-2 * alpha * tau_M)
    par["u_pen"].value = math.exp(-2 * alpha * tau_M) / tau_M  # looped integral term
    par["u_pos"].value = math.exp(-2 * alpha * tau_M) / tau_M**2


def _lkf_solution(system, built):
    """The solver's values of a Lyapunov–Krasovskii problem as numpy arrays (the names of
    :func:`synth.certify.verify.verify_values`), or None when they are missing."""
    n, p = system.n, system.p
    x = built["x"].value
    if x is None:
        return None
    vars_ = built["vars"]
    values = {"P": sum(vars_.value(x, "P", (n, n), i) for i in range(len(vars_.blocks["P"]))),
              "W": [vars_.value(x, "W", (p, p), li) for li in range(system.L)]}
    if built["method"] == "looped":
        for name, shape in (("N", (n, p)), ("S", (p, p)), ("U", (p, p))):
            values[name] = [vars_.value(x, name, shape, li) for li in range(system.L)]
    if built["with_input"]:
        values["mu"] = vars_.value(x, "mu", ())
    return values


# ---------------------------------------------------------------------------- verification
def lkf_matrix(system: SampledDataSystem, P: ArrayLike, W: Sequence[ArrayLike], tau_M: float,
               alpha: float, method: str = "wirtinger", inputs: int = 0) -> NDArray[np.float64]:
    """The matrix of the jensen or wirtinger LMI of the module docstring, in numpy.

    ``He(J_ξ^T P M_ξ) + 2α J_ξ^T P J_ξ + Σ_l (c M_{z,l}^T W_l M_{z,l} - g e^{-2ατ_M}
    J_{z,l}^T W_l J_{z,l})`` over ``[ξ; z; w]`` (``w``: the first ``inputs`` columns of ``D``),
    with ``(c, g) = (τ_M, 1/τ_M)`` (jensen) or ``(τ_M², π²/4)`` (wirtinger), so that
    ``V̇ + 2αV <= [ξ; z; w]^T Φ [ξ; z; w]`` between resets.  ``W`` holds one matrix per clock:
    ``p x p`` (zero outside the clock's components of ``z``) or the block on those components.
    The verifier of :func:`synth.certify.search.certify` and the switching certificate
    (:mod:`synth.switched`) both assemble their LMIs with it.
    """
    n, p, q = system.n, system.p, int(inputs)
    P = np.asarray(P, dtype=float)
    m = n + p + q
    Mx = np.hstack([system.A, system.G, system.D[:, :q]])
    Mz = np.hstack([system.E, system.F, np.zeros((p, q))])
    Jx = np.eye(m)[:n]
    Phi = _He(Jx.T @ P @ Mx) + 2 * alpha * Jx.T @ P @ Jx
    gamma = 1.0 / tau_M if method == "jensen" else math.pi**2 / 4
    cost = tau_M if method == "jensen" else tau_M**2
    for comps, Wl in zip(system.clocks, W):
        Wl = np.atleast_2d(np.asarray(Wl, dtype=float))
        if Wl.shape == (p, p):
            Wfull = Wl
        else:
            Wfull = np.zeros((p, p))
            Wfull[np.ix_(comps, comps)] = Wl
        Phi += cost * Mz.T @ Wfull @ Mz
        Phi[n:n + p, n:n + p] -= gamma * math.exp(-2 * alpha * tau_M) * Wfull
    return Phi


def lkf_scale(system: SampledDataSystem, P: ArrayLike, W: Sequence[ArrayLike], tau_M: float,
              alpha: float, method: str = "wirtinger", inputs: int = 0) -> float:
    """``Σ_t Π ||factor||_F`` over the products :func:`lkf_matrix` assembles (the ``scale`` of
    :func:`synth.certify.checks.rounding_bound`): ``2||P|| ||M_ξ|| + 2α||P|| + Σ_l (c ||M_z||² + g
    e^{-2ατ_M}) ||W_l||``."""
    q = int(inputs)
    Mx = np.hstack([system.A, system.G, system.D[:, :q]])
    Mz = np.hstack([system.E, system.F, np.zeros((system.p, q))])
    gamma = 1.0 / tau_M if method == "jensen" else math.pi**2 / 4
    cost = tau_M if method == "jensen" else tau_M**2
    normP = float(np.linalg.norm(P))
    normW = sum(float(np.linalg.norm(np.atleast_2d(Wl))) for Wl in W)
    return (2 * normP * float(np.linalg.norm(Mx)) + 2 * alpha * normP
            + (cost * float(np.linalg.norm(Mz)) ** 2 + gamma * math.exp(-2 * alpha * tau_M))
            * normW)


def _clock_psd(system, W, name):
    """:func:`semidefinite_part` of each clock's block of ``W`` (re-embedded, zero elsewhere)."""
    out, refuted = [], []
    for li, (comps, Wl) in enumerate(zip(system.clocks, W)):
        Wl = _finite_matrix(Wl, (system.p, system.p), f"{name}_{li + 1}")
        block, check = semidefinite_part(f"{name}_{li + 1}", Wl[np.ix_(comps, comps)])
        full = np.zeros((system.p, system.p))
        if check is not None:
            refuted.append(check)
        else:
            full[np.ix_(comps, comps)] = block
        out.append(full)
    return out, refuted


def _verify_lkf(system, method, values, tau_M, alpha):
    n, p, L = system.n, system.p, system.L
    P = _finite_matrix(values["P"], (n, n), "P")
    P = (P + P.T) / 2
    if len(values["W"]) != L:
        raise _Malformed(f"{len(values['W'])} weights W for {L} clocks")
    W, refuted = _clock_psd(system, values["W"], "W")
    used = {"P": P, "W": W}
    q, mu = 0, None
    if "mu" in values and values["mu"] is not None:
        mu = float(values["mu"])
        if not math.isfinite(mu):
            raise _Malformed("mu is not finite")
        q = system.D.shape[1]
        used["mu"] = mu
    checks = [positive_definite("P positive definite", P)]
    base = "wirtinger" if method == "looped" else method
    Phi0 = lkf_matrix(system, P, W, tau_M, alpha, base, inputs=q)
    scale0 = lkf_scale(system, P, W, tau_M, alpha, base, q)
    m = n + p + q
    if mu is not None:
        Jw = np.eye(m)[n + p:]
        Phi0 = Phi0 - mu * Jw.T @ Jw
        scale0 += abs(mu) * math.sqrt(q)
    if method != "looped":
        checks.append(negative_definite(f"{method} LMI", Phi0, scale0))
        return verdict(checks, used, refuted)
    refuted += _looped_checks(system, values, used, checks, Phi0, scale0, tau_M, alpha, q)
    return verdict(checks, used, refuted)


def _looped_checks(system, values, used, checks, Phi0, scale0, tau_M, alpha, q):
    """Append to ``checks`` the looped functional's conditions: its LMI at every vertex
    ``d ∈ {0, τ_M}^L`` of the clocks' ages, and its positivity; record N, S, U in ``used``
    and return the clocks whose U is refuted (see :func:`_clock_psd`)."""
    n, p, L = system.n, system.p, system.L
    m, P = n + p + q, used["P"]
    N = [_finite_matrix(v, (n, p), f"N_{li + 1}") for li, v in enumerate(values["N"])]
    S = [_finite_matrix(v, (p, p), f"S_{li + 1}") for li, v in enumerate(values["S"])]
    if not len(N) == len(S) == len(values["U"]) == L:
        raise _Malformed("N, S and U need one matrix per clock")
    S = [(v + v.T) / 2 for v in S]
    U, refuted_u = _clock_psd(system, values["U"], "U")
    used.update(N=N, S=S, U=U)
    Mx = np.hstack([system.A, system.G, np.zeros((n, q))])
    Mz = np.hstack([system.E, system.F, np.zeros((p, q))])
    Jx = np.eye(m)[:n]
    Jz = np.eye(m)[n:n + p]
    e = math.exp(-2 * alpha * tau_M)
    # V̇ + 2αV <= ζ^T (const + Σ_l d_l Φ_l) ζ, from the definitions in the module docstring
    const = sum(-_He(Jx.T @ N[li] @ Jz) - Jz.T @ S[li] @ Jz - (e / tau_M) * Jz.T @ U[li] @ Jz
                for li in range(L))
    phis = [_He(Mx.T @ N[li] @ Jz) + _He(Jx.T @ N[li] @ Mz) + _He(Jz.T @ S[li] @ Mz)
            + 2 * alpha * (_He(Jx.T @ N[li] @ Jz) + Jz.T @ S[li] @ Jz)
            + Mz.T @ U[li] @ Mz - (e / tau_M**2) * Jz.T @ U[li] @ Jz
            for li in range(L)]
    fro = np.linalg.norm
    nMx, nMz = float(fro(Mx)), float(fro(Mz))
    scale_const = sum(2 * fro(N[li]) + fro(S[li]) + (e / tau_M) * fro(U[li]) for li in range(L))
    scale_phi = [2 * fro(N[li]) * (nMx + nMz) + 2 * fro(S[li]) * nMz
                 + 2 * alpha * (2 * fro(N[li]) + fro(S[li]))
                 + (nMz**2 + e / tau_M**2) * fro(U[li]) for li in range(L)]
    for vertex in itertools.product((0.0, tau_M), repeat=L):
        X = Phi0 + const + sum(d * ph for d, ph in zip(vertex, phis))
        scale = scale0 + scale_const + sum(d * s for d, s in zip(vertex, scale_phi))
        label = ", ".join("tau_M" if d else "0" for d in vertex)
        checks.append(negative_definite(f"looped LMI at d = ({label})", X, scale))
    pos = np.zeros((n + p, n + p))
    pos[:n, :n] = P
    for li in range(L):
        pos[:n, n:] += N[li]
        pos[n:, :n] += N[li].T
        pos[n:, n:] += S[li] / tau_M + e * U[li] / tau_M**2
    checks.append(positive_definite("looped positivity", pos, fro(P) + sum(
        2 * fro(N[li]) + fro(S[li]) / tau_M + e * fro(U[li]) / tau_M**2 for li in range(L))))
    return refuted_u
