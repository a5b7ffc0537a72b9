"""Fixtures of the browser tests: the real service in a subprocess, headless Chromium driven by
Playwright through Debian's `chromium` binary, and procedures to look at.

Chromium runs with a fresh profile, no sandbox (CI runs as root) and every background service
off: this machine's network is closed, and the page must need nothing but the service.

Every wait is a Playwright `expect()` on a locator, which retries until its timeout: the page's
strict CSP refuses the `eval` behind string predicates (`wait_for_function`), and a test that
reads the page before it is in a known state passes or fails by timing. The client says when a
procedure is fully on screen with `#content[data-shown=<id>]` and when its event stream has been
replayed with `#progress-panel[data-replayed=<id>]`; page.evaluate only reads state after that.
"""

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import BrowserContext, Page, expect, sync_playwright

OPSYNTH = Path(sys.executable).parent / "opsynth"
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "web"
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
DESKTOP = {"width": 1280, "height": 800}
TABLET = {"width": 768, "height": 1024}
# Seconds: how long an expect() keeps retrying. Generous, because two cores are shared by the
# test workers and the service's training; a passing expect returns as soon as it holds.
EXPECT_TIMEOUT_S = 30
# Seconds: how long a procedure may take in the service (a few thousand PPO steps).
RUN_TIMEOUT_S = 180
expect.set_options(timeout=EXPECT_TIMEOUT_S * 1000)


def chromium_path() -> str | None:
    """OPSYNTH_TEST_CHROMIUM, else Debian's chromium on PATH (`make test` installs it)."""
    given = os.environ.get("OPSYNTH_TEST_CHROMIUM")
    if given:
        return given
    return shutil.which("chromium") or shutil.which("chromium-browser")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Service:
    url: str
    process: subprocess.Popen[bytes]
    log: Path

    def get(self, path: str) -> Any:
        with urllib.request.urlopen(f"{self.url}{path}", timeout=10) as r:
            return json.loads(r.read())

    def post(self, path: str, body: dict[str, Any]) -> tuple[int, Any]:
        req = urllib.request.Request(
            f"{self.url}{path}",
            data=json.dumps(body).encode(),
            headers={"Content-Type": "application/json"},
            method="POST",
        )
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as err:
            return err.code, json.loads(err.read())

    def submit(self, body: dict[str, Any]) -> str:
        status, accepted = self.post("/synthesize", body)
        assert status == 202, accepted
        return str(accepted["id"])

    def wait(self, pid: str, timeout: float = RUN_TIMEOUT_S) -> dict[str, Any]:
        """Poll GET /procedures/{pid} (every 0.2 s, at most `timeout` s) until it finishes."""
        deadline = time.monotonic() + timeout
        while True:
            row = self.get(f"/procedures/{pid}")
            if row["status"] in ("done", "failed", "cancelled"):
                return dict(row)
            if time.monotonic() > deadline:
                raise AssertionError(
                    f"procedure {pid} still {row['status']} after {timeout} s; "
                    f"log: {self.log_tail()}"
                )
            time.sleep(0.2)

    def log_tail(self) -> str:
        return self.log.read_text(errors="replace")[-3000:] if self.log.exists() else ""


@pytest.fixture(scope="session")
def chromium() -> str:
    path = chromium_path()
    if path is None:
        pytest.skip("no chromium binary: `make test` installs Debian's chromium (apt-get)")
    return path


@pytest.fixture(scope="session")
def service(tmp_path_factory: pytest.TempPathFactory, chromium: str):
    """`opsynth serve` on a free loopback port with its own data dir and one worker."""
    data = tmp_path_factory.mktemp("opsynth-data")
    port = free_port()
    log = data / "server.log"
    env = {**os.environ, "OPSYNTH_DATA_DIR": str(data), "OPSYNTH_WORKERS": "1"}
    env.pop("OPSYNTH_API_TOKEN", None)
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [str(OPSYNTH), "serve", "--port", str(port), "--log-level", "warning"],
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    svc = Service(f"http://127.0.0.1:{port}", proc, log)
    # readiness: GET /health answers once the app has started and reached its database
    deadline = time.monotonic() + 60
    while True:
        try:
            if svc.get("/health")["status"] == "ok":
                break
        except OSError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"the service did not start: {svc.log_tail()}")
        time.sleep(0.1)
    yield svc
    proc.terminate()
    try:
        proc.wait(20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


@pytest.fixture(scope="session")
def browser_context(tmp_path_factory: pytest.TempPathFactory, chromium: str):
    """One headless Chromium with a fresh profile directory for the whole session."""
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(profile),
            executable_path=chromium,
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport=DESKTOP,
            accept_downloads=True,
            locale="en-US",
            timezone_id="UTC",
        )
        context.set_default_timeout(30_000)
        yield context
        context.close()


@dataclass
class Watch:
    """What the page did that a test may refuse: script errors, console errors, foreign hosts."""

    origin: str
    errors: list[str] = field(default_factory=list)
    foreign: list[str] = field(default_factory=list)

    def check(self, allow_http_errors: bool = False) -> None:
        errors = [
            e
            for e in self.errors
            if not (allow_http_errors and "Failed to load resource: the server responded" in e)
        ]
        assert not errors, errors
        assert not self.foreign, f"the page asked for something outside opsynth: {self.foreign}"


@pytest.fixture
def page(browser_context: BrowserContext, service: Service):
    """A new tab at desktop size; `page.watch` records errors and non-local requests."""
    tab = browser_context.new_page()
    tab.set_viewport_size(DESKTOP)
    watch = Watch(service.url)
    tab.on("pageerror", lambda exc: watch.errors.append(f"uncaught: {exc}"))
    tab.on(
        "console",
        lambda msg: watch.errors.append(f"console: {msg.text}") if msg.type == "error" else None,
    )

    def on_request(request: Any) -> None:
        url = request.url
        if not url.startswith((service.url, "data:", "blob:")):
            watch.foreign.append(url)

    tab.on("request", on_request)
    tab.watch = watch  # type: ignore[attr-defined]
    yield tab
    tab.close()


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


@pytest.fixture(scope="session")
def done_mal03(service: Service) -> dict[str, Any]:
    """MAL03 (magnitude 1.2) with a small budget, finished, as GET /procedures/{id} shows it."""
    pid = service.submit(
        {
            "scenario": {"name": "mal03", "params": {"magnitude": 1.2}},
            "knowledge_base": "vam-feed",
            "training": {"timesteps": 2048, "seed": 0},
        }
    )
    row = service.wait(pid)
    assert row["status"] == "done", row["error"]
    return row


@pytest.fixture(scope="session")
def done_forced_mv(service: Service) -> dict[str, Any]:
    """MAL03 (magnitude 1.2) trained on the plan forced to PC130.MV (the controller's output,
    which needs PC130 in MAN), with a small budget, finished."""
    pid = service.submit(
        {
            "scenario": {"name": "mal03", "params": {"magnitude": 1.2}},
            "force_element": "PC130.MV",
            "training": {"timesteps": 1024, "seed": 0},
        }
    )
    row = service.wait(pid)
    assert row["status"] == "done", row["error"]
    return row


@pytest.fixture(scope="session")
def failed_pcv101(service: Service) -> dict[str, Any]:
    """PCV101 stuck: the knowledge has no plan for it, so the procedure fails with the reason."""
    pid = service.submit({"scenario": {"name": "pcv101_stuck"}, "training": {"timesteps": 2048}})
    row = service.wait(pid)
    assert row["status"] == "failed"
    return row


def wait_shown(page: Page, procedure_id: str, timeout_s: float = EXPECT_TIMEOUT_S) -> None:
    """Wait (at most `timeout_s` s for each hook) until the client shows the procedure whole:
    its result (or failure) and explanation rendered, and its event stream replayed into the
    stages and the training curve."""
    timeout = timeout_s * 1000
    expect(page.locator("#content")).to_have_attribute("data-shown", procedure_id, timeout=timeout)
    expect(page.locator("#progress-panel")).to_have_attribute(
        "data-replayed", procedure_id, timeout=timeout
    )


@pytest.fixture
def shown():
    """`shown(page, id[, timeout_s])`: wait until the page shows procedure `id` whole."""
    return wait_shown


@pytest.fixture
def open_client(page: Page, service: Service):
    """Load the client (at a finished procedure, if given) and wait until it shows it whole."""

    def load(procedure_id: str | None = None) -> Page:
        page.goto(f"{service.url}/" + (f"#{procedure_id}" if procedure_id else ""))
        expect(page.locator("body")).to_have_attribute("data-ready", "true")
        if procedure_id:
            wait_shown(page, procedure_id)
        return page

    return load
