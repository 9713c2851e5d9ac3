"""Exceptions raised by :mod:`sim_validate`.

They extend the hierarchy of :mod:`synth.exceptions`, so the command line maps them onto the
same exit statuses (2 for bad input, 3 when no certificate can be produced or a run fails).
"""

from synth.exceptions import EXIT_NO_CERTIFICATE, InputError, SynthError

__all__ = ["SimulationError", "ScenarioError", "ScheduleError", "SwitchingError",
           "DivergenceError"]


class SimulationError(SynthError, RuntimeError):
    """A simulation or a campaign failed (a run diverged, a worker died, a result holds a
    non-finite number): exit status 3, a failed run."""

    exit_code = EXIT_NO_CERTIFICATE


class ScenarioError(InputError):
    """A scenario file or scenario value is invalid (exit status 2)."""


class ScheduleError(InputError):
    """A sampling schedule is invalid for the graph or the bounds (τ_m, τ_M) (exit status 2)."""


class SwitchingError(InputError):
    """A switching signal is invalid or violates the requested dwell-time bounds."""


class DivergenceError(SimulationError):
    """A simulation diverged (non-finite or exploding states)."""
