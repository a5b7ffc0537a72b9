"""One JSON log format with request and procedure ids, Prometheus /metrics, live and ready."""

import io
import json
import logging
import os
import subprocess
import sys
import time
import urllib.request
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families
from sqlalchemy import create_engine

from opsynth.service import logs
from opsynth.service.api.main import create_app
from opsynth.service.jobs import JobSpec, execute
from opsynth.service.metrics import failure_reason, stage_durations
from opsynth.service.settings import Settings
from opsynth.service.storage import Status, Store

HERE = __file__


def chatty(request, report, ctx):
    """A test pipeline that logs as a real one does."""
    logging.getLogger("opsynth.test").info("planning %s", request["what"])
    return {"ok": True}


@pytest.fixture
def root_logging():
    """Puts the root logger's handlers and level back after a test configured logging."""
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    yield
    for h in list(root.handlers):
        root.removeHandler(h)
    for h in handlers:
        root.addHandler(h)
    root.setLevel(level)


def json_lines(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.strip()]


def test_a_record_is_one_json_object_with_the_ids_as_fields(root_logging, monkeypatch):
    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    logs.configure_logging("INFO", "json")
    log = logging.getLogger("opsynth.test")
    token = logs.request_id.set("req-1")
    try:
        log.info("moved %s", "PC130.SV", extra={"value": 0.7})
        try:
            raise ValueError("bad")
        except ValueError:
            log.exception("failed")
    finally:
        logs.request_id.reset(token)
    log.debug("not logged at INFO")
    moved, failed = json_lines(stream.getvalue())
    assert moved["message"] == "moved PC130.SV" and moved["level"] == "INFO"
    assert moved["logger"] == "opsynth.test" and moved["request_id"] == "req-1"
    assert moved["value"] == 0.7 and "procedure_id" not in moved
    assert datetime.fromisoformat(moved["ts"]).tzinfo is not None
    assert failed["level"] == "ERROR" and "ValueError: bad" in failed["exc"]


def test_text_format_keeps_the_same_fields_on_one_line(root_logging, monkeypatch):
    # a library's record factory may add private attributes (Ray adds _ray_timestamp_ns)
    factory = logging.getLogRecordFactory()

    def with_private(*args, **kwargs):
        record = factory(*args, **kwargs)
        record._library_ns = 1
        return record

    monkeypatch.setattr(logging, "_logRecordFactory", with_private)
    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    logs.configure_logging("INFO", "text")
    token = logs.procedure_id.set("p-9")
    try:
        logging.getLogger("opsynth.test").warning("slow", extra={"duration_ms": 12.5})
    finally:
        logs.procedure_id.reset(token)
    line = stream.getvalue().strip()
    assert " WARNING opsynth.test [p-9]: slow duration_ms=12.5" in line


def test_a_worker_logs_its_procedure_id_on_every_record(root_logging, monkeypatch, tmp_path):
    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    logs.configure_logging("INFO", "json")
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    pid = store.create({"what": "mal03"}).id
    stream.seek(0)
    stream.truncate()
    execute(JobSpec(pid, {"what": "mal03"}, str(store.engine.url), str(tmp_path), f"{HERE}:chatty"))
    records = json_lines(stream.getvalue())
    mine = [r for r in records if r["logger"] == "opsynth.test"]
    assert mine and mine[0]["message"] == "planning mal03"
    assert store.get(pid).status is Status.DONE
    assert records and all(r["procedure_id"] == pid for r in records)
    assert logs.procedure_id.get() is None  # not left set for whatever runs next


def test_client_request_ids_are_kept_only_when_plain():
    assert logs.new_request_id("abc-123.X") == "abc-123.X"
    for bad in ("", "has space", "x" * 65, "new\nline", None):
        rid = logs.new_request_id(bad)
        assert len(rid) == 32 and rid != bad


@pytest.fixture
def client(tmp_path):
    settings = Settings(data_dir=tmp_path, start_method="spawn")
    with TestClient(create_app(settings)) as c:
        yield c


def test_every_response_carries_a_request_id_and_is_logged_once(client, caplog):
    caplog.set_level(logging.INFO, logger="opsynth.access")
    r = client.get("/health/live", headers={"X-Request-ID": "operator-42"})
    assert r.status_code == 200 and r.json() == {"status": "live"}
    assert r.headers["x-request-id"] == "operator-42"
    r = client.get("/procedures/nope")
    assert r.status_code == 404 and len(r.headers["x-request-id"]) == 32
    access = [rec for rec in caplog.records if rec.name == "opsynth.access"]
    assert [(a.method, a.path, a.status) for a in access] == [
        ("GET", "/health/live", 200),
        ("GET", "/procedures/nope", 404),
    ]
    assert access[0].request_id == "operator-42"
    assert access[1].request_id == r.headers["x-request-id"]
    assert all(a.duration_ms >= 0 for a in access)


def test_ready_is_503_with_the_reason_when_the_database_is_gone(client, tmp_path):
    assert client.get("/health/ready").json()["status"] == "ok"
    store = client.app.state.store
    working = store.engine
    store.engine = create_engine(f"sqlite:///{tmp_path / 'no' / 'such' / 'dir' / 'db.sqlite'}")
    try:
        for path in ("/health/ready", "/health"):
            r = client.get(path)
            assert r.status_code == 503, path
            body = r.json()
            assert body["status"] == "not ready"
            assert body["problems"] == ["database: OperationalError (see the server log)"]
        assert client.get("/health/live").status_code == 200
    finally:
        store.engine.dispose()
        store.engine = working


def test_ready_is_503_when_the_dispatcher_stopped(client):
    client.app.state.dispatcher.stop()
    r = client.get("/health/ready")
    assert r.status_code == 503
    assert r.json()["problems"] == ["workers: the job dispatcher is not running"]


def samples(text: str) -> dict[tuple[str, tuple[tuple[str, str], ...]], float]:
    out = {}
    for family in text_string_to_metric_families(text):
        for s in family.samples:
            out[(s.name, tuple(sorted(s.labels.items())))] = s.value
    return out


def test_metrics_count_the_queue_stages_and_failures_from_the_store(client):
    store = client.app.state.store
    client.app.state.dispatcher.stop()  # nothing runs the queued rows: they stay queued
    queued = [store.create({}).id for _ in range(2)]
    failed = store.create({}).id
    store.update(failed, Status.PLANNING)
    store.update(failed, Status.FAILED, error="planning failed: no plan reaches the goal")
    died = store.create({}).id
    store.update(died, Status.TRAINING)
    store.update(died, Status.FAILED, error="worker ended without a result (exit code -9)")
    r = client.get("/metrics")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain")
    m = samples(r.text)
    assert m[("opsynth_queue_depth", ())] == len(queued)
    assert m[("opsynth_procedures", (("status", "queued"),))] == 2
    assert m[("opsynth_procedures", (("status", "failed"),))] == 2
    assert m[("opsynth_jobs_running", ())] == 0
    assert m[("opsynth_procedures_failed", (("reason", "planning"),))] == 1
    assert m[("opsynth_procedures_failed", (("reason", "worker_died"),))] == 1
    # each failed row went queued -> planning/training -> failed: one queue wait each, one
    # planning stage, one training stage; the still-queued rows are not counted yet
    stage = {
        dict(labels)["stage"]: v
        for (name, labels), v in m.items()
        if name == "opsynth_stage_duration_seconds_count"
    }
    assert stage == {"planning": 1, "queued": 2, "training": 1}
    assert m[("opsynth_job_duration_seconds_count", (("status", "failed"),))] == 2


def test_stage_durations_run_from_one_event_to_the_next():
    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    events = [
        ("a", "queued", t0),
        ("b", "queued", t0),
        ("a", "planning", t0 + timedelta(seconds=2)),
        ("a", "training", t0 + timedelta(seconds=5)),
        ("b", "planning", t0 + timedelta(seconds=7)),
        ("a", "done", t0 + timedelta(seconds=65)),
    ]
    assert stage_durations(events) == {"queued": [2.0, 7.0], "planning": [3.0], "training": [60.0]}


@pytest.mark.parametrize(
    ("error", "reason"),
    [
        ("planning failed: unsatisfiable", "planning"),
        ("worker ended without a result (exit code -9)", "worker_died"),
        ("internal error: KeyError: 'x'", "internal"),
        ("training stopped at its time limit of 60 s", "timeout"),
        ("the scenario could not be simulated", "pipeline"),
        (None, "pipeline"),
    ],
)
def test_failure_reasons_are_few_labels(error, reason):
    assert failure_reason(error) == reason


def test_the_server_and_uvicorn_write_one_json_format(tmp_path, free_port):
    port = free_port
    env = {
        **os.environ,
        "OPSYNTH_DATA_DIR": str(tmp_path),
        "OPSYNTH_START_METHOD": "spawn",  # no fork server: nothing to preload for this test
    }
    env.pop("OPSYNTH_LOG_FORMAT", None)
    exe = Path(sys.executable).with_name("opsynth")
    server = subprocess.Popen(
        [str(exe), "serve", "--port", str(port)],
        env=env,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/health/live") as r:
                    assert r.headers["X-Request-ID"]
                    break
            except OSError:
                assert server.poll() is None, "the server exited"
                assert time.monotonic() < deadline, "the server did not start"
                time.sleep(0.2)
    finally:
        server.terminate()
        _, err = server.communicate(timeout=30)
    records = json_lines(err)
    loggers = {r["logger"] for r in records}
    assert {"uvicorn.error", "opsynth.access", "opsynth.service.api.main"} <= loggers
    access = [r for r in records if r["logger"] == "opsynth.access"]
    assert access[-1]["path"] == "/health/live" and access[-1]["status"] == 200
    assert access[-1]["request_id"]


def test_the_heartbeat_thread_logs_with_its_procedure_id(root_logging, monkeypatch, tmp_path):
    from opsynth.service.jobs import Heartbeat

    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    logs.configure_logging("INFO", "json")
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    pid = store.create({}).id  # never claimed: attempt 1 does not hold it
    spec = JobSpec(pid, {}, str(store.engine.url), str(tmp_path), attempt=1)
    token = logs.procedure_id.set(pid)
    try:
        beat = Heartbeat(store, spec)
    finally:
        logs.procedure_id.reset(token)
    beat.start()
    assert beat.lost.wait(30)
    beat.stop()
    lost = [r for r in json_lines(stream.getvalue()) if "heartbeat stops" in r["message"]]
    assert lost and lost[0]["procedure_id"] == pid
