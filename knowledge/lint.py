"""Semantic checks of a knowledge base beyond the schema, each issue with file and line.

Codes: ``duplicate-id``, ``unknown-tag``, ``not-in-simulator``, ``unknown-quantity``,
``unknown-element``, ``unknown-controller``, ``unknown-mode``, ``unknown-rule``,
``missing-citation``, ``dangling-citation``, ``excerpt-not-found``, ``contradictory-rules``,
``duplicate-rule``, ``self-loop``, ``no-causal-path``, ``inconsistent-manipulable``,
``quantity-read-twice``, ``disagrees-with-simulator``; for format 2: ``needs-format-2`` (a
format-2 section in a version-1 file), ``inconsistent-actuator``.

The paired simulator's signal table comes in as plain data (``known_tags``): a collection of
tag names checks that every tag exists; a mapping tag -> signal (anything with the attributes
of :class:`PairedSignal`, such as the simulator's own ``Signal``) also checks every tag's unit,
normal value, span and limits, and every manipulable's range, rate limit and controller
against it. The service and the CLI pass the table; this package never imports ``simulator``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Iterable, Mapping
from typing import Any, Protocol

from opsynth.knowledge.documents import ParsedDocument, find_excerpt
from opsynth.knowledge.errors import LintIssue
from opsynth.knowledge.files import V2_SECTIONS, CitationFile, KnowledgeBaseFile

LineOf = Callable[[tuple[str | int, ...]], int | None]

LIMITS = ("alarm_lo", "alarm_hi", "trip_lo", "trip_hi")


class PairedSignal(Protocol):
    """What the linter reads of one tag of the paired simulator's signal table.

    Values in the tag's display unit; ``lo``/``hi`` the span; ``set_lo``/``set_hi`` the
    settable range and ``max_step`` the largest change per minute (None where not settable);
    ``kind`` one of measurement, setpoint, output, manual, hidden.
    """

    @property
    def unit(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def lo(self) -> float: ...
    @property
    def hi(self) -> float: ...
    @property
    def normal(self) -> float: ...
    @property
    def alarm_lo(self) -> float | None: ...
    @property
    def alarm_hi(self) -> float | None: ...
    @property
    def trip_lo(self) -> float | None: ...
    @property
    def trip_hi(self) -> float | None: ...
    @property
    def set_lo(self) -> float | None: ...
    @property
    def set_hi(self) -> float | None: ...
    @property
    def max_step(self) -> float | None: ...
    @property
    def controller(self) -> str | None: ...


KnownTags = Collection[str] | Mapping[str, PairedSignal]


def _same(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


class _Linter:
    def __init__(
        self,
        model: KnowledgeBaseFile,
        line_of: LineOf,
        file: str,
        docs: dict[str, ParsedDocument],
        known_tags: KnownTags | None,
    ) -> None:
        self.m = model
        self.line_of = line_of
        self.file = file
        self.docs = docs
        self.known_tags = known_tags
        self.signals: Mapping[str, PairedSignal] = (
            known_tags if isinstance(known_tags, Mapping) else {}
        )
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
        self.simulator_checks()
        self.format_2_checks()
        return self.issues

    # -- format 2: actuators, equipment states, one-sided constraints ---------------------------

    def format_2_checks(self) -> None:
        if self.m.format_version < 2:
            for section in V2_SECTIONS:
                if getattr(self.m, section):
                    self.add(
                        "needs-format-2",
                        f"{section}: this section needs format_version: 2",
                        (section,),
                    )
        elements = {e.id for e in self.m.elements}
        for i, a in enumerate(self.m.actuators):
            path: tuple[str | int, ...] = ("actuators", i)
            if a.element not in elements:
                self.add("unknown-element", f"actuator: unknown element {a.element!r}", path)
            self.need_quantity(a.quantity, (*path, "quantity"), f"actuator {a.element}")
            if a.tag is not None:
                self.need_tag(a.tag, (*path, "tag"), f"actuator {a.element}")
            if a.controller is not None and a.controller not in self.controllers:
                self.add(
                    "unknown-controller",
                    f"actuator {a.element}: unknown controller {a.controller!r}",
                    (*path, "controller"),
                )
            if a.limits is not None and not a.limits[0] < a.limits[1]:
                self.add(
                    "inconsistent-actuator",
                    f"actuator {a.element}: limits {a.limits} must be low < high",
                    (*path, "limits"),
                )
            if a.limits is None and a.tag is None:
                self.add(
                    "inconsistent-actuator",
                    f"actuator {a.element}: give limits or a tag whose span they are",
                    path,
                )
        for i, e in enumerate(self.m.equipment):
            if e.element not in elements:
                self.add(
                    "unknown-element",
                    f"equipment state: unknown element {e.element!r}",
                    ("equipment", i, "element"),
                )
        for i, c in enumerate(self.m.constraints):
            self.need_tag(c.tag, ("constraints", i, "tag"), "constraint")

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
            for j, tag in enumerate(f.holds):
                self.need_tag(tag, (*path, "holds", j), f"malfunction {f.id}")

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
            ("actuators", self.m.actuators),
            ("equipment", self.m.equipment),
            ("constraints", self.m.constraints),
        ]
        for section, items in owners:
            for i, item in enumerate(items):
                name = getattr(item, "id", None) or getattr(item, "element", None) or item.tag
                for j, c in enumerate(item.citations):
                    self.check_citation(c, (section, i, "citations", j), f"{section[:-1]} {name}")

    # -- the paired simulator's signal table -------------------------------------------------

    def disagree(self, message: str, path: tuple[str | int, ...]) -> None:
        sim = self.m.paired_simulator or "the paired simulator"
        self.add("disagrees-with-simulator", f"{message} (simulator {sim!r})", path)

    def simulator_checks(self) -> None:
        """Tags and manipulables against the signal table, when it was given as a mapping."""
        if not self.signals:
            return
        for i, t in enumerate(self.m.tags):
            sig = self.signals.get(t.tag)
            if sig is None:
                continue  # reported as not-in-simulator
            path: tuple[str | int, ...] = ("tags", i)
            if t.unit != sig.unit:
                self.disagree(
                    f"tag {t.tag}: unit {t.unit!r}, the simulator's is {sig.unit!r}",
                    (*path, "unit"),
                )
            if not _same(t.normal, sig.normal):
                self.disagree(
                    f"tag {t.tag}: normal {t.normal:g}, the simulator's is "
                    f"{sig.normal:g} {sig.unit}",
                    (*path, "normal"),
                )
            if not (_same(t.span[0], sig.lo) and _same(t.span[1], sig.hi)):
                self.disagree(
                    f"tag {t.tag}: span {list(t.span)}, the simulator's is "
                    f"[{sig.lo:g}, {sig.hi:g}] {sig.unit}",
                    (*path, "span"),
                )
            for limit in LIMITS:
                ours, theirs = getattr(t, limit), getattr(sig, limit)
                if not _same(ours, theirs):
                    self.disagree(
                        f"tag {t.tag}: {limit} {ours}, the simulator's is {theirs}", (*path, limit)
                    )
        for i, m in enumerate(self.m.manipulables):
            sig = self.signals.get(m.tag) if m.tag is not None else None
            if sig is None:
                continue
            self.manipulable_against(m.id, sig, ("manipulables", i), m)

    def manipulable_against(
        self, mid: str, sig: PairedSignal, path: tuple[str | int, ...], m: Any
    ) -> None:
        if sig.set_lo is None or sig.set_hi is None:
            self.disagree(
                f"manipulable {mid}: {m.tag} is not settable in the simulator", (*path, "tag")
            )
            return
        if str(sig.kind) != m.kind:
            self.disagree(
                f"manipulable {mid}: a {m.kind}, but the simulator's {m.tag} is a {sig.kind}",
                (*path, "kind"),
            )
        if (
            m.controller is not None
            and sig.controller is not None
            and m.controller != sig.controller
        ):
            self.disagree(
                f"manipulable {mid}: controller {m.controller}, the simulator's is "
                f"{sig.controller}",
                (*path, "controller"),
            )
        if m.unit is not None and m.unit != sig.unit:
            self.disagree(
                f"manipulable {mid}: unit {m.unit!r}, the simulator's is {sig.unit!r}",
                (*path, "unit"),
            )
        lo, hi = sig.set_lo, sig.set_hi
        if m.range is not None and (m.range[0] < lo - 1e-12 or m.range[1] > hi + 1e-12):
            self.disagree(
                f"manipulable {mid}: range {list(m.range)} {sig.unit} is outside the "
                f"simulator's settable range [{lo:g}, {hi:g}]",
                (*path, "range"),
            )
        step = sig.max_step
        if m.max_step is not None and step is not None and m.max_step > step * (1 + 1e-9):
            self.disagree(
                f"manipulable {mid}: max_step {m.max_step:g} {sig.unit} per minute is "
                f"more than the simulator's {step:g}",
                (*path, "max_step"),
            )


def lint_model(
    model: KnowledgeBaseFile,
    line_of: LineOf,
    file: str,
    docs: dict[str, ParsedDocument],
    known_tags: KnownTags | None = None,
) -> list[LintIssue]:
    """All semantic issues of a schema-valid base; ``docs`` are its parsed documents by id."""
    return _Linter(model, line_of, file, docs, known_tags).run()
