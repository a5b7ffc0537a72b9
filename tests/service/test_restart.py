"""Durability: the server killed during training loses nothing; after a restart the job runs
again (once its lease, 5 s here, has lapsed), without optimising its oracle again (the cache),
and finishes with a valid procedure.
`opsynth submit/status/explain` talk to it."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

OPSYNTH = Path(sys.executable).parent / "opsynth"


def start_server(data_dir, port):
    env = {
        **os.environ,
        "OPSYNTH_DATA_DIR": str(data_dir),
        "OPSYNTH_WORKERS": "1",
        "OPSYNTH_LEASE_S": "5",
        "OPSYNTH_HEARTBEAT_S": "0.5",
    }
    proc = subprocess.Popen(
        [str(OPSYNTH), "serve", "--port", str(port), "--log-level", "warning"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            get(port, "/health")
            return proc
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise AssertionError("server did not start")


def get(port, path):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=10) as r:
        return json.loads(r.read())


def wait_status(port, pid, wanted, timeout=180):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = get(port, f"/procedures/{pid}")["status"]
        if status in wanted:
            return status
        time.sleep(0.2)
    raise AssertionError(f"still {status}")


def wait_progress(db, pid, timeout=120):
    """Until the worker has reported training progress (timesteps) for ``pid``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with sqlite3.connect(db) as conn:
            rows = conn.execute(
                "SELECT data FROM events WHERE procedure_id = ? AND kind = 'progress'", (pid,)
            ).fetchall()
        if any("timesteps" in json.loads(r[0]) for r in rows):
            return
        time.sleep(0.1)
    raise AssertionError("no training progress")


def cli(*args):
    return subprocess.run([str(OPSYNTH), *args], capture_output=True, text=True, timeout=60)


def worker_pids(server_pid):
    """Every process below the server: its workers, and the fork server they fork from."""
    out = subprocess.run(["ps", "-e", "-o", "pid=,ppid="], capture_output=True, text=True).stdout
    children = {}
    for line in out.splitlines():
        pid, ppid = map(int, line.split())
        children.setdefault(ppid, []).append(pid)
    found, todo = [], [server_pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def test_a_server_killed_mid_training_finishes_the_job_after_restart(
    tmp_path, free_port, processes
):
    port = free_port
    url = f"http://127.0.0.1:{port}"
    server = start_server(tmp_path, port)
    try:
        sub = cli(
            "submit",
            "--url",
            url,
            "--scenario",
            "mal03",
            "--param",
            "magnitude=1.2",
            "--timesteps",
            "4096",  # the server is killed at the first progress point, a quarter in at most
            "--json",
        )
        assert sub.returncode == 0, sub.stderr
        pid = json.loads(sub.stdout)["id"]
        wait_progress(tmp_path / "opsynth.db", pid)  # inside PPO's training loop
        workers = worker_pids(server.pid)
        assert len(workers) >= 2  # the fork server and the job's worker
    finally:
        server.send_signal(signal.SIGKILL)
        server.wait(10)
    assert processes.gone(workers, timeout=15), "an orphaned worker kept running"

    server = start_server(tmp_path, port)
    try:
        assert wait_status(port, pid, {"done", "failed"}) == "done"
        body = get(port, f"/procedures/{pid}")
        assert body["attempts"] == 2
        # attempt 1 got past the oracle (it was training): attempt 2 replays its values
        with sqlite3.connect(tmp_path / "opsynth.db") as conn:
            oracles = [
                json.loads(r[0])
                for r in conn.execute(
                    "SELECT data FROM events WHERE procedure_id = ? AND kind = 'progress' "
                    "ORDER BY seq",
                    (pid,),
                )
                if "oracle_reward" in json.loads(r[0])
            ]
        assert [o.get("oracle_cached") for o in oracles][-1] is True
        assert oracles[0]["oracle_reward"] == oracles[-1]["oracle_reward"]
        assert body["procedure"]["steps"] and body["kpis"]["proposed"]["reward"] > 5
        status = cli("status", "--url", url, pid)
        assert status.returncode == 0 and f"procedure {pid}: done" in status.stdout
        explain = cli("explain", "--url", url, pid, "--json")
        assert json.loads(explain.stdout)["diagnosis"][0]["malfunctions"] == ["mal03"]
        missing = cli("status", "--url", url, "nope")
        assert missing.returncode == 2 and "HTTP 404" in missing.stderr
    finally:
        server.terminate()
        server.wait(20)


def test_cli_reports_an_unreachable_service_in_one_line():
    out = cli("status", "--url", "http://127.0.0.1:9", "x")
    assert out.returncode == 2 and "cannot reach the service" in out.stderr
    assert "Traceback" not in out.stderr
