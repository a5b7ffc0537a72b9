"""The running whole plant ``vam-plant`` (VamPlant): closed loop, operator actions, snapshots,
batching, determinism, limits and the plant protocol."""

import numpy as np
import pytest

from opsynth.simulator.errors import IntegrationError, SetpointError
from opsynth.simulator.plants import PlantDefinition, RunningPlant, SnapshotLike, get_plant
from opsynth.simulator.vam import layout as lay
from opsynth.simulator.vam.definition import VAM_PLANT
from opsynth.simulator.vam.plant import N_STATES, STATE_NAMES, VamPlant
from opsynth.simulator.vam.signals import SIGNALS_BY_TAG


def test_a_set_point_change_of_a_pi_loop_reaches_the_new_set_value():
    plant = VamPlant(1)
    plant.set("TC131.SV", 152.0)
    plant.advance(30.0)
    r = plant.read(["TC131.PV", "TC131.SV", "TC131.MV"])
    assert r["TC131.SV"][0] == 152.0
    assert r["TC131.PV"][0] == pytest.approx(152.0, abs=0.05)
    assert r["TC131.MV"][0] > SIGNALS_BY_TAG["TC131.MV"].normal  # more heater duty


def test_manual_mode_holds_the_output_and_auto_is_refused_for_outputs():
    plant = VamPlant(2)
    with pytest.raises(SetpointError, match="AUTO"):
        plant.set("TC131.MV", 8.0)
    plant.set_mode("TC131", "MAN", plants=[1])
    assert plant.mode("TC131").tolist() == ["AUTO", "MAN"]
    plant.set("TC131.MV", 8.0, plants=[1])
    plant.advance(10.0)
    r = plant.read(["TC131.MV", "TC131.PV", "TC131.SV"])
    assert r["TC131.MV"][1] == pytest.approx(8.0, rel=1e-12)
    assert r["TC131.PV"][1] < r["TC131.SV"][1] - 1.0  # less duty: the heater exit cools
    assert abs(r["TC131.PV"][0] - r["TC131.SV"][0]) < 0.05  # row 0 still controls
    # back to AUTO: bumpless start from the held output, then it recovers the set value
    plant.set_mode("TC131", "AUTO", plants=[1])
    assert plant.read(["TC131.MV"])["TC131.MV"][1] == pytest.approx(8.0, rel=1e-9)
    gap = 150.0 - r["TC131.PV"][1]
    plant.advance(20.0)
    assert 0.0 < 150.0 - plant.read(["TC131.PV"])["TC131.PV"][1] < 0.3 * gap
    with pytest.raises(SetpointError, match="outside its settable range"):
        plant.set("TC131.SV", 500.0)
    with pytest.raises(SetpointError, match="not settable"):
        plant.set("TI130.PV", 1.0)


def _actions(plant: VamPlant, rows: list[int] | None = None) -> dict[str, np.ndarray]:
    """A short run with operator actions on some rows (rows None: a single plant)."""
    one = rows is None
    plant.advance(3.0)
    plant.set("TC131.SV", 151.0, plants=None if one else [rows[0]])
    plant.advance(4.0)
    plant.set_mode("LC160", "MAN", plants=None if one else [rows[-1]])
    plant.set("LC160.MV", 150.0, plants=None if one else [rows[-1]])
    plant.advance(6.0)
    return plant.read()


def test_batched_rows_equal_single_plants_bit_for_bit():
    batch = VamPlant(3)
    batch.advance(3.0)
    batch.set("TC131.SV", 151.0, plants=[1])
    batch.advance(4.0)
    batch.set_mode("LC160", "MAN", plants=[2])
    batch.set("LC160.MV", 150.0, plants=[2])
    batch.advance(6.0)
    rb = batch.read()
    singles = [VamPlant(1) for _ in range(3)]
    singles[0].advance(13.0)
    for k, p in ((1, singles[1]), (2, singles[2])):
        p.advance(3.0)
        if k == 1:
            p.set("TC131.SV", 151.0)
        p.advance(4.0)
        if k == 2:
            p.set_mode("LC160", "MAN")
            p.set("LC160.MV", 150.0)
        p.advance(6.0)
    for k, p in enumerate(singles):
        np.testing.assert_array_equal(batch.state[k], p.state[0])
        rs = p.read()
        for tag in rb:
            assert rb[tag][k] == rs[tag][0], tag
    # the actions changed their rows
    assert rb["TC131.PV"][1] > rb["TC131.PV"][0] + 0.5
    assert rb["LC160.PV"][2] > rb["LC160.PV"][0] + 0.5  # less liquid out: the level rises


def test_writing_set_values_every_minute_keeps_the_jacobian_and_the_trajectory():
    """The agent writes its elements every minute; a set value written again (or moved) does
    not force a Jacobian refresh (that made every agent step a refresh), so writing the
    current set values changes nothing, bit for bit; a mode change still refreshes."""
    alone, written = VamPlant(1), VamPlant(1)
    for _ in range(6):
        for tag in ("TC131.SV", "PC130.SV"):
            written.set(tag, written.read([tag])[tag])
        alone.advance(1.0)
        written.advance(1.0)
        assert written.jac_age.tolist() == alone.jac_age.tolist()
    np.testing.assert_array_equal(written.state, alone.state)
    assert alone.jac_age[0] == 6  # refreshed once, at the first step
    written.set_mode("LC160", "MAN")
    assert written.jac_age[0] == -1


def test_rows_refreshed_at_different_steps_equal_single_plants_bit_for_bit(monkeypatch):
    """Each refresh factorises only its rows (a cohort); with more cohorts alive than allowed
    the smallest are factorised again as one. Neither changes a bit of any row."""
    from opsynth.simulator.vam import plant as vam_plant

    monkeypatch.setattr(vam_plant._Stages, "MAX_COHORTS", 2)
    batch = VamPlant(3)
    singles = [VamPlant(1) for _ in range(3)]
    for step in range(4):
        for k in range(3):
            if step == k + 1:  # row k switches LC160 to MAN at step k + 1: its own cohort
                batch.set_mode("LC160", "MAN", plants=[k])
                singles[k].set_mode("LC160", "MAN")
        batch.advance(1.0)
        for p in singles:
            p.advance(1.0)
    assert len(batch._stages._cohorts) <= 2
    for k, p in enumerate(singles):
        np.testing.assert_array_equal(batch.state[k], p.state[0])


def test_a_row_keeps_its_jacobian_at_rest_and_refreshes_it_when_its_state_moves():
    """The Jacobian is reused while the state stays within ``jacobian_drift`` of where it was
    taken (at most ``jacobian_every`` steps): MAL03 at 1.2 moves the plant enough in its first
    minutes for early refreshes; the plant at rest keeps its first Jacobian."""
    mal03 = VAM_PLANT.scenario("mal03").malfunctions({"magnitude": 1.2})
    batch = VamPlant(2, [(), mal03])
    ages = []
    for _ in range(6):
        batch.advance(1.0)
        ages.append(batch.jac_age.tolist())
    assert [a[0] for a in ages] == [1, 2, 3, 4, 5, 6]  # at rest: the first Jacobian
    assert any(a[1] == 1 for a in ages[1:])  # MAL03: refreshed again within 6 minutes
    moved = np.max(np.abs(batch.state - batch.jac_x) / np.abs(batch.state).clip(1e-3), axis=1)
    assert moved[0] < batch.jacobian_drift
    with pytest.raises(ValueError, match="jacobian_drift"):
        VamPlant(1, jacobian_drift=0.0)


def test_the_same_inputs_give_the_same_trajectory():
    a, b = VamPlant(1), VamPlant(1)
    ra, rb = _actions(a), _actions(b)
    np.testing.assert_array_equal(a.state, b.state)
    assert all(np.array_equal(ra[t], rb[t]) for t in ra)


def test_snapshot_and_restore_continue_exactly():
    plant = VamPlant(2)
    plant.set("TC131.SV", 151.0, plants=[0])
    plant.advance(3.0)
    snap = plant.snapshot()
    assert isinstance(snap, SnapshotLike) and snap.n == 2 and snap.t == 3.0
    plant.advance(12.0)  # crosses a Jacobian refresh and an analyser sample (t = 10)
    after = plant.state.copy()
    plant.restore(snap)
    assert plant.t == 3.0
    plant.advance(12.0)
    np.testing.assert_array_equal(plant.state, after)
    # one row restored into a later plant continues as its snapshot would (shifted in time)
    other = VamPlant(3)
    other.advance(5.0)
    other.restore(snap.take([0]), rows=[2])
    other.advance(12.0)
    np.testing.assert_array_equal(other.state[2], after[0])
    with pytest.raises(ValueError, match="rows but a snapshot"):
        other.restore(snap, rows=[0])


def test_levels_saturate_at_the_vessel_limits():
    plant = VamPlant(1)
    plant.state[0, lay.SEPARATOR_LEVEL] = 0.97
    plant.set_mode("LC160", "MAN")
    plant.set("LC160.MV", 0.0)  # nothing leaves the separator
    plant.advance(10.0)
    assert plant.state[0, lay.SEPARATOR_LEVEL] == 1.0
    assert plant.read(["LC160.PV"])["LC160.PV"][0] == pytest.approx(100.0)


def test_too_much_oxygen_trips_the_interlock_which_shuts_the_o2():
    plant = VamPlant(1)
    plant.set_mode("AC140", "MAN")
    plant.set("AC140.MV", 100.0)  # kmol/h, three times the normal O2
    plant.advance(15.0)
    trips = plant.trips()
    assert plant.tripped[0] and trips and trips[0].tag in ("AI140.O2", "AI190.O2")
    assert "O2" in (trips[0].action or "")
    o2_at_trip = plant.read(["AI140.O2"])["AI140.O2"][0]
    plant.advance(5.0)
    assert plant.read(["AI140.O2"])["AI140.O2"][0] < o2_at_trip  # no fresh O2 comes in
    assert any(a.tag == "AI140.O2" for a in plant.alarms()) or o2_at_trip < 7.8
    plant.clear_trips()
    assert not plant.tripped[0]


def test_an_integration_failure_names_the_plant_and_the_state():
    plant = VamPlant(1)
    plant.state[0, lay.REACTOR.start + 3] = np.nan
    with pytest.raises(IntegrationError, match=r"vam-plant.*reactor\.C_O2\[3\]"):
        plant.advance(1.0)
    assert len(STATE_NAMES) == N_STATES == 298


def test_the_whole_plant_is_registered_and_drives_through_the_protocol():
    definition = get_plant("vam-plant")
    assert definition is VAM_PLANT and isinstance(definition, PlantDefinition)
    assert "normal" in definition.scenarios and definition.default_scenario in definition.scenarios
    assert all("start_min" in {p.name for p in s.params} for s in definition.scenarios.values())
    scenario = definition.scenario(definition.default_scenario)
    plant = definition.plant(2, scenario.malfunctions({"magnitude": 1.2}))
    assert isinstance(plant, RunningPlant)
    assert plant.n == 2 and plant.t == 0.0 and plant.state.shape == (2, N_STATES)
    plant.advance(2.0)
    controller = definition.controllers[1]
    assert controller.id == "PC130" and controller.pv == definition.reward_tag
    plant.set_mode(controller.id, "MAN", plants=[1])
    assert plant.mode(controller.id).tolist() == ["AUTO", "MAN"]
    assert controller.mv is not None
    plant.set(controller.mv, 40.0, plants=[1])
    snap = plant.snapshot()
    plant.advance(3 * plant.dt)
    after = plant.read([definition.reward_tag])
    plant.restore(snap)
    plant.advance(3 * plant.dt)
    again = plant.read([definition.reward_tag])
    np.testing.assert_array_equal(after[definition.reward_tag], again[definition.reward_tag])
    readings = plant.read()
    assert set(readings) == {s.tag for s in definition.signals}
    # MAL03 (the header pressure up 20 %): PCV101 held at its base-case 40 kmol/h passes more
    assert readings["PC130.MV"][1] == pytest.approx(40.0) and readings["FI101.PV"][1] > 41.0
    plant.set_malfunctions((), plants=[0])
    assert plant.malfunctions[0] == () and len(plant.malfunctions[1]) == 1
    assert isinstance(plant.alarms(), tuple) and isinstance(plant.trips(), tuple)
    with pytest.raises(KeyError, match="valid tags"):
        definition.signal("XX.PV")


def test_a_malfunction_acts_on_its_row_only_and_a_clean_row_equals_a_clean_plant():
    mal03 = VAM_PLANT.scenario("mal03").malfunctions({"magnitude": 1.2})
    batch = VamPlant(2, [(), mal03])
    clean = VamPlant(1)
    batch.advance(8.0)
    clean.advance(8.0)
    np.testing.assert_array_equal(batch.state[0], clean.state[0])
    r = batch.read(["FI101.PV", "PC130.PV", "PC130.MV"])
    # the header pressure up 20 %: more C2H4 flows, the loop pressure rises, PC130 closes
    assert r["FI101.PV"][1] > r["FI101.PV"][0] + 2.0
    assert r["PC130.PV"][1] > r["PC130.PV"][0] + 0.005
    assert r["PC130.MV"][1] < r["PC130.MV"][0]
    # started later on the clean row, it acts from then on
    late = [type(m)(**{**m.__dict__, "onset_min": 9.0}) for m in mal03]
    batch.set_malfunctions(late, plants=[0])
    batch.advance(5.0)
    assert batch.read(["FI101.PV"])["FI101.PV"][0] > r["FI101.PV"][0] + 2.0


def test_readings_follow_new_malfunctions_before_the_next_step():
    mal03 = VAM_PLANT.scenario("mal03").malfunctions({"magnitude": 1.2})
    later = VamPlant(1)
    later.set_malfunctions(mal03)
    built = VamPlant(1, [mal03])
    np.testing.assert_array_equal(later.read()["FI101.PV"], built.read()["FI101.PV"])
    assert later.read()["FI101.PV"][0] > VamPlant(1).read()["FI101.PV"][0] + 2.0
