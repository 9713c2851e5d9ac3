"""Directives that render the proof checker's registries, read from the code at build time.

``.. errata-list::``
    Every erratum of :data:`proofs_check.errata.ERRATA` (after the check modules have
    registered theirs): id, severity, thesis references, what the thesis states, the corrected
    statement, the evidence, the checks that verify the correction and the added condition.
``.. checks-table::``
    Every registered check of :mod:`proofs_check.registry`: id, kind, thesis references, title.
``.. proofs-list::``
    The checks that make up each theorem's proof (:data:`proofs_check.verdicts.PROOFS`).
``.. verdicts-list::``
    Each theorem's verdict per formula set, as ``synth`` prints it from the shipped table
    ``synth/data/verdicts.json`` (:func:`synth.guarantees.verdict_line`).

Nothing is run: the checks are listed, not executed.  The text is inserted as plain text and
literals (never parsed as reStructuredText), so the registry's wording cannot break the build.
"""

from docutils import nodes
from sphinx.util.docutils import SphinxDirective


def _literals(items):
    para = nodes.paragraph()
    for k, item in enumerate(items):
        if k:
            para += nodes.Text(", ")
        para += nodes.literal(text=str(item))
    if not items:
        para += nodes.Text("none")
    return para


def _field(name, body):
    item = nodes.field()
    item += nodes.field_name(text=name)
    content = nodes.field_body()
    content += body if isinstance(body, nodes.Node) else nodes.paragraph(text=str(body))
    item += content
    return item


def _checks():
    from proofs_check.registry import select

    return select()  # imports the check modules, which register their checks and errata


class ErrataList(SphinxDirective):
    def run(self):
        _checks()
        from proofs_check.errata import ERRATA

        out = nodes.definition_list()
        for e in ERRATA:
            item = nodes.definition_list_item()
            term = nodes.term()
            term += nodes.strong(text=e.id)
            term += nodes.Text(f" ({e.severity}) — {', '.join(e.refs)}")
            item += term
            fields = nodes.field_list()
            fields += _field("thesis", e.thesis)
            fields += _field("corrected", e.corrected)
            fields += _field("evidence", _literals(e.evidence))
            fields += _field("corrected by", _literals(e.corrected_by))
            if e.condition:
                fields += _field("condition", e.condition)
            if e.synth:
                fields += _field("changes in synth", _literals(e.synth))
            if e.guarantee:
                fields += _field("decides", e.guarantee)
            if e.note:
                fields += _field("note", e.note)
            definition = nodes.definition()
            definition += fields
            item += definition
            out += item
        return [out]


class ChecksTable(SphinxDirective):
    def run(self):
        checks = _checks()
        table = nodes.table()
        group = nodes.tgroup(cols=4)
        table += group
        for width in (18, 10, 22, 50):
            group += nodes.colspec(colwidth=width)
        head = nodes.thead()
        group += head
        body = nodes.tbody()
        group += body

        def row(cells, parent):
            r = nodes.row()
            for cell in cells:
                entry = nodes.entry()
                entry += cell if isinstance(cell, nodes.Node) else nodes.paragraph(text=cell)
                r += entry
            parent += r

        row(["id", "kind", "thesis references", "what it checks"], head)
        for c in checks:
            row([nodes.paragraph("", "", nodes.literal(text=c.id)), c.kind, ", ".join(c.refs),
                 c.title], body)
        return [table]


class ProofsList(SphinxDirective):
    def run(self):
        _checks()
        from proofs_check.verdicts import PROOFS

        out = nodes.definition_list()
        for theorem, ids in PROOFS.items():
            item = nodes.definition_list_item()
            item += nodes.term(text=f"{theorem} ({len(ids)} checks)")
            definition = nodes.definition()
            definition += _literals(ids)
            item += definition
            out += item
        return [out]


class VerdictsList(SphinxDirective):
    def run(self):
        _checks()
        from proofs_check.verdicts import FORMULA_SETS, PROOFS
        from synth.guarantees import guarantee, verdict_line

        out = nodes.bullet_list()
        for theorem in PROOFS:
            for formulas in FORMULA_SETS:
                item = nodes.list_item()
                item += nodes.paragraph(text=verdict_line(guarantee(theorem, formulas)))
                out += item
        return [out]


def setup(app):
    app.add_directive("errata-list", ErrataList)
    app.add_directive("checks-table", ChecksTable)
    app.add_directive("proofs-list", ProofsList)
    app.add_directive("verdicts-list", VerdictsList)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
