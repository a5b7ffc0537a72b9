"""A running feed section (or a batch of them): the state, what operators set, and readings.

:class:`Plant` owns simulation time (minutes since the start of the run, never the wall
clock), applies the malfunctions through the model's hooks, enforces the signal table's
settable ranges and the controller modes, acts on and reports trips (``Plant.trips``) and
reports the active alarms (``Plant.alarms``). Readings and settings are loops
over the signal table (``simulator.signals``), which says where each tag lives and how it
scales. :meth:`Plant.snapshot` and :meth:`Plant.restore` copy a whole batch, or some of its
rows, in and out: the public way to save a plant and to restart single rows of a batch.
"""

from __future__ import annotations

import logging
import math
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from opsynth.simulator import batch
from opsynth.simulator.batch import (
    Limit,
    TripRecord,
    Trips,
    limit_events,
    row_index,
)
from opsynth.simulator.errors import InputError, SetpointError
from opsynth.simulator.feed_section import FeedSectionModel, Inputs, S
from opsynth.simulator.malfunctions import DisturbanceSet, Malfunction
from opsynth.simulator.plants import LimitEvent
from opsynth.simulator.signals import (
    ALARM_LIMITS,
    CONTROLLERS,
    FEED_SECTION_SIGNALS,
    LOOPS_BY_CONTROLLER,
    SETTABLE_SIGNALS,
    SIGNALS_BY_TAG,
    TRIPS,
    Location,
    Loop,
    Origin,
    Signal,
    SignalKind,
    Trip,
)

logger = logging.getLogger(__name__)

# the columns of Plant.trip_since and Plant.alarm_since
_TRIP_COLUMNS = tuple(Limit(t.tag, f"trip_{t.side.value}", t.limit, t.action) for t in TRIPS)
_ALARM_COLUMNS = tuple(Limit(a.tag, f"alarm_{a.side.value}", a.limit) for a in ALARM_LIMITS)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Rows = Sequence[int] | NDArray[np.integer[Any]]


class Mode(StrEnum):
    AUTO = "AUTO"
    MAN = "MAN"


@dataclass(frozen=True)
class PlantSnapshot(TripRecord):
    """A batch of ``n`` plants at one instant, held as read-only copies.

    ``t`` is the plant's simulation time (minutes); ``x`` the state (n, N_STATES), which holds
    the controllers' integral terms and outputs; ``inputs`` the operator inputs and controller
    modes (arrays (n,)); ``malfunctions[i]`` plant i's malfunctions with onsets in the plant's
    time; ``trip_since`` (n, len(TRIPS)) when each trip fired and ``alarm_since``
    (n, len(ALARM_LIMITS)) since when each alarm is active (minutes, NaN if not).
    """

    t: float
    x: FloatArray
    inputs: Inputs
    malfunctions: tuple[tuple[Malfunction, ...], ...]
    trip_since: FloatArray
    alarm_since: FloatArray

    def take(self, rows: Rows) -> PlantSnapshot:
        """The snapshot of ``rows`` (repeats allowed), at the same time ``t``."""
        idx = row_index(rows, self.n)
        return PlantSnapshot(
            self.t,
            batch.frozen(self.x[idx]),
            _inputs_rows(self.inputs, idx, frozen=True),
            tuple(self.malfunctions[i] for i in idx),
            batch.frozen(self.trip_since[idx]),
            batch.frozen(self.alarm_since[idx]),
        )


def _inputs_rows(inputs: Inputs, rows: Any, frozen: bool = False) -> Inputs:
    take = batch.frozen if frozen else np.copy
    return Inputs(**{f.name: take(getattr(inputs, f.name)[rows]) for f in fields(inputs)})


class Plant(Trips):
    """``n`` independent feed sections stepped together (n = 1 for a single plant).

    ``malfunctions`` is either one sequence applied to every plant or one sequence per plant.
    Every reading and set value is in the signal table's display unit; arrays have shape (n,).
    """

    def __init__(
        self,
        n: int = 1,
        malfunctions: Sequence[Malfunction] | Sequence[Sequence[Malfunction]] = (),
        model: FeedSectionModel | None = None,
    ) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.model = model or FeedSectionModel()
        self.n = n
        self.t = 0.0
        self.x = self.model.normal_state(n)
        self.inputs = self.model.normal_inputs(n)
        if malfunctions and not isinstance(malfunctions[0], Malfunction):
            per_plant = [tuple(m) for m in malfunctions]  # type: ignore[arg-type]
            if len(per_plant) != n:
                raise ValueError(f"{len(per_plant)} malfunction lists for {n} plants")
        else:
            per_plant = [tuple(malfunctions)] * n  # type: ignore[arg-type]
        self._set_malfunctions(per_plant)
        self.trip_since = np.full((n, len(TRIPS)), np.nan)
        self.alarm_since = np.full((n, len(ALARM_LIMITS)), np.nan)
        p_atm = self.model.params.p_atm
        # limits in internal units, and whether exceeding means going above (hi) or below
        self._trip_limits = np.array(
            [SIGNALS_BY_TAG[tr.tag].scaling.to_internal(tr.limit, p_atm) for tr in TRIPS]
        )
        # +1 where passing above the limit is bad, -1 below: beyond <=> (v - limit)·sign > 0
        self._trip_sign = np.array([1.0 if tr.side.value == "hi" else -1.0 for tr in TRIPS])
        self._alarm_limits = np.array(
            [SIGNALS_BY_TAG[a.tag].scaling.to_internal(a.limit, p_atm) for a in ALARM_LIMITS]
        )
        self._alarm_sign = np.array([1.0 if a.side.value == "hi" else -1.0 for a in ALARM_LIMITS])
        for a in ALARM_LIMITS:
            if SIGNALS_BY_TAG[a.tag].read.origin is not Origin.TRANSMITTER:
                raise ValueError(f"alarm on {a.tag}: alarms are judged on transmitter readings")

    @property
    def state(self) -> FloatArray:
        """The state array ``x``, shape (n, N_STATES) (``feed_section.S`` names the columns)."""
        return self.x

    @property
    def dt(self) -> float:
        """The DCS scan and integration step, minutes."""
        return self.model.params.dt

    def trips(self) -> tuple[LimitEvent, ...]:
        """Every trip that has fired (and still holds its trip valve shut), by plant row."""
        return limit_events(self.trip_since, _TRIP_COLUMNS)

    def alarms(self) -> tuple[LimitEvent, ...]:
        """Every alarm active now (the reading beyond the limit at the last scan), by row."""
        return limit_events(self.alarm_since, _ALARM_COLUMNS)

    def _trip_values(self, x: FloatArray) -> FloatArray:
        """The true values the trips read (internal units), shape (n, len(TRIPS))."""
        seen: dict[Location, FloatArray] = {}
        for tr in TRIPS:
            if tr.reads not in seen:
                seen[tr.reads] = self._trip_value(tr, x)
        cols = [seen[tr.reads] for tr in TRIPS]
        return np.stack(cols, axis=1) if cols else np.zeros((len(x), 0))

    def _trip_value(self, trip: Trip, x: FloatArray) -> FloatArray:
        where = trip.reads
        if where.origin is Origin.STATE:
            return x[:, S[where.name]]
        if where.origin is Origin.PROCESS and where.name == "level":
            value: FloatArray = self.model.level(x[:, S.ML])
            return value
        raise ValueError(f"trip on {trip.tag}: cannot read {where}")

    def _alarm_values(self, x: FloatArray, t: float) -> FloatArray:
        """The readings the alarms judge (internal units), shape (n, len(ALARM_LIMITS))."""
        measured = self.model.measured(x, self.dist, t)
        cols = [measured[a.tag] for a in ALARM_LIMITS]
        return np.stack(cols, axis=1) if cols else np.zeros((len(x), 0))

    def _set_malfunctions(self, per_plant: Sequence[tuple[Malfunction, ...]]) -> None:
        self._malfunctions = tuple(per_plant)
        self.dist = DisturbanceSet.build([list(m) for m in per_plant])

    @property
    def malfunctions(self) -> tuple[tuple[Malfunction, ...], ...]:
        """Every plant's malfunctions, onsets in the plant's time (minutes)."""
        return self._malfunctions

    def set_malfunctions(
        self,
        malfunctions: Sequence[Malfunction] | Sequence[Sequence[Malfunction]],
        plants: Rows | None = None,
    ) -> None:
        """Replace the malfunctions of ``plants`` (all rows by default): one sequence for every
        selected row, or one sequence per selected row. Onsets are in the plant's time, so a
        malfunction with ``onset_min`` below ``t`` is already under way. The other rows and
        the state are untouched."""
        rows = (
            list(range(self.n))
            if plants is None
            else np.asarray(plants, dtype=np.int64).reshape(-1).tolist()
        )
        if any(not 0 <= i < self.n for i in rows) or len(set(rows)) != len(rows):
            raise IndexError(f"plants {rows} must be distinct rows of 0..{self.n - 1}")
        if malfunctions and not isinstance(malfunctions[0], Malfunction):
            lists = [tuple(m) for m in malfunctions]  # type: ignore[arg-type]
            if len(lists) != len(rows):
                raise ValueError(f"{len(lists)} malfunction lists for {len(rows)} plants")
        else:
            lists = [tuple(malfunctions)] * len(rows)  # type: ignore[arg-type]
        for ms in lists:
            for m in ms:
                if not isinstance(m, Malfunction):
                    raise InputError(f"set_malfunctions: {m!r} is not a Malfunction")
        per_plant = list(self._malfunctions)
        for i, ms in zip(rows, lists, strict=True):
            per_plant[i] = ms
        self._set_malfunctions(per_plant)

    # ----- snapshot and restore ---------------------------------------------------------
    def snapshot(self, rows: Rows | None = None) -> PlantSnapshot:
        """A read-only copy of the whole batch, or of ``rows`` (repeats allowed)."""
        snap = PlantSnapshot(
            self.t,
            batch.frozen(self.x),
            _inputs_rows(self.inputs, slice(None), frozen=True),
            self._malfunctions,
            batch.frozen(self.trip_since),
            batch.frozen(self.alarm_since),
        )
        return snap if rows is None else snap.take(rows)

    def restore(self, snapshot: PlantSnapshot, rows: Rows | None = None) -> None:
        """Put ``snapshot`` back.

        Without ``rows`` the plant becomes the snapshot: its time, size, states, inputs,
        malfunctions and trip record. With ``rows`` the snapshot's plants (``len(rows)`` of
        them, in order) replace those rows while the others stay as they are; the plant's time
        stays, and the restored rows' malfunction onsets and trip times are shifted by the
        difference of the times (the model is time-invariant apart from its malfunctions), so
        a restored row continues exactly as its snapshot would. The snapshot must come from a
        plant of the same model (parameters are not part of it).
        """
        if rows is None:
            self.n = snapshot.n
            self.t = snapshot.t
            self.x = np.array(snapshot.x, copy=True)
            self.inputs = _inputs_rows(snapshot.inputs, slice(None))
            self.trip_since = np.array(snapshot.trip_since, copy=True)
            self.alarm_since = np.array(snapshot.alarm_since, copy=True)
            self._set_malfunctions(snapshot.malfunctions)
            return
        idx = batch.restore_index(rows, snapshot.n, self.n)
        if len(idx) == 0:
            return
        shift = self.t - snapshot.t
        self.x[idx] = snapshot.x
        for f in fields(self.inputs):
            getattr(self.inputs, f.name)[idx] = getattr(snapshot.inputs, f.name)
        self.trip_since[idx] = snapshot.trip_since + shift
        self.alarm_since[idx] = snapshot.alarm_since + shift
        per_plant = list(self._malfunctions)
        for j, i in enumerate(idx.tolist()):
            per_plant[i] = batch.shift_onsets(snapshot.malfunctions[j], shift)
        self._set_malfunctions(per_plant)

    def clear_trips(self, rows: Rows | None = None) -> None:
        """Reset the trips of ``rows`` (all by default), e.g. when a new episode starts on
        them: the trip record is forgotten and the trip valves open again; the state is
        untouched (a trip whose cause persists fires again at the next scan)."""
        idx = slice(None) if rows is None else np.asarray(rows, dtype=np.int64)
        self.trip_since[idx] = np.nan
        for tr in TRIPS:
            getattr(self.inputs, tr.closes)[idx] = True

    # ----- time ---------------------------------------------------------------------
    def advance(self, minutes: float) -> None:
        """Run ``minutes`` of simulation time (a whole number of scans; 0 does nothing).

        Raises :class:`InputError` if ``minutes`` is not a finite, non-negative multiple of
        the scan ``dt``, or if an operator input (``self.inputs``, possibly written directly)
        is outside its range.
        """
        dt = self.model.params.dt
        if isinstance(minutes, bool) or not isinstance(minutes, numbers.Real):
            raise InputError(f"advance: minutes must be a number, got {minutes!r}")
        if not math.isfinite(minutes) or minutes < 0:
            raise InputError(f"advance: minutes must be finite and >= 0, got {minutes!r}")
        steps = round(minutes / dt)
        if abs(steps * dt - minutes) > 1e-9:
            raise InputError(f"advance: minutes={minutes} is not a multiple of dt={dt} min")
        if steps == 0:
            return
        self.inputs.validate()
        if len(self.inputs.hv) != self.n:
            raise InputError(f"Inputs has {len(self.inputs.hv)} plants, the Plant {self.n}")
        model, x, u, dist = self.model, self.x, self.inputs, self.dist
        t = self.t
        per_minute = max(1, round(1.0 / dt))
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            for k in range(steps):
                x = model.step(x, u, dist, t)
                t = self.t + (k + 1) * dt
                self._judge_limits(x, t)
                if (k + 1) % per_minute == 0 or k + 1 == steps:
                    model.check(x, t)
        self.x, self.t = x, t

    def _judge_limits(self, x: FloatArray, t: float) -> None:
        """After the scan ending at ``t``: fire the trips (their valves shut from the next scan
        on) and start or end the alarms."""
        v = self._trip_values(x)
        new = ((v - self._trip_limits) * self._trip_sign > 0.0) & np.isnan(self.trip_since)
        if new.any():
            self.trip_since[new] = t
            for j, tr in enumerate(TRIPS):
                rows = new[:, j]
                if rows.any():
                    getattr(self.inputs, tr.closes)[rows] = False
                    logger.info(
                        "plants %s: trip %s %s at t=%.2f min: %s",
                        np.flatnonzero(rows).tolist(),
                        tr.tag,
                        tr.side.value,
                        t,
                        tr.action,
                    )
        a = self._alarm_values(x, t)
        on = (a - self._alarm_limits) * self._alarm_sign > 0.0
        since = self.alarm_since
        since[~on] = np.nan
        since[on & np.isnan(since)] = t

    # ----- operator actions ---------------------------------------------------------
    def mode(self, controller: str) -> NDArray[np.str_]:
        auto = self._auto(controller)
        return np.where(auto, Mode.AUTO.value, Mode.MAN.value)

    def _loop(self, controller: str) -> Loop:
        loop = LOOPS_BY_CONTROLLER.get(controller)
        if loop is None:
            valid = ", ".join(CONTROLLERS)
            raise SetpointError(f"unknown controller {controller!r}; valid: {valid}")
        return loop

    def _auto(self, controller: str) -> BoolArray:
        auto: BoolArray = getattr(self.inputs, self._loop(controller).auto)
        return auto

    def set_mode(self, controller: str, mode: Mode | str, plants: ArrayLike | None = None) -> None:
        """Switch ``controller`` to AUTO or MAN (bumpless: MAN starts from the current output)."""
        try:
            m = Mode(mode)
        except ValueError:
            raise SetpointError(f"{controller}: mode must be AUTO or MAN, got {mode!r}") from None
        loop = self._loop(controller)
        auto = self._auto(controller)
        idx = slice(None) if plants is None else np.asarray(plants)
        if m is Mode.MAN:
            man = getattr(self.inputs, loop.manual)
            going_manual = auto[idx].copy()
            sel = np.arange(self.n)[idx][going_manual]
            man[sel] = self.x[sel, S[loop.output]]
        auto[idx] = m is Mode.AUTO

    def set(self, tag: str, value: ArrayLike, plants: ArrayLike | None = None) -> None:
        """Set an operator-settable tag (display unit); checks range and controller mode."""
        sig = SIGNALS_BY_TAG.get(tag)
        if sig is None or not sig.settable or sig.writes is None:
            settable = [s.tag for s in SETTABLE_SIGNALS]
            raise SetpointError(f"{tag!r} is not settable; settable tags: {', '.join(settable)}")
        assert sig.set_lo is not None and sig.set_hi is not None
        idx = slice(None) if plants is None else np.asarray(plants)
        v = np.broadcast_to(np.asarray(value, dtype=float), np.arange(self.n)[idx].shape)
        if not np.isfinite(v).all() or (v < sig.set_lo).any() or (v > sig.set_hi).any():
            raise SetpointError(
                f"{tag} = {np.asarray(value).tolist()} is outside its settable range "
                f"{sig.set_lo:g}..{sig.set_hi:g} {sig.unit}"
            )
        controller = sig.controller if sig.kind is SignalKind.OUTPUT else None
        if controller is not None and self._auto(controller)[idx].any():
            raise SetpointError(
                f"{tag}: {controller} is in AUTO; switch it to MAN before setting its output"
            )
        target = getattr(self.inputs, sig.writes)
        target[idx] = sig.scaling.to_internal(v, self.model.params.p_atm)

    # ----- readings -----------------------------------------------------------------
    def read(self, tags: Iterable[str] | None = None) -> dict[str, FloatArray]:
        """Readings in display units, arrays of shape (n,); all tags by default."""
        if tags is None:
            wanted: Sequence[Signal] = FEED_SECTION_SIGNALS
        else:
            names = list(tags)
            unknown = [t for t in names if t not in SIGNALS_BY_TAG]
            if unknown:
                raise KeyError(f"unknown tags {unknown}; valid tags: {', '.join(SIGNALS_BY_TAG)}")
            wanted = [SIGNALS_BY_TAG[t] for t in names]
        m, x, u, n = self.model, self.x, self.inputs, self.n
        p_atm = m.params.p_atm
        values: dict[Origin, Any] = {}

        def origin(o: Origin) -> Any:
            if o not in values:
                if o is Origin.TRANSMITTER:
                    values[o] = m.measured(x, self.dist, self.t)
                elif o is Origin.PROCESS:
                    values[o] = m.process_values(x, u, self.dist, self.t)
            return values[o]

        out: dict[str, FloatArray] = {}
        for sig in wanted:
            where = sig.read
            if where.origin is Origin.STATE:
                raw = x[:, S[where.name]]
            elif where.origin is Origin.INPUT:
                raw = getattr(u, where.name)
            else:
                raw = origin(where.origin)[where.name]
            shown = sig.scaling.to_display(raw, p_atm)
            out[sig.tag] = np.array(np.broadcast_to(shown, (n,)), dtype=np.float64)
        return out
