"""The local Dask cluster of a campaign, hosted in a process of its own.

``python -m synth.campaign_cluster WORKERS`` starts a ``LocalCluster`` of ``WORKERS``
single-threaded worker processes on the loopback interface, prints the scheduler's address on
one line of standard output, and runs until its standard input closes (the campaign is done,
or the process that started it died), then closes the cluster and exits.

:mod:`synth.campaign` starts it in a new session, so that a Ctrl-C at a terminal — a SIGINT to
the terminal's foreground process group — reaches the campaign but not the workers, which the
campaign then stops cleanly; on Linux the host also asks the kernel to SIGKILL it when its
parent dies (``PR_SET_PDEATHSIG``), and Dask's worker processes exit when their parent does,
so even a SIGKILLed campaign leaves no process behind.
"""

import logging
import signal
import sys

__all__ = ["main", "RETRIES", "QUIET"]

#: Times a task is rescheduled after the worker running it died (Dask's allowed-failures).
RETRIES = 3
#: The cluster's log level: above CRITICAL, so that its shutdown messages (a worker lost,
#: scattered data released) never reach a terminal; the campaign reports what matters itself.
QUIET = logging.CRITICAL + 10


def die_with_parent():
    """Ask the kernel to SIGKILL this process when its parent dies (Linux; elsewhere the
    closed standard input does it)."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # 1: SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    workers = int(argv[0])
    import dask
    from distributed import LocalCluster

    dask.config.set({"distributed.scheduler.allowed-failures": RETRIES})
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))   # closed by the finally below
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      host="127.0.0.1", dashboard_address="127.0.0.1:0",
                      silence_logs=QUIET) as cluster:
        print(cluster.scheduler_address, flush=True)
        sys.stdin.read()      # until the campaign closes it, or dies
    return 0


if __name__ == "__main__":  # pragma: no cover - run as a process by synth.campaign
    sys.exit(main())
