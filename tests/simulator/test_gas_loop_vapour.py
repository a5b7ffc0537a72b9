"""V130's vapour is part of the gas-loop inventory PC130 measures."""

import numpy as np
import pytest

from opsynth.simulator import FeedSectionModel, Plant, simulate
from opsynth.simulator.feed_section import S
from opsynth.simulator.malfunctions import DisturbanceSet


def test_the_normal_vapour_is_what_v130_evaporates_and_what_the_separator_removes():
    m = FeedSectionModel()
    readings = Plant().read(["V130.VAPOUR"])
    assert readings["V130.VAPOUR"][0] == pytest.approx(60.0 * m.params.f_liquid, rel=1e-9)
    x = m.normal_state(1)
    assert x[0, S.NC] / m.tau_loop == pytest.approx(m.params.f_liquid, rel=1e-12)
    # the loop's residence time from its inventory and the gas leaving V130 (S1, S2 figures)
    assert m.tau_loop == pytest.approx(2.69, abs=0.01)


def test_more_vapour_raises_the_loop_pressure():
    """At the same state, an evaporation step shows in dP/dt as (dE / C_g)."""
    m = FeedSectionModel()
    x = m.normal_state(2)
    x[1, S.TL] += 1.0  # a hotter liquid evaporates more
    hooks = m.hooks(DisturbanceSet.broadcast([], 2), 0.0)
    cols = (S.P, S.ML, S.TL, S.NC, S.UP, S.UL)
    r = m.rates(*(x[:, c] for c in cols), m.normal_inputs(2), hooks)
    assert r.evap[1] > r.evap[0]
    assert r.dp[1] - r.dp[0] == pytest.approx((r.evap[1] - r.evap[0]) / m.cap_gas, rel=1e-12)


@pytest.mark.parametrize(
    ("scenario", "params", "dip"),
    [
        ("steam_loss", {"magnitude": 0.7, "start_min": 0.0}, 0.01),
        ("steam_loss", {"magnitude": 0.0, "start_min": 0.0}, 0.03),
    ],
)
def test_steam_loss_moves_pc130(scenario, params, dip):
    """Less steam evaporates less HAc: the separator still removes the vapour already in the
    loop, so the pressure falls until PC130 opens PCV101 (before the fix it stayed at 0.784)."""
    r = simulate(scenario, params, minutes=60)
    pv = np.array(r.signals["PC130.PV"])
    vapour = np.array(r.signals["V130.VAPOUR"])
    assert vapour[5] < vapour[0]
    assert pv.min() < 0.784 - dip
    assert int(pv.argmin()) < 15
    mv = np.array(r.signals["PC130.MV"])
    assert mv.max() > 51.0  # PC130 opened the fresh C2H4 valve to make up
    assert abs(pv[-1] - 0.784) < abs(pv.min() - 0.784) / 2  # and recovers


def test_hac_feed_loss_moves_pc130():
    r = simulate("hac_pump_loss", {"magnitude": 0.85, "start_min": 0.0}, minutes=30)
    pv = np.array(r.signals["PC130.PV"])
    assert np.abs(pv - 0.784).max() > 1e-3  # small: LC130 restores the feed within minutes
