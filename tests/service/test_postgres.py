"""The same storage and jobs on PostgreSQL (runs when a server can be had, else skipped)."""

import time

import pytest
from sqlalchemy import text

from opsynth.service.jobs import Dispatcher, LocalProcessBackend
from opsynth.service.storage import AlreadyFinishedError, Status, Store

pytestmark = pytest.mark.postgres
HERE = __file__  # spawned workers load the pipelines from this file


def quick(request, report, ctx):
    report.stage(Status.TRAINING)
    report.progress({"timesteps": 1}, force=True)
    return {"echo": request}


@pytest.fixture
def store(postgres_url):
    s = Store(postgres_url)
    with s.engine.begin() as conn:
        conn.execute(text("TRUNCATE events, procedures"))
    return s


def test_postgres_store_round_trip_and_finished_rows_stay(store):
    assert store.engine.dialect.name == "postgresql"
    row = store.create({"scenario": {"name": "mal03", "params": {"magnitude": 1.2}}})
    assert store.claim(row.id) and not store.claim(row.id)
    store.update(row.id, Status.DONE, result={"kpis": {"proposed": {"reward": 26.5}}})
    with pytest.raises(AlreadyFinishedError):
        store.update(row.id, Status.FAILED)
    got = Store(str(store.engine.url.render_as_string(hide_password=False))).get(row.id)
    assert got.result["kpis"]["proposed"]["reward"] == 26.5


def test_postgres_concurrent_jobs_all_finish_once(store, tmp_path):
    url = store.engine.url.render_as_string(hide_password=False)
    dispatcher = Dispatcher(store, LocalProcessBackend(2), url, tmp_path, f"{HERE}:quick")
    ids = [store.create({"n": i}).id for i in range(4)]
    end = time.monotonic() + 60
    while not all(store.get(i).status == "done" for i in ids):
        assert time.monotonic() < end
        dispatcher.tick()
        time.sleep(0.05)
    assert [store.get(i).result["echo"]["n"] for i in ids] == [0, 1, 2, 3]
    assert all(store.get(i).attempts == 1 for i in ids)
