"""A job plans in children of its worker's planner server (issue #13 item 2): each call in a
fresh fork of a single-threaded server the worker started first, under the planning stage's
deadline and the memory limit (OPSYNTH_PLANNER_MEMORY_MB), whose failure names the setting.

The module's top level imports no more than a job's planning needs (not the pipeline, not
torch): the worker below loads it to find its stand-in pipeline."""

import os
import threading
import time

import pytest

from opsynth.knowledge import Direction, load_knowledge_base
from opsynth.knowledge.loader import knowledge_base_from_data
from opsynth.knowledge.synthetic import generate_data
from opsynth.planner import (
    Deadline,
    PlannerProcess,
    PlannerProcessError,
    PlanningMemoryError,
    bounded,
    make_request,
)
from opsynth.planner.bounded import PlannerServer
from opsynth.service.planning import job_planner
from opsynth.service.settings import get_settings

HERE = __file__  # the worker loads the pipeline below from this file
MAL03 = {"FI101.PV": Direction.UP, "PC130.PV": Direction.UP}
LEVEL = {"FI1.PV": Direction.UP, "LC1.PV": Direction.UP}


def large_base():
    """100 synthetic level loops followed 50 rules deep: plans in well under a second, but
    its solving needs more than 16 MB."""
    data, document = generate_data(100)
    data.setdefault("planner", {})["max_path_length"] = 50
    return knowledge_base_from_data(data, file="<large>", documents={"notes": document})


def plans(request, report, ctx):
    """A job's planner (job_planner, as run_pipeline has it) planning MAL03, which it reports,
    then the large base under the memory limit the request sets in the worker's environment
    (as a site sets it for its server)."""
    planner = job_planner()
    plan = planner.plan(make_request(load_knowledge_base("vam-feed"), MAL03, ["PC130.PV"]))
    server = planner.server
    report.progress(
        {
            "worker": os.getpid(),
            "server": server.pid if server is not None else None,
            "child": planner.last_pid,
            "memory_mb": planner.memory_mb,
            "elements": list(plan.elements),
        },
        force=True,
    )
    os.environ["OPSYNTH_PLANNER_MEMORY_MB"] = str(request["memory_mb"])
    get_settings.cache_clear()
    job_planner().plan(make_request(large_base(), LEVEL, ["LC1.PV"]))
    return {}


def test_a_jobs_planning_runs_in_its_planner_server_under_the_memory_limit(tmp_path):
    from opsynth.service.jobs import Dispatcher, LocalProcessBackend
    from opsynth.service.storage import Status, Store

    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    url = str(store.engine.url)
    dispatcher = Dispatcher(store, LocalProcessBackend(1), url, tmp_path, f"{HERE}:plans")
    pid = store.create({"memory_mb": 16}).id
    end = time.monotonic() + 60
    while not Status(store.get(pid).status).finished:
        assert time.monotonic() < end, store.get(pid).status
        dispatcher.tick()
        time.sleep(0.05)
    got = next(e.data for e in store.events(pid) if e.kind == "progress")
    assert got["server"] is not None and got["memory_mb"] == 1024
    assert got["child"] not in (got["worker"], got["server"], None)
    assert got["elements"] == ["PC130.SV"]
    row = store.get(pid)
    assert row.status == "failed"
    assert "planning stopped at the memory limit of 16 MB (OPSYNTH_PLANNER_MEMORY_MB=16)" in (
        row.error
    )


def test_the_planning_stage_fails_a_job_naming_the_memory_limit():
    from opsynth.service.errors import PipelineError
    from opsynth.service.models import SynthesizeCreate
    from opsynth.service.pipeline import plan_stage
    from opsynth.service.results import Observed

    req = SynthesizeCreate.model_validate({"scenario": {"name": "mal03"}})
    seen = Observed(2.0, dict.fromkeys(LEVEL, 1.0), LEVEL)
    # the limit is on what the child's address space adds: a small plan may fit in the heap
    # the fork already has, so the plan here needs more than the limit whatever that heap is
    with pytest.raises(PipelineError) as info:
        plan_stage(req, large_base(), seen, "LC1.PV", PlannerProcess(30, 8))
    assert str(info.value).startswith(
        "planning failed: planning stopped at the memory limit of 8 MB "
        "(OPSYNTH_PLANNER_MEMORY_MB=8) during "
    )
    assert info.value.partial.observations == seen


@pytest.fixture(scope="module")
def server():
    # this test process may have other threads; what it runs here touches none of their locks
    s = PlannerServer(require_one_thread=False)
    yield s
    s.close()


def test_the_servers_children_end_clearly_and_the_server_goes_on(server):
    request = make_request(load_knowledge_base("vam-feed"), MAL03, ["PC130.PV"])
    with pytest.raises(PlannerProcessError) as info:
        PlannerProcess(server=server).call(os._exit, (7,), Deadline(30))
    assert "ended without an answer (exit code 7)" in str(info.value)
    # the limit is on what a child adds to the address space it was forked with; this server
    # is forked from the test process, whose heap may hold tens of MB free after other tests
    # (a plan can fit in them), so the child here asks for more than any such heap: 1 GB
    with pytest.raises(PlanningMemoryError) as memory:
        PlannerProcess(30, 8, server=server).call(bytearray, (2**30,), Deadline(30))
    assert memory.value.limit == "OPSYNTH_PLANNER_MEMORY_MB=8"
    child = PlannerProcess(30, 1024, server=server)
    assert child.plan(request) == bounded.plan(request)
    assert child.last_pid not in (os.getpid(), server.pid)
    assert server.alive()


def test_a_planner_server_needs_a_single_threaded_start_and_ends_when_closed():
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        with pytest.raises(RuntimeError, match="one thread"):
            PlannerServer()
    finally:
        stop.set()
        other.join()
    s = PlannerServer(require_one_thread=False)
    assert s.alive()
    s.close()
    assert not s.alive()
    with pytest.raises(ChildProcessError):
        os.waitpid(s.pid, os.WNOHANG)
