"""Wheel build step: the web client's third-party files go into the package (rest: pyproject).

The service serves Chart.js and Swagger UI itself (no CDN). Their files are not in git: npm
installs them into ``service/web/node_modules`` as ``service/web/package-lock.json`` pins them.
When a wheel is built, ``build_py`` below checks that node_modules holds exactly the pinned
versions (running ``npm ci`` first if node_modules is missing) and copies only the files named in
``service/web/package.json`` (``opsynth.vendor``: served name -> path in node_modules) into
``opsynth/service/web/vendor/`` of the built package. Editable installs copy nothing: the
service then serves the same files from node_modules.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.errors import FileError

WEB = Path(__file__).resolve().parent / "service" / "web"
# where the vendor files land inside the built package
VENDOR_PACKAGE_DIR = Path("opsynth", "service", "web", "vendor")
NPM_CI = ["npm", "ci", "--ignore-scripts", "--no-audit", "--no-fund"]


class VendorError(FileError):
    """The web client's npm packages are missing or not the versions package-lock.json pins."""


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise VendorError(f"cannot read {path}: {exc}") from exc


def vendor_files(web: Path = WEB) -> dict[str, str]:
    """Served name -> path inside node_modules, from package.json's ``opsynth.vendor``."""
    files = _read_json(web / "package.json").get("opsynth", {}).get("vendor")
    if not isinstance(files, dict) or not files:
        raise VendorError(f"{web / 'package.json'}: no opsynth.vendor table of files to ship")
    for name, rel in files.items():
        if "/" in name or not isinstance(rel, str) or ".." in Path(rel).parts:
            raise VendorError(f"{web / 'package.json'}: bad opsynth.vendor entry {name!r}: {rel!r}")
    return files


def npm_package(rel: str) -> str:
    """The npm package a node_modules path belongs to (``@scope/name`` or ``name``)."""
    parts = rel.split("/")
    return "/".join(parts[:2]) if parts[0].startswith("@") else parts[0]


def check_node_modules(web: Path, files: dict[str, str]) -> None:
    """Raise VendorError unless node_modules holds each needed package at its locked version."""
    locked = _read_json(web / "package-lock.json").get("packages", {})
    fix = f"run `npm ci --prefix {web}` and build again"
    for package in sorted({npm_package(rel) for rel in files.values()}):
        pinned = locked.get(f"node_modules/{package}", {}).get("version")
        if pinned is None:
            raise VendorError(f"{web / 'package-lock.json'} does not pin {package}")
        manifest = web / "node_modules" / package / "package.json"
        if not manifest.is_file():
            raise VendorError(f"{package} {pinned} is not in {web / 'node_modules'}: {fix}")
        installed = _read_json(manifest).get("version")
        if installed != pinned:
            raise VendorError(
                f"{web / 'node_modules'} holds {package} {installed} but package-lock.json "
                f"pins {pinned}: {fix}"
            )
    for name, rel in files.items():
        if not (web / "node_modules" / rel).is_file():
            raise VendorError(f"vendor file {name}: {rel} is missing from node_modules: {fix}")


def ensure_node_modules(web: Path = WEB) -> dict[str, str]:
    """Check (after ``npm ci`` if node_modules is missing) and return the vendor table."""
    files = vendor_files(web)
    if not (web / "node_modules").is_dir():
        if shutil.which("npm") is None:
            raise VendorError(
                f"{web / 'node_modules'} is missing and npm is not on PATH: install Node.js "
                f"(npm) and run `npm ci --prefix {web}`, or build on a machine that has it"
            )
        done = subprocess.run(
            [*NPM_CI, "--prefix", str(web)], capture_output=True, text=True, check=False
        )
        if done.returncode != 0:
            raise VendorError(f"`npm ci --prefix {web}` failed:\n{done.stderr.strip()}")
    check_node_modules(web, files)
    return files


class BuildPyWithVendor(build_py):
    """build_py that starts from an empty package folder and adds the vendor files."""

    def run(self) -> None:
        if self.editable_mode:
            super().run()
            return
        # a build/ left from an earlier build must not leak old files into this wheel
        shutil.rmtree(Path(self.build_lib, "opsynth"), ignore_errors=True)
        files = ensure_node_modules()
        super().run()
        target = Path(self.build_lib) / VENDOR_PACKAGE_DIR
        target.mkdir(parents=True, exist_ok=True)
        for name, rel in sorted(files.items()):
            self.copy_file(str(WEB / "node_modules" / rel), str(target / name))

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        outputs = list(super().get_outputs(include_bytecode))
        if not self.editable_mode:
            target = Path(self.build_lib) / VENDOR_PACKAGE_DIR
            outputs += [str(target / name) for name in vendor_files()]
        return outputs


if __name__ == "__main__":
    setup(cmdclass={"build_py": BuildPyWithVendor})
