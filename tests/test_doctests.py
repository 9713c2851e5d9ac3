"""The examples in the docstrings run (issue 14, "doctests").

Every module of the three packages whose source holds a ``>>>`` example is found by reading the
files (so a module that gains examples is covered without editing this list) and its examples
are run with :mod:`doctest`; each must pass and there must be at least one.
"""

import doctest
import importlib

import pytest
from project_modules import module_paths

MODULES = sorted(name for name, path in module_paths().items()
                 if ">>>" in path.read_text(encoding="utf-8"))


def test_the_modules_with_examples_are_found():
    # the six modules the issue counted, and the ones that gained examples since
    assert {"synth.collision", "synth.lemma16", "synth.riccati", "sim_validate.schedule",
            "sim_validate.switching", "proofs_check.checks.lemmas"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                             verbose=False, report=False)
    assert result.attempted > 0, f"{name}: no example found by doctest"
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples fail"
