"""Candidate benchmark: k candidate plans of one job on a Ray cluster of one node against two.

The job is the real pipeline on MAL03 (magnitude 1.2) with ``candidates`` = k: the planner's
plan and its k - 1 runners-up, each trained with the same budget. On Ray the runners-up train
as their own tasks, side by side with the first (``opsynth.service.jobs.side_by_side``); with
one one-CPU node they can only take turns, with two they run at once. Each configuration is a
fresh cluster simulated on this machine (``ray.cluster_utils.Cluster``, one CPU per node); the
first job on it pays the Ray workers' start-up (imports of torch and SB3) and is reported
apart; the median is over the ``jobs`` after it. Prints JSON; ``opsynth bench candidates``
calls ``run()`` (several minutes: the budget is printed with the figures).
"""

from __future__ import annotations

import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from opsynth.service.jobs import Dispatcher, RayBackend
from opsynth.service.models import SynthesizeCreate
from opsynth.service.storage import Store

TIMESTEPS = 2048


def _request(k: int) -> dict[str, Any]:
    return SynthesizeCreate.model_validate(
        {
            "scenario": {"name": "mal03", "params": {"magnitude": 1.2}},
            "training": {"timesteps": TIMESTEPS, "seed": 1, "candidates": k, "stop_at": 0},
        }
    ).model_dump(mode="json")


def _on_cluster(nodes: int, k: int, jobs: int) -> dict[str, Any]:
    import ray
    from ray.cluster_utils import Cluster

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    for _ in range(nodes - 1):
        cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    times: list[float] = []
    trained: list[int] = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            url = f"sqlite:///{Path(tmp) / 'bench.db'}"
            store = Store(url)
            backend = RayBackend(1, address=cluster.address)
            dispatcher = Dispatcher(
                store, backend, url, Path(tmp) / "artifacts", cache_dir=Path(tmp) / "cache"
            )
            dispatcher.start()
            try:
                for _ in range(jobs + 1):
                    start = time.perf_counter()
                    pid = store.create(_request(k)).id
                    dispatcher.wake()
                    while not store.get(pid).status.finished:
                        time.sleep(0.05)
                    times.append(time.perf_counter() - start)
                    row = store.get(pid)
                    if row.status.value != "done":
                        raise RuntimeError(f"benchmark job ended {row.status.value}: {row.error}")
                    trained.append(len((row.result or {}).get("candidates") or [1]))
            finally:
                dispatcher.stop()
                store.engine.dispose()
    finally:
        ray.shutdown()
        cluster.shutdown()
    rest = times[1:]
    return {
        "first_job_s": round(times[0], 2),
        "median_s": round(statistics.median(rest), 2),
        "jobs": len(rest),
        "candidates_trained": trained[-1],
    }


def run(k: int = 2, jobs: int = 3) -> dict[str, Any]:
    one = _on_cluster(1, k, jobs)
    two = _on_cluster(2, k, jobs)
    return {
        "request": _request(k),
        "budget": f"{jobs + 1} jobs of {k} candidates x {TIMESTEPS} timesteps per cluster",
        "one_node": one,
        "two_nodes": two,
        "one_over_two_median": round(one["median_s"] / two["median_s"], 2),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
