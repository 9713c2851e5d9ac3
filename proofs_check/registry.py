"""The registry of machine checks of the thesis's proofs.

A *check* is a function registered with :func:`check` under an id, the thesis references it
covers (written as in the thesis: ``"(A.13)"``, ``"Lemma 15"``, ``"Theorem 24"``) and its kind:

``symbolic``
    an identity or an exact solution decided by sympy;
``numeric``
    an inequality between matrices or vectors tested over random instances (hypothesis-style
    property search), reporting the worst ratio found;
``trajectory``
    a claimed (differential) inequality evaluated along simulated closed loops.

A check returns a :class:`CheckResult` whose status is three-valued — :data:`VERIFIED`,
:data:`REFUTED` or :data:`UNDECIDED` — and "could not decide" is never reported as verified.
A refuted check names the erratum (:mod:`proofs_check.errata`) that explains it, if any; it
is explained only when that erratum lists the check in its evidence, and an undecided check is
never explained: the command line exits non-zero on either.  The theorems' verdicts are computed
from these results by :mod:`proofs_check.verdicts`.
"""

from synth.progress import Progress

from .context import Context
from .registration import CHECKS, REFUTED, STATUSES, UNDECIDED, VERIFIED, Check, CheckResult, check

__all__ = ["VERIFIED", "REFUTED", "UNDECIDED", "STATUSES", "CheckResult", "Check", "check",
           "CHECKS", "run_checks", "select"]


def _matches(chk, only):
    if only is None:
        return True
    needle = only.strip()
    return needle == chk.id or any(needle == ref or needle in ref for ref in chk.refs) or \
        chk.id.startswith(needle)


def select(only: str | None = None) -> list[Check]:
    """The checks whose id or a reference matches ``only`` (all when ``None``)."""
    _load()
    return [c for c in CHECKS.values() if _matches(c, only)]


def run_checks(only: str | None = None, context: Context | None = None,
               progress: Progress | None = None) -> list[Check]:
    """Run the selected checks and return them (each with its ``result``).

    ``progress`` is a :class:`synth.progress.Progress` (or ``None`` for silence): it advances
    by one per check and shows the id of the check being run.
    """
    context = context or Context()
    selected = select(only)
    for chk in selected:
        if progress is not None:
            progress.status(chk.id)
        chk.run(context)
        if progress is not None:
            progress.update(1)
    return selected


def _load():
    # the modules holding the checks, imported when first needed (sympy and the simulations
    # are slow to import): importing one registers its checks.  They import
    # proofs_check.registration, never this module.
    from .checks import collision, lemmas, numeric, switching, symbolic, trajectories  # noqa: F401
