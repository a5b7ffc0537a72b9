"""Durable storage of procedure requests and results (SQLAlchemy 2; SQLite or PostgreSQL).

One row per procedure request. A request moves queued → planning → training → done|failed
(or cancelled); a finished row (done, failed, cancelled) is never rewritten, but for one
patch: a done row whose oracle comparison was pending gets it
(:meth:`Store.complete_comparisons`). Large artifacts (models, normalisation statistics)
live in the artifacts folder, the row keeps their paths.

A running row holds a lease: the worker running it moves ``lease_expires_at`` forward with
each heartbeat, and every write of the worker names the attempt it runs, so a worker whose
lease has expired and whose job was requeued can no longer write (:class:`LeaseLostError`).
The schema is owned by the Alembic migrations of :mod:`opsynth.service.migrations`.
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Collection, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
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
    delete,
    event,
    func,
    or_,
    select,
    update,
)
from sqlalchemy.engine import Engine
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

logger = logging.getLogger(__name__)


MAX_ATTEMPTS = 3  # a job whose worker or server died this often is failed, not run again
DEFAULT_LEASE_S = 60.0  # how long a claim holds without a heartbeat, in seconds
# a done row's comparisons still pending this long after it was written are unavailable (the
# worker that was computing them died): the procedure stands without them. A dispatched job's
# worker holds a lease on its pending comparisons instead, heartbeat by heartbeat (the whole
# plant's oracle takes minutes), and they are unavailable once that lease lapses.
COMPARISONS_PENDING_S = DEFAULT_LEASE_S
# ... but not for ever: a done row's lease is extended for at most this long after the answer
# (the whole plant's slowest oracle took 17 min), so a hung worker's comparisons lapse
COMPARISONS_MAX_S = 3600.0
COMPARISONS_FINAL = ("done", "unavailable")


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


class LeaseLostError(StorageError):
    """A worker's attempt is no longer the procedure's: its lease expired and the job was
    requeued (or finished) by someone else, so it may not write."""


def _now() -> datetime:
    return datetime.now(UTC)


def _utc(t: datetime) -> datetime:
    """The time in UTC (SQLite hands back naive datetimes; they were written as UTC)."""
    return t if t.tzinfo else t.replace(tzinfo=UTC)


class _Record(BaseModel):
    """What the store hands out: a frozen copy of a row, read from its attributes."""

    model_config = ConfigDict(from_attributes=True, frozen=True)

    @field_validator(
        "created_at",
        "updated_at",
        "at",
        "lease_expires_at",
        "heartbeat_at",
        mode="after",
        check_fields=False,
    )
    @classmethod
    def _in_utc(cls, t: datetime | None) -> datetime | None:
        return None if t is None else _utc(t)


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
    lease_expires_at: datetime | None = None  # while running: when its claim lapses (UTC)
    heartbeat_at: datetime | None = None  # its worker's last heartbeat (UTC)
    owner: str | None = None  # the server that claimed it (host:pid:tag)


def comparisons_state(
    row: ProcedureRecord, now: datetime | None = None, pending_s: float = COMPARISONS_PENDING_S
) -> str | None:
    """A done row's comparisons (``done``, ``pending``, ``unavailable``; None for a row with
    no result): ``pending`` turns ``unavailable`` once the lease its worker holds on them
    lapses (no heartbeat: the worker died) or, for a row with no such lease (a job run by
    hand), once ``pending_s`` have passed since the row was written."""
    if row.status is not Status.DONE or not row.result:
        return None
    state = str(row.result.get("comparisons", "done"))
    now = now or _now()
    if state == "pending":
        if row.lease_expires_at is not None:
            lapsed = row.lease_expires_at < now
        else:
            lapsed = now - row.updated_at > timedelta(seconds=pending_s)
        if lapsed:
            return "unavailable"
    return state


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


class AuditRecord(_Record):
    """A write request: what (method, path, the procedure or base it named), when, its
    status, from which client address, with which token (its name), under which request id."""

    seq: int = 0
    at: datetime
    method: str
    path: str
    status: int
    target: str | None = None
    client: str | None = None
    token: str | None = None
    request_id: str | None = None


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
    # the lease of a running row (migration 0002); None on rows not running
    lease_expires_at: Mapped[datetime | None] = mapped_column(
        DateTime(timezone=True), nullable=True
    )
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    owner: Mapped[str | None] = mapped_column(String(128), nullable=True)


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


class AuditRow(Base):
    """One write request to the service (``api/middleware.py`` records every POST, PUT,
    PATCH and DELETE, refused ones too)."""

    __tablename__ = "audit"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=_now, index=True)
    method: Mapped[str] = mapped_column(String(8))
    path: Mapped[str] = mapped_column(String(512))
    status: Mapped[int] = mapped_column(Integer)
    target: Mapped[str | None] = mapped_column(String(128), nullable=True)
    client: Mapped[str | None] = mapped_column(String(64), nullable=True)
    token: Mapped[str | None] = mapped_column(String(64), nullable=True)
    request_id: Mapped[str | None] = mapped_column(String(64), nullable=True)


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


RUNNING = (Status.PLANNING.value, Status.TRAINING.value)
FINISHED = tuple(st.value for st in Status if st.finished)


class Store:
    """Procedure rows behind a small API; safe to share between threads and processes.

    ``migrate`` (the default) brings the schema to the newest migration first (servers, the
    CLI, tests); a worker opens a store the server has already migrated with
    ``migrate=False``."""

    def __init__(self, url: str, migrate: bool = True) -> None:
        self.engine = make_engine(url)
        if migrate:
            from opsynth.service.migrations import upgrade

            upgrade(self.engine)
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

    def claim(
        self, procedure_id: str, lease_s: float = DEFAULT_LEASE_S, owner: str | None = None
    ) -> bool:
        """Atomically move a queued procedure to planning, counting an attempt and taking a
        lease of ``lease_s`` seconds for ``owner``; False if someone else took it."""
        now = _now()
        with self._session() as s:
            res = s.execute(
                update(ProcedureRow)
                .where(ProcedureRow.id == procedure_id, ProcedureRow.status == Status.QUEUED.value)
                .values(
                    status=Status.PLANNING.value,
                    attempts=ProcedureRow.attempts + 1,
                    updated_at=now,
                    lease_expires_at=now + timedelta(seconds=lease_s),
                    heartbeat_at=None,
                    owner=owner,
                )
            )
            claimed = bool(getattr(res, "rowcount", 0))
            if claimed:
                s.add(
                    EventRow(procedure_id=procedure_id, kind="status", data={"status": "planning"})
                )
            return claimed

    def heartbeat(self, procedure_id: str, attempt: int, lease_s: float) -> bool:
        """Extend the lease of ``attempt`` by ``lease_s`` seconds from now, while it runs the
        job or, done, computes its pending comparisons (for at most COMPARISONS_MAX_S after
        the answer); False when that attempt no longer holds the row (requeued, finished, or
        another attempt runs)."""
        now = _now()
        with self._session() as s:
            res = s.execute(
                update(ProcedureRow)
                .where(
                    ProcedureRow.id == procedure_id,
                    ProcedureRow.attempts == attempt,
                    or_(
                        ProcedureRow.status.in_(RUNNING),
                        (ProcedureRow.status == Status.DONE.value)
                        & ProcedureRow.lease_expires_at.is_not(None)
                        & (ProcedureRow.updated_at > now - timedelta(seconds=COMPARISONS_MAX_S)),
                    ),
                )
                .values(heartbeat_at=now, lease_expires_at=now + timedelta(seconds=lease_s))
            )
            return bool(getattr(res, "rowcount", 0))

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

    def expired(self, now: datetime | None = None) -> list[tuple[str, int]]:
        """Running procedures whose lease has lapsed at ``now`` (or that have none: rows
        written before leases existed), as (id, attempt)."""
        now = now or _now()
        with self._session() as s:
            rows = s.execute(
                select(ProcedureRow.id, ProcedureRow.attempts).where(
                    ProcedureRow.status.in_(RUNNING),
                    or_(
                        ProcedureRow.lease_expires_at.is_(None),
                        ProcedureRow.lease_expires_at < now,
                    ),
                )
            )
            return [(r.id, r.attempts) for r in rows]

    def requeue(
        self,
        procedure_id: str,
        attempt: int,
        reason: str,
        max_attempts: int = MAX_ATTEMPTS,
        expired_at: datetime | None = None,
    ) -> Status | None:
        """Put attempt ``attempt`` of a running procedure back in the queue because of
        ``reason`` (its worker or server died), or fail it when it has had ``max_attempts``.

        Conditional on the row still running that attempt (and, with ``expired_at``, on its
        lease having lapsed by then), so of two servers seeing the same expired lease one
        acts. Returns the new status, or None when nothing was changed."""
        cond = [
            ProcedureRow.id == procedure_id,
            ProcedureRow.attempts == attempt,
            ProcedureRow.status.in_(RUNNING),
        ]
        if expired_at is not None:
            cond.append(
                or_(
                    ProcedureRow.lease_expires_at.is_(None),
                    ProcedureRow.lease_expires_at < expired_at,
                )
            )
        if attempt >= max_attempts:
            status, error = Status.FAILED, f"gave up after {attempt} attempts: {reason}"
            data: dict[str, Any] = {"status": status.value, "error": error}
        else:
            status, error = Status.QUEUED, None
            data = {"status": status.value, "reason": reason}
        with self._session() as s:
            res = s.execute(
                update(ProcedureRow)
                .where(*cond)
                .values(status=status.value, error=error, updated_at=_now(), lease_expires_at=None)
            )
            if not getattr(res, "rowcount", 0):
                return None
            s.add(EventRow(procedure_id=procedure_id, kind="status", data=data))
        logger.warning("procedure %s attempt %d: %s; now %s", procedure_id, attempt, reason, status)
        return status

    def requeue_expired(
        self,
        max_attempts: int = MAX_ATTEMPTS,
        now: datetime | None = None,
        skip: Collection[str] = (),
    ) -> list[str]:
        """Requeue (or fail, past ``max_attempts``) every running procedure whose lease has
        lapsed at ``now``: its server or its worker died, or the worker stopped. A lease
        still held, by this server's workers or another's, is left alone, and so are the
        ids in ``skip`` (a server's own jobs, which it kills before it requeues them)."""
        now = now or _now()
        done = []
        for pid, attempt in self.expired(now):
            if pid in skip:
                continue
            reason = "its lease expired (no heartbeat from its worker)"
            if self.requeue(pid, attempt, reason, max_attempts, expired_at=now) is not None:
                done.append(pid)
        if done:
            logger.info("requeued %d procedures whose lease expired: %s", len(done), done)
        return done

    def finished_before(self, cutoff: datetime) -> list[str]:
        """Ids of the procedures that finished (their last update) before ``cutoff`` (UTC)."""
        with self._session() as s:
            return list(
                s.scalars(
                    select(ProcedureRow.id).where(
                        ProcedureRow.status.in_(FINISHED), ProcedureRow.updated_at < cutoff
                    )
                )
            )

    def purge(self, finished_before: datetime) -> list[str]:
        """Delete the procedures finished before ``finished_before`` (UTC), their events and
        the family policies they trained (whose files lived in their artifacts); their ids."""
        ids = self.finished_before(finished_before)
        with self._session() as s:
            for k in range(0, len(ids), 500):  # bounded IN lists
                chunk = ids[k : k + 500]
                s.execute(delete(EventRow).where(EventRow.procedure_id.in_(chunk)))
                s.execute(delete(PolicyRow).where(PolicyRow.procedure_id.in_(chunk)))
                s.execute(
                    delete(ProcedureRow).where(
                        ProcedureRow.id.in_(chunk), ProcedureRow.status.in_(FINISHED)
                    )
                )
        if ids:
            logger.info("purged %d procedures finished before %s", len(ids), finished_before)
        return ids

    def existing(self, ids: list[str]) -> set[str]:
        """Which of ``ids`` are procedures in the store."""
        found: set[str] = set()
        with self._session() as s:
            for k in range(0, len(ids), 500):
                chunk = ids[k : k + 500]
                found.update(s.scalars(select(ProcedureRow.id).where(ProcedureRow.id.in_(chunk))))
        return found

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

    def policy(self, policy_id: str) -> PolicyRecord | None:
        """The stored policy ``policy_id``, if there is one."""
        with self._session() as s:
            row = s.get(PolicyRow, policy_id)
            return PolicyRecord.model_validate(row) if row is not None else None

    def add_audit(self, record: AuditRecord) -> None:
        """Append one write request to the audit trail."""
        with self._session() as s:
            s.add(AuditRow(**record.model_dump(exclude={"seq"})))

    def audit(self, limit: int = 100, after: int = 0) -> list[AuditRecord]:
        """The audit trail's rows with ``seq`` greater than ``after``, oldest first."""
        with self._session() as s:
            rows = s.scalars(
                select(AuditRow).where(AuditRow.seq > after).order_by(AuditRow.seq).limit(limit)
            ).all()
            return [AuditRecord.model_validate(r) for r in rows]

    def complete_comparisons(
        self, procedure_id: str, attempt: int | None, result: dict[str, Any]
    ) -> bool:
        """Patch a done row's result with its comparisons (the one rewrite of a finished row):
        only while the stored result's ``comparisons`` is ``pending``, only by the attempt
        that finished it (``attempt`` None: a job run by hand) and only if the procedure's
        steps are those stored (an operator's procedure never changes under them); a row whose
        worker holds its comparisons is patched once, by whichever patch comes first. Adds a
        ``comparisons`` event. False (nothing written) if any of that does not hold."""
        state = result.get("comparisons")
        if state not in COMPARISONS_FINAL:
            raise ValueError(f"comparisons must be one of {COMPARISONS_FINAL}, got {state!r}")
        with self._session() as s:
            row = s.get(ProcedureRow, procedure_id)
            if row is None:
                raise ProcedureNotFoundError(f"no procedure with id {procedure_id!r}")
            old = row.result or {}
            if (
                row.status != Status.DONE.value
                or (attempt is not None and row.attempts != attempt)
                or old.get("comparisons") != "pending"
                or _steps(old) != _steps(result)
            ):
                return False
            cond = [
                ProcedureRow.id == procedure_id,
                ProcedureRow.status == Status.DONE.value,
                ProcedureRow.attempts == row.attempts,
            ]
            if row.lease_expires_at is not None:
                # held by its worker: the first patch ends the lease, so of two racing patches
                # (the worker's and the dispatcher's "unavailable") only one is written
                cond.append(ProcedureRow.lease_expires_at.is_not(None))
            res = s.execute(
                update(ProcedureRow)
                .where(*cond)
                .values(result=result, updated_at=_now(), lease_expires_at=None)
            )
            if not getattr(res, "rowcount", 0):
                return False
            kpis = (result.get("procedure") or {}).get("kpis") or {}
            oracle = (kpis.get("oracle") or {}).get("reward")
            data = {"comparisons": state, "oracle_reward": oracle}
            s.add(EventRow(procedure_id=procedure_id, kind="comparisons", data=data))
        return True

    def add_event(self, procedure_id: str, kind: str, data: dict[str, Any]) -> None:
        with self._session() as s:
            s.add(EventRow(procedure_id=procedure_id, kind=kind, data=data))

    def new_events(self, after: int | None) -> tuple[int, set[str]]:
        """The newest event's ``seq`` and the procedures with events past ``after`` (every
        procedure's events: one query for all the event streams of a server; None: only the
        newest ``seq``, 0 when there is no event)."""
        with self._session() as s:
            if after is None:
                return int(s.scalar(select(func.max(EventRow.seq))) or 0), set()
            rows = s.execute(
                select(EventRow.procedure_id, func.max(EventRow.seq))
                .where(EventRow.seq > after)
                .group_by(EventRow.procedure_id)
            ).all()
        newest = max((int(seq) for _, seq in rows), default=after)
        return newest, {str(pid) for pid, _ in rows}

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
        attempt: int | None = None,
        lease_s: float | None = None,
    ) -> ProcedureRecord:
        """Move a procedure to ``status``; raises AlreadyFinishedError on a finished one and,
        when a worker names its ``attempt``, LeaseLostError once that attempt is not the
        row's (its lease expired and the job was requeued). A finished row keeps no lease,
        but a done one whose worker goes on to its pending comparisons (``lease_s``: it holds
        them that long, and heartbeats).

        The write is conditional on the row not being finished (one UPDATE ... WHERE), so two
        processes racing (a worker's result and a cancel) cannot both win, on SQLite too.
        """
        values: dict[str, Any] = {"status": status.value, "updated_at": _now()}
        if result is not None:
            values["result"] = result
        if error is not None:
            values["error"] = error
        if status.finished:
            keep = lease_s if status is Status.DONE else None
            values["lease_expires_at"] = None if keep is None else _now() + timedelta(seconds=keep)
        cond = [ProcedureRow.id == procedure_id, ProcedureRow.status.not_in(FINISHED)]
        if attempt is not None:
            cond += [ProcedureRow.attempts == attempt, ProcedureRow.status.in_(RUNNING)]
        with self._session() as s:
            res = s.execute(update(ProcedureRow).where(*cond).values(**values))
            if not getattr(res, "rowcount", 0):
                row = s.get(ProcedureRow, procedure_id)
                if row is None:
                    raise ProcedureNotFoundError(f"no procedure with id {procedure_id!r}")
                if Status(row.status).finished:
                    raise AlreadyFinishedError(
                        f"procedure {procedure_id} is {row.status}; a finished procedure is "
                        "never rewritten"
                    )
                raise LeaseLostError(
                    f"procedure {procedure_id}: attempt {attempt} lost its lease (the row is "
                    f"{row.status}, attempt {row.attempts})"
                )
            data: dict[str, Any] = {"status": status.value}
            if error is not None:
                data["error"] = error
            s.add(EventRow(procedure_id=procedure_id, kind="status", data=data))
        return self.get(procedure_id)


def _steps(result: dict[str, Any]) -> Any:
    return (result.get("procedure") or {}).get("steps")
