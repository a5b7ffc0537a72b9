"""Load a knowledge base from YAML: parse with line marks, validate, lint, convert to dataclasses.

``load_knowledge_base`` raises ``KnowledgeError`` naming file and line of every problem;
``lint_knowledge_base`` returns the problems instead. Tags are checked against a set of known
tag names the caller passes (the CLI and service pass the paired simulator's signal table);
this package never imports the simulator.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from opsynth.knowledge.documents import ParsedDocument, find_excerpt, parse_markdown
from opsynth.knowledge.errors import KnowledgeError, LintIssue
from opsynth.knowledge.files import CitationFile, KnowledgeBaseFile
from opsynth.knowledge.lint import lint_model
from opsynth.knowledge.model import (
    Actuator,
    Citation,
    Constraint,
    Controller,
    DelayClass,
    Direction,
    Document,
    Effect,
    Element,
    ElementKind,
    EquipmentState,
    EquipmentStatus,
    KnowledgeBase,
    Malfunction,
    Manipulable,
    ManipulableKind,
    ModeCondition,
    Observability,
    PlannerSettings,
    Quantity,
    Rule,
    SourceRef,
    Symptom,
    Tag,
)

logger = logging.getLogger(__name__)

BASE_FILE = "base.yaml"
MAX_DOCUMENT_BYTES = 2_000_000  # a reference document is text, not a data dump

# The bounds of a base file, checked before anything is built from it (docs/service.md,
# "Limits"). YAML anchors and aliases are refused outright: with them a few hundred bytes
# expand to gigabytes; without them a document's size bounds its node count.
MAX_YAML_BYTES = 4_000_000  # bytes of base.yaml
MAX_YAML_NODES = 500_000  # scalars, sequences and mappings in base.yaml
MAX_YAML_DEPTH = 24  # nesting of sequences and mappings (a base needs about 6)
MAX_INTEGER = 2**31 - 1  # the planner's numbers are clingo's 32-bit integers
MAX_PLANNER_TIMEOUT_S = 300.0  # planner.timeout_s lies in (0, 300] s
MAX_COST = 1_000_000  # a manipulable's cost and a malfunction's prior lie in [0, 10^6]
Path_ = tuple[str | int, ...]

_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass
class LineMap:
    """1-based line of every mapping key and sequence item of a YAML document, by path."""

    lines: dict[Path_, int] = field(default_factory=dict)

    def line(self, path: Path_) -> int | None:
        """The line of ``path`` or of its nearest ancestor that has one."""
        for end in range(len(path), -1, -1):
            found = self.lines.get(tuple(path[:end]))
            if found is not None:
                return found
        return None


def bundled_bases() -> tuple[str, ...]:
    """Names of the knowledge bases shipped in ``knowledge/bases/``."""
    root = resources.files("opsynth.knowledge") / "bases"
    return tuple(sorted(p.name for p in root.iterdir() if p.is_dir() and (p / BASE_FILE).is_file()))


def resolve_base(name_or_path: str | Path) -> Path:
    """The base file for a bundled base name or a path (a directory or a YAML file)."""
    text = str(name_or_path)
    bundled = resources.files("opsynth.knowledge") / "bases" / text / BASE_FILE
    if "/" not in text and "\\" not in text and bundled.is_file():
        return Path(str(bundled))
    path = Path(text)
    if path.is_dir():
        path = path / BASE_FILE
    if path.is_file():
        return path
    known = ", ".join(bundled_bases())
    raise KnowledgeError(
        [
            LintIssue(
                "not-found",
                f"no bundled knowledge base named {text!r} (bundled: {known}) and no such file",
                text,
            )
        ]
    )


def _walk(node: yaml.Node, path: Path_, lines: LineMap, issues: list[LintIssue], file: str) -> None:
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for key_node, value_node in node.value:
            key = str(key_node.value)
            line = key_node.start_mark.line + 1
            if key in seen:
                issues.append(
                    LintIssue(
                        "duplicate-key",
                        f"key {key!r} repeats the key on line {seen[key]}",
                        file,
                        line,
                    )
                )
            seen[key] = line
            lines.lines[(*path, key)] = line
            _walk(value_node, (*path, key), lines, issues, file)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            lines.lines[(*path, index)] = item.start_mark.line + 1
            _walk(item, (*path, index), lines, issues, file)


def _bound_issues(text: str, file: str) -> list[LintIssue]:
    """The stream's events checked against the bounds above, before any node is built:
    no anchor or alias, at most MAX_YAML_NODES nodes, nesting at most MAX_YAML_DEPTH.
    Stops at the first problem. YAML syntax errors propagate (``yaml.YAMLError``)."""
    if len(text) > MAX_YAML_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_YAML_BYTES:
        return [
            LintIssue("yaml-too-large", f"the file is larger than {MAX_YAML_BYTES} bytes", file)
        ]
    depth = nodes = 0
    for event in yaml.parse(text, Loader=_Loader):
        line = event.start_mark.line + 1 if event.start_mark is not None else None
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
            return [
                LintIssue(
                    "yaml-alias",
                    "YAML anchors and aliases (&name, *name, <<) are not allowed in a "
                    "knowledge base: write each value out",
                    file,
                    line,
                )
            ]
        if isinstance(event, yaml.NodeEvent):
            nodes += 1
            if nodes > MAX_YAML_NODES:
                return [
                    LintIssue(
                        "yaml-too-large", f"more than {MAX_YAML_NODES} YAML nodes", file, line
                    )
                ]
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                return [
                    LintIssue(
                        "yaml-too-deep",
                        f"sequences and mappings nested deeper than {MAX_YAML_DEPTH} levels",
                        file,
                        line,
                    )
                ]
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1
    return []


def parse_yaml(text: str, file: str) -> tuple[Any, LineMap, list[LintIssue]]:
    """Parse YAML text into plain data plus a line map; syntax errors and documents past the
    bounds (anchors or aliases, too many nodes, too deep; see MAX_YAML_*) become issues."""
    lines = LineMap()
    issues: list[LintIssue] = []
    try:
        bounds = _bound_issues(text, file)
        if bounds:
            return None, lines, bounds
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        issues.append(LintIssue("yaml-syntax", f"{exc.problem or exc}", file, line))
        return None, lines, issues
    except yaml.YAMLError as exc:  # pragma: no cover - non-marked YAML errors are rare
        issues.append(LintIssue("yaml-syntax", str(exc), file, None))
        return None, lines, issues
    if node is not None:
        lines.lines[()] = node.start_mark.line + 1
        _walk(node, (), lines, issues, file)
    return data, lines, issues


def _number_issues(data: Any, lines: LineMap, file: str) -> list[LintIssue]:
    """Every number of the parsed file finite, every integer within +-MAX_INTEGER (walked
    without recursion; the nesting is bounded by the parser's MAX_YAML_DEPTH)."""
    issues: list[LintIssue] = []
    stack: list[tuple[Path_, Any]] = [((), data)]
    while stack:
        path, value = stack.pop()
        if isinstance(value, Mapping):
            stack.extend(((*path, str(k)), v) for k, v in value.items())
        elif isinstance(value, list):
            stack.extend(((*path, i), v) for i, v in enumerate(value))
        elif isinstance(value, bool):
            continue
        elif isinstance(value, float) and not math.isfinite(value):
            where = ".".join(str(p) for p in path) or "(top level)"
            issues.append(
                LintIssue(
                    "not-finite", f"{where}: {value} is not a finite number", file, lines.line(path)
                )
            )
        elif isinstance(value, int) and abs(value) > MAX_INTEGER:
            where = ".".join(str(p) for p in path) or "(top level)"
            issues.append(
                LintIssue(
                    "out-of-range",
                    f"{where}: integers lie within +-{MAX_INTEGER} (the planner's range)",
                    file,
                    lines.line(path),
                )
            )
    return sorted(issues, key=lambda i: (i.line or 0, i.message))


def _range_issues(model: KnowledgeBaseFile, lines: LineMap, file: str) -> list[LintIssue]:
    """The documented ranges the schema does not state (docs/service.md, "Limits")."""
    issues: list[LintIssue] = []

    def refuse(path: Path_, message: str) -> None:
        issues.append(LintIssue("out-of-range", message, file, lines.line(path)))

    if model.planner.timeout_s > MAX_PLANNER_TIMEOUT_S:
        refuse(
            ("planner", "timeout_s"),
            f"planner.timeout_s {model.planner.timeout_s:g} s: at most {MAX_PLANNER_TIMEOUT_S:g} s",
        )
    for i, m in enumerate(model.manipulables):
        if m.cost > MAX_COST:
            refuse(("manipulables", i, "cost"), f"manipulable {m.id}: cost at most {MAX_COST}")
    for i, f in enumerate(model.malfunctions):
        if f.prior > MAX_COST:
            refuse(("malfunctions", i, "prior"), f"malfunction {f.id}: prior at most {MAX_COST}")
    for i, t in enumerate(model.tags):
        lo, hi = t.span
        if not lo < hi:
            refuse(("tags", i, "span"), f"tag {t.tag}: span {list(t.span)} must be low < high")
        elif not lo <= t.normal <= hi:
            refuse(
                ("tags", i, "normal"),
                f"tag {t.tag}: normal {t.normal:g} lies outside its span {lo:g}..{hi:g}",
            )
    return issues


def _schema_issues(exc: ValidationError, lines: LineMap, file: str) -> list[LintIssue]:
    issues = []
    for error in exc.errors():
        loc = tuple(error["loc"])
        where = ".".join(str(p) for p in loc) or "(top level)"
        issues.append(LintIssue("schema", f"{where}: {error['msg']}", file, lines.line(loc)))
    return issues


def _read_documents(
    model: KnowledgeBaseFile,
    lines: LineMap,
    file: str,
    base_dir: Path | None,
    texts: Mapping[str, str] | None,
) -> tuple[dict[str, ParsedDocument], list[LintIssue]]:
    parsed: dict[str, ParsedDocument] = {}
    issues: list[LintIssue] = []
    for index, doc in enumerate(model.documents):
        text: str | None = None
        if texts is not None and doc.id in texts:
            text = texts[doc.id]
        elif base_dir is not None:
            target = (base_dir / doc.path).resolve()
            inside = target.is_relative_to(base_dir.resolve()) and not Path(doc.path).is_absolute()
            if not inside or (target.exists() and not target.is_file()):
                issues.append(
                    LintIssue(
                        "document-outside-base",
                        f"document {doc.id!r}: {doc.path} must be a file inside the base's folder",
                        file,
                        lines.line(("documents", index, "path")),
                    )
                )
                continue
            try:
                if target.stat().st_size > MAX_DOCUMENT_BYTES:
                    raise OSError(f"larger than {MAX_DOCUMENT_BYTES} bytes")
                text = target.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                issues.append(
                    LintIssue(
                        "document-unreadable",
                        f"document {doc.id!r}: cannot read {doc.path}: "
                        f"{getattr(exc, 'strerror', None) or exc}",
                        file,
                        lines.line(("documents", index, "path")),
                    )
                )
                continue
        if text is None:
            issues.append(
                LintIssue(
                    "document-unreadable",
                    f"document {doc.id!r}: no text given for {doc.path}",
                    file,
                    lines.line(("documents", index)),
                )
            )
            continue
        result = parse_markdown(text)
        doc_file = str(base_dir / doc.path) if base_dir is not None else doc.path
        for anchor, line in result.duplicate_anchors:
            issues.append(
                LintIssue("duplicate-anchor", f"section anchor {anchor!r} repeats", doc_file, line)
            )
        parsed[doc.id] = result
    return parsed, issues


def _citations(items: list[CitationFile], docs: dict[str, ParsedDocument]) -> tuple[Citation, ...]:
    out = []
    for c in items:
        section = docs[c.document].sections[c.section]
        out.append(
            Citation(
                document=c.document,
                section=c.section,
                excerpt=" ".join(c.excerpt.split()),
                line=find_excerpt(section, c.excerpt),
                section_title=section.title,
            )
        )
    return tuple(out)


def _convert(
    model: KnowledgeBaseFile,
    lines: LineMap,
    file: str,
    docs: dict[str, ParsedDocument],
) -> KnowledgeBase:
    tag_quantity = {t.tag: t.quantity for t in model.tags}
    documents = tuple(
        Document(d.id, d.title, d.path, dict(docs[d.id].sections)) for d in model.documents
    )
    manipulables = []
    for i, m in enumerate(model.manipulables):
        manipulables.append(
            Manipulable(
                id=m.id,
                kind=ManipulableKind(m.kind),
                description=m.description,
                tag=m.tag,
                quantity=tag_quantity.get(m.tag) if m.tag else None,
                controller=m.controller,
                range=m.range,
                max_step=m.max_step,
                unit=m.unit,
                requires_mode=m.requires_mode,
                cost=m.cost,
                citations=_citations(m.citations, docs),
                source=SourceRef(file, lines.line(("manipulables", i))),
            )
        )
    rules = []
    for i, r in enumerate(model.rules):
        rules.append(
            Rule(
                id=r.id,
                text=r.text,
                cause=Effect(r.if_.quantity, Direction(r.if_.direction)),
                effect=Effect(r.then.quantity, Direction(r.then.direction)),
                conditions=tuple(ModeCondition(c.controller, c.mode) for c in r.when),
                delay=DelayClass(r.delay),
                citations=_citations(r.citations, docs),
                source=SourceRef(file, lines.line(("rules", i))),
            )
        )
    malfunctions = []
    for i, f in enumerate(model.malfunctions):
        malfunctions.append(
            Malfunction(
                id=f.id,
                title=f.title,
                description=f.description,
                root=Effect(f.root.quantity, Direction(f.root.direction)),
                both_directions=f.both_directions,
                prior=f.prior,
                disables=tuple(f.disables),
                symptoms=tuple(Symptom(s.tag, Direction(s.direction)) for s in f.symptoms),
                holds=tuple(f.holds),
                citations=_citations(f.citations, docs),
                source=SourceRef(file, lines.line(("malfunctions", i))),
            )
        )
    p = model.planner
    return KnowledgeBase(
        name=model.name,
        title=model.title,
        version=model.version,
        format_version=model.format_version,
        paired_simulator=model.paired_simulator,
        path=file,
        description=model.description,
        documents=documents,
        elements=tuple(
            Element(e.id, ElementKind(e.kind), e.description, tuple(e.tags)) for e in model.elements
        ),
        quantities=tuple(
            Quantity(q.id, q.description, q.element, q.unit) for q in model.quantities
        ),
        tags=tuple(
            Tag(
                tag=t.tag,
                quantity=t.quantity,
                description=t.description,
                unit=t.unit,
                normal=t.normal,
                band=t.band,
                span=t.span,
                observability=Observability(t.observability),
                protected=t.protected,
                alarm_lo=t.alarm_lo,
                alarm_hi=t.alarm_hi,
                trip_lo=t.trip_lo,
                trip_hi=t.trip_hi,
            )
            for t in model.tags
        ),
        controllers=tuple(
            Controller(
                id=c.id,
                pv=c.pv,
                sv=c.sv,
                mv=c.mv,
                action=c.action,
                modes=tuple(c.modes),
                normal_mode=c.normal_mode,
                citations=_citations(c.citations, docs),
            )
            for c in model.controllers
        ),
        manipulables=tuple(manipulables),
        rules=tuple(rules),
        malfunctions=tuple(malfunctions),
        planner=PlannerSettings(p.max_path_length, p.max_steps, p.max_causes, p.timeout_s),
        actuators=tuple(
            Actuator(
                element=a.element,
                quantity=a.quantity,
                tag=a.tag,
                controller=a.controller,
                limits=a.limits or (_span(model, a.tag) if a.tag else None),
                tolerance=a.tolerance,
                citations=_citations(a.citations, docs),
            )
            for a in model.actuators
        ),
        equipment=tuple(
            EquipmentStatus(
                e.element, EquipmentState(e.state), e.note, _citations(e.citations, docs)
            )
            for e in model.equipment
        ),
        constraints=tuple(
            Constraint(c.tag, Direction(c.must_not), _citations(c.citations, docs))
            for c in model.constraints
        ),
    )


def _span(model: KnowledgeBaseFile, tag: str) -> tuple[float, float] | None:
    return next((t.span for t in model.tags if t.tag == tag), None)


def _analyse(
    data: Any,
    lines: LineMap,
    file: str,
    base_dir: Path | None,
    documents: Mapping[str, str] | None,
    known_tags: Collection[str] | None,
) -> tuple[list[LintIssue], KnowledgeBase | None]:
    if not isinstance(data, Mapping):
        return [LintIssue("schema", "the file must be a YAML mapping", file, lines.line(()))], None
    numbers = _number_issues(data, lines, file)
    if numbers:
        return numbers, None
    try:
        model = KnowledgeBaseFile.model_validate(data)
    except ValidationError as exc:
        return _schema_issues(exc, lines, file), None
    ranges = _range_issues(model, lines, file)
    if ranges:
        return ranges, None
    docs, issues = _read_documents(model, lines, file, base_dir, documents)
    issues.extend(lint_model(model, lines.line, file, docs, known_tags))
    if issues:
        return issues, None
    return [], _convert(model, lines, file, docs)


def _read(source: str | Path) -> tuple[Path, str]:
    path = resolve_base(source)
    try:
        if path.stat().st_size > MAX_YAML_BYTES:
            raise OSError(f"{path}: larger than {MAX_YAML_BYTES} bytes")
        return path, path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise KnowledgeError([LintIssue("unreadable", str(exc), str(path))]) from None


def paired_simulator(source: str | Path) -> str | None:
    """The ``paired_simulator`` a base declares, read without checking the rest (None if the
    file cannot be read or does not say)."""
    try:
        path, text = _read(source)
    except KnowledgeError:
        return None
    data, _lines, issues = parse_yaml(text, str(path))  # bounded like every other read
    if issues:
        return None
    value = data.get("paired_simulator") if isinstance(data, Mapping) else None
    return value if isinstance(value, str) else None


def lint_knowledge_base(
    source: str | Path, known_tags: Collection[str] | None = None
) -> tuple[LintIssue, ...]:
    """Every problem of the base at ``source`` (bundled name, directory or file); () if clean."""
    try:
        path, text = _read(source)
    except KnowledgeError as exc:
        return exc.issues
    data, lines, issues = parse_yaml(text, str(path))
    if any(i.code == "yaml-syntax" for i in issues):
        return tuple(issues)
    more, _ = _analyse(data, lines, str(path), path.parent, None, known_tags)
    return tuple(issues + more)


def load_knowledge_base(
    source: str | Path, known_tags: Collection[str] | None = None
) -> KnowledgeBase:
    """Load and check the base at ``source``; raises ``KnowledgeError`` with file and line."""
    path, text = _read(source)
    data, lines, issues = parse_yaml(text, str(path))
    if issues:
        raise KnowledgeError(issues)
    more, kb = _analyse(data, lines, str(path), path.parent, None, known_tags)
    if more or kb is None:
        raise KnowledgeError(more)
    logger.debug("loaded knowledge base %s from %s", kb.name, path)
    return kb


def knowledge_base_from_data(
    data: Mapping[str, Any],
    *,
    file: str = "<memory>",
    documents: Mapping[str, str] | None = None,
    base_dir: Path | None = None,
    known_tags: Collection[str] | None = None,
) -> KnowledgeBase:
    """Check and convert an in-memory base (generated bases); documents given as texts by id."""
    more, kb = _analyse(data, LineMap(), file, base_dir, documents, known_tags)
    if more or kb is None:
        raise KnowledgeError(more)
    return kb
