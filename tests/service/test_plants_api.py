"""GET /plants, and the plant a scenario or signal listing is for (?plant=ID)."""

import pytest
from fastapi.testclient import TestClient

from opsynth.service.api.main import create_app
from opsynth.service.settings import Settings
from opsynth.simulator import SCENARIOS
from opsynth.simulator.signals import FEED_SECTION_SIGNALS


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    return TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("var"))))


def test_plants_lists_the_feed_section(client):
    plants = {p["id"]: p for p in client.get("/plants").json()}
    feed = plants["vam-feed-section"]
    assert feed["package"] == "opsynth" and feed["default_scenario"] == "mal03"
    assert feed["scenarios"] == list(SCENARIOS) and feed["signals"] == len(FEED_SECTION_SIGNALS)
    assert [c["id"] for c in feed["controllers"]] == ["PC130", "LC130"]
    assert feed["controllers"][0] == {
        "id": "PC130",
        "modes": ["AUTO", "MAN"],
        "pv": "PC130.PV",
        "sv": "PC130.SV",
        "mv": "PC130.MV",
    }


def test_scenarios_and_signals_default_to_the_feed_section_and_take_a_plant(client):
    for path in ("/scenarios", "/signals"):
        default = client.get(path)
        named = client.get(path, params={"plant": "vam-feed-section"})
        assert default.status_code == named.status_code == 200
        assert default.json() == named.json()
    assert [s["name"] for s in client.get("/scenarios").json()] == list(SCENARIOS)
    assert [s["tag"] for s in client.get("/signals").json()] == [
        s.tag for s in FEED_SECTION_SIGNALS
    ]


@pytest.mark.parametrize("path", ["/scenarios", "/signals"])
def test_an_unknown_plant_is_a_422_naming_the_query_parameter(client, path):
    r = client.get(path, params={"plant": "nope"})
    assert r.status_code == 422
    (problem,) = r.json()["detail"]
    assert problem["loc"] == ["query", "plant"]
    assert problem["msg"] == "unknown plant 'nope'; known plants: vam-feed-section, vam-plant"


def test_each_scenario_says_what_a_procedure_holds_by_default_and_why(client):
    whole = {s["name"]: s for s in client.get("/scenarios", params={"plant": "vam-plant"}).json()}
    assert whole["lcv160_stuck"]["target"] == "LC160.PV"
    assert "separator level" in whole["lcv160_stuck"]["target_why"]
    assert whole["normal"]["target"] == "PC130.PV"  # names none: the plant's reward tag
    assert "reward tag" in whole["normal"]["target_why"]
    measured = {
        s["tag"]
        for s in client.get("/signals", params={"plant": "vam-plant"}).json()
        if s["kind"] == "measurement"
    }
    assert {s["target"] for s in whole.values()} <= measured
    feed = client.get("/scenarios").json()
    assert {s["target"] for s in feed} == {"PC130.PV"}
