"""The checks of §3.3 and Appendices C-D (proofs_check.checks.collision) give the expected
verdicts.

Importing :mod:`proofs_check.checks.collision` registers its checks; the registry's loader is
not used (it imports modules that may not exist).  One :class:`Context` is shared by the module
so that the repulsive simulation of the square scenario runs once.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import proofs_check.checks.collision as collision
from proofs_check.context import Context
from proofs_check.registry import CHECKS, REFUTED, VERIFIED

#: id -> (status, erratum, saves a trajectory as evidence)
EXPECTED = {
    "collision.gradient-3.12": (VERIFIED, None, False),
    "collision.singularity-3.11": (REFUTED, "E-3.11", False),
    "collision.symmetry-3.13": (VERIFIED, None, False),
    "collision.lemma41": (VERIFIED, None, False),
    "formation.C-reduction": (VERIFIED, None, False),
    "formation.C.2-printed": (REFUTED, "E-C.2", False),
    "formation.C-reduction-numeric": (VERIFIED, None, False),
    "collision.D.8-D.11-algebra": (VERIFIED, None, False),
    "collision.D.8-leader-terms": (REFUTED, "E-D.8", False),
    "collision.D.11-identity-trajectory": (VERIFIED, None, False),
    "collision.D.11-conclusion": (REFUTED, "E-D.11", True),
    "collision.assumption40": (VERIFIED, None, False),
}


@pytest.fixture(scope="module")
def evidence_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("evidence")


@pytest.fixture(scope="module")
def context(evidence_dir):
    return Context(evidence_dir=evidence_dir, examples=20)


def test_every_check_of_the_module_is_expected():
    ours = {cid for cid, chk in CHECKS.items()
            if chk.function.__module__ == collision.__name__}
    assert ours == set(EXPECTED)


@pytest.mark.parametrize("check_id", list(EXPECTED))
def test_check_verdict(check_id, context, evidence_dir):
    status, erratum, saves = EXPECTED[check_id]
    chk = CHECKS[check_id]
    result = chk.run(context)
    assert result.status == status, result.detail
    assert result.erratum == erratum
    assert isinstance(result.value, float) and math.isfinite(result.value)
    assert result.detail and "\n" not in result.detail
    assert all(ref.startswith("(") or ref.split()[0] in ("Lemma", "Theorem", "Appendix",
                                                         "Assumption") for ref in chk.refs)
    if saves:
        path = Path(result.evidence)
        assert path.exists() and path.parent == evidence_dir
        with np.load(path) as data:
            assert {"t", "r", "V1", "V2", "P"} <= set(data.files)
            # the refutation is in the saved data: V2 - V1 = P > 0 somewhere
            assert np.max(data["V2"] - data["V1"]) > 0
            assert np.allclose(data["V2"] - data["V1"], data["P"])


def test_singularity_values(context):
    result = CHECKS["collision.singularity-3.11"].run(context)
    assert result.value == 0.0  # q_ij at ||r_ij|| = r
    assert "2r" in result.detail and "Severity" in result.detail


def test_conclusion_reports_a_positive_potential(context):
    result = CHECKS["collision.D.11-conclusion"].run(context)
    assert result.value > 1.0  # max (V2 - V1) on the square scenario


def test_assumption40_minimum_distance(context):
    result = CHECKS["collision.assumption40"].run(context)
    assert result.value == pytest.approx(math.hypot(1.5, 3.0))  # followers 3 and 4


# ------------------------------------------------------------- the decision helpers can fail
def test_zero_is_three_valued():
    x, y = sp.symbols("x y", real=True)
    Q = sp.Function("Q")
    assert collision._zero((x + y) ** 2 - x**2 - 2 * x * y - y**2) is True
    assert collision._zero(x - x**2) is False
    assert collision._zero(sp.diff(Q(x**2), x) - 2 * x * sp.diff(Q(x**2), x)) is False
    assert collision._zero(sp.diff(Q(x**2 + y**2), x) * y
                           - sp.diff(Q(x**2 + y**2), y) * x) is True


def test_wrong_gradient_would_be_refuted():
    xi, xj, R, r, s, q = collision._region_potential(m=2)
    wrong = [3 * (s - R**2) * (R**2 - 4 * r**2) / (s - 4 * r**2) ** 3 * (a - b)
             for a, b in zip(xi, xj)]
    assert collision._all_zero([sp.diff(q, a) - w for a, w in zip(xi, wrong)]) is False
