"""A stop (SIGTERM: uvicorn's should_exit) with a browser following a run's event stream
ends the server within its shutdown timeout: the stream is cut, the worker stopped."""

import threading
import time
import urllib.request

from opsynth.service.api.main import create_app
from opsynth.service.cli.serve import server_config
from opsynth.service.settings import Settings
from opsynth.service.storage import Status

HERE = __file__  # the spawned worker loads the pipeline from this file


def endless(request, report, ctx):
    report.stage(Status.TRAINING)
    time.sleep(600)
    return {}


def test_a_stop_with_an_event_stream_open_ends_within_the_shutdown_timeout(tmp_path, free_port):
    import uvicorn

    settings = Settings(data_dir=tmp_path, start_method="spawn", shutdown_timeout_s=1)
    app = create_app(settings, pipeline=f"{HERE}:endless")
    port = free_port
    server = uvicorn.Server(server_config(app, settings, "127.0.0.1", port, "warning"))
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

    lines: list[bytes] = []

    def follow() -> None:
        try:
            with urllib.request.urlopen(f"{base}/procedures/{pid}/events", timeout=120) as r:
                for line in r:
                    lines.append(line)
        except OSError:
            pass  # the connection cut by the stop

    browser = threading.Thread(target=follow, daemon=True)
    browser.start()
    while not any(line.startswith(b"data:") for line in lines):
        assert time.monotonic() < deadline, "no event arrived"
        time.sleep(0.05)

    server.should_exit = True  # what SIGTERM does
    serving.join(60)
    browser.join(60)
    # without the shutdown timeout the server would wait for the stream, which ends with the
    # job: in 600 s
    assert not serving.is_alive() and not browser.is_alive()
    assert store.get(pid).status is Status.TRAINING  # stopped, left for the next start
    assert not app.state.dispatcher.backend.active()  # its worker was stopped
