"""The bundled vam-feed base agrees with the simulator it is paired with."""

from __future__ import annotations

import pytest

from opsynth.knowledge import bundled_bases, lint_knowledge_base, load_knowledge_base
from opsynth.simulator.signals import SIGNALS_BY_TAG

SEED_RULES = {  # the three rules of the seed paper's Table 1
    "R01": ("c2h4_supply_pressure", "c2h4_feed_flow", 1),
    "R11": ("pc130_reading", "pc130_output", -1),
    "R19": ("v130_level", "lc130_output", -1),
}


@pytest.fixture(scope="module")
def kb():
    return load_knowledge_base("vam-feed", known_tags=SIGNALS_BY_TAG)


def test_bundled_and_clean() -> None:
    assert "vam-feed" in bundled_bases()
    assert lint_knowledge_base("vam-feed", SIGNALS_BY_TAG) == ()
    assert load_knowledge_base("vam-feed").paired_simulator == "vam-feed-section"


def test_size_and_citations(kb) -> None:
    assert len(kb.rules) >= 25
    for rule in kb.rules:
        assert rule.citations, rule.id
        for c in rule.citations:
            assert c.line is not None and c.section_title


def test_seed_rules(kb) -> None:
    for rule_id, (cause, effect, sign) in SEED_RULES.items():
        rule = kb.rules_by_id[rule_id]
        assert (rule.cause.quantity, rule.effect.quantity, rule.sign) == (cause, effect, sign)
        assert any(c.document == "seed" and c.section == "table-1" for c in rule.citations)
        assert any(c.document == "manual" for c in rule.citations)


def test_manipulable_ranges_match_the_signal_table(kb) -> None:
    for m in kb.manipulables:
        if m.tag is None:
            continue
        signal = SIGNALS_BY_TAG[m.tag]
        assert m.range == (signal.set_lo, signal.set_hi), m.id
        assert m.controller == signal.controller, m.id


def test_every_simulator_malfunction_is_known(kb) -> None:
    scenarios = pytest.importorskip("opsynth.simulator.scenarios").SCENARIOS
    assert set(scenarios) <= set(kb.malfunctions_by_id)
    for mal in kb.malfunctions:
        assert mal.symptoms and mal.citations, mal.id
        assert kb.quantities_by_id[mal.root.quantity]
