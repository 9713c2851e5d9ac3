"""Theorem 24: the admissible gain region for a fixed topology and its guarantees.

Theorem 24 states that the consensus protocol (2.17)–(2.19) solves the leader-following
practical consensus problem when

.. math::

    θ < \\bar{ϱ}/τ_M \\quad (2.20), \\qquad λ < ε^* θ \\quad (2.21), \\qquad
    \\bar{c} >= ω_{max}/ρ \\quad (2.22),

and then ``Σ ||e_i(t)|| <= α exp(-λ t / 8) + β δ0 / λ`` (2.23).  :func:`theorem24` computes Ω,
P, Q and every constant, the region, a recommended gain triple strictly inside it, the decay
rate ``λ/8`` and the ultimate bound ``β δ0 / λ``.

The recommended gains are ``c̄ = CBAR_FACTOR · c̄_min``, ``θ = SAFETY · θ_max`` and
``λ = SAFETY · ε* θ``: every strict inequality holds with a 10 % margin, so that a printed,
rounded value cannot land on the boundary, while the decay rate and the ultimate bound stay
within 19 % of their suprema over the region.
"""

from __future__ import annotations

from collections.abc import Mapping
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
from .exceptions import CertificateError, GraphError, InputError
from .formulas import get_formula_set
from .graph import DENSE_LIMIT
from .omega import select_omega
from .riccati import observer_controller_matrices
from .validation import nonnegative_number, positive_integer, sampling_bounds

if TYPE_CHECKING:
    from .formulas import FormulaSet
    from .graph import Network
    from .guarantees import Guarantee

__all__ = ["SAFETY", "Theorem24Result", "theorem24", "check_network", "gain_quantities"]

#: Fraction of each strict bound used by the recommended gains (10 % inside the region).
SAFETY = 0.9

_REGION_TARGETS = CONSTANT_NAMES + ("epsilon_star", "varrho", "varrho_bar", "cbar_min",
                                    "theta_max", "lambda_max")
_GAIN_TARGETS = ("beta", "decay_rate", "ultimate_bound", "lemma16_a", "lemma16_b",
                 "lemma16_c", "lemma16_k", "lemma16_nu", "lemma16_kappa", "l1_lambda")


def check_network(network: Network) -> None:
    """Check Assumption 19 and Lemma 18 for ``network`` or raise :class:`GraphError`."""
    network.check_spanning_tree()
    if not network.is_nonsingular_M_matrix():
        raise GraphError(f"{network.label}: H = L + B is not a nonsingular M-matrix (Lemma 18)")


def _H_for(network):
    return network.H if network.N <= DENSE_LIMIT else network.H_sparse


@dataclass
class Theorem24Result:
    """Everything :func:`theorem24` computes.

    Attributes
    ----------
    network : Network
    tau_m, tau_M, delta0 : float
    dimension : int
    formulas : str
        Name of the formula set used.
    omega : OmegaResult
        The verified Ω.
    matrices : ObserverControllerMatrices
    values : dict
        Every input and computed quantity (constants, bounds, guarantees), by name.
    gains : dict
        The recommended ``theta``, ``lambda``, ``cbar``.
    """

    network: object
    tau_m: float
    tau_M: float
    delta0: float
    dimension: int
    formulas: str
    omega: object
    matrices: object
    values: dict
    gains: dict
    notes: list = field(default_factory=list)

    @property
    def bounds(self) -> dict[str, float]:
        """``theta_max`` (2.20), ``lambda_max = ε* θ_max`` (2.21), ``cbar_min`` (2.22)."""
        return {k: self.values[k] for k in ("theta_max", "lambda_max", "cbar_min")}

    @property
    def guarantees(self) -> dict[str, float]:
        """``decay_rate = λ/8`` and ``ultimate_bound = β δ0 / λ`` of (2.23)."""
        return {k: self.values[k] for k in ("decay_rate", "ultimate_bound")}

    @property
    def gain_independent_values(self) -> dict[str, Any]:
        """The inputs and constants that do not depend on (θ, λ, δ0) (a dict of floats)."""
        return {k: v for k, v in self.values.items()
                if k not in _GAIN_TARGETS and k not in ("theta", "lam", "delta0")}

    def at_gains(self, theta: float, lam: float, delta0: float | None = None) -> dict[str, Any]:
        """The gain-dependent quantities (``beta``, ``lemma16_k``, ``l1_lambda``, the
        ultimate bound, ...) re-evaluated for other gains with this result's Ω and constants."""
        return gain_quantities(self.formulas, self.gain_independent_values, theta, lam,
                               self.delta0 if delta0 is None else delta0)

    def is_admissible(self, theta: float, lam: float, cbar: float) -> bool:
        """Whether ``(θ, λ, c̄)`` satisfies (2.20)–(2.22) with this result's constants.

        ε* depends on c̄ (through k1, k4, k5), so it is recomputed for the given ``cbar``.
        """
        if not cbar >= self.values["cbar_min"]:
            return False
        inputs = {k: self.values[k] for k in _inputs_of(self.values)}
        inputs["cbar"] = float(cbar)
        vals = get_formula_set(self.formulas).evaluate(("epsilon_star", "theta_max"), inputs)
        return bool(0 < theta < vals["theta_max"] and 0 < lam < vals["epsilon_star"] * theta)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (see the CLI documentation for the keys)."""
        mats = observer_controller_matrices(1)
        v = self.values
        return {
            "graph": self.network.summary(),
            "tau_M": self.tau_M,
            "tau_m": self.tau_m,
            "delta0": self.delta0,
            "dimension": self.dimension,
            "formulas": self.formulas,
            "omega": self.omega.omega.tolist(),
            "omega_method": self.omega.method,
            "omega_margin": self.omega.margin,
            "omega_gain": _omega_gain(self.omega),
            "rho": v["rho"],
            "omega_max": v["omega_max"],
            "omega_min": v["omega_min"],
            "h_max": v["h_max"],
            "H_norm": v["H_norm"],
            "P": mats.P.tolist(),
            "Q": mats.Q.tolist(),
            "K_o": mats.K_o.tolist(),
            "K_c": mats.K_c.tolist(),
            "constants": {k: v[k] for k in CONSTANT_NAMES},
            "epsilon_star": v["epsilon_star"],
            "varrho": v["varrho"],
            "varrho_bar": v["varrho_bar"],
            "beta": v["beta"],
            "bounds": self.bounds,
            "gains": dict(self.gains),
            "guarantees": self.guarantees,
            "formula_differences": self.formula_differences(),
            "established": self.established.as_dict(),
            "notes": list(self.notes),
        }

    @property
    def established(self) -> Guarantee:
        """Whether the checked proof establishes (2.23) with this formula set (guarantees)."""
        from .guarantees import guarantee

        return guarantee("Theorem 24", self.formulas)

    def formula_differences(self, other: str | FormulaSet = "thesis") -> list[dict[str, Any]]:
        """The quantities whose formula differs from set ``other``, with both values."""
        from .formulas import formula_differences

        return formula_differences(self.values, self.formulas, other)


_INPUT_NAMES = ("N", "h_max", "H_norm", "lambda_min_P", "lambda_max_P", "lambda_min_Q",
                "lambda_max_Q", "K_o_norm", "K_c_norm", "omega_max", "omega_min", "rho", "tau_M")


def _inputs_of(values):
    return [k for k in _INPUT_NAMES if k in values]


def _omega_gain(omega):
    base = omega.baseline
    if not base:
        return None
    return {"baseline_method": base["method"], "baseline_epsilon_star": base["objective"],
            "epsilon_star": omega.objective, "ratio": omega.gain}


def gain_quantities(formulas: str | FormulaSet | None, base: Mapping[str, Any], theta: float,
                    lam: float, delta0: float) -> dict[str, Any]:
    """Evaluate the gain-dependent quantities of a formula set from gain-independent ``base``."""
    values = dict(base, theta=float(theta), lam=float(lam), delta0=float(delta0))
    return get_formula_set(formulas).evaluate(_GAIN_TARGETS, values)


def theorem24(network: Network, tau_M: float, *, tau_m: float = 0.0, delta0: float = 0.0,
              dimension: int = 1, formulas: str | FormulaSet | None = None,
              omega_method: str = "auto", cbar: float | None = None,
              safety: float = SAFETY) -> Theorem24Result:
    """Apply Theorem 24 to ``network`` with maximum sampling interval ``tau_M``.

    Parameters
    ----------
    network : Network
    tau_M : float
        ``τ_M`` of (2.12), > 0.
    tau_m : float, optional
        ``τ_m`` of (2.12), ``0 <= tau_m < tau_M`` (Theorem 24 does not use it).
    delta0 : float, optional
        Bound ``||u_0|| <= δ0`` of Assumption 17, for the ultimate bound of (2.23).
    dimension : int, optional
        Spatial dimension ``m``.
    formulas : str or FormulaSet, optional
        Formula set (default :data:`synth.formulas.DEFAULT_FORMULAS`).
    omega_method : str, optional
        See :func:`synth.omega.select_omega`.
    cbar : float, optional
        Use this c̄ instead of the recommended one (it must satisfy (2.22)).
    safety : float, optional
        Fraction of the strict bounds used by the recommended θ and λ, in (0, 1).

    Returns
    -------
    Theorem24Result

    Raises
    ------
    InputError
        For invalid numbers.
    GraphError
        If Assumption 19 or Lemma 18 fails (naming the unreachable followers).
    CertificateError
        If Ω cannot be produced and verified, or ``cbar`` violates (2.22).
    """
    tau_m, tau_M = sampling_bounds(tau_m, tau_M)
    delta0 = nonnegative_number(delta0, "delta0")
    dimension = positive_integer(dimension, "dimension")
    if not 0 < safety < 1:
        raise InputError(f"safety must be in (0, 1), got {safety!r}")
    formula_set = get_formula_set(formulas)
    check_network(network)
    matrices = observer_controller_matrices(dimension)
    fixed = dict(network_inputs(network), **matrix_inputs(matrices), tau_M=tau_M)
    objective = epsilon_star_objective(fixed, formula_set, cbar=cbar)
    omega = select_omega(_H_for(network), omega_method, objective)
    values = dict(fixed, **omega_inputs(omega.omega, omega.rho))
    cbar_min = formula_set.evaluate(("cbar_min",), values)["cbar_min"]
    if cbar is None:
        cbar = CBAR_FACTOR * cbar_min
    elif not cbar >= cbar_min:
        raise CertificateError(
            f"cbar = {cbar!r} is below cbar_min = omega_max/rho = {cbar_min:.6g} of (2.22); "
            f"Theorem 24 does not apply"
        )
    values["cbar"] = float(cbar)
    values = formula_set.evaluate(_REGION_TARGETS, values)
    theta = safety * values["theta_max"]
    lam = safety * values["epsilon_star"] * theta
    values.update(theta=theta, lam=lam, delta0=delta0)
    values = formula_set.evaluate(_GAIN_TARGETS, values)
    gains = {"theta": theta, "lambda": lam, "cbar": float(cbar)}
    result = Theorem24Result(network, tau_m, tau_M, delta0, dimension, formula_set.name, omega,
                             matrices, values, gains)
    if not result.is_admissible(theta, lam, cbar):  # pragma: no cover - internal consistency
        raise CertificateError("internal error: the recommended gains are not admissible")
    if not np.isfinite([values[k] for k in _REGION_TARGETS]).all():
        raise CertificateError("a constant of Appendix A is not finite")
    return result
