"""The typed public API of the three packages (issue 16, "typed public API").

* Every public function and method of every module of ``synth``, ``sim_validate`` and
  ``proofs_check`` but those listed in ``NOT_YET`` (the names in the module's ``__all__``, and
  the public methods and properties of the classes listed there) annotates all its parameters
  (``self`` and ``cls`` excepted) and its return type.  The check reads the sources with
  :mod:`ast`; a planted unannotated function shows that it can fail.
* ``mypy`` passes on the packages of ``MYPY_PACKAGES`` with the configuration of
  ``pyproject.toml`` (``[tool.mypy]``).
"""

import ast
import subprocess
import sys

import pytest
from project_modules import ROOT, module_paths

#: Modules whose public API is not annotated yet (issue 16, still open), one per line: delete a
#: module's line when it is done.
NOT_YET: set[str] = set()
#: The packages ``mypy`` checks (with ``-p``).
MYPY_PACKAGES = ("synth", "sim_validate", "proofs_check")
MODULES = module_paths()
ANNOTATED = sorted(set(MODULES) - NOT_YET)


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
    functions = (ast.FunctionDef, ast.AsyncFunctionDef)
    if public is None:
        # a module that defines nothing public (a package's re-exports) needs no __all__
        defines = any(isinstance(node, (*functions, ast.ClassDef)) and not node.name.startswith("_")
                      for node in tree.body)
        return ["__all__ is missing"] if defines else []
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


def test_the_checker_lets_a_package_of_re_exports_go_without_all():
    assert missing_annotations('"""Re-exports."""\nfrom .a import b\n') == []


def test_not_yet_names_only_existing_modules():
    # a module renamed or moved must carry its NOT_YET line with it
    assert NOT_YET - set(MODULES) == set()


@pytest.mark.parametrize("module", ANNOTATED)
def test_public_api_is_annotated(module):
    source = MODULES[module].read_text(encoding="utf-8")
    assert missing_annotations(source) == []


def test_mypy_passes(tmp_path):
    command = [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy-cache"),
               "--no-error-summary"]
    for package in MYPY_PACKAGES:
        command += ["-p", package]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"mypy failed:\n{result.stdout}{result.stderr}"
