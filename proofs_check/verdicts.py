"""The verdict on each theorem, computed from the checks of its proof.

A theorem's proof is a list of checks (:data:`PROOFS`).  Its status under a formula set is
decided from their results and the errata registry, by one rule (:func:`decide`):

* a check that is *refuted* and whose erratum does not list it in its ``evidence`` is an
  unexplained refutation: the theorem is **not established**;
* a refuted step explained by an erratum:

  - under the formula set ``thesis`` (the constants as printed), an erratum of severity
    ``constant`` or ``logic`` means the printed statement does not follow: **not established**;
    a ``typo`` does not change the conclusion, provided its corrected statement is verified;
  - under ``corrected``, the corrected statement must be verified: every check of the
    erratum's ``corrected_by`` verified (an erratum without one, such as E-D.11, leaves the
    theorem **not established**);

* otherwise, a step (or a correction) that is *undecided* makes the theorem **undecided**;
* otherwise the theorem is **established**, under the conditions the corrections add
  (E-B.3: every dwell time at least τ_M).

``synth`` cannot run these checks (it sits below this package), so the verdicts ship as a
generated table, ``synth/data/verdicts.json``, written by ``proofs-check --write-verdicts``
and read by :mod:`synth.guarantees`.  ``proofs-check`` recomputes the table on every full run
and fails when the shipped one differs (a verdict edited by hand, or a check whose outcome
changed); the test suite does the same.
"""

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from synth.exceptions import InputError, InternalError

from .errata import Erratum
from .registration import REFUTED, UNDECIDED, Check, CheckResult

__all__ = ["PROOFS", "FORMULA_SETS", "decide", "compute_verdicts", "stale_verdicts",
           "write_verdicts"]

#: The formula sets whose verdicts are tabulated (those of :mod:`synth.formulas`).
FORMULA_SETS = ("thesis", "corrected")

#: The steps of Appendix A (Theorem 24).  (A.47)-(A.48) bound the observer errors; the
#: over-valuation after (A.49) drops that term, so (2.23) does not depend on them: A.47 and
#: A.47-corrected are not steps of (2.23).
_THEOREM_24 = (
    "L14-omega", "L15a", "L15b", "L15c", "L15d", "L15e", "L15f", "L15g", "L15h", "L15i", "L15j",
    "L15j-proof", "L15k", "L16-rho", "L16-leibniz", "L16-proof-kappa", "L16-comparison",
    "L16-alpha", "L16-dde", "L18",
    "A1-observer", "A1-control", "A1-errors", "A1-estimation", "A.2", "A.3", "A2-similarity",
    "A2-dynamics", "A3-compact", "A.8", "A.8-inequality", "A.11", "A.12", "A.13", "A.14", "A.16",
    "A.18", "A.19", "A-z", "A.21", "A.24", "A.28", "A.30", "A-step5-combination",
    "A-step5-epsilon", "A-step5-k", "A-step5-k-corrected", "A-sqrt-derivative", "A.39",
    "A.39-corrected", "A.42", "A.44", "A.45", "A.45-corrected", "A.50", "T24-conclusion",
    "T24-conclusion-corrected",
    "traj-A.16", "traj-A.26", "traj-A.30", "traj-2.1", "traj-2.1-printed", "traj-2.2",
    "traj-2.23", "traj-2.23-printed",
)
#: Appendix B applies Theorem 24's chain on each mode, then chains the modes.
_THEOREM_29 = _THEOREM_24 + ("B.1", "B.2", "B.3", "B.4", "B.9", "B.9-bound", "B.13",
                             "T29-corrected")
#: Appendix C reduces the formation loop to the consensus loop of Theorem 24.
_THEOREM_36 = _THEOREM_24 + ("formation.C-reduction", "formation.C.2-printed",
                             "formation.C-reduction-numeric")
#: Appendix D adds the repulsion potential to the formation loop of Theorem 36.
_THEOREM_42 = _THEOREM_36 + ("collision.gradient-3.12", "collision.singularity-3.11",
                             "collision.symmetry-3.13", "collision.lemma41",
                             "collision.assumption40", "collision.D.8-D.11-algebra",
                             "collision.D.8-leader-terms", "collision.D.11-identity-trajectory",
                             "collision.D.11-conclusion")

#: ``{theorem: check ids of its proof}``.
PROOFS = {"Theorem 24": _THEOREM_24, "Theorem 29": _THEOREM_29, "Theorem 36": _THEOREM_36,
          "Theorem 42": _THEOREM_42}

_SEVERE = ("constant", "logic")


def _erratum_of(result, known, check_id):
    erratum = known.get(result.erratum) if result.erratum else None
    return erratum if erratum is not None and check_id in erratum.evidence else None


def decide(theorem: str, formulas: str, results: Mapping[str, CheckResult],
           errata: Mapping[str, Erratum]) -> dict[str, Any]:
    """The verdict on ``theorem`` under formula set ``formulas`` (the rule of the module).

    Parameters
    ----------
    theorem : str
        A key of :data:`PROOFS`.
    formulas : {"thesis", "corrected"}
    results : dict
        ``{check id: CheckResult}``; it must hold every step of the proof and every check an
        erratum names in ``corrected_by``.
    errata : dict
        ``{erratum id: Erratum}`` (:func:`proofs_check.errata.errata_by_id`).

    Returns
    -------
    dict
        ``status`` ("established", "not established" or "undecided"), ``reason`` (one line),
        ``errata`` (the ids that decide it), ``conditions`` (hypotheses the corrections add),
        ``steps`` (the number of checks), ``refuted`` and ``undecided`` (check ids).
    """
    if formulas not in FORMULA_SETS:
        raise InputError(f"no verdicts for formula set {formulas!r} (valid: "
                         f"{', '.join(FORMULA_SETS)})")
    steps = PROOFS[theorem]
    missing = [c for c in steps if c not in results]
    if missing:
        raise InternalError(f"{theorem}: the checks {', '.join(missing)} were not run")
    refuted = [c for c in steps if results[c].status == REFUTED]
    undecided = [c for c in steps if results[c].status == UNDECIDED]
    failing, corrected, open_corrections, conditions = _classify(refuted, formulas, results,
                                                                 errata)
    verdict = {"steps": len(steps), "refuted": refuted, "undecided": undecided}
    if failing:
        ids = _unique(e for _, e, _ in failing if e)
        why = "; ".join(f"{c} refuted ({why}{', ' + e if e else ''})" for c, e, why in failing)
        return dict(verdict, status="not established", errata=ids, conditions=[],
                    reason=f"{len(failing)} of {len(steps)} steps fail: {why}")
    if undecided or open_corrections:
        ids = _unique(e for _, e in open_corrections)
        what = undecided + [f"the correction of {c} ({e})" for c, e in open_corrections]
        return dict(verdict, status="undecided", errata=ids, conditions=[],
                    reason=f"not decided: {', '.join(what)}")
    ids = _unique(corrected)
    reason = f"all {len(steps)} steps checked"
    if ids:
        reason += f", {len(refuted)} of them corrected ({', '.join(ids)})"
    if conditions:
        reason += f", provided {' and '.join(conditions)}"
    return dict(verdict, status="established", errata=ids, conditions=conditions,
                reason=reason)


def _classify(refuted, formulas, results, errata):
    """Sort the refuted steps: ``(failing, corrected, open_corrections, conditions)`` —
    ``(check, erratum or None, why)`` of the steps that fail, the errata whose verified
    correction repairs a step, ``(check, erratum)`` of corrections still undecided, and the
    hypotheses the corrections add (in order, without repeats)."""
    failing, corrected, open_corrections, conditions = [], [], [], []
    for check_id in refuted:
        erratum = _erratum_of(results[check_id], errata, check_id)
        why = _failure(erratum, formulas)
        if why is not None:
            failing.append((check_id, erratum.id if erratum is not None else None, why))
            continue
        outcome = {results[c].status for c in erratum.corrected_by}
        if REFUTED in outcome:
            failing.append((check_id, erratum.id, "its correction is refuted"))
        elif UNDECIDED in outcome:
            open_corrections.append((check_id, erratum.id))
        else:
            corrected.append(erratum.id)
            if erratum.condition and erratum.condition not in conditions:
                conditions.append(erratum.condition)
    return failing, corrected, open_corrections, conditions


def _failure(erratum, formulas):
    """Why a refuted step fails before its correction is looked at (None: it may not)."""
    if erratum is None:
        return "an unexplained refutation"
    if formulas == "thesis" and erratum.severity in _SEVERE:
        return f"a {erratum.severity} erratum"
    if not erratum.corrected_by:
        return "no verified correction"
    return None


def _unique(items):
    out = []
    for item in items:
        if item not in out:
            out.append(item)
    return out


def compute_verdicts(checks: Iterable[Check]) -> dict[str, dict[str, dict[str, Any]]]:
    """``{theorem: {formula set: verdict}}`` from run checks (see :func:`decide`).

    ``checks`` are :class:`proofs_check.registry.Check` objects that have run; every step of
    every proof must be among them.
    """
    from .errata import errata_by_id

    results = {c.id: c.result for c in checks if c.result is not None}
    known = errata_by_id()
    for erratum in known.values():
        for check_id in erratum.corrected_by:
            if check_id not in results:
                raise InternalError(f"{erratum.id}: corrected_by names {check_id!r}, which did "
                                    "not run")
    return {theorem: {formulas: decide(theorem, formulas, results, known)
                      for formulas in FORMULA_SETS} for theorem in PROOFS}


def table(verdicts: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON document ``synth/data/verdicts.json`` holds for ``verdicts``."""
    return {"generated_by": "proofs-check --write-verdicts",
            "rule": "proofs_check.verdicts.decide", "verdicts": verdicts}


def stale_verdicts(verdicts: Mapping[str, Mapping[str, Any]],
                   path: str | Path | None = None) -> list[tuple[str, str]]:
    """The ``(theorem, formula set)`` pairs where the table at ``path`` (default: the one
    :mod:`synth.guarantees` reads) differs from ``verdicts``."""
    from synth.guarantees import load_table

    shipped = load_table(path)
    return [(theorem, formulas) for theorem in PROOFS for formulas in FORMULA_SETS
            if shipped.get(theorem, {}).get(formulas) != verdicts[theorem][formulas]]


def write_verdicts(verdicts: Mapping[str, Any],
                   path: str | Path | None = None) -> str | Path:
    """Write the table atomically to ``path`` (default: the file :mod:`synth.guarantees` reads).
    """
    from synth.fileio import write_json
    from synth.guarantees import TABLE_PATH

    write_json(path or TABLE_PATH, table(verdicts))
    return path or TABLE_PATH
