"""opsynth: operation procedures for chemical-plant malfunctions, with cited explanations.

The packages live in the repository's top-level folders and are installed under this
namespace: :mod:`opsynth.simulator`, :mod:`opsynth.knowledge`, :mod:`opsynth.planner`,
:mod:`opsynth.agent`, :mod:`opsynth.service` and :mod:`opsynth.benchmarks`.

Importing it registers the gymnasium env ids (``opsynth/Mal03Step-v0``, ...) with string entry
points, so ``gymnasium.make("opsynth:opsynth/Mal03Step-v0")`` works; that imports gymnasium
and the simulator, never torch or stable-baselines3. The registration waits for gymnasium:
it runs now if gymnasium is imported already, else as soon as something imports it, so a
process that never uses gymnasium (the CLI's quick commands) does not pay for it.
"""

import sys
from importlib import metadata
from importlib.abc import Loader, MetaPathFinder
from importlib.machinery import ModuleSpec
from importlib.util import find_spec
from types import ModuleType

try:
    __version__ = metadata.version("opsynth")
except metadata.PackageNotFoundError:  # pragma: no cover - running from an uninstalled tree
    __version__ = "0+unknown"


def _register_envs() -> None:
    if "opsynth.agent" in sys.modules:  # importing opsynth.agent registers them itself
        return
    from opsynth.agent.registration import register_envs

    register_envs()


class _RegisterWithGymnasium(MetaPathFinder, Loader):
    """Finds ``gymnasium`` through the other finders and registers the env ids right after
    it has loaded; it removes itself at first use."""

    def find_spec(
        self, fullname: str, path: object = None, target: ModuleType | None = None
    ) -> ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        self._loader = spec.loader
        spec.loader = self
        return spec

    def create_module(self, spec: ModuleSpec) -> ModuleType | None:
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._loader.exec_module(module)
        module.__loader__ = self._loader  # gymnasium is then as if imported the plain way
        if module.__spec__ is not None:
            module.__spec__.loader = self._loader
        _register_envs()


if "gymnasium" in sys.modules:
    _register_envs()
else:
    sys.meta_path.insert(0, _RegisterWithGymnasium())
