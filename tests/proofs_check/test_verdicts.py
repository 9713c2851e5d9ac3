"""Verdicts computed from the checks (issue 14, "verdicts from checks").

* The table ``synth`` reads (``synth/data/verdicts.json``) is regenerated from a full run of
  the registry and must be equal: a verdict edited by hand fails here.
* The rule of :func:`proofs_check.verdicts.decide`, on synthetic results: an unexplained
  refutation, an erratum that does not list the check, an undecided step, a refuted or
  undecided correction.
* A tampered formula in ``synth`` (the corrected ultimate bound without its 1/λ factor) is
  refuted by the corrected-step check and Theorem 24 stops being established.
* ``proofs-check`` and ``synth gains`` print the same verdict line from the same source.
"""

import copy
import json

import pytest

from proofs_check.cli import explained, main, summarize
from proofs_check.errata import errata_by_id
from proofs_check.registry import CHECKS, REFUTED, UNDECIDED, VERIFIED, CheckResult, select
from proofs_check.verdicts import PROOFS, compute_verdicts, decide, stale_verdicts, table
from synth.guarantees import Status, guarantee, load_table, verdict_line


@pytest.fixture(scope="module")
def results(all_checks):
    _, checks = all_checks
    return {c.id: c.result for c in checks}


def test_the_shipped_table_is_the_one_the_checks_give(all_checks):
    _, checks = all_checks
    computed = compute_verdicts(checks)
    assert table(computed)["verdicts"] == load_table()
    assert stale_verdicts(computed) == []


def test_every_step_is_a_registered_check(all_checks):
    registered = set(CHECKS)
    for theorem, steps in PROOFS.items():
        assert set(steps) <= registered, theorem
        assert len(set(steps)) == len(steps), theorem
    # every registered check is a step of some proof, except (A.47)-(A.49), which (2.23) does
    # not use (see proofs_check.verdicts); and every check citing a step of Appendix A or
    # Lemmas 14-18 only (not Appendix B) is a step of Theorem 24
    steps = {c for proof in PROOFS.values() for c in proof}
    assert set(CHECKS) - steps == {"A.47", "A.47-corrected"}
    for c in CHECKS.values():
        cited = " ".join(c.refs)
        if any(key in cited for key in ("(A.", "Appendix A", "Lemma 14", "Lemma 15", "Lemma 16",
                                        "Lemma 18")) and not c.id.startswith(("A.47", "B.")):
            assert c.id in PROOFS["Theorem 24"], c.id


def test_verdicts_on_the_thesis():
    g24 = guarantee("Theorem 24", "thesis")
    assert g24.status is Status.NOT_ESTABLISHED and set(g24.errata) == {"E-A.45", "E-step5-k"}
    assert guarantee("Theorem 24", "corrected").established
    g29 = guarantee("Theorem 29", "corrected")
    assert g29.established and g29.conditions == ("every dwell time is at least tau_M",)
    assert not guarantee("Theorem 29", "thesis").established
    assert {"E-B.3", "E-B.9", "E-B.13"} <= set(guarantee("Theorem 29", "thesis").errata)
    assert guarantee("Theorem 36", "corrected").established
    for formulas in ("thesis", "corrected"):
        assert guarantee("Theorem 42", formulas).status is Status.NOT_ESTABLISHED
    assert guarantee("Theorem 24", "my-own-set").status is Status.UNDECIDED


# ----------------------------------------------------------------------------- the rule
def _with(results, **changes):
    out = dict(results)
    out.update(changes)
    return out


def test_an_unexplained_refutation_is_not_established(results):
    known = errata_by_id()
    # A.42 refuted, citing E-A.39, whose evidence lists A.42: explained, but E-A.39 is
    # corrected by A.42 itself, so the correction is refuted
    tampered = _with(results, **{"A.42": CheckResult(REFUTED, "tampered", erratum="E-A.39")})
    v = decide("Theorem 24", "corrected", tampered, known)
    assert v["status"] == "not established" and "A.42 refuted" in v["reason"]
    # L18 refuted citing an erratum whose evidence does not list it: unexplained
    tampered = _with(results, **{"L18": CheckResult(REFUTED, "tampered", erratum="E-A.45")})
    v = decide("Theorem 24", "corrected", tampered, known)
    assert v["status"] == "not established" and "an unexplained refutation" in v["reason"]
    # and with no erratum at all
    tampered = _with(results, **{"L18": CheckResult(REFUTED, "tampered")})
    assert decide("Theorem 24", "corrected", tampered, known)["status"] == "not established"


def test_undecided_steps_and_corrections(results):
    known = errata_by_id()
    tampered = _with(results, **{"A.13": CheckResult(UNDECIDED, "sympy gave up")})
    v = decide("Theorem 24", "corrected", tampered, known)
    assert v["status"] == "undecided" and v["undecided"] == ["A.13"]
    tampered = _with(results, **{"A.45-corrected": CheckResult(UNDECIDED, "sympy gave up")})
    v = decide("Theorem 24", "corrected", tampered, known)
    assert v["status"] == "undecided" and "the correction of A.45 (E-A.45)" in v["reason"]
    # a refuted correction is not undecided
    tampered = _with(results, **{"T29-corrected": CheckResult(REFUTED, "tampered")})
    assert decide("Theorem 29", "corrected", tampered, known)["status"] == "not established"
    # the thesis's set: a constant or logic erratum decides, a typo with a verified correction
    # does not
    v = decide("Theorem 36", "thesis", results, known)
    assert v["status"] == "not established" and "E-C.2" not in v["errata"]


def test_summarize_never_counts_an_undecided_or_misattributed_check(all_checks):
    _, checks = all_checks
    known = errata_by_id()
    a45 = copy.copy(next(c for c in checks if c.id == "A.45"))
    assert explained(a45, known)
    a45.result = CheckResult(REFUTED, "cites an erratum that does not list it", erratum="E-B.9")
    assert not explained(a45, known)
    undecided = copy.copy(a45)
    undecided.result = CheckResult(UNDECIDED, "not decided", erratum="E-A.45")
    assert not explained(undecided, known)
    ok, unexplained = summarize([a45, undecided])
    assert not ok and unexplained == [a45, undecided]


def test_a_tampered_formula_in_synth_breaks_the_verdict(results, monkeypatch):
    """The corrected-step checks evaluate the formulas synth prints: drop the 1/lambda factor
    of the corrected ultimate bound and Theorem 24 is no longer established."""
    from proofs_check.context import Context
    from synth import formulas as formulas_module

    corrected = formulas_module.get_formula_set("corrected")
    printed = formulas_module.get_formula_set("thesis")["ultimate_bound"]
    fake = corrected.replace("corrected", [printed])
    real = formulas_module.get_formula_set
    monkeypatch.setattr(formulas_module, "get_formula_set",
                        lambda name: fake if getattr(name, "name", name) == "corrected"
                        else real(name))
    check = copy.copy(select("T24-conclusion-corrected")[0])
    result = check.run(Context())
    assert result.status == REFUTED and "differs" in result.detail
    v = decide("Theorem 24", "corrected", _with(results, **{check.id: result}), errata_by_id())
    assert v["status"] == "not established"


def test_a_verdict_edited_by_hand_is_stale(all_checks, tmp_path, monkeypatch, capsys):
    _, checks = all_checks
    computed = compute_verdicts(checks)
    doc = copy.deepcopy(table(computed))
    doc["verdicts"]["Theorem 42"]["corrected"]["status"] = "established"
    path = tmp_path / "verdicts.json"
    path.write_text(json.dumps(doc))
    assert stale_verdicts(computed, path) == [("Theorem 42", "corrected")]
    # and the command line refuses it: exit 1, with the pair named (the command is given the
    # session's full run of the checks instead of running them again: 15 s)
    import proofs_check.registry as registry
    import synth.guarantees as guarantees

    monkeypatch.setattr(guarantees, "TABLE_PATH", path)
    monkeypatch.setattr(registry, "run_checks", lambda only, ctx, progress=None: checks)
    assert main(["--quiet", "--evidence", str(tmp_path)]) == 1
    assert "STALE: the verdict table synth reads differs for Theorem 42 / corrected" in \
        capsys.readouterr().out


def test_proofs_check_and_synth_print_the_same_verdicts(capsys, tmp_path):
    """One full run (13 s) both prints the verdicts and writes them (``--write-verdicts
    FILE``): the file holds the table synth reads, the lines are synth's own."""
    path = tmp_path / "v.json"
    status = main(["--quiet", "--examples", "20", "--evidence", str(tmp_path),
                   "--write-verdicts", str(path)])
    out = capsys.readouterr().out
    assert status == 0
    assert json.loads(path.read_text())["verdicts"] == load_table()
    printed = out.split("Theorems (verdicts computed from the checks above):\n", 1)[1]
    for theorem in PROOFS:
        for formulas in ("thesis", "corrected"):
            assert "  " + verdict_line(guarantee(theorem, formulas)) + "\n" in printed
    assert "STALE" not in out
    from synth.cli import main as synth_main

    assert synth_main(["gains"]) == 0
    assert "  " + verdict_line(guarantee("Theorem 24", "corrected")) in capsys.readouterr().out


def test_write_verdicts_needs_every_check(tmp_path, capsys):
    assert main(["--only", "A.45", "--write-verdicts", str(tmp_path / "v.json")]) == 2
    assert "--write-verdicts needs every check" in capsys.readouterr().err
    assert not (tmp_path / "v.json").exists()
    assert VERIFIED == "verified"
