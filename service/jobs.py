"""Jobs: one procedure request run to its end in a worker, behind a backend-neutral interface.

A job is the plain function :func:`execute` of a serialisable :class:`JobSpec`: it opens the
store by URL, runs the pipeline, and records status, progress events and the result there.
Nothing passes between the server and the worker but the spec and the database, so a local
process (:class:`LocalProcessBackend`, the embedded default) or a Ray task (a second backend
with the same four calls: submit, cancel, poll, shutdown) runs it unchanged.

The :class:`Dispatcher` (a thread in the server) feeds queued procedures to the backend up to
its capacity and reaps finished workers. Liveness goes through the database only: a claim is a
lease that the worker's heartbeat thread extends; a job whose lease lapses (its worker was
stopped or died, or its server died) is killed where it runs and requeued, up to a bounded
number of attempts, by whichever server sees it first, so several servers can share one
database and none requeues a job another is running. The dispatcher also deletes finished
procedures past their retention (:func:`collect_garbage`).
"""

from __future__ import annotations

import contextvars
import importlib
import importlib.util
import logging
import multiprocessing
import multiprocessing.process
import os
import shutil
import socket
import sys
import threading
import time
import uuid
from collections.abc import Callable, Collection
from dataclasses import asdict, dataclass, replace
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any, Protocol

from opsynth.service import logs
from opsynth.service.context import PATH_MODULE_PREFIX, JobContext
from opsynth.service.errors import PipelineError
from opsynth.service.logs import configure_logging
from opsynth.service.serialization import dump
from opsynth.service.settings import Settings
from opsynth.service.storage import (
    DEFAULT_LEASE_S,
    MAX_ATTEMPTS,
    AlreadyFinishedError,
    LeaseLostError,
    ProcedureRecord,
    Status,
    Store,
    comparisons_state,
)

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class JobSpec:
    """Everything a worker needs, as JSON-safe data."""

    procedure_id: str
    request: dict[str, Any]
    database_url: str
    artifacts_dir: str
    # None runs run_pipeline; a "module:function" or "file.py:function" runs another pipeline
    # (a test's, or a site's own), found by name in the worker since a spec crosses processes
    pipeline: str | None = None
    knowledge_dir: str | None = None  # uploaded knowledge bases, beside the bundled ones
    cache_dir: str | None = None  # results worth keeping across jobs (the oracle's values)
    backend: str = "local"  # the backend running it: "ray" lets it run sub-tasks side by side
    # the attempt the claim counted (0: unfenced, no heartbeat: a job run by hand) and the
    # lease its heartbeat keeps, in seconds
    attempt: int = 0
    lease_s: float = DEFAULT_LEASE_S
    heartbeat_s: float = 5.0


@dataclass(frozen=True)
class Liveness:
    """How long a claim holds without a heartbeat (``lease_s``, seconds), how often workers
    heartbeat (``heartbeat_s``, seconds) and how many attempts a job gets when its worker or
    server dies (``max_attempts``)."""

    lease_s: float = DEFAULT_LEASE_S
    heartbeat_s: float = 5.0
    max_attempts: int = MAX_ATTEMPTS

    def __post_init__(self) -> None:
        if not 0 < self.heartbeat_s < self.lease_s:
            raise ValueError(
                f"heartbeat_s {self.heartbeat_s} must be positive and below lease_s "
                f"{self.lease_s}, or every lease lapses between two heartbeats"
            )
        if self.max_attempts < 1:
            raise ValueError(f"max_attempts {self.max_attempts} must be at least 1")

    @classmethod
    def from_settings(cls, settings: Settings) -> Liveness:
        return cls(settings.lease_s, settings.heartbeat_s, settings.max_attempts)


@dataclass(frozen=True)
class Retention:
    """Finished procedures older than ``days`` (by their last update) are deleted with their
    artifacts, checked every ``interval_s`` seconds; ``days`` 0 keeps everything."""

    days: float = 30.0
    interval_s: float = 3600.0

    @classmethod
    def from_settings(cls, settings: Settings) -> Retention:
        return cls(settings.retention_days, settings.gc_interval_s)


class Heartbeat:
    """A daemon thread of the worker that extends its attempt's lease by ``spec.lease_s`` at
    once and then every ``spec.heartbeat_s`` seconds; it stops, and sets :attr:`lost`, once
    the attempt no longer holds the row."""

    def __init__(self, store: Store, spec: JobSpec) -> None:
        self.store = store
        self.spec = spec
        self.lost = threading.Event()
        self._stop = threading.Event()
        # the thread runs in a copy of this context: its records name the job's procedure
        context = contextvars.copy_context()
        self._thread = threading.Thread(
            target=context.run, args=(self._run,), name="opsynth-heartbeat", daemon=True
        )

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)

    def _run(self) -> None:
        spec = self.spec
        while True:  # the first beat at once: the claim's lease started before this process
            try:
                held = self.store.heartbeat(spec.procedure_id, spec.attempt, spec.lease_s)
            except Exception:  # a database hiccup: the next beat tries again; the lease
                # runs out by itself if the database stays away
                logger.exception("procedure %s: heartbeat failed", spec.procedure_id)
                held = True
            if not held:
                logger.warning(
                    "procedure %s: attempt %d no longer holds the row; heartbeat stops",
                    spec.procedure_id,
                    spec.attempt,
                )
                self.lost.set()
                return
            if self._stop.wait(spec.heartbeat_s):
                return


class Reporter:
    """What a pipeline tells the world while it runs: stage changes and throttled progress.

    With an ``attempt`` (a dispatched job) every write is fenced: once the attempt has lost
    its lease (``lost`` set by the heartbeat, or the store refusing), it raises
    :class:`~opsynth.service.storage.LeaseLostError` and the job ends without writing."""

    def __init__(
        self,
        store: Store,
        procedure_id: str,
        min_interval_s: float = 0.5,
        attempt: int | None = None,
        lost: threading.Event | None = None,
    ) -> None:
        self.store = store
        self.procedure_id = procedure_id
        self.min_interval_s = min_interval_s
        self.attempt = attempt
        self._lost = lost
        self._last = 0.0

    def _check(self) -> None:
        if self._lost is not None and self._lost.is_set():
            raise LeaseLostError(f"procedure {self.procedure_id}: attempt {self.attempt} lost")

    def stage(self, status: Status) -> None:
        self._check()
        self.store.update(self.procedure_id, status, attempt=self.attempt)

    def progress(self, data: object, force: bool = False) -> None:
        """Record ``data`` (a typed progress object, or JSON data) as a progress event, at
        most every ``min_interval_s`` unless ``force``."""
        now = time.monotonic()
        if force or now - self._last >= self.min_interval_s:
            self._check()
            self._last = now
            self.store.add_event(self.procedure_id, "progress", _json(data))


# A pipeline serves one request; it returns its typed result (or JSON data, as test fakes do).
Pipeline = Callable[[dict[str, Any], Reporter, JobContext], object]


def _json(obj: object) -> Any:
    """JSON data as it is; a typed object serialised (the worker's edge: the database)."""
    return obj if obj is None or isinstance(obj, dict) else dump(obj)


def load_pipeline(path: str | None) -> Pipeline:
    """The pipeline a spec names: None is :func:`opsynth.service.pipeline.run_pipeline`."""
    if path is not None:
        return resolve_pipeline(path)
    # A plain import, done here rather than at the top so that the server and a worker that
    # runs another pipeline (a test's) do not load torch; the pipeline imports nothing from
    # this module at run time, so there is no cycle.
    from opsynth.service.pipeline import run_pipeline

    return run_pipeline


def resolve_pipeline(path: str) -> Pipeline:
    """``package.module:function``, or ``/path/to/file.py:function`` for a pipeline that is
    not an installed module (a site's own pipeline, or a test's)."""
    module, _, name = path.rpartition(":")
    if module.endswith(".py"):
        file = Path(module)
        key = f"{PATH_MODULE_PREFIX}{abs(hash(str(file.resolve())))}"
        loaded = sys.modules.get(key)
        if loaded is None:
            spec = importlib.util.spec_from_file_location(key, file)
            if spec is None or spec.loader is None:
                raise ImportError(f"cannot load a pipeline from {file}")
            loaded = importlib.util.module_from_spec(spec)
            sys.modules[key] = loaded
            spec.loader.exec_module(loaded)
        fn: Pipeline = getattr(loaded, name)
        return fn
    fn = getattr(importlib.import_module(module), name)
    return fn


def execute(spec: JobSpec) -> None:
    """Run one job to its end; every outcome is recorded in the store, none is raised. Its
    procedure id is a field of every record logged meanwhile.

    A dispatched job (``spec.attempt`` > 0) heartbeats its lease while it runs and writes
    only as that attempt: a requeued attempt's late result is dropped."""
    token = logs.procedure_id.set(spec.procedure_id)
    try:
        _execute(spec)
    finally:
        logs.procedure_id.reset(token)


def _execute(spec: JobSpec) -> None:
    store = Store(spec.database_url, migrate=False)  # the server migrated it
    pid = spec.procedure_id
    workdir = Path(spec.artifacts_dir) / pid
    workdir.mkdir(parents=True, exist_ok=True)
    heartbeat = Heartbeat(store, spec) if spec.attempt > 0 else None
    attempt = spec.attempt or None
    reporter = Reporter(store, pid, attempt=attempt, lost=heartbeat.lost if heartbeat else None)
    logger.info("procedure %s: worker %d started (attempt %d)", pid, os.getpid(), spec.attempt)
    if heartbeat is not None:
        heartbeat.start()
    try:
        kdir = Path(spec.knowledge_dir) if spec.knowledge_dir else None
        cache = Path(spec.cache_dir) if spec.cache_dir else None
        ctx = JobContext(workdir, kdir, store, pid, cache, on_ray=spec.backend == "ray")
        try:
            result = load_pipeline(spec.pipeline)(spec.request, reporter, ctx)
        except (AlreadyFinishedError, LeaseLostError) as exc:
            logger.info("procedure %s: no longer this worker's (%s)", pid, exc)
            return
        except PipelineError as exc:
            error = str(exc)
            _finish(store, pid, Status.FAILED, attempt, error=error, result=_json(exc.partial))
            return
        except Exception as exc:  # the worker boundary: record the failure, never lose the row
            logger.exception("procedure %s: pipeline raised", pid)
            error = f"internal error: {type(exc).__name__}: {exc}"
            _finish(store, pid, Status.FAILED, attempt, error=error)
            return
        pending = getattr(result, "comparisons", None) == "pending"
        # the answer first; a dispatched worker then holds a lease on the comparisons it
        # goes on to compute (the heartbeat keeps it), so readers see them pending meanwhile
        lease = spec.lease_s if pending and heartbeat is not None else None
        written = _finish(store, pid, Status.DONE, attempt, result=_json(result), lease_s=lease)
        if pending and written:
            if _OWN_PROCESS:  # the next job's worker goes first (Dispatcher.tick)
                _lower_priority()
            later = _comparisons(pid, result, ctx)
            if heartbeat is not None:
                heartbeat.stop()  # before the patch ends the lease it beats
            _write_comparisons(store, pid, attempt, later)
    finally:
        if heartbeat is not None:
            heartbeat.stop()


def free_slots(
    capacity: int, active: Collection[str], comparing: Collection[str], overlaps: bool
) -> int:
    """How many more jobs may start on a backend of ``capacity`` running ``active``: the
    capacity less the workers running a job. Where the backend ``overlaps`` them, a worker
    past its answer, computing its ``comparing`` at low priority, does not count (a new
    malfunction's procedure does not wait for an old one's oracle), up to one such worker
    per slot."""
    if not overlaps:
        return capacity - len(active)
    busy = [pid for pid in active if pid not in comparing]
    return min(capacity - len(busy), 2 * capacity - len(active))


def comparisons_lost(
    store: Store, pid: str, attempt: int, row: ProcedureRecord | None = None
) -> bool:
    """A done procedure whose worker ended (or was stopped) before its comparisons: they are
    written ``unavailable``, with their event, so that a stream and the web client waiting
    for them end. False (nothing written) for any other row."""
    row = row or store.get(pid)
    result = row.result or {}
    if row.status is not Status.DONE or result.get("comparisons") != "pending":
        return False
    if not store.complete_comparisons(pid, attempt, {**result, "comparisons": "unavailable"}):
        return False
    logger.warning("procedure %s: its worker ended before the comparisons", pid)
    return True


# Whether this process is a job's own worker (LocalProcessBackend), which ends with the job:
# only then may the job lower the process's priority for good.
_OWN_PROCESS = False
# os.nice increment of a worker past its answer, computing its comparisons
COMPARISONS_NICE = 10


def _lower_priority() -> None:
    """Every thread of this worker at COMPARISONS_NICE (on Linux a nice value is a thread's:
    the BLAS and torch pools started before keep theirs otherwise; threads started after
    inherit it)."""
    try:
        tasks = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        tasks = [0]  # no /proc: the calling thread
    for tid in tasks:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, COMPARISONS_NICE)
        except OSError as exc:  # gone, or not permitted: that thread keeps its priority
            logger.debug("thread %d keeps its priority (%s)", tid, exc)


def _comparisons(pid: str, result: Any, ctx: JobContext) -> Any:
    """The later update of a done procedure whose answer came first (a stored policy's, or
    any whose training did not stop near the oracle): ``result`` with its oracle comparison,
    or with its comparisons unavailable if that fails (the procedure stands as it is)."""
    from opsynth.service.pipeline import complete_comparisons

    try:
        return complete_comparisons(result, ctx)
    except Exception:  # the procedure is out already; only its comparison is lost
        logger.exception("procedure %s: oracle comparison failed", pid)
        return replace(result, comparisons="unavailable")


def _write_comparisons(store: Store, pid: str, attempt: int | None, later: Any) -> None:
    """``later`` written as a fenced patch of the stored result."""
    try:
        if not store.complete_comparisons(pid, attempt, _json(later)):
            logger.info("procedure %s: comparisons dropped (the row changed)", pid)
    except Exception:  # a database hiccup: readers see the comparisons unavailable in time
        logger.exception("procedure %s: comparisons not written", pid)


def _finish(store: Store, pid: str, status: Status, attempt: int | None, **kw: Any) -> bool:
    """Write the job's outcome; False when it was dropped (the row moved on meanwhile)."""
    try:
        store.update(pid, status, attempt=attempt, **kw)
    except (AlreadyFinishedError, LeaseLostError) as exc:
        logger.info("procedure %s: %s result dropped (%s)", pid, status.value, exc)
        return False
    return True


def _stopped(pid: int) -> bool:
    """Whether process ``pid`` is stopped (state T: SIGSTOP, or traced), from /proc."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[0] in ("T", "t")


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs: a zombie (killed, not yet reaped) does not. (A worker
    forked just before its server was killed starts re-parented already, so only this tells
    it that the server is gone; and the server's parent waits for the worker to let go of
    the server's sentinel before it reaps the server.)"""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a process of another user took the number: ours is gone
        return False
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True  # no /proc: as far as can be told
    return stat.rpartition(")")[2].split()[0] not in ("Z", "X")


def _exit_with_parent(server: int, interval_s: float = 0.5) -> None:
    """A worker must not outlive its server: a killed server's jobs are run again at restart,
    and an orphan finishing the same job beside the new worker would run it twice.

    A spawned worker's parent is the server; a forked one's is the server's fork server,
    which exits with the server. Either way the worker exits when its parent changes (it
    was re-parented: the parent died) or the server is gone."""
    parent = os.getppid()

    def watch() -> None:
        while True:
            if os.getppid() != parent or not _alive(server):
                logger.warning("server %d is gone; worker %d exits", server, os.getpid())
                os._exit(3)
            time.sleep(interval_s)

    threading.Thread(target=watch, name="opsynth-parent-watch", daemon=True).start()


def _configure_worker_logging() -> None:
    """The server's log format and level (from the same OPSYNTH_ settings) in a worker."""
    try:
        settings = Settings()
    except ValueError:  # the server refused to start with bad settings; keep the defaults
        settings = Settings.model_construct()
    configure_logging(settings.log_level, settings.log_format)


def _process_entry(spec: dict[str, Any], parent: int) -> None:
    # first, while the worker has one thread: the fork server of its planner children (the
    # job's planning stage runs in them, under the memory limit; planner/bounded.py)
    from opsynth.planner.bounded import start_server

    global _OWN_PROCESS
    _OWN_PROCESS = True
    start_server()
    _configure_worker_logging()
    _exit_with_parent(parent)
    execute(JobSpec(**spec))


class JobBackend(Protocol):
    """Where jobs run. Implementations: :class:`LocalProcessBackend` (embedded default) and
    :class:`RayBackend`."""

    name: str  # told to the jobs (JobSpec.backend)
    capacity: int

    def submit(self, spec: JobSpec) -> None: ...

    def cancel(self, procedure_id: str) -> bool: ...

    def poll(self) -> list[tuple[str, int | None]]:
        """Jobs that ended since the last poll, with their exit code (None if unknown)."""
        ...

    def active(self) -> list[str]: ...

    def shutdown(self) -> None: ...


# What a fork server imports once, so that a job forked from it starts in milliseconds
# instead of importing torch and SB3 (seconds) itself. torch imports its compiler stack
# (torch._dynamo, ~2 s) lazily, when the first optimiser is built: in training, so it is
# named here too. Neither starts a thread, so forking after them is safe.
FORKSERVER_PRELOAD = ("opsynth.service.pipeline", "torch._dynamo")


class LocalProcessBackend:
    """One worker process per job, at most ``capacity`` jobs at once (and beside them as many
    workers past their answer, finishing its comparisons: :func:`free_slots`).

    ``forkserver`` (the default) starts a fork server that imports the pipeline once; each
    job is a fresh fork of it (no state is shared between jobs: the fork server itself runs
    nothing). ``spawn`` starts each job from a new interpreter."""

    name = "local"
    # a worker past its answer, computing its comparisons at low priority, does not hold its
    # slot: up to ``capacity`` of them run beside ``capacity`` jobs (Dispatcher.tick)
    overlaps_comparisons = True

    def __init__(self, capacity: int, start_method: str = "forkserver") -> None:
        self.capacity = capacity
        self._ctx = multiprocessing.get_context(start_method)
        self._procs: dict[str, multiprocessing.process.BaseProcess] = {}
        if start_method == "forkserver":
            from opsynth.planner.bounded import preload_forkserver

            # start it now, so that its imports run while the server waits for its first job;
            # one the planner started alone (without the pipeline) is replaced
            preload_forkserver(FORKSERVER_PRELOAD, replace=True)

    def submit(self, spec: JobSpec) -> None:
        proc = self._ctx.Process(  # type: ignore[attr-defined]
            target=_process_entry,
            args=(asdict(spec), os.getpid()),
            name=f"opsynth-{spec.procedure_id}",
        )
        proc.start()
        self._procs[spec.procedure_id] = proc
        logger.info("procedure %s: worker pid %s", spec.procedure_id, proc.pid)

    def cancel(self, procedure_id: str) -> bool:
        """Stop the job's worker: SIGTERM, then SIGKILL after half a second; a stopped
        (SIGSTOP) worker cannot act on SIGTERM, so it gets SIGKILL at once. The worker is
        forgotten (``poll`` does not report it)."""
        proc = self._procs.pop(procedure_id, None)
        if proc is None or not proc.is_alive():
            return False
        if proc.pid is not None and _stopped(proc.pid):
            proc.kill()
        else:
            proc.terminate()
            proc.join(0.5)
            if proc.is_alive():
                proc.kill()
        proc.join(5.0)
        return True

    def poll(self) -> list[tuple[str, int | None]]:
        ended = [(pid, p.exitcode) for pid, p in self._procs.items() if not p.is_alive()]
        for pid, _ in ended:
            self._procs.pop(pid).join(0)
        return ended

    def active(self) -> list[str]:
        return [pid for pid, p in self._procs.items() if p.is_alive()]

    def shutdown(self) -> None:
        for pid in list(self._procs):
            self.cancel(pid)
        self._procs.clear()


def _ray_entry(spec: dict[str, Any]) -> None:
    execute(JobSpec(**spec))


class RayBackend:
    """Jobs as Ray tasks: the same :func:`execute` of the same spec, on a Ray cluster.

    ``address`` is a cluster's address (``OPSYNTH_RAY_ADDRESS``), or None for a local Ray
    instance started here. The cluster's workers need opsynth installed, the database URL
    reachable (PostgreSQL) and the artifacts folder on shared storage. When the server dies,
    Ray cancels the tasks it owns, and the restarted server runs them again.
    """

    name = "ray"

    def __init__(self, capacity: int, address: str | None = None) -> None:
        import ray

        self._ray = ray
        self.capacity = capacity
        self._started_here = False
        if not ray.is_initialized():
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=capacity, include_dashboard=False, log_to_driver=False)
                self._started_here = True
        self._task = ray.remote(num_cpus=1, max_retries=0)(_ray_entry)
        self._refs: dict[str, Any] = {}

    def submit(self, spec: JobSpec) -> None:
        self._refs[spec.procedure_id] = self._task.remote(asdict(spec))
        logger.info("procedure %s: Ray task submitted", spec.procedure_id)

    def cancel(self, procedure_id: str) -> bool:
        ref = self._refs.pop(procedure_id, None)
        if ref is None:
            return False
        self._ray.cancel(ref, force=True)
        return True

    def poll(self) -> list[tuple[str, int | None]]:
        ended: list[tuple[str, int | None]] = []
        for pid, ref in list(self._refs.items()):
            ready, _ = self._ray.wait([ref], timeout=0)
            if not ready:
                continue
            try:
                self._ray.get(ref)
                code: int | None = 0
            except Exception:  # a cancelled or crashed task: the dispatcher records it
                code = None
            ended.append((pid, code))
            del self._refs[pid]
        return ended

    def active(self) -> list[str]:
        return [pid for pid, ref in self._refs.items() if not self._ray.wait([ref], timeout=0)[0]]

    def shutdown(self) -> None:
        for pid in list(self._refs):
            self.cancel(pid)
        self._refs.clear()
        if self._started_here:
            self._ray.shutdown()


def make_backend(
    kind: str, capacity: int, ray_address: str | None = None, start_method: str = "forkserver"
) -> JobBackend:
    """The backend a setting names: ``local`` (worker processes) or ``ray``."""
    if kind == "local":
        return LocalProcessBackend(capacity, start_method=start_method)
    if kind == "ray":
        return RayBackend(capacity, ray_address)
    raise ValueError(f"unknown job backend {kind!r}; valid: local, ray")


@dataclass(frozen=True)
class GarbageReport:
    """What :func:`collect_garbage` deleted (or, dry, would delete): procedures finished
    before ``cutoff`` (UTC), and artifact folders with the bytes they held."""

    cutoff: datetime
    procedures: tuple[str, ...]
    folders: tuple[str, ...]
    bytes_freed: int
    dry_run: bool = False


def _folder_bytes(folder: Path) -> int:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file() and not f.is_symlink())


def _is_procedure_id(name: str) -> bool:
    try:
        return str(uuid.UUID(name)) == name
    except ValueError:
        return False


def collect_garbage(
    store: Store,
    artifacts_dir: Path,
    older_than_days: float,
    now: datetime | None = None,
    dry_run: bool = False,
) -> GarbageReport:
    """Delete the procedures finished more than ``older_than_days`` days before ``now``
    (rows, events, the family policies they trained) and their artifact folders, and the
    folders of procedures no longer in the store that are as old (left by an interrupted
    collection). Queued and running procedures are never touched."""
    if older_than_days <= 0:
        raise ValueError(f"older_than_days {older_than_days} must be positive")
    cutoff = (now or datetime.now(UTC)) - timedelta(days=older_than_days)
    ids = store.finished_before(cutoff) if dry_run else store.purge(cutoff)
    folders = [artifacts_dir / pid for pid in ids if (artifacts_dir / pid).is_dir()]
    if artifacts_dir.is_dir():
        named = [d for d in artifacts_dir.iterdir() if d.is_dir() and _is_procedure_id(d.name)]
        known = store.existing([d.name for d in named])
        stamp = cutoff.timestamp()
        folders += [
            d
            for d in named
            if d.name not in known and d.name not in ids and d.stat().st_mtime < stamp
        ]
    freed = 0
    for folder in folders:
        freed += _folder_bytes(folder)
        if not dry_run:
            shutil.rmtree(folder, ignore_errors=True)
    report = GarbageReport(
        cutoff, tuple(ids), tuple(f.name for f in folders), freed, dry_run=dry_run
    )
    if ids or folders:
        logger.info(
            "gc%s: %d procedures finished before %s, %d artifact folders, %d bytes",
            " (dry run)" if dry_run else "",
            len(ids),
            cutoff.isoformat(),
            len(folders),
            freed,
        )
    return report


def server_id() -> str:
    """This server's name in the rows it claims: host, process id and a random tag."""
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


class Dispatcher:
    """Feeds queued procedures to a backend, watches their leases, collects garbage; a
    daemon thread of the server."""

    def __init__(
        self,
        store: Store,
        backend: JobBackend,
        database_url: str,
        artifacts_dir: Path,
        pipeline: str | None = None,
        interval_s: float = 0.2,
        knowledge_dir: Path | None = None,
        liveness: Liveness | None = None,
        retention: Retention | None = None,
        cache_dir: Path | None = None,
    ) -> None:
        self.store = store
        self.backend = backend
        self.database_url = database_url
        self.artifacts_dir = artifacts_dir
        self.pipeline = pipeline
        self.interval_s = interval_s
        self.knowledge_dir = knowledge_dir
        self.cache_dir = cache_dir
        self.liveness = liveness or Liveness()
        self.retention = retention or Retention(days=0)
        self.owner = server_id()
        self._running: dict[str, int] = {}  # procedure id -> the attempt its worker runs
        self._next_gc = 0.0
        self._next_sweep = 0.0
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Requeue what dead servers left (expired leases only), then run the thread."""
        self.store.requeue_expired(self.liveness.max_attempts)
        self._thread = threading.Thread(target=self._run, name="opsynth-dispatcher", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        """Whether the dispatcher's thread runs (started and not stopped or crashed)."""
        return self._thread is not None and self._thread.is_alive() and not self._stop.is_set()

    def wake(self) -> None:
        """Look at the queue now (after a submission) instead of at the next tick."""
        self._wake.set()

    def cancel(self, procedure_id: str) -> None:
        """Mark cancelled (if not finished) and stop its worker, if it runs here (one that
        runs under another server is stopped by that server's next tick)."""
        try:
            self.store.update(procedure_id, Status.CANCELLED, error="cancelled by request")
        except AlreadyFinishedError:
            return
        with self._lock:
            self.backend.cancel(procedure_id)
            self._running.pop(procedure_id, None)

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(10.0)
        with self._lock:
            self.backend.shutdown()

    def tick(self) -> None:
        """One round: reap ended workers, stop those whose lease lapsed or whose row is no
        longer theirs, requeue expired leases of any server (once per heartbeat interval),
        collect garbage when due, then start queued jobs up to the capacity."""
        live = self.liveness
        with self._lock:
            for pid, code in self.backend.poll():
                attempt = self._running.pop(pid, None)
                if attempt is not None:  # ended without a result: a no-op if it finished
                    reason = f"worker ended without a result (exit code {code})"
                    self.store.requeue(pid, attempt, reason, live.max_attempts)
                    comparisons_lost(self.store, pid, attempt)
            comparing = self._watch_leases()
            if time.monotonic() >= self._next_sweep:  # other servers' leases: per heartbeat
                self._next_sweep = time.monotonic() + live.heartbeat_s
                self.store.requeue_expired(live.max_attempts, skip=set(self._running))
            self._collect_garbage()
            free = self._free(comparing)
            if free <= 0:
                return
            for pid in self.store.next_queued(free):
                if not self.store.claim(pid, lease_s=live.lease_s, owner=self.owner):
                    continue
                row = self.store.get(pid)
                spec = JobSpec(
                    pid,
                    row.request,
                    self.database_url,
                    str(self.artifacts_dir),
                    self.pipeline,
                    str(self.knowledge_dir) if self.knowledge_dir else None,
                    str(self.cache_dir) if self.cache_dir else None,
                    getattr(self.backend, "name", "local"),
                    attempt=row.attempts,
                    lease_s=live.lease_s,
                    heartbeat_s=live.heartbeat_s,
                )
                self.backend.submit(spec)
                self._running[pid] = row.attempts
                # the lease counts from the worker's start: a submit can wait (a fork server
                # still importing torch, seconds) longer than a lease
                self.store.heartbeat(pid, row.attempts, live.lease_s)

    def _free(self, comparing: set[str]) -> int:
        overlaps = bool(getattr(self.backend, "overlaps_comparisons", False))
        return free_slots(self.backend.capacity, self.backend.active(), comparing, overlaps)

    def _watch_leases(self) -> set[str]:
        """Kill the workers here whose lease lapsed (then requeue or fail their job) or whose
        row has moved on without them (cancelled or requeued by another server). The workers
        computing the comparisons of their done job are returned."""
        now = datetime.now(UTC)
        comparing: set[str] = set()
        for pid in self.backend.active():
            attempt = self._running.get(pid)
            if attempt is None:
                continue
            row = self.store.get(pid)
            mine = row.attempts == attempt and row.status in (Status.PLANNING, Status.TRAINING)
            expired = row.lease_expires_at is None or row.lease_expires_at < now
            if mine and not expired:
                continue
            if row.attempts == attempt and comparisons_state(row, now) == "pending":
                comparing.add(pid)  # done, its worker computing the comparisons (their lease)
                continue
            self.backend.cancel(pid)
            self._running.pop(pid, None)
            if row.attempts == attempt:  # done, its comparisons' lease lapsed: say so
                comparisons_lost(self.store, pid, attempt, row)
            if mine:
                lapse = f"its lease expired (no heartbeat for {self.liveness.lease_s:g} s)"
                logger.warning("procedure %s attempt %d: %s; worker killed", pid, attempt, lapse)
                self.store.requeue(pid, attempt, lapse, self.liveness.max_attempts, expired_at=now)
            else:
                logger.info("procedure %s moved on (%s); its worker here stopped", pid, row.status)
        return comparing

    def _collect_garbage(self) -> None:
        if self.retention.days <= 0 or time.monotonic() < self._next_gc:
            return
        self._next_gc = time.monotonic() + self.retention.interval_s
        collect_garbage(self.store, self.artifacts_dir, self.retention.days)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.tick()
            except Exception:  # keep dispatching; the error is logged with its traceback
                logger.exception("dispatcher tick failed")
            self._wake.wait(self.interval_s)
            self._wake.clear()
