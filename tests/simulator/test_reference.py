"""The fixed-step DCS scheme agrees with a tolerance-controlled solve_ivp of the same model."""

import dataclasses

import numpy as np
import pytest

from opsynth.simulator import FeedSectionModel, FeedSectionParams, IntegrationError, Malfunction
from opsynth.simulator import MalfunctionKind as K
from opsynth.simulator.feed_section import S
from opsynth.simulator.malfunctions import Channel, DisturbanceSet
from opsynth.simulator.reference import integrate_continuous


def _fixed_step(dt, dist, minutes=60):
    model = FeedSectionModel(dataclasses.replace(FeedSectionParams(), dt=dt))
    x, u, t = model.normal_state(1), model.normal_inputs(1), 0.0
    out = [x[0, S.P]]
    for _ in range(minutes):
        for _ in range(round(1 / dt)):
            x = model.step(x, u, dist, t)
            t += dt
        out.append(x[0, S.P])
    return np.array(out)


@pytest.fixture(scope="module")
def mal03_reference():
    model = FeedSectionModel()
    dist = DisturbanceSet.broadcast([Malfunction(K.SUPPLY_PRESSURE, 1.2)], 1)
    xs = integrate_continuous(
        model, model.normal_state(1), model.normal_inputs(1), dist, np.arange(61.0)
    )
    return dist, xs[:, 0, S.P]


def test_default_step_matches_the_continuous_model(mal03_reference):
    dist, ref = mal03_reference
    err = np.abs(_fixed_step(FeedSectionParams().dt, dist) - ref).max()
    assert err < 0.5  # kPa, i.e. 0.0005 MPa: 2.5 % of one reward unit


def test_error_shrinks_with_the_step(mal03_reference):
    dist, ref = mal03_reference
    errors = [np.abs(_fixed_step(dt, dist) - ref).max() for dt in (0.5, 0.25, 0.1)]
    assert errors[0] > errors[1] > errors[2]


def _absurd_recycle(active: list[bool]) -> DisturbanceSet:
    """Recycle gas x1e9 on the ``active`` rows: a channel built below the Malfunction level,
    whose range check refuses such a magnitude, to make the integration fail."""
    n = len(active)
    z = np.zeros(n)
    channel = Channel(K.RECYCLE_GAS, None, np.full(n, 1e9), z, z, np.array(active))
    return DisturbanceSet(n, (channel,))


def test_solver_failure_or_unphysical_result_raises():
    model = FeedSectionModel()
    dist = _absurd_recycle([True])
    with pytest.raises(IntegrationError, match=r"solve_ivp|physical domain"):
        integrate_continuous(
            model,
            model.normal_state(1),
            model.normal_inputs(1),
            dist,
            np.arange(0.0, 30.0),
        )


def test_fixed_step_failure_names_time_and_plant():
    from opsynth.simulator import Plant

    plant = Plant(2)
    plant.dist = _absurd_recycle([False, True])
    with pytest.raises(IntegrationError, match=r"t=.* min in plant 1 of 2"):
        plant.advance(10.0)
