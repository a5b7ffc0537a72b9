"""The closed-loop drift check (``opsynth.simulator.vam.drift``) on a short horizon: the 24-h
run is ``opsynth plant check vam-plant --hours 24`` (tens of CPU seconds, not in the suite)."""

import pytest

from opsynth.simulator.vam import drift
from opsynth.simulator.vam.control import KIND_FIXED, default_loop_table


@pytest.fixture(scope="module")
def two_hours() -> drift.DriftReport:
    return drift.drift_check(2.0)


def test_two_hours_closed_loop_keep_every_controller_in_its_band(two_hours):
    """120 simulated minutes from W3's steady state, sampled every 10 min: every loop's PV in
    its band of its set value (PI 0.2 % of span, P-only and analyser loops 1 %), every level
    inside 10-90 %, no alarm, no trip; the gas-loop pressure stays where it started."""
    r = two_hours
    assert r.passed, [(x.controller, x.max_error_pct) for x in r.loops if not x.passed]
    table = default_loop_table()
    assert len(r.loops) == sum(1 for k in table.kind if k != KIND_FIXED)
    kinds = {x.controller: x.kind for x in r.loops}
    assert kinds["AC200"] == "PI sampled" and kinds["AC191"] == "P" and kinds["TC140"] == "PI"
    assert r.samples == 13 and r.alarms == () and r.trips == ()
    assert 10.0 < r.level_min_pct <= r.level_max_pct < 90.0
    pi = [x.max_error_pct for x in r.loops if x.kind == "PI"]
    assert max(pi) < drift.PI_BAND_PCT
    pc130 = next(m for m in r.measurements if m.tag == "PC130.PV")
    assert abs(pc130.end - pc130.start) < 0.002  # MPaG
    assert r.worst_measurement_drift_pct == max(m.max_drift_pct for m in r.measurements)


def test_a_loop_outside_its_band_fails_the_check(monkeypatch):
    monkeypatch.setattr(drift, "PI_BAND_PCT", 1e-9)
    r = drift.drift_check(10.0 / 60.0)
    assert not r.passed and r.samples == 2
    assert any(not x.passed and x.kind == "PI" for x in r.loops)
    with pytest.raises(ValueError, match="hours"):
        drift.drift_check(0.0)
