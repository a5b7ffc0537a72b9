"""Answer first: a done procedure whose oracle follows is held pending by its worker's lease.

On the whole plant the oracle takes minutes, so the procedure is written first and the
worker that wrote it goes on to the comparisons, heartbeating a lease on them; a reader sees
them pending while it beats and unavailable once it stops (the worker died).
"""

import os
import subprocess
import sys
from datetime import UTC, datetime, timedelta

import pytest

from opsynth.service import storage
from opsynth.service.jobs import comparisons_lost, free_slots
from opsynth.service.models import SynthesizeCreate
from opsynth.service.pipeline import stop_at_for
from opsynth.service.settings import Settings
from opsynth.service.storage import Status, Store, comparisons_state
from opsynth.simulator.plants import get_plant


@pytest.fixture
def store(tmp_path):
    return Store(Settings(data_dir=tmp_path).resolved_database_url)


def _pending():
    return {"comparisons": "pending", "procedure": {"steps": ["t+0 PC130.SV"], "kpis": {}}}


def test_a_worker_holds_its_pending_comparisons_by_heartbeat_past_the_fixed_wait(store):
    row = store.create({})
    assert store.claim(row.id, lease_s=60.0)
    attempt = store.get(row.id).attempts
    store.update(row.id, Status.DONE, result=_pending(), attempt=attempt, lease_s=60.0)
    done = store.get(row.id)
    assert done.status == "done" and done.lease_expires_at is not None
    # long after the fixed 60 s wait, the comparisons are pending while the lease holds...
    in_10_min = datetime.now(UTC) + timedelta(minutes=10)
    assert comparisons_state(done, now=in_10_min) == "unavailable"
    assert store.heartbeat(row.id, attempt, lease_s=900.0)  # a done row's lease beats on
    assert not store.heartbeat(row.id, attempt + 1, lease_s=900.0)  # only for its attempt
    beaten = store.get(row.id)
    assert comparisons_state(beaten, now=in_10_min) == "pending"
    # ... a done row is never requeued for its lapsed lease ...
    assert store.requeue_expired(now=in_10_min + timedelta(hours=1)) == []
    # ... and the patch ends the lease: nothing left to beat
    result = {**_pending(), "comparisons": "done"}
    assert store.complete_comparisons(row.id, attempt, result)
    patched = store.get(row.id)
    assert patched.lease_expires_at is None and comparisons_state(patched) == "done"
    assert not store.heartbeat(row.id, attempt, lease_s=60.0)


def test_a_finished_row_keeps_no_lease_unless_done_with_comparisons_to_follow(store):
    failed = store.create({})
    assert store.claim(failed.id)
    store.update(failed.id, Status.FAILED, error="no plan", attempt=1, lease_s=60.0)
    assert store.get(failed.id).lease_expires_at is None
    assert not store.heartbeat(failed.id, 1, lease_s=60.0)
    plain = store.create({})
    assert store.claim(plain.id)
    store.update(plain.id, Status.DONE, result={"comparisons": "done"}, attempt=1)
    assert store.get(plain.id).lease_expires_at is None


def test_training_stops_near_the_oracle_by_default_on_the_feed_section_only():
    feed, whole = get_plant("vam-feed-section"), get_plant("vam-plant")
    req = SynthesizeCreate.model_validate({"scenario": {"name": "mal03"}})
    assert req.training.stop_at is None
    assert stop_at_for(req, feed) == 0.99  # its oracle takes seconds: it runs first
    assert stop_at_for(req, whole) == 0.0  # minutes: the answer first, the oracle after
    asked = SynthesizeCreate.model_validate(
        {"scenario": {"name": "mal03"}, "training": {"stop_at": 0.9}}
    )
    assert stop_at_for(asked, whole) == 0.9
    none = SynthesizeCreate.model_validate(
        {"scenario": {"name": "mal03"}, "training": {"stop_at": 0}}
    )
    assert stop_at_for(none, feed) == 0.0


def test_a_worker_finishing_its_oracle_does_not_hold_the_next_jobs_slot():
    # local workers: the job past its answer ("a") frees its slot, one such per slot
    assert free_slots(2, ["a", "b"], {"a"}, overlaps=True) == 1
    assert free_slots(2, ["a", "b"], {"a", "b"}, overlaps=True) == 2
    assert free_slots(2, ["a", "b", "c", "d"], {"a", "b"}, overlaps=True) == 0
    assert free_slots(1, ["a", "c"], {"a"}, overlaps=True) == 0  # c runs a job
    assert free_slots(2, ["a", "b", "c"], {"a", "b", "c"}, overlaps=True) == 1  # 4 at most
    # a backend that queues its own tasks (Ray) counts every worker
    assert free_slots(2, ["a", "b"], {"a"}, overlaps=False) == 0
    assert free_slots(2, [], set(), overlaps=False) == 2


def test_comparisons_whose_worker_ended_are_written_unavailable_with_their_event(store):
    row = store.create({})
    assert store.claim(row.id)
    store.update(row.id, Status.DONE, result=_pending(), attempt=1, lease_s=60.0)
    assert not comparisons_lost(store, row.id, attempt=2)  # not that attempt's
    assert comparisons_lost(store, row.id, attempt=1)
    got = store.get(row.id)
    assert got.result["comparisons"] == "unavailable" and got.lease_expires_at is None
    last = store.events(row.id)[-1]
    assert (last.kind, last.data["comparisons"]) == ("comparisons", "unavailable")
    assert not comparisons_lost(store, row.id, attempt=1)  # once
    failed = store.create({})
    store.update(failed.id, Status.FAILED, error="no plan")
    assert not comparisons_lost(store, failed.id, attempt=0)


def test_a_done_rows_lease_is_not_extended_past_the_cap(store, monkeypatch):
    row = store.create({})
    assert store.claim(row.id)
    store.update(row.id, Status.DONE, result=_pending(), attempt=1, lease_s=60.0)
    assert store.heartbeat(row.id, 1, lease_s=60.0)
    monkeypatch.setattr(storage, "COMPARISONS_MAX_S", 0.0)  # the answer is older than the cap
    assert not store.heartbeat(row.id, 1, lease_s=60.0)


def test_a_worker_past_its_answer_lowers_every_thread_it_has(tmp_path):
    script = (
        "import os, threading\n"
        "from opsynth.service.jobs import COMPARISONS_NICE, _lower_priority\n"
        "started, stop, tids = threading.Event(), threading.Event(), []\n"
        "def pool():\n"
        "    tids.append(threading.get_native_id()); started.set(); stop.wait()\n"
        "t = threading.Thread(target=pool); t.start(); started.wait()\n"
        "_lower_priority()\n"
        "me = threading.get_native_id()\n"
        "print(os.getpriority(os.PRIO_PROCESS, me), os.getpriority(os.PRIO_PROCESS, tids[0]),"
        " COMPARISONS_NICE)\n"
        "stop.set(); t.join()\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    main, other, nice = (int(x) for x in out.stdout.split())
    assert main == other == max(nice, os.getpriority(os.PRIO_PROCESS, 0))
