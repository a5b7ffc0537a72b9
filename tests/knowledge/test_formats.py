"""The committed JSON Schema, Markdown sections and generated bases."""

from __future__ import annotations

import json

import pytest

from opsynth.knowledge.documents import find_excerpt, parse_markdown
from opsynth.knowledge.files import SCHEMA_PATH, schema_text
from opsynth.knowledge.synthetic import ELEMENTS_PER_UNIT, generate_knowledge_base


def test_committed_schema_is_up_to_date() -> None:
    # regenerate with: python -c "from knowledge.files import write_schema; write_schema()"
    assert SCHEMA_PATH.read_text(encoding="utf-8") == schema_text()
    schema = json.loads(schema_text())
    assert "if" in schema["$defs"]["RuleFile"]["properties"]


MD = """# Title {#top}

intro

## 1 Pressure {#pressure}

The pressure rises when the feed
exceeds the consumption.

### 1.1 Unanchored

not citable

## 2 Level {#level}

```
## not a heading {#fake}
```
Level text.
"""


def test_sections_and_excerpts() -> None:
    doc = parse_markdown(MD)
    assert set(doc.sections) == {"top", "pressure", "level"}
    pressure = doc.sections["pressure"]
    assert pressure.title == "1 Pressure" and pressure.line == 5
    assert find_excerpt(pressure, "The pressure rises when the feed exceeds the consumption.") == 7
    assert find_excerpt(pressure, "exceeds the consumption.") == 8
    assert find_excerpt(pressure, "not citable") is None
    assert "fake" not in doc.sections


def test_duplicate_anchor() -> None:
    assert parse_markdown("## a {#x}\n\n## b {#x}\n").duplicate_anchors == (("x", 3),)


@pytest.mark.parametrize(("size", "topology"), [(100, "chain"), (100, "tree"), (1000, "chain")])
def test_generated_bases(size: int, topology: str) -> None:
    kb = generate_knowledge_base(size, topology)
    assert len(kb.elements) == size
    assert len(kb.controllers) == size // ELEMENTS_PER_UNIT
    assert all(r.citations for r in kb.rules)
