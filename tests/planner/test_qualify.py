"""Qualification of numeric readings into up / down / normal."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from opsynth.knowledge import Direction
from opsynth.planner import (
    InvalidRequestError,
    frozen_tags,
    make_request,
    plan,
    qualify_reading,
    qualify_readings,
)

# The MAL03 picture two minutes after a 1.2 step of the supply pressure (research note §5.4).
MAL03_AT_2_MIN = {
    "PC130.PV": 0.799,
    "PC130.SV": 0.784,
    "PC130.MV": 47.0,
    "FI101.PV": 75.0,
    "LC130.PV": 70.1,
    "LC130.SV": 70.0,
    "LC130.MV": 49.8,
    "FI130.PV": 130.0,
    "TI130.PV": 119.1,
    "HV130.MV": 50.0,
    "V130.P": 0.799,
}


def test_mal03_snapshot_is_qualified_and_planned(vam) -> None:
    obs = qualify_readings(MAL03_AT_2_MIN, vam)
    assert "V130.P" not in obs  # hidden tags are not observable
    deviating = {t: d for t, d in obs.items() if d is not Direction.NORMAL}
    assert deviating == {
        "PC130.PV": Direction.UP,
        "FI101.PV": Direction.UP,
        "PC130.MV": Direction.DOWN,
    }
    result = plan(make_request(vam, obs, ["PC130.PV"]))
    assert result.diagnosis[0].malfunctions == ("mal03",)
    assert result.elements == ("PC130.SV",)
    cited = {
        (c.document, c.section)
        for e in result.diagnosis[0].causes[0].explains
        for s in e.rules
        for c in s.citations
    }
    assert ("seed", "table-1") in cited and ("manual", "fresh-ethylene-feed") in cited


def test_mal03_live_from_the_simulator(vam) -> None:
    prepare = pytest.importorskip("opsynth.simulator.run").prepare
    plant, _values, _history = prepare("mal03", {"magnitude": 1.2, "start_min": 2.0})
    readings = {tag: float(values[0]) for tag, values in plant.read().items()}
    obs = qualify_readings(readings, vam)
    assert obs["FI101.PV"] is Direction.UP and obs["PC130.PV"] is Direction.UP
    result = plan(make_request(vam, obs, ["PC130.PV"]))
    assert result.diagnosis[0].causes[0].malfunction == "mal03"
    assert result.diagnosis[0].causes[0].direction is Direction.UP
    assert result.elements == ("PC130.SV",)
    assert result.manipulations[0].direction is Direction.DOWN


def test_tolerance_overrides_bands(vam) -> None:
    obs = qualify_readings({"PC130.PV": 0.799}, vam, tolerance=0.02)  # 2 % of 1.5 MPa span
    assert obs == {"PC130.PV": Direction.NORMAL}


def test_bad_readings_are_rejected(vam) -> None:
    with pytest.raises(InvalidRequestError, match=r"PC130\.PV"):
        qualify_readings({"PC130.PV": math.nan}, vam)
    with pytest.raises(InvalidRequestError, match="tolerance"):
        qualify_readings({"PC130.PV": 0.8}, vam, tolerance=0)


def test_unknown_readings_are_ignored(vam) -> None:
    assert qualify_readings({"XX.PV": 1.0}, vam) == {}


@given(
    normal=st.floats(-1e3, 1e3),
    band=st.floats(1e-3, 1e2),
    offset=st.floats(-1e3, 1e3),
)
def test_qualify_is_symmetric_and_banded(normal: float, band: float, offset: float) -> None:
    up = qualify_reading(normal + offset, normal, band)
    down = qualify_reading(normal - offset, normal, band)
    assert up.sign == -down.sign or (abs(offset) - band) ** 2 < 1e-12
    if abs(offset) <= band * 0.999:
        assert up is Direction.NORMAL


def _history(minutes: int, flat: set[str]) -> list[dict[str, float]]:
    """MAL03_AT_2_MIN repeated once a minute, every measurement wandering a little except
    ``flat``."""
    return [
        {t: v if t in flat else v * (1 + 1e-6 * k) for t, v in MAL03_AT_2_MIN.items()}
        for k in range(minutes + 1)
    ]


def test_a_flat_measurement_among_moving_ones_is_frozen(vam) -> None:
    assert frozen_tags(_history(10, {"LC130.PV"}), vam) == ("LC130.PV",)
    # set values and outputs stay flat whenever nobody moves them: never frozen
    assert frozen_tags(_history(10, {"LC130.SV", "HV130.MV"}), vam) == ()
    # too short a trend, or a tag known not to move in normal operation: nothing
    assert frozen_tags(_history(9, {"LC130.PV"}), vam) == ()
    assert frozen_tags(_history(10, {"LC130.PV"}), vam, live={"PC130.PV"}) == ()


def test_a_still_plant_or_a_saturated_reading_is_not_frozen(vam) -> None:
    # everything flat: a perfectly steady plant says nothing about any one reading
    assert frozen_tags(_history(10, set(MAL03_AT_2_MIN)), vam) == ()
    # a reading pinned at the end of its span is saturated, not frozen
    history = _history(10, {"FI101.PV"})
    span_hi = vam.tags_by_name["FI101.PV"].span[1]
    for row in history:
        row["FI101.PV"] = span_hi
    assert frozen_tags(history, vam) == ()
