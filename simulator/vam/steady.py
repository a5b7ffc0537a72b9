"""W3's steady state (``ccode/steadystate.c``) as arrays: 26 MVs, 246 states, 43 measurements,
and W3's own derivatives and measurements at that point (its C code run there).

Loaded once from ``simulator/data/vam_plant/steady_state.json`` (each entry carries its W3
source and our layout name). Use :func:`states` / :func:`mvs` for batched copies.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.vam import layout

FloatArray = NDArray[np.float64]


def _load() -> dict[str, Any]:
    path = resources.files("opsynth.simulator") / "data" / "vam_plant" / "steady_state.json"
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


_DATA = _load()
if [e["name"] for e in _DATA["states"]] != list(layout.STATE_NAMES):
    raise RuntimeError("steady_state.json: state names differ from opsynth.simulator.vam.layout")
if [e["name"] for e in _DATA["manipulated_variables"]] != list(layout.MV_NAMES):
    raise RuntimeError("steady_state.json: MV names differ from opsynth.simulator.vam.layout")

STATES: FloatArray = np.array([e["value"] for e in _DATA["states"]], dtype=np.float64)
"""(246,) W3 steady states (read-only)."""
MVS: FloatArray = np.array([e["value"] for e in _DATA["manipulated_variables"]], dtype=np.float64)
"""(26,) W3 steady MVs (read-only)."""
MEASUREMENTS: FloatArray = np.array([e["value"] for e in _DATA["measurements"]], dtype=np.float64)
"""(43,) W3's measurements at that point (read-only), W2 Appendix 3 order."""
W3_DERIVATIVES: FloatArray = np.array(_DATA["w3_derivatives"]["values"], dtype=np.float64)
"""(246,) d/dt of W3's own C model at this point, per minute: its residuals (read-only)."""
W3_MEASUREMENTS: FloatArray = np.array(
    _DATA["w3_computed_measurements"]["values"], dtype=np.float64
)
"""(43,) the measurements W3's own C model computes at these states (read-only); they differ
from :data:`MEASUREMENTS` (the file's commented block) by up to 2.9e-3 relative."""
for _a in (STATES, MVS, MEASUREMENTS, W3_DERIVATIVES, W3_MEASUREMENTS):
    _a.setflags(write=False)


def states(n: int = 1) -> FloatArray:
    """A writable (n, 246) batch of the steady state."""
    return np.tile(STATES, (n, 1))


def mvs(n: int = 1) -> FloatArray:
    """A writable (n, 26) batch of the steady MVs."""
    return np.tile(MVS, (n, 1))


def unit_states(unit: str, n: int = 1) -> FloatArray:
    """(n, k) steady states of one unit, e.g. ``unit_states("vaporizer")`` (layout.UNITS)."""
    return states(n)[:, layout.UNITS[unit]]
