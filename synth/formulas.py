"""Formula sets: every constant and bound of Theorems 24 and 29, one named formula each.

A :class:`FormulaSet` maps a quantity name (``"k1"``, ``"epsilon_star"``, ``"adt_threshold"``,
...) to a :class:`Formula`: the thesis reference it implements, the quantities it needs, and a
function of them.  The pipeline (:mod:`synth.constants`, :mod:`synth.theorem24`,
:mod:`synth.theorem29`) asks a formula set for quantities by name and never calls a formula
directly, so a corrected set can replace single formulas (:meth:`FormulaSet.replace`) and become
the default (:data:`DEFAULT_FORMULAS`) without touching any caller.

The set ``"thesis"`` implements the formulas exactly as the thesis prints them, with only the
evident transcription slips of the extracted text read as intended (each is noted in the
formula's ``note``).  It is *not* asserted to be sound: the proofs are checked separately.

Inputs supplied by the pipeline
-------------------------------
``N``, ``omega_max``, ``omega_min``, ``rho`` (2.13)–(2.15), ``h_max`` (2.16), ``H_norm``
(``||H||_2``), ``lambda_min_P``, ``lambda_max_P``, ``lambda_min_Q``, ``lambda_max_Q``,
``K_o_norm``, ``K_c_norm``, ``cbar``, ``tau_M``, and, for gain-dependent quantities, ``theta``,
``lam`` and ``delta0``; for a switching set also ``omega_set``, ``omega_max_set``, ``rho_set``.
"""

from __future__ import annotations

import math
from collections.abc import ItemsView, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .exceptions import InputError
from .lemma16 import largest_varrho

__all__ = [
    "Formula",
    "FormulaSet",
    "THESIS",
    "FORMULA_SETS",
    "DEFAULT_FORMULAS",
    "get_formula_set",
    "register_formula_set",
    "formula_differences",
    "CORRECTED",
]


@dataclass(frozen=True)
class Formula:
    """One formula of the thesis.

    Attributes
    ----------
    name : str
        The quantity it defines.
    refs : tuple of str
        Thesis references, written as in the thesis (``"(A.13)"``, ``"Lemma 16"``).
    inputs : tuple of str
        Names of the quantities it needs.
    expression : str
        The formula in plain text.
    function : callable
        ``function(**{name: value for name in inputs}) -> float``.
    note : str
        How the printed text was read, or which erratum a corrected formula implements.
    """

    name: str
    refs: tuple
    inputs: tuple
    expression: str
    function: Callable = field(repr=False, compare=False)
    note: str = ""

    def __call__(self, values):
        missing = [k for k in self.inputs if k not in values]
        if missing:
            raise InputError(f"formula {self.name} {self.refs} needs {', '.join(missing)}")
        return self.function(**{k: values[k] for k in self.inputs})


class FormulaSet:
    """A named, immutable collection of :class:`Formula` objects.

    Parameters
    ----------
    name : str
    formulas : iterable of Formula
    description : str
    """

    def __init__(self, name: str, formulas: Iterable[Formula], description: str = "") -> None:
        self.name = name
        self.description = description
        self._formulas = {f.name: f for f in formulas}

    def __getitem__(self, quantity):
        return self._formulas[quantity]

    def __contains__(self, quantity):
        return quantity in self._formulas

    def __iter__(self):
        return iter(self._formulas)

    def items(self) -> ItemsView[str, Formula]:
        return self._formulas.items()

    def replace(self, name: str, formulas: Iterable[Formula],
                description: str = "") -> FormulaSet:
        """A new set equal to this one except for ``formulas`` (each replaces its namesake)."""
        merged = dict(self._formulas)
        for f in formulas:
            if f.name not in merged:
                raise InputError(f"{f.name} is not a formula of set {self.name!r}")
            merged[f.name] = f
        return FormulaSet(name, merged.values(), description)

    def differences(self, other: FormulaSet) -> list[str]:
        """Names of the quantities whose formula differs from ``other``'s."""
        return [k for k in self._formulas if self._formulas[k] != other._formulas.get(k)]

    def evaluate(self, targets: Iterable[str], given: Mapping[str, Any]) -> dict[str, Any]:
        """Evaluate ``targets`` (and whatever they depend on) from the ``given`` inputs.

        Parameters
        ----------
        targets : iterable of str
        given : mapping
            Input quantities; a given value is never recomputed.

        Returns
        -------
        dict
            ``given`` plus every quantity computed on the way.
        """
        values = dict(given)
        active = []

        def compute(q):
            if q in values:
                return
            if q not in self._formulas:
                raise InputError(f"quantity {q!r} is neither given nor a formula of {self.name!r}")
            if q in active:
                raise InputError(f"circular formulas: {' -> '.join(active + [q])}")
            active.append(q)
            formula = self._formulas[q]
            for dep in formula.inputs:
                compute(dep)
            values[q] = float(formula(values))
            active.pop()

        for q in targets:
            compute(q)
        return values


def _f(name, refs, inputs, expression, function, note=""):
    refs = (refs,) if isinstance(refs, str) else tuple(refs)
    return Formula(name, refs, tuple(inputs.split()), expression, function, note)


def _adt(beta_switch, K_switch, lam):
    return (8.0 * math.log(beta_switch * K_switch) - 1.0) / lam


sqrt = math.sqrt

THESIS = FormulaSet(
    "thesis",
    [
        # --- Appendix A, Step 4.1 -----------------------------------------------------------
        _f("k1", "(A.13)",
           "cbar N omega_max lambda_max_Q lambda_min_P H_norm K_c_norm",
           "cbar sqrt(N+1) sqrt(omega_max) sqrt(lambda_max(Q)/lambda_min(P)) max(1, ||H||) ||K_c||",
           lambda cbar, N, omega_max, lambda_max_Q, lambda_min_P, H_norm, K_c_norm:
           cbar * sqrt(N + 1) * sqrt(omega_max) * sqrt(lambda_max_Q / lambda_min_P)
           * max(1.0, H_norm) * K_c_norm),
        _f("k2_bar", "(A.15)", "N omega_max lambda_max_Q",
           "sqrt(N) sqrt(omega_max) sqrt(lambda_max(Q))",
           lambda N, omega_max, lambda_max_Q: sqrt(N) * sqrt(omega_max) * sqrt(lambda_max_Q)),
        # --- Appendix A, Step 4.2 -----------------------------------------------------------
        _f("k3_bar", "(A.20)", "lambda_max_P lambda_min_P K_o_norm",
           "sqrt(lambda_max(P)/lambda_min(P)) ||K_o||",
           lambda lambda_max_P, lambda_min_P, K_o_norm:
           sqrt(lambda_max_P / lambda_min_P) * K_o_norm),
        _f("k4_bar", "(A.22)",
           "cbar K_c_norm h_max N lambda_max_P lambda_min_Q omega_min",
           "cbar ||K_c|| h_max sqrt(N) sqrt(lambda_max(P)) / (sqrt(lambda_min(Q)) sqrt(omega_min))",
           lambda cbar, K_c_norm, h_max, N, lambda_max_P, lambda_min_Q, omega_min:
           cbar * K_c_norm * h_max * sqrt(N) * sqrt(lambda_max_P)
           / (sqrt(lambda_min_Q) * sqrt(omega_min)),
           "The line above (A.21) prints lambda_min(Q) without the square root; (A.22) has it."),
        _f("k5_bar", "(A.23)", "cbar K_c_norm h_max lambda_max_P lambda_min_P",
           "cbar ||K_c|| h_max sqrt(lambda_max(P)) / sqrt(lambda_min(P))",
           lambda cbar, K_c_norm, h_max, lambda_max_P, lambda_min_P:
           cbar * K_c_norm * h_max * sqrt(lambda_max_P) / sqrt(lambda_min_P)),
        _f("k6_bar", "(A.25)", "lambda_max_P", "sqrt(lambda_max(P))",
           lambda lambda_max_P: sqrt(lambda_max_P)),
        # --- Appendix A, Step 4.3 -----------------------------------------------------------
        _f("k3", "(A.32)", "k3_bar N", "k3_bar sqrt(N) sqrt(N+1)",
           lambda k3_bar, N: k3_bar * sqrt(N) * sqrt(N + 1)),
        _f("k4", "(A.33)", "k4_bar N", "k4_bar N", lambda k4_bar, N: k4_bar * N),
        _f("k5", "(A.34)", "k5_bar N", "k5_bar N sqrt(N+1)",
           lambda k5_bar, N: k5_bar * N * sqrt(N + 1)),
        _f("k6", "(A.35)", "k6_bar N", "k6_bar sqrt(N)", lambda k6_bar, N: k6_bar * sqrt(N),
           "(A.35) prints 'k6 = k6 sqrt(N)'; the right-hand side is k6_bar."),
        # --- Appendix A, Step 5 -------------------------------------------------------------
        _f("k2", "(A.36)", "k2_bar k6", "max(k2_bar, k6)", lambda k2_bar, k6: max(k2_bar, k6)),
        _f("epsilon_star", "Step 5 of Appendix A", "k1 k4 k5",
           "min(1, 1/(4 k4)^2, 1/(8 k1)^2, 1/(8 k5))",
           lambda k1, k4, k5: min(1.0, 1.0 / (4 * k4) ** 2, 1.0 / (8 * k1) ** 2, 1.0 / (8 * k5))),
        _f("varrho", ("Lemma 16", "(2.6)", "(2.7)"), "",
           "largest rho with (2.6)-(2.7) for every delta: min((1 - 1/sqrt 2)/2, x*/sqrt 2)",
           largest_varrho),
        _f("varrho_bar", "(A.43)", "varrho k3", "varrho / (4 k3)",
           lambda varrho, k3: varrho / (4 * k3)),
        # --- Appendix A, Step 6 -------------------------------------------------------------
        _f("l1", "(A.46)", "lambda_min_Q omega_min N",
           "sqrt(lambda_min(Q)) sqrt(omega_min) / sqrt(N)",
           lambda lambda_min_Q, omega_min, N: sqrt(lambda_min_Q) * sqrt(omega_min) / sqrt(N)),
        _f("l2", "(A.49)", "lambda_min_P N", "sqrt(lambda_min(P)) / (sqrt(N) sqrt(N+1))",
           lambda lambda_min_P, N: sqrt(lambda_min_P) / (sqrt(N) * sqrt(N + 1))),
        _f("beta", "(A.52)", "k2 l1", "8 k2 / l1", lambda k2, l1: 8 * k2 / l1),
        _f("l1_lambda", "(A.45)", "lam l1", "lam l1 (sqrt(V_c) >= lam l1 sum ||e_i||)",
           lambda lam, l1: lam * l1),
        # --- Theorem 24 ---------------------------------------------------------------------
        _f("cbar_min", "(2.22)", "omega_max rho", "omega_max / rho",
           lambda omega_max, rho: omega_max / rho,
           "The extracted (2.22) reads 'omega_max / a'; (A.8) shows the denominator is rho."),
        _f("theta_max", "(2.20)", "varrho_bar tau_M", "varrho_bar / tau_M",
           lambda varrho_bar, tau_M: varrho_bar / tau_M),
        _f("lambda_max", "(2.21)", "epsilon_star theta_max",
           "epsilon_star theta_max (supremum of lambda < epsilon_star theta over the region)",
           lambda epsilon_star, theta_max: epsilon_star * theta_max),
        _f("decay_rate", "(2.23)", "lam", "lam / 8", lambda lam: lam / 8.0),
        _f("ultimate_bound", "(2.23)", "beta delta0 lam", "beta delta0 / lam",
           lambda beta, delta0, lam: beta * delta0 / lam),
        # --- Lemma 16 applied in Step 5, (A.37)-(A.41), at the chosen gains --------------------
        _f("lemma16_a", "(A.37)", "lam", "lam / 4", lambda lam: lam / 4.0),
        _f("lemma16_b", "(A.38)", "theta", "theta / 4", lambda theta: theta / 4.0),
        _f("lemma16_c", "(A.39)", "k3 lam theta", "k3 epsilon^(3/2) theta^4, epsilon = lam/theta",
           lambda k3, lam, theta: k3 * (lam / theta) ** 1.5 * theta**4),
        _f("lemma16_k", "(A.40)", "k2 lam delta0", "k2 epsilon theta delta0 = k2 lam delta0",
           lambda k2, lam, delta0: k2 * lam * delta0),
        _f("lemma16_nu", "Lemma 16", "lemma16_a lemma16_b",
           "min(a, b) / sqrt(2)", lambda lemma16_a, lemma16_b: min(lemma16_a, lemma16_b) / sqrt(2)),
        _f("lemma16_kappa", "Lemma 16", "lemma16_b lemma16_c tau_M",
           "1 - 2 c delta / b with delta = tau_M",
           lambda lemma16_b, lemma16_c, tau_M: 1.0 - 2.0 * lemma16_c * tau_M / lemma16_b),
        # --- Theorem 29 / Appendix B ----------------------------------------------------------
        _f("cbar_min_switching", "(2.33)", "omega_max_set rho_set",
           "max_p omega_max^p / min_p rho^p",
           lambda omega_max_set, rho_set: max(omega_max_set) / min(rho_set)),
        _f("beta_bar", "(B.4)", "omega_set",
           "smallest beta_bar >= 1 with V_c^p <= beta_bar V_c^q: max_{p,q,i} omega_i^p / omega_i^q",
           lambda omega_set: max(1.0, max(float(np.max(np.asarray(p) / np.asarray(q)))
                                          for p in omega_set for q in omega_set))),
        _f("beta_switch", "(B.5)", "beta_bar", "sqrt(beta_bar)", lambda beta_bar: sqrt(beta_bar)),
        _f("K_switch", "(B.3)", "lemma16_c tau_M lemma16_nu lemma16_kappa",
           "2 max(1, c tau_M^2 exp(nu kappa tau_M))",
           lambda lemma16_c, tau_M, lemma16_nu, lemma16_kappa:
           2.0 * max(1.0, lemma16_c * tau_M**2 * math.exp(lemma16_nu * lemma16_kappa * tau_M))),
        _f("adt_threshold", "(2.34)", "beta_switch K_switch lam", "(8 ln(beta K) - 1) / lam",
           _adt),
        _f("dwell_time_min", "Theorem 29", "", "none (any dwell time tau_d > 0)",
           lambda: 0.0),
    ],
    "The formulas exactly as printed in the thesis (Ajwad, 2020), Appendix A and B.",
)

def _adt_corrected(beta_switch, K_switch, lam, N, tau_M):
    return 8.0 * math.log(2.0 * K_switch * max(beta_switch, math.sqrt(N))) / lam + tau_M


#: The formulas with the verified corrections of :mod:`proofs_check.errata` (each formula's
#: ``note`` names its erratum).  Only formulas that the proof checker found wrong are replaced.
CORRECTED = THESIS.replace("corrected", [
    _f("lemma16_c", "(A.39)", "k3 theta",
       "k3 theta^2 (matching (2.1) to Step 5 with v2^2 = eps^(3/2) theta^2 sqrt(V_o))",
       lambda k3, theta: k3 * theta**2,
       "E-A.39: the thesis prints k3 eps^(3/2) theta^4; v2^2 = eps^(3/2) theta^2 sqrt(V_o) "
       "gives c = k3 theta^2, which is what (A.42) uses."),
    _f("lemma16_k", "(A.40)", "k2_bar k6 lam theta delta0",
       "(k2_bar + sqrt(eps) k6) eps theta delta0",
       lambda k2_bar, k6, lam, theta, delta0: (k2_bar + math.sqrt(lam / theta) * k6) * lam
       * delta0,
       "E-step5-k: Step 5 bounds k2_bar eps theta d0 + k6 eps^(3/2) theta d0 by k2 eps theta "
       "d0, k2 = max(k2_bar, k6); the sum needs (k2_bar + sqrt(eps) k6) (<= 2 k2)."),
    _f("beta", "(A.52)", "k2_bar k6 lam theta l1", "8 (k2_bar + sqrt(eps) k6) / l1",
       lambda k2_bar, k6, lam, theta, l1: 8 * (k2_bar + math.sqrt(lam / theta) * k6) / l1,
       "E-step5-k: beta = 8 k / (eps theta delta0 l1) with the corrected k of (A.40)."),
    _f("l1_lambda", "(A.45)", "lam l1", "min(lam, lam^2) l1",
       lambda lam, l1: min(lam, lam * lam) * l1,
       "E-A.45: ||Gamma_lambda e|| >= min(lam, lam^2) ||e||, since Gamma_lambda = "
       "diag(lam^2, lam)."),
    _f("ultimate_bound", "(2.23)", "beta delta0 lam", "beta delta0 / (lam min(1, lam))",
       lambda beta, delta0, lam: beta * delta0 / (lam * min(1.0, lam)),
       "E-A.45: ||Gamma_lambda e|| >= min(lam, lam^2) ||e||, not lam ||e||; for lam < 1 the "
       "bound (2.23) gains a factor 1/lam."),
    _f("adt_threshold", "(2.34)", "beta_switch K_switch lam N tau_M",
       "8 ln(2 K max(beta, sqrt N)) / lam + tau_M", _adt_corrected,
       "E-B.3, E-B.9, E-B.13: the window maximum costs a factor 2 and e^(lam tau_M/8) per "
       "switching, Assumption 27 resets make V_o jump by up to N, and (B.13)'s algebra is "
       "redone."),
    _f("dwell_time_min", "Theorem 29", "tau_M", "tau_M", lambda tau_M: tau_M,
       "E-B.3: (B.3) evaluates the bound of the previous interval over [t_(l+1) - tau_M, "
       "t_(l+1)], which needs every dwell time >= tau_M."),
], "The thesis formulas with every correction the proof checker verified (default).")

#: Every registered formula set, by name.
FORMULA_SETS = {"thesis": THESIS, "corrected": CORRECTED}

#: The formula set used when none is named.
DEFAULT_FORMULAS = "corrected"


def formula_differences(values: Mapping[str, Any], formulas: str | FormulaSet | None,
                        other: str | FormulaSet = "thesis") -> list[dict[str, Any]]:
    """Quantities whose formula differs between ``formulas`` and ``other``, with both values.

    ``values`` holds the inputs (and results) of ``formulas``; ``other`` is evaluated on the
    same inputs, so the comparison isolates the formulas themselves (same Ω, same gains).

    Returns
    -------
    list of dict
        ``{"name", "refs", "note", "expression", "other_expression", "value",
        "other_value"}`` for every differing quantity that ``values`` contains.
    """
    mine, theirs = get_formula_set(formulas), get_formula_set(other)
    if mine.name == theirs.name:
        return []
    names = [n for n in mine.differences(theirs) if n in values]
    base = {k: v for k, v in values.items() if k not in names and not _derived(k, names, mine)}
    other_values = theirs.evaluate(names, base)
    return [{"name": n, "refs": list(mine[n].refs), "note": mine[n].note or theirs[n].note,
             "expression": mine[n].expression, "other_expression": theirs[n].expression,
             "value": values[n], "other_value": other_values[n]} for n in names]


def _derived(name, changed, formula_set):
    """Whether ``name`` depends (transitively) on one of the ``changed`` quantities."""
    if name not in formula_set:
        return False
    seen, stack = set(), [name]
    while stack:
        q = stack.pop()
        if q in changed and q != name:
            return True
        if q in seen or q not in formula_set:
            continue
        seen.add(q)
        stack.extend(formula_set[q].inputs)
    return False


def register_formula_set(formula_set: FormulaSet, default: bool = False) -> FormulaSet:
    """Register ``formula_set`` under its name (and make it the default if asked)."""
    global DEFAULT_FORMULAS
    FORMULA_SETS[formula_set.name] = formula_set
    if default:
        DEFAULT_FORMULAS = formula_set.name
    return formula_set


def get_formula_set(name: str | FormulaSet | None = None) -> FormulaSet:
    """Return the formula set called ``name`` (the default when ``None``).

    Raises
    ------
    InputError
        Listing the valid names when ``name`` is unknown (a ``ValueError``).
    """
    if isinstance(name, FormulaSet):
        return name
    name = DEFAULT_FORMULAS if name is None else name
    try:
        return FORMULA_SETS[name]
    except KeyError:
        raise InputError(
            f"unknown formula set {name!r} (valid: {', '.join(sorted(FORMULA_SETS))})"
        ) from None

