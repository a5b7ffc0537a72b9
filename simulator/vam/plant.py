"""A running whole VAM plant (or a batch of them): :class:`VamPlant`, registered as ``vam-plant``.

State per plant: W3's 246 model states (``layout``) followed by the 52 continuous controller
states of ``control`` (26 transmitter outputs, then 26 integral terms), ``X`` (n, 298); plus
what is discrete and not integrated: the controllers' sampled parts (analyser registers, set
points, modes, held outputs: ``control.ControllerState``), the warm starts of the column bubble
points and the separator flash (``model.Aux``), and a per-row catalyst-age offset.

One step of size ``dt`` (1 min by default) from time t (research note §5; control.py's recipe):

1. ``control.step(..., continuous=True)`` at the readings of time t: analysers (10-min sample
   and dead time), fixed loops, loop 5's set-point tracking, manual outputs;
2. ROS2 (``integrate``'s Rosenbrock W-method, gamma = 1 + 1/sqrt 2) on
   F(X) = [model.rhs(x, continuous_mv(z)) | continuous_rhs(z, readings)], with the stage
   matrix I - gamma h J of a forward-difference Jacobian (its structural non-zeros only,
   coloured by a sparsity pattern found once numerically) factorised as a block-diagonal
   sparse LU of the refreshed rows (``_Stages``) and REUSED while the row's state stays within
   ``jacobian_drift`` (0.1) of the state it was taken at (the largest change of a state in
   units of its normal magnitude ``_SCALE``), at most ``jacobian_every`` (120) steps [ours:
   on MAL03 at 1.2, 4 refreshes in 60 min and 1.7e-3 of an MV range off a 15-s fresh-Jacobian
   run, against 6 and 3.1e-3 refreshing every 10 steps; a plant at rest refreshes every 120
   steps: at 30, 60 or 120 the errors of MAL03, a set-point step and the base case over 60 min
   are the same to 3 digits, and 24 h at rest stay in every band (docs/simulator.md)]. It is
   refreshed early, per row, after a mode change, a malfunction's schedule event, a trip or a
   restore from a snapshot without Jacobians. A set value or a
   manual output written (the agent writes its elements every minute) keeps the Jacobian:
   they shift the PI laws and the held MVs, not dF/dX's structure, the W-method keeps its
   order for any J, and a set-point step with a Jacobian 0-9 steps old follows the reference
   as closely as with a fresh one (docs/simulator.md);
3. a row whose step is rejected (a non-finite state, a mole fraction, holdup or
   concentration more than ``_REJECT`` outside its physical range, or a local error estimate
   |X_ROS2 - X_ROS1| above ``_ERROR_TOL`` times the state's normal magnitude: the step left
   the region its Jacobian describes, e.g. a reactor running away on a loss of drum cooling
   or a decanter phase pumped dry) is redone alone in ``_SUBSTEPS`` sub-steps, each with a
   fresh Jacobian, split again if rejected again (at most ``_SUBSTEP_DEPTH`` levels; an
   unphysical shortest sub-step raises ``IntegrationError``) [ours];
4. levels saturate at the vessel limits (0..1 of the working volume between the level taps,
   W1 §4.2 p.874; ours: above the upper tap the vessel is full) and the small excursions an
   accepted step leaves are projected away (``model.physical_states``: mole fractions in
   [0, 1], holdups and concentrations >= 0), then the readings of t + dt (one more RHS call),
   trips and alarms. Readings saturate at their instrument spans (the signal table's lo..hi),
   as a 4-20 mA signal does; the controllers see the saturated readings too [ours].

Three RHS calls per step plus the Jacobian refreshes (and the sub-steps of rejected rows).
Every row is computed by the same row-independent operations whatever the batch (a rejected
row is redone on its own), so a batch row equals that plant run alone bit for bit, and the
same inputs give the same trajectory.

Malfunctions (``scenarios.VamMalfunction``) act through ``model.Disturbances``: at each step a
``scenarios.FaultSchedule`` of the batch captures what a frozen transmitter or a valve stuck
where it is keeps (``FaultMemory``, part of the state), gives the step's Disturbances and the
scenario's set-point moves; the Jacobian of a row is refreshed at its schedule's events.
Trips: W2 Control Requirements a) 1-3 and 11 (``signals``); the interlock (ours) shuts the
fresh O2 until ``clear_trips``.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, fields
from functools import cache
from typing import Any, NamedTuple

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
from opsynth.simulator.errors import InputError, IntegrationError, SetpointError
from opsynth.simulator.plants import LimitEvent
from opsynth.simulator.signals import Origin, Signal, SignalKind
from opsynth.simulator.vam import control as ctl
from opsynth.simulator.vam import integrate as ig
from opsynth.simulator.vam import layout as lay
from opsynth.simulator.vam import model, steady
from opsynth.simulator.vam.scenarios import FaultMemory, FaultSchedule, VamMalfunction
from opsynth.simulator.vam.signals import (
    ALARM_LIMITS,
    P_ATM_PSIA,
    SETTABLE_SIGNALS,
    SIGNALS_BY_TAG,
    TRIP_ACTION,
    TRIP_LIMITS,
    VAM_SIGNALS,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
Rows = Sequence[int] | NDArray[np.integer[Any]]

PLANT_ID = "vam-plant"
N_MODEL = lay.N_STATES
N_LOOPS = ctl.N_LOOPS
N_Z = ctl.N_CONTROLLER_STATES
N_STATES = N_MODEL + N_Z
LEVEL_STATES: tuple[int, ...] = (
    lay.VAPORIZER_LEVEL,
    lay.SEPARATOR_LEVEL,
    lay.ABSORBER_BASE_LEVEL,
    lay.COLUMN_BOTTOM_LEVEL,
    lay.DECANTER_ORGANIC_LEVEL,
    lay.DECANTER_AQUEOUS_LEVEL,
    lay.HAC_TANK_LEVEL,
)
"""Level states (fraction of the working volume), saturated to [0, 1] after each step."""
MODES = ("AUTO", "MAN")
# the columns of VamPlant.trip_since and VamPlant.alarm_since
_TRIP_COLUMNS = tuple(Limit(a.tag, "trip_hi", a.limit, TRIP_ACTION) for a in TRIP_LIMITS)
_ALARM_COLUMNS = tuple(Limit(a.tag, f"alarm_{a.side.value}", a.limit) for a in ALARM_LIMITS)

_TABLE = ctl.default_loop_table()
_CONT = ctl.continuous_loops(_TABLE)
STATE_NAMES: tuple[str, ...] = (
    lay.STATE_NAMES
    + tuple(f"{tag}.transmitter" for tag in _TABLE.tag)
    + tuple(f"{tag}.integral" for tag in _TABLE.tag)
)
"""Names of the 298 states: the model's (``layout``), then the controllers'."""
_SCALE = np.maximum(np.abs(np.concatenate([steady.STATES, np.full(N_Z, 1.0)])), 1e-3)
_LOOP_COLUMN = {tag: i for i, tag in enumerate(_TABLE.tag)}


class Readings(NamedTuple):
    """What the plant shows at one instant (model units), arrays with leading axis n."""

    measurements: FloatArray  # (n, 43) as transmitted (faults included)
    true_measurements: FloatArray  # (n, 43) the process values
    delivered_mv: FloatArray  # (n, 26) what the final elements deliver
    fresh_c2h4: FloatArray  # (n,)
    peak_temperature: FloatArray  # (n,)


def _rows_of(a: Any, idx: Any) -> Any:
    if a is None:
        return None
    return np.array(a[idx], copy=True)


def _tuple_rows(t: Any, idx: Any, frozen: bool = False) -> Any:
    """Rows ``idx`` of every array field of a NamedTuple (copies)."""
    take = batch.frozen if frozen else np.copy
    return type(t)(*(take(np.asarray(a)[idx]) for a in t))


def _tile_rows(a: Any, r: int) -> Any:
    if a is None or r == 1:
        return a
    arr = np.asarray(a)
    return np.tile(arr, (r,) + (1,) * (arr.ndim - 1))


def _dist_rows(d: model.Disturbances, idx: Any) -> model.Disturbances:
    return model.Disturbances(**{f.name: _rows_of(getattr(d, f.name), idx) for f in fields(d)})


def _dist_tile(d: model.Disturbances, r: int) -> model.Disturbances:
    if r == 1:
        return d
    return model.Disturbances(**{f.name: _tile_rows(getattr(d, f.name), r) for f in fields(d)})


@dataclass(frozen=True)
class VamSnapshot(TripRecord):
    """A batch of ``n`` whole plants at one instant, read-only.

    ``X`` (n, 298) the integrated states, ``control`` the controllers' discrete parts, ``aux``
    the warm starts, ``age`` each row's catalyst-age offset (min; rhs's time is t + age),
    ``readings`` what the plant showed, ``jacobian`` each row's stored Jacobian at its
    structural non-zeros (n, nnz of ``jacobian_pattern()``; None before the first step) and
    ``jac_age`` the steps since each row's Jacobian and ``jac_x`` (n, 298) the state it was
    taken at, so that a restored plant continues bit for bit as the original (its stage
    matrices are factorised again from these values).
    """

    t: float
    X: FloatArray
    control: ctl.ControllerState
    aux: model.Aux
    age: FloatArray
    readings: Readings
    jacobian: FloatArray | None
    jac_age: IntArray
    jac_x: FloatArray
    o2_cut: BoolArray
    memory: FaultMemory
    malfunctions: tuple[tuple[VamMalfunction, ...], ...]
    trip_since: FloatArray
    alarm_since: FloatArray

    def take(self, rows: Rows) -> VamSnapshot:
        """The snapshot of ``rows`` (repeats allowed), at the same time ``t``."""
        idx = row_index(rows, self.n)
        return VamSnapshot(
            self.t,
            batch.frozen(self.X[idx]),
            _tuple_rows(self.control, idx, frozen=True),
            _tuple_rows(self.aux, idx, frozen=True),
            batch.frozen(self.age[idx]),
            _tuple_rows(self.readings, idx, frozen=True),
            None if self.jacobian is None else batch.frozen(self.jacobian[idx]),
            batch.frozen(self.jac_age[idx]),
            batch.frozen(self.jac_x[idx]),
            batch.frozen(self.o2_cut[idx]),
            _tuple_rows(self.memory, idx, frozen=True),
            tuple(self.malfunctions[i] for i in idx),
            batch.frozen(self.trip_since[idx]),
            batch.frozen(self.alarm_since[idx]),
        )


def _initial(n: int) -> tuple[FloatArray, ctl.ControllerState, model.Aux]:
    """W3's steady state, controllers bumpless at the model's own readings there."""
    x = steady.states(n)
    u = steady.mvs(n)
    aux = model.initial_aux(x, u)
    res = model.rhs(x, u, model.Disturbances.none(n), aux, 0.0)
    cs = ctl.init_state(n, res.measurements, u, 0.0, _TABLE)
    return np.concatenate([x, ctl.pack(cs)], axis=1), cs, res.aux_next


@cache
def jacobian_pattern() -> ig.JacobianPattern:
    """Sparsity of dF/dX (298 x 298) and its column colouring, found once numerically.

    The union of the non-zeros of dense stacked forward-difference Jacobians at the initial
    state and at two points perturbed by 1e-3 relative (``integrate.sparsity_from_samples``'s
    method, one stacked call per probe), plus the diagonal. An entry the probes miss only makes
    the W-method's Jacobian approximate (ROS2 keeps order 2 for any J). The sparse LU's
    layout (its COLAMD column order) is computed here too, once per process.
    """
    X0, cs, aux = _initial(1)
    d = model.Disturbances.none(1)
    rng = np.random.default_rng(0)
    found = np.eye(N_STATES, dtype=bool)
    for k in range(3):
        Xk = X0 if k == 0 else X0 * (1.0 + 1e-3 * rng.standard_normal(X0.shape))
        f = _make_rhs(cs, d, aux, np.zeros(1), np.zeros(1, dtype=bool))
        jac = ig.fd_jacobian(f, Xk, scale=_SCALE, stack=True)
        found |= (jac[0] != 0.0) & np.isfinite(jac[0])
    pattern = ig.JacobianPattern.from_sparsity(found)
    ig.sparse_stage_matrix(np.zeros((1, int(found.sum()))), pattern, 1.0)  # the LU's layout
    return pattern


def _make_rhs(
    cs: ctl.ControllerState,
    d: model.Disturbances,
    aux: model.Aux,
    time: FloatArray,
    o2_cut: BoolArray,
    keep: list[Any] | None = None,
) -> Callable[[FloatArray], FloatArray]:
    """F(X) for rows of X that are ``r`` stacked copies of the n plants these arguments
    describe (the stacked FD Jacobian calls it with r = number of colours)."""
    n = time.shape[0]

    def f(X: FloatArray) -> FloatArray:
        if X.shape[0] == 1:
            # The model's absorber and FEHE lag round differently for one row than for a
            # batch (1 ulp, numpy's size-1 paths): a single plant is evaluated as two copies so
            # that a row gives the same bits alone and in any batch.
            out = f(np.concatenate([X, X]))[:1]
            if keep is not None:
                keep[-1] = _first_row(keep[-1])
            return out
        r = X.shape[0] // n
        cs_r = cs if r == 1 else ctl.ControllerState(*(_tile_rows(a, r) for a in cs))
        z = X[:, N_MODEL:]
        mv = ctl.continuous_mv(z, cs_r, _TABLE)
        mv[:, 0] = np.where(_tile_rows(o2_cut, r), 0.0, mv[:, 0])
        res = _transmitted(
            model.rhs(
                X[:, :N_MODEL],
                mv,
                _dist_tile(d, r),
                model.Aux(*(_tile_rows(a, r) for a in aux)),
                _tile_rows(time, r),
                dedupe=r > 2,  # the FD colours; not the two copies of a single row
            )
        )
        dz = ctl.continuous_rhs(z, res.measurements, cs_r, _TABLE)
        if keep is not None:
            keep.append(res)
        return np.concatenate([res.dx, dz], axis=1)

    return f


_FD_ROWS = 4096
"""Rows per stacked RHS call of the FD Jacobian: the more colours of a plant share a call, the
more copies ``model.rhs(dedupe=True)`` evaluates its reactor and column for once. Measured on
a loaded 2-core machine (CPU s per Jacobian): n = 1,024: 6.7 at 1,024 rows, 5.1 at 4,096 and
8,192; n = 64: 0.30, 0.27, 0.28."""
_REJECT = 1e-2
"""A step is rejected where a mole fraction leaves [0, 1] (or a holdup or concentration
falls below 0) by more than this ..."""
_ERROR_TOL = 1.0
"""... or where its local error estimate exceeds this many times a state's normal magnitude
(``_SCALE``): the step left the region its (reused) Jacobian describes. With 1, every
scenario at its default parameters runs without a sub-step [ours]."""
_SUBSTEPS = 4
"""A rejected step is redone in this many sub-steps, each with a fresh Jacobian [ours] ..."""
_SUBSTEP_DEPTH = 3
"""... and a rejected sub-step split again, this many levels in all (h / 64 at 1-min steps);
the shortest sub-steps are accepted if physical whatever their error estimate."""


def _ros2(
    f: Callable[[FloatArray], FloatArray],
    X: FloatArray,
    f0: FloatArray,
    solve: Callable[[FloatArray], FloatArray],
    h: float,
) -> tuple[FloatArray, FloatArray]:
    """One ROS2 step from X (f0 = f(X), ``solve(b)`` = (I - gamma h J)^-1 b), non-finite where
    the second stage is, and each row's local error estimate: the largest |X_new - X_ROS1| =
    h |k1 + k2| / 2 (the embedded first-order solution X + h k1) in units of the states'
    magnitudes."""
    k1 = solve(f0)
    f1 = f(X + h * k1)
    with np.errstate(invalid="ignore"):
        k2 = solve(f1 - 2.0 * k1)
    out: FloatArray = X + (1.5 * h) * k1 + (0.5 * h) * k2
    with np.errstate(invalid="ignore"):
        err = np.max(np.abs((0.5 * h) * (k1 + k2)) / _SCALE, axis=1)
    return out, np.where(np.isfinite(err), err, np.inf)


def _factorise(values: FloatArray, h: float, what: str) -> ig.StageMatrix:
    """The rows' stage matrices I - gamma h J from Jacobian values (r, nnz), as one
    block-diagonal SuperLU (``integrate.sparse_stage_matrix``); ``what`` names the rows in
    the error of a singular matrix."""
    try:
        return ig.sparse_stage_matrix(values, jacobian_pattern(), h)
    except IntegrationError as err:
        raise IntegrationError(f"{PLANT_ID} {what}: {err}") from err


def _lu_solve(stage: ig.StageMatrix, rhs: FloatArray) -> FloatArray:
    """(I - gamma h J)^-1 rhs for the rows of ``stage`` (rhs (r, m)); a non-finite rhs row
    gives a non-finite answer in that row only (the blocks are factorised apart)."""
    assert stage.lu is not None and stage.perm is not None
    y = np.asarray(stage.lu.solve(np.ascontiguousarray(rhs).reshape(-1)), dtype=np.float64)
    out = np.empty_like(rhs)
    out[:, stage.perm] = y.reshape(rhs.shape)
    return out


class _Stages:
    """The batch's ROS2 stage matrices, factorised in cohorts: each refresh factorises only
    the rows it refreshes (one block-diagonal SuperLU, ``_factorise``) and each row is solved
    with the cohort that factorised it last. A row's factors depend on its Jacobian values and
    h only, so the cohorts never change a bit of the answer. With more than ``MAX_COHORTS``
    alive (rows refreshed or restored at many different steps), the smallest ones are merged:
    their remaining rows factorised again as one cohort from the stored values."""

    MAX_COHORTS = 6

    def __init__(self, n: int, h: float) -> None:
        self.n, self.h = n, h
        self.values: FloatArray | None = None
        """(n, nnz) each row's Jacobian values (read-only; copy on write: snapshots share it)."""
        self._owner = np.full(n, -1, dtype=np.int64)
        self._cohorts: list[tuple[IntArray, ig.StageMatrix]] = []

    def set(self, rows: IntArray, values: FloatArray, what: str) -> None:
        """New Jacobian values (len(rows), nnz) for ``rows`` (distinct), factorised now."""
        stage = _factorise(values, self.h, what)
        full = np.zeros((self.n, values.shape[1])) if self.values is None else self.values.copy()
        full[rows] = values
        full.flags.writeable = False
        self.values = full
        self._add(np.asarray(rows, dtype=np.int64), stage)
        live = self._live()
        if len(live) > self.MAX_COHORTS:
            sizes = {k: int(np.sum(self._owner == k)) for k in live}
            small = sorted(live, key=lambda k: (sizes[k], k))[: len(live) - self.MAX_COHORTS + 1]
            merged = np.flatnonzero(np.isin(self._owner, small))
            self._add(merged, _factorise(self.values[merged], self.h, "(merged cohorts)"))

    def _live(self) -> list[int]:
        return sorted(set(self._owner[self._owner >= 0].tolist()))

    def _add(self, rows: IntArray, stage: ig.StageMatrix) -> None:
        self._cohorts.append((rows, stage))
        self._owner[rows] = len(self._cohorts) - 1
        live = self._live()  # drop the cohorts that own no row any more
        renumber = np.full(len(self._cohorts), -1, dtype=np.int64)
        renumber[live] = np.arange(len(live))
        self._cohorts = [self._cohorts[k] for k in live]
        self._owner = np.where(self._owner >= 0, renumber[np.maximum(self._owner, 0)], -1)

    def solve(self, rhs: FloatArray) -> FloatArray:
        """(I - gamma h J)^-1 rhs (n, m), each row with its own factors."""
        out = np.empty_like(rhs)
        for k, (rows, stage) in enumerate(self._cohorts):
            mine = self._owner[rows] == k
            if mine.all():
                out[rows] = _lu_solve(stage, rhs[rows])
            else:
                out[rows[mine]] = _lu_solve(stage, rhs[rows])[mine]
        return out


def _unphysical(X: FloatArray) -> BoolArray:
    """Rows with a non-finite state, or a composition, holdup or concentration far outside its
    physical range (``_REJECT``)."""
    finite = np.isfinite(X).all(axis=1)
    m = np.where(np.isfinite(X[:, :N_MODEL]), X[:, :N_MODEL], 0.0)
    far = (np.abs(model.physical_states(m) - m) > _REJECT).any(axis=1)
    out: BoolArray = np.asarray(~finite | far, dtype=np.bool_)
    return out


def _rejected(X: FloatArray, err: FloatArray) -> BoolArray:
    """Rows whose step must be redone: unphysical (``_unphysical``) or with a local error
    estimate above ``_ERROR_TOL``."""
    out: BoolArray = np.asarray(_unphysical(X) | (err > _ERROR_TOL), dtype=np.bool_)
    return out


def _physical(X: FloatArray) -> FloatArray:
    """Levels saturated at the vessel limits, compositions, holdups and concentrations
    projected onto their physical ranges (``model.physical_states``)."""
    out = X.copy()
    out[:, :N_MODEL] = model.physical_states(X[:, :N_MODEL])
    out[:, LEVEL_STATES] = np.clip(out[:, LEVEL_STATES], 0.0, 1.0)
    return out


def _rows_args(args: tuple[Any, ...], rows: IntArray) -> tuple[Any, ...]:
    cs, d, aux, time, o2 = args
    return (
        _tuple_rows(cs, rows),
        _dist_rows(d, rows),
        _tuple_rows(aux, rows),
        time[rows],
        o2[rows],
    )


def _spans() -> tuple[FloatArray, FloatArray]:
    lo = np.full(lay.N_MEASUREMENTS, -np.inf)
    hi = np.full(lay.N_MEASUREMENTS, np.inf)
    for sig in VAM_SIGNALS:
        if sig.read.origin is Origin.TRANSMITTER and sig.read.name in lay.MEASUREMENT_INDEX:
            i = lay.MEASUREMENT_INDEX[sig.read.name]
            a, b = (float(sig.scaling.to_internal(v, P_ATM_PSIA)) for v in (sig.lo, sig.hi))
            lo[i], hi[i] = min(a, b), max(a, b)
    return lo, hi


_SPAN_LO, _SPAN_HI = _spans()
"""Each measurement's instrument span (the signal table's lo..hi) in model units."""


def _transmitted(res: model.ModelResult) -> model.ModelResult:
    """The readings as the instruments send them: saturated at their spans, as a 4-20 mA
    signal is (the controllers and the operator see these; the process values stay in
    ``true_measurements``) [ours]."""
    return res._replace(measurements=np.clip(res.measurements, _SPAN_LO, _SPAN_HI))


def _first_row(res: model.ModelResult) -> model.ModelResult:
    parts: list[Any] = [
        type(v)(*(a[:1] for a in v)) if isinstance(v, tuple) else v[:1] for v in res
    ]
    return model.ModelResult(*parts)


def _readings(res: model.ModelResult) -> Readings:
    return Readings(
        res.measurements,
        res.true_measurements,
        res.delivered_mv,
        res.fresh_c2h4,
        res.reactor_peak_temperature,
    )


class VamPlant(Trips):
    """``n`` whole VAM plants stepped together (n = 1 for a single plant).

    ``malfunctions``: one sequence of ``VamMalfunction`` for every plant or one per plant
    (onsets in the plant's time). ``dt`` is the
    integration step (min); ``advance`` takes whole multiples of it. A row's Jacobian is
    reused while no state has moved more than ``jacobian_drift`` times its normal magnitude
    since it was taken, for at most ``jacobian_every`` steps. Readings and set values
    are in the signal table's display units (``opsynth.simulator.vam.signals``).
    """

    def __init__(
        self,
        n: int = 1,
        malfunctions: Sequence[VamMalfunction] | Sequence[Sequence[VamMalfunction]] = (),
        *,
        dt: float = 1.0,
        jacobian_every: int = 120,
        jacobian_drift: float = 0.1,
    ) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0 min, got {dt}")
        if jacobian_every < 1:
            raise ValueError(f"jacobian_every must be >= 1, got {jacobian_every}")
        if not jacobian_drift > 0:
            raise ValueError(f"jacobian_drift must be > 0, got {jacobian_drift}")
        self.n = n
        self.t = 0.0
        self._dt = float(dt)
        self.jacobian_every = int(jacobian_every)
        self.jacobian_drift = float(jacobian_drift)
        self.X, self.control, self.aux = _initial(n)
        self.age = np.zeros(n)
        self.o2_cut = np.zeros(n, dtype=bool)
        self._stages = _Stages(n, self._dt)
        self.jac_age = np.full(n, -1, dtype=np.int64)  # -1: stale, refresh at the next step
        self.jac_x = np.zeros((n, N_STATES))  # each row's state where its Jacobian was taken
        self.memory = FaultMemory.empty(n)
        self._set_malfunctions(self._per_plant(malfunctions, n))
        self.trip_since = np.full((n, len(TRIP_LIMITS)), np.nan)
        self.alarm_since = np.full((n, len(ALARM_LIMITS)), np.nan)
        self._trip_limit = np.array(
            [
                float(SIGNALS_BY_TAG[a.tag].scaling.to_internal(a.limit, P_ATM_PSIA))
                for a in TRIP_LIMITS
            ]
        )
        self._alarm_limit = np.array(
            [
                float(SIGNALS_BY_TAG[a.tag].scaling.to_internal(a.limit, P_ATM_PSIA))
                for a in ALARM_LIMITS
            ]
        )
        self._alarm_sign = np.array([1.0 if a.side.value == "hi" else -1.0 for a in ALARM_LIMITS])
        self.readings = self._evaluate()

    # ----- protocol properties --------------------------------------------------------
    @property
    def dt(self) -> float:
        """The integration step, minutes."""
        return self._dt

    @property
    def state(self) -> FloatArray:
        """(n, 298): the 246 model states then the 52 controller states (``STATE_NAMES``)."""
        return self.X

    # ----- malfunctions -----------------------------------------------------------------
    @staticmethod
    def _per_plant(malfunctions: Sequence[Any], n: int) -> list[tuple[VamMalfunction, ...]]:
        if malfunctions and not isinstance(malfunctions[0], VamMalfunction):
            lists = [tuple(m) for m in malfunctions]
            if len(lists) != n:
                raise ValueError(f"{len(lists)} malfunction lists for {n} plants")
        else:
            lists = [tuple(malfunctions)] * n
        for ms in lists:
            for m in ms:
                if not isinstance(m, VamMalfunction):
                    raise InputError(f"{PLANT_ID}: {m!r} is not a VamMalfunction")
        return lists

    def _set_malfunctions(self, per_plant: Sequence[tuple[VamMalfunction, ...]]) -> None:
        self._malfunctions = tuple(per_plant)
        self._schedule = FaultSchedule.build(self._malfunctions)
        self._events = [
            np.array(FaultSchedule.build([ms]).events(), dtype=np.float64)
            for ms in self._malfunctions
        ]
        self._passed = self._events_passed(self.t)

    def _events_passed(self, t: float) -> IntArray:
        """Per row, how many of its schedule's event times are at or before t."""
        return np.array([int(np.sum(ev <= t)) for ev in self._events], dtype=np.int64)

    @property
    def malfunctions(self) -> tuple[tuple[Any, ...], ...]:
        """Every plant's malfunctions, onsets in the plant's time (minutes)."""
        return self._malfunctions

    def set_malfunctions(
        self,
        malfunctions: Sequence[VamMalfunction] | Sequence[Sequence[VamMalfunction]],
        plants: Rows | None = None,
    ) -> None:
        """Replace the malfunctions of ``plants`` (all by default): one sequence for every
        selected row or one per selected row; the other rows and the state are untouched."""
        rows = (
            list(range(self.n))
            if plants is None
            else np.asarray(plants, dtype=np.int64).reshape(-1).tolist()
        )
        if any(not 0 <= i < self.n for i in rows) or len(set(rows)) != len(rows):
            raise IndexError(f"plants {rows} must be distinct rows of 0..{self.n - 1}")
        lists = self._per_plant(malfunctions, len(rows))
        per_plant = list(self._malfunctions)
        for i, ms in zip(rows, lists, strict=True):
            per_plant[i] = ms
        self._set_malfunctions(per_plant)
        empty = FaultMemory.empty(len(rows))
        self.memory = FaultMemory(
            *(self._put(m, np.asarray(rows), e) for m, e in zip(self.memory, empty, strict=True))
        )
        self.jac_age[rows] = -1
        self.readings = self._evaluate()  # what the new malfunctions make the plant read now

    def _disturbances(self, t: float) -> model.Disturbances:
        if not any(self._malfunctions):
            return model.Disturbances.none(self.n)
        return self._schedule.disturbances(t, self.memory)

    # ----- integration ------------------------------------------------------------------
    def _evaluate(self) -> Readings:
        keep: list[model.ModelResult] = []
        f = _make_rhs(
            self.control, self._disturbances(self.t), self.aux, self.t + self.age, self.o2_cut, keep
        )
        f(self.X)
        return _readings(keep[0])

    def _refresh(self, rows: IntArray, f0: FloatArray, args: tuple[Any, ...]) -> None:
        """New Jacobians (their structural non-zeros, by coloured forward differences in
        stacked calls) and stage-matrix factors for ``rows``."""
        sub = _make_rhs(*_rows_args(args, rows))
        values = ig.fd_jacobian_values(
            sub,
            self.X[rows],
            jacobian_pattern(),
            f0[rows],
            scale=_SCALE,
            stack=True,
            max_rows=_FD_ROWS,
        )
        self._stages.set(rows, values, f"at t = {self.t:g} min, rows {rows.tolist()}")
        self.jac_age[rows] = 0
        self.jac_x[rows] = self.X[rows]

    def _check(self, a: FloatArray, what: str) -> None:
        ok = np.isfinite(a)
        if ok.all():
            return
        bad = np.argwhere(~ok)
        plants = sorted({int(i) for i in bad[:, 0]})[:10]
        names = [STATE_NAMES[j] for j in sorted({int(j) for j in bad[:, 1]})[:8]]
        raise IntegrationError(
            f"{PLANT_ID}: non-finite {what} in the step from t = {self.t:g} min: plants "
            f"{plants}, states {names}{' ...' if bad.shape[0] > 8 else ''}"
        )

    def _step(self) -> None:
        h, t, n = self._dt, self.t, self.n
        cs = self.control
        if any(self._malfunctions):
            r = self.readings
            self.memory = self._schedule.capture(t, r.measurements, r.delivered_mv, self.memory)
            for move in self._schedule.setpoints(t):
                cs = ctl.set_setpoint(cs, move.loop, move.value, move.plants, _TABLE)
        cs, _ = ctl.step(cs, self.readings.measurements, t, h, _TABLE, continuous=True)
        X = self.X
        man = _CONT[None, :] & (cs.mode == ctl.MANUAL)
        if man.any():  # integrated loops in MAN: their integral follows the bumpless value
            X = X.copy()
            X[:, N_MODEL + N_LOOPS :] = np.where(man, cs.integral, X[:, N_MODEL + N_LOOPS :])
        passed = self._events_passed(t)
        self.jac_age[passed != self._passed] = -1
        self._passed = passed
        d = self._disturbances(t)
        time = t + self.age
        args = (cs, d, self.aux, time, self.o2_cut.copy())
        f = _make_rhs(*args)
        self.X, self.control = X, cs
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            f0 = f(X)
            self._check(f0, "derivative")
            moved = np.max(np.abs(X - self.jac_x) / _SCALE, axis=1)
            due = np.flatnonzero(
                (self.jac_age < 0)
                | (self.jac_age >= self.jacobian_every)
                | (moved > self.jacobian_drift)
            )
            if due.size:
                self._refresh(due, f0, args)
            X_new, error = _ros2(f, X, f0, self._stages.solve, h)
            bad = np.flatnonzero(_rejected(X_new, error))
            if bad.size:  # those rows again in shorter steps, each with a fresh Jacobian
                X_new[bad] = self._substeps(bad, X[bad], _rows_args(args, bad), h, _SUBSTEP_DEPTH)
                self.jac_age[bad] = -1
            self._check(X_new, "state")
        X_new = _physical(X_new)
        self.jac_age += 1
        self.X = X_new
        self.control = ctl.unpack(cs, X_new[:, N_MODEL:], _TABLE)
        self.t = t + h
        keep: list[model.ModelResult] = []
        _make_rhs(self.control, d, self.aux, self.t + self.age, self.o2_cut, keep)(X_new)
        res = keep[0]
        self.aux = res.aux_next
        self.readings = _readings(res)
        self._judge(n)

    def _substeps(
        self, plants: IntArray, X: FloatArray, args: tuple[Any, ...], h: float, depth: int
    ) -> FloatArray:
        """Plants ``plants`` (states X, step arguments ``args`` already taken at their rows)
        integrated over h in ``_SUBSTEPS`` steps, each with a fresh Jacobian; a sub-step
        rejected again is split again, ``depth`` levels in all."""
        f = _make_rhs(*args)
        hs = h / _SUBSTEPS
        for _ in range(_SUBSTEPS):
            f0 = f(X)
            self._check(f0, "derivative (sub-step)")
            values = ig.fd_jacobian_values(
                f, X, jacobian_pattern(), f0, scale=_SCALE, stack=True, max_rows=_FD_ROWS
            )
            stage = _factorise(values, hs, f"at t = {self.t:g} min, plants {plants.tolist()}")
            X_next, error = _ros2(f, X, f0, functools.partial(_lu_solve, stage), hs)
            if depth <= 1:  # the shortest sub-step: accepted if physical, whatever its error
                lost = np.flatnonzero(_unphysical(X_next))
                if lost.size:
                    raise IntegrationError(
                        f"{PLANT_ID}: the step from t = {self.t:g} min leaves the physical "
                        f"states even in steps of {hs:g} min: plants {plants[lost].tolist()}"
                    )
            again = np.flatnonzero(_rejected(X_next, error)) if depth > 1 else np.array([], np.intp)
            if again.size:
                X_next[again] = self._substeps(
                    plants[again], X[again], _rows_args(args, again), hs, depth - 1
                )
            X = _physical(X_next)
        return X

    def advance(self, minutes: float) -> None:
        """Run ``minutes`` of simulation time (a whole number of steps ``dt``; 0 does nothing)."""
        if isinstance(minutes, bool) or not isinstance(minutes, numbers.Real):
            raise InputError(f"advance: minutes must be a number, got {minutes!r}")
        if not math.isfinite(minutes) or minutes < 0:
            raise InputError(f"advance: minutes must be finite and >= 0, got {minutes!r}")
        steps = round(minutes / self._dt)
        if abs(steps * self._dt - minutes) > 1e-9:
            raise InputError(f"advance: minutes={minutes} is not a multiple of dt={self._dt} min")
        for _ in range(steps):
            self._step()

    # ----- limits -----------------------------------------------------------------------
    def _trip_values(self) -> FloatArray:
        r = self.readings
        cols = [
            r.peak_temperature
            if a.tag == "TI140.PEAK"
            else r.true_measurements[:, lay.MEASUREMENT_INDEX[a.tag]]
            for a in TRIP_LIMITS
        ]
        return np.stack(cols, axis=1)

    def _judge(self, n: int) -> None:
        new = (self._trip_values() > self._trip_limit) & np.isnan(self.trip_since)
        if new.any():
            self.trip_since[new] = self.t
            fired = new.any(axis=1)
            self.o2_cut |= fired
            self.jac_age[fired] = -1
        meas = self.readings.measurements
        a = np.stack([meas[:, lay.MEASUREMENT_INDEX[al.tag]] for al in ALARM_LIMITS], axis=1)
        on = (a - self._alarm_limit) * self._alarm_sign > 0.0
        self.alarm_since[~on] = np.nan
        self.alarm_since[on & np.isnan(self.alarm_since)] = self.t

    def trips(self) -> tuple[LimitEvent, ...]:
        """Every trip that has fired (its interlock still holds), by plant row."""
        return limit_events(self.trip_since, _TRIP_COLUMNS)

    def alarms(self) -> tuple[LimitEvent, ...]:
        """Every alarm active now (the reading beyond its limit after the last step)."""
        return limit_events(self.alarm_since, _ALARM_COLUMNS)

    def clear_trips(self, rows: Rows | None = None) -> None:
        """Reset the trips of ``rows`` (all by default): the interlock lets the O2 in again."""
        idx = slice(None) if rows is None else np.asarray(rows, dtype=np.int64)
        self.trip_since[idx] = np.nan
        self.o2_cut[idx] = False
        self.jac_age[idx] = -1

    # ----- snapshot and restore ---------------------------------------------------------
    def snapshot(self, rows: Rows | None = None) -> VamSnapshot:
        """A read-only copy of the whole batch, or of ``rows`` (repeats allowed)."""
        snap = VamSnapshot(
            self.t,
            batch.frozen(self.X),
            _tuple_rows(self.control, slice(None), frozen=True),
            _tuple_rows(self.aux, slice(None), frozen=True),
            batch.frozen(self.age),
            _tuple_rows(self.readings, slice(None), frozen=True),
            self._stages.values,
            batch.frozen(self.jac_age),
            batch.frozen(self.jac_x),
            batch.frozen(self.o2_cut),
            _tuple_rows(self.memory, slice(None), frozen=True),
            self._malfunctions,
            batch.frozen(self.trip_since),
            batch.frozen(self.alarm_since),
        )
        return snap if rows is None else snap.take(rows)

    def restore(self, snapshot: VamSnapshot, rows: Rows | None = None) -> None:
        """Put ``snapshot`` back: the whole batch (time, size, everything), or its plants into
        ``rows`` (the plant's time stays; the restored rows' malfunction onsets, trip times,
        controller clocks and catalyst age are shifted by the difference of the times, so each
        continues exactly as its snapshot would)."""
        s = snapshot
        if rows is None:
            self.n, self.t = s.n, s.t
            self.X = np.array(s.X, copy=True)
            self.control = _tuple_rows(s.control, slice(None))
            self.aux = _tuple_rows(s.aux, slice(None))
            self.age = np.array(s.age, copy=True)
            self.readings = _tuple_rows(s.readings, slice(None))
            self.jac_age = np.array(s.jac_age, copy=True)
            self.jac_x = np.array(s.jac_x, copy=True)
            self._stages = _Stages(s.n, self._dt)
            valid = np.flatnonzero(self.jac_age >= 0)
            if s.jacobian is not None and valid.size:
                self._stages.set(valid, s.jacobian[valid], "restored")
            self.o2_cut = np.array(s.o2_cut, copy=True)
            self.memory = _tuple_rows(s.memory, slice(None))
            self.trip_since = np.array(s.trip_since, copy=True)
            self.alarm_since = np.array(s.alarm_since, copy=True)
            self._set_malfunctions(s.malfunctions)
            return
        idx = batch.restore_index(rows, s.n, self.n)
        if len(idx) == 0:
            return
        shift = self.t - s.t
        self.X[idx] = s.X
        clocks = {"next_tx", "last_tx", "next_scan", "last_scan"}
        parts = {}
        for name in ctl.ControllerState._fields:
            mine = np.array(getattr(self.control, name), copy=True)
            theirs = np.asarray(getattr(s.control, name))
            mine[idx] = theirs + shift if name in clocks else theirs
            parts[name] = mine
        self.control = ctl.ControllerState(**parts)
        self.aux = model.Aux(*(self._put(a, idx, b) for a, b in zip(self.aux, s.aux, strict=True)))
        self.readings = Readings(
            *(self._put(a, idx, b) for a, b in zip(self.readings, s.readings, strict=True))
        )
        self.age[idx] = s.age - shift
        self.jac_age[idx] = -1 if s.jacobian is None else s.jac_age
        self.jac_x[idx] = s.jac_x
        valid = np.flatnonzero(self.jac_age[idx] >= 0)
        if s.jacobian is not None and valid.size:
            self._stages.set(idx[valid], s.jacobian[valid], "restored")
        self.o2_cut[idx] = s.o2_cut
        self.memory = FaultMemory(
            *(self._put(a, idx, b) for a, b in zip(self.memory, s.memory, strict=True))
        )
        self.trip_since[idx] = s.trip_since + shift
        self.alarm_since[idx] = s.alarm_since + shift
        per_plant = list(self._malfunctions)
        for j, i in enumerate(idx.tolist()):
            per_plant[i] = batch.shift_onsets(s.malfunctions[j], shift)
        self._set_malfunctions(per_plant)

    @staticmethod
    def _put(mine: FloatArray, idx: IntArray, theirs: FloatArray) -> FloatArray:
        out = np.array(mine, copy=True)
        out[idx] = theirs
        return out

    # ----- operator actions -------------------------------------------------------------
    def _column(self, controller: str) -> int:
        col = _LOOP_COLUMN.get(controller)
        if col is None:
            raise SetpointError(
                f"unknown controller {controller!r}; valid: {', '.join(_TABLE.tag)}"
            )
        return col

    def _rows(self, plants: ArrayLike | None) -> IntArray:
        if plants is None:
            return np.arange(self.n)
        idx = np.arange(self.n)[np.asarray(plants)]
        return np.asarray(idx, dtype=np.int64).reshape(-1)

    def mode(self, controller: str) -> NDArray[np.str_]:
        """Each plant's mode of ``controller``: 'AUTO' or 'MAN', shape (n,)."""
        col = self._column(controller)
        return np.where(self.control.mode[:, col] == ctl.AUTO, "AUTO", "MAN")

    def set_mode(self, controller: str, mode: Any, plants: ArrayLike | None = None) -> None:
        """Switch ``controller`` to AUTO or MAN (bumpless: MAN holds the current output; the
        return to AUTO starts from it, the integral having tracked it)."""
        if mode not in MODES:
            raise SetpointError(f"{controller}: mode must be AUTO or MAN, got {mode!r}")
        col = self._column(controller)
        rows = self._rows(plants)
        code = ctl.AUTO if mode == "AUTO" else ctl.MANUAL
        was_manual = self.control.mode[rows, col] == ctl.MANUAL
        self.control = ctl.set_mode(self.control, col + 1, code, rows, table=_TABLE)
        back = rows[was_manual]
        if code == ctl.AUTO and _CONT[col] and back.size:
            # Bumpless: the integral that gives the held output at the current reading.
            T = _TABLE
            y = self.X[back, N_MODEL + col]
            e = (self.control.setpoint[back, col] - T.y_lo[col]) / (T.y_hi[col] - T.y_lo[col]) - y
            held = (self.control.output[back, col] - T.u_lo[col]) / (T.u_hi[col] - T.u_lo[col])
            integral = held - T.kc[col] * T.act[col] * e
            self.X = self.X.copy()
            self.X[back, N_MODEL + N_LOOPS + col] = integral
            ig_ = self.control.integral.copy()
            ig_[back, col] = integral
            self.control = self.control._replace(integral=ig_)
        self.jac_age[rows] = -1

    def set(self, tag: str, value: ArrayLike, plants: ArrayLike | None = None) -> None:
        """Set a set value (any mode) or a controller output (in MAN), display units."""
        sig = SIGNALS_BY_TAG.get(tag)
        if sig is None or not sig.settable or sig.writes is None or sig.controller is None:
            raise SetpointError(
                f"{tag!r} is not settable; settable tags: "
                f"{', '.join(s.tag for s in SETTABLE_SIGNALS)}"
            )
        assert sig.set_lo is not None and sig.set_hi is not None
        rows = self._rows(plants)
        v = np.broadcast_to(np.asarray(value, dtype=np.float64), rows.shape)
        if not np.isfinite(v).all() or (v < sig.set_lo).any() or (v > sig.set_hi).any():
            raise SetpointError(
                f"{tag} = {np.asarray(value).tolist()} is outside its settable range "
                f"{sig.set_lo:g}..{sig.set_hi:g} {sig.unit}"
            )
        col = self._column(sig.controller)
        full = np.zeros(self.n)
        full[rows] = sig.scaling.to_internal(v, P_ATM_PSIA)
        if sig.kind is SignalKind.SETPOINT:
            self.control = ctl.set_setpoint(self.control, col + 1, full, rows, _TABLE)
        else:
            if (self.control.mode[rows, col] == ctl.AUTO).any():
                raise SetpointError(
                    f"{tag}: {sig.controller} is in AUTO; switch it to MAN before setting its "
                    "output"
                )
            self.control = ctl.set_mode(self.control, col + 1, ctl.MANUAL, rows, full, _TABLE)

    # ----- readings ---------------------------------------------------------------------
    def read(self, tags: Iterable[str] | None = None) -> dict[str, FloatArray]:
        """Readings in display units, arrays of shape (n,); all tags by default."""
        if tags is None:
            wanted: Sequence[Signal] = VAM_SIGNALS
        else:
            names = list(tags)
            unknown = [t for t in names if t not in SIGNALS_BY_TAG]
            if unknown:
                raise KeyError(f"unknown tags {unknown}; valid tags: {', '.join(SIGNALS_BY_TAG)}")
            wanted = [SIGNALS_BY_TAG[t] for t in names]
        r = self.readings
        mv: FloatArray | None = None
        out: dict[str, FloatArray] = {}
        for sig in wanted:
            origin, name = sig.read.origin, sig.read.name
            if origin is Origin.TRANSMITTER:
                raw = r.measurements[:, lay.MEASUREMENT_INDEX[name]]
            elif origin is Origin.INPUT:
                ctrl, field = name.rsplit(".", 1)
                col = _LOOP_COLUMN[ctrl]
                if field == "SV":
                    raw = self.control.setpoint[:, col]
                else:
                    if mv is None:
                        mv = ctl.continuous_mv(self.X[:, N_MODEL:], self.control, _TABLE)
                    raw = mv[:, _TABLE.mv_column[col]]
            elif name.startswith("true:"):
                raw = r.true_measurements[:, lay.MEASUREMENT_INDEX[name[5:]]]
            elif name.startswith("mv:"):
                raw = r.delivered_mv[:, int(name[3:])]
            elif name == "fresh_c2h4":
                raw = r.fresh_c2h4
            elif name == "reactor_peak_temperature":
                raw = r.peak_temperature
            else:  # pragma: no cover - the table is checked by the tests
                raise KeyError(f"{sig.tag}: no reading at {sig.read}")
            shown = sig.scaling.to_display(raw, P_ATM_PSIA)
            out[sig.tag] = np.array(np.broadcast_to(shown, (self.n,)), dtype=np.float64)
        return out
