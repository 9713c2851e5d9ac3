"""Any sampled-data loop ``ẋ = A x + B K x(t_k)`` from a file (``synth certify|attack --loop``).

File form (JSON or YAML)::

    A: [[0, 1], [0, -0.1]]
    B: [[0], [0.1]]
    K: [[-3.75, -11.5]]
    tau_m: 0        # optional (the command line's --tau-m wins)
    tau_M: 1.7      # optional (the command line's --tau-M wins)
    clocks: {1: 1, 2: 2}   # optional: input channel (1..m) -> its sampling clock

Without ``clocks`` (or with every channel on one clock) the loop is sampled synchronously and is
written as :func:`synth.certify.loop.zoh_loop` (``z = x(t_k) - x``: the form of the published
benchmark figures).  With several clocks each input channel ``c`` holds its own sample,
``u_c = K_c x(t_k^{clock(c)})``: ``z_c = u_c - K_c x``, ``ẋ = (A + BK) x + B z``,
``ż = -K (A + BK) x - K B z``, and clock ``l`` resets the ``z_c`` of its channels.

Which method applies (:func:`applicability`): the Lyapunov–Krasovskii methods (jensen,
wirtinger, looped) certify every interval in ``(0, τ_M]`` whatever ``τ_m``, so they cannot apply
when ``A + BK`` is not Hurwitz (arbitrarily fast sampling then behaves like the unstable
continuous loop); looped needs at most :data:`synth.certify.lkf.VERTEX_LIMIT` clocks.  The clock
method and the lifted certificate (:mod:`synth.certify.lifted`) certify intervals in
``[τ_m, τ_M]`` —
the interval certificate an unstable continuous loop needs, with ``τ_m > 0`` — for a single
clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .certify import METHODS, VERTEX_LIMIT
from .certify.loop import SampledDataSystem, zoh_loop
from .exceptions import InputError
from .graph import read_data_file

__all__ = ["Loop", "read_loop_file", "parse_loop", "applicability", "LOOP_METHODS"]


@dataclass
class Loop:
    """A loop read from a file: its system, sampling bounds (None when absent) and source."""

    system: SampledDataSystem
    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    clock_of_channel: list
    tau_m: float | None
    tau_M: float | None
    source: str

    @property
    def clocks(self) -> int:
        return len(set(self.clock_of_channel))

    def as_dict(self) -> dict[str, Any]:
        return {"source": self.source, "states": int(self.A.shape[0]),
                "inputs": int(self.B.shape[1]), "clocks": self.clocks,
                "clock_of_channel": list(self.clock_of_channel),
                "closed_loop_hurwitz": closed_loop_hurwitz(self)}


def _matrix(data, key, where):
    if key not in data:
        raise InputError(f"{where}: missing '{key}'")
    try:
        M = np.array(data[key], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: '{key}' must be a matrix of numbers (a list of rows of "
                         "equal length)") from None
    if M.ndim == 1:
        M = M.reshape(1, -1) if key == "K" else M.reshape(-1, 1)
    if M.ndim != 2 or M.size == 0:
        raise InputError(f"{where}: '{key}' must be a non-empty matrix")
    bad = np.argwhere(~np.isfinite(M))
    if bad.size:
        i, j = (int(x) + 1 for x in bad[0])
        raise InputError(f"{where}: '{key}' entry ({i}, {j}) is not finite ({M[i - 1, j - 1]})")
    return M


def _bound(data, key, where):
    if key not in data or data[key] is None:
        return None
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise InputError(f"{where}: '{key}' must be a finite number, got {value!r}")
    return float(value)


def parse_loop(data: dict[str, Any], where: str = "loop") -> Loop:
    """Validate a loop's dictionary form and build its :class:`SampledDataSystem`."""
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a mapping with A, B, K")
    unknown = set(data) - {"A", "B", "K", "clocks", "tau_m", "tau_M", "name", "description"}
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(sorted(map(str, unknown)))}")
    A, B, K = (_matrix(data, key, where) for key in ("A", "B", "K"))
    n = A.shape[0]
    if A.shape != (n, n):
        raise InputError(f"{where}: A must be square, got {A.shape[0]} x {A.shape[1]}")
    if B.shape[0] != n:
        raise InputError(f"{where}: B has {B.shape[0]} rows but A is {n} x {n}")
    m = B.shape[1]
    if K.shape != (m, n):
        raise InputError(f"{where}: K must be {m} x {n} (inputs x states), got "
                         f"{K.shape[0]} x {K.shape[1]}")
    clock_of = _clocks(data.get("clocks"), m, where)
    tau_m, tau_M = _bound(data, "tau_m", where), _bound(data, "tau_M", where)
    if len(set(clock_of)) == 1:
        system = zoh_loop(A, B, K, name=str(data.get("name", where)))
    else:
        Acl = A + B @ K
        ids = sorted(set(clock_of))
        groups = [np.array([c for c in range(m) if clock_of[c] == k]) for k in ids]
        system = SampledDataSystem(Acl, B, -K @ Acl, -K @ B, np.zeros((n, 1)), groups,
                                   output_groups=[np.arange(n)],
                                   name=str(data.get("name", where)))
    return Loop(system, A, B, K, clock_of, tau_m, tau_M, where)


def _clocks(spec, m, where):
    if spec is None:
        return [1] * m
    if isinstance(spec, list):
        if len(spec) != m:
            raise InputError(f"{where}: 'clocks' lists {len(spec)} channels but B has {m} "
                             "input channels")
        spec = {c + 1: k for c, k in enumerate(spec)}
    if not isinstance(spec, dict):
        raise InputError(f"{where}: 'clocks' must map each input channel (1..{m}) to a clock")
    clock_of = [None] * m
    for channel, clock in spec.items():
        try:
            c = int(channel)
        except (TypeError, ValueError):
            raise InputError(f"{where}: 'clocks' names channel {channel!r}: not an integer") \
                from None
        if str(c) != str(channel).strip() or not 1 <= c <= m:
            raise InputError(f"{where}: 'clocks' names channel {channel!r}, but B has {m} input "
                             f"channels (1..{m})")
        if isinstance(clock, bool) or not isinstance(clock, int):
            raise InputError(f"{where}: 'clocks' channel {c}: the clock must be an integer, "
                             f"got {clock!r}")
        clock_of[c - 1] = clock
    missing = [c + 1 for c in range(m) if clock_of[c] is None]
    if missing:
        raise InputError(f"{where}: 'clocks' gives no clock for channel {missing[0]}")
    return clock_of


def read_loop_file(path: str | Path) -> Loop:
    """Read and validate a loop file (:func:`parse_loop`); errors name the file."""
    data = read_data_file(path, what="loop file")
    return parse_loop(data, where=str(path))


def closed_loop_hurwitz(loop):
    """``A + BK`` Hurwitz (every eigenvalue in the open left half-plane)."""
    return bool(np.linalg.eigvals(loop.A + loop.B @ loop.K).real.max() < 0)


#: The methods ``--loop`` runs: those of :mod:`synth.certify` and the lifted certificate
#: (:mod:`synth.certify.lifted`).
LOOP_METHODS = (*METHODS, "lifted")
#: The methods that certify intervals in ``[τ_m, τ_M]`` of a single clock.
INTERVAL_METHODS = ("clock", "lifted")


def applicability(loop: Loop, method: str, tau_m: float) -> tuple[bool, str]:
    """``(applies, reason)`` for one method of :data:`LOOP_METHODS` on ``loop``."""
    if method not in LOOP_METHODS:
        return False, f"unknown method {method!r}"
    if method in INTERVAL_METHODS:
        if loop.clocks != 1:
            return False, f"the {method} method needs one clock (this loop has {loop.clocks})"
        if not closed_loop_hurwitz(loop) and tau_m <= 0:
            return False, ("A + BK is not Hurwitz: an interval certificate needs tau_m > 0")
        return True, ""
    if not closed_loop_hurwitz(loop):
        return False, ("A + BK is not Hurwitz, so no certificate can cover arbitrarily short "
                       "intervals; only the clock and lifted methods (with tau_m > 0) apply")
    if method == "looped" and loop.clocks > VERTEX_LIMIT:
        return False, f"looped handles at most {VERTEX_LIMIT} clocks ({loop.clocks} here)"
    return True, ""
