"""What a job runs with: its :class:`JobContext` (folders, store, cache, whether it runs on Ray)
and :func:`side_by_side`, how it runs sub-tasks. Imported by the jobs module and the pipeline
alike, so that the pipeline needs nothing from the jobs module at run time."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from opsynth.service.storage import Store

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class JobContext:
    """Where a job keeps its files: its own artifacts folder, the uploaded bases and the cache
    the jobs of one data folder share."""

    workdir: Path
    knowledge_dir: Path | None = None
    store: Store | None = None  # for policy reuse; None runs without (the CLI)
    procedure_id: str = ""
    cache_dir: Path | None = None  # shared by the jobs of one data folder; None: no cache
    on_ray: bool = False  # inside a Ray task: side_by_side runs its items as Ray tasks

    def side_by_side(self, fn: Callable[[T], R], items: Sequence[T]) -> Callable[[], list[R]]:
        """Start ``fn`` on every item (as Ray tasks when the job runs on Ray) and return
        the function that waits for their results, in order; see :func:`side_by_side`."""
        return side_by_side(fn, items, self.on_ray)


PATH_MODULE_PREFIX = "opsynth_pipeline_"  # modules loaded from a file by resolve_pipeline


def side_by_side(
    fn: Callable[[T], R], items: Sequence[T], on_ray: bool = False
) -> Callable[[], list[R]]:
    """Run ``fn`` on each of ``items``: on Ray, each as its own task (one CPU each, anywhere
    in the cluster) started now; else one after the other, in this process, when the
    returned function is called. That function returns the results in the order of
    ``items`` and raises the first task's error.

    ``fn`` must be a module-level function; one from a pipeline loaded from a file (which
    the cluster cannot import by name) travels by value. A task cancelled with its job
    (``ray.cancel`` is recursive) or orphaned by its job's death ends with it."""
    if not on_ray or not items:
        return lambda: [fn(item) for item in items]
    import ray
    from ray import cloudpickle

    module = sys.modules.get(fn.__module__)
    if module is not None and module.__name__.startswith(PATH_MODULE_PREFIX):
        cloudpickle.register_pickle_by_value(module)
    task = ray.remote(num_cpus=1, max_retries=0)(fn)
    refs = [task.remote(item) for item in items]
    return lambda: list(ray.get(refs))
