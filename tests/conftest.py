"""Shared fixtures, and one BLAS thread for the whole suite.

Every test runs with one BLAS/OpenMP thread, in this process (threadpoolctl) and in every
command it starts (the environment variables, inherited), as campaign tasks already do
(:func:`synth.campaign.one_blas_thread`):

* a matrix product split over threads can round differently, so the suite's numbers would
  depend on the CI machine's core count (measured: ``attack`` on the default example finds
  growth rate -0.6147412 with 2 OpenBLAS threads, -0.6147407 with one, after 1057 and 1014
  evaluations); with one thread they depend on the CPU and the libraries only;
* the suite's problems are small: on 2 cores the whole suite used 1562 s of CPU in 1370 s
  with the default threads, 1091 s in 1143 s with one (the attack tests twice as fast).

Clarabel keeps its own threads (faer): with one, the dense spectral LMIs took twice as long.
"""

import os

import pytest
from threadpoolctl import threadpool_limits

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_variable] = "1"
#: Kept for the session (a threadpoolctl limit lasts while its object lives).
_ONE_BLAS_THREAD = threadpool_limits(limits=1)

from synth.examples import load_example  # noqa: E402 (after the thread settings)
from synth.theorem24 import theorem24  # noqa: E402


@pytest.fixture(scope="session")
def default_json():
    """``synth gains --json`` as a user runs it: one process of the installed console script
    (the README's first command), once per test session; stderr must stay empty (not a
    terminal: no progress line)."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    synth = Path(sys.executable).parent / "synth"
    cmd = [str(synth)] if synth.exists() else [sys.executable, "-m", "synth.cli"]
    proc = subprocess.run(cmd + ["gains", "--json"], capture_output=True, text=True,
                          check=False, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    return json.loads(proc.stdout)


@pytest.fixture(scope="session")
def fig23():
    """The default example network (Figure 2.3)."""
    return load_example("thesis-fig-2.3")


@pytest.fixture(scope="session")
def fig23_result(fig23):
    """Theorem 24 on the default example, tau_M = 0.1 s, delta0 = 0.0625 (the thesis's bound
    on the sinusoidal leader input 0.0625 sin(0.25 t))."""
    return theorem24(fig23, 0.1, tau_m=0.01, delta0=0.0625)


def _run_with_terminal_stderr(argv, timeout=600, cwd=None, env=None):
    """Run ``argv`` with stderr on a pseudo-terminal (as a user at a terminal sees it).

    The pseudo-terminal is read while the child runs (a full buffer would block it) and is given
    a size (a fresh one is 0 x 0).  The child runs in its own session and is killed, with its
    process group, if it outlives ``timeout``.

    Returns ``(returncode, stdout, stderr)`` as text; stdout is a pipe, stderr what the terminal
    received.
    """
    import fcntl
    import os
    import pty
    import select
    import signal
    import struct
    import subprocess
    import termios
    import time

    master, slave = pty.openpty()
    # a real terminal has a size (a fresh pty is 0 x 0): 24 rows, 120 columns
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL,
                            cwd=cwd, env=env, start_new_session=True)
    os.close(slave)
    chunks, deadline = [], time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.1)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # EIO: the child closed the terminal
                    break
                if not data:
                    break
                chunks.append(data)
            elif proc.poll() is not None:
                break
        out = proc.stdout.read().decode()
        code = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        os.close(master)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        proc.stdout.close()
    return code, out, b"".join(chunks).decode(errors="replace")


@pytest.fixture(scope="session")
def run_on_terminal():
    """A function ``run(argv, timeout=600, cwd=None, env=None) -> (returncode, stdout,
    terminal_stderr)`` (see :func:`_run_with_terminal_stderr`)."""
    return _run_with_terminal_stderr
