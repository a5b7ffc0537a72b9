"""V130 at its limits: it boils dry without leaving the physical domain, it cannot hold more
than full (the excess is carried over into the gas), and the level trips act."""

import numpy as np
import pytest

from opsynth.simulator import FeedSectionModel, Malfunction, MalfunctionKind, Plant, simulate
from opsynth.simulator.feed_section import S
from opsynth.simulator.malfunctions import DisturbanceSet


def _stuck_lcv130(position: float) -> list[Malfunction]:
    return [Malfunction(MalfunctionKind.VALVE_STUCK, position, 5.0, element="LCV130")]


def test_evaporation_and_steam_duty_vanish_with_the_holdup():
    m = FeedSectionModel()
    x = m.normal_state(3)
    x[:, S.ML] = [0.0, 0.5 * m.holdup_dry, m.holdup_dry]
    u = m.normal_inputs(3)
    hooks = m.hooks(DisturbanceSet.broadcast([], 3), 0.0)
    r = m.rates(x[:, S.P], x[:, S.ML], x[:, S.TL], x[:, S.NC], x[:, S.UP], x[:, S.UL], u, hooks)
    full = m.rates(*(x[2:, c] for c in (S.P, S.ML, S.TL, S.NC, S.UP, S.UL)), u, hooks).evap
    assert r.evap[0] == 0.0 and r.evap[1] == pytest.approx(0.5 * full[0])
    duty = m.process_values(x, u, DisturbanceSet.broadcast([], 3), 0.0)["steam_duty"]
    assert duty[0] == 0.0 and duty[1] == pytest.approx(0.5 * duty[2])
    assert np.isfinite(r.dtl).all()


def test_stuck_closed_lcv130_boils_v130_dry_and_stays_physical():
    """Before the fix this crashed at 20.75 min with a negative holdup."""
    r = simulate("lcv130_stuck", {"position": 0.0}, minutes=120)
    level = np.array(r.signals["LC130.PV"])
    # evaporation shrinks with the holdup, so the level decays to 0 without passing it
    assert level.min() >= 0.0 and level[-1] < 0.01
    assert r.signals["V130.VAPOUR"][-1] == pytest.approx(0.0, abs=0.01)
    assert r.signals["V130.STEAM"][-1] == 0.0
    # with the steam shut the last liquid cools towards the gas (80 degC) and below, by
    # evaporation; it stays well inside the property table (20-220 degC)
    temps = np.array(r.signals["TI130.PV"])
    assert np.isfinite(temps).all() and temps.min() > 60.0 and temps.max() < 130.0
    assert r.tripped  # the low-level trip fired on the way down


def test_low_level_trip_shuts_the_steam():
    plant = Plant(1, _stuck_lcv130(0.0))
    plant.advance(60.0)
    (trip,) = plant.trips()
    assert (trip.tag, trip.limit, trip.value) == ("LC130.PV", "trip_lo", 10.0)
    assert "steam" in (trip.action or "")
    assert not plant.inputs.xv_steam[0]
    assert plant.read(["V130.STEAM"])["V130.STEAM"][0] == 0.0


def test_stuck_open_lcv130_trips_the_feed_at_high_level():
    """Before the fix the level read 495 % after 120 min."""
    plant = Plant(1, _stuck_lcv130(1.0))
    levels = []
    for _ in range(120 * 4):
        plant.advance(0.25)
        levels.append(plant.read(["V130.L"])["V130.L"][0])
    assert max(levels) <= 91.0  # the interlock acts within one scan of 90 %
    trips = {t.limit: t for t in plant.trips()}
    high = trips["trip_hi"]
    assert (high.tag, high.value) == ("LC130.PV", 90.0) and "XV130" in (high.action or "")
    assert 5.0 < high.since_min < 20.0
    assert plant.read(["FI130.PV"])["FI130.PV"][0] == pytest.approx(0.0, abs=1e-9)
    # with the feed shut V130 then boils down, through the low-level trip, without crashing
    assert trips["trip_lo"].since_min > high.since_min
    assert min(levels) >= 0.0


def test_a_full_v130_carries_the_excess_over_and_never_reads_above_100():
    """With the interlock bypassed (its trip reset before every scan) the stuck-open valve
    fills V130: the level saturates at 100 % and the excess leaves as carry-over."""
    plant = Plant(1, _stuck_lcv130(1.0))
    x0 = plant.x.copy()
    levels = []
    for _ in range(120 * 4):
        plant.clear_trips()
        plant.advance(0.25)
        levels.append(plant.read(["V130.L"])["V130.L"][0])
    assert max(levels) <= 100.0 and levels[-1] > 99.9
    plant.clear_trips()  # read with the feed valve open, as during the scans
    readings = plant.read()
    assert readings["LC130.PV"][0] <= 100.0
    carried = readings["V130.CARRYOVER"][0]
    assert carried > 0.0
    # all the feed that does not evaporate is carried over, so the holdup is steady
    evaporated = readings["V130.VAPOUR"][0] - carried
    assert readings["FI130.PV"][0] == pytest.approx(evaporated + carried, rel=1e-3)
    x = plant.x[0]
    assert x[S.ML] - x0[0, S.ML] == pytest.approx(
        x[S.N_LIQ] - x[S.N_EVAP] - x[S.N_CARRY], abs=1e-6 * x[S.N_LIQ]
    )
