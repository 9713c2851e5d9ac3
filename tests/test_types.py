"""The typed public API of ``synth`` (issue 16, "typed public API").

* Every public function and method of the annotated modules (the names in the module's
  ``__all__``, and the public methods and properties of the classes listed there) annotates
  all its parameters (``self`` and ``cls`` excepted) and its return type.  The check reads the
  sources with :mod:`ast`; a planted unannotated function shows that it can fail.
* ``mypy -p synth`` passes with the configuration of ``pyproject.toml`` (``[tool.mypy]``).
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The synth modules whose public API is annotated.
ANNOTATED = (
    "cli", "cliutil", "campaign_cluster", "constants", "design", "examples", "exceptions",
    "fileio", "formation", "formulas", "graph", "guarantees", "lemma16", "lifted", "loopfile",
    "omega", "progress", "report", "riccati", "stability_map", "theorem24", "theorem29", "tube",
    "validation",
)
#: Modules left out of the check.
EXCLUDED = {
    "collision",  # annotated separately
}
#: Modules whose public API is not annotated yet (issue 16, still open): move each to ANNOTATED
#: when it is done.
NOT_YET = {"attack", "campaign", "certify", "dense", "netcert", "sampled", "spectral",
           "splitloop", "sweep", "switched"}


def _public_names(tree):
    """The names of the module's ``__all__`` (a list or tuple of string literals)."""
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else (
            [node.target] if isinstance(node, ast.AnnAssign) else [])
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return set(ast.literal_eval(node.value))
    return None


def _is_static(fn):
    return any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in fn.decorator_list)


def _unannotated(fn, owner=None):
    """``["name(param)", "name -> ?"]`` for each missing annotation of function ``fn``."""
    label = f"{owner}.{fn.name}" if owner else fn.name
    args = fn.args
    params = args.posonlyargs + args.args + args.kwonlyargs
    if owner and params and params[0].arg in ("self", "cls") and not _is_static(fn):
        params = params[1:]
    params += [p for p in (args.vararg, args.kwarg) if p is not None]
    missing = [f"{label}({p.arg})" for p in params if p.annotation is None]
    if fn.returns is None:
        missing.append(f"{label} -> ?")
    return missing


def missing_annotations(source):
    """Every missing annotation of the public functions and methods of module ``source``."""
    tree = ast.parse(source)
    public = _public_names(tree)
    if public is None:
        return ["__all__ is missing"]
    functions = (ast.FunctionDef, ast.AsyncFunctionDef)
    missing = []
    for node in tree.body:
        if isinstance(node, functions) and node.name in public:
            missing += _unannotated(node)
        elif isinstance(node, ast.ClassDef) and node.name in public:
            for item in node.body:
                if isinstance(item, functions) and (not item.name.startswith("_")
                                                    or item.name == "__init__"):
                    missing += _unannotated(item, node.name)
    return missing


PLANTED = '''
__all__ = ["typed", "untyped", "Thing"]


def typed(x: float, *args: int, flag: bool = False, **kw: str) -> float:
    return x


def untyped(x, y: int = 1):
    return x


def _private(x):
    return x


class Thing:
    def __init__(self, a: int) -> None:
        self.a = a

    @property
    def size(self):
        return self.a

    @classmethod
    def make(cls, a: int) -> "Thing":
        return cls(a)

    def _helper(self, b):
        return b
'''


def test_the_checker_finds_a_planted_unannotated_function():
    assert missing_annotations(PLANTED) == ["untyped(x)", "untyped -> ?", "Thing.size -> ?"]


def test_the_checker_needs_all():
    assert missing_annotations("def f(x):\n    return x\n") == ["__all__ is missing"]


def test_every_module_is_annotated_or_excluded():
    # a new synth module must join ANNOTATED (or be excluded with a reason)
    modules = {path.stem for path in (ROOT / "synth").glob("*.py")} - {"__init__"}
    assert modules - set(ANNOTATED) - EXCLUDED - NOT_YET == set()
    assert not set(ANNOTATED) & NOT_YET


@pytest.mark.parametrize("module", ANNOTATED)
def test_public_api_is_annotated(module):
    source = (ROOT / "synth" / f"{module}.py").read_text(encoding="utf-8")
    assert missing_annotations(source) == []


def test_mypy_passes(tmp_path):
    command = [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy-cache"),
               "--no-error-summary", "-p", "synth"]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"mypy failed:\n{result.stdout}{result.stderr}"
