"""Semantic checks of a knowledge base beyond the schema, each issue with file and line.

Codes: ``duplicate-id``, ``unknown-tag``, ``not-in-simulator``, ``unknown-quantity``,
``unknown-element``, ``unknown-controller``, ``unknown-mode``, ``unknown-rule``,
``missing-citation``, ``dangling-citation``, ``excerpt-not-found``, ``contradictory-rules``,
``duplicate-rule``, ``self-loop``, ``no-causal-path``, ``inconsistent-manipulable``,
``quantity-read-twice``.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable
from typing import Any

from opsynth.knowledge.documents import ParsedDocument, find_excerpt
from opsynth.knowledge.errors import LintIssue
from opsynth.knowledge.files import CitationFile, KnowledgeBaseFile

LineOf = Callable[[tuple[str | int, ...]], int | None]


class _Linter:
    def __init__(
        self,
        model: KnowledgeBaseFile,
        line_of: LineOf,
        file: str,
        docs: dict[str, ParsedDocument],
        known_tags: Collection[str] | None,
    ) -> None:
        self.m = model
        self.line_of = line_of
        self.file = file
        self.docs = docs
        self.known_tags = known_tags
        self.issues: list[LintIssue] = []
        self.tags = {t.tag for t in model.tags}
        self.quantities = {q.id for q in model.quantities}
        self.controllers = {c.id: c for c in model.controllers}

    def add(self, code: str, message: str, path: tuple[str | int, ...]) -> None:
        self.issues.append(LintIssue(code, message, self.file, self.line_of(path)))

    def run(self) -> list[LintIssue]:
        self.duplicates()
        self.tag_references()
        self.quantity_references()
        self.controller_checks()
        self.manipulable_checks()
        self.rule_checks()
        self.malfunction_checks()
        self.citation_checks()
        return self.issues

    # -- ids -------------------------------------------------------------------------------

    def duplicates(self) -> None:
        groups: list[tuple[str, Iterable[Any], str]] = [
            ("documents", self.m.documents, "id"),
            ("elements", self.m.elements, "id"),
            ("controllers", self.m.controllers, "id"),
            ("quantities", self.m.quantities, "id"),
            ("tags", self.m.tags, "tag"),
            ("manipulables", self.m.manipulables, "id"),
            ("rules", self.m.rules, "id"),
            ("malfunctions", self.m.malfunctions, "id"),
        ]
        for section, items, attr in groups:
            seen: dict[str, int] = {}
            for index, item in enumerate(items):
                key = getattr(item, attr)
                if key in seen:
                    first = self.line_of((section, seen[key]))
                    self.add(
                        "duplicate-id",
                        f"{section}: id {key!r} is already used (line {first})",
                        (section, index),
                    )
                else:
                    seen[key] = index

    # -- tags ------------------------------------------------------------------------------

    def need_tag(self, tag: str, path: tuple[str | int, ...], what: str) -> None:
        if tag not in self.tags:
            self.add("unknown-tag", f"{what}: unknown tag {tag!r} (not declared in tags)", path)

    def tag_references(self) -> None:
        for i, e in enumerate(self.m.elements):
            for j, tag in enumerate(e.tags):
                self.need_tag(tag, ("elements", i, "tags", j), f"element {e.id}")
        for i, c in enumerate(self.m.controllers):
            for attr in ("pv", "sv", "mv"):
                self.need_tag(getattr(c, attr), ("controllers", i, attr), f"controller {c.id}")
        for i, t in enumerate(self.m.tags):
            if self.known_tags is not None and t.tag not in self.known_tags:
                sim = self.m.paired_simulator or "the paired simulator"
                self.add(
                    "not-in-simulator",
                    f"tag {t.tag!r} is absent from the paired simulator {sim!r}",
                    ("tags", i, "tag"),
                )
        readers: dict[str, str] = {}
        for i, t in enumerate(self.m.tags):
            if t.quantity in readers:
                self.add(
                    "quantity-read-twice",
                    f"tag {t.tag!r}: quantity {t.quantity!r} is already read by "
                    f"{readers[t.quantity]!r}",
                    ("tags", i, "quantity"),
                )
            readers.setdefault(t.quantity, t.tag)

    # -- quantities --------------------------------------------------------------------------

    def need_quantity(self, q: str, path: tuple[str | int, ...], what: str) -> None:
        if q not in self.quantities:
            self.add("unknown-quantity", f"{what}: unknown quantity {q!r}", path)

    def quantity_references(self) -> None:
        elements = {e.id for e in self.m.elements}
        for i, q in enumerate(self.m.quantities):
            if q.element is not None and q.element not in elements:
                self.add(
                    "unknown-element",
                    f"quantity {q.id}: unknown element {q.element!r}",
                    ("quantities", i, "element"),
                )
        for i, t in enumerate(self.m.tags):
            self.need_quantity(t.quantity, ("tags", i, "quantity"), f"tag {t.tag}")

    # -- controllers and manipulables ---------------------------------------------------------

    def controller_checks(self) -> None:
        for i, c in enumerate(self.m.controllers):
            if c.normal_mode not in c.modes:
                self.add(
                    "unknown-mode",
                    f"controller {c.id}: normal_mode {c.normal_mode!r} is not one of {c.modes}",
                    ("controllers", i, "normal_mode"),
                )

    def manipulable_checks(self) -> None:
        tag_quantity = {t.tag: t.quantity for t in self.m.tags}
        causes = {r.if_.quantity for r in self.m.rules}
        conditioned = {c.controller for r in self.m.rules for c in r.when}
        for i, m in enumerate(self.m.manipulables):
            path: tuple[str | int, ...] = ("manipulables", i)
            ctrl = None
            if m.controller is not None:
                ctrl = self.controllers.get(m.controller)
                if ctrl is None:
                    self.add(
                        "unknown-controller",
                        f"manipulable {m.id}: unknown controller {m.controller!r}",
                        (*path, "controller"),
                    )
            if m.requires_mode is not None:
                if m.controller is None:
                    self.add(
                        "inconsistent-manipulable",
                        f"manipulable {m.id}: requires_mode needs a controller",
                        (*path, "requires_mode"),
                    )
                elif ctrl is not None and m.requires_mode not in ctrl.modes:
                    self.add(
                        "unknown-mode",
                        f"manipulable {m.id}: mode {m.requires_mode!r} is not one of "
                        f"{ctrl.id}'s modes {ctrl.modes}",
                        (*path, "requires_mode"),
                    )
            if m.range is not None and m.range[0] >= m.range[1]:
                self.add(
                    "inconsistent-manipulable",
                    f"manipulable {m.id}: range {list(m.range)} must be [low, high], low < high",
                    (*path, "range"),
                )
            if m.kind == "mode":
                if m.controller is None:
                    self.add(
                        "inconsistent-manipulable",
                        f"manipulable {m.id}: a mode switch needs a controller",
                        path,
                    )
                elif m.controller not in conditioned:
                    self.add(
                        "no-causal-path",
                        f"manipulable {m.id}: no rule depends on the mode of {m.controller}, "
                        "so switching it changes nothing",
                        path,
                    )
                continue
            if m.tag is None:
                self.add(
                    "inconsistent-manipulable", f"manipulable {m.id}: a {m.kind} needs a tag", path
                )
                continue
            self.need_tag(m.tag, (*path, "tag"), f"manipulable {m.id}")
            if ctrl is not None:
                expected = {"setpoint": ctrl.sv, "output": ctrl.mv}.get(m.kind)
                if expected is not None and expected != m.tag:
                    self.add(
                        "inconsistent-manipulable",
                        f"manipulable {m.id}: a {m.kind} of {ctrl.id} must move {expected}, "
                        f"not {m.tag}",
                        (*path, "tag"),
                    )
            quantity = tag_quantity.get(m.tag)
            if quantity is not None and quantity not in causes:
                self.add(
                    "no-causal-path",
                    f"manipulable {m.id}: no rule starts from its quantity {quantity!r}, "
                    "so moving it affects nothing",
                    path,
                )

    # -- rules -----------------------------------------------------------------------------

    def rule_checks(self) -> None:
        seen: dict[tuple[str, str, frozenset[tuple[str, str]]], tuple[int, str, int]] = {}
        for i, r in enumerate(self.m.rules):
            path: tuple[str | int, ...] = ("rules", i)
            self.need_quantity(r.if_.quantity, (*path, "if", "quantity"), f"rule {r.id}")
            self.need_quantity(r.then.quantity, (*path, "then", "quantity"), f"rule {r.id}")
            if r.if_.quantity == r.then.quantity:
                self.add("self-loop", f"rule {r.id}: cause and effect are the same quantity", path)
            for j, c in enumerate(r.when):
                ctrl = self.controllers.get(c.controller)
                if ctrl is None:
                    self.add(
                        "unknown-controller",
                        f"rule {r.id}: unknown controller {c.controller!r}",
                        (*path, "when", j, "controller"),
                    )
                elif c.mode not in ctrl.modes:
                    self.add(
                        "unknown-mode",
                        f"rule {r.id}: mode {c.mode!r} is not one of {ctrl.id}'s modes "
                        f"{ctrl.modes}",
                        (*path, "when", j, "mode"),
                    )
            if not r.citations:
                self.add(
                    "missing-citation", f"rule {r.id}: every rule needs at least one citation", path
                )
            sign = 1 if r.if_.direction == r.then.direction else -1
            key = (
                r.if_.quantity,
                r.then.quantity,
                frozenset((c.controller, c.mode) for c in r.when),
            )
            if key in seen:
                other_index, other_id, other_sign = seen[key]
                other_line = self.line_of(("rules", other_index))
                if other_sign != sign:
                    self.add(
                        "contradictory-rules",
                        f"rule {r.id} contradicts rule {other_id} (line {other_line}): same cause "
                        f"{r.if_.quantity!r}, effect {r.then.quantity!r} and conditions, "
                        "opposite direction",
                        path,
                    )
                else:
                    self.add(
                        "duplicate-rule",
                        f"rule {r.id} states the same influence as rule {other_id} "
                        f"(line {other_line}); add its citations there instead",
                        path,
                    )
            else:
                seen[key] = (i, r.id, sign)

    def malfunction_checks(self) -> None:
        rules = {r.id for r in self.m.rules}
        for i, f in enumerate(self.m.malfunctions):
            path: tuple[str | int, ...] = ("malfunctions", i)
            self.need_quantity(f.root.quantity, (*path, "root", "quantity"), f"malfunction {f.id}")
            for j, rid in enumerate(f.disables):
                if rid not in rules:
                    self.add(
                        "unknown-rule",
                        f"malfunction {f.id}: disables unknown rule {rid!r}",
                        (*path, "disables", j),
                    )
            for j, s in enumerate(f.symptoms):
                self.need_tag(s.tag, (*path, "symptoms", j, "tag"), f"malfunction {f.id}")

    # -- citations -------------------------------------------------------------------------

    def check_citation(self, c: CitationFile, path: tuple[str | int, ...], owner: str) -> None:
        doc = self.docs.get(c.document)
        declared = {d.id for d in self.m.documents}
        if c.document not in declared:
            self.add(
                "dangling-citation",
                f"{owner}: cites unknown document {c.document!r}",
                (*path, "document"),
            )
            return
        if doc is None:
            return  # unreadable document, reported already
        section = doc.sections.get(c.section)
        if section is None:
            self.add(
                "dangling-citation",
                f"{owner}: document {c.document!r} has no section {{#{c.section}}}",
                (*path, "section"),
            )
            return
        if find_excerpt(section, c.excerpt) is None:
            self.add(
                "excerpt-not-found",
                f"{owner}: excerpt {c.excerpt[:60]!r} does not occur in section "
                f"{{#{c.section}}} of {c.document!r}",
                (*path, "excerpt"),
            )

    def citation_checks(self) -> None:
        owners: list[tuple[str, Iterable[Any]]] = [
            ("rules", self.m.rules),
            ("controllers", self.m.controllers),
            ("manipulables", self.m.manipulables),
            ("malfunctions", self.m.malfunctions),
        ]
        for section, items in owners:
            for i, item in enumerate(items):
                for j, c in enumerate(item.citations):
                    self.check_citation(
                        c, (section, i, "citations", j), f"{section[:-1]} {item.id}"
                    )


def lint_model(
    model: KnowledgeBaseFile,
    line_of: LineOf,
    file: str,
    docs: dict[str, ParsedDocument],
    known_tags: Collection[str] | None = None,
) -> list[LintIssue]:
    """All semantic issues of a schema-valid base; ``docs`` are its parsed documents by id."""
    return _Linter(model, line_of, file, docs, known_tags).run()
