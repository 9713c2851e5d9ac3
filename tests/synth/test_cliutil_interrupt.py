"""A handled Ctrl-C exits 130, wherever it lands (``synth.cliutil.run_main``).

CPython records a KeyboardInterrupt that ends an ``exec()`` of a string as unhandled even when
the program catches it, and then kills itself with SIGINT at exit (status -2 to the parent
instead of the 130 the command returns).  ``run_main`` clears that record.  The interrupt is
raised inside ``exec()`` here, as a Ctrl-C landing while :mod:`dataclasses` builds a class does
(this is what made ``test_validate_signals`` fail about once in 25 runs), so the tests are
deterministic; the command runs under ``python -m`` like the signal tests.
"""

import os
import subprocess
import sys

import pytest
from project_modules import ROOT

from synth.cliutil import EXIT_SIGINT

COMMAND = '''
import argparse, sys
from synth import cliutil
if "--unfixed" in sys.argv:
    cliutil._forget_interrupt = lambda: None
def handler(args, out):
    exec("raise KeyboardInterrupt")  # as in dataclasses, namedtuple: code built as a string
sys.exit(cliutil.run_main("demo", handler, argparse.Namespace()))
'''


def _run(tmp_path, *flags):
    (tmp_path / "interrupted_command.py").write_text(COMMAND, encoding="utf-8")
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    env = dict(os.environ, PYTHONPATH=path)
    return subprocess.run([sys.executable, "-m", "interrupted_command", *flags], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=60)


def test_interrupt_inside_exec_exits_130(tmp_path):
    result = _run(tmp_path)
    assert result.returncode == EXIT_SIGINT, result.stderr
    assert result.stderr == "demo: interrupted (SIGINT); partial results were not written\n"


def test_without_the_reset_the_interpreter_kills_itself(tmp_path):
    # the control: shows that the test above can fail (on an interpreter with the behaviour)
    result = _run(tmp_path, "--unfixed")
    if result.returncode == EXIT_SIGINT:
        pytest.skip("this interpreter does not record a caught KeyboardInterrupt of exec()")
    assert result.returncode == -2, result.stderr
