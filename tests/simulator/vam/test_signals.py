"""The whole plant's signal table (``opsynth.simulator.vam.signals``) against its sources."""

import json
from importlib import resources

import pytest

from opsynth.simulator.signals import Origin, SignalKind
from opsynth.simulator.vam import layout as lay
from opsynth.simulator.vam.control import KIND_FIXED, default_loop_table
from opsynth.simulator.vam.definition import VAM_PLANT
from opsynth.simulator.vam.signals import (
    ALARM_LIMITS,
    P_ATM_PSIA,
    SETTABLE_SIGNALS,
    SIGNALS_BY_TAG,
    TRIP_LIMITS,
    VAM_SIGNALS,
)

REF = json.loads(
    (resources.files("opsynth.simulator") / "data" / "vam_plant" / "reference.json").read_text()
)
TABLE = default_loop_table()


def test_the_43_measurements_carry_appendix_3_in_display_units():
    meas = [s for s in VAM_SIGNALS if s.read.origin is Origin.TRANSMITTER]
    assert [s.tag for s in meas] == list(lay.MEASUREMENT_TAGS)
    for s, m in zip(meas, REF["measurements"], strict=True):
        assert s.kind is SignalKind.MEASUREMENT and s.read.name == m["tag"]
        assert float(s.scaling.to_internal(s.normal, P_ATM_PSIA)) == pytest.approx(m["value"])
        assert s.lo <= s.normal <= s.hi, s.tag
    # spot checks of the conversions: 128 psia = 0.7812 MPaG, 0.83522 kmol/min = 50.11 kmol/h
    assert SIGNALS_BY_TAG["PC130.PV"].normal == pytest.approx(0.78120, abs=1e-5)
    assert SIGNALS_BY_TAG["PC130.PV"].unit == "MPaG"
    assert SIGNALS_BY_TAG["FI101.PV"].normal == pytest.approx(50.1132)
    assert SIGNALS_BY_TAG["LC130.PV"].normal == pytest.approx(70.0)
    assert SIGNALS_BY_TAG["AI140.O2"].normal == pytest.approx(7.5)
    assert SIGNALS_BY_TAG["TI130.PV"].normal == pytest.approx(119.145)


def test_every_loop_has_its_pv_sv_and_mv_and_the_mv_ranges_are_appendix_1():
    mvs = {m["index"]: m for m in REF["manipulated_variables"]}
    for col, tag in enumerate(TABLE.tag):
        pv = TABLE.pv_tag[col] or f"{tag}.PV"
        assert pv in SIGNALS_BY_TAG
        sv, mv = SIGNALS_BY_TAG[f"{tag}.SV"], SIGNALS_BY_TAG[f"{tag}.MV"]
        assert sv.kind is SignalKind.SETPOINT and mv.kind is SignalKind.OUTPUT
        assert sv.controller == mv.controller == tag
        ref = mvs[int(TABLE.mv_column[col]) + 1]
        lo, hi = (float(mv.scaling.to_internal(v, P_ATM_PSIA)) for v in (mv.set_lo, mv.set_hi))
        assert (lo, hi) == pytest.approx(tuple(ref["range"]))
        assert sv.set_lo is not None and sv.set_hi is not None
        assert sv.set_lo <= sv.normal <= sv.set_hi, tag
        if TABLE.kind[col] == KIND_FIXED:
            assert SIGNALS_BY_TAG[pv].read.name == f"mv:{int(TABLE.mv_column[col])}"
    assert [c.id for c in VAM_PLANT.controllers] == list(TABLE.tag)


def test_settable_elements_have_ranges_rate_limits_and_sources():
    assert len(SETTABLE_SIGNALS) == 52
    for s in SETTABLE_SIGNALS:
        assert s.max_step is not None and s.max_step > 0
        assert s.set_lo is not None and s.set_hi is not None and s.set_lo < s.set_hi
        assert s.setting_source and s.writes == s.tag
    # level set values inside W2's 10-90 % band, pressure and O2 set values below their trips
    assert (SIGNALS_BY_TAG["LC130.SV"].set_lo, SIGNALS_BY_TAG["LC130.SV"].set_hi) == (10.0, 90.0)
    assert SIGNALS_BY_TAG["PC130.SV"].set_hi < SIGNALS_BY_TAG["PC130.PV"].trip_hi
    assert SIGNALS_BY_TAG["AC140.SV"].set_hi < SIGNALS_BY_TAG["AI140.O2"].trip_hi


def test_the_feed_section_tags_keep_their_meaning():
    assert SIGNALS_BY_TAG["FI101.PV"].read.name == "fresh_c2h4"  # the flow through PCV101
    assert SIGNALS_BY_TAG["FI130.PV"].read.name == "mv:25"  # the flow through LCV130
    assert "PCV101" in SIGNALS_BY_TAG["PC130.MV"].description
    assert "LCV130" in SIGNALS_BY_TAG["FC130.MV"].description
    assert SIGNALS_BY_TAG["V130.P"].kind is SignalKind.HIDDEN
    assert SIGNALS_BY_TAG["V130.L"].read.name == "true:LC130.PV"


def test_limits_come_from_w2s_constraints():
    trips = {
        (t.tag, round(float(SIGNALS_BY_TAG[t.tag].scaling.to_internal(t.limit, P_ATM_PSIA)), 6))
        for t in TRIP_LIMITS
    }
    assert trips == {
        ("PC130.PV", 140.0),
        ("PC131.PV", 140.0),
        ("AI140.O2", 0.08),
        ("AI190.O2", 0.08),
        ("TI140.PEAK", 200.0),
    }
    alarms = {(a.tag, a.side.value): a.limit for a in ALARM_LIMITS}
    for lvl in ("LC130.PV", "LC160.PV", "LC180.PV", "LC200.PV", "LC211.PV", "LC212.PV"):
        assert alarms[(lvl, "lo")] == 10.0 and alarms[(lvl, "hi")] == 90.0
    assert alarms[("TC131.PV", "lo")] == 130.0 and alarms[("TC150.PV", "lo")] == 130.0
    assert alarms[("AI211.HAc", "hi")] == pytest.approx(0.06)
    assert alarms[("AI200.VAc", "hi")] == pytest.approx(0.01)
    # the base case raises no alarm
    for a in ALARM_LIMITS:
        normal = SIGNALS_BY_TAG[a.tag].normal
        assert (normal < a.limit) if a.side.value == "hi" else (normal > a.limit), a.tag
