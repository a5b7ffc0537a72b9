"""The database schema's Alembic migrations, run by :class:`~opsynth.service.storage.Store`.

``upgrade(engine)`` brings a database to :data:`HEAD`: an empty one gets the whole schema, one
made before migrations existed (tables, no ``alembic_version``) is stamped as revision 0001
(the schema of that release) and upgraded from there. Two processes upgrading the same
database at once take turns: a lock file beside a SQLite database, an advisory lock on
PostgreSQL (in ``env.py``). A database already at the head is recognised by one query, without
loading Alembic.
"""

from __future__ import annotations

import fcntl
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import inspect, text
from sqlalchemy.engine import Engine

logger = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent
BASELINE = "0001"  # the schema as the releases before migrations created it
HEAD = "0003"  # the newest revision; tests/service/test_migrations.py checks it is the head
POSTGRES_LOCK_KEY = 0x6F7073796E7468  # pg_advisory_xact_lock key of opsynth's migrations


def config(connection: Any) -> Any:
    """An Alembic config of these migrations that runs on ``connection``."""
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(HERE))
    cfg.attributes["connection"] = connection
    return cfg


def current(engine: Engine) -> str | None:
    """The revision the database is at; None if it has no ``alembic_version`` table."""
    if "alembic_version" not in inspect(engine).get_table_names():
        return None
    with engine.connect() as conn:
        return conn.execute(text("SELECT version_num FROM alembic_version")).scalar()


@contextmanager
def _sqlite_lock(engine: Engine) -> Iterator[None]:
    """Exclusive while it lasts among processes migrating the same SQLite file."""
    database = engine.url.database
    if engine.dialect.name != "sqlite" or not database or database == ":memory:":
        yield
        return
    with open(f"{database}.migrate-lock", "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def upgrade(engine: Engine, revision: str = "head") -> None:
    """Migrate the database of ``engine`` to ``revision`` (default the newest)."""
    if revision == "head" and current(engine) == HEAD:
        return
    from alembic import command

    with _sqlite_lock(engine), engine.begin() as conn:
        cfg = config(conn)
        tables = set(inspect(conn).get_table_names())
        if "procedures" in tables and "alembic_version" not in tables:
            logger.info("database made before migrations: stamping it %s", BASELINE)
            command.stamp(cfg, BASELINE)
        command.upgrade(cfg, revision)
    logger.info("database schema at %s", current(engine))
