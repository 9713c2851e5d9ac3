"""The constants of Appendix A: k̄2…k̄6, k1…k6, ε*, ϱ, ϱ̄, l1, l2 and β.

The numbers are produced by a formula set (:mod:`synth.formulas`) from the *inputs* this module
gathers from the network, Ω and the matrices P, Q:

=================  ==========================================================
input              definition
=================  ==========================================================
``N``              number of followers
``omega_max``      (2.13)
``omega_min``      (2.14)
``rho``            (2.15), ``λ_min(H^T Ω + Ω H)``, verified
``h_max``          (2.16), ``max |H_ij|``
``H_norm``         ``||H||_2`` (the norm in k1 of (A.13))
``lambda_*_P/Q``   extreme eigenvalues of ``P ⊗ I_m`` and ``Q ⊗ I_m``
``K_o_norm``       ``||K_o ⊗ I_m||_2``
``K_c_norm``       ``||K_c ⊗ I_m||_2``
``cbar``           the coupling gain c̄
``tau_M``          the maximum sampling interval of (2.12)
=================  ==========================================================
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from .formulas import get_formula_set

if TYPE_CHECKING:
    import numpy as np

    from .formulas import FormulaSet
    from .graph import Network
    from .riccati import ObserverControllerMatrices

__all__ = [
    "CONSTANT_NAMES",
    "CBAR_FACTOR",
    "network_inputs",
    "matrix_inputs",
    "omega_inputs",
    "compute_constants",
    "epsilon_star_objective",
]

#: The constants reported under ``constants`` (JSON) in this order.
CONSTANT_NAMES = ("k1", "k2", "k3", "k4", "k5", "k6",
                  "k2_bar", "k3_bar", "k4_bar", "k5_bar", "k6_bar", "l1", "l2")

#: The recommended c̄ is this multiple of c̄_min = ω_max/ρ (2.22): 0.1 % above the bound, which
#: covers the relative error of the computed ρ (below 1e-10 after verification) and keeps the
#: recommended gain strictly inside the region while costing only 0.2 % of ε*.
CBAR_FACTOR = 1.001


def network_inputs(network: Network) -> dict[str, float]:
    """``N``, ``h_max`` (2.16) and ``H_norm`` of a :class:`~synth.graph.Network`."""
    return {"N": network.N, "h_max": network.h_max, "H_norm": network.H_norm()}


def matrix_inputs(matrices: ObserverControllerMatrices) -> dict[str, float]:
    """Eigenvalues and norms of :class:`~synth.riccati.ObserverControllerMatrices`."""
    return matrices.eigen_summary()


def omega_inputs(omega: np.ndarray, rho: float) -> dict[str, float]:
    """``omega_max``, ``omega_min``, ``rho`` of (2.13)–(2.15) for a diagonal ``omega``."""
    return {"omega_max": float(max(omega)), "omega_min": float(min(omega)), "rho": float(rho)}


def compute_constants(inputs: Mapping[str, Any], formulas: str | FormulaSet | None = None,
                      targets: Sequence[str] = CONSTANT_NAMES + (
        "epsilon_star", "varrho", "varrho_bar", "cbar_min")) -> dict[str, Any]:
    """Evaluate the constants of Appendix A with a formula set.

    Parameters
    ----------
    inputs : dict
        The inputs listed in the module docstring (``cbar`` included).
    formulas : str or FormulaSet, optional
        Default :data:`synth.formulas.DEFAULT_FORMULAS`.
    targets : tuple of str

    Returns
    -------
    dict
        Inputs and every computed quantity.
    """
    return get_formula_set(formulas).evaluate(targets, inputs)


def epsilon_star_objective(fixed_inputs: Mapping[str, Any],
                           formulas: str | FormulaSet | None = None, cbar: float | None = None,
                           cbar_factor: float = CBAR_FACTOR,
                           ) -> Callable[[np.ndarray, float], float]:
    """The objective ``(omega, rho) -> ε*`` that Ω is chosen to maximise.

    ``λ_max = ε* θ_max`` (2.21) and θ_max (2.20) does not depend on Ω, so maximising ε* makes
    the admissible region as large as possible.  The coupling gain is ``cbar`` when given,
    otherwise ``cbar_factor · ω_max/ρ`` (the recommended c̄, which depends on Ω).

    Parameters
    ----------
    fixed_inputs : dict
        Network and matrix inputs (everything but Ω and c̄).
    """
    formula_set = get_formula_set(formulas)

    def objective(omega, rho):
        values = dict(fixed_inputs, **omega_inputs(omega, rho))
        values["cbar"] = cbar if cbar is not None else cbar_factor * values["omega_max"] / rho
        return formula_set.evaluate(("epsilon_star",), values)["epsilon_star"]

    return objective
