"""Shared fixtures for the planner tests: the bundled vam-feed base and the test-only bases."""

from __future__ import annotations

from pathlib import Path

import pytest

from opsynth.knowledge import KnowledgeBase, load_knowledge_base

DATA = Path(__file__).parent / "data"

DCS_TAGS = (
    "PC130.PV",
    "PC130.SV",
    "PC130.MV",
    "FI101.PV",
    "LC130.PV",
    "LC130.SV",
    "LC130.MV",
    "FI130.PV",
    "TI130.PV",
    "HV130.MV",
)


@pytest.fixture(scope="session")
def vam() -> KnowledgeBase:
    from opsynth.simulator.signals import SIGNALS_BY_TAG

    return load_knowledge_base("vam-feed", known_tags=SIGNALS_BY_TAG)


@pytest.fixture(scope="session")
def tank() -> KnowledgeBase:
    return load_knowledge_base(DATA / "tank")


@pytest.fixture(scope="session")
def exchanger() -> KnowledgeBase:
    return load_knowledge_base(DATA / "heat-exchanger")


def _snapshot(**deviations: str) -> dict[str, str]:
    obs = dict.fromkeys(DCS_TAGS, "normal")
    obs.update({k.replace("_", "."): v for k, v in deviations.items()})
    return obs


@pytest.fixture(scope="session")
def snapshot():
    """A full DCS snapshot: every DCS tag normal except the given ones (PC130_PV="up")."""
    return _snapshot
