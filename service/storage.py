"""Durable storage of procedure requests and results (SQLAlchemy 2; SQLite or PostgreSQL).

One row per procedure request. A request moves queued → planning → training → done|failed
(or cancelled); a finished row (done, failed, cancelled) is never rewritten. Large artifacts
(models, normalisation statistics) live in the artifacts folder, the row keeps their paths.
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from enum import StrEnum
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator
from sqlalchemy import (
    JSON,
    DateTime,
    ForeignKey,
    Integer,
    String,
    Text,
    create_engine,
    event,
    select,
    update,
)
from sqlalchemy.engine import Engine
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

logger = logging.getLogger(__name__)


MAX_ATTEMPTS = 3  # a job that has taken the server down this often is not run again


class Status(StrEnum):
    QUEUED = "queued"
    PLANNING = "planning"
    TRAINING = "training"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def finished(self) -> bool:
        return self in (Status.DONE, Status.FAILED, Status.CANCELLED)


class StorageError(Exception):
    """Base of the storage errors."""


class ProcedureNotFoundError(StorageError):
    """No procedure with that id."""


class UnreadableResultError(StorageError):
    """A stored result this version cannot read (kept as stored; the message says why)."""


class AlreadyFinishedError(StorageError):
    """A finished procedure is never rewritten."""


def _now() -> datetime:
    return datetime.now(UTC)


def _utc(t: datetime) -> datetime:
    """The time in UTC (SQLite hands back naive datetimes; they were written as UTC)."""
    return t if t.tzinfo else t.replace(tzinfo=UTC)


class _Record(BaseModel):
    """What the store hands out: a frozen copy of a row, read from its attributes."""

    model_config = ConfigDict(from_attributes=True, frozen=True)

    @field_validator("created_at", "updated_at", "at", mode="after", check_fields=False)
    @classmethod
    def _in_utc(cls, t: datetime) -> datetime:
        return _utc(t)


class ProcedureRecord(_Record):
    """One procedure request: its status, request, stored result (JSON) and error."""

    id: str
    status: Status
    request: dict[str, Any]
    result: dict[str, Any] | None
    error: str | None
    attempts: int
    created_at: datetime
    updated_at: datetime


class ProcedureListing(_Record):
    """A procedure in a listing: no result, but whether a stored policy answered it."""

    id: str
    status: Status
    request: dict[str, Any]
    error: str | None
    created_at: datetime
    reused: bool

    @field_validator("reused", mode="before")
    @classmethod
    def _any_policy(cls, v: object) -> bool:
        return bool(v)  # the stored result's "reused" (a policy, or null)


class EventRecord(_Record):
    """One progress event: ``seq`` orders a procedure's events; ``data`` is JSON."""

    seq: int
    kind: str
    data: dict[str, Any]
    at: datetime


class PolicyRecord(_Record):
    """A stored family policy: the scenario ranges it covers, its run folder, who trained it."""

    id: str
    scenario: str
    fixed: dict[str, float]
    ranges: dict[str, tuple[float, float]]
    run_dir: str
    trained_by: str = Field(validation_alias="procedure_id")
    metrics: dict[str, Any]
    created_at: datetime


class Base(DeclarativeBase):
    pass


class ProcedureRow(Base):
    __tablename__ = "procedures"

    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    status: Mapped[str] = mapped_column(String(16), index=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    attempts: Mapped[int] = mapped_column(default=0)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=_now)
    updated_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=_now)


class EventRow(Base):
    """One progress event of a procedure: a status change or a training progress report."""

    __tablename__ = "events"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    procedure_id: Mapped[str] = mapped_column(
        String(36), ForeignKey("procedures.id", ondelete="CASCADE"), index=True
    )
    kind: Mapped[str] = mapped_column(String(32))
    data: Mapped[dict[str, Any]] = mapped_column(JSON)
    at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=_now)


class PolicyRow(Base):
    """A policy trained over a family of scenarios (parameter ranges), kept for reuse.

    ``family`` identifies what the policy is for: knowledge base and version, scenario,
    manipulated elements with their ranges and rate limits, objective (a JSON key).
    """

    __tablename__ = "policies"

    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    family: Mapped[str] = mapped_column(Text, index=True)
    scenario: Mapped[str] = mapped_column(String(64))
    fixed: Mapped[dict[str, Any]] = mapped_column(JSON)
    ranges: Mapped[dict[str, Any]] = mapped_column(JSON)
    run_dir: Mapped[str] = mapped_column(Text)
    procedure_id: Mapped[str] = mapped_column(String(36))
    metrics: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=_now)

    def covers(self, values: dict[str, float]) -> bool:
        """Whether scenario parameters ``values`` lie inside this policy's family."""
        for name, v in values.items():
            if name in self.ranges:
                lo, hi = self.ranges[name]
                if not lo - 1e-9 <= v <= hi + 1e-9:
                    return False
            elif name in self.fixed and abs(self.fixed[name] - v) > 1e-9:
                return False
        return True


def make_engine(url: str) -> Engine:
    """An engine for ``url``; SQLite files get their folder created, WAL and a busy timeout."""
    if url.startswith("sqlite:///") and not url.endswith(":memory:"):
        Path(url.removeprefix("sqlite:///")).parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(url, pool_pre_ping=True)
    if engine.dialect.name == "sqlite":

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA busy_timeout=10000")
            cur.close()

    return engine


class Store:
    """Procedure rows behind a small API; safe to share between threads and processes."""

    def __init__(self, url: str) -> None:
        self.engine = make_engine(url)
        Base.metadata.create_all(self.engine)  # schema created at start-up
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)

    @contextmanager
    def _session(self) -> Iterator[Session]:
        with self._sessions.begin() as session:
            yield session

    def create(self, request: dict[str, Any]) -> ProcedureRecord:
        row = ProcedureRow(id=str(uuid.uuid4()), status=Status.QUEUED.value, request=request)
        with self._session() as s:
            s.add(row)
        logger.info("procedure %s queued", row.id)
        return ProcedureRecord.model_validate(row)

    def get(self, procedure_id: str) -> ProcedureRecord:
        with self._session() as s:
            row = s.get(ProcedureRow, procedure_id)
            if row is None:
                raise ProcedureNotFoundError(f"no procedure with id {procedure_id!r}")
            return ProcedureRecord.model_validate(row)

    def recent(self, limit: int = 100, offset: int = 0) -> list[ProcedureListing]:
        """Newest first, without the results (trajectories are large; a listing needs none):
        id, status, request, error, created_at and whether a stored policy answered."""
        with self._session() as s:
            rows = s.execute(
                select(
                    ProcedureRow.id,
                    ProcedureRow.status,
                    ProcedureRow.request,
                    ProcedureRow.error,
                    ProcedureRow.created_at,
                    ProcedureRow.result["reused"].label("reused"),
                )
                .order_by(ProcedureRow.created_at.desc())
                .limit(limit)
                .offset(offset)
            )
            return [ProcedureListing.model_validate(r) for r in rows]

    def claim(self, procedure_id: str) -> bool:
        """Atomically move a queued procedure to planning; False if someone else took it."""
        with self._session() as s:
            res = s.execute(
                update(ProcedureRow)
                .where(ProcedureRow.id == procedure_id, ProcedureRow.status == Status.QUEUED.value)
                .values(
                    status=Status.PLANNING.value,
                    attempts=ProcedureRow.attempts + 1,
                    updated_at=_now(),
                )
            )
            claimed = bool(getattr(res, "rowcount", 0))
            if claimed:
                s.add(
                    EventRow(procedure_id=procedure_id, kind="status", data={"status": "planning"})
                )
            return claimed

    def next_queued(self, limit: int) -> list[str]:
        """Ids of the oldest queued procedures."""
        with self._session() as s:
            rows = s.scalars(
                select(ProcedureRow.id)
                .where(ProcedureRow.status == Status.QUEUED.value)
                .order_by(ProcedureRow.created_at)
                .limit(limit)
            )
            return list(rows)

    def requeue_unfinished(self) -> list[str]:
        """Put rows left running by a dead server back in the queue (at start-up)."""
        running = [Status.PLANNING.value, Status.TRAINING.value]
        with self._session() as s:
            ids = list(s.scalars(select(ProcedureRow.id).where(ProcedureRow.status.in_(running))))
            for pid in ids:
                row = s.get(ProcedureRow, pid)
                if row is not None and row.attempts >= MAX_ATTEMPTS:
                    reason = f"gave up after {row.attempts} attempts (the server died each time)"
                    row.status, row.error, row.updated_at = Status.FAILED.value, reason, _now()
                    s.add(
                        EventRow(
                            procedure_id=pid,
                            kind="status",
                            data={"status": "failed", "error": reason},
                        )
                    )
                    continue
                s.execute(
                    update(ProcedureRow)
                    .where(ProcedureRow.id == pid)
                    .values(status=Status.QUEUED.value, updated_at=_now())
                )
                s.add(
                    EventRow(
                        procedure_id=pid,
                        kind="status",
                        data={"status": "queued", "reason": "requeued after a restart"},
                    )
                )
        if ids:
            logger.info("requeued %d procedures left running: %s", len(ids), ids)
        return ids

    def add_policy(
        self,
        family: str,
        scenario: str,
        fixed: dict[str, float],
        ranges: dict[str, list[float]],
        run_dir: str,
        procedure_id: str,
        metrics: dict[str, Any],
    ) -> PolicyRecord:
        row = PolicyRow(
            id=str(uuid.uuid4()),
            family=family,
            scenario=scenario,
            fixed=fixed,
            ranges=ranges,
            run_dir=run_dir,
            procedure_id=procedure_id,
            metrics=metrics,
        )
        with self._session() as s:
            s.add(row)
        logger.info("policy %s stored for %s %s", row.id, scenario, ranges)
        return PolicyRecord.model_validate(row)

    def find_policy(self, family: str, values: dict[str, float]) -> PolicyRecord | None:
        """The newest stored policy of ``family`` whose ranges cover ``values``."""
        with self._session() as s:
            rows = s.scalars(
                select(PolicyRow)
                .where(PolicyRow.family == family)
                .order_by(PolicyRow.created_at.desc())
            )
            for row in rows:
                if row.covers(values) and Path(row.run_dir).is_dir():
                    return PolicyRecord.model_validate(row)
        return None

    def add_event(self, procedure_id: str, kind: str, data: dict[str, Any]) -> None:
        with self._session() as s:
            s.add(EventRow(procedure_id=procedure_id, kind=kind, data=data))

    def events(self, procedure_id: str, after: int = 0) -> list[EventRecord]:
        """Events of a procedure with ``seq`` greater than ``after``, oldest first."""
        with self._session() as s:
            rows = s.scalars(
                select(EventRow)
                .where(EventRow.procedure_id == procedure_id, EventRow.seq > after)
                .order_by(EventRow.seq)
            )
            return [EventRecord.model_validate(r) for r in rows]

    def update(
        self,
        procedure_id: str,
        status: Status,
        result: dict[str, Any] | None = None,
        error: str | None = None,
    ) -> ProcedureRecord:
        """Move a procedure to ``status``; raises AlreadyFinishedError on a finished one.

        The write is conditional on the row not being finished (one UPDATE ... WHERE), so two
        processes racing (a worker's result and a cancel) cannot both win, on SQLite too.
        """
        finished = [st.value for st in Status if st.finished]
        values: dict[str, Any] = {"status": status.value, "updated_at": _now()}
        if result is not None:
            values["result"] = result
        if error is not None:
            values["error"] = error
        with self._session() as s:
            res = s.execute(
                update(ProcedureRow)
                .where(ProcedureRow.id == procedure_id, ProcedureRow.status.not_in(finished))
                .values(**values)
            )
            if not getattr(res, "rowcount", 0):
                row = s.get(ProcedureRow, procedure_id)
                if row is None:
                    raise ProcedureNotFoundError(f"no procedure with id {procedure_id!r}")
                raise AlreadyFinishedError(
                    f"procedure {procedure_id} is {row.status}; a finished procedure is never "
                    "rewritten"
                )
            data: dict[str, Any] = {"status": status.value}
            if error is not None:
                data["error"] = error
            s.add(EventRow(procedure_id=procedure_id, kind="status", data=data))
        return self.get(procedure_id)
