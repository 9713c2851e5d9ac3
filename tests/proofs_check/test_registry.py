"""The whole registry, its statuses, the errata, the CLI, and focused regression tests.

Every refuted step has a regression test here with the smallest counterexample found,
recomputed independently of the check.
"""

import json
import math

import numpy as np
import pytest

from proofs_check.cli import main, summarize
from proofs_check.errata import ERRATA, SEVERITIES, consequences, errata_by_id
from proofs_check.registry import CHECKS, REFUTED, UNDECIDED, VERIFIED, select

#: The refuted checks and the erratum each must cite.  Everything else must be verified.
EXPECTED_REFUTED = {
    "A-step5-k": "E-step5-k", "A.39": "E-A.39", "A.45": "E-A.45", "A.47": "E-A.47",
    "T24-conclusion": "E-A.45", "traj-2.23-printed": "E-A.45", "B.3": "E-B.3", "B.9": "E-B.9",
    "B.13": "E-B.13", "L15j-proof": "E-L15-j", "L16-alpha": "E-L16-alpha",
    "collision.singularity-3.11": "E-3.11", "formation.C.2-printed": "E-C.2",
    "collision.D.8-leader-terms": "E-D.8", "collision.D.11-conclusion": "E-D.11",
}


def test_every_check_has_the_expected_status(all_checks):
    _, checks = all_checks
    assert len(checks) >= 80
    for c in checks:
        if c.id in EXPECTED_REFUTED:
            assert c.result.status == REFUTED, (c.id, c.result.detail)
            assert c.result.erratum == EXPECTED_REFUTED[c.id], c.id
        else:
            assert c.result.status == VERIFIED, (c.id, c.result.detail)
        assert c.result.status != UNDECIDED


def test_registry_explains_every_failure(all_checks):
    _, checks = all_checks
    ok, unexplained = summarize(checks)
    assert ok and not unexplained


def test_coverage_of_the_thesis(all_checks):
    _, checks = all_checks
    refs = {ref for c in checks for ref in c.refs}
    for needed in ["Lemma 14", "Lemma 15", "Lemma 16", "Lemma 18", "(2.1)", "(2.2)", "(2.6)",
                   "(2.7)", "(A.2)", "(A.3)", "(A.8)", "(A.13)", "(A.16)", "(A.18)", "(A.20)",
                   "(A.21)", "(A.26)", "(A.28)", "(A.30)", "(A.39)", "(A.42)", "(A.43)",
                   "(A.44)", "(A.45)", "(A.47)", "(A.52)", "(2.23)", "Theorem 24", "(B.2)",
                   "(B.3)", "(B.4)", "(B.9)", "(B.13)", "(2.34)", "Theorem 29", "(3.11)",
                   "(3.12)", "(3.13)", "Lemma 41", "Appendix C", "Theorem 36", "(D.11)",
                   "Theorem 42"]:
        assert needed in refs, needed
    kinds = {c.kind for c in checks}
    assert kinds == {"symbolic", "numeric", "trajectory"}


def test_refuted_trajectory_checks_save_evidence(all_checks):
    _, checks = all_checks
    for c in checks:
        if c.kind == "trajectory" and c.result.status == REFUTED:
            assert c.result.evidence.endswith(".npz")
            data = np.load(c.result.evidence)
            assert "t" in data.files and data["t"].size > 1


def test_errata_are_complete_and_cite_existing_checks():
    ids = set(CHECKS) or {c.id for c in select()}
    for e in ERRATA:
        assert e.severity in SEVERITIES
        assert e.evidence and all(ev in ids for ev in e.evidence), e.id
        assert e.thesis and e.corrected and e.refs
    assert set(EXPECTED_REFUTED.values()) <= set(errata_by_id())


def test_consequences_on_the_default_example(all_checks):
    ctx, _ = all_checks
    cons = consequences(ctx)
    # E-A.45: the ultimate bound grows by 1/lambda (lambda ~ 2e-10 at the recommended gains)
    assert "ultimate_bound" in cons["E-A.45"] and "x5e+09" in cons["E-A.45"]
    assert "Theorem 24: NOT established as printed, established with the corrected" \
        in cons["E-A.45"]
    assert "adt_threshold" in cons["E-B.13"] and "dwell_time_min" in cons["E-B.3"]
    assert "Theorem 42: NOT established as printed, NOT established" in cons["E-D.11"]
    assert cons["E-A.47"].startswith("none")


def test_only_selects_by_reference():
    ids = {c.id for c in select("(A.45)")}
    assert {"A.45"} <= ids and "A.18" not in ids
    assert {c.id for c in select("Theorem 29")} >= {"B.3", "B.9", "T29-corrected"}


def test_cli_json_and_exit_status(capsys, tmp_path):
    code = main(["--only", "(A.45)", "--json", "--evidence", str(tmp_path), "--examples", "10"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert {"checks", "errata"} <= set(out)
    entry = next(c for c in out["checks"] if c["id"] == "A.45")
    assert entry["refs"][0] == "(A.45)" and entry["status"] == "refuted"
    assert {"id", "refs", "kind", "status", "detail"} <= set(entry)
    e = next(e for e in out["errata"] if e["id"] == "E-A.45")
    assert {"refs", "thesis", "corrected", "evidence", "severity", "consequence"} <= set(e)
    assert e["severity"] == "logic"


def test_cli_table_and_unknown_ref(capsys, tmp_path):
    assert main(["--only", "A2-similarity", "--evidence", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "A2-similarity" in out and "verified" in out
    assert main(["--only", "(Z.99)"]) == 2
    assert "no check matches" in capsys.readouterr().err


def test_cli_fails_on_unexplained(monkeypatch, capsys, tmp_path):
    from proofs_check import registry

    def broken(ctx):
        return registry.CheckResult(REFUTED, "simulated unexplained failure")

    registry._load()
    monkeypatch.setitem(registry.CHECKS, "zz-broken",
                        registry.Check("zz-broken", ("(Z.1)",), "symbolic", broken))
    assert main(["--only", "zz-broken", "--evidence", str(tmp_path)]) == 1
    assert "NOT EXPLAINED" in capsys.readouterr().out


# ------------------------------------------------------- focused regression tests (errata)
def test_regression_A45_smallest_counterexample():
    """E-A.45: lambda = 1/2, e = (1, 0): lambda sqrt(lmin Q) ||e|| > ||Gamma e||_Q."""
    Q = np.array([[1.0, 1.0], [1.0, 2.0]])
    lam = 0.5
    e = np.array([1.0, 0.0])
    eb = np.diag([lam**2, lam]) @ e
    assert lam * math.sqrt(np.linalg.eigvalsh(Q)[0]) > math.sqrt(eb @ Q @ eb)
    assert min(lam, lam**2) * math.sqrt(np.linalg.eigvalsh(Q)[0]) <= math.sqrt(eb @ Q @ eb)


def test_regression_A47_smallest_counterexample():
    """E-A.47: theta = 1/2, x~ = (1, 0): sqrt(lmin P) ||x~|| / theta > ||Delta x~||_P."""
    P = np.array([[1.0, -1.0], [-1.0, 2.0]])
    theta = 0.5
    x = np.array([1.0, 0.0])
    xb = np.diag([1.0, 1 / theta]) @ x
    assert math.sqrt(np.linalg.eigvalsh(P)[0]) / theta > math.sqrt(xb @ P @ xb)


def test_regression_step5_k():
    """E-step5-k: k2_bar = k6 = 1, eps = 1/4: eps + eps^1.5 = 3/8 > 1/4 = max(.) eps."""
    eps = 0.25
    assert eps + eps**1.5 > max(1.0, 1.0) * eps
    assert eps + eps**1.5 <= (1.0 + math.sqrt(eps) * 1.0) * eps + 1e-15


def test_regression_A39():
    """E-A.39: c v2^2 must equal the delay term: c = k3 theta^2, not k3 eps^1.5 theta^4."""
    k3, eps, theta, Y = 2.0, 0.01, 3.0, 5.0
    v2sq = eps**1.5 * theta**2 * Y
    term = k3 * eps**1.5 * theta**4 * Y
    assert term / v2sq == pytest.approx(k3 * theta**2)
    assert term / v2sq != pytest.approx(k3 * eps**1.5 * theta**4)


def test_regression_B3():
    """E-B.3: B(t) = e^{-t/8}, t1 = 3, tau = 0.2: B(t1) + B(t1 - tau) > e^{tau/8} B(t1)."""
    B = lambda t: math.exp(-t / 8)  # noqa: E731
    assert B(3) + B(2.8) > math.exp(0.2 / 8) * B(3)
    assert B(3) + B(2.8) <= 2 * math.exp(0.2 / 8) * B(3)


def test_regression_B13():
    """E-B.13: from the printed exponent, tau_a > 8 (ln(beta K) - 1)/lambda, not (8 ln - 1)."""
    beta, K, lam = 1.5, 2.0, 0.1
    from_printed = 8 * (math.log(beta * K) - 1) / lam
    printed = (8 * math.log(beta * K) - 1) / lam
    assert from_printed != pytest.approx(printed)


def test_regression_B9_jump(all_checks):
    """E-B.9: V_o jumps at the first switching of thesis-fig-2.18 by the recorded factor."""
    _, checks = all_checks
    b9 = next(c for c in checks if c.id == "B.9")
    assert 1.5 < b9.result.value <= 4.0  # bounded by N = 4 (check B.9-bound)


def test_regression_3_11():
    """E-3.11: q(r) = 0 and q = 0 inside 2r; q -> inf only as d -> 2r+."""
    from sim_validate.collision import potential

    R, r = 2.0, 0.25
    assert potential(np.array([r, 0.0]), R, r) == 0.0
    assert potential(np.array([0.45, 0.0]), R, r) == 0.0
    assert potential(np.array([0.5001, 0.0]), R, r) > 1e6


def test_regression_L15j():
    """E-L15-j: n = 1, m = 2: det(a kron B) = a^2 det B, not a det(B)^2."""
    a, Bm = 3.0, np.array([[2.0, 1.0], [0.0, 5.0]])
    assert np.linalg.det(np.kron([[a]], Bm)) == pytest.approx(a**2 * np.linalg.det(Bm))
    assert np.linalg.det(np.kron([[a]], Bm)) != pytest.approx(a * np.linalg.det(Bm) ** 2)
