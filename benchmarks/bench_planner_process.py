"""What a job pays to plan in a child process (issue #13 item 2): the median wall time of one
MAL03 plan (vam-feed) in the worker itself (the former ``InWorkerPlanner``), in a child of
the worker's planner server (what a job does now), and in a child of multiprocessing's fork
server (what why-not in the API server does), with the one-time cost of starting the server.

The measuring process is a job's worker as the local backend makes it: a child of a fork
server that has imported the pipeline (torch, the simulator: the address space each fork
copies), which starts its planner server first, then ``BENCH_THREADS`` threads (default 2)
like a worker's heartbeat, writing SQLite and logging every millisecond (the kind of thread a
fork could catch holding a lock), running throughout.
Run: ``python -m opsynth.benchmarks.bench_planner_process [N]`` (default 50); prints JSON.
"""

from __future__ import annotations

import json
import logging
import os
import sqlite3
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from opsynth.planner import PlanRequest

THREADS = int(os.environ.get("BENCH_THREADS", "2"))


def _busy(stop: threading.Event, folder: str) -> None:
    """A worker-like thread: SQLite writes and log records, back to back."""
    log = logging.getLogger("opsynth.bench.heartbeat")
    db = sqlite3.connect(os.path.join(folder, "beat.sqlite"))
    db.execute("create table if not exists beat (at real)")
    while not stop.is_set():
        db.execute("insert into beat values (?)", (time.time(),))
        db.commit()
        log.info("beat")
        time.sleep(0.001)
    db.close()


def run(n: int = 50) -> dict[str, Any]:
    """Measure in a worker-like process (see the module docstring)."""
    import multiprocessing

    from opsynth.service.jobs import FORKSERVER_PRELOAD

    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(FORKSERVER_PRELOAD))
    ours, theirs = ctx.Pipe()
    worker = ctx.Process(target=_measure, args=(n, theirs))
    worker.start()
    theirs.close()
    try:
        result: dict[str, Any] = ours.recv()
    except EOFError:
        worker.join()
        raise RuntimeError(f"the measuring worker ended ({worker.exitcode})") from None
    worker.join()
    return result


def _measure(n: int, conn: Any) -> None:
    from opsynth.planner import PlannerProcess, bounded, make_request

    started = time.perf_counter()
    server = bounded.start_server()
    server_start_s = time.perf_counter() - started
    assert server is not None
    logging.basicConfig(stream=open(os.devnull, "w"), level=logging.INFO)  # noqa: SIM115
    from opsynth.knowledge import load_knowledge_base

    kb = load_knowledge_base("vam-feed")
    request = make_request(kb, {"FI101.PV": "up", "PC130.PV": "up"}, ["PC130.PV"])
    stop = threading.Event()
    with tempfile.TemporaryDirectory() as folder:
        busy = [threading.Thread(target=_busy, args=(stop, folder)) for _ in range(THREADS)]
        for t in busy:
            t.start()
        try:
            ways: dict[str, Callable[[PlanRequest], Any]] = {
                "in_the_worker": lambda r: bounded.plan(r),
                "planner_server_child": PlannerProcess(60, 1024, server=server).plan,
                "forkserver_child": PlannerProcess(60, 1024).plan,
            }
            # the first call of each warms what it uses (the fork server's start: its imports)
            first = {}
            for name, fn in ways.items():
                t0 = time.perf_counter()
                fn(request)
                first[name] = time.perf_counter() - t0
            times: dict[str, list[float]] = {name: [] for name in ways}
            for _ in range(n):
                for name, fn in ways.items():
                    t0 = time.perf_counter()
                    fn(request)
                    times[name].append(time.perf_counter() - t0)
        finally:
            stop.set()
            for t in busy:
                t.join()
    server.close()
    conn.send(
        {
            "plans_each": n,
            "threads_beside": THREADS,
            "planner_server_start_s": round(server_start_s, 4),
            "first_call_s": {k: round(v, 4) for k, v in first.items()},
            "median_s": {k: round(statistics.median(v), 4) for k, v in times.items()},
            "max_s": {k: round(max(v), 4) for k, v in times.items()},
        }
    )


if __name__ == "__main__":
    print(json.dumps(run(int(sys.argv[1]) if len(sys.argv) > 1 else 50), indent=2))
