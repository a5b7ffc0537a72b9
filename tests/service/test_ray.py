"""Jobs as Ray tasks on a two-node cluster simulated on this machine (``ray.cluster_utils``,
one CPU a node): results stored once, a job's side-by-side tasks (how runner-up candidate
plans train on Ray) spread over both nodes at once, cancel stops a job with its sub-tasks, and
a dead server's tasks end while its job runs again under another."""

import json
import os
import subprocess
import sys
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest

from opsynth.service.context import side_by_side
from opsynth.service.jobs import Dispatcher, Liveness, RayBackend
from opsynth.service.storage import Status, Store

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.slow
HERE = __file__  # Ray workers load the pipelines from this file
# Leases long enough for a Ray worker to start on a busy machine (seconds); the test moves
# the clock past the dead server's lease instead of waiting it out.
LEASE = Liveness(lease_s=30.0, heartbeat_s=1.0)


def quick(request, report, ctx):
    report.stage(Status.TRAINING)
    report.progress({"timesteps": 1}, force=True)
    return {"echo": request, "pid": os.getpid()}


def slow(request, report, ctx):
    report.stage(Status.TRAINING)
    report.progress({"pid": os.getpid()}, force=True)
    time.sleep(120)
    return {}


def meet(args):
    """A side-by-side task: note its start in the shared folder, then wait until every one of
    the job's tasks has started (they run at once, or none returns True)."""
    folder, n, hold = Path(args["folder"]), args["n"], args.get("hold", 0)
    (folder / f"{os.getpid()}.started").touch()
    end = time.monotonic() + 60
    while len(list(folder.glob("*.started"))) < n and time.monotonic() < end:
        time.sleep(0.05)
    met = len(list(folder.glob("*.started"))) >= n
    time.sleep(hold)
    return {"node": ray.get_runtime_context().get_node_id(), "pid": os.getpid(), "met": met}


def fan_out(request, report, ctx):
    report.stage(Status.TRAINING)
    items = [{"folder": request["folder"], "n": 2, "hold": request.get("hold", 0)}] * 2
    pending = ctx.side_by_side(meet, items)
    report.progress({"started": 2}, force=True)
    return {"parts": pending(), "job_pid": os.getpid()}


@pytest.fixture(scope="module")
def cluster():
    from ray.cluster_utils import Cluster

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    c.add_node(num_cpus=1)
    c.wait_for_nodes()
    yield c
    c.shutdown()


@pytest.fixture(scope="module")
def backend(cluster):
    b = RayBackend(2, address=cluster.address)
    yield b
    b.shutdown()
    ray.shutdown()


def run_until(store, dispatcher, ids, done, timeout=120.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        dispatcher.tick()
        if all(store.get(i).status in done for i in ids):
            return
        time.sleep(0.1)
    raise AssertionError([store.get(i).status for i in ids])


def test_the_cluster_has_two_nodes(backend):
    assert len([n for n in ray.nodes() if n["Alive"]]) == 2


def test_jobs_run_as_ray_tasks_and_finish_once(backend, tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    d = Dispatcher(store, backend, str(store.engine.url), tmp_path, f"{HERE}:quick")
    ids = [store.create({"n": i}).id for i in range(3)]
    run_until(store, d, ids, {"done"})
    rows = [store.get(i) for i in ids]
    assert [r.result["echo"]["n"] for r in rows] == [0, 1, 2]
    assert all(r.attempts == 1 for r in rows)
    assert os.getpid() not in {r.result["pid"] for r in rows}  # ran in Ray's workers


def test_a_jobs_side_by_side_tasks_run_at_once_on_both_nodes(backend, tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    d = Dispatcher(store, backend, str(store.engine.url), tmp_path, f"{HERE}:fan_out")
    (tmp_path / "meet").mkdir()
    pid = store.create({"folder": str(tmp_path / "meet")}).id
    run_until(store, d, [pid], {"done", "failed"})
    row = store.get(pid)
    assert row.status == "done", row.error
    parts = row.result["parts"]
    assert [p["met"] for p in parts] == [True, True]  # both started before either returned
    assert len({p["node"] for p in parts}) == 2  # one on each node
    assert row.result["job_pid"] not in {p["pid"] for p in parts}


def test_side_by_side_outside_ray_runs_in_order_here():
    calls = []
    pending = side_by_side(lambda x: calls.append(x) or x * 2, [1, 2, 3], on_ray=False)
    assert calls == []  # nothing runs until the results are asked for
    assert pending() == [2, 4, 6] and calls == [1, 2, 3]


def test_cancel_stops_the_ray_task_and_its_side_by_side_tasks(backend, tmp_path, processes):
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    d = Dispatcher(store, backend, str(store.engine.url), tmp_path, f"{HERE}:fan_out")
    folder = tmp_path / "meet"
    folder.mkdir()
    pid = store.create({"folder": str(folder), "hold": 120}).id
    run_until(store, d, [pid], {"training"})
    end = time.monotonic() + 60
    while len(list(folder.glob("*.started"))) < 2 and time.monotonic() < end:
        time.sleep(0.1)
    workers = [int(f.stem) for f in folder.glob("*.started")]
    assert len(workers) == 2 and all(processes.alive(w) for w in workers)
    d.cancel(pid)
    assert processes.gone(workers), "a side-by-side task outlived its cancelled job"
    end = time.monotonic() + 30
    while backend.active() and time.monotonic() < end:
        time.sleep(0.1)
    assert backend.active() == []
    d.tick()
    assert store.get(pid).status == "cancelled"


SERVER = """
import sys, time
from opsynth.service.jobs import Dispatcher, Liveness, RayBackend
from opsynth.service.storage import Store
url, address, pipeline, artifacts = sys.argv[1:5]  # and the lease, seconds
store = Store(url)
d = Dispatcher(store, RayBackend(1, address=address), url, artifacts, pipeline,
               liveness=Liveness(lease_s=float(sys.argv[5]), heartbeat_s=0.3))
d.start()
print("ready", flush=True)
time.sleep(600)
"""


def test_a_dead_servers_task_ends_and_its_job_runs_again_under_another(
    backend, cluster, tmp_path, processes
):
    url = f"sqlite:///{tmp_path / 'db.sqlite'}"
    store = Store(url)
    pid = store.create({}).id
    server = subprocess.Popen(
        [
            *(sys.executable, "-c", SERVER, url, cluster.address, f"{HERE}:slow"),
            *(str(tmp_path), str(LEASE.lease_s)),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        assert server.stdout.readline().strip() == "ready"
        end = time.monotonic() + 60
        worker = None
        while worker is None and time.monotonic() < end:
            seen = [e.data.get("pid") for e in store.events(pid) if e.kind == "progress"]
            worker = next((p for p in seen if p), None)
            time.sleep(0.1)
        assert worker is not None and processes.alive(worker), "the job did not start"
    finally:
        server.kill()  # the server (Ray's driver, the task's owner) dies mid-run
        server.wait(10)
    assert processes.gone([worker]), "the dead server's task kept running"
    assert store.get(pid).status == "training"  # until its lease runs out
    # another server on the same database, once the dead one's lease has lapsed
    later = datetime.now(UTC) + timedelta(seconds=LEASE.lease_s + 1)
    assert store.requeue_expired(LEASE.max_attempts, now=later) == [pid]
    d = Dispatcher(store, backend, url, tmp_path, f"{HERE}:quick", liveness=LEASE)
    run_until(store, d, [pid], {"done", "failed"})
    row = store.get(pid)
    assert row.status == "done" and row.attempts == 2
    assert row.result["pid"] != worker
    json.dumps(row.result)
