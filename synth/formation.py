r"""Formations in the certificates (Theorem 36): the reduction to the consensus loop.

The formation law (3.7) tracks ``x_0 + f_i`` with offsets ``f_i = [f_{i,r}; f_{i,v}]``,
``ḟ_{i,r} = f_{i,v}`` (3.3); it feeds the offsets' acceleration ``ḟ_{i,v}`` forward, and the
observers (3.5)–(3.6) of follower j's state add ``ḟ_{j,v}``.  In the coordinates
``x'_i = x_i - f_i``, ``x̂'_ij = x̂_ij - f_j`` (Appendix C, with the sign and index of (C.2)
corrected: erratum E-C.2, checked by ``proofs-check`` as ``formation.C-reduction``) the loop
(3.5)–(3.7) **is** the consensus loop (2.17)–(2.19) of the same graph and gains, for constant
and time-varying offsets alike: the formation error ``e_i = x'_i - x_0`` and the observer
errors ``x̂'_ij - x'_j = x̂_ij - x_j`` obey (2.17)–(2.19) with the same leader input ``u_0`` and
nothing else.  Hence every certificate of :func:`synth.certify.network.certify_network` — stability,
decay rate, largest ``τ_M``, the ultimate bound for ``||u_0|| <= δ_0`` — is a certificate of the
formation error, with the same numbers.  (The feedforward is what makes the offsets' derivatives
drop out; a law without it would leave ``-B ḟ_{i,v}`` as an input on every follower.)

:func:`parse_formation` reads the ``formation`` mapping of a scenario file (the schema of
``sim_validate``'s scenarios: ``kind: none | constant | circular``) and validates it against
the graph, which is all the certificate needs of it.  It is a deliberate second reader of that
schema (``synth`` may not import ``sim_validate``), tied to ``sim_validate.scenario`` by
``tests/synth/test_formation.py`` (the same kind, radius and rate on every embedded scenario).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import InputError

__all__ = ["FormationSpec", "parse_formation", "read_formation_file"]

#: Defaults of the rotating formation, as in ``sim_validate``'s scenario schema.
DEFAULT_RADIUS, DEFAULT_RATE = 1.0, 0.1


@dataclass
class FormationSpec:
    """A validated formation: its ``kind`` ({"none", "constant", "circular"}), the number of
    followers it is for, and a one-line ``description``."""

    kind: str
    followers: int
    description: str

    @property
    def time_varying(self) -> bool:
        return self.kind == "circular"


def _number(value, name, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where}{name} must be a finite number, got {value!r}")
    return float(value)


def parse_formation(spec: dict[str, Any] | None, N: int, where: str = "") -> FormationSpec:
    """A :class:`FormationSpec` from a scenario's ``formation`` mapping (None: no formation)."""
    if spec is None:
        return FormationSpec("none", N, "none")
    if not isinstance(spec, dict) or "kind" not in spec:
        raise InputError(f"{where}formation must be a mapping with a 'kind'")
    kind = spec["kind"]
    if kind == "none":
        return FormationSpec("none", N, "none")
    if kind == "constant":
        off = spec.get("offsets")
        try:
            arr = np.asarray(off, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.ndim != 2 or arr.shape[0] != N or not np.all(np.isfinite(arr)):
            shape = None if arr is None else arr.shape
            raise InputError(f"{where}formation.offsets must be {N} rows of finite numbers "
                             f"(one per follower), got shape {shape}")
        return FormationSpec("constant", N, f"constant ({N} x {arr.shape[1]} offsets)")
    if kind == "circular":
        radius = _number(spec.get("radius", DEFAULT_RADIUS), "formation.radius", where)
        rate = _number(spec.get("rate", DEFAULT_RATE), "formation.rate", where)
        if radius <= 0:
            raise InputError(f"{where}formation.radius must be > 0, got {radius!r}")
        phases = spec.get("phases")
        if phases is not None and (not isinstance(phases, list) or len(phases) != N):
            raise InputError(f"{where}formation.phases must list one phase per follower ({N})")
        return FormationSpec("circular", N, f"circular, radius {radius:g}, rate {rate:g} rad/s")
    raise InputError(f"{where}formation: unknown kind {kind!r} (valid: circular, constant, "
                     "none)")


def read_formation_file(path: str | Path, N: int) -> FormationSpec:
    """The formation of a scenario file (its ``formation`` mapping), or of a file holding only
    that mapping (a top-level ``kind``)."""
    from .graph import read_data_file

    path = Path(path)
    data = read_data_file(path, what="formation file")
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping with 'formation' or 'kind'")
    spec = data if "kind" in data else data.get("formation")
    if spec is None:
        raise InputError(f"{path}: no 'formation' section")
    return parse_formation(spec, N, where=f"{path}: ")
