"""Retention: finished procedures past it go with their events, policies and artifacts (by the
server's dispatcher and by `opsynth gc`); queued and running ones, and recent ones, stay."""

import json
import os
import uuid
from datetime import UTC, datetime, timedelta

import pytest
from pydantic import ValidationError
from sqlalchemy import update

from opsynth.service.cli import main
from opsynth.service.jobs import Dispatcher, LocalProcessBackend, Retention, collect_garbage
from opsynth.service.settings import Settings, get_settings
from opsynth.service.storage import ProcedureRow, Status, Store

OLD = datetime.now(UTC) - timedelta(days=40)


@pytest.fixture
def data_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("OPSYNTH_DATA_DIR", str(tmp_path))
    monkeypatch.delenv("OPSYNTH_DATABASE_URL", raising=False)
    monkeypatch.delenv("OPSYNTH_RETENTION_DAYS", raising=False)
    get_settings.cache_clear()
    yield tmp_path
    get_settings.cache_clear()


def populate(settings):
    """Procedures of every kind, each with an artifacts folder; ``old`` ones 40 days old."""
    store = Store(settings.resolved_database_url)
    ids = {}
    for name, status, old in [
        ("old_done", Status.DONE, True),
        ("old_failed", Status.FAILED, True),
        ("old_running", Status.TRAINING, True),
        ("old_queued", Status.QUEUED, True),
        ("new_done", Status.DONE, False),
    ]:
        pid = store.create({"name": name}).id
        if status is Status.TRAINING:
            store.claim(pid)
        if status is not Status.QUEUED:
            store.update(pid, status)
        if old:
            with store.engine.begin() as conn:
                conn.execute(
                    update(ProcedureRow).where(ProcedureRow.id == pid).values(updated_at=OLD)
                )
        folder = settings.artifacts_dir / pid / "run"
        folder.mkdir(parents=True)
        (folder / "model.zip").write_bytes(b"x" * 1000)
        ids[name] = pid
    store.add_policy(
        "fam", "mal03", {}, {"magnitude": [0.9, 1.2]}, str(folder), ids["old_done"], {}
    )
    orphan = settings.artifacts_dir / str(uuid.uuid4())  # left by an interrupted collection
    orphan.mkdir()
    (orphan / "x").write_bytes(b"y" * 500)
    os.utime(orphan, (OLD.timestamp(), OLD.timestamp()))
    (settings.artifacts_dir / "not-a-procedure").mkdir()
    return store, ids, orphan


def test_collect_garbage_deletes_old_finished_procedures_only(data_dir):
    settings = Settings()
    store, ids, orphan = populate(settings)
    dry = collect_garbage(store, settings.artifacts_dir, 30, dry_run=True)
    assert sorted(dry.procedures) == sorted([ids["old_done"], ids["old_failed"]])
    assert (settings.artifacts_dir / ids["old_done"]).is_dir() and orphan.is_dir()

    report = collect_garbage(store, settings.artifacts_dir, 30)
    assert sorted(report.procedures) == sorted(dry.procedures)
    assert sorted(report.folders) == sorted([*dry.procedures, orphan.name])
    assert report.bytes_freed == dry.bytes_freed == 2 * 1000 + 500
    left = {r.id for r in store.recent()}
    assert left == {ids["old_running"], ids["old_queued"], ids["new_done"]}
    assert store.events(ids["old_done"]) == []
    assert store.find_policy("fam", {"magnitude": 1.0}) is None
    remaining = {p.name for p in settings.artifacts_dir.iterdir()}
    assert remaining == {*left, "not-a-procedure"}
    with pytest.raises(ValueError, match="must be positive"):
        collect_garbage(store, settings.artifacts_dir, 0)


def test_the_dispatcher_applies_the_retention(data_dir):
    settings = Settings()
    store, ids, _ = populate(settings)
    backend = LocalProcessBackend(1, start_method="fork")
    d = Dispatcher(
        store, backend, "", settings.artifacts_dir, retention=Retention(days=30, interval_s=3600)
    )
    store.update(ids["old_queued"], Status.CANCELLED)  # so that the tick starts no job
    d.tick()
    assert {r.id for r in store.recent()} == {
        ids["old_running"],
        ids["new_done"],
        ids["old_queued"],
    }
    d.tick()  # the next collection is an hour away: nothing more is looked at
    assert not (settings.artifacts_dir / ids["old_done"]).exists()


def test_opsynth_gc_reports_and_deletes(data_dir, capsys):
    _, ids, _ = populate(Settings())
    assert main(["gc", "--dry-run", "--json"]) == 0  # the default retention: 30 days
    dry = json.loads(capsys.readouterr().out)
    assert dry["dry_run"] and sorted(dry["procedures"]) == sorted(
        [ids["old_done"], ids["old_failed"]]
    )
    assert main(["gc"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("deleted 2 procedures finished before ") and "3 artifact folders" in out
    assert main(["gc", "--older-than-days", "50", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["procedures"] == []


@pytest.mark.parametrize(
    ("env", "argv", "message"),
    [
        ({"OPSYNTH_RETENTION_DAYS": "0"}, ["gc"], "retention is off (OPSYNTH_RETENTION_DAYS=0)"),
        ({}, ["gc", "--older-than-days", "0"], "--older-than-days 0: must be a positive"),
        ({}, ["gc", "--older-than-days", "nan"], "--older-than-days nan: must be a positive"),
        ({"OPSYNTH_RETENTION_DAYS": "-1"}, ["gc"], "bad settings"),
    ],
)
def test_opsynth_gc_refuses_bad_input_in_one_line(
    data_dir, monkeypatch, capsys, env, argv, message
):
    Store(Settings().resolved_database_url)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    get_settings.cache_clear()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_opsynth_gc_without_a_database_says_so(data_dir, capsys):
    assert main(["gc"]) == 2
    assert "no database at" in capsys.readouterr().err
    assert not (data_dir / "opsynth.db").exists()


def test_heartbeat_must_be_shorter_than_the_lease(monkeypatch):
    message = r"heartbeat_s \(2\.0\) must be below lease_s \(2\.0\)"
    with pytest.raises(ValidationError, match=message):
        Settings(lease_s=2, heartbeat_s=2)
    monkeypatch.setenv("OPSYNTH_RETENTION_DAYS", "7.5")
    assert Retention.from_settings(Settings()) == Retention(days=7.5, interval_s=3600.0)
