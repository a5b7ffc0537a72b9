"""CPU of idle event streams (issue #13): the API server's CPU seconds per second while
``STREAMS`` clients (default 64, the default OPSYNTH_MAX_EVENT_STREAMS) follow
``GET /procedures/{id}/events`` of procedures that send nothing (queued behind one job that
sleeps), measured from /proc over ``SECONDS`` (default 20) once every stream is open.

The server runs as ``opsynth serve`` does (``cli/serve.py``'s uvicorn server, SQLite in a
temporary data folder, one worker); the clients are one thread each in this process.
Run: ``python -m opsynth.benchmarks.bench_event_streams [STREAMS] [SECONDS]``; prints JSON.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

SERVER = """
import sys
if __name__ == "__main__":
    from opsynth.service.api.main import create_app
    from opsynth.service.cli.serve import make_server
    from opsynth.service.settings import Settings
    settings = Settings(data_dir=sys.argv[1], workers=1)
    app = create_app(settings, pipeline=__file__ + ":sleeps")
    make_server(app, settings, "127.0.0.1", int(sys.argv[2]), "warning").run()
"""
PIPELINE = """
import time
def sleeps(request, report, ctx):
    time.sleep(3600)
"""


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _follow(port: int, pid: str, opened: threading.Event, stop: threading.Event) -> None:
    with socket.create_connection(("127.0.0.1", port)) as s:
        s.sendall(f"GET /procedures/{pid}/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())
        s.settimeout(0.5)
        seen = b""
        while not stop.is_set():
            try:
                seen = (seen + s.recv(65536))[-4096:]
            except TimeoutError:
                continue
            if b"text/event-stream" in seen:
                opened.set()


def _post(url: str, body: str) -> Any:
    req = urllib.request.Request(
        url, body.encode(), {"Content-Type": "application/json"}, method="POST"
    )
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.load(r)


def _get(url: str) -> Any:
    with urllib.request.urlopen(url, timeout=30) as r:
        return json.load(r)


def run(streams: int = 64, seconds: float = 20.0) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as folder:
        script = Path(folder) / "server.py"
        script.write_text(SERVER + PIPELINE)
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        server = subprocess.Popen([sys.executable, str(script), folder, str(port)])
        stop = threading.Event()
        clients: list[threading.Thread] = []
        try:
            base = f"http://127.0.0.1:{port}"
            for _ in range(600):
                try:
                    urllib.request.urlopen(f"{base}/health/live", timeout=1).close()
                    break
                except OSError:
                    time.sleep(0.1)
            body = json.dumps({"scenario": {"name": "mal03"}, "training": {"timesteps": 64}})
            ids = [_post(f"{base}/synthesize", body)["id"] for _ in range(streams)]
            opened = [threading.Event() for _ in ids]
            for pid, ev in zip(ids, opened, strict=True):
                t = threading.Thread(target=_follow, args=(port, pid, ev, stop), daemon=True)
                t.start()
                clients.append(t)
            for ev in opened:
                ev.wait(30)
            time.sleep(2.0)  # the first polls of every stream done
            if server.poll() is not None:
                raise RuntimeError(f"the server ended ({server.returncode})")
            before, t0 = _cpu_s(server.pid), time.monotonic()
            time.sleep(seconds)
            used, spent = _cpu_s(server.pid) - before, time.monotonic() - t0
            states = sum(
                _get(f"{base}/procedures/{i}")["status"] in ("queued", "planning", "training")
                for i in ids
            )
        finally:
            stop.set()
            for t in clients:
                t.join(2)
            server.terminate()
            server.wait(30)
    return {
        "streams": streams,
        "procedures_unfinished": states,
        "open": sum(ev.is_set() for ev in opened),
        "seconds": round(spent, 1),
        "server_cpu_share_of_a_core": round(used / spent, 3),
    }


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 64
    secs = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
    print(json.dumps(run(n, secs)))
