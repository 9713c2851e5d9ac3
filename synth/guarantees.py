"""Which guarantees the checked proofs establish, per formula set.

The proof checker (``proofs-check``) decides every step of the thesis's proofs; this table
records its verdict on each theorem's *conclusion* so that reports never present a number whose
derivation does not hold.  The erratum ids refer to ``proofs_check.errata``.

======================  ====================================  ===================================
guarantee               formula set ``thesis`` (as printed)   formula set ``corrected``
======================  ====================================  ===================================
Theorem 24, (2.23)      not established for λ < 1 (E-A.45)    established
Theorem 29, (2.34)      not established (E-B.3, E-B.9,        established, with dwell time
                        E-B.13)                               τ_d >= τ_M
Theorem 36, (C.7)       as Theorem 24 (Appendix C reduces     established (as Theorem 24)
                        the formation loop to it)
Theorem 42 (collision)  not established (E-D.11)              not established (E-D.11)
======================  ====================================  ===================================
"""

from dataclasses import dataclass

__all__ = ["Guarantee", "guarantee"]


@dataclass(frozen=True)
class Guarantee:
    """Whether a theorem's conclusion is established, and why (erratum ids)."""

    theorem: str
    established: bool
    reason: str
    errata: tuple = ()

    def as_dict(self):
        return {"theorem": self.theorem, "established": self.established,
                "reason": self.reason, "errata": list(self.errata)}


def guarantee(theorem, formulas, lam=None):
    """The status of ``theorem`` ("Theorem 24", "Theorem 29", "Theorem 36", "Theorem 42")
    under formula set ``formulas`` (for Theorem 24 with the printed formulas, at gain ``lam``).
    """
    name = getattr(formulas, "name", formulas)
    if theorem == "Theorem 42":
        return Guarantee(theorem, False, "the proof of Theorem 42 does not establish collision "
                         "avoidance: (D.11) applies the bound (C.7) of the loop without repulsion "
                         "to the loop with repulsion", ("E-D.11",))
    if theorem in ("Theorem 24", "Theorem 36"):
        if name == "thesis" and (lam is None or lam < 1):
            return Guarantee(theorem, False, "the bound (2.23) as printed needs lambda >= 1 in "
                             "Step 6 ((A.45))", ("E-A.45",))
        return Guarantee(theorem, True, "every step checked; corrected constants "
                         "(E-A.39, E-step5-k, E-A.45)" if name != "thesis" else
                         "lambda >= 1: Step 6 holds as printed")
    if theorem == "Theorem 29":
        if name == "thesis":
            return Guarantee(theorem, False, "the ADT threshold (2.34) as printed does not follow "
                             "from Appendix B", ("E-B.3", "E-B.9", "E-B.13"))
        return Guarantee(theorem, True, "established with the corrected threshold and a dwell "
                         "time of at least tau_M (E-B.3, E-B.9, E-B.13)")
    raise ValueError(f"unknown theorem {theorem!r} (valid: Theorem 24, 29, 36, 42)")
