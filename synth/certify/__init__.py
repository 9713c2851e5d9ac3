"""Certificates of exponential stability under asynchronous sampling, far less conservative
than Theorem 24 — LMIs in cvxpy, solved with Clarabel, every solution re-verified.

For a :class:`synth.certify.loop.SampledDataSystem` (``ξ̇ = 𝒜ξ + Gz + Dw``, ``ż_l = E_lξ + F_lz``,
``z_l`` reset to 0 at each instant of clock ``li``, intervals at most ``τ_M``, clocks
independent), write ``ζ = [ξ; z]``, ``ξ̇ = M_ξ ζ``, ``ż = M_z ζ`` and let ``s_l`` be the time since
clock ``li``'s last instant and ``d_l`` the time to its next one.  Each method builds a functional
``V >= ||ξ||²_P`` that never jumps up at a reset and proves ``V̇ + 2αV <= 0`` between resets,
hence ``||ξ(t)|| <= c e^{-αt} ||ξ(0)||`` whatever the (independent) sampling sequences.

Methods (``method=`` registry :data:`synth.certify.verify.METHODS`)
-------------------------------------------------------------------
``"jensen"`` — input-delay Lyapunov–Krasovskii functional with Jensen's inequality
    [Fri04]_, [FSR04]_: ``V = ξ^T P ξ + Σ_l ∫_{t-τ_M}^t e^{2α(σ-t)} (σ - t + τ_M)
    ż_l^T R_l ż_l dσ`` (``P ≻ 0``, ``R_l ⪰ 0``; continuous), whose derivative has
    ``τ_M ż_l^T R_l ż_l - ∫_{t-τ_M}^t e^{2α(σ-t)} ż_l^T R_l ż_l <= τ_M ż_l^T R_l ż_l -
    e^{-2ατ_M} ∫_{t-s_l}^t ż_l^T R_l ż_l``; Jensen's inequality
    ``∫_{t-s}^t ż^T R ż >= z^T R z / s >= z^T R z / τ_M`` (``z(t - s) = 0``) gives the LMI
    ``He(J_ξ^T P M_ξ) + 2α J_ξ^T P J_ξ + Σ_l (τ_M M_{z,li}^T R_l M_{z,li}
    - (e^{-2ατ_M}/τ_M) J_{z,li}^T R_l J_{z,li}) ≺ 0``.
``"wirtinger"`` — Wirtinger's inequality [LF12]_, [SG13]_: the functional
    ``V_W,li = ∫_{t-s_l}^t e^{2α(σ-t)} (τ_M² ż_l^T W_l ż_l - e^{-2ατ_M} (π²/4) z_l^T W_l z_l) dσ``
    is non-negative because ``∫_0^s z^T W z <= (4 s²/π²) ∫_0^s ż^T W ż`` for ``z(0) = 0``
    (Wirtinger), and vanishes at resets; the LMI is the Jensen one with ``τ_M² W_l`` and
    ``(π²/4) e^{-2ατ_M} W_l`` (the penalty is π²/4 times larger for the same cost).
``"looped"`` — Wirtinger plus looped terms [Seu12]_, [FSR04]_: ``Σ_l d_l q_l(ζ)`` with
    ``q_l = 2ξ^T N_l z_l + z_l^T S_l z_l``, and ``Σ_l d_l ∫_{t-s_l}^t e^{2α(σ-t)} ż_l^T U_l ż_l dσ``
    (``U_l ⪰ 0``); each term vanishes just before clock ``li``'s instant (``d_l -> 0``) and just
    after it (``z_l = 0``, empty integral), so V is continuous.  The integral term's derivative
    ``d_l ż_l^T U_l ż_l - ∫ e^{2α(σ-t)} ż_l^T U_l ż_l`` is bounded with Jensen's inequality and
    ``s_l <= τ_M - d_l`` (the current interval of clock ``li`` is at most τ_M), then with the
    tangent of the convex ``1/(τ_M - d)`` at ``d = 0``:
    ``-∫ <= -e^{-2ατ_M} z_l^T U_l z_l / s_l <= -e^{-2ατ_M} (1/τ_M + d_l/τ_M²) z_l^T U_l z_l``.
    ``V >= ||ξ||²_P`` is guaranteed by ``[[P, N], [N^T, S/τ_M + e^{-2ατ_M} U/τ_M²]] ≻ 0`` (the
    integral term is at least ``d_l e^{-2ατ_M} z_l^T U_l z_l / τ_M`` by Jensen's inequality).
    ``V̇ + 2αV <= ζ^T(Φ_0 + Σ_l d_l Φ_l)ζ`` is affine in every ``d_l ∈ [0, τ_M]``: the LMI is
    imposed at the ``2^L`` vertices, for up to :data:`synth.certify.lkf.VERTEX_LIMIT` clocks.
``"clock"`` — a clock-dependent quadratic Lyapunov function [Bri13]_ for one clock (e.g.
    synchronous sampling): ``V = ζ^T 𝒫(d) ζ`` with ``𝒫`` piecewise linear on a uniform grid of
    ``segments`` intervals of ``[0, τ_M]`` (``d`` the time to the next instant); ``𝒫(d_j) ≻ 0``
    at every node (so ``V >= c ||ζ||²``, ``c = min_j λ_min(𝒫(d_j))``); flow
    ``-𝒫' + He(𝒫 M) + 2α𝒫 ≺ 0`` at both ends of every segment (exact: affine in d there) and
    jump ``J 𝒫(h) J ⪯ 𝒫(0)`` for every ``h ∈ [τ_m, τ_M]``, imposed at the nodes from the one
    at or below ``τ_m`` (exact for the same reason).  When that node is node 0 (``τ_m <
    τ_M / K``, e.g. ``τ_m = 0``) the jump at ``h -> 0`` is ``J 𝒫(0) J ⪯ 𝒫(0)``, which holds
    exactly when the ``ξz`` block of ``𝒫(0)`` is zero: that block is fixed to zero.  (Node 0
    used to be skipped, which left intervals shorter than ``τ_M / K`` uncovered when ``τ_m <
    τ_M / K``; on the standard benchmark the solver's ``𝒫(0)`` had that block zero anyway, and
    the certified 1.6542 s is unchanged.)

What the wirtinger method leaves out: its functional is ``ξ^T P ξ`` plus the Wirtinger term
alone.  The published Wirtinger-based figure on the standard benchmark, 1.69 s [LF12]_, and the
refined input-delay figure 1.695 s [FSR04]_ come from richer functionals (terms weighted by the
time to the next instant, on the state augmented with the sampled state) that are not
reproduced here; this implementation certifies 1.365 s.  The ``looped`` method carries terms
of that kind (1.532 s), and for a single clock the lifted certificate of :mod:`synth.certify.lifted`
reaches 1.7293 s against the exact periodic limit 1.72941 s.

Every solution is re-verified outside the solver (:func:`synth.certify.verify.verify_values`): the
LMI matrices are assembled again in numpy from the returned variables (from the definitions above,
not from the solver's data).  A strict condition (``Φ ≺ 0``, ``P ≻ 0``, and the clock method's jump,
checked as ``J 𝒫 J - 𝒫(0) ≺ 0`` so that its ``⪯`` is proved) must hold with a relative margin above
``max(VERIFY_TOLERANCE, rounding bound)`` (:func:`synth.certify.checks.negative_definite`,
:func:`synth.certify.checks.rounding_bound`: the error of the computed eigenvalue of the assembled
matrix); a non-strict ``W ⪰ 0`` is proved, or made certain by a shift of at most three rounding
bounds that the strict LMI must then absorb (:func:`synth.certify.checks.semidefinite_part`).  The
outcome is a :class:`synth.certify.outcome.CertificateStatus`: a margin that is positive but not
above its tolerance is ``MARGIN_BELOW_TOLERANCE`` ("not certified (margin below tolerance)"), an
inaccurate or failed solve ``SOLVER_FAILED``; only ``CERTIFIED`` is "certified".


Layout
------
The loop model
    :mod:`synth.certify.loop` (:class:`~synth.certify.loop.SampledDataSystem`, the consensus
    loop (2.17)–(2.19) and its cascade decomposition) and :mod:`synth.certify.split` (the
    same loop split into a network and identical links).
The verifier
    :mod:`synth.certify.outcome` (the status and record of a certificate),
    :mod:`synth.certify.checks` (strict conditions with a rounding-aware margin, the verdict)
    and :mod:`synth.certify.verify` (the re-verification of a monolithic certificate).
One module per method
    :mod:`synth.certify.lmi` (the sparse LMI builder), :mod:`synth.certify.lkf` (jensen,
    wirtinger, looped), :mod:`synth.certify.clock`, :mod:`synth.certify.lifted` (one clock,
    discrete time); :mod:`synth.certify.search` solves them (:func:`certify`) and bisects
    (:func:`max_tau_M`, :func:`decay_rate`, :func:`ultimate_bound`).
Network decomposition and tuning
    :mod:`synth.certify.spectral` and :mod:`synth.certify.dense` (the scalable certificates of
    a strongly connected block), :mod:`synth.certify.network` (a network's loop, block by
    block: :func:`~synth.certify.network.certify_network`,
    :func:`~synth.certify.network.verify_network`) and :mod:`synth.certify.tune` (the gain
    search behind ``synth tune``).

This package re-exports the names of the monolithic certificate (``from synth.certify import
certify, max_tau_M, verify_values, ...``); the other names live in their modules.

References
----------
.. [Fri04] E. Fridman, A. Seuret, J.-P. Richard, "Robust sampled-data stabilization of linear
   systems: an input delay approach", Automatica 40(8), 2004 (0.869 on the benchmark).
.. [FSR04] E. Fridman, "A refined input delay approach to sampled-data control", Automatica
   46(2), 2010.
.. [LF12] K. Liu, E. Fridman, "Wirtinger's inequality and Lyapunov-based sampled-data
   stabilization", Automatica 48(1), 2012 (1.69 on the benchmark).
.. [SG13] A. Seuret, F. Gouaisbaut, "Wirtinger-based integral inequality: application to
   time-delay systems", Automatica 49(9), 2013.
.. [Seu12] A. Seuret, "A novel stability analysis of linear systems under asynchronous
   samplings", Automatica 48(1), 2012 (1.7279 on the benchmark).
.. [Bri13] C. Briat, "Convex conditions for robust stability analysis and stabilization of
   linear aperiodic impulsive and sampled-data systems under dwell-time constraints",
   Automatica 49(11), 2013.
"""

from .checks import (
    EPS,
    VERIFY_TOLERANCE,
    Check,
    Verification,
    negative_definite,
    negative_definite_stack,
    positive_definite,
    rounding_bound,
    semidefinite_part,
    verdict,
)
from .lkf import VERTEX_LIMIT, lkf_matrix, lkf_scale
from .outcome import Certificate, CertificateStatus
from .search import certify, decay_rate, input_certificates, max_tau_M, ultimate_bound
from .verify import METHODS, verify_certificate, verify_values

__all__ = ["METHODS", "Certificate", "CertificateStatus", "Check", "Verification", "certify",
           "verify_certificate", "verify_values", "lkf_matrix", "lkf_scale", "max_tau_M",
           "decay_rate", "ultimate_bound", "input_certificates", "rounding_bound",
           "negative_definite", "negative_definite_stack", "positive_definite",
           "semidefinite_part", "verdict", "VERTEX_LIMIT", "VERIFY_TOLERANCE", "EPS"]
