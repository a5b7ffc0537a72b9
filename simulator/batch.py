"""What every batched plant does the same way: read-only row copies, row selection for
snapshots, trip and alarm bookkeeping, onset shifts.

A plant keeps, per row and per limit, the time since when a trip has fired or an alarm is
active (NaN when not): an array ``since`` of shape (n, number of limits). These helpers turn
it into the protocol's answers (``tripped``, ``trip_time``, ``LimitEvent`` lists), so that the
feed section (``simulator/plant.py``) and the whole plant (``simulator/vam/plant.py``) answer
alike.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from opsynth.simulator.plants import LimitEvent

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def frozen(a: ArrayLike) -> NDArray[Any]:
    """A read-only copy of ``a``."""
    out = np.array(a, copy=True)
    out.flags.writeable = False
    return out


def row_index(rows: ArrayLike, n: int) -> NDArray[np.int64]:
    """``rows`` (repeats allowed) as an index array; IndexError when one is not in 0..n-1."""
    idx = np.asarray(rows, dtype=np.int64).reshape(-1)
    if len(idx) and (idx.min() < -n or idx.max() >= n):
        raise IndexError(f"rows {idx.tolist()} out of range for a snapshot of {n} plants")
    return idx


def restore_index(rows: ArrayLike, count: int, n: int) -> NDArray[np.int64]:
    """The rows a snapshot of ``count`` plants is restored into: one distinct row of 0..n-1
    per snapshot row (ValueError for a count mismatch, IndexError for a bad row)."""
    idx = np.asarray(rows, dtype=np.int64).reshape(-1)
    if len(idx) != count:
        raise ValueError(f"{len(idx)} rows but a snapshot of {count} plants")
    if len(idx) and (idx.min() < 0 or idx.max() >= n or len(set(idx.tolist())) != len(idx)):
        raise IndexError(f"rows {idx.tolist()} must be distinct rows of 0..{n - 1}")
    return idx


def any_time(since: FloatArray) -> BoolArray:
    """Per row: whether any limit has a time (a trip has fired), shape (n,)."""
    out: BoolArray = np.any(~np.isnan(since), axis=1)
    return out


def first_time(since: FloatArray) -> FloatArray:
    """Per row: the earliest time of any limit (NaN if none), shape (n,)."""
    first = np.where(np.isnan(since), np.inf, since).min(axis=1, initial=np.inf)
    out: FloatArray = np.where(np.isinf(first), np.nan, first)
    return out


class Trips:
    """The trip answers of anything that holds ``trip_since`` (n, number of trips): a running
    plant or a snapshot of one."""

    trip_since: FloatArray

    @property
    def tripped(self) -> BoolArray:
        """Whether each plant has tripped, shape (n,)."""
        return any_time(self.trip_since)

    @property
    def trip_time(self) -> FloatArray:
        """When each plant first tripped (minutes, NaN if never), shape (n,)."""
        return first_time(self.trip_since)


class TripRecord(Trips):
    """The trip answers of a snapshot (or any record) that holds ``malfunctions`` (one tuple
    per row) and ``trip_since``; its ``n`` is the number of rows."""

    malfunctions: tuple[tuple[Any, ...], ...]

    @property
    def n(self) -> int:
        return len(self.malfunctions)


class Limit(NamedTuple):
    """One column of a ``since`` array: the tag, which limit ("trip_hi", "alarm_lo", ...),
    its value (display unit) and what the plant does when it is crossed (trips only)."""

    tag: str
    kind: str
    value: float
    action: str | None = None


def limit_events(since: FloatArray, limits: Sequence[Limit]) -> tuple[LimitEvent, ...]:
    """A ``LimitEvent`` for every (row, limit) with a time, row by row."""
    return tuple(
        LimitEvent(
            int(i),
            limits[j].tag,
            limits[j].kind,
            limits[j].value,
            float(since[i, j]),
            limits[j].action,
        )
        for i, j in zip(*np.nonzero(~np.isnan(since)), strict=True)
    )


def shift_onsets(malfunctions: Iterable[Any], by: float) -> tuple[Any, ...]:
    """The malfunctions with their onsets moved by ``by`` minutes (those that have one)."""
    return tuple(
        replace(m, onset_min=m.onset_min + by) if hasattr(m, "onset_min") else m
        for m in malfunctions
    )
