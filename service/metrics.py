"""What ``GET /metrics`` reports (Prometheus text format), read from the store at each scrape.

The figures come from the database, not from counters kept in the server process, so that
they are the same whichever server of a shared database is scraped, survive a restart, and
count the jobs that ran in worker processes or on Ray:

- ``opsynth_procedures{status}`` (gauge): stored procedures by status;
- ``opsynth_queue_depth`` (gauge): procedures waiting for a worker;
- ``opsynth_jobs_running`` (gauge): this server's worker processes (or Ray tasks) running now;
- ``opsynth_worker_capacity`` (gauge): jobs this server runs at once (``OPSYNTH_WORKERS``);
- ``opsynth_stage_duration_seconds{stage}`` (histogram): time spent in each stage
  (``queued``, ``planning``, ``training``): the planner's and the training's time;
- ``opsynth_job_duration_seconds{status}`` (histogram): submission to end, finished procedures;
- ``opsynth_procedures_failed{reason}`` (gauge): stored failed procedures by reason
  (``planning``, ``worker_died``, ``timeout``, ``internal``, ``pipeline``).

The histograms and failure counts cover the stored procedures (the last ``window`` by
submission time, default 10,000); a retention clean-up that removes procedures lowers them.
"""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Iterable, Iterator, Sequence
from datetime import datetime

from prometheus_client.core import GaugeMetricFamily, HistogramMetricFamily, Metric
from prometheus_client.registry import Collector
from sqlalchemy import func, select

from opsynth.service.storage import EventRow, ProcedureRow, Status, Store

BUCKETS_S: tuple[float, ...] = (0.1, 0.5, 1, 2, 5, 10, 30, 60, 120, 300, 600, 1800, 3600)

# a failed procedure's error text -> its reason label (first match; few labels, by design)
_REASONS: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("planning", re.compile(r"^planning failed|no plan", re.IGNORECASE)),
    ("worker_died", re.compile(r"worker ended without a result|lease expired", re.IGNORECASE)),
    ("timeout", re.compile(r"time ?limit|timed out|timeout", re.IGNORECASE)),
    ("internal", re.compile(r"^internal error", re.IGNORECASE)),
)


def failure_reason(error: str | None) -> str:
    """The reason label of a failed procedure's error text (``pipeline`` for the rest)."""
    for label, pattern in _REASONS:
        if error and pattern.search(error):
            return label
    return "pipeline"


def _histogram(name: str, doc: str, label: str, samples: dict[str, list[float]]) -> Metric:
    metric = HistogramMetricFamily(name, doc, labels=[label])
    for key in sorted(samples):
        values = samples[key]
        buckets = [(str(b), float(sum(v <= b for v in values))) for b in BUCKETS_S]
        buckets.append(("+Inf", float(len(values))))
        metric.add_metric([key], buckets, sum_value=float(sum(values)))
    return metric


def stage_durations(events: Iterable[tuple[str, str, datetime]]) -> dict[str, list[float]]:
    """Seconds spent in each stage, from ``(procedure id, status, at)`` status events in
    order: a stage lasts from its event to the procedure's next one (a stage still running
    is not counted)."""
    out: dict[str, list[float]] = defaultdict(list)
    last: dict[str, tuple[str, datetime]] = {}
    for pid, status, at in events:
        if pid in last:
            stage, since = last[pid]
            out[stage].append(max(0.0, (at - since).total_seconds()))
        last[pid] = (status, at)
    return out


class StoreCollector(Collector):
    """The metrics of the module docstring for one store and one server's backend."""

    def __init__(self, store: Store, running: int, capacity: int, window: int = 10_000) -> None:
        self.store = store
        self.running = running
        self.capacity = capacity
        self.window = window

    def collect(self) -> Iterator[Metric]:
        finished = [s.value for s in Status if s.finished]
        with self.store.engine.connect() as conn:
            counts = dict(
                conn.execute(
                    select(ProcedureRow.status, func.count()).group_by(ProcedureRow.status)
                ).all()
            )
            recent = (
                select(ProcedureRow.id)
                .order_by(ProcedureRow.created_at.desc())
                .limit(self.window)
                .subquery()
            )
            rows: Sequence[tuple[str, str, str | None, datetime, datetime]] = [
                tuple(r)  # type: ignore[misc]
                for r in conn.execute(
                    select(
                        ProcedureRow.id,
                        ProcedureRow.status,
                        ProcedureRow.error,
                        ProcedureRow.created_at,
                        ProcedureRow.updated_at,
                    ).where(ProcedureRow.id.in_(select(recent.c.id)))
                ).all()
            ]
            events = conn.execute(
                select(EventRow.procedure_id, EventRow.data, EventRow.at)
                .where(EventRow.kind == "status", EventRow.procedure_id.in_(select(recent.c.id)))
                .order_by(EventRow.seq)
            ).all()

        by_status = GaugeMetricFamily(
            "opsynth_procedures", "Stored procedures by status.", labels=["status"]
        )
        for status in Status:
            by_status.add_metric([status.value], float(counts.get(status.value, 0)))
        yield by_status
        yield GaugeMetricFamily(
            "opsynth_queue_depth",
            "Procedures waiting for a worker.",
            value=float(counts.get(Status.QUEUED.value, 0)),
        )
        yield GaugeMetricFamily(
            "opsynth_jobs_running", "Jobs this server runs now.", value=float(self.running)
        )
        yield GaugeMetricFamily(
            "opsynth_worker_capacity", "Jobs this server runs at once.", value=float(self.capacity)
        )

        # a procedure is created queued (no status event); its first event ends the queue wait
        created = {pid: (Status.QUEUED.value, at) for pid, _, _, at, _ in rows}
        stream: list[tuple[str, str, datetime]] = []
        seen: set[str] = set()
        for pid, data, at in events:
            if pid not in seen and pid in created:
                seen.add(pid)
                stream.append((pid, *created[pid]))
            stream.append((pid, str((data or {}).get("status", "")), at))
        yield _histogram(
            "opsynth_stage_duration_seconds",
            "Time spent in each stage of a procedure.",
            "stage",
            stage_durations(stream),
        )
        jobs: dict[str, list[float]] = defaultdict(list)
        failures: dict[str, int] = defaultdict(int)
        for _, state, error, created_at, updated_at in rows:
            if state in finished:
                jobs[state].append(max(0.0, (updated_at - created_at).total_seconds()))
            if state == Status.FAILED.value:
                failures[failure_reason(error)] += 1
        yield _histogram(
            "opsynth_job_duration_seconds",
            "Submission to end of finished procedures.",
            "status",
            jobs,
        )
        failed = GaugeMetricFamily(
            "opsynth_procedures_failed", "Stored failed procedures by reason.", labels=["reason"]
        )
        for reason in sorted(failures):
            failed.add_metric([reason], float(failures[reason]))
        yield failed
