"""The whole plant left alone for hours: does every controller hold its CV in its band?

:func:`drift_check` runs ``vam-plant`` (:class:`~opsynth.simulator.vam.plant.VamPlant`, one
plant, no malfunction, every loop in AUTO at W3's steady state) closed loop for ``hours`` and
samples its readings every ``sample_min`` minutes. It passes when, at every sample:

- every controller's PV is within its band of its set value: ``PI_BAND_PCT`` (0.2 %) of the CV
  span for a continuous PI loop; ``P_BAND_PCT`` (1 %) for a P-only loop, which keeps an offset
  (W2 App. 3: CO2 0.7304 % against SP 0.764 %), and for a sampled analyser loop (10-min
  sample and dead time, so it corrects slowly) [ours: the bands of the 2-h test the plant
  had]; the fixed loops (a flow held at its MV) have no PV to hold;
- every level stays inside ``LEVEL_RANGE_PCT`` (10-90 %, W2's level constraints);
- no alarm is active at any sample and no trip has fired; the integration raises no error.

Every measurement of the signal table is reported too: its largest move from its value at
t = 0 and its move over the last ``SETTLING_MIN`` minutes, in % of its span; those that moved
more than ``DRIFT_PCT`` (0.5 %, the tolerance of ``opsynth plant check``) are listed in
``drifting``. They are not part of ``passed``: an uncontrolled composition may settle to the
model's own steady state (which is within 0.5 % of W2's, not equal to it) without any
controller leaving its band.

``opsynth plant check vam-plant --hours H --json`` prints the report (24 h: ~1,440 steps,
tens of CPU seconds at n = 1, so the suite runs the same function over 2 h).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from opsynth.simulator.signals import SignalKind
from opsynth.simulator.vam.control import KIND_FIXED, KIND_P, default_loop_table
from opsynth.simulator.vam.plant import PLANT_ID, VamPlant
from opsynth.simulator.vam.signals import SIGNALS_BY_TAG, VAM_SIGNALS

PI_BAND_PCT = 0.2
"""|PV - SV| allowed for a PI loop, % of its CV span."""
P_BAND_PCT = 1.0
"""|PV - SV| allowed for a P-only loop (it keeps an offset), % of its CV span."""
DRIFT_PCT = 0.5
"""A measurement's largest allowed move from its t = 0 value, % of its span."""
LEVEL_RANGE_PCT = (10.0, 90.0)
"""Levels stay inside this, % (W2's level constraints)."""
SETTLING_MIN = 120.0
"""The window at the end of the run over which each measurement's remaining move is given."""
LEVEL_TAGS = ("LC130.PV", "LC160.PV", "LC180.PV", "LC200.PV", "LC211.PV", "LC212.PV", "LC220.PV")


@dataclass(frozen=True)
class LoopDrift:
    """One controller over the run."""

    controller: str
    pv_tag: str
    kind: str
    """'PI', 'P' or 'PI sampled' (an analyser loop)."""
    band_pct: float
    max_error_pct: float
    """Largest |PV - SV| over the samples, % of the CV span."""
    at_min: float
    """When it was largest."""
    passed: bool


@dataclass(frozen=True)
class MeasurementDrift:
    """One measurement over the run."""

    tag: str
    unit: str
    start: float
    end: float
    max_drift_pct: float
    """Largest |value - start| over the samples, % of the span."""
    last_move_pct: float
    """value at the end - value ``SETTLING_MIN`` before, % of the span (signed)."""


@dataclass(frozen=True)
class DriftReport:
    """What :func:`drift_check` found (see the module docstring for the bands)."""

    plant: str
    hours: float
    sample_min: float
    samples: int
    cpu_s: float
    """CPU time of the run (``time.process_time``), s."""
    passed: bool
    loops: tuple[LoopDrift, ...]
    measurements: tuple[MeasurementDrift, ...]
    level_min_pct: float
    level_max_pct: float
    alarms: tuple[str, ...]
    """Alarms active at any sample ('TAG kind')."""
    trips: tuple[str, ...]
    worst_loop: str
    worst_loop_error_pct: float
    worst_measurement: str
    worst_measurement_drift_pct: float
    drifting: tuple[str, ...]
    """Measurements that moved more than ``DRIFT_PCT`` of their span from t = 0."""


def drift_check(hours: float = 24.0, sample_min: float = 10.0) -> DriftReport:
    """Run one undisturbed ``vam-plant`` for ``hours`` and judge it (module docstring)."""
    if not (math.isfinite(hours) and hours > 0):
        raise ValueError(f"hours must be > 0, got {hours}")
    if not (math.isfinite(sample_min) and sample_min > 0):
        raise ValueError(f"sample_min must be > 0, got {sample_min}")
    table = default_loop_table()
    sampled = table._derived["analyser"]
    loops = [i for i in range(table.n_loops) if table.kind[i] != KIND_FIXED and table.pv_tag[i]]
    measured = [s for s in VAM_SIGNALS if s.kind is SignalKind.MEASUREMENT and s.hi > s.lo]
    tags = sorted({s.tag for s in measured} | {f"{table.tag[i]}.SV" for i in loops})
    t0 = time.process_time()
    plant = VamPlant(1)
    samples = [plant.read(tags)]
    times = [0.0]
    alarms: set[str] = set()
    steps = max(1, round(hours * 60.0 / sample_min))
    for k in range(steps):
        plant.advance(min(sample_min, hours * 60.0 - k * sample_min))
        samples.append(plant.read(tags))
        times.append(plant.t)
        alarms |= {f"{a.tag} {a.limit}" for a in plant.alarms()}
    cpu = time.process_time() - t0
    series = {tag: np.array([float(s[tag][0]) for s in samples]) for tag in tags}
    at = np.array(times)

    loop_rows = []
    for i in loops:
        pv = SIGNALS_BY_TAG[str(table.pv_tag[i])]
        err = 100.0 * np.abs(series[pv.tag] - series[f"{table.tag[i]}.SV"]) / (pv.hi - pv.lo)
        loose = table.kind[i] == KIND_P or bool(sampled[i])
        band = P_BAND_PCT if loose else PI_BAND_PCT
        kind = "P" if table.kind[i] == KIND_P else "PI sampled" if sampled[i] else "PI"
        j = int(np.argmax(err))
        loop_rows.append(
            LoopDrift(
                str(table.tag[i]),
                pv.tag,
                kind,
                band,
                float(err[j]),
                float(at[j]),
                bool(err.max() <= band),
            )
        )
    meas_rows = []
    back = int(np.searchsorted(at, at[-1] - SETTLING_MIN))
    for s in measured:
        v = series[s.tag]
        span = s.hi - s.lo
        drift = 100.0 * float(np.max(np.abs(v - v[0]))) / span
        last = 100.0 * float(v[-1] - v[back]) / span
        meas_rows.append(MeasurementDrift(s.tag, s.unit, float(v[0]), float(v[-1]), drift, last))
    levels = np.concatenate([series[t] for t in LEVEL_TAGS if t in series])
    lo, hi = LEVEL_RANGE_PCT
    trips = tuple(f"{e.tag} {e.limit}" for e in plant.trips())
    worst_loop = max(loop_rows, key=lambda r: r.max_error_pct / r.band_pct)
    worst_meas = max(meas_rows, key=lambda r: r.max_drift_pct)
    passed = (
        all(r.passed for r in loop_rows)
        and lo <= float(levels.min())
        and float(levels.max()) <= hi
        and not alarms
        and not trips
    )
    return DriftReport(
        plant=PLANT_ID,
        hours=float(hours),
        sample_min=float(sample_min),
        samples=len(samples),
        cpu_s=cpu,
        passed=passed,
        loops=tuple(loop_rows),
        measurements=tuple(meas_rows),
        level_min_pct=float(levels.min()),
        level_max_pct=float(levels.max()),
        alarms=tuple(sorted(alarms)),
        trips=trips,
        worst_loop=worst_loop.controller,
        worst_loop_error_pct=worst_loop.max_error_pct,
        worst_measurement=worst_meas.tag,
        worst_measurement_drift_pct=worst_meas.max_drift_pct,
        drifting=tuple(r.tag for r in meas_rows if r.max_drift_pct > DRIFT_PCT),
    )
