"""GET /procedures/{id}/events: FastAPI's SSE response with proxy headers, keep-alive pings
while a run is quiet, a cap on open streams (503 with Retry-After), and their end on a stop."""

import asyncio
import threading
from datetime import UTC, datetime
from types import SimpleNamespace

import pytest
from fastapi.testclient import TestClient

from opsynth.service.api.deps import get_store
from opsynth.service.api.events import RETRY_AFTER_S, EventStreams
from opsynth.service.api.main import create_app
from opsynth.service.errors import UnavailableError
from opsynth.service.settings import Settings
from opsynth.service.storage import EventRecord, Status


class ScriptedStore:
    """A store whose procedure ``p1`` is training for ``quiet`` polls after its first event,
    then done: each call of ``events`` is one poll of the stream."""

    def __init__(self, quiet: int) -> None:
        self.quiet = quiet
        self.polls = 0

    def events(self, procedure_id: str, after: int = 0) -> list[EventRecord]:
        self.polls += 1
        if self.polls == 1 and after == 0:
            at = datetime(2026, 12, 16, 14, 0, tzinfo=UTC)
            return [EventRecord(seq=1, kind="status", data={"status": "training"}, at=at)]
        return []

    def new_events(self, after: int | None) -> tuple[int, set[str]]:
        # the app's poller: p1 has news at every poll, so the stream reads at every poll
        return (after or 0) + 1, {"p1"}

    def get(self, procedure_id: str) -> SimpleNamespace:
        done = self.polls > 1 + self.quiet
        # no result: nothing pending after done (the stream ends)
        return SimpleNamespace(status=Status.DONE if done else Status.TRAINING, result=None)


@pytest.fixture
def app(tmp_path):
    # spawn: no fork server is started for a test that runs no job
    settings = Settings(
        data_dir=tmp_path, start_method="spawn", max_event_streams=2, event_keepalive_s=0.1
    )
    return create_app(settings, pipeline="unused:pipeline")


def test_a_quiet_stream_sends_keep_alive_pings_with_the_proxy_headers(app) -> None:
    store = ScriptedStore(quiet=5)
    app.dependency_overrides[get_store] = lambda: store
    with TestClient(app) as client:
        r = client.get("/procedures/p1/events", params={"poll_s": 0.05})
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/event-stream")
    assert (r.headers["cache-control"], r.headers["x-accel-buffering"]) == ("no-cache", "no")
    blocks = r.text.split("\n\n")
    assert blocks[0].startswith("event: status\ndata: {") and blocks[0].endswith("\nid: 1")
    # keep-alive 0.1 s at a 0.05 s poll: a ping after every second quiet poll (5 quiet polls)
    assert blocks[1:] == [": ping", ": ping", 'event: end\ndata: {"status": "done"}', ""]
    assert app.state.event_streams.open == 0  # the finished stream gave its slot back


def test_streams_past_the_cap_get_a_503_with_retry_after_naming_the_setting(app) -> None:
    streams = app.state.event_streams
    with TestClient(app) as client:
        with streams.slot(), streams.slot():  # two browsers following runs
            r = client.get("/procedures/nope/events")
            assert r.status_code == 503
            assert r.headers["retry-after"] == str(RETRY_AFTER_S)
            assert "OPSYNTH_MAX_EVENT_STREAMS=2" in r.json()["detail"]
        assert client.get("/procedures/nope/events").status_code == 404  # a slot is free
        streams.close()  # the server is stopping
        r = client.get("/procedures/nope/events")
        assert r.status_code == 503 and "stopping" in r.json()["detail"]
    assert streams.open == 0


def test_close_wakes_a_waiting_stream_from_another_thread() -> None:
    streams = EventStreams(max_streams=1, keepalive_s=15.0)

    async def follow() -> bool:
        loop = asyncio.get_running_loop()
        loop.call_soon(threading.Thread(target=streams.close).start)
        # without the wake-up this would sleep an hour (wait_for fails it after 60 s)
        return await asyncio.wait_for(streams.wait(3600.0), 60.0)

    # in a thread of its own: an event loop may already run in this one (Playwright's, when
    # the browser tests ran first in this process)
    answer: list[bool] = []
    runner = threading.Thread(target=lambda: answer.append(asyncio.run(follow())))
    runner.start()
    runner.join(90)
    assert answer == [True]
    with pytest.raises(UnavailableError), streams.slot():
        pass
