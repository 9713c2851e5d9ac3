"""Pieces shared by the command lines of ``synth``, ``sim-validate`` and ``proofs-check``:
a parser whose errors are one line, argument types that refuse non-finite numbers, and the
top-level error handling that maps exceptions onto exit statuses."""

import argparse
import math
import os
import signal
import sys

from .exceptions import EXIT_INPUT, EXIT_NO_CERTIFICATE, SynthError

__all__ = ["Parser", "finite_float", "positive_float", "positive_int", "nonnegative_int",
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


def add_quiet(parser):
    """Add ``--quiet`` (no progress line on a terminal) to a sub-command's parser."""
    parser.add_argument("--quiet", "-q", action="store_true",
                        help="draw no progress line on stderr (drawn only on a terminal anyway)")


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are a single line (no usage dump), exit status 2."""

    def error(self, message):
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def finite_float(text):
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def positive_float(text):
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


def positive_int(text):
    """argparse type: an integer >= 1."""
    return _integer(text, 1)


def nonnegative_int(text):
    """argparse type: an integer >= 0."""
    return _integer(text, 0)


def run_main(prog, handler, args):
    """Run ``handler(args, sys.stdout)``; map errors onto one line and an exit status.

    :class:`~synth.exceptions.SynthError` gives its ``exit_code`` (2 bad input, 3 no
    certificate); a broken pipe is quiet; anything else is an internal error (exit 1) with a
    one-line message, unless ``SYNTH_DEBUG`` is set (then the traceback is shown).
    """
    command = getattr(args, "command", None)
    label = f"{prog} {command}" if command else prog
    previous = None
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread (a test calling main() from a thread)
        previous = None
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
        print(f"{label}: interrupted (SIGINT); partial results were not written", file=sys.stderr)
        return EXIT_SIGINT
    except Terminated:
        print(f"{label}: terminated (SIGTERM); partial results were not written", file=sys.stderr)
        return EXIT_SIGTERM
    except Exception as exc:  # an unexpected bug: one line unless SYNTH_DEBUG is set
        if os.environ.get("SYNTH_DEBUG"):
            raise
        print(f"{label}: internal error: {type(exc).__name__}: {exc} "
              "(set SYNTH_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
