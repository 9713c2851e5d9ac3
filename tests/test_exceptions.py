"""Library code raises the package exceptions, so the command line maps every failure onto
its exit status (2 bad input, 3 not certified or a failed run, 1 a bug).

Parsed from the sources: no ``raise ValueError/RuntimeError/KeyError(...)`` of a
built-in is left in the three packages (each subclass of :class:`synth.exceptions.SynthError`
also subclasses the built-in, so callers catching the built-in still work).  Then a few
representative failures, called through the shared command-line wrapper, give their status.
"""

import ast

import pytest
from project_modules import ROOT, module_paths

from synth.cliutil import run_main
from synth.exceptions import EXIT_INPUT, EXIT_NO_CERTIFICATE, InternalError, SynthError

BUILTINS = {"ValueError", "RuntimeError", "KeyError"}


def _plain_raises():
    found = []
    for path in module_paths().values():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call) and \
                    isinstance(node.exc.func, ast.Name) and node.exc.func.id in BUILTINS:
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.exc.func.id}")
    return found


def test_no_plain_builtin_exceptions_are_raised():
    assert _plain_raises() == []


def _status(function):
    def handler(args, out):
        function()
        return 0
    return run_main("test", handler, None)


def test_statuses_through_the_cli_wrapper(capsys):
    from sim_validate.exceptions import SimulationError
    from sim_validate.simulate import simulate
    from synth.formulas import get_formula_set
    from synth.omega import select_omega

    assert _status(lambda: simulate(None, method="rk45")) == EXIT_INPUT
    assert "unknown method 'rk45'" in capsys.readouterr().err
    assert _status(lambda: get_formula_set("thesis")["k1"]({})) == EXIT_INPUT
    assert "formula k1 ('(A.13)',) needs" in capsys.readouterr().err
    assert _status(lambda: select_omega(None, method="nope")) == EXIT_INPUT

    def failed_run():
        raise SimulationError("worker process 1 exited with status -9")
    assert _status(failed_run) == EXIT_NO_CERTIFICATE

    def bug():
        raise InternalError("an interval left (tau_m, tau_M)")
    assert _status(bug) == 1
    assert "error: an interval left" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["InputError", "CertificateError", "InternalError"])
def test_every_package_exception_is_a_builtin_too(name):
    import synth.exceptions as exceptions

    cls = getattr(exceptions, name)
    assert issubclass(cls, SynthError) and issubclass(cls, (ValueError, RuntimeError))
