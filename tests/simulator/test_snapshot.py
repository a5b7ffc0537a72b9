"""Plant.snapshot / Plant.restore: saved batches continue bit for bit, rows move between batches."""

import numpy as np
import pytest

from opsynth.simulator import Malfunction, MalfunctionKind, Plant

SUPPLY = MalfunctionKind.SUPPLY_PRESSURE


def _mal03(magnitude: float, onset: float = 0.0, ramp: float = 0.0) -> list[Malfunction]:
    return [Malfunction(SUPPLY, magnitude, onset_min=onset, ramp_min=ramp)]


def _drive(plant: Plant, minutes: int, first_minute: int = 0) -> dict[str, np.ndarray]:
    """Advance minute by minute with a fixed schedule of operator actions; every tag (n, T)."""
    out: dict[str, list[np.ndarray]] = {}
    for k in range(first_minute, first_minute + minutes):
        if k == 2:
            plant.set("PC130.SV", 0.77)
        if k == 4:
            plant.set_mode("LC130", "MAN")
            plant.set("LC130.MV", 45.0)
        if k == 6:
            plant.set("HV130.MV", 58.0)
        plant.advance(1.0)
        for tag, v in plant.read().items():
            out.setdefault(tag, []).append(v)
    return {tag: np.stack(v, axis=1) for tag, v in out.items()}


def test_snapshot_advance_restore_advance_is_bit_identical():
    plant = Plant(2, [_mal03(1.2, ramp=3.0), _mal03(0.9, onset=1.0)])
    plant.advance(3.0)
    snap = plant.snapshot()
    first = _drive(plant, 8)
    t_end, x_end = plant.t, plant.x.copy()
    plant.restore(snap)
    assert plant.t == snap.t == 3.0
    again = _drive(plant, 8)
    assert plant.t == t_end
    np.testing.assert_array_equal(plant.x, x_end)
    for tag in first:
        np.testing.assert_array_equal(first[tag], again[tag], err_msg=tag)


def test_restore_brings_back_modes_trips_and_malfunctions():
    plant = Plant(1, _mal03(1.2))
    snap = plant.snapshot()
    plant.set_mode("PC130", "MAN")
    plant.set("PC130.MV", 100.0)
    plant.advance(5.0)
    assert plant.tripped[0]  # PCV101 wide open against the high supply trips the loop
    plant.restore(snap)
    assert plant.mode("PC130")[0] == "AUTO"
    assert not plant.tripped[0] and np.isnan(plant.trip_time[0])
    assert plant.malfunctions == snap.malfunctions


def test_a_snapshot_is_a_read_only_copy():
    plant = Plant(1, _mal03(1.1))
    snap = plant.snapshot()
    before = snap.x.copy()
    plant.advance(5.0)
    np.testing.assert_array_equal(snap.x, before)
    with pytest.raises(ValueError, match="read-only"):
        snap.x[0, 0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        snap.inputs.sv_p[0] = 0.0


def test_restoring_rows_of_a_batch_equals_single_plant_runs():
    magnitudes = (1.2, 0.9, 1.1)
    singles = []
    for i, mag in enumerate(magnitudes):
        p = Plant(1, _mal03(mag, ramp=2.0))
        p.advance(float(2 + i))  # each at its own age when saved
        singles.append(p)
    snaps = [p.snapshot() for p in singles]
    expected = [_drive(p, 6) for p in singles]

    batch = Plant(4, [_mal03(1.05)] * 4)
    batch.advance(7.0)  # the batch's clock differs from every single plant's
    keep = batch.snapshot(rows=[0])
    for row, snap in zip((3, 1, 2), snaps, strict=True):
        batch.restore(snap, rows=[row])
    assert batch.t == 7.0
    got = _drive(batch, 6)
    for row, want in zip((3, 1, 2), expected, strict=True):
        for tag in want:
            np.testing.assert_array_equal(got[tag][row], want[tag][0], err_msg=f"{row} {tag}")
    # the untouched row runs on as if nothing had been restored around it
    alone = Plant(1, [_mal03(1.05)])
    alone.restore(keep)
    ref = _drive(alone, 6)
    for tag in ref:
        np.testing.assert_array_equal(got[tag][0], ref[tag][0], err_msg=tag)


def test_snapshot_rows_and_restore_several_rows_at_once():
    source = Plant(3, [_mal03(1.2), _mal03(0.9), _mal03(1.1)])
    source.advance(4.0)
    picked = source.snapshot(rows=[2, 0])
    assert picked.n == 2 and picked.malfunctions == (
        source.malfunctions[2],
        source.malfunctions[0],
    )
    target = Plant(2)
    target.restore(picked, rows=[0, 1])
    # onsets moved to the target's clock (t = 0): the malfunctions began 4 min before
    assert [m[0].onset_min for m in target.malfunctions] == [-4.0, -4.0]
    np.testing.assert_array_equal(target.x, source.x[[2, 0]])


def test_restore_rows_rejects_bad_rows():
    plant = Plant(3)
    snap = Plant(2).snapshot()
    with pytest.raises(ValueError, match="3 rows but a snapshot of 2 plants"):
        plant.restore(snap, rows=[0, 1, 2])
    with pytest.raises(IndexError, match=r"distinct rows of 0\.\.2"):
        plant.restore(snap, rows=[1, 1])
    with pytest.raises(IndexError, match=r"distinct rows of 0\.\.2"):
        plant.restore(snap, rows=[0, 5])
    with pytest.raises(IndexError, match="out of range"):
        snap.take([2])


def test_clear_trips_forgets_only_the_given_rows():
    plant = Plant(2, _mal03(1.2))
    plant.set_mode("PC130", "MAN")
    plant.set("PC130.MV", 100.0)
    plant.advance(5.0)
    assert plant.tripped.all()
    plant.clear_trips([1])
    assert plant.tripped.tolist() == [True, False]
    assert np.isnan(plant.trip_time[1]) and not np.isnan(plant.trip_time[0])
