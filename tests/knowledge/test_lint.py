"""Each lint rejection names the file and the line of the offending entry."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from opsynth.knowledge import KnowledgeError, lint_knowledge_base, load_knowledge_base, resolve_base
from opsynth.simulator.signals import SIGNALS_BY_TAG

SOURCE = resolve_base("vam-feed").parent


@pytest.fixture
def base(tmp_path: Path) -> Path:
    target = tmp_path / "vam-feed"
    shutil.copytree(SOURCE, target)
    return target


def edit(base: Path, old: str, new: str, count: int = 1) -> int:
    """Replace ``old`` in base.yaml; returns the 1-based line where it was."""
    path = base / "base.yaml"
    text = path.read_text()
    assert old in text, old
    line = text[: text.index(old)].count("\n") + 1
    path.write_text(text.replace(old, new, count))
    return line


def issues(base: Path, known=SIGNALS_BY_TAG):
    return lint_knowledge_base(base, known)


def only(base: Path, code: str, known=SIGNALS_BY_TAG):
    found = [i for i in issues(base, known) if i.code == code]
    assert found, [str(i) for i in issues(base, known)]
    return found[0]


def test_unknown_tag(base: Path) -> None:
    line = edit(
        base,
        "- {tag: LC130.MV, direction: up}\n      - {tag: LCV130.POS, direction: down}",
        "- {tag: FI131.PV, direction: up}\n      - {tag: LCV130.POS, direction: down}",
    )
    issue = only(base, "unknown-tag")
    assert issue.line == line and issue.file.endswith("base.yaml")
    assert "FI131.PV" in issue.message


def test_tag_absent_from_the_paired_simulator(base: Path) -> None:
    line = edit(base, "- {tag: TI130.PV, quantity", "- {tag: TI131.PV, quantity")
    edit(base, "tags: [TI130.PV]}", "tags: [TI131.PV]}")
    issue = only(base, "not-in-simulator")
    assert issue.line == line and "vam-feed-section" in issue.message
    assert not [i for i in issues(base, None) if i.code == "not-in-simulator"]


def test_duplicate_id(base: Path) -> None:
    line = edit(base, "  - id: R02\n", "  - id: R01\n")
    issue = only(base, "duplicate-id")
    assert issue.line == line and "R01" in issue.message


def test_missing_citation(base: Path) -> None:
    text = (base / "base.yaml").read_text()
    start = text.index("  - id: R03\n")
    cit = text.index("    citations:\n", start)
    end = text.index("  - id: R04\n")
    (base / "base.yaml").write_text(text[:cit] + text[end:])
    issue = only(base, "missing-citation")
    assert issue.line == text[:start].count("\n") + 1


def test_dangling_citation_document(base: Path) -> None:
    line = edit(
        base,
        '- {document: manual, section: instruments, excerpt: "FI101 reads',
        '- {document: handbook, section: instruments, excerpt: "FI101 reads',
    )
    issue = only(base, "dangling-citation")
    assert issue.line == line and "handbook" in issue.message


def test_dangling_citation_section(base: Path) -> None:
    line = edit(base, "section: steam-valve,", "section: steam-valves,")
    issue = only(base, "dangling-citation")
    assert issue.line == line and "steam-valves" in issue.message


def test_excerpt_not_found(base: Path) -> None:
    line = edit(
        base,
        'excerpt: "A hotter pool evaporates more acid."',
        'excerpt: "A hotter pool evaporates less acid."',
    )
    issue = only(base, "excerpt-not-found")
    assert issue.line == line


def test_excerpt_in_the_wrong_section(base: Path) -> None:
    line = edit(
        base,
        'section: heating, excerpt: "A hotter pool',
        'section: liquid-feed, excerpt: "A hotter pool',
    )
    assert only(base, "excerpt-not-found").line == line


R30 = (
    "  - id: R30\n"
    "    text: IF the acetic acid feed increases THEN the V130 temperature decreases\n"
    "    if: {quantity: hac_feed_flow, direction: up}\n"
    "    then: {quantity: v130_temperature, direction: down}"
)


def test_contradictory_rules(base: Path) -> None:
    line = edit(
        base,
        R30,
        R30.replace("V130 temperature decreases", "V130 level falls").replace(
            "v130_temperature", "v130_level"
        ),
    )
    issue = only(base, "contradictory-rules")
    assert issue.line == line and "R17" in issue.message


def test_same_influence_under_other_conditions_is_not_a_contradiction(base: Path) -> None:
    edit(
        base,
        R30,
        R30.replace("v130_temperature", "v130_level")
        + "\n    when: [{controller: LC130, mode: MAN}]",
    )
    assert not [i for i in issues(base) if i.code == "contradictory-rules"]


def test_manipulable_without_causal_path(base: Path) -> None:
    line = edit(
        base,
        "  - id: HV130.MV\n    kind: manual\n    tag: HV130.MV\n",
        "  - id: FI130.PV\n    kind: manual\n    tag: FI130.PV\n",
    )
    # FI130.PV's quantity hac_feed_flow has rules; make a tag whose quantity has none
    assert not [i for i in issues(base) if i.code == "no-causal-path"]
    edit(
        base,
        "  - id: FI130.PV\n    kind: manual\n    tag: FI130.PV\n",
        "  - id: FI101.PV\n    kind: manual\n    tag: FI101.PV\n",
    )
    issue = only(base, "no-causal-path")
    assert issue.line == line and "fi101_reading" in issue.message


def test_schema_error_has_a_line(base: Path) -> None:
    line = edit(
        base,
        "then: {quantity: fi101_reading, direction: up}",
        "then: {quantity: fi101_reading, direction: sideways}",
    )
    issue = only(base, "schema")
    assert issue.line == line and "direction" in issue.message


def test_yaml_syntax_error(base: Path) -> None:
    edit(base, "  - id: R05\n", "  - id: [R05\n")
    issue = only(base, "yaml-syntax")
    assert issue.line is not None


def test_duplicate_key(base: Path) -> None:
    line = edit(base, "    delay: slow\n", "    delay: slow\n    delay: fast\n")
    assert only(base, "duplicate-key").line == line + 1


def test_unreadable_document(base: Path) -> None:
    (base / "docs" / "seed-knowledge.md").unlink()
    issue = only(base, "document-unreadable")
    assert issue.line is not None and "seed" in issue.message


def test_unknown_rule_and_quantity(base: Path) -> None:
    edit(base, "disables: [R05]", "disables: [R99]")
    edit(base, "root: {quantity: fi101_error,", "root: {quantity: fi101_fault,")
    codes = {i.code for i in issues(base)}
    assert {"unknown-rule", "unknown-quantity"} <= codes


def test_loader_raises_with_file_and_line(base: Path) -> None:
    line = edit(base, "  - id: R02\n", "  - id: R01\n")
    with pytest.raises(KnowledgeError) as info:
        load_knowledge_base(base, SIGNALS_BY_TAG)
    assert info.value.line == line
    assert str(info.value).startswith(f"{base / 'base.yaml'}:{line}: duplicate-id")


def test_unknown_base_name() -> None:
    with pytest.raises(KnowledgeError, match="no bundled knowledge base named 'nope'"):
        load_knowledge_base("nope")


# --- the paired simulator's signal table (passed in as data) ---------------------------------


def disagreements(base: Path) -> list[str]:
    return [i.message for i in issues(base) if i.code == "disagrees-with-simulator"]


def test_bundled_base_agrees_with_the_signal_table(base: Path) -> None:
    assert disagreements(base) == []


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            "normal: 0.784, band: 0.005, span: [0.0, 1.5], protected: true, alarm_lo",
            "normal: 0.790, band: 0.005, span: [0.0, 1.5], protected: true, alarm_lo",
            "tag PC130.PV: normal 0.79, the simulator's is 0.784 MPaG",
        ),
        (
            "{tag: FI101.PV, quantity: fi101_reading, unit: kmol/h",
            "{tag: FI101.PV, quantity: fi101_reading, unit: t/h",
            "tag FI101.PV: unit 't/h', the simulator's is 'kmol/h'",
        ),
        (
            "span: [0.0, 300.0], alarm_lo: 60.0",
            "span: [0.0, 250.0], alarm_lo: 60.0",
            "tag FI130.PV: span [0.0, 250.0], the simulator's is [0, 300] kmol/h",
        ),
        (
            "alarm_lo: 20.0, alarm_hi: 80.0, trip_lo: 10.0, trip_hi: 90.0",
            "alarm_lo: 20.0, alarm_hi: 80.0, trip_lo: 10.0, trip_hi: 95.0",
            "tag LC130.PV: trip_hi 95.0, the simulator's is 90.0",
        ),
        (
            "    range: [0.50, 0.86]\n    max_step: 0.1",
            "    range: [0.50, 0.90]\n    max_step: 0.1",
            "manipulable PC130.SV: range [0.5, 0.9] MPaG is outside the simulator's settable "
            "range [0.5, 0.86]",
        ),
        (
            "    range: [20.0, 80.0]\n    max_step: 5.0",
            "    range: [20.0, 80.0]\n    max_step: 8.0",
            "manipulable LC130.SV: max_step 8 % per minute is more than the simulator's 5",
        ),
    ],
    ids=["normal", "unit", "span", "trip", "range", "max-step"],
)
def test_disagreement_with_the_signal_table_names_field_and_line(
    base: Path, old: str, new: str, expected: str
) -> None:
    line = edit(base, old, new)
    issue = only(base, "disagrees-with-simulator")
    assert expected in issue.message and "vam-feed-section" in issue.message
    assert issue.line is not None and line <= issue.line <= line + 1
    # with tag names only (no table), nothing is compared
    assert not [i for i in issues(base, set(SIGNALS_BY_TAG)) if i.code == issue.code]


def test_a_narrower_range_and_slower_step_than_the_simulator_are_fine(base: Path) -> None:
    edit(
        base,
        "    range: [0.50, 0.86]\n    max_step: 0.1",
        "    range: [0.60, 0.80]\n    max_step: 0.05",
    )
    assert disagreements(base) == []


def test_manipulable_on_a_tag_the_simulator_cannot_set(base: Path) -> None:
    edit(base, "    tag: HV130.MV\n", "    tag: TI130.PV\n")
    messages = disagreements(base)
    assert any("TI130.PV is not settable in the simulator" in m for m in messages), messages
