"""Alembic's environment: runs the migrations on the connection the caller hands over
(``config.attributes["connection"]``, see :func:`opsynth.service.migrations.config`)."""

from __future__ import annotations

from alembic import context
from sqlalchemy import text

from opsynth.service.migrations import POSTGRES_LOCK_KEY
from opsynth.service.storage import Base

connection = context.config.attributes.get("connection")
if connection is None:
    raise RuntimeError(
        "opsynth's migrations run through opsynth.service.migrations.upgrade (the server does "
        "it at start-up), not from an alembic.ini"
    )
context.configure(
    connection=connection,
    target_metadata=Base.metadata,
    render_as_batch=connection.dialect.name == "sqlite",
)
with context.begin_transaction():
    if connection.dialect.name == "postgresql":
        # servers starting together on one database take turns; released at commit
        connection.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": POSTGRES_LOCK_KEY})
    context.run_migrations()
