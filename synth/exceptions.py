"""Exceptions raised by :mod:`synth`.

The hierarchy maps onto outcomes, and the command-line interface maps each outcome onto an
exit status:

============================  ===========================================  ===========
exception                     meaning                                      exit status
============================  ===========================================  ===========
:class:`InputError`           bad user input (file, number, option)        2
:class:`GraphError`           a graph that is malformed or has no          2
                              spanning tree rooted at the leader
:class:`CertificateError`     no verified certificate could be produced    3
:class:`SolverError`          the solver failed or was inaccurate          3
:class:`VerificationError`    a solver result failed independent checks    3
:class:`InternalError`        an invariant the code guarantees was         1
                              violated (a bug: reported as internal
                              error)
============================  ===========================================  ===========

Every exception subclasses a built-in (``ValueError`` or ``RuntimeError``) so that callers who
do not know this package can still catch it.
"""

__all__ = [
    "SynthError",
    "InputError",
    "GraphError",
    "CertificateError",
    "SolverError",
    "VerificationError",
    "InternalError",
    "EXIT_INPUT",
    "EXIT_NO_CERTIFICATE",
]

#: Exit status for bad input (the same as :mod:`argparse` uses for bad options).
EXIT_INPUT = 2
#: Exit status when no verified certificate can be produced.
EXIT_NO_CERTIFICATE = 3


class SynthError(Exception):
    """Base class of every error raised by :mod:`synth`."""

    exit_code = 1


class InputError(SynthError, ValueError):
    """A value, option or file supplied by the user is invalid."""

    exit_code = EXIT_INPUT


class GraphError(InputError):
    """A communication graph is malformed or violates Assumption 19."""


class CertificateError(SynthError, RuntimeError):
    """No certificate (Ω, an LMI solution, a gain region) could be produced and verified."""

    exit_code = EXIT_NO_CERTIFICATE


class SolverError(CertificateError):
    """The numerical solver failed or returned an inaccurate status."""


class VerificationError(CertificateError):
    """A solver's answer failed the independent re-verification."""


class InternalError(SynthError, RuntimeError):
    """An invariant the code guarantees was violated: a bug, not a property of the input.

    The command line reports it as an internal error (exit status 1).
    """

    exit_code = 1
