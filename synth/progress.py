"""Progress lines on a terminal for the long-running commands of the three CLIs.

One library draws every progress line of ``synth``, ``sim-validate`` and ``proofs-check``:
`tqdm <https://tqdm.github.io>`_.  A line is drawn on standard error only when standard error is
a terminal and the user did not pass ``--quiet``; otherwise nothing is written at all, so
redirected output, pipes, CI logs and ``--json`` consumers see no control characters.

Library functions never decide this themselves: they accept ``progress=None`` (a
:class:`Progress`, or ``None`` for silence) and call :meth:`Progress.update` /
:meth:`Progress.status`.  The command line builds the :class:`Progress` with
:func:`progress_for` from its ``--quiet`` flag.
"""

from __future__ import annotations

import os
import shutil
import sys
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:
    import argparse

__all__ = ["Progress", "progress_for", "is_terminal"]


def is_terminal(stream: IO[Any] | None = None) -> bool:
    """True when ``stream`` (default ``sys.stderr``) is an interactive terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


class Progress:
    """One progress line (a bar when ``total`` is known, a counter otherwise).

    Parameters
    ----------
    desc : str
        What is being done ("certify", "tau_M bisection", "runs").
    total : int, optional
        Number of steps, when known.
    unit : str
        Name of one step.
    enabled : bool, optional
        Draw the line (default: standard error is a terminal).
    stream : file-like, optional
        Where to draw (default ``sys.stderr``).

    Notes
    -----
    A disabled :class:`Progress` accepts every call and does nothing, so library code can call
    it unconditionally.
    """

    def __init__(self, desc: str, total: int | None = None, unit: str = "step",
                 enabled: bool | None = None, stream: IO[Any] | None = None) -> None:
        stream = sys.stderr if stream is None else stream
        self.enabled = is_terminal(stream) if enabled is None else bool(enabled)
        self.desc = desc
        self._bar = None
        if self.enabled:
            from tqdm import tqdm

            # a terminal that reports no size (a fresh pseudo-terminal) gets 80 columns, else
            # tqdm would draw a line of width 0; leave=False: the line disappears when the work
            # is done and the report follows; no monitor thread (worker processes fork)
            width = shutil.get_terminal_size((0, 0)).columns
            tqdm.monitor_interval = 0  # a class setting: no monitor thread
            self._bar = tqdm(total=total, desc=desc, unit=unit, file=stream, leave=False,
                             dynamic_ncols=width > 0, ncols=None if width > 0 else 80,
                             mininterval=0.1, disable=False,
                             ascii=os.environ.get("TERM") == "dumb")

    def update(self, n: int = 1, status: str | None = None) -> None:
        """Advance by ``n`` steps; optionally replace the status text."""
        if self._bar is not None:
            if status is not None:
                self._bar.set_postfix_str(status, refresh=False)
            self._bar.update(n)

    def status(self, text: str) -> None:
        """Show ``text`` after the counter (a bisection's bracket, the best candidate so far)."""
        if self._bar is not None:
            self._bar.set_postfix_str(text)

    def describe(self, desc: str) -> None:
        """Change what the line says is being done."""
        if self._bar is not None:
            self.desc = desc
            self._bar.set_description_str(desc)

    def close(self) -> None:
        """Remove the line."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def progress_for(args: argparse.Namespace, desc: str, total: int | None = None,
                 unit: str = "step") -> Progress:
    """The :class:`Progress` a command should draw: enabled when stderr is a terminal and
    ``args.quiet`` is not set (``args`` is the parsed command line)."""
    quiet = bool(getattr(args, "quiet", False))
    return Progress(desc, total=total, unit=unit, enabled=(not quiet) and is_terminal())
