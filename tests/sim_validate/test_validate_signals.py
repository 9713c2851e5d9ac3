"""``sim-validate validate`` under real signals: SIGTERM, SIGINT, Ctrl-C and SIGKILL stop the
worker processes and leave none behind (issue #10, item 1; since issue 15 the workers are those
of the campaign's local Dask cluster, under its host process).

Each test starts the command in its own session (so the test can always clean up the whole
process group), waits until the worker processes exist (found through ``/proc``), signals the
parent and checks the exit status, the output and that no worker outlives the command.  The
time bounds are liveness bounds, not performance figures: the command stops its workers within
about 0.1 s on an idle machine; :data:`STOP_BOUND` is generous so that a loaded CI machine
does not make the tests flaky.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="needs Linux /proc to find the worker processes")

#: Seconds within which the command must exit after the signal (the issue asks for 2 s; 10 s
#: keeps the test robust on a loaded machine while still failing on the 17-47 s of the bug).
STOP_BOUND = 10.0

#: Seconds to wait for the workers to appear (imports, Theorem 24 and the LMI certificate run
#: before the workers start).
START_BOUND = 120.0

#: Enough runs that the command is still simulating when the signal arrives.
COMMAND = [sys.executable, "-m", "sim_validate.cli", "validate", "thesis-fig-2.3", "--theta",
           "13", "--lambda", "1.2", "--cbar", "1", "--tau-M", "0.1", "--runs", "4000",
           "--jobs", "2", "--json"]


def _stat(pid):
    """``(state, ppid, starttime)`` of ``pid`` from ``/proc/<pid>/stat``, or None."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    fields = text.rsplit(")", 1)[1].split()  # the command name may contain spaces
    return fields[0], int(fields[1]), int(fields[19])


def _children(pid):
    """``{child_pid: starttime}`` of the processes whose parent is ``pid``."""
    out = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            st = _stat(entry.name)
            if st is not None and st[1] == pid and st[0] != "Z":
                out[int(entry.name)] = st[2]
    return out


def _alive(pid, starttime):
    """True when ``pid`` is the same process as recorded and not a zombie (a zombie is dead)."""
    st = _stat(pid)
    return st is not None and st[0] != "Z" and st[2] == starttime


def _descendants(pid):
    """``{pid: starttime}`` of every live descendant of ``pid`` (children, their children...):
    the local Dask cluster of a campaign runs in a host process with the workers under it."""
    out, todo = {}, [pid]
    while todo:
        found = _children(todo.pop())
        out.update(found)
        todo.extend(found)
    return out


def _start_with_workers(workers=2):
    proc = subprocess.Popen(COMMAND, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    deadline = time.monotonic() + START_BOUND
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the command exited ({proc.returncode}) before its workers started: "
                        f"{err.decode()[-2000:]}")
        found = _descendants(proc.pid)
        if len(found) >= workers + 1:   # the cluster host and its workers
            return proc, found
        time.sleep(0.05)
    _kill_group(proc)
    pytest.fail(f"no {workers} worker processes after {START_BOUND} s")


def _kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def _survivors(workers, wait=5.0):
    """The workers still alive after up to ``wait`` seconds."""
    deadline = time.monotonic() + wait
    while True:
        alive = [pid for pid, start in workers.items() if _alive(pid, start)]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.05)


def _signal_and_wait(send, expected_status):
    proc, workers = _start_with_workers()
    try:
        sent = time.monotonic()
        send(proc)
        try:
            out, err = proc.communicate(timeout=STOP_BOUND)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the command did not exit within {STOP_BOUND} s of the signal")
        elapsed = time.monotonic() - sent
        assert proc.returncode == expected_status, err.decode()[-2000:]
        assert elapsed < STOP_BOUND
        survivors = _survivors(workers)
        assert survivors == [], f"worker processes outlived the command: {survivors}"
        return out, err.decode(), elapsed
    finally:
        _kill_group(proc)


def test_sigterm_to_parent_stops_workers_exit_143():
    out, err, _ = _signal_and_wait(lambda p: p.send_signal(signal.SIGTERM), 143)
    assert out == b""  # --json prints nothing partial
    assert "terminated (SIGTERM)" in err and "Traceback" not in err


def test_sigint_to_parent_stops_workers_exit_130():
    out, err, _ = _signal_and_wait(lambda p: p.send_signal(signal.SIGINT), 130)
    assert out == b""
    assert "interrupted (SIGINT)" in err and "Traceback" not in err


def test_ctrl_c_to_process_group_stops_workers_without_tracebacks():
    # Ctrl-C on a terminal sends SIGINT to every process of the foreground group: the workers
    # ignore it (no traceback each), the parent stops them
    out, err, _ = _signal_and_wait(lambda p: os.killpg(p.pid, signal.SIGINT), 130)
    assert out == b""
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert err.count("interrupted (SIGINT)") == 1


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux")
def test_sigkill_of_parent_leaves_no_orphan():
    # the parent cannot clean up after SIGKILL: the workers' PR_SET_PDEATHSIG does it
    proc, workers = _start_with_workers()
    try:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=STOP_BOUND)
        survivors = _survivors(workers, wait=STOP_BOUND)
        assert survivors == [], f"orphaned worker processes: {survivors}"
    finally:
        _kill_group(proc)
