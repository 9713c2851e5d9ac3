"""Command-line interface ``proofs-check``.

``proofs-check [--only REF] [--json] [--evidence DIR] [--examples N] [--write-verdicts [FILE]]
[--quiet]``

Runs the machine checks of the thesis's proofs (all, or those whose id or thesis reference
matches REF, e.g. ``--only "(A.45)"`` or ``--only "Theorem 29"``) and prints a table: check id,
thesis references, kind, status, worst ratio or residual, a one-line detail; then the errata
the failing checks point to; then, on a full run, each theorem's verdict computed from the
checks (:mod:`proofs_check.verdicts`), compared with the table ``synth`` reads
(``--write-verdicts`` regenerates it).  Exit status 0 when every check is verified or its
refutation is explained by a registered erratum that lists it as evidence, and the verdict
table is current; 1 otherwise (an undecided check is never explained); 2 for bad arguments
(including an evidence
folder that cannot be created or written, refused before any check runs); 130 / 143 after
SIGINT / SIGTERM.  While the checks run, a progress line (the current check's id) is drawn on
standard error when it is a terminal, unless ``--quiet``.

With ``--json``, a non-finite ``value`` (an unbounded ratio) is written as the string
``"inf"``, ``"-inf"`` or ``"nan"``: JSON has no such numbers.
"""

import argparse
import math
import sys
from collections.abc import Mapping, Sequence

from synth.cliutil import Parser, add_quiet, positive_int, run_main
from synth.exceptions import EXIT_INPUT, InputError, InternalError
from synth.fileio import dumps_json
from synth.progress import progress_for

from .errata import Erratum
from .registration import REFUTED, VERIFIED, Check, CheckResult

__all__ = ["get_parser", "main", "summarize", "explained"]


_Parser = Parser
_count = positive_int


def get_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="proofs-check", description="Machine-check every step of the proofs "
                     "of Ajwad (2020) and list the errata.")
    parser.add_argument("--only", metavar="REF", help="only checks whose id or thesis reference "
                        "matches REF, e.g. '(A.45)', 'Lemma 16', 'Theorem 29'")
    parser.add_argument("--json", action="store_true", help="print {checks, errata} as JSON")
    parser.add_argument("--evidence", metavar="DIR", default="proofs-out/evidence",
                        help="where refuted trajectory checks save their trajectories")
    parser.add_argument("--examples", type=_count, default=200,
                        help="random instances per property-based check (default 200)")
    parser.add_argument("--seed", type=int, default=20201201, help="base seed")
    parser.add_argument("--write-verdicts", metavar="FILE", nargs="?", const="",
                        help="write the theorems' verdicts, computed from the checks, to FILE "
                        "(default: the table synth reads, synth/data/verdicts.json)")
    add_quiet(parser)
    return parser


def explained(check: Check, known: Mapping[str, Erratum]) -> bool:
    """Whether a refuted ``check`` is explained: its erratum is registered and lists the check
    in its evidence.  An undecided check is never explained."""
    result = _result(check)
    erratum = known.get(result.erratum) if result.erratum else None
    return (result.status == REFUTED and erratum is not None
            and check.id in erratum.evidence)


def summarize(checks: Sequence[Check]) -> tuple[bool, list[Check]]:
    """``(ok, unexplained)``: whether every check is verified or explained (see
    :func:`explained`); ``unexplained`` lists the others (refuted or undecided)."""
    from .errata import errata_by_id

    known = errata_by_id()
    unexplained = [c for c in checks if _result(c).status != VERIFIED
                   and not explained(c, known)]
    return not unexplained, unexplained


def _result(check: Check) -> CheckResult:
    """The result of a check that has run."""
    if check.result is None:
        raise InternalError(f"check {check.id} has not run")
    return check.result


def _value(v):
    if v is None:
        return "-"
    if isinstance(v, float) and (math.isinf(v) or math.isnan(v)):
        return str(v)
    return f"{v:.4g}"


def _json_value(v):
    """A check's value for JSON: non-finite floats as strings (JSON has no inf or NaN)."""
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``proofs-check`` and return the exit status."""
    args = get_parser().parse_args(argv)
    return run_main("proofs-check", _run, args)


def _run(args, out):
    from .context import Context, check_evidence_dir
    from .errata import consequences, errata_by_id
    from .registry import run_checks, select

    selected = select(args.only)
    if args.write_verdicts is not None and args.only is not None:
        print("proofs-check: error: --write-verdicts needs every check: drop --only",
              file=sys.stderr)
        return EXIT_INPUT
    if not selected:
        print(f"proofs-check: error: no check matches {args.only!r}", file=sys.stderr)
        return EXIT_INPUT
    # refused up front (exit 2), not as "undecided" checks after the simulations
    check_evidence_dir(args.evidence)
    ctx = Context(evidence_dir=args.evidence, seed=args.seed, examples=args.examples)
    with progress_for(args, "proofs-check", total=len(selected), unit="check") as progress:
        checks = run_checks(args.only, ctx, progress=progress)
    ok, unexplained = summarize(checks)
    verdicts, stale = _verdicts(args, checks)
    ok = ok and not stale
    known = errata_by_id()
    cited = {c.result.erratum for c in checks if c.result.erratum}
    cons = consequences(ctx)
    errata = [{"id": e.id, "refs": list(e.refs), "thesis": e.thesis,
               "corrected": e.corrected, "evidence": list(e.evidence),
               "severity": e.severity, "consequence": cons.get(e.id, "")}
              for e in known.values() if args.only is None or e.id in cited]
    if args.json:
        entries = [c.as_dict() for c in checks]
        for entry in entries:
            entry["value"] = _json_value(entry["value"])
        print(dumps_json({"checks": entries, "errata": errata, "verdicts": verdicts,
                          "stale_verdicts": [" / ".join(p) for p in stale], "ok": ok}),
              file=out)
    else:
        _table(checks, errata, unexplained, out)
        _verdict_lines(verdicts, stale, out)
    return 0 if ok else 1


def _verdicts(args, checks):
    """The theorems' verdicts computed from ``checks`` (None when only some checks ran) and
    the pairs where the table synth reads differs; writes the table when asked."""
    from .verdicts import compute_verdicts, stale_verdicts, write_verdicts

    if args.only is not None:
        return None, []
    verdicts = compute_verdicts(checks)
    if args.write_verdicts is not None:
        try:
            path = write_verdicts(verdicts, args.write_verdicts or None)
        except OSError as exc:
            raise InputError(f"{args.write_verdicts or 'the verdict table'}: cannot write "
                             f"({exc.strerror or exc})") from None
        print(f"proofs-check: verdicts written to {path}", file=sys.stderr)
        if not args.write_verdicts:
            from synth.guarantees import forget_table

            forget_table()
    return verdicts, stale_verdicts(verdicts)


def _verdict_lines(verdicts, stale, out):
    """The verdict of each theorem, printed by the formatter synth uses."""
    if verdicts is None:
        return
    from synth.guarantees import Guarantee, Status, verdict_line

    print("\nTheorems (verdicts computed from the checks above):", file=out)
    for theorem, per_set in verdicts.items():
        for formulas, v in per_set.items():
            g = Guarantee(theorem, formulas, Status(v["status"]), v["reason"],
                          tuple(v["errata"]), tuple(v["conditions"]))
            print("  " + verdict_line(g), file=out)
    if stale:
        print("\nSTALE: the verdict table synth reads differs for "
              + ", ".join(" / ".join(p) for p in stale)
              + "; regenerate it with proofs-check --write-verdicts", file=out)


def _table(checks, errata, unexplained, out):
    rows = [(c.id, " ".join(c.refs), c.kind, c.result.status, _value(c.result.value),
             (f"[{c.result.erratum}] " if c.result.erratum else "") + c.result.detail)
            for c in checks]
    widths = [max(len(r[k]) for r in rows + [("check", "refs", "kind", "status", "value", "")])
              for k in range(5)]
    widths[1] = min(widths[1], 36)
    head = ("check", "refs", "kind", "status", "value")
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)) + "  detail", file=out)
    for r in rows:
        refs = r[1] if len(r[1]) <= widths[1] else r[1][:widths[1] - 1] + "…"
        detail = r[5] if len(r[5]) <= 160 else r[5][:159] + "…"
        print("  ".join(x.ljust(w) for x, w in zip((r[0], refs, r[2], r[3], r[4]), widths))
              + "  " + detail, file=out)
    counts = {s: sum(c.result.status == s for c in checks) for s in ("verified", "refuted",
                                                                      "undecided")}
    print(f"\n{len(checks)} checks: {counts['verified']} verified, {counts['refuted']} refuted, "
          f"{counts['undecided']} undecided; {len(errata)} errata", file=out)
    for e in errata:
        print(f"  {e['id']} [{e['severity']}] {', '.join(e['refs'])}: {e['corrected']}", file=out)
        print(f"      consequence: {e['consequence']}", file=out)
    if unexplained:
        print("\nNOT EXPLAINED by the errata registry:", file=out)
        for c in unexplained:
            print(f"  {c.id}: {c.result.status}: {c.result.detail}", file=out)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
