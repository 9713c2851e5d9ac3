"""Pieces shared by the command lines of ``synth``, ``sim-validate`` and ``proofs-check``:
a parser whose errors are one line, argument types that refuse non-finite numbers, and the
top-level error handling that maps exceptions onto exit statuses."""

import argparse
import math
import os
import sys

from .exceptions import EXIT_INPUT, SynthError

__all__ = ["Parser", "finite_float", "positive_float", "positive_int", "nonnegative_int",
           "run_main"]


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
    try:
        return handler(args, sys.stdout)
    except SynthError as exc:
        print(f"{label}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an unexpected bug: one line unless SYNTH_DEBUG is set
        if os.environ.get("SYNTH_DEBUG"):
            raise
        print(f"{label}: internal error: {type(exc).__name__}: {exc} "
              "(set SYNTH_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1
