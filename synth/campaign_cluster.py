"""The local Dask cluster of a campaign, hosted in a process of its own.

``python -m synth.campaign_cluster WORKERS [MODULE ...]`` starts a ``LocalCluster`` of
``WORKERS`` single-threaded worker processes on the loopback interface, prints the scheduler's
address on one line of standard output, and runs until its standard input closes (the
campaign is done, or the process that started it died), then closes the cluster and exits.

The worker processes are forked from a ``multiprocessing`` fork server, started first thing
with ``distributed`` and the ``MODULE`` s (the tasks' modules) to import: it imports them while
this process imports ``distributed`` and starts the scheduler, and each worker then starts
with everything imported (copy-on-write) instead of importing it again after a spawn, before
its first task.  The server is single-threaded when it forks, which makes the fork safe.

:mod:`synth.campaign` starts it in a new session, so that a Ctrl-C at a terminal — a SIGINT to
the terminal's foreground process group — reaches the campaign but not the workers, which the
campaign then stops cleanly; on Linux the host also asks the kernel to SIGKILL it when its
parent dies (``PR_SET_PDEATHSIG``), the fork server exits when this process does, and Dask's
worker processes exit when their nanny's process does, so even a SIGKILLed campaign leaves no
process behind.
"""

from __future__ import annotations

import logging
import signal
import sys
from collections.abc import Sequence

__all__ = ["main", "RETRIES", "QUIET", "LEAN"]

#: Times a task is rescheduled after the worker running it died (Dask's allowed-failures).
RETRIES = 3
#: The cluster's log level: above CRITICAL, so that its shutdown messages (a worker lost,
#: scattered data released) never reach a terminal; the campaign reports what matters itself.
QUIET = logging.CRITICAL + 10
#: Dask's periodic bookkeeping that a campaign of CPU-bound tasks on a few cores pays for and
#: never uses, switched off or slowed down on the scheduler, the nannies and the workers (the
#: nannies pass their configuration to the worker processes).  Measured on 1000 runs of the
#: default example on 2 workers (``benchmarks/bench_campaign.py``): 17.6 s with Dask's
#: defaults, 15.8 s without them; the statistical profiler alone, which samples every
#: worker's stack every 10 ms, took ~1.4 s of CPU per worker.
LEAN = {
    "distributed.worker.profile.enabled": False,      # profiles feed the dashboard only
    "distributed.scheduler.work-stealing": False,     # queued equal chunks need no stealing
    "distributed.admin.tick.interval": "1s",          # event-loop watchdog (20 ms): warnings
    "distributed.admin.system-monitor.interval": "2s",  # dashboard's CPU/memory plots
    "distributed.worker.memory.monitor-interval": "1s",  # a nanny still polls memory (100 ms)
}


def die_with_parent():
    """Ask the kernel to SIGKILL this process when its parent dies (Linux; elsewhere the
    closed standard input does it)."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # 1: SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def _start_forkserver(modules):
    """Start the fork server the workers are forked from, importing ``modules``."""
    import multiprocessing
    from multiprocessing import forkserver

    multiprocessing.get_context("forkserver").set_forkserver_preload(["distributed", *modules])
    forkserver.ensure_running()


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    workers = int(argv[0])
    _start_forkserver(argv[1:])
    import dask
    from distributed import LocalCluster

    dask.config.set({"distributed.scheduler.allowed-failures": RETRIES,
                     "distributed.worker.multiprocessing-method": "forkserver", **LEAN})
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))   # closed by the finally below
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      host="127.0.0.1", dashboard_address="127.0.0.1:0",
                      silence_logs=QUIET) as cluster:
        print(cluster.scheduler_address, flush=True)
        sys.stdin.read()      # until the campaign closes it, or dies
    return 0


if __name__ == "__main__":  # pragma: no cover - run as a process by synth.campaign
    sys.exit(main())
