"""Operator actions on a Plant: settable ranges, modes, readings, determinism, batches."""

import numpy as np
import pytest

from opsynth.simulator import Malfunction, MalfunctionKind, Plant, SetpointError, simulate
from opsynth.simulator.signals import FEED_SECTION_SIGNALS


def test_out_of_range_set_value_names_tag_and_range():
    with pytest.raises(SetpointError, match=r"PC130.SV = 0.95 .* 0.5..0.86 MPaG"):
        Plant().set("PC130.SV", 0.95)


def test_non_settable_tag_lists_the_settable_ones():
    with pytest.raises(SetpointError, match=r"settable tags: .*PC130\.SV"):
        Plant().set("PC130.PV", 0.8)


def test_output_needs_the_controller_in_man():
    plant = Plant()
    with pytest.raises(SetpointError, match="PC130 is in AUTO"):
        plant.set("PC130.MV", 40.0)
    plant.set_mode("PC130", "MAN")
    plant.set("PC130.MV", 40.0)
    assert plant.mode("PC130")[0] == "MAN"


def test_bad_mode_and_controller_are_rejected():
    with pytest.raises(SetpointError, match="AUTO or MAN"):
        Plant().set_mode("PC130", "CASCADE")
    with pytest.raises(SetpointError, match="valid: PC130, LC130"):
        Plant().set_mode("TC999", "MAN")


def test_readings_cover_the_signal_table():
    assert set(Plant().read()) == {s.tag for s in FEED_SECTION_SIGNALS}
    with pytest.raises(KeyError, match="unknown tags"):
        Plant().read(["XX1.PV"])


def test_advance_needs_whole_scans():
    with pytest.raises(ValueError, match="multiple of dt"):
        Plant().advance(0.1)


def test_same_inputs_same_trajectory_bit_for_bit():
    def rule(t, r):
        return {"PC130.SV": 0.784 - 0.5 * (r["PC130.PV"] - 0.784)}

    a = simulate("mal03", {"magnitude": 1.15, "ramp_min": 7}, policy=rule)
    b = simulate("mal03", {"magnitude": 1.15, "ramp_min": 7}, policy=rule)
    assert a.signals == b.signals and a.reward == b.reward


def test_each_plant_of_a_batch_behaves_as_if_alone():
    mals = [[Malfunction(MalfunctionKind.SUPPLY_PRESSURE, m)] for m in (0.9, 1.0, 1.2)]
    batch = Plant(3, mals)
    batch.set("PC130.SV", np.array([0.78, 0.79, 0.80]))
    batch.advance(15.0)
    for i, m in enumerate(mals):
        alone = Plant(1, m)
        alone.set("PC130.SV", [0.78, 0.79, 0.80][i])
        alone.advance(15.0)
        for tag, v in alone.read().items():
            assert batch.read()[tag][i] == pytest.approx(v[0], rel=1e-12, abs=1e-12), tag


def test_a_trip_is_reported_with_its_time_and_acts():
    plant = Plant(1, [Malfunction(MalfunctionKind.VALVE_STUCK, 1.0, element="PCV101")])
    peak = 0.0
    for _ in range(120):  # scan by scan
        plant.advance(0.25)
        peak = max(peak, plant.read(["V130.P"])["V130.P"][0])
    assert plant.tripped[0]
    assert 0.0 < plant.trip_time[0] < 30.0
    (trip,) = plant.trips()
    assert (trip.plant, trip.tag, trip.limit, trip.value) == (0, "V130.P", "trip_hi", 0.864)
    assert trip.since_min == plant.trip_time[0] and "XV101" in (trip.action or "")
    assert 0.864 < peak < 0.864 + 0.01  # the trip valve shut within one scan of the limit
    readings = plant.read()
    assert readings["FI101.PV"][0] == pytest.approx(0.0, abs=1e-6)  # no fresh C2H4 any more
    assert readings["V130.P"][0] < 0.864  # the reactor draws the loop down


def test_every_signal_location_and_setting_resolves_in_the_model():
    from dataclasses import fields

    from opsynth.simulator.feed_section import FeedSectionModel, Inputs, S
    from opsynth.simulator.malfunctions import DisturbanceSet
    from opsynth.simulator.signals import LOOPS, Origin

    model = FeedSectionModel()
    inputs = {f.name for f in fields(Inputs)}
    x, u, dist = model.normal_state(1), model.normal_inputs(1), DisturbanceSet(1)
    names = {
        Origin.STATE: {s.name for s in S},
        Origin.INPUT: inputs,
        Origin.TRANSMITTER: set(model.measured(x, dist, 0.0)),
        Origin.PROCESS: set(model.process_values(model.normal_state(1), u, dist, 0.0)),
    }
    for sig in FEED_SECTION_SIGNALS:
        assert sig.read.name in names[sig.read.origin], sig.tag
        if sig.settable:
            assert sig.writes in inputs, sig.tag
            assert sig.max_step is not None and 0 < sig.max_step <= sig.set_hi - sig.set_lo
            assert sig.setting_source, sig.tag
        else:
            assert sig.writes is None and sig.max_step is None, sig.tag
    for loop in LOOPS:
        assert {loop.auto, loop.manual} <= inputs and loop.output in names[Origin.STATE]


SETTABLE = [s for s in FEED_SECTION_SIGNALS if s.settable]


@pytest.mark.parametrize("sig", SETTABLE, ids=[s.tag for s in SETTABLE])
def test_every_settable_tag_reads_back_what_was_set(sig):
    plant = Plant(2)
    if sig.controller is not None and sig.kind.value == "output":
        plant.set_mode(sig.controller, "MAN")
    value = np.array([sig.set_lo, 0.5 * (sig.set_lo + sig.set_hi)])
    plant.set(sig.tag, value)
    if sig.read.origin.value == "input":  # set values and hand valves read the input itself
        np.testing.assert_allclose(plant.read([sig.tag])[sig.tag], value, rtol=0, atol=1e-12)
    plant.advance(1.0)  # outputs in MAN are read from the controller output after a scan
    np.testing.assert_allclose(plant.read([sig.tag])[sig.tag], value, rtol=0, atol=1e-9)
