"""Jobs in real worker processes: results stored, failures recorded, cancel stops the worker,
a dead server's running jobs are run again (only once their lease has lapsed), a dying worker's
job is retried a bounded number of times, concurrent submissions all finish once."""

import os
import time

import pytest

from opsynth.service.jobs import (
    Dispatcher,
    JobSpec,
    Liveness,
    LocalProcessBackend,
    PipelineError,
    execute,
)
from opsynth.service.storage import Status, Store

HERE = __file__  # spawned workers load the pipelines from this file


def quick(request, report, ctx):
    report.stage(Status.TRAINING)
    for k in range(3):
        report.progress({"timesteps": k}, force=True)
    (ctx.workdir / "artifact.txt").write_text("model")
    return {"echo": request, "pid": os.getpid()}


def refuses(request, report, ctx):
    raise PipelineError("no manipulable element reaches PC130.PV")


def crashes(request, report, ctx):
    raise ZeroDivisionError("boom")


def dies(request, report, ctx):
    os._exit(3)


def slow(request, report, ctx):
    report.stage(Status.TRAINING)
    time.sleep(60)
    return {}


@pytest.fixture
def store(tmp_path):
    return Store(f"sqlite:///{tmp_path / 'db.sqlite'}")


def spec_for(store, tmp_path, row, fn):
    return JobSpec(row.id, row.request, str(store.engine.url), str(tmp_path), f"{HERE}:{fn}")


def test_execute_stores_result_events_and_artifacts(store, tmp_path):
    row = store.create({"x": 1})
    store.claim(row.id)
    execute(spec_for(store, tmp_path, row, "quick"))
    got = store.get(row.id)
    assert got.status == "done" and got.result["echo"] == {"x": 1}
    kinds = [(e.kind, e.data.get("status")) for e in store.events(row.id)]
    assert kinds[0] == ("status", "planning") and kinds[-1] == ("status", "done")
    assert sum(k == "progress" for k, _ in kinds) == 3
    assert (tmp_path / row.id / "artifact.txt").read_text() == "model"


@pytest.mark.parametrize(
    ("fn", "message"),
    [
        ("refuses", "no manipulable element reaches PC130.PV"),
        ("crashes", "internal error: ZeroDivisionError: boom"),
    ],
)
def test_pipeline_errors_become_failed_procedures(store, tmp_path, fn, message):
    row = store.create({})
    store.claim(row.id)
    execute(spec_for(store, tmp_path, row, fn))
    got = store.get(row.id)
    assert got.status == "failed" and got.error == message


def run_until(store, dispatcher, ids, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        dispatcher.tick()
        if all(Status(store.get(i).status).finished for i in ids):
            return
        time.sleep(0.05)
    raise AssertionError([store.get(i).status for i in ids])


def make_dispatcher(store, tmp_path, fn, capacity=2, liveness=None):
    backend = LocalProcessBackend(capacity)
    url = str(store.engine.url)
    return Dispatcher(store, backend, url, tmp_path, f"{HERE}:{fn}", liveness=liveness)


def test_concurrent_submissions_all_finish_once_in_separate_processes(store, tmp_path):
    dispatcher = make_dispatcher(store, tmp_path, "quick", capacity=2)
    ids = [store.create({"n": i}).id for i in range(5)]
    run_until(store, dispatcher, ids)
    rows = [store.get(i) for i in ids]
    assert all(r.status == "done" and r.attempts == 1 for r in rows)
    assert [r.result["echo"]["n"] for r in rows] == list(range(5))
    assert len({r.result["pid"] for r in rows} | {os.getpid()}) == 6


def test_a_worker_that_keeps_dying_is_retried_then_failed(store, tmp_path):
    dispatcher = make_dispatcher(store, tmp_path, "dies", liveness=Liveness(max_attempts=2))
    pid = store.create({}).id
    run_until(store, dispatcher, [pid])
    got = store.get(pid)
    assert got.status == "failed" and got.attempts == 2
    assert got.error == "gave up after 2 attempts: worker ended without a result (exit code 3)"
    reasons = [e.data.get("reason") for e in store.events(pid)]
    assert "worker ended without a result (exit code 3)" in reasons


def test_cancel_stops_the_worker_and_keeps_the_row_cancelled(store, tmp_path):
    dispatcher = make_dispatcher(store, tmp_path, "slow")
    pid = store.create({}).id
    dispatcher.tick()
    end = time.monotonic() + 30
    while store.get(pid).status != "training" and time.monotonic() < end:
        time.sleep(0.05)
    assert dispatcher.backend.active() == [pid]
    dispatcher.cancel(pid)
    assert dispatcher.backend.active() == []
    dispatcher.tick()
    assert store.get(pid).status == "cancelled"


def test_jobs_left_running_by_a_dead_server_run_again_once_their_lease_lapsed(store, tmp_path):
    pid = store.create({"n": 7}).id
    store.claim(pid, lease_s=0.001, owner="dead-server")
    store.update(pid, Status.TRAINING)  # the server died here; its lease runs out
    held = store.create({"n": 8}).id
    store.claim(held, lease_s=600, owner="live-server")  # another server's running job
    time.sleep(0.01)
    dispatcher = make_dispatcher(store, tmp_path, "quick")
    dispatcher.start()  # start-up requeues the expired lease only, the thread runs it
    try:
        end = time.monotonic() + 60
        while store.get(pid).status != "done" and time.monotonic() < end:
            time.sleep(0.05)
    finally:
        dispatcher.stop()
    got = store.get(pid)
    assert got.status == "done" and got.attempts == 2 and got.owner == dispatcher.owner
    reason = "its lease expired (no heartbeat from its worker)"
    assert any(e.data.get("reason") == reason for e in store.events(pid))
    other = store.get(held)
    assert other.status == "planning" and other.attempts == 1 and other.owner == "live-server"
