"""Job liveness: a stopped (SIGSTOP) worker loses its lease, is killed and its job requeued; a
worker killed from outside is retried; a stale attempt cannot write; cancelling a stopped
worker kills it at once; two servers on one database run 6 jobs, each done exactly once,
though one server is killed mid-run.

Workers fork straight from the test process (or from the server scripts below), so no fork
server importing torch is started; leases are 2 s (a loaded machine may starve a process for a
second), heartbeats every 0.25 s.
"""

import json
import multiprocessing
import os
import signal
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from sqlalchemy import text

from opsynth.service.jobs import Dispatcher, Liveness, LocalProcessBackend
from opsynth.service.storage import LeaseLostError, Status, Store

HERE = __file__  # workers load the pipelines from this file
FAST = Liveness(lease_s=2.0, heartbeat_s=0.25, max_attempts=3)


def stops_first_time(request, report, ctx):
    """Attempt 1 hangs (the test stops it); a later attempt answers at once."""
    report.stage(Status.TRAINING)
    if report.attempt == 1:
        (ctx.workdir / "worker.pid").write_text(str(os.getpid()))
        time.sleep(120)
    return {"attempt": report.attempt}


def killed_first_time(request, report, ctx):
    """Attempt 1 is killed from outside (as the OOM killer would); a later one answers."""
    if report.attempt == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return {"attempt": report.attempt}


def sleeps(request, report, ctx):
    report.stage(Status.TRAINING)
    (ctx.workdir / "worker.pid").write_text(str(os.getpid()))
    time.sleep(120)
    return {}


def two_server_job(request, report, ctx):
    """2 s of 'training' (a worker notices its server's death within 0.5 s, so one killed
    in training does not finish); the result says which attempt and server made it."""
    report.stage(Status.TRAINING)
    time.sleep(2.0)
    return {"n": request["n"], "attempt": report.attempt, "server": os.getppid()}


@pytest.fixture
def store(tmp_path):
    return Store(f"sqlite:///{tmp_path / 'db.sqlite'}")


def dispatcher_for(store, tmp_path, fn, capacity=1):
    backend = LocalProcessBackend(capacity, start_method="fork")
    url = str(store.engine.url)
    return Dispatcher(store, backend, url, tmp_path, f"{HERE}:{fn}", liveness=FAST)


def tick_until(dispatcher, done, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        dispatcher.tick()
        if done():
            return
        time.sleep(0.05)
    raise AssertionError("condition not reached")


def wait_for(path, timeout=60.0):
    end = time.monotonic() + timeout
    while not path.exists() or not path.read_text():
        assert time.monotonic() < end, f"no {path}"
        time.sleep(0.02)
    return int(path.read_text())


def exited(pid):
    """Whether ``pid`` is gone or a zombie."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return True
    return state in ("Z", "X")


def test_a_stopped_worker_loses_its_lease_is_killed_and_its_job_requeued(store, tmp_path):
    d = dispatcher_for(store, tmp_path, "stops_first_time")
    pid = store.create({}).id
    d.tick()
    worker = wait_for(tmp_path / pid / "worker.pid")
    beat = store.get(pid)
    os.kill(worker, signal.SIGSTOP)
    tick_until(d, lambda: store.get(pid).status.finished)
    got = store.get(pid)
    assert got.status == "done" and got.attempts == 2 and got.result == {"attempt": 2}
    assert got.lease_expires_at is None  # a finished row holds no lease
    assert beat.lease_expires_at > beat.updated_at  # the claim took a lease
    assert exited(worker), "the stopped worker was not killed"
    requeued = [e for e in store.events(pid) if e.data.get("status") == "queued"]
    assert [e.data["reason"] for e in requeued] == ["its lease expired (no heartbeat for 2 s)"]


def test_a_worker_killed_from_outside_is_run_again(store, tmp_path):
    d = dispatcher_for(store, tmp_path, "killed_first_time")
    pid = store.create({}).id
    tick_until(d, lambda: store.get(pid).status.finished)
    got = store.get(pid)
    assert got.status == "done" and got.attempts == 2 and got.result == {"attempt": 2}
    reasons = [e.data.get("reason") for e in store.events(pid) if e.data.get("reason")]
    assert reasons == ["worker ended without a result (exit code -9)"]


def test_the_last_attempt_fails_with_the_reason(store):
    pid = store.create({}).id
    for attempt in (1, 2, 3):
        assert store.claim(pid, lease_s=600)
        status = store.requeue(pid, attempt, "worker ended without a result (exit code -9)")
        assert status == (Status.FAILED if attempt == 3 else Status.QUEUED)
    got = store.get(pid)
    assert got.status == "failed"
    assert got.error == "gave up after 3 attempts: worker ended without a result (exit code -9)"


def test_a_requeued_attempt_can_no_longer_write(store):
    pid = store.create({}).id
    store.claim(pid, lease_s=600)
    assert store.heartbeat(pid, 1, lease_s=600)
    later = datetime.now(UTC) + timedelta(hours=1)
    assert store.requeue_expired(now=later) == [pid]  # as another server would see it
    store.claim(pid, lease_s=600)
    assert not store.heartbeat(pid, 1, lease_s=600)
    with pytest.raises(LeaseLostError, match="attempt 1 lost its lease"):
        store.update(pid, Status.DONE, result={"late": True}, attempt=1)
    store.update(pid, Status.DONE, result={"on": "time"}, attempt=2)
    assert store.get(pid).result == {"on": "time"}


def test_cancelling_a_stopped_worker_kills_it_at_once(store, tmp_path):
    d = dispatcher_for(store, tmp_path, "sleeps")
    pid = store.create({}).id
    d.tick()
    worker = wait_for(tmp_path / pid / "worker.pid")
    (proc,) = d.backend._procs.values()
    os.kill(worker, signal.SIGSTOP)
    end = time.monotonic() + 10
    while Path(f"/proc/{worker}/stat").read_text().rpartition(")")[2].split()[0] != "T":
        assert time.monotonic() < end
        time.sleep(0.01)
    d.cancel(pid)
    # SIGKILL straight away (SIGTERM waits until the process is continued)
    assert proc.exitcode == -signal.SIGKILL
    assert d.backend.active() == [] and store.get(pid).status == "cancelled"


def test_a_worker_whose_job_was_cancelled_by_another_server_is_stopped(store, tmp_path):
    here = dispatcher_for(store, tmp_path, "sleeps")
    elsewhere = Dispatcher(store, LocalProcessBackend(1, "fork"), "", tmp_path, liveness=FAST)
    pid = store.create({}).id
    here.tick()
    wait_for(tmp_path / pid / "worker.pid")
    elsewhere.cancel(pid)  # the DELETE reached the other server
    here.tick()
    assert here.backend.active() == [] and store.get(pid).status == "cancelled"


class SlowStart:
    """A backend whose workers take longer to start than a lease (a fork server still
    importing torch); the job itself is never run."""

    capacity = 1

    def __init__(self):
        self.started, self.cancelled = [], []

    def submit(self, spec):
        time.sleep(FAST.lease_s * 1.2)
        self.started.append(spec.procedure_id)

    def cancel(self, procedure_id):
        self.cancelled.append(procedure_id)
        return True

    def poll(self):
        return []

    def active(self):
        return [p for p in self.started if p not in self.cancelled]

    def shutdown(self):
        pass


def test_the_lease_counts_from_the_workers_start(store, tmp_path):
    backend = SlowStart()
    d = Dispatcher(store, backend, "", tmp_path, liveness=FAST)
    pid = store.create({}).id
    d.tick()  # claims, then waits longer than a lease for the worker to start
    d.tick()
    assert backend.cancelled == [] and store.get(pid).attempts == 1
    assert store.get(pid).status == Status.PLANNING


# --- two servers on one database ---------------------------------------------------------


def serve(db_url, artifacts, ready):
    """A server of the two-server test: a dispatcher with two forked workers on ``db_url``,
    until it is killed (its workers follow it: they watch their parent)."""
    store = Store(db_url)
    backend = LocalProcessBackend(2, start_method="fork")
    d = Dispatcher(store, backend, db_url, Path(artifacts), f"{HERE}:two_server_job", liveness=FAST)
    d.start()
    ready.set()
    while True:
        time.sleep(3600)


def start_servers(db_url, artifacts, n=2):
    """``n`` server processes, forked from this one (no interpreter start-up, no imports)."""
    ctx = multiprocessing.get_context("fork")
    servers = []
    for _ in range(n):
        ready = ctx.Event()
        proc = ctx.Process(target=serve, args=(db_url, str(artifacts), ready))
        proc.start()
        servers.append((proc, ready))
    for _, ready in servers:
        assert ready.wait(60), "a server did not start"
    return [proc for proc, _ in servers]


# the PostgreSQL case joins test_postgres.py's xdist group, so a parallel run starts one server
ON_POSTGRES = [pytest.mark.postgres, pytest.mark.xdist_group("service/test_postgres.py")]


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=ON_POSTGRES)])
def shared(request, tmp_path):
    """The database two servers share: a SQLite file, or PostgreSQL when a server can be had
    (the ``postgres_url`` fixture of conftest.py, else skipped)."""
    if request.param == "sqlite":
        return Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    s = Store(request.getfixturevalue("postgres_url"))
    with s.engine.begin() as conn:
        conn.execute(text("TRUNCATE events, policies, procedures"))
    return s


# more than the four workers of the two servers hold at once, so that some wait in the queue
# while A dies and B claims both them and A's requeued jobs (10 took three more waves of 2 s)
JOBS = 6


def test_two_servers_share_one_database_and_survive_one_being_killed(shared, tmp_path):
    store = shared
    url = store.engine.url.render_as_string(hide_password=False)
    a, b = start_servers(url, tmp_path)
    try:
        ids = [store.create({"n": n}).id for n in range(JOBS)]
        end = time.monotonic() + 60
        while not any(
            r.status == "training" and r.owner and r.owner.split(":")[1] == str(a.pid)
            for r in map(store.get, ids)
        ):
            assert time.monotonic() < end, "server A ran nothing"
            time.sleep(0.02)
        a.kill()  # mid-run: A holds a job in training
        a.join(10)
        killed_at = datetime.now(UTC)
        end = time.monotonic() + 60
        while not all(store.get(i).status.finished for i in ids):
            assert time.monotonic() < end, [store.get(i).status for i in ids]
            time.sleep(0.1)
    finally:
        for p in (a, b):
            p.kill()
            p.join(10)
    rows = [store.get(i) for i in ids]
    assert all(r.status == "done" for r in rows), [(r.status, r.error) for r in rows]
    assert [r.result["n"] for r in rows] == list(range(JOBS))
    for r in rows:
        done = [e for e in store.events(r.id) if e.data.get("status") == "done"]
        assert len(done) == 1  # each finished exactly once
        assert r.result["attempt"] == r.attempts  # by the attempt that held the lease
    rerun = [r for r in rows if r.attempts > 1]
    assert rerun, "no job was running on the killed server"
    assert all(r.attempts == 2 and r.result["server"] == b.pid for r in rerun)
    for r in rerun:
        (requeue,) = [e for e in store.events(r.id) if e.data.get("status") == "queued"]
        assert requeue.at >= killed_at  # only A's death requeued anything
    json.dumps([r.model_dump(mode="json") for r in rows])  # rows stay JSON-readable
