"""Reuse benchmark: wall seconds of a request answered from a stored policy family.

A MAL03 policy family (magnitude 1.0-1.2, ramp 0-10 min) is trained once with a small budget
(the budget does not change what reuse costs: a forward pass per minute); then ``requests``
requests inside its ranges, each with other parameters, run through the real pipeline as a
worker runs it (in this process, the store and the oracle cache in a temporary folder). Each
answer is timed twice from the request: to the procedure (the job done: plan, the stored
policy's procedure with its variants and PID beside it, the oracle comparison pending) and
to the comparisons (the oracle of the new parameters, optimised afresh, as the worker's later
update: :func:`opsynth.service.pipeline.complete_comparisons`); the median, least and most of
each are reported. Prints JSON; ``opsynth bench reuse`` calls ``run()``.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from opsynth.service.context import JobContext
from opsynth.service.models import SynthesizeCreate
from opsynth.service.pipeline import complete_comparisons, run_pipeline
from opsynth.service.storage import Status, Store

RANGES = {"magnitude": [1.0, 1.2], "ramp_min": [0, 10]}
TRAIN_TIMESTEPS = 2048


class _Silent:
    def stage(self, status: Status) -> None:
        pass

    def progress(self, data: object, force: bool = False) -> None:
        pass


def _request(params: dict[str, float], **training: Any) -> SynthesizeCreate:
    return SynthesizeCreate.model_validate(
        {"scenario": {"name": "mal03", "params": params}, "training": {"seed": 2, **training}}
    )


def run(requests: int = 7, seed: int = 0) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        store = Store(f"sqlite:///{root / 'bench.db'}")
        trained_at = time.perf_counter()
        family = store.create({}).id
        ctx = JobContext(root / family, None, store, family, root / "cache")
        first = run_pipeline(
            _request({"magnitude": 1.1, "ramp_min": 5}, timesteps=TRAIN_TIMESTEPS, ranges=RANGES),
            _Silent(),
            ctx,
        )
        train_s = time.perf_counter() - trained_at
        if first.reused is not None:
            raise RuntimeError("the family's first request was answered from another policy")
        times, later, reused = [], [], []
        for _ in range(requests):
            params = {
                # above 1.1: the same plan as the family's (PC130.SV), whatever the forecast
                "magnitude": round(float(rng.uniform(1.1, 1.2)), 3),
                "ramp_min": round(float(rng.uniform(0, 10)), 1),
            }
            pid = store.create({}).id
            start = time.perf_counter()
            ctx = JobContext(root / pid, None, store, pid, root / "cache")
            result = run_pipeline(_request(params), _Silent(), ctx)
            if result.reused is not None:
                times.append(time.perf_counter() - start)
                done = complete_comparisons(result, ctx)
                if done.comparisons != "done":
                    raise RuntimeError(f"comparisons {done.comparisons} after a reuse")
                later.append(time.perf_counter() - start)
            reused.append(result.reused is not None)
        store.engine.dispose()
    return {
        "family": {"ranges": RANGES, "timesteps": TRAIN_TIMESTEPS, "train_s": round(train_s, 1)},
        "requests": requests,
        "answered_from_the_family": sum(reused),
        "to_procedure": _spread(times),
        "to_comparisons": _spread(later),
    }


def _spread(times: list[float]) -> dict[str, float]:
    return {
        "median_s": round(statistics.median(times), 3),
        "min_s": round(min(times), 3),
        "max_s": round(max(times), 3),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
