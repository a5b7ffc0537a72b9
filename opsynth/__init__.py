"""opsynth: operation procedures for chemical-plant malfunctions, with cited explanations.

The packages live in the repository's top-level folders and are installed under this
namespace: :mod:`opsynth.simulator`, :mod:`opsynth.knowledge`, :mod:`opsynth.planner`,
:mod:`opsynth.agent`, :mod:`opsynth.service` and :mod:`opsynth.benchmarks`.

Importing it registers the gymnasium env ids (``opsynth/Mal03Step-v0``, ...) with string entry
points, so ``gymnasium.make("opsynth:opsynth/Mal03Step-v0")`` works; that imports gymnasium
and the simulator, never torch or stable-baselines3.
"""

from importlib import metadata

try:
    __version__ = metadata.version("opsynth")
except metadata.PackageNotFoundError:  # pragma: no cover - running from an uninstalled tree
    __version__ = "0+unknown"

from opsynth.agent.registration import register_envs

register_envs()
