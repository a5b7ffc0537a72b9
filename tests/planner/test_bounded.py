"""Planning bounded as a whole (issue #13 item 2): one deadline for grounding, solving and the
unsat-core loop; in a child process, killed at the deadline and held to a memory limit."""

from __future__ import annotations

import os
import time

import pytest

from opsynth.knowledge import KnowledgeBase
from opsynth.knowledge.loader import knowledge_base_from_data
from opsynth.knowledge.synthetic import generate_data
from opsynth.planner import (
    Deadline,
    InvalidRequestError,
    PlannerProcess,
    PlannerProcessError,
    PlanningMemoryError,
    PlanningTimeoutError,
    Unsatisfiable,
    deadline_for,
    make_request,
    plan,
    why_not,
)
from opsynth.planner.bounded import next_plans

MAL03 = {"FI101.PV": "up", "PC130.PV": "up"}
NO_PLAN = {  # the heat exchanger with its valve stuck and the process valve excluded
    "TC1.PV": "down",
    "TC1.MV": "up",
    "FI2.PV": "down",
    "FI1.PV": "normal",
    "TI2.PV": "normal",
    "TV1.POS": "down",
}


def _deep(elements: int, max_path_length: int) -> KnowledgeBase:
    data, document = generate_data(elements)
    data.setdefault("planner", {})["max_path_length"] = max_path_length
    return knowledge_base_from_data(data, file="<dense>", documents={"notes": document})


@pytest.fixture(scope="module")
def dense() -> KnowledgeBase:
    """50 level loops followed 200 rules deep: a small valid base whose diagnosis takes
    seconds to ground (the whole plan some 20 s)."""
    return _deep(250, 200)


@pytest.fixture(scope="module")
def large() -> KnowledgeBase:
    """100 level loops followed 50 rules deep: its diagnosis grounds to tens of MB."""
    return _deep(500, 50)


def test_one_deadline_spans_every_stage(vam) -> None:
    stages: list[str] = []
    deadline = Deadline(30, "test", on_stage=stages.append)
    plan(make_request(vam, MAL03, ["PC130.PV"]), deadline=deadline)
    assert stages == [
        "grounding for diagnosis",
        "solving for diagnosis",
        "grounding for selection",
        "solving for selection",
    ]


def test_the_unsat_core_loop_draws_on_the_same_deadline(exchanger) -> None:
    stages: list[str] = []
    request = make_request(exchanger, NO_PLAN, ["TC1.PV"], exclude=("FV1.MV",))
    with pytest.raises(Unsatisfiable):
        plan(request, deadline=Deadline(30, "test", on_stage=stages.append))
    assert "unsat core for selection" in stages
    assert stages[-1] == "solving for selection"  # the relaxed solve after the core


def test_a_spent_deadline_fails_at_once_naming_the_limit(vam) -> None:
    request = make_request(vam, MAL03, ["PC130.PV"])
    with pytest.raises(PlanningTimeoutError) as info:
        why_not(request, "PC130.MV", deadline=deadline_for(request, deadline_s=1e-9))
    assert info.value.limit == "OPSYNTH_PLANNER_DEADLINE_S=1e-09"
    assert "time limit of 1e-09 s (OPSYNTH_PLANNER_DEADLINE_S=1e-09)" in str(info.value)
    # the first stage: grounding the diagnosis, or solving it when this base's diagnosis
    # program is ground already (it is ground once per base and mode setting)
    assert info.value.stage in ("grounding for diagnosis", "solving for diagnosis")


def test_the_deadline_is_the_tighter_of_the_base_and_the_cap(vam) -> None:
    request = make_request(vam, MAL03, ["PC130.PV"])
    assert deadline_for(request, 60).limit == "planner.timeout_s=10 of knowledge base 'vam-feed'"
    assert deadline_for(request, 60).seconds == vam.planner.timeout_s
    assert deadline_for(request, 2).limit == "OPSYNTH_PLANNER_DEADLINE_S=2"
    mine = make_request(vam, MAL03, ["PC130.PV"], timeout_s=1)
    assert deadline_for(mine, 60).limit == "the request's timeout_s=1"


def test_the_child_answers_with_the_planner_objects(vam) -> None:
    request = make_request(vam, MAL03, ["PC130.PV"])
    child = PlannerProcess(deadline_s=30, memory_mb=256)
    assert child.plan(request) == plan(request)
    assert child.last_pid is not None and child.last_pid != os.getpid()
    answer = child.why_not(request, "PC130.MV")
    assert answer.feasible and answer.forced_plan is not None


def test_the_next_plans_come_from_one_forked_child_within_the_deadline(vam) -> None:
    request = make_request(vam, MAL03, ["PC130.PV"])
    best = plan(request)
    child = PlannerProcess(deadline_s=30, start_method="fork")
    runners = child.next_plans(request, best, 2)
    assert runners and child.last_pid != os.getpid()
    assert all(p.elements != best.elements and p.cost >= best.cost for p in runners)
    # a spent deadline: the plans found by then (none), not an error
    assert next_plans(request, best, 2, deadline=deadline_for(request, 1e-9)) == ()


def test_the_childs_errors_are_raised_again_whole(vam, exchanger) -> None:
    child = PlannerProcess(deadline_s=30)
    with pytest.raises(InvalidRequestError) as bad:
        child.why_not(make_request(vam, MAL03, ["PC130.PV"]), "XX9.SV")
    assert bad.value.field == "element" and bad.value.item == "XX9.SV"
    assert str(bad.value).startswith("element 'XX9.SV': not a manipulable element")
    with pytest.raises(Unsatisfiable) as none:
        child.plan(make_request(exchanger, NO_PLAN, ["TC1.PV"], exclude=("FV1.MV",)))
    assert none.value.stage == "selection" and len(none.value.core) == 3
    assert none.value.diagnosis[0].malfunctions == ("tv1_stuck",)


def test_a_dense_base_is_killed_at_the_deadline_naming_it(dense) -> None:
    request = make_request(dense, {"FI1.PV": "up", "LC1.PV": "up"}, ["LC1.PV"])
    child = PlannerProcess(deadline_s=0.3)
    with pytest.raises(PlanningTimeoutError) as info:
        child.plan(request)
    # killed while grounding (clingo cannot be interrupted there), not asked to stop
    assert str(info.value).startswith(
        "planning stopped at the time limit of 0.3 s (OPSYNTH_PLANNER_DEADLINE_S=0.3) "
        "during grounding for diagnosis"
    )
    assert child.last_pid is not None
    with pytest.raises(ProcessLookupError):
        os.kill(child.last_pid, 0)


def test_a_base_past_the_memory_limit_fails_naming_it(large) -> None:
    request = make_request(large, {"FI1.PV": "up", "LC1.PV": "up"}, ["LC1.PV"])
    with pytest.raises(PlanningMemoryError) as info:
        PlannerProcess(deadline_s=60, memory_mb=8).plan(request)
    assert info.value.limit == "OPSYNTH_PLANNER_MEMORY_MB=8"
    assert "memory limit of 8 MB (OPSYNTH_PLANNER_MEMORY_MB=8) during " in str(info.value)


def test_a_child_that_dies_is_a_clear_error() -> None:
    with pytest.raises(PlannerProcessError) as info:
        PlannerProcess().call(os.abort, (), Deadline(30))
    assert "ended without an answer (signal SIGABRT)" in str(info.value)


def test_a_reused_diagnosis_does_not_inherit_an_earlier_calls_deadline(vam) -> None:
    """The diagnosis program is ground once per base; a later call must not fail on the
    deadline the grounding ran under (spent by then), and does fail on its own."""
    from opsynth.planner import diagnosis
    from opsynth.planner.solving import within

    request = make_request(vam, MAL03, ["PC130.PV"])
    diagnosis._PROGRAMS._programs.pop(id(vam), None)  # ground it under the deadline below
    grounding = Deadline(30.0)
    with within(grounding):
        first = diagnosis.diagnose(request)
    grounding.at = time.monotonic() - 1  # that call's deadline is spent now
    assert diagnosis.diagnose(request).diagnoses == first.diagnoses
    with within(Deadline(30.0, at=time.monotonic() - 1)), pytest.raises(PlanningTimeoutError):
        diagnosis.diagnose(request)


# A process that plans first and starts the job backend later (a test run, a benchmark): the
# backend's fork server must import what its jobs need, whoever started the server first.
FORKSERVER_ORDER = """
import multiprocessing, sys
from opsynth.knowledge import load_knowledge_base
from opsynth.planner import PlannerProcess, make_request, bounded

def imported(conn):
    conn.send(sorted(m for m in ("colorsys", "opsynth.planner") if m in sys.modules))

def child_imports():
    ctx = multiprocessing.get_context("forkserver")
    ours, theirs = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=imported, args=(theirs,))
    proc.start()
    got = ours.recv()
    proc.join()
    return got

if __name__ == "__main__":
    planner = PlannerProcess(60)
    planner.warm()  # the planner starts the fork server alone
    print(child_imports())
    # what LocalProcessBackend does with the pipeline: colorsys stands for it (cheap, unused)
    bounded.preload_forkserver(["colorsys"], replace=True)
    print(child_imports())
    bounded.preload_forkserver(["colorsys"], replace=True)  # covered: the server stays
    planner.warm()
    kb = load_knowledge_base("vam-feed")
    request = make_request(kb, {"FI101.PV": "up", "PC130.PV": "up"}, ["PC130.PV"])
    print(planner.plan(request).manipulations[0].element)
"""


def test_a_fork_server_started_by_the_planner_is_replaced_by_one_with_the_backends_imports(
    tmp_path,
) -> None:
    import subprocess
    import sys

    script = tmp_path / "order.py"  # a file: the children find `imported` in the main module
    script.write_text(FORKSERVER_ORDER)
    out = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    before, after, element = out.stdout.split("\n")[:3]
    assert before == "['opsynth.planner']"  # the planner's own server lacks the module
    assert after == "['colorsys', 'opsynth.planner']"
    assert element == "PC130.SV"  # the planner still plans from the new server
