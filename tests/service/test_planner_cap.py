"""The why-not planner processes of the API server are capped (OPSYNTH_MAX_PLANNER_PROCESSES):
one more request is a 503 with Retry-After whose message names the setting, and starts no
child."""

from fastapi.testclient import TestClient

from opsynth.knowledge import Direction
from opsynth.planner import PlannerProcess
from opsynth.service.api.main import create_app, knowledge_repository
from opsynth.service.results import Observed, Partial
from opsynth.service.serialization import dump
from opsynth.service.settings import Settings
from opsynth.service.storage import Status, Store

BODY = {"scenario": {"name": "mal03", "params": {"magnitude": 1.2}}, "training": {"timesteps": 64}}


class NoDispatcher:
    def wake(self) -> None:
        pass


def test_why_not_past_the_planner_process_cap_is_a_503_naming_it(tmp_path, monkeypatch):
    config = Settings(data_dir=tmp_path, max_planner_processes=1)
    app = create_app(config)
    app.state.settings = config
    app.state.store = store = Store(config.resolved_database_url)
    app.state.knowledge_bases = knowledge_repository(config)
    app.state.dispatcher = NoDispatcher()
    client = TestClient(app, raise_server_exceptions=False)
    row = store.create(BODY)
    up = {"FI101.PV": Direction.UP, "PC130.PV": Direction.UP}
    seen = Observed(2.0, {"FI101.PV": 1.1, "PC130.PV": 0.8}, up)
    store.update(row.id, Status.FAILED, result=dump(Partial(seen)), error="stopped here")
    started: list[int | None] = []
    call = PlannerProcess.call

    def counted(self, *args, **kwargs):
        try:
            return call(self, *args, **kwargs)
        finally:
            started.append(self.last_pid)

    monkeypatch.setattr(PlannerProcess, "call", counted)
    slots = app.state.planner_slots
    with slots.slot():  # another why-not is planning
        r = client.post(f"/procedures/{row.id}/why-not", json={"element": "PC130.MV"})
    assert r.status_code == 503, r.text
    assert r.headers["retry-after"] == "5"
    assert "(OPSYNTH_MAX_PLANNER_PROCESSES=1)" in r.json()["detail"]
    assert started == [] and slots.running == 0
    r = client.post(f"/procedures/{row.id}/why-not", json={"element": "PC130.MV"})
    assert r.status_code == 200, r.text
    assert len(started) == 1 and slots.running == 0
