"""Shared, cached inputs of the checks: the default example, its certificates, simulations."""

import os
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from synth.graph import Network

__all__ = ["Context", "DEFAULT_TAU_M", "DEFAULT_DELTA0", "check_evidence_dir"]

#: The default example's τ_M (Figure 2.3, §2.4.2).
DEFAULT_TAU_M = 0.1
#: The thesis's bound on its sinusoidal leader input 0.0625 sin(0.25 t).
DEFAULT_DELTA0 = 0.0625


class Context:
    """Expensive objects computed once per run of the checks.

    Parameters
    ----------
    evidence_dir : path, optional
        Where refuted trajectory checks save their trajectories (default
        ``proofs-out/evidence``); ``None`` keeps nothing on disk.
    seed : int
        Base seed of the random instances (every check derives its own stream from it).
    examples : int
        Number of random instances of each property-based check.
    """

    def __init__(self, evidence_dir: str | os.PathLike | None = "proofs-out/evidence",
                 seed: int = 20201201, examples: int = 200) -> None:
        self.evidence_dir = Path(evidence_dir) if evidence_dir is not None else None
        self.seed = seed
        self.examples = examples
        self._simulations: dict[Any, Any] = {}

    def rng(self, salt: object) -> np.random.Generator:
        """A reproducible generator for the check named ``salt``."""
        digest = sum((k + 1) * ord(ch) for k, ch in enumerate(str(salt)))
        return np.random.default_rng([self.seed, digest])

    @cached_property
    def network(self) -> Network:
        """The default example, the graph of Figure 2.3."""
        from synth.examples import load_example

        return load_example("thesis-fig-2.3")

    def theorem24(self, formulas: str, tau_M: float = DEFAULT_TAU_M,
                  delta0: float = DEFAULT_DELTA0) -> Any:
        """Theorem 24 on the default example with a formula set (cached)."""
        key = ("t24", formulas, tau_M, delta0)
        if key not in self._simulations:
            from synth.theorem24 import theorem24

            self._simulations[key] = theorem24(self.network, tau_M, delta0=delta0,
                                               formulas=formulas)
        return self._simulations[key]

    def simulate(self, key: object, scenario: Any, **kwargs: Any) -> Any:
        """``sim_validate.simulate.simulate(scenario)``, cached under ``key``."""
        if key not in self._simulations:
            from sim_validate.simulate import simulate

            self._simulations[key] = simulate(scenario, **kwargs)
        return self._simulations[key]

    def save_evidence(self, name: str, **arrays: Any) -> str:
        """Save arrays as ``<evidence_dir>/<name>.npz`` and return the path (or a note)."""
        if self.evidence_dir is None:
            return "(evidence not saved: no evidence directory)"
        from synth.fileio import atomic_open

        self.evidence_dir.mkdir(parents=True, exist_ok=True)
        path = self.evidence_dir / f"{name}.npz"
        # atomically: an interrupted run leaves the previous file or none, never a torn .npz
        with atomic_open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return str(path)


def check_evidence_dir(path: str | os.PathLike) -> None:
    """Refuse an evidence folder that cannot be created or written, before any check runs.

    Creates ``path`` (and its parents) if needed, then writes and removes a probe file in it:
    permissions, a read-only file system, or a regular file in the way all fail here, with a
    message naming the folder, instead of as "undecided" checks after the simulations.

    Raises
    ------
    synth.exceptions.InputError
        When the folder cannot be created or written (exit status 2 on the command line).
    """
    import tempfile

    from synth.exceptions import InputError

    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise InputError(f"--evidence {str(path)!r}: cannot create or write this folder "
                         f"({reason})") from exc
