"""The bundled vam-plant base: lints clean against the whole plant's signal table (the full
comparison: units, normals, spans, limits, settable ranges) and covers its scenarios."""

from __future__ import annotations

import pytest

from opsynth.knowledge import lint_knowledge_base, load_knowledge_base
from opsynth.simulator.plants import resolve_plant
from opsynth.simulator.vam.signals import SIGNALS_BY_TAG


def test_lints_clean_against_the_vam_plant_signal_table():
    assert lint_knowledge_base("vam-plant", known_tags=SIGNALS_BY_TAG) == ()


@pytest.fixture(scope="module")
def kb():
    return load_knowledge_base("vam-plant", known_tags=SIGNALS_BY_TAG)


def test_base_is_paired_and_large_enough(kb):
    assert kb.paired_simulator == "vam-plant"
    assert len(kb.manipulables) >= 20
    modes = {m.controller for m in kb.manipulables if m.kind.value == "mode"}
    outputs = {m.controller for m in kb.manipulables if m.kind.value == "output"}
    assert outputs == modes and len(modes) >= 5  # every hand output has its mode switch
    assert all(r.citations for r in kb.rules)
    assert {t.tag for t in kb.tags if t.protected} >= {"PC130.PV", "AI140.O2", "TI140.PEAK"}


def test_malfunctions_cover_every_whole_plant_scenario(kb):
    scenarios = set(resolve_plant("vam-plant").scenarios) - {"normal"}
    assert scenarios <= set(kb.malfunctions_by_id)
