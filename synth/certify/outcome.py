"""The outcome of a certification: its status (:class:`CertificateStatus`) and record
(:class:`Certificate`), shared by every method of :mod:`synth.certify`."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

__all__ = ["CertificateStatus", "Certificate"]


class CertificateStatus(str, enum.Enum):
    """The outcome of a certification (the value is the text every report starts with).

    Only :attr:`CERTIFIED` means that the independent re-verification proved every condition;
    :attr:`MARGIN_BELOW_TOLERANCE` is the "could not decide" of a condition whose computed
    margin is positive but not above its rounding tolerance, and it is *not* certified.
    """

    CERTIFIED = "certified"
    #: The conditions have no solution, or a condition fails in the re-verification.
    NOT_CERTIFIED = "not certified"
    #: Every condition holds in floating point, but one with a margin at or below its
    #: re-verification tolerance (three-valued: undecided is never "certified").
    MARGIN_BELOW_TOLERANCE = "not certified (margin below tolerance)"
    #: The solver failed or returned an inaccurate status ("optimal_inaccurate" is not
    #: "optimal").
    SOLVER_FAILED = "not certified (solver failure)"

    def __str__(self) -> str:
        return self.value

    def message(self, detail: str = "") -> str:
        """The report text: the value, then ``": detail"`` when there is one."""
        return f"{self.value}: {detail}" if detail else self.value


#: cvxpy statuses that mean "the conditions have no solution" (not a solver failure); the
#: ``*_inaccurate`` ones are solver failures (not decided either way), like every other status.
_INFEASIBLE = ("infeasible", "unbounded")


def _solver_outcome(status: str) -> tuple[CertificateStatus, str]:
    """The outcome of a solve that did not return ``optimal``, with its report text."""
    kind = (CertificateStatus.NOT_CERTIFIED if status in _INFEASIBLE
            else CertificateStatus.SOLVER_FAILED)
    return kind, kind.message(f"solver status {status!r}")


@dataclass
class Certificate:
    """The outcome of one certification.

    Attributes
    ----------
    certified : bool
        True only when the solver returned ``optimal`` *and* the independent verification
        passed (``outcome is CertificateStatus.CERTIFIED``).
    method : str
    tau_M, tau_m, alpha : float
    margin : float or None
        The verified relative margin (min over the strict conditions of ``-λ_max/||·||``).
    status : str
        The report text: ``outcome``'s value, then why (e.g. ``"not certified: solver status
        'infeasible'"``).
    solve_seconds : float
    values : dict
        The verified decision variables (numpy arrays), as :func:`verify_values` checked them.
    mu : float or None
        The ``L2`` gain-type constant of the ultimate-bound certificate, when computed.
    outcome : CertificateStatus
        Derived from ``certified`` when not given.
    """

    certified: bool
    method: str
    tau_M: float
    tau_m: float
    alpha: float
    margin: float | None
    status: str
    solve_seconds: float
    values: dict[str, Any] = field(default_factory=dict, repr=False)
    mu: float | None = None
    outcome: CertificateStatus | None = None

    def __post_init__(self) -> None:
        if self.outcome is None:
            self.outcome = (CertificateStatus.CERTIFIED if self.certified
                            else CertificateStatus.NOT_CERTIFIED)
        if self.certified != (self.outcome is CertificateStatus.CERTIFIED):
            raise AssertionError("a certificate's flag and outcome disagree")  # internal

    def as_dict(self) -> dict[str, Any]:
        return {"certified": self.certified, "method": self.method, "tau_M": self.tau_M,
                "tau_m": self.tau_m, "alpha": self.alpha, "margin": self.margin,
                "status": self.status, "solve_seconds": self.solve_seconds}

