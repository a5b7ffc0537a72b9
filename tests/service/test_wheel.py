"""The wheel: built from the git-tracked files alone, it holds everything the service serves.

The slow tests build it from a copy of the tracked files plus the npm packages package-lock.json
pins (copied from service/web/node_modules, so no network), install it into a fresh venv outside
the source tree and run `opsynth serve` from there. The fast tests check setup.py's vendor step.
"""

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import time
import urllib.error
import urllib.request
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
WEB = ROOT / "service" / "web"
ASSET = re.compile(r"""\b(?:src|href)=["']([^"']+)["']""", re.IGNORECASE)


def load_setup_script():
    """setup.py as a module (its setup() call only runs as __main__)."""
    spec = importlib.util.spec_from_file_location("opsynth_setup_script", ROOT / "setup.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def vendor_table() -> dict[str, str]:
    return json.loads((WEB / "package.json").read_text())["opsynth"]["vendor"]


def locked_packages() -> dict[str, str]:
    """node_modules/<package> -> version, as package-lock.json pins them."""
    lock = json.loads((WEB / "package-lock.json").read_text())
    return {k: v["version"] for k, v in lock["packages"].items() if k.startswith("node_modules/")}


def fake_web(tmp_path: Path, versions: dict[str, str]) -> Path:
    """A service/web copy whose node_modules holds the vendor packages at ``versions``."""
    web = tmp_path / "web"
    web.mkdir()
    shutil.copy(WEB / "package.json", web)
    shutil.copy(WEB / "package-lock.json", web)
    setup_script = load_setup_script()
    for rel in vendor_table().values():
        package = setup_script.npm_package(rel)
        file = web / "node_modules" / rel
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text("x")
        manifest = web / "node_modules" / package / "package.json"
        manifest.write_text(json.dumps({"name": package, "version": versions[package]}))
    return web


# -- setup.py's vendor step (fast) ---------------------------------------------------------


def test_vendor_step_accepts_node_modules_at_the_locked_versions(tmp_path):
    setup_script = load_setup_script()
    pins = {k.removeprefix("node_modules/"): v for k, v in locked_packages().items()}
    web = fake_web(tmp_path, pins)
    files = setup_script.ensure_node_modules(web)
    assert files == vendor_table()
    assert {"chart.umd.min.js", "swagger-ui-bundle.js", "swagger-ui.css"} <= set(files)


def test_vendor_step_refuses_a_version_other_than_the_lockfile_pins(tmp_path):
    setup_script = load_setup_script()
    pins = {k.removeprefix("node_modules/"): v for k, v in locked_packages().items()}
    web = fake_web(tmp_path, {**pins, "chart.js": "4.0.0"})
    with pytest.raises(setup_script.VendorError) as err:
        setup_script.ensure_node_modules(web)
    message = str(err.value)
    assert f"chart.js 4.0.0 but package-lock.json pins {pins['chart.js']}" in message
    assert "npm ci --prefix" in message


def test_vendor_step_without_node_modules_or_npm_says_what_to_run(tmp_path, monkeypatch):
    setup_script = load_setup_script()
    web = tmp_path / "web"
    web.mkdir()
    shutil.copy(WEB / "package.json", web)
    shutil.copy(WEB / "package-lock.json", web)
    monkeypatch.setattr(setup_script.shutil, "which", lambda _name: None)
    with pytest.raises(setup_script.VendorError, match=r"node_modules is missing and npm is not"):
        setup_script.ensure_node_modules(web)


def test_vendor_step_names_a_missing_file(tmp_path):
    setup_script = load_setup_script()
    pins = {k.removeprefix("node_modules/"): v for k, v in locked_packages().items()}
    web = fake_web(tmp_path, pins)
    (web / "node_modules" / "swagger-ui-dist" / "swagger-ui.css").unlink()
    with pytest.raises(setup_script.VendorError, match=r"vendor file swagger-ui.css"):
        setup_script.ensure_node_modules(web)


# -- the built wheel (slow) ----------------------------------------------------------------


def tracked_files() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout of opsynth")
    out = subprocess.run(
        ["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True, check=True
    ).stdout
    return [name for name in out.decode().split("\0") if name]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel built with `pip wheel --no-deps --no-build-isolation` from a clean copy."""
    src = tmp_path_factory.mktemp("source")
    for name in tracked_files():
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    for key in locked_packages():
        package = WEB / key
        if not package.is_dir():
            pytest.fail(f"{package} is missing: run `npm ci --prefix service/web`")
        shutil.copytree(package, src / "service" / "web" / key, symlinks=True)
    out = tmp_path_factory.mktemp("dist")
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "--wheel-dir",
            str(out),
            str(src),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    (built,) = out.glob("opsynth-*.whl")
    return built


@pytest.mark.slow
def test_wheel_holds_opsynth_only_with_everything_the_service_serves(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {name.split("/")[0] for name in names}
    assert len(top) == 2 and "opsynth" in top, top
    (dist_info,) = top - {"opsynth"}
    assert re.fullmatch(r"opsynth-[^/]+\.dist-info", dist_info)
    assert not [n for n in names if "node_modules" in n or "__pycache__" in n]

    vendor = {n.removeprefix("opsynth/service/web/vendor/") for n in names if "/vendor/" in n}
    assert vendor == set(vendor_table()), "exactly the files package.json names"
    with zipfile.ZipFile(wheel) as zf:
        chart = zf.read("opsynth/service/web/vendor/chart.umd.min.js")
        assert chart == (WEB / "node_modules/chart.js/dist/chart.umd.min.js").read_bytes()
        assert b"MIT" in zf.read("opsynth/service/web/vendor/chart.js-LICENSE.md")
        assert b"Apache" in zf.read("opsynth/service/web/vendor/swagger-ui-dist-LICENSE")

    def holds(folder: Path, package: str, pattern: str) -> None:
        expected = {f"{package}/{p.relative_to(folder).as_posix()}" for p in folder.glob(pattern)}
        assert expected, (folder, pattern)
        assert expected <= set(names), expected - set(names)

    holds(ROOT / "planner", "opsynth/planner", "encodings/*.lp")
    holds(ROOT / "knowledge", "opsynth/knowledge", "bases/*/*.yaml")
    holds(ROOT / "knowledge", "opsynth/knowledge", "bases/*/docs/*.md")
    holds(ROOT / "knowledge", "opsynth/knowledge", "schema/*.json")
    holds(ROOT / "agent", "opsynth/agent", "hyperparams/*.yml")
    holds(ROOT / "simulator", "opsynth/simulator", "data/vam_plant/*.json")
    holds(ROOT / "service", "opsynth/service", "web/static/*")
    assert "opsynth/service/web/static/swagger-init.js" in names

    metadata = zipfile.ZipFile(wheel).read(f"{dist_info}/METADATA").decode()
    assert "Requires-Dist: torch<3,>=2.3" in metadata


def get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


@pytest.fixture
def installed(wheel, tmp_path) -> Path:
    """A fresh venv holding the wheel; its dependencies come from this venv's site-packages
    through a .pth line (which adds the folder only: its editable finder is not run)."""
    env = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env)
    python = env / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    (site / "dev-dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    install = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert install.returncode == 0, install.stdout[-3000:] + install.stderr[-3000:]
    return env


@pytest.mark.slow
def test_installed_wheel_serves_the_client_the_chart_and_offline_docs(
    installed, tmp_path, free_port
):
    python = installed / "bin" / "python"
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "OPSYNTH_"))}
    env |= {"OPSYNTH_DATA_DIR": str(tmp_path / "data"), "OPSYNTH_WORKERS": "1"}
    where = subprocess.run(
        [str(python), "-c", "import opsynth.service.web as w; print(w.__file__)"],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    package_web = Path(where).parent
    assert package_web.is_relative_to(installed), "opsynth must come from the wheel"
    assert not (package_web / "node_modules").exists()
    assert (package_web / "vendor" / "swagger-ui-bundle.js").is_file()

    port = free_port
    base = f"http://127.0.0.1:{port}"
    log = (tmp_path / "serve.log").open("w")
    server = subprocess.Popen(
        [str(installed / "bin" / "opsynth"), "serve", "--port", str(port)],
        cwd=cwd,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 90
        while True:
            assert server.poll() is None, (tmp_path / "serve.log").read_text()[-3000:]
            try:
                if get(f"{base}/health")[0] == 200:
                    break
            except OSError:
                pass
            assert time.monotonic() < deadline, (tmp_path / "serve.log").read_text()[-3000:]
            time.sleep(0.2)

        status, index = get(f"{base}/")
        assert status == 200 and b"/vendor/chart.umd.min.js" in index
        status, chart = get(f"{base}/vendor/chart.umd.min.js")
        assert status == 200
        assert chart == (package_web / "vendor" / "chart.umd.min.js").read_bytes()
        status, docs = get(f"{base}/docs")
        assert status == 200
        assets = ASSET.findall(docs.decode())
        assert "/vendor/swagger-ui-bundle.js" in assets and "/vendor/swagger-ui.css" in assets
        for asset in assets:
            status, body = get(base + asset)
            assert status == 200 and body, asset
        status, spec = get(f"{base}/openapi.json")
        assert status == 200 and json.loads(spec)["info"]["title"] == "opsynth"
    finally:
        server.terminate()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        log.close()
