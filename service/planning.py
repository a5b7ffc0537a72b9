"""The planner as a job runs it: in child processes under the planning limits.

Apart from the pipeline so that what plans a job (and a test's stand-in pipeline) imports the
settings and the planner only, not torch and the simulator.
"""

from __future__ import annotations

from opsynth.planner import bounded
from opsynth.planner.bounded import PlannerProcess
from opsynth.service.settings import Settings, get_settings


def job_planner() -> PlannerProcess:
    """The job's planner: children of the worker's planner server (started as the worker
    started, :func:`opsynth.planner.bounded.start_server`), else of multiprocessing's fork
    server (a pipeline run in-process: ``opsynth synthesize``, a Ray task), under
    OPSYNTH_PLANNER_DEADLINE_S and OPSYNTH_PLANNER_MEMORY_MB (their defaults if the
    environment's settings do not validate: the server refused to start with them)."""
    try:
        settings = get_settings()
    except ValueError:
        settings = Settings.model_construct()
    return PlannerProcess(
        settings.planner_deadline_s, settings.planner_memory_mb, server=bounded.this_server()
    )
