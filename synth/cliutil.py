"""Pieces shared by the command lines of ``synth``, ``sim-validate`` and ``proofs-check``:
a parser whose errors are one line, argument types that refuse non-finite numbers, and the
top-level error handling that maps exceptions onto exit statuses."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import NoReturn, TextIO

from .exceptions import EXIT_INPUT, EXIT_NO_CERTIFICATE, SynthError

__all__ = ["Parser", "add_engine_options", "add_campaign_options", "campaign_folder",
           "finite_float", "positive_float", "positive_int", "nonnegative_int",
           "run_main", "Terminated", "EXIT_SIGINT", "EXIT_SIGTERM", "add_quiet"]

#: Exit statuses after SIGINT and SIGTERM (128 + the signal number, as a shell reports them).
EXIT_SIGINT = 128 + signal.SIGINT
EXIT_SIGTERM = 128 + signal.SIGTERM


class Terminated(BaseException):
    """Raised in the main thread when the process receives SIGTERM (like KeyboardInterrupt
    for SIGINT), so that ``finally`` blocks and context managers stop worker processes and
    remove temporary files before the command exits with status 143."""


def _raise_terminated(signum, frame):
    raise Terminated()


#: Seconds the main thread is given to act on SIGINT or SIGTERM before :class:`_Watchdog` ends
#: the process itself (a native solve holds the main thread: Python runs its signal handlers
#: only between bytecodes of the main thread, so a handler could wait minutes for Clarabel).
SIGNAL_GRACE = 1.5


class _Watchdog:
    """Ends the process within :data:`SIGNAL_GRACE` seconds of SIGINT or SIGTERM, whatever the
    main thread is doing.

    CPython's C-level signal handler runs at once in whichever thread the kernel picks and
    writes the signal number to the wakeup file descriptor (:func:`signal.set_wakeup_fd`);
    the Python-level handler (KeyboardInterrupt, :class:`Terminated`) runs later, when the
    main thread next executes bytecode.  A daemon thread blocked on that descriptor (without
    the GIL) therefore learns of the signal at once even while the main thread sits in a native
    solve (Clarabel releases the GIL while it iterates).  It gives the main thread
    :data:`SIGNAL_GRACE` seconds to end the command through the usual path (its one-line
    message and status, ``finally`` blocks), then prints the same line, unless it was printed,
    and ends the process with ``os._exit(128 + signal)``: buffered output is dropped, never
    half-written (results are written atomically), and Dask's workers exit with their parent.
    """

    def __init__(self, label: str) -> None:
        self.label, self.handled = label, False
        self._read, self._write = os.pipe()
        os.set_blocking(self._write, False)
        self._previous = signal.set_wakeup_fd(self._write, warn_on_full_buffer=False)
        threading.Thread(target=self._watch, name="signal-watchdog", daemon=True).start()

    def _watch(self) -> None:
        while True:
            try:
                data = os.read(self._read, 1)
            except OSError:
                return
            if not data:
                return  # closed: the command ended
            if data[0] in (signal.SIGINT, signal.SIGTERM):
                time.sleep(SIGNAL_GRACE)
                if not self.handled:
                    name = "SIGINT" if data[0] == signal.SIGINT else "SIGTERM"
                    what = "interrupted" if data[0] == signal.SIGINT else "terminated"
                    os.write(2, f"{self.label}: {what} ({name}); partial results were not "
                                "written\n".encode())
                os._exit(128 + data[0])

    def close(self) -> None:
        signal.set_wakeup_fd(self._previous)
        os.close(self._write)  # the watching thread reads end-of-file and returns


def _forget_interrupt() -> None:
    """Clear CPython's record of an unhandled KeyboardInterrupt after the command handled one.

    CPython (seen on 3.11) records "a KeyboardInterrupt ended the code" whenever one ends an
    ``exec()`` of a *string*, even when a caller catches it, and at exit then kills the process
    with SIGINT (status -2) instead of returning the status it was given.  Such ``exec()`` calls
    are common: :mod:`dataclasses` and :func:`collections.namedtuple` build their methods that
    way, also inside a lazy import, so a Ctrl-C landing there made a handled interrupt exit -2
    instead of 130 under ``python -m`` (1 run in ~25 of ``sim-validate validate`` interrupted
    while it imported networkx).  The record is reset when an ``exec()`` of a string starts,
    so one that ends normally clears it.
    """
    exec("pass")  # resets the record (see above); runs no code of ours


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """Add ``--quiet`` (no progress line on a terminal) to a sub-command's parser."""
    parser.add_argument("--quiet", "-q", action="store_true",
                        help="draw no progress line on stderr (drawn only on a terminal anyway)")


def add_engine_options(parser: argparse.ArgumentParser, what: str = "tasks") -> None:
    """Add ``--jobs N`` and ``--scheduler ADDRESS``: where a campaign's tasks run
    (:class:`synth.campaign.Engine`)."""
    parser.add_argument("--jobs", type=positive_int, default=None, metavar="N",
                        help=f"worker processes of the local Dask cluster running the {what} "
                        "(default: all cores; 1: in this process, no cluster); the results do "
                        "not depend on N")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help=f"run the {what} on the Dask scheduler at ADDRESS instead "
                        "(default: $DASK_SCHEDULER_ADDRESS when set)")


def add_campaign_options(parser: argparse.ArgumentParser, what: str, writes: str) -> None:
    """:func:`add_engine_options` plus ``--out DIR`` / ``--resume DIR`` (see
    :func:`campaign_folder`); ``writes`` says what lands in DIR besides the rows."""
    add_engine_options(parser, what)
    parser.add_argument("--out", metavar="DIR", default=None,
                        help=f"a new or empty folder: one row per task streams to "
                        f"DIR/rows.csv as the {what} finish, then DIR/results.csv (sorted), "
                        f"{writes}")
    parser.add_argument("--resume", metavar="DIR", default=None,
                        help="continue the campaign in DIR with the same options (its rows "
                        "are kept)")


def campaign_folder(args: argparse.Namespace, what: str) -> str | None:
    """The folder ``--out`` or ``--resume`` names (None without either; not both)."""
    if args.out is not None and args.resume is not None:
        from .exceptions import InputError

        raise InputError(f"give --out DIR for a new {what} or --resume DIR to continue one, "
                         "not both")
    return args.resume if args.resume is not None else args.out


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are a single line (no usage dump), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0: {text!r}")
    return value


def _integer(text, minimum):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be >= {minimum}: {text!r}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _integer(text, 1)


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _integer(text, 0)


def run_main(prog: str, handler: Callable[[argparse.Namespace, TextIO], int],
             args: argparse.Namespace) -> int:
    """Run ``handler(args, sys.stdout)``; map errors onto one line and an exit status.

    :class:`~synth.exceptions.SynthError` gives its ``exit_code`` (2 bad input, 3 no
    certificate); a broken pipe is quiet; anything else is an internal error (exit 1) with a
    one-line message, unless ``SYNTH_DEBUG`` is set (then the traceback is shown).
    """
    command = getattr(args, "command", None)
    label = f"{prog} {command}" if command else prog
    with _signal_handling(label) as watchdog:
        return _run_handled(label, handler, args, watchdog)


@contextlib.contextmanager
def _signal_handling(label: str) -> Iterator[_Watchdog | None]:
    """SIGTERM raises :class:`Terminated` in the main thread, and a :class:`_Watchdog` ends the
    process if the main thread cannot act on a signal in time; both undone on exit (nothing
    is set up outside the main thread, e.g. a test calling ``main()`` from a thread)."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:
        yield None
        return
    watchdog = _Watchdog(label)
    try:
        yield watchdog
    finally:
        watchdog.close()
        signal.signal(signal.SIGTERM, previous)


def _run_handled(label, handler, args, watchdog):
    """The body of :func:`run_main`: each exception onto its line and status."""
    try:
        return handler(args, sys.stdout)
    except SynthError as exc:
        print(f"{label}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except (OverflowError, FloatingPointError) as exc:
        # a number left double precision: no result can be certified from it (exit 3), and
        # the inputs that cause it are refused up front where they can be named (exit 2)
        print(f"{label}: error: not certified: numerical overflow ({exc}); the inputs are "
              "outside the range this computation supports", file=sys.stderr)
        return EXIT_NO_CERTIFICATE
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        _forget_interrupt()
        _handled(watchdog)
        print(f"{label}: interrupted (SIGINT); partial results were not written", file=sys.stderr)
        return EXIT_SIGINT
    except Terminated:
        _handled(watchdog)
        print(f"{label}: terminated (SIGTERM); partial results were not written", file=sys.stderr)
        return EXIT_SIGTERM
    except Exception as exc:  # an unexpected bug: one line unless SYNTH_DEBUG is set
        if os.environ.get("SYNTH_DEBUG"):
            raise
        print(f"{label}: internal error: {type(exc).__name__}: {exc} "
              "(set SYNTH_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


def _handled(watchdog):
    """The main thread printed the signal's line: the watchdog does not print it again."""
    if watchdog is not None:
        watchdog.handled = True
