"""Job benchmark: wall time from submission to a finished procedure, per worker start method.

The job is the real pipeline on a request that needs no training (``fi101_bias``: the planner
finds nothing to manipulate; the agent still runs its PID and oracle comparisons), so the
difference between the start methods is what a worker pays before it can work: ``spawn``
imports torch and SB3 in every job, ``forkserver`` once per server. The first job of each
method is reported apart (it waits for the fork server's imports); the median is over the
rest. Prints JSON; ``opsynth bench jobs`` calls ``run()``.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from opsynth.service.jobs import Dispatcher, make_backend
from opsynth.service.models import SynthesizeCreate
from opsynth.service.storage import Store

REQUEST = {"scenario": {"name": "fi101_bias"}, "training": {"timesteps": 256, "seed": 1}}


def _one_method(method: str, jobs: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{Path(tmp) / 'bench.db'}"
        store = Store(url)
        backend = make_backend("local", 1, start_method=method)
        dispatcher = Dispatcher(store, backend, url, Path(tmp) / "artifacts", interval_s=0.02)
        dispatcher.start()
        request = SynthesizeCreate.model_validate(REQUEST).model_dump(mode="json")
        times = []
        try:
            for _ in range(jobs):
                start = time.perf_counter()
                pid = store.create(request).id
                dispatcher.wake()
                while not store.get(pid).status.finished:
                    time.sleep(0.01)
                times.append(time.perf_counter() - start)
                status = store.get(pid).status.value
                if status != "done":
                    raise RuntimeError(f"benchmark job ended {status}: {store.get(pid).error}")
        finally:
            dispatcher.stop()
            store.engine.dispose()
    rest = times[1:]
    return {
        "first_job_s": round(times[0], 3),
        "median_s": round(statistics.median(rest), 3),
        "min_s": round(min(rest), 3),
        "jobs": len(rest),
    }


def run(jobs: int = 6) -> dict[str, Any]:
    results = {m: _one_method(m, jobs) for m in ("spawn", "forkserver")}
    ratio = results["spawn"]["median_s"] / results["forkserver"]["median_s"]
    return {
        "request": REQUEST,
        "methods": results,
        "spawn_over_forkserver_median": round(ratio, 2),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
