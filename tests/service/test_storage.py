"""Storage: rows survive a new Store on the same file; finished rows are never rewritten."""

from datetime import UTC, datetime, timedelta

import pytest

from opsynth.service.settings import Settings
from opsynth.service.storage import (
    AlreadyFinishedError,
    ProcedureNotFoundError,
    Status,
    Store,
    comparisons_state,
)

LATER = datetime.now(UTC) + timedelta(days=1)  # every lease taken in these tests has lapsed


@pytest.fixture
def url(tmp_path):
    return Settings(data_dir=tmp_path).resolved_database_url


def test_a_request_survives_a_restart(url):
    first = Store(url)
    row = first.create({"scenario": {"name": "mal03"}})
    first.claim(row.id)
    first.update(row.id, Status.TRAINING)
    again = Store(url)  # a new process would open the same file
    got = again.get(row.id)
    assert got.status == "training" and got.attempts == 1
    assert got.request == {"scenario": {"name": "mal03"}}
    assert again.requeue_expired() == []  # its lease still holds: another server runs it
    assert again.requeue_expired(now=LATER) == [row.id]
    assert again.get(row.id).status == "queued"


def test_finished_rows_are_never_rewritten(url):
    store = Store(url)
    row = store.create({})
    store.update(row.id, Status.DONE, result={"kpis": {"proposed": {"reward": 27.0}}})
    with pytest.raises(AlreadyFinishedError, match="never rewritten"):
        store.update(row.id, Status.FAILED, error="late")
    assert store.get(row.id).result == {"kpis": {"proposed": {"reward": 27.0}}}
    assert store.requeue_expired(now=LATER) == []


def _result(comparisons, steps=("t+0 PC130.SV",), oracle=None):
    kpis = {"proposed": {"reward": 27.0}, **({"oracle": {"reward": oracle}} if oracle else {})}
    return {"comparisons": comparisons, "procedure": {"steps": list(steps), "kpis": kpis}}


def test_a_done_rows_pending_comparisons_are_patched_once_by_its_attempt(url):
    store = Store(url)
    row = store.create({})
    assert store.claim(row.id)
    attempt = store.get(row.id).attempts
    store.update(row.id, Status.DONE, result=_result("pending"), attempt=attempt)
    assert comparisons_state(store.get(row.id)) == "pending"
    # another attempt, other steps or a state that is not final: nothing written
    assert not store.complete_comparisons(row.id, attempt + 1, _result("done", oracle=29.0))
    assert not store.complete_comparisons(row.id, attempt, _result("done", ("x",), 29.0))
    with pytest.raises(ValueError, match="comparisons must be one of"):
        store.complete_comparisons(row.id, attempt, _result("pending"))
    assert store.get(row.id).result == _result("pending")
    assert store.complete_comparisons(row.id, attempt, _result("done", oracle=29.0))
    got = store.get(row.id)
    assert got.status == "done" and got.result == _result("done", oracle=29.0)
    assert comparisons_state(got) == "done"
    last = store.events(row.id)[-1]
    assert last.kind == "comparisons"
    assert last.data == {"comparisons": "done", "oracle_reward": 29.0}
    # once done, never again
    assert not store.complete_comparisons(row.id, attempt, _result("unavailable"))
    assert store.get(row.id).result == _result("done", oracle=29.0)


def test_comparisons_left_pending_by_a_dead_worker_are_unavailable(url):
    store = Store(url)
    row = store.create({})
    store.update(row.id, Status.DONE, result=_result("pending"))
    assert comparisons_state(store.get(row.id)) == "pending"
    assert comparisons_state(store.get(row.id), now=LATER) == "unavailable"
    failed = store.create({})
    store.update(failed.id, Status.FAILED, error="no plan")
    assert comparisons_state(store.get(failed.id)) is None


def test_unknown_id_is_not_found(url):
    with pytest.raises(ProcedureNotFoundError, match="no procedure with id 'nope'"):
        Store(url).get("nope")


def test_list_is_newest_first(url):
    store = Store(url)
    ids = [store.create({"n": i}).id for i in range(3)]
    assert [r.id for r in store.recent()] == ids[::-1]
    assert len(store.recent(limit=2)) == 2


def test_settings_read_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("OPSYNTH_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("OPSYNTH_WORKERS", "3")
    monkeypatch.setenv("OPSYNTH_API_TOKEN", "")
    s = Settings()
    assert s.workers == 3 and s.api_token is None
    assert s.resolved_database_url.endswith("opsynth.db")
    monkeypatch.setenv("OPSYNTH_DATABASE_URL", "postgresql+psycopg://u@127.0.0.1/x")
    assert Settings().resolved_database_url == "postgresql+psycopg://u@127.0.0.1/x"


def test_a_result_arriving_after_a_cancel_does_not_overwrite_it(url):
    worker, server = Store(url), Store(url)
    row = worker.create({})
    worker.claim(row.id)
    worker.update(row.id, Status.TRAINING)
    server.update(row.id, Status.CANCELLED, error="cancelled by request")
    with pytest.raises(AlreadyFinishedError):
        worker.update(row.id, Status.DONE, result={"late": True})
    got = server.get(row.id)
    assert got.status == "cancelled" and got.result is None
    statuses = [e.data["status"] for e in server.events(row.id) if e.kind == "status"]
    assert statuses == ["planning", "training", "cancelled"]


def test_a_job_that_killed_the_server_three_times_is_given_up(url):
    store = Store(url)
    pid = store.create({}).id
    for _ in range(3):
        store.claim(pid)
        store.update(pid, Status.TRAINING)
        store.requeue_expired(now=LATER)
    got = store.get(pid)
    assert got.status == "failed" and "gave up after 3 attempts" in got.error
