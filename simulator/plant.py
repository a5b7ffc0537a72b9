"""A running feed section (or a batch of them): the state, what operators set, and readings.

:class:`Plant` owns simulation time (minutes since the start of the run, never the wall
clock), applies the malfunctions through the model's hooks, enforces the signal table's
settable ranges and the controller modes, and reports trips. Readings and settings are loops
over the signal table (``simulator.signals``), which says where each tag lives and how it
scales. :meth:`Plant.snapshot` and :meth:`Plant.restore` copy a whole batch, or some of its
rows, in and out: the public way to save a plant and to restart single rows of a batch.
"""

from __future__ import annotations

import logging
import math
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields, replace
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from opsynth.simulator.errors import InputError, SetpointError
from opsynth.simulator.feed_section import FeedSectionModel, Inputs, S
from opsynth.simulator.malfunctions import DisturbanceSet, Malfunction
from opsynth.simulator.signals import (
    CONTROLLERS,
    FEED_SECTION_SIGNALS,
    LOOPS_BY_CONTROLLER,
    SETTABLE_SIGNALS,
    SIGNALS_BY_TAG,
    Loop,
    Origin,
    Signal,
    SignalKind,
)

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Rows = Sequence[int] | NDArray[np.integer[Any]]


class Mode(StrEnum):
    AUTO = "AUTO"
    MAN = "MAN"


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    out = np.array(a, copy=True)
    out.flags.writeable = False
    return out


def _shift(malfunctions: Iterable[Malfunction], by: float) -> tuple[Malfunction, ...]:
    return tuple(replace(m, onset_min=m.onset_min + by) for m in malfunctions)


@dataclass(frozen=True)
class PlantSnapshot:
    """A batch of ``n`` plants at one instant, held as read-only copies.

    ``t`` is the plant's simulation time (minutes); ``x`` the state (n, N_STATES), which holds
    the controllers' integral terms and outputs; ``inputs`` the operator inputs and controller
    modes (arrays (n,)); ``malfunctions[i]`` plant i's malfunctions with onsets in the plant's
    time; ``tripped`` and ``trip_time`` (minutes, NaN if none) the trip record, shape (n,).
    """

    t: float
    x: FloatArray
    inputs: Inputs
    malfunctions: tuple[tuple[Malfunction, ...], ...]
    tripped: BoolArray
    trip_time: FloatArray

    @property
    def n(self) -> int:
        return len(self.malfunctions)

    def take(self, rows: Rows) -> PlantSnapshot:
        """The snapshot of ``rows`` (repeats allowed), at the same time ``t``."""
        idx = np.asarray(rows, dtype=np.int64).reshape(-1)
        if len(idx) and (idx.min() < -self.n or idx.max() >= self.n):
            raise IndexError(f"rows {idx.tolist()} out of range for a snapshot of {self.n} plants")
        return PlantSnapshot(
            self.t,
            _frozen(self.x[idx]),
            _inputs_rows(self.inputs, idx, frozen=True),
            tuple(self.malfunctions[i] for i in idx),
            _frozen(self.tripped[idx]),
            _frozen(self.trip_time[idx]),
        )


def _inputs_rows(inputs: Inputs, rows: Any, frozen: bool = False) -> Inputs:
    take = _frozen if frozen else np.copy
    return Inputs(**{f.name: take(getattr(inputs, f.name)[rows]) for f in fields(inputs)})


class Plant:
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
        self.tripped = np.zeros(n, dtype=bool)
        self.trip_time = np.full(n, np.nan)
        p_trip = SIGNALS_BY_TAG["V130.P"].trip_hi
        lvl = SIGNALS_BY_TAG["LC130.PV"]
        assert p_trip is not None and lvl.trip_lo is not None and lvl.trip_hi is not None
        self._trip_p = SIGNALS_BY_TAG["V130.P"].scaling.to_internal(p_trip, self.model.params.p_atm)
        self._trip_level = (lvl.trip_lo / 100.0, lvl.trip_hi / 100.0)

    def _set_malfunctions(self, per_plant: Sequence[tuple[Malfunction, ...]]) -> None:
        self._malfunctions = tuple(per_plant)
        self.dist = DisturbanceSet.build([list(m) for m in per_plant])

    @property
    def malfunctions(self) -> tuple[tuple[Malfunction, ...], ...]:
        """Every plant's malfunctions, onsets in the plant's time (minutes)."""
        return self._malfunctions

    # ----- snapshot and restore ---------------------------------------------------------
    def snapshot(self, rows: Rows | None = None) -> PlantSnapshot:
        """A read-only copy of the whole batch, or of ``rows`` (repeats allowed)."""
        snap = PlantSnapshot(
            self.t,
            _frozen(self.x),
            _inputs_rows(self.inputs, slice(None), frozen=True),
            self._malfunctions,
            _frozen(self.tripped),
            _frozen(self.trip_time),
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
            self.tripped = np.array(snapshot.tripped, copy=True)
            self.trip_time = np.array(snapshot.trip_time, copy=True)
            self._set_malfunctions(snapshot.malfunctions)
            return
        idx = np.asarray(rows, dtype=np.int64).reshape(-1)
        if len(idx) != snapshot.n:
            raise ValueError(f"{len(idx)} rows but a snapshot of {snapshot.n} plants")
        if len(idx) == 0:
            return
        if idx.min() < 0 or idx.max() >= self.n or len(set(idx.tolist())) != len(idx):
            raise IndexError(f"rows {idx.tolist()} must be distinct rows of 0..{self.n - 1}")
        shift = self.t - snapshot.t
        self.x[idx] = snapshot.x
        for f in fields(self.inputs):
            getattr(self.inputs, f.name)[idx] = getattr(snapshot.inputs, f.name)
        self.tripped[idx] = snapshot.tripped
        self.trip_time[idx] = snapshot.trip_time + shift
        per_plant = list(self._malfunctions)
        for j, i in enumerate(idx.tolist()):
            per_plant[i] = _shift(snapshot.malfunctions[j], shift)
        self._set_malfunctions(per_plant)

    def clear_trips(self, rows: Rows | None = None) -> None:
        """Forget the trip record of ``rows`` (all by default), e.g. when a new episode starts
        on them; the state is untouched."""
        idx = slice(None) if rows is None else np.asarray(rows, dtype=np.int64)
        self.tripped[idx] = False
        self.trip_time[idx] = np.nan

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
        lo, hi = self._trip_level
        cap = self.model.params.c_liquid * self.model.params.v_work
        per_minute = max(1, round(1.0 / dt))
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            for k in range(steps):
                x = model.step(x, u, dist, t)
                t = self.t + (k + 1) * dt
                p_hi = x[:, S.P] > self._trip_p
                trip = p_hi | (x[:, S.ML] < lo * cap) | (x[:, S.ML] > hi * cap)
                new = trip & ~self.tripped
                if new.any():
                    self.trip_time[new] = t
                    self.tripped |= new
                    logger.info("plants %s tripped at t=%.2f min", np.flatnonzero(new).tolist(), t)
                if (k + 1) % per_minute == 0 or k + 1 == steps:
                    model.check(x, t)
        self.x, self.t = x, t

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
                    values[o] = m.process_values(u, self.dist, self.t)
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
