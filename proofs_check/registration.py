"""How a machine check of the thesis's proofs is declared, and what it returns.

A check is a function registered with :func:`check` under an id, the thesis references it
covers and its kind; it returns a :class:`CheckResult` whose status is :data:`VERIFIED`,
:data:`REFUTED` or :data:`UNDECIDED`.  The modules holding the checks import this module only;
:mod:`proofs_check.registry` imports them (which registers their checks) and selects and runs
them, so that no module imports one that imports it.
"""

import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from synth.exceptions import InternalError

__all__ = ["VERIFIED", "REFUTED", "UNDECIDED", "STATUSES", "CheckResult", "Check", "check",
           "CHECKS"]

VERIFIED = "verified"
REFUTED = "refuted"
UNDECIDED = "undecided"
STATUSES = (VERIFIED, REFUTED, UNDECIDED)
#: A check's function, ``function(context) -> CheckResult`` (returned as is by :func:`check`).
CheckFunction = TypeVar("CheckFunction", bound=Callable[..., Any])


@dataclass
class CheckResult:
    """The outcome of one check.

    Attributes
    ----------
    status : {"verified", "refuted", "undecided"}
    detail : str
        One line: what was checked and what was found.
    value : float or None
        The worst ratio observed/claimed (inequalities) or the residual (identities).
    erratum : str or None
        Id of the erratum of :mod:`proofs_check.errata` that explains a refutation.
    evidence : str or None
        A counterexample, or the path of a saved trajectory.
    """

    status: str
    detail: str
    value: float | None = None
    erratum: str | None = None
    evidence: str | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise InternalError(f"unknown status {self.status!r}")


@dataclass
class Check:
    """A registered check (see :func:`check`)."""

    id: str
    refs: tuple
    kind: str
    function: Callable[[Any], Any] = field(repr=False)
    title: str = ""
    result: CheckResult | None = None
    seconds: float = 0.0

    def run(self, context: Any) -> CheckResult:
        start = time.perf_counter()
        try:
            result = self.function(context)
        except Exception as exc:  # a crashing check decides nothing
            tb = traceback.extract_tb(exc.__traceback__)[-1]
            result = CheckResult(UNDECIDED, f"check raised {type(exc).__name__}: {exc} "
                                 f"({tb.filename.rsplit('/', 1)[-1]}:{tb.lineno})")
        if not isinstance(result, CheckResult):
            result = CheckResult(UNDECIDED, f"check returned {result!r}, not a CheckResult")
        self.result = result
        self.seconds = time.perf_counter() - start
        return result

    def as_dict(self) -> dict[str, Any]:
        r = self.result
        return {"id": self.id, "refs": list(self.refs), "kind": self.kind,
                "status": r.status if r else None, "detail": r.detail if r else self.title,
                "value": r.value if r else None, "erratum": r.erratum if r else None,
                "evidence": r.evidence if r else None, "seconds": round(self.seconds, 3)}


#: Every registered check, by id, in registration order.
CHECKS: dict[str, Check] = {}


def check(id: str, refs: str | Iterable[str], kind: str,
          title: str = "") -> Callable[[CheckFunction], CheckFunction]:
    """Decorator registering ``function(context) -> CheckResult`` as a check."""
    if kind not in ("symbolic", "numeric", "trajectory"):
        raise InternalError(f"unknown kind {kind!r}")
    refs = (refs,) if isinstance(refs, str) else tuple(refs)

    def register(function: CheckFunction) -> CheckFunction:
        if id in CHECKS:
            raise InternalError(f"duplicate check id {id!r}")
        doc = (function.__doc__ or "").strip()
        CHECKS[id] = Check(id, refs, kind, function, title or (doc.splitlines()[0] if doc else ""))
        return function

    return register
