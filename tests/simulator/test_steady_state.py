"""The normal operating point is a true steady state with the values of the research note."""

import numpy as np
import pytest

from opsynth.simulator import FeedSectionModel, Plant
from opsynth.simulator.feed_section import S
from opsynth.simulator.malfunctions import DisturbanceSet
from opsynth.simulator.signals import FEED_SECTION_SIGNALS


def test_normal_readings_match_the_plant_data():
    r = {k: float(v[0]) for k, v in Plant().read().items()}
    assert r["PC130.PV"] == pytest.approx(0.784, abs=1e-9)
    assert r["LC130.PV"] == pytest.approx(70.0, abs=1e-9)
    assert r["TI130.PV"] == pytest.approx(119.1, abs=1e-9)
    assert r["FI101.PV"] / 60.0 == pytest.approx(0.835, abs=1e-9)  # kmol/min
    assert r["FEED.C2H4.P"] == pytest.approx(0.933)
    assert r["V130.STEAM"] == pytest.approx(22.2, abs=0.1)  # Mcal/min, S1/S2 ~21.7-21.9


def test_signal_table_normal_values_agree_with_the_model():
    r = {k: float(v[0]) for k, v in Plant().read().items()}
    for sig in FEED_SECTION_SIGNALS:
        assert r[sig.tag] == pytest.approx(sig.normal, rel=2e-3), sig.tag
        assert sig.lo <= sig.normal <= sig.hi, sig.tag


def test_process_derivatives_vanish_at_the_normal_point():
    m = FeedSectionModel()
    x = m.normal_state(3)
    dx = m.rhs(0.0, x, m.normal_inputs(3), DisturbanceSet.broadcast([], 3))
    totals = (S.N_F101, S.N_UPTAKE, S.N_LIQ, S.N_EVAP, S.N_CARRY, S.N_COND)
    process = [c for c in S if c not in totals]
    assert np.abs(dx[:, process]).max() < 1e-9


def test_24_hours_without_malfunction_do_not_drift():
    plant = Plant()
    start = plant.read()
    plant.advance(24 * 60.0)
    end = plant.read()
    assert abs(end["PC130.PV"][0] - start["PC130.PV"][0]) < 1e-4
    assert abs(end["LC130.PV"][0] - start["LC130.PV"][0]) < 0.1
    assert not plant.tripped.any()
