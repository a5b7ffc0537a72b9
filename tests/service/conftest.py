"""Fixtures of the service tests: a throwaway PostgreSQL server when one can be had, the real
app with its pipeline for the pipeline tests, and a watch on processes that must end."""

import os
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

PG_BIN = Path("/usr/lib/postgresql/15/bin")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def free_port() -> int:
    """A loopback TCP port free at the time of asking, for a server a test starts."""
    return _free_port()


def _as_postgres(args: list[str]) -> list[str]:
    # PostgreSQL refuses to run as root; CI runs as root, so run the server as `postgres`.
    if os.geteuid() == 0 and shutil.which("runuser"):
        return ["runuser", "-u", "postgres", "--", *args]
    return args


@pytest.fixture(scope="session")
def postgres_url():
    """OPSYNTH_TEST_POSTGRES_URL if set; else a server started from the local PostgreSQL
    binaries on a free loopback port in a temp dir; else the test is skipped."""
    url = os.environ.get("OPSYNTH_TEST_POSTGRES_URL")
    if url:
        yield url
        return
    initdb, pg_ctl = PG_BIN / "initdb", PG_BIN / "pg_ctl"
    if not (initdb.exists() and pg_ctl.exists()):
        pytest.skip("no PostgreSQL server binaries and no OPSYNTH_TEST_POSTGRES_URL")
    root = Path(tempfile.mkdtemp(prefix="opsynth-pg-"))
    data = root / "data"
    if os.geteuid() == 0:
        shutil.chown(root, "postgres", "postgres")
    port = _free_port()
    subprocess.run(
        _as_postgres([str(initdb), "-D", str(data), "-U", "opsynth", "-A", "trust"]),
        check=True,
        capture_output=True,
    )
    opts = f"-c listen_addresses=127.0.0.1 -c port={port} -k {root} -c fsync=off"
    subprocess.run(
        _as_postgres(
            [str(pg_ctl), "-D", str(data), "-o", opts, "-l", str(root / "log"), "-w", "start"]
        ),
        check=True,
        capture_output=True,
    )
    try:
        url = f"postgresql+psycopg://opsynth@127.0.0.1:{port}/postgres"
        deadline = time.monotonic() + 20
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        yield url
    finally:
        subprocess.run(
            _as_postgres([str(pg_ctl), "-D", str(data), "-m", "immediate", "stop"]),
            capture_output=True,
        )
        shutil.rmtree(root, ignore_errors=True)


# -- the real pipeline behind the real app (test_pipeline_api.py, test_pipeline_training.py) --


@pytest.fixture(scope="module")
def pipeline_client(tmp_path_factory):
    """The real app with two worker processes, one per module that asks for it."""
    from fastapi.testclient import TestClient

    from opsynth.service.api.main import create_app
    from opsynth.service.settings import Settings

    settings = Settings(data_dir=tmp_path_factory.mktemp("var"), workers=2)
    with TestClient(create_app(settings)) as c:
        yield c


def _finished(client, pid, timeout=240.0, comparisons=True):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        body = client.get(f"/procedures/{pid}").json()
        # a procedure answered first is read once its oracle is beside it (unless asked not)
        pending = comparisons and body.get("comparisons") == "pending"
        if body["status"] in ("done", "failed", "cancelled") and not pending:
            return body
        time.sleep(0.2)
    raise AssertionError(body)


def _submit(client, name, params=None, timesteps=1024, **extra):
    body = {
        "scenario": {"name": name, "params": params or {}},
        "training": {"timesteps": timesteps, "seed": 1},
        **extra,
    }
    r = client.post("/synthesize", json=body)
    assert r.status_code == 202, r.text
    return r.json()["id"]


@pytest.fixture(scope="session")
def finished():
    """``finished(client, id)``: the procedure's body once it is done (and its comparisons are
    no longer pending), failed or cancelled."""
    return _finished


@pytest.fixture(scope="session")
def submit():
    """``submit(client, scenario, params, timesteps, **request)``: the new procedure's id."""
    return _submit


VAM_FEED = Path(__file__).resolve().parents[2] / "knowledge" / "bases" / "vam-feed"


def _vam_files(**changes: str) -> dict[str, str]:
    text = (VAM_FEED / "base.yaml").read_text()
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new, 1)
    files = {"base.yaml": text}
    for doc in (VAM_FEED / "docs").glob("*.md"):
        files[f"docs/{doc.name}"] = doc.read_text()
    return files


@pytest.fixture(scope="session")
def vam_files():
    """``vam_files(old=new, ...)``: the vam-feed base as an upload (file name -> text), with
    ``old`` replaced by ``new`` once in base.yaml."""
    return _vam_files


class Processes:
    """Whether processes (by pid) still run: a zombie counts as ended."""

    @staticmethod
    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        stat = Path(f"/proc/{pid}/stat")
        return stat.exists() and stat.read_text().split()[2] != "Z"

    def gone(self, pids, timeout: float = 30.0) -> bool:
        """Whether every one of ``pids`` has ended within ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while any(self.alive(p) for p in pids) and time.monotonic() < end:
            time.sleep(0.1)
        return not any(self.alive(p) for p in pids)


@pytest.fixture(scope="session")
def processes() -> Processes:
    return Processes()
