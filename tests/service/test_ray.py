"""The same jobs as Ray tasks on a local Ray instance: results stored, cancel stops the task."""

import os
import time

import pytest

from opsynth.service.jobs import Dispatcher, RayBackend
from opsynth.service.storage import Status, Store

ray = pytest.importorskip("ray")
HERE = __file__  # Ray workers load the pipelines from this file


def quick(request, report, ctx):
    report.stage(Status.TRAINING)
    report.progress({"timesteps": 1}, force=True)
    return {"echo": request, "pid": os.getpid()}


def slow(request, report, ctx):
    report.stage(Status.TRAINING)
    time.sleep(120)
    return {}


@pytest.fixture(scope="module")
def backend():
    b = RayBackend(2)
    yield b
    b.shutdown()


def run_until(store, dispatcher, ids, done, timeout=120.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        dispatcher.tick()
        if all(store.get(i).status in done for i in ids):
            return
        time.sleep(0.1)
    raise AssertionError([store.get(i).status for i in ids])


def test_jobs_run_as_ray_tasks_and_finish_once(backend, tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    d = Dispatcher(store, backend, str(store.engine.url), tmp_path, f"{HERE}:quick")
    ids = [store.create({"n": i}).id for i in range(3)]
    run_until(store, d, ids, {"done"})
    rows = [store.get(i) for i in ids]
    assert [r.result["echo"]["n"] for r in rows] == [0, 1, 2]
    assert all(r.attempts == 1 for r in rows)
    assert os.getpid() not in {r.result["pid"] for r in rows}  # ran in Ray's workers


def test_cancel_stops_the_ray_task(backend, tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    d = Dispatcher(store, backend, str(store.engine.url), tmp_path, f"{HERE}:slow")
    pid = store.create({}).id
    run_until(store, d, [pid], {"training"})
    d.cancel(pid)
    end = time.monotonic() + 30
    while backend.active() and time.monotonic() < end:
        time.sleep(0.1)
    assert backend.active() == []
    d.tick()
    assert store.get(pid).status == "cancelled"
