"""Progress lines of ``synth``: drawn on a terminal's stderr, never elsewhere, off with --quiet
(issue 10, item 3: ``synth tune`` was silent for 200 s, ``synth certify`` for 29 s)."""

import subprocess
import sys
from pathlib import Path

SYNTH = str(Path(sys.executable).parent / "synth")
CERTIFY = [SYNTH, "certify", "thesis-fig-2.3", "--theta", "13", "--lambda", "1.2", "--cbar", "1",
           "--max-tau-M"]


def test_certify_bisection_shows_its_bracket(run_on_terminal):
    code, out, err = run_on_terminal(CERTIFY + ["--json"])
    assert code == 0 and out.startswith("{")
    assert "synth certify" in err and "tau_M in [" in err  # the bisection's bracket


def test_tune_shows_the_best_candidate(run_on_terminal):
    code, out, err = run_on_terminal([SYNTH, "tune", "thesis-fig-2.3", "--budget", "4"])
    assert code == 0 and "Tuned gains" in out
    assert "best certified:" in err and "candidate" in err


def test_quiet_on_a_terminal(run_on_terminal):
    code, out, err = run_on_terminal(CERTIFY + ["--quiet"])
    assert code == 0 and "CERTIFIED" in out
    assert err == ""


def test_silent_when_stderr_is_not_a_terminal():
    proc = subprocess.run(CERTIFY, capture_output=True, text=True, check=False, timeout=600)
    assert proc.returncode == 0 and proc.stderr == ""


def test_gains_progress_on_a_terminal(run_on_terminal):
    code, out, err = run_on_terminal([SYNTH, "gains", "--runs", "1", "--budget", "2"])
    assert code == 0 and out.startswith("synth gains: certified gains")
    assert "synth gains" in err and "tune" in err


def test_tiny_tau_M_is_bad_input_not_an_overflow():
    # issue 10, item 5: --tau-M 1e-300 exited 1 with "internal error: OverflowError"
    for argv in (["gains", "--tau-M", "1e-300", "--tau-m", "0"],
                 ["gains", "--tau-M", "1e-300", "--analytic-only"],
                 ["certify", "thesis-fig-2.3", "--theta", "1", "--lambda", "0.1", "--cbar", "1",
                  "--tau-M", "1e-300", "--tau-m", "0"],
                 ["tune", "thesis-fig-2.3", "--tau-M", "1e7"]):
        proc = subprocess.run([SYNTH, *argv], capture_output=True, text=True, check=False,
                              timeout=600)
        assert proc.returncode == 2, (argv, proc.stderr)
        assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
        assert "tau_M" in proc.stderr and "internal error" not in proc.stderr
