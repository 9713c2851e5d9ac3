"""Writing result files safely: atomically, and never with NaN or Infinity in JSON.

Every file the three packages write goes through this module:

* :func:`atomic_open` / :func:`atomic_write_text` write into a
  temporary file in the destination's own folder and ``os.replace`` it onto the destination only
  when the whole content is written (same folder, so the rename is atomic on POSIX).  An
  exception or a signal in between leaves the destination as it was — the old file or nothing —
  and removes the temporary file.
* :func:`dumps_json` / :func:`write_json` serialise with ``allow_nan=False``: a NaN or an
  infinity in a result is a bug to surface, never a value to write (JSON has no such numbers).
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from .exceptions import InternalError

__all__ = ["atomic_open", "atomic_write_text", "dumps_json",
           "write_json", "TEMP_PREFIX"]

#: Prefix of the temporary files (hidden, so a folder listing during a write stays clean).
TEMP_PREFIX = ".tmp-"


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", encoding: str = "utf-8",
                newline: str | None = None) -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that it appears only complete (a context manager).

    Parameters
    ----------
    path : str or path-like
    mode : {"w", "wb"}
    encoding, newline : passed to :func:`open` in text mode.

    Yields
    ------
    file object
        Writes go to a temporary file beside ``path``; on a clean exit it is flushed, synced
        and renamed onto ``path``; on an exception it is removed and ``path`` is untouched.
    """
    if mode not in ("w", "wb"):
        raise InternalError(f"atomic_open writes whole files: mode 'w' or 'wb', not {mode!r}")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f"{TEMP_PREFIX}{path.name}.", dir=path.parent or ".")
    try:
        kwargs = {} if "b" in mode else {"encoding": encoding, "newline": newline}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_open`)."""
    with atomic_open(path, "w", encoding=encoding) as fh:
        fh.write(text)


def dumps_json(obj: Any, indent: int | None = 2, **kwargs: Any) -> str:
    """``json.dumps`` with ``allow_nan=False`` (raises ``ValueError`` on NaN or infinity)."""
    return json.dumps(obj, indent=indent, allow_nan=False, **kwargs)


def write_json(path: str | os.PathLike[str], obj: Any, indent: int | None = 2) -> None:
    """Write ``obj`` as JSON to ``path``, atomically and without NaN or infinity.

    The text is serialised first, so a value JSON cannot hold raises before anything is
    written.
    """
    atomic_write_text(path, dumps_json(obj, indent=indent) + "\n")
