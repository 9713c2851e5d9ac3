"""Shared fixtures of the proof-checker tests."""

import copy

import pytest

from proofs_check.context import Context
from proofs_check.registry import run_checks


@pytest.fixture(scope="session")
def all_checks(tmp_path_factory):
    """Every registered check, run once (60 random instances per property-based check).

    The registry's check objects carry their last result and other tests re-run single checks,
    so the fixture holds copies taken right after the full run.
    """
    ctx = Context(evidence_dir=tmp_path_factory.mktemp("evidence"), examples=60)
    return ctx, [copy.copy(c) for c in run_checks(None, ctx)]
