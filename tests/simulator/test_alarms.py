"""Alarms of the signal table are judged every scan and reported: which tag, which limit,
since when; they clear when the reading is back inside."""

import numpy as np
import pytest

from opsynth.simulator import Malfunction, MalfunctionKind, Plant
from opsynth.simulator.signals import ALARM_LIMITS, SIGNALS_BY_TAG


def test_the_alarm_limits_are_the_signal_tables():
    table = {
        (s.tag, side): v
        for s in SIGNALS_BY_TAG.values()
        for side, v in (("lo", s.alarm_lo), ("hi", s.alarm_hi))
        if v is not None
    }
    assert {(a.tag, a.side.value): a.limit for a in ALARM_LIMITS} == table


def test_a_normal_plant_has_no_alarm():
    plant = Plant()
    plant.advance(30.0)
    assert plant.alarms() == ()


def test_mal03_raises_the_pc130_high_alarm_at_the_scan_the_reading_passes_it():
    mal03 = [Malfunction(MalfunctionKind.SUPPLY_PRESSURE, 1.2)]
    plant = Plant(2, [mal03, []])
    first = None
    for k in range(1, 30 * 4 + 1):
        plant.advance(0.25)
        if first is None and plant.read(["PC130.PV"])["PC130.PV"][0] > 0.834:
            first = 0.25 * k
    assert first is not None
    (alarm,) = plant.alarms()
    assert (alarm.plant, alarm.tag, alarm.limit, alarm.value) == (0, "PC130.PV", "alarm_hi", 0.834)
    assert alarm.since_min == first
    assert alarm.action is None
    # the operator lowers the set value; once the reading is back under 0.834 the alarm clears
    plant.set("PC130.SV", 0.76, plants=[0])
    for _ in range(30):
        plant.advance(1.0)
    assert plant.read(["PC130.PV"])["PC130.PV"][0] < 0.834
    assert plant.alarms() == ()


def test_alarms_judge_the_reading_a_faulty_transmitter_shows():
    """A +30 % FI101 bias is an alarm on the faceplate, though the flow itself is normal."""
    plant = Plant(1, [Malfunction(MalfunctionKind.SENSOR_BIAS, 0.9, 1.0, element="FI101.PV")])
    plant.advance(2.0)
    (alarm,) = plant.alarms()
    assert (alarm.tag, alarm.limit, alarm.since_min) == ("FI101.PV", "alarm_hi", 1.0)
    assert plant.trips() == ()


def test_alarms_travel_with_snapshot_and_restore():
    plant = Plant(1, [Malfunction(MalfunctionKind.SENSOR_BIAS, 0.9, element="FI101.PV")])
    plant.advance(3.0)
    snap = plant.snapshot()
    fresh = Plant()
    fresh.restore(snap)
    assert fresh.alarms() == plant.alarms()
    later = Plant()
    later.advance(10.0)
    later.restore(snap, rows=[0])  # into a plant at another clock: the times shift
    (alarm,) = later.alarms()
    assert alarm.since_min == pytest.approx(plant.alarms()[0].since_min + 7.0)
    assert np.isnan(Plant().alarm_since).all()
