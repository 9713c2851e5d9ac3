"""Exceptions raised by :mod:`sim_validate`.

They extend the hierarchy of :mod:`synth.exceptions`, so the command line maps them onto the
same exit statuses (2 for bad input, 3 when no certificate can be produced).
"""

from synth.exceptions import InputError, SynthError

__all__ = ["SimulationError", "ScenarioError", "ScheduleError", "SwitchingError",
           "DivergenceError"]


class SimulationError(SynthError):
    """Base class of the errors raised by :mod:`sim_validate`."""


class ScenarioError(InputError):
    """A scenario file or scenario value is invalid (exit status 2)."""


class ScheduleError(InputError):
    """A sampling schedule is invalid for the graph or the bounds (τ_m, τ_M) (exit status 2)."""


class SwitchingError(InputError):
    """A switching signal is invalid or violates the requested dwell-time bounds."""


class DivergenceError(SimulationError, RuntimeError):
    """A simulation diverged (non-finite or exploding states)."""
