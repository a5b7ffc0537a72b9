"""PI algorithm: proportional kick, integral action, anti-windup and bumpless MAN/AUTO."""

import numpy as np
import pytest

from opsynth.simulator import Plant
from opsynth.simulator.pid import PIParams, pi_scan

P = PIParams(kc=2.0, ti=10.0, span=100.0, bias=0.5)
ONE = np.ones(1)


def scan(sv, pv, integral, auto=True, man=0.5, dt=1.0, p=P):
    out, i = pi_scan(p, sv * ONE, pv * ONE, integral * ONE, np.array([auto]), man * ONE, dt)
    return float(out[0]), float(i[0])


def test_proportional_and_integral_action():
    out, i = scan(sv=60.0, pv=50.0, integral=0.0)
    e = 0.1
    assert i == pytest.approx(e * 1.0 / 10.0)
    assert out == pytest.approx(0.5 + 2.0 * (e + e / 10.0))


def test_pv_above_sv_closes_the_output():
    out, _ = scan(sv=50.0, pv=60.0, integral=0.0)
    assert out < 0.5


def test_saturated_output_does_not_wind_up():
    out, i = scan(sv=100.0, pv=0.0, integral=0.3)
    assert out == 1.0
    assert i == 0.3  # held, not advanced
    # error reversing while saturated integrates again
    _, i2 = scan(sv=0.0, pv=10.0, integral=0.3)
    assert i2 < 0.3


def test_manual_output_is_applied_and_integral_tracks():
    out, i = scan(sv=60.0, pv=50.0, integral=0.0, auto=False, man=0.8)
    assert out == 0.8
    assert 0.5 + 2.0 * (0.1 + i) == pytest.approx(0.8)  # back to AUTO gives 0.8 again


def test_plant_switches_man_and_auto_without_a_bump():
    plant = Plant(1)
    plant.set("PC130.SV", 0.80)
    plant.advance(3.0)
    before = plant.read()["PC130.MV"][0]
    plant.set_mode("PC130", "MAN")
    plant.advance(0.25)
    assert plant.read()["PC130.MV"][0] == pytest.approx(before)
    plant.set("PC130.MV", 55.0)
    plant.advance(2.0)
    assert plant.read()["PC130.MV"][0] == pytest.approx(55.0)
    assert plant.read()["PCV101.POS"][0] == pytest.approx(55.0, abs=0.01)
    plant.set_mode("PC130", "AUTO")
    plant.advance(0.25)
    assert plant.read()["PC130.MV"][0] == pytest.approx(55.0, abs=0.2)
