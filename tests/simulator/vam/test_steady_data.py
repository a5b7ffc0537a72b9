"""W3's steady state as data: complete, traceable, in layout order, and self-consistent."""

from __future__ import annotations

import json
import re
from importlib.resources import files

import numpy as np
import pytest

from opsynth.simulator.vam import layout, steady

DATA = json.loads(
    files("opsynth.simulator")
    .joinpath("data", "vam_plant", "steady_state.json")
    .read_text(encoding="utf-8")
)
REF = json.loads(
    files("opsynth.simulator")
    .joinpath("data", "vam_plant", "reference.json")
    .read_text(encoding="utf-8")
)


def test_counts_names_and_sources():
    assert len(DATA["manipulated_variables"]) == 26
    assert len(DATA["states"]) == 246
    assert len(DATA["measurements"]) == 43
    for i, e in enumerate(DATA["states"]):
        assert e["index"] == i and e["name"] == layout.STATE_NAMES[i]
        assert e["w3_name"] == layout.W3_STATE_NAMES[i]
        assert e["source"]["document"] == "W3"
        assert re.fullmatch(rf"ccode/steadystate\.c, states\[{i}\]", e["source"]["where"])
    for e in DATA["manipulated_variables"] + DATA["measurements"]:
        assert e["source"]["document"] == "W3" and "steadystate.c" in e["source"]["where"]


def test_mvs_are_appendix_1_and_reference_json_w3_values():
    for e, r in zip(DATA["manipulated_variables"], REF["manipulated_variables"], strict=True):
        assert e["tag"] == r["tag"]
        assert e["value"] == r["w3_value"]
        assert e["value"] == pytest.approx(r["value"], rel=1e-3, abs=1e-6)  # App. 1 rounding


def test_measurements_are_appendix_3():
    for e, r in zip(DATA["measurements"], REF["measurements"], strict=True):
        assert e["tag"] == r["tag"]
        assert e["value"] == pytest.approx(r["value"], rel=5e-3, abs=1e-5)


def test_layout_tags_follow_reference_json():
    assert layout.MV_TAGS[0] == "FV102" and layout.MV_TAGS[25] == "LCV130"
    assert layout.MEASUREMENT_TAGS[0] == "PC131.PV"
    assert layout.MEASUREMENT_INDEX["TC205.PV"] == 21
    assert [m["tag"] for m in REF["measurements"]] == list(layout.MEASUREMENT_TAGS)


def test_layout_slices_partition_the_246_states():
    covered = np.zeros(layout.N_STATES, dtype=int)
    for sl in layout.UNITS.values():
        covered[sl] += 1
    assert (covered == 1).all()
    sizes = {k: v.stop - v.start for k, v in layout.UNITS.items()}
    assert sizes == {
        "vaporizer": 8,
        "reactor": 70,
        "separator": 16,
        "absorber": 72,
        "column": 69,
        "hac_tank": 4,
        "lags": 7,
    }


def test_steady_values_are_physical_and_match_their_measurements():
    s = steady.STATES
    m = steady.MEASUREMENTS
    i = layout.STATE_INDEX
    assert s[i["vaporizer.level"]] == pytest.approx(m[1])
    assert s[i["vaporizer.T"]] == pytest.approx(m[2])
    assert s[layout.T_VAP_HEATER_OUT] == pytest.approx(m[3])
    assert s[i["reactor.T[9]"]] == pytest.approx(m[4])
    assert s[layout.T_FEHE_COLD_OUT] == pytest.approx(m[6])
    assert s[layout.T_FEHE_HOT_OUT] == pytest.approx(m[7])
    assert s[layout.T_DECANTER] == pytest.approx(m[19])
    assert s[i["column.bottom.x_VAc"]] == pytest.approx(m[26])
    assert s[i["column.organic.x_VAc"]] == pytest.approx(m[23])
    # the six explicit mole fractions of each 7-component holdup leave a positive C2H6
    for sl in (slice(0, 6), slice(78, 84), slice(86, 92), slice(158, 164)):
        assert 0 < s[sl].sum() < 1
    assert steady.states(3).shape == (3, 246)
    assert steady.mvs(2)[1, 25] == 2.1924
    with pytest.raises(ValueError):
        steady.STATES[0] = 1.0  # read-only


def test_w3s_own_derivatives_and_measurements_at_its_steady_state():
    assert steady.W3_DERIVATIVES.shape == (246,) and steady.W3_MEASUREMENTS.shape == (43,)
    assert np.isfinite(steady.W3_DERIVATIVES).all()
    # not exactly steady, but close: the largest residual is the gas-loop T_V, -0.018 degC/min
    assert np.abs(steady.W3_DERIVATIVES).max() < 0.02
    # the code's measurements and the file's commented block differ by at most 2.9e-3 (the
    # water in the recycle gas), within App. 3's 0.5 %
    rel = np.abs(steady.W3_MEASUREMENTS / steady.MEASUREMENTS - 1)
    assert 1e-3 < rel.max() < 3e-3
    np.testing.assert_array_equal(steady.W3_MEASUREMENTS[[1, 2]], steady.STATES[[6, 7]])
    for key in ("w3_derivatives", "w3_computed_measurements"):
        assert DATA[key]["source"]["document"] == "ours"
        assert "ccode" in DATA[key]["source"]["where"]
