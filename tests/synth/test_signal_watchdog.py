"""SIGINT and SIGTERM end a command within ``SIGNAL_GRACE`` seconds even while its main thread
is held in native code (issue 26, item 5): real signals sent to real processes.

Python runs its signal handlers only between bytecodes of the main thread, so a command
inside a long LAPACK call or a Clarabel solve used to ignore SIGTERM until the call returned
(minutes on a large LMI).  :class:`synth.cliutil._Watchdog` learns of the signal at once
through the wakeup file descriptor and ends the process after the grace period.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from synth.cliutil import EXIT_SIGINT, EXIT_SIGTERM, SIGNAL_GRACE

#: A command whose main thread spends ~4 s per call in one LAPACK routine (measured: 3.9 s for
#: the eigenvalues of a 2500 x 2500 matrix with one BLAS thread), ten calls in a row: without
#: the watchdog a signal waits for the current call to return.
NATIVE = textwrap.dedent("""
    import sys
    import numpy as np
    from synth.cliutil import run_main

    def handler(args, out):
        a = np.random.default_rng(0).standard_normal((2500, 2500))
        print("started", file=sys.stderr, flush=True)
        for _ in range(10):
            np.linalg.eigvals(a)
        out.write("finished\\n")
        return 0

    sys.exit(run_main("native", handler, None))
""")
#: Seconds allowed beyond the grace for the process to be scheduled, print and exit on a
#: loaded CI machine (the grace itself is 1.5 s; one LAPACK call is ~4 s, ten are ~40 s).
SLACK = 2.0


def _start(code):
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    assert proc.stderr.readline().strip() == b"started"  # inside the native loop now
    time.sleep(0.5)
    return proc


@pytest.mark.parametrize("sig, status, word", [(signal.SIGTERM, EXIT_SIGTERM, "terminated"),
                                               (signal.SIGINT, EXIT_SIGINT, "interrupted")])
def test_signal_during_native_call_ends_within_grace(sig, status, word):
    proc = _start(NATIVE)
    sent = time.monotonic()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    elapsed = time.monotonic() - sent
    assert proc.returncode == status, err
    assert out == b""  # no partial output
    lines = err.decode().strip().splitlines()
    assert lines == [f"native: {word} ({signal.Signals(sig).name}); partial results were "
                     "not written"]
    assert elapsed < SIGNAL_GRACE + SLACK, elapsed


def test_a_command_that_finishes_is_not_ended():
    """The watchdog acts on signals only: a short native command runs to its end, status 0."""
    code = NATIVE.replace("range(10)", "range(1)")
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, env=env,
                          timeout=120)
    assert done.returncode == 0 and done.stdout == b"finished\n"


def test_synth_certify_stops_inside_a_solve(tmp_path):
    """The real command: ``synth certify`` with ``--max-tau-M`` on the 8-follower cyclic block
    of a random 10-follower digraph (the dense form, several seconds per Clarabel solve),
    terminated mid-search: status 143 and nothing on stdout."""
    import json

    from synth.graph import random_network

    graph = tmp_path / "g.json"
    graph.write_text(json.dumps(random_network(10, 2, 3).to_dict()))
    proc = subprocess.Popen([sys.executable, "-m", "synth.cli", "certify", str(graph),
                             "--theta", "8", "--lambda", "0.8", "--cbar", "1", "--tau-M",
                             "0.03", "--max-tau-M"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    time.sleep(6)  # imports, then the bisection's solves
    assert proc.poll() is None
    sent = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_SIGTERM and out == b"", err
    assert b"terminated (SIGTERM)" in err
    assert time.monotonic() - sent < SIGNAL_GRACE + SLACK
