"""Migrations: a database made by the release before migrations is upgraded in place, rows
kept; a new database gets the same schema as the models; the migrations ship in the wheel."""

import sqlite3
import tomllib
from pathlib import Path

from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory

from opsynth.service import migrations
from opsynth.service.storage import Base, Status, Store

ROOT = Path(__file__).resolve().parents[2]

# The schema exactly as opsynth 0.1.0 (before migrations) created it: SQLAlchemy's
# create_all on SQLite, read back from sqlite_master.
RELEASE_0_1_0 = """
CREATE TABLE procedures (
    id VARCHAR(36) NOT NULL,
    status VARCHAR(16) NOT NULL,
    request JSON NOT NULL,
    result JSON,
    error TEXT,
    attempts INTEGER NOT NULL,
    created_at DATETIME NOT NULL,
    updated_at DATETIME NOT NULL,
    PRIMARY KEY (id)
);
CREATE INDEX ix_procedures_status ON procedures (status);
CREATE TABLE policies (
    id VARCHAR(36) NOT NULL,
    family TEXT NOT NULL,
    scenario VARCHAR(64) NOT NULL,
    fixed JSON NOT NULL,
    ranges JSON NOT NULL,
    run_dir TEXT NOT NULL,
    procedure_id VARCHAR(36) NOT NULL,
    metrics JSON NOT NULL,
    created_at DATETIME NOT NULL,
    PRIMARY KEY (id)
);
CREATE INDEX ix_policies_family ON policies (family);
CREATE TABLE events (
    seq INTEGER NOT NULL,
    procedure_id VARCHAR(36) NOT NULL,
    kind VARCHAR(32) NOT NULL,
    data JSON NOT NULL,
    at DATETIME NOT NULL,
    PRIMARY KEY (seq),
    FOREIGN KEY(procedure_id) REFERENCES procedures (id) ON DELETE CASCADE
);
CREATE INDEX ix_events_procedure_id ON events (procedure_id);
"""
T0 = "2026-12-01 10:00:00.000000"
DONE_ID = "11111111-1111-4111-8111-111111111111"
RUNNING_ID = "22222222-2222-4222-8222-222222222222"


def old_database(path: Path) -> None:
    """A database of the old release: a finished procedure with its events and policy, and
    one the old server left in training when it was killed."""
    with sqlite3.connect(path) as conn:
        conn.executescript(RELEASE_0_1_0)
        conn.executemany(
            "INSERT INTO procedures VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            [
                (DONE_ID, "done", '{"n": 1}', '{"kpis": {"reward": 27.5}}', None, 1, T0, T0),
                (RUNNING_ID, "training", '{"n": 2}', None, None, 1, T0, T0),
            ],
        )
        conn.execute(
            "INSERT INTO events (procedure_id, kind, data, at) VALUES (?, 'status', ?, ?)",
            (DONE_ID, '{"status": "done"}', T0),
        )
        conn.execute(
            "INSERT INTO policies VALUES (?, 'fam', 'mal03', '{}', ?, '/r', ?, '{}', ?)",
            ("33333333-3333-4333-8333-333333333333", '{"magnitude": [0.9, 1.2]}', DONE_ID, T0),
        )


def schema_drift(store: Store) -> list:
    with store.engine.connect() as conn:
        return compare_metadata(MigrationContext.configure(conn), Base.metadata)


def test_a_database_of_the_previous_release_is_upgraded_with_its_rows(tmp_path):
    db = tmp_path / "opsynth.db"
    old_database(db)
    store = Store(f"sqlite:///{db}")  # what a server of this release does at start-up
    assert migrations.current(store.engine) == migrations.HEAD
    assert schema_drift(store) == []
    done = store.get(DONE_ID)
    assert done.status == "done" and done.result == {"kpis": {"reward": 27.5}}
    assert [e.data for e in store.events(DONE_ID)] == [{"status": "done"}]
    assert store.find_policy("fam", {"magnitude": 1.0}) is None  # its run folder is gone
    # the old server's running row has no lease: it counts as expired and is run again
    assert store.requeue_expired() == [RUNNING_ID]
    assert store.get(RUNNING_ID).status == Status.QUEUED
    assert store.claim(RUNNING_ID) and store.get(RUNNING_ID).attempts == 2
    Store(f"sqlite:///{db}")  # a second start-up finds it at the head: nothing to do
    assert migrations.current(store.engine) == migrations.HEAD


def test_a_new_database_gets_the_schema_of_the_models(tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'new.db'}")
    assert migrations.current(store.engine) == migrations.HEAD
    assert schema_drift(store) == []


def test_head_is_the_last_revision_and_the_wheel_ships_the_migrations():
    cfg = migrations.config(None)
    script = ScriptDirectory.from_config(cfg)
    assert script.get_heads() == [migrations.HEAD]
    chain = [r.revision for r in script.walk_revisions()][::-1]
    assert chain[0] == migrations.BASELINE and chain[-1] == migrations.HEAD
    assert chain == sorted(chain)  # one line of revisions, numbered in order
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert {"opsynth.service.migrations", "opsynth.service.migrations.versions"} <= set(
        setup["packages"]
    )
    assert "script.py.mako" in setup["package-data"]["opsynth.service.migrations"]
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert any(d.startswith("alembic") for d in deps)
