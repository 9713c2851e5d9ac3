"""Theorem 29: a switching set of topologies, its common gains and the ADT threshold.

For a set ``{G^1, ..., G^M}`` of graphs, each with a spanning tree rooted at the leader
(Assumption 25), Theorem 29 requires (2.31)–(2.32) with the constants of every graph, the common
coupling bound

.. math::  \\bar{c} >= \\max_p ω^p_{max} / \\min_p ρ^p \\qquad (2.33)

and an average dwell time (Definition 26) above

.. math::  τ_a > (8 \\ln(β K) - 1) / λ \\qquad (2.34)

with ``β = sqrt(β̄)`` (B.5), ``β̄`` of (B.4) and ``K`` of (B.3); the leader input must be zero
(Remark 30).

How the Ω^p are chosen
----------------------
Each ``Ω^p`` is shaped as in Theorem 24 (its own ε* maximised, :func:`synth.omega.select_omega`).
Their *relative* scales are then fixed by ``ρ^p = 1`` for every ``p``: for any scales ``s_p``,
``max_p s_p ω^p_max / min_p s_p ρ^p >= max_p ω^p_max / ρ^p``, with equality for ``s_p = 1/ρ^p``,
so this choice makes the common ``c̄_min`` of (2.33) as small as it can be for the given shapes.
A final common scale (which leaves (2.33), β̄ and K unchanged) maximises ``min_p ε*^p``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .constants import (
    CBAR_FACTOR,
    CONSTANT_NAMES,
    epsilon_star_objective,
    matrix_inputs,
    network_inputs,
    omega_inputs,
)
from .exceptions import CertificateError, InputError
from .formulas import get_formula_set
from .omega import best_scale, select_omega
from .riccati import observer_controller_matrices
from .theorem24 import SAFETY, _H_for, check_network
from .validation import nonnegative_number, positive_integer, sampling_bounds

if TYPE_CHECKING:
    from .formulas import FormulaSet
    from .graph import Network
    from .guarantees import Guarantee

__all__ = ["Theorem29Result", "theorem29"]

_PER_GRAPH_TARGETS = CONSTANT_NAMES + ("epsilon_star", "varrho", "varrho_bar")


@dataclass
class Theorem29Result:
    """Everything :func:`theorem29` computes.

    Attributes
    ----------
    networks : list of Network
    omegas : list of OmegaResult
        The verified ``Ω^p`` at their final scales.
    per_graph : list of dict
        Each graph's inputs and constants at the common c̄.
    values : dict
        Set-level quantities: ``cbar_min_switching``, ``epsilon_star`` (min over graphs),
        ``varrho_bar``, ``theta_max``, ``lambda_max``, the gains, ``beta_bar``, ``beta_switch``,
        ``K_switch``, ``adt_threshold`` and Lemma 16's parameters at the gains.
    gains : dict
    """

    networks: list
    tau_m: float
    tau_M: float
    delta0: float
    dimension: int
    formulas: str
    omegas: list
    per_graph: list
    values: dict
    gains: dict
    notes: list = field(default_factory=list)

    @property
    def bounds(self) -> dict[str, float]:
        v = self.values
        return {"theta_max": v["theta_max"], "lambda_max": v["lambda_max"],
                "cbar_min": v["cbar_min_switching"]}

    @property
    def guarantees(self) -> dict[str, float | None]:
        """Decay rate ``λ/8`` of the bound between switchings (the limit of (B.13) as
        ``τ_a -> ∞``); no ultimate bound for ``δ0 > 0`` (Remark 30: not covered)."""
        ultimate = 0.0 if self.delta0 == 0 else None
        return {"decay_rate": self.values["lam"] / 8.0, "ultimate_bound": ultimate}

    def to_dict(self) -> dict[str, Any]:
        mats = observer_controller_matrices(1)
        v = self.values

        def worst(name):
            vals = [g[name] for g in self.per_graph]
            return min(vals) if name in ("l1", "l2") else max(vals)

        per_graph = []
        for net, om, g in zip(self.networks, self.omegas, self.per_graph):
            per_graph.append({
                "name": net.name, "graph": net.summary(), "omega": om.omega.tolist(),
                "omega_method": om.method, "omega_margin": om.margin,
                "rho": g["rho"], "omega_max": g["omega_max"], "omega_min": g["omega_min"],
                "h_max": g["h_max"], "H_norm": g["H_norm"],
                "constants": {k: g[k] for k in CONSTANT_NAMES},
                "epsilon_star": g["epsilon_star"], "varrho_bar": g["varrho_bar"],
                "beta": g["beta"], "cbar_min": g["omega_max"] / g["rho"],
            })
        return {
            "graphs": [n.summary() for n in self.networks],
            "tau_M": self.tau_M, "tau_m": self.tau_m, "delta0": self.delta0,
            "dimension": self.dimension, "formulas": self.formulas,
            "omega": [om.omega.tolist() for om in self.omegas],
            "rho": min(g["rho"] for g in self.per_graph),
            "omega_max": max(g["omega_max"] for g in self.per_graph),
            "omega_min": min(g["omega_min"] for g in self.per_graph),
            "h_max": max(g["h_max"] for g in self.per_graph),
            "P": mats.P.tolist(), "Q": mats.Q.tolist(),
            "K_o": mats.K_o.tolist(), "K_c": mats.K_c.tolist(),
            "constants": {k: worst(k) for k in CONSTANT_NAMES},
            "epsilon_star": v["epsilon_star"], "varrho": v["varrho"],
            "varrho_bar": v["varrho_bar"],
            "bounds": self.bounds, "gains": dict(self.gains), "guarantees": self.guarantees,
            "switching": {
                "per_graph": per_graph,
                "beta_bar": v["beta_bar"], "beta": v["beta_switch"], "K": v["K_switch"],
                "adt_threshold": v["adt_threshold"],
                "dwell_time_min": v["dwell_time_min"],
                "lemma16": {k[len("lemma16_"):]: v[k] for k in v if k.startswith("lemma16_")},
            },
            "formula_differences": self.formula_differences(),
            "established": self.established.as_dict(),
            "notes": list(self.notes),
        }

    @property
    def established(self) -> Guarantee:
        """Whether the checked proof establishes the ADT result with this formula set."""
        from .guarantees import guarantee

        return guarantee("Theorem 29", self.formulas)

    def formula_differences(self, other: str | FormulaSet = "thesis") -> list[dict[str, Any]]:
        """The set-level quantities whose formula differs from set ``other``, both values."""
        from .formulas import formula_differences

        return formula_differences(self.values, self.formulas, other)


def theorem29(networks: Sequence[Network], tau_M: float, *, tau_m: float = 0.0,
              delta0: float = 0.0, dimension: int = 1, formulas: str | FormulaSet | None = None,
              omega_method: str = "auto", safety: float = SAFETY) -> Theorem29Result:
    """Apply Theorem 29 to a set of topologies.

    Parameters
    ----------
    networks : sequence of Network
        At least two graphs over the same followers.
    tau_M, tau_m, delta0, dimension, formulas, omega_method, safety
        As for :func:`synth.theorem24.theorem24`.

    Returns
    -------
    Theorem29Result

    Raises
    ------
    InputError
        If the graphs do not have the same number of followers, or fewer than two are given.
    GraphError
        If a graph violates Assumption 25 (naming it and the unreachable followers).
    CertificateError
        If some Ω^p cannot be produced and verified.
    """
    tau_m, tau_M = sampling_bounds(tau_m, tau_M)
    delta0 = nonnegative_number(delta0, "delta0")
    dimension = positive_integer(dimension, "dimension")
    networks = list(networks)
    if len(networks) < 2:
        raise InputError("a switching set needs at least two graphs")
    sizes = {net.N for net in networks}
    if len(sizes) != 1:
        detail = ", ".join(f"{n.name}: {n.N}" for n in networks)
        raise InputError(f"the graphs of a switching set must have the same followers ({detail})")
    formula_set = get_formula_set(formulas)
    for net in networks:
        check_network(net)
    matrices = observer_controller_matrices(dimension)
    mat_inputs = matrix_inputs(matrices)
    fixed, omegas = [], []
    for net in networks:
        inputs = dict(network_inputs(net), **mat_inputs, tau_M=tau_M)
        objective = epsilon_star_objective(inputs, formula_set)
        om = select_omega(_H_for(net), omega_method, objective)
        omegas.append(om.scaled(1.0 / om.rho))  # relative scales: rho^p = 1 (module notes)
        fixed.append(inputs)
    cbar_min = formula_set.evaluate(
        ("cbar_min_switching",),
        {"omega_max_set": [o.omega_max for o in omegas], "rho_set": [o.rho for o in omegas]},
    )["cbar_min_switching"]
    cbar = CBAR_FACTOR * cbar_min

    def worst_epsilon(s):
        return min(
            epsilon_star_objective(f, formula_set, cbar=cbar)(o.omega * s, o.rho * s)
            for f, o in zip(fixed, omegas)
        )

    s, _ = best_scale(worst_epsilon)
    omegas = [o.scaled(s) for o in omegas]
    per_graph = []
    for f, o in zip(fixed, omegas):
        vals = dict(f, **omega_inputs(o.omega, o.rho), cbar=cbar)
        per_graph.append(formula_set.evaluate(_PER_GRAPH_TARGETS, vals))
    eps = min(g["epsilon_star"] for g in per_graph)
    varrho_bar = min(g["varrho_bar"] for g in per_graph)
    values = {"cbar_min_switching": cbar_min, "cbar": cbar, "epsilon_star": eps,
              "varrho": per_graph[0]["varrho"], "varrho_bar": varrho_bar, "tau_M": tau_M,
              "k3": max(g["k3"] for g in per_graph), "N": networks[0].N,
              "omega_set": [o.omega for o in omegas]}
    values["theta_max"] = formula_set["theta_max"](values)
    values["lambda_max"] = eps * values["theta_max"]
    theta = safety * values["theta_max"]
    lam = safety * eps * theta
    values.update(theta=theta, lam=lam, delta0=delta0)
    values = formula_set.evaluate(
        ("beta_bar", "beta_switch", "lemma16_a", "lemma16_b", "lemma16_c", "lemma16_nu",
         "lemma16_kappa", "K_switch", "adt_threshold", "dwell_time_min"), values)
    for g in per_graph:  # (A.52) may depend on the gains (corrected formulas)
        g.update(formula_set.evaluate(("beta",), dict(g, theta=theta, lam=lam)))
    if not np.isfinite([values[k] for k in ("beta_bar", "K_switch", "adt_threshold")]).all():
        raise CertificateError("a constant of Theorem 29 is not finite")
    gains = {"theta": theta, "lambda": lam, "cbar": cbar}
    notes = []
    if delta0 > 0:
        notes.append("Theorem 29 assumes a leader with constant velocity (u0 = 0); for "
                     "delta0 > 0 no ultimate bound is established (Remark 30).")
    return Theorem29Result(networks, tau_m, tau_M, delta0, dimension, formula_set.name, omegas,
                           per_graph, values, gains, notes)
