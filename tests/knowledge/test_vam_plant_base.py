"""The bundled vam-plant base: lints clean against the whole plant's signal table (the full
comparison: units, normals, spans, limits, settable ranges) and covers its scenarios."""

from __future__ import annotations

from opsynth.knowledge import lint_knowledge_base, load_knowledge_base
from opsynth.simulator.plants import resolve_plant
from opsynth.simulator.vam.signals import SIGNALS_BY_TAG


def test_lints_clean_against_the_vam_plant_signal_table():
    assert lint_knowledge_base("vam-plant", known_tags=SIGNALS_BY_TAG) == ()


def test_base_is_paired_and_large_enough():
    kb = load_knowledge_base("vam-plant", known_tags=SIGNALS_BY_TAG)
    assert kb.paired_simulator == "vam-plant"
    assert len(kb.manipulables) >= 20
    assert sum(1 for m in kb.manipulables if m.kind.value == "mode") >= 10
    assert all(r.citations for r in kb.rules)
    assert {t.tag for t in kb.tags if t.protected} >= {"PC130.PV", "AI140.O2", "TI140.PEAK"}


def test_malfunctions_cover_every_whole_plant_scenario():
    kb = load_knowledge_base("vam-plant", known_tags=SIGNALS_BY_TAG)
    scenarios = set(resolve_plant("vam-plant").scenarios) - {"normal"}
    assert scenarios <= set(kb.malfunctions_by_id)
