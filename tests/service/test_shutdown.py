"""A stop (SIGTERM: uvicorn's should_exit) with a browser following a run's event stream
ends the server at once: the stream is ended by the server (not cut by the shutdown timeout),
without its `end` event so that the browser reconnects, and the worker is stopped."""

import http.client
import json
import threading
import time
import urllib.request

from opsynth.service.api.main import create_app
from opsynth.service.cli.serve import make_server
from opsynth.service.settings import Settings
from opsynth.service.storage import Status

HERE = __file__  # the spawned worker loads the pipeline from this file


def endless(request, report, ctx):
    report.stage(Status.TRAINING)
    time.sleep(600)
    return {}


def test_a_stop_with_an_event_stream_open_ends_the_stream_and_the_server(tmp_path, free_port):
    # a shutdown timeout far above the joins below: were the stream not ended by the server,
    # uvicorn would wait for it that long and the joins would give up first
    settings = Settings(data_dir=tmp_path, start_method="spawn", shutdown_timeout_s=300)
    app = create_app(settings, pipeline=f"{HERE}:endless")
    port = free_port
    server = make_server(app, settings, "127.0.0.1", port, "warning")
    serving = threading.Thread(target=server.run, daemon=True)
    serving.start()
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while not server.started:
        assert serving.is_alive() and time.monotonic() < deadline, "the server did not start"
        time.sleep(0.05)
    store = app.state.store
    pid = store.create({"scenario": {"name": "mal03"}}).id
    app.state.dispatcher.wake()
    while store.get(pid).status is not Status.TRAINING:
        assert time.monotonic() < deadline, store.get(pid).status
        time.sleep(0.1)

    # the procedure's claim, as GET /procedures/{id} shows it while it runs
    with urllib.request.urlopen(f"{base}/procedures/{pid}", timeout=30) as r:
        lease = json.load(r)["lease"]
    assert lease["owner"] == app.state.dispatcher.owner
    assert lease["expires_at"] > lease["heartbeat_at"]

    lines: list[bytes] = []
    ended: list[str] = []

    def follow() -> None:
        try:
            with urllib.request.urlopen(f"{base}/procedures/{pid}/events", timeout=120) as r:
                headers = r.headers
                for line in r:
                    lines.append(line)
            assert headers["Cache-Control"] == "no-cache"
            assert headers["X-Accel-Buffering"] == "no"
            ended.append("cleanly")  # the chunked response was terminated by the server
        except (OSError, http.client.HTTPException) as exc:
            ended.append(f"cut: {exc!r}")

    browser = threading.Thread(target=follow, daemon=True)
    browser.start()
    while not any(line.startswith(b"data:") for line in lines):
        assert time.monotonic() < deadline, "no event arrived"
        time.sleep(0.05)
    assert app.state.event_streams.open == 1

    server.should_exit = True  # what SIGTERM does
    serving.join(60)
    browser.join(60)
    assert not serving.is_alive() and not browser.is_alive()
    assert ended == ["cleanly"]
    assert lines[-2:] == [b": server stopping\n", b"\n"]
    assert not any(line.startswith(b"event: end") for line in lines)  # the browser reconnects
    assert app.state.event_streams.open == 0  # its slot was given back
    assert store.get(pid).status is Status.TRAINING  # stopped, left for the next start
    assert not app.state.dispatcher.backend.active()  # its worker was stopped
