"""Reference documents: Markdown sections with stable anchors, and finding excerpts in them.

A citable section starts with a heading that ends in an explicit anchor, for example
``## 3.2 Pressure control {#pressure-control}``; its text runs to the next heading of any
level. Excerpts are matched verbatim after collapsing runs of whitespace, so a sentence may
wrap across lines in the document.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from opsynth.knowledge.model import Section

_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*(?:\{#([A-Za-z0-9_.:-]+)\})?\s*$")


@dataclass(frozen=True)
class ParsedDocument:
    """The anchored sections of one document, plus anchors that occur twice (a lint error)."""

    sections: dict[str, Section]
    duplicate_anchors: tuple[tuple[str, int], ...]


def parse_markdown(text: str) -> ParsedDocument:
    """Split ``text`` into anchored sections (headings without an anchor are not citable)."""
    sections: dict[str, Section] = {}
    duplicates: list[tuple[str, int]] = []
    current: tuple[str, str, int, int] | None = None  # anchor, title, level, line
    body: list[str] = []
    in_fence = False

    def close() -> None:
        if current is None:
            return
        anchor, title, level, line = current
        if anchor in sections:
            duplicates.append((anchor, line))
            return
        sections[anchor] = Section(anchor, title, level, line, "\n".join(body))

    for number, raw in enumerate(text.splitlines(), start=1):
        if raw.lstrip().startswith("```"):
            in_fence = not in_fence
        match = None if in_fence else _HEADING.match(raw)
        if match:
            close()
            body = []
            anchor = match.group(3)
            current = (anchor, match.group(2), len(match.group(1)), number) if anchor else None
            continue
        if current is not None:
            body.append(raw)
    close()
    return ParsedDocument(sections, tuple(duplicates))


def normalize(text: str) -> str:
    """Collapse whitespace (the comparison used for excerpts)."""
    return " ".join(text.split())


def find_excerpt(section: Section, excerpt: str) -> int | None:
    """The 1-based document line where ``excerpt`` starts inside ``section``, or None."""
    wanted = normalize(excerpt)
    if not wanted:
        return None
    words: list[tuple[str, int]] = []
    for offset, text_line in enumerate(section.text.splitlines(), start=1):
        words.extend((w, section.line + offset) for w in text_line.split())
    joined = " ".join(w for w, _ in words)
    index = joined.find(wanted)
    if index < 0:
        return None
    position = 0
    for word, number in words:
        if position + len(word) > index:
            return number
        position += len(word) + 1
    return None  # pragma: no cover - index lies inside the joined text
