"""Luyben's plant-wide control structure with Chen's tunings, transmitters and analysers.

The 26 loops of W2 Appendix 2 (p.16) as W3s (``scripts/test_VAcPlant.m``) implements them, read
from ``simulator/data/vam_plant/reference.json`` (``control_loops``; each entry carries its
source). Everything is batched over n plants: state arrays are (n, 26), one column per loop in
loop order 1..26; the MV vector handed to the plant is (n, 26) in MV order 1..26 (App. 1). The
two orders differ only for loops 13 and 15 (loop 13 drives MV 15, loop 15 drives MV 13; research
note §7).

The control law (W3 ``ccode/controller.c``, our own code from its equations)
---------------------------------------------------------------------------
Positional PI in scaled units. With the transmitter output y in [0, 1] of the CV span and the
set point scaled on the same span, e = (SP - lo_y)/(hi_y - lo_y) - y and

    u = Kc * act * (e + hc * e / Ti) + I,      u_c = clip(u, 0, 1),
    I <- I + hc * Kc * act * e / Ti + (u_c - u)          (anti-reset windup),
    MV = lo_u + u_c * (hi_u - lo_u),

where hc is the time since the loop last executed (1 s in W3s for most loops, 10 min for the
analyser loops; one integration step when the step is longer than the scan). For P-only loops
I is a fixed bias, and ``init_state`` sets it (for every loop) so that u equals the steady MV
at the steady measurement: I = (MV_ss - lo_u)/(hi_u - lo_u) - Kc * act * (SP_s - y_ss), as
W3s initialises ``xi_*``. The P-only loops therefore keep their App. 3 offsets (CO2 0.7304 %
against SP 0.764 %, C2H6 24.92 % against 25 %).

``act`` is +1 for a positive process gain and -1 for a negative one (W3s ``act_*``); in ISA
terms +1 is reverse and -1 direct action (``reference.json`` gives both).

Transmitters (W3 ``ccode/Transmit.c``, W3s): the reading is scaled to the CV span and clamped to
[0, 1], then lagged first order with tau = 0.05 min, sampled every 1 s. We integrate the lag
exactly over the time since the last sample, holding the current reading over that interval
(``lag="exact"``); ``lag="euler"`` is W3's explicit update y += dt/tau (x - y), stable only for
dt < 2 tau (use it to reproduce W3s at its 1-s scan).

Analysers (W2 "The Computer Code" p.13, constraint 9 p.11; W3s ``transmitter_deadtime`` and
``controller_sampling_frequency``): the gas-recycle CO2 and C2H6 analyser (loops 17, 18) and the
column-bottom H2O analyser (loop 20) have a 10-min dead time, and their controllers run every
10 min. W3s delays the lagged signal through a 601-slot shift register at 1 s and samples it
every 10 min; since a dead time and a lag commute and the controller only looks at 10-min
instants, the value it sees at t_k is the lagged reading of t_k - 10 min. We keep exactly that as
a sample-and-hold shift register advanced at the analyser's sampling instants (K = dead time /
sampling period = 1 slot): at each instant the controller gets the sample taken one period ago
and the register takes the current lagged reading. The O2 analyser of loop 1 is continuous.

Choices where the sources differ (research note §3.10, §7); we follow W3s:
- loop 1 (O2): Kc = 5 (W3s, W4) not W2's 10;
- loop 17 (CO2): SP 0.0076393 (W3s) not W2's 0.00764;
- loops 3, 8, 12, 17, 18, 23, 24, 25 are P-only: W3s's Ti = 100 is unused;
- loops 13, 14, 15, 16: W3s's pairing (research note §7), which ``reference.json`` records;
- loop 5 (vaporizer pressure): W3s sets its SP every step to the gas-loop pressure
  (measurement 12); ``track_setpoint`` holds this per plant, and ``set_setpoint`` on loop 5 turns
  the tracking off for the plants it changes (ours);
- loops 10, 13, 15, 26 are "fixed" (W2 App. 2; W3s leaves those MVs at their App. 1 values):
  their output is the loop's set point (a perfect flow controller), initialised to the steady MV.

Two ways to run the loops with the plant
----------------------------------------
1. Discrete (``step`` every scan or every integration step): exact for W3s's 1-s scan
   (``lag="euler"`` reproduces W3s's procedure to rounding). With one PI update per 0.5-1 min
   step the tight loops are NOT faithful: on the column alone (W3's steady state, loop 20's SP
   to 0.10; Euler at 1/3 s for the plant in both), scanning every 1 min instead of 1 s drives
   TC205 (Kc 20) and TC210 between their MV limits (reboiler and condenser duty swing over 60 %
   of their range, the decanter T by up to 75 degC), and even a 6-s scan moves the decanter T by
   1.4 degC (0.135 of its span). Research note §5 item 3 expected a small change: it is not.
2. Continuous (``step(..., continuous=True)`` once per integration step for the analyser and
   fixed loops, plus ``pack``/``continuous_mv``/``continuous_rhs``/``unpack`` inside the RHS):
   every loop scanned at 1 s in W3s becomes a continuous-time PI whose transmitter and integral
   states are integrated with the plant by the implicit step. On the same column test ROS2 at
   h = 1 min then follows W3s's 1-s run within 1.4e-4 of every MV range over 10 min and
   within 2e-3 (MVs, levels; decanter T 0.013 degC) over 60 min; the same with the Jacobian
   refreshed only every 10 steps (W-method, stored inverse), in 3.1 s against 27 s for the 1-s
   run (n = 1; script: helper E's /tmp/vamE/column_closed_loop.py, not kept).

Modes: ``AUTO`` (1) and ``MANUAL`` (2), W3 ``controller.c``'s codes (its relay auto-tune mode 3
is not implemented; no loop is in cascade in W3s). In manual the output holds the operator's
value and, unlike W3 (which freezes I), I tracks it, I = u_man - Kc act e, so that the return
to auto is bumpless (ours).

Tags are ``reference.json``'s ISA-style proposal (the seed's feed-section tags keep their
meaning there: PC130 -> PCV101, LC130 -> HV130, FC130 -> LCV130).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

N_LOOPS = 26
N_MVS = 26
N_MEASUREMENTS = 43

AUTO = 1
"""W3 ``controller.c`` mode code: automatic."""
MANUAL = 2
"""W3 ``controller.c`` mode code: manual (output held at the operator's value)."""

KIND_PI = 0
KIND_P = 1
KIND_FIXED = 2

_TIME_TOL = 1e-6
"""A sampling instant is due when t >= next - _TIME_TOL * h (absorbs rounding in t = k h)."""


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LoopTable:
    """The 26 loops as arrays in loop order (column l = loop l + 1). Read-only.

    Spans and ranges are engineering units: the CV span [y_lo, y_hi] (W2 App. 2 / W3s ``yLO``,
    ``yHI``), the MV range [u_lo, u_hi] (W2 App. 1 / W3s ``uLO``, ``uHI``). Fixed loops have no
    CV: ``pv_column`` is -1 and their span is a dummy [0, 1].
    """

    number: IntArray
    """Loop numbers 1..26 (W2 App. 2)."""
    tag: tuple[str, ...]
    """Controller tag, e.g. 'PC130' (reference.json)."""
    mv_tag: tuple[str, ...]
    """Final element tag, e.g. 'PCV101'."""
    pv_tag: tuple[str | None, ...]
    """Measurement tag, e.g. 'PC130.PV' or 'AI190.CO2'; None for fixed loops."""
    kind: IntArray
    """KIND_PI, KIND_P or KIND_FIXED."""
    mv_column: IntArray
    """0-based MV index (App. 1) each loop drives; a permutation of 0..25."""
    pv_column: IntArray
    """0-based measurement index (App. 3) each loop reads; -1 for fixed loops."""
    setpoint: FloatArray
    """Initial set point, engineering units (W3s where it differs from App. 2)."""
    y_lo: FloatArray
    y_hi: FloatArray
    u_lo: FloatArray
    u_hi: FloatArray
    kc: FloatArray
    """Dimensionless gain (fraction of MV range per fraction of CV span); 0 for fixed loops."""
    ti: FloatArray
    """Reset time, min; inf for P-only and fixed loops."""
    act: FloatArray
    """+1 positive process gain (reverse acting), -1 negative (direct acting), 0 fixed."""
    lag: FloatArray
    """Transmitter first-order lag, min (0.05, W3s)."""
    dead_time: FloatArray
    """Transmitter dead time, min (10 on the analyser loops 17, 18, 20, else 0; W3s)."""
    tx_period: FloatArray
    """Transmitter sampling period, min (1/60, W3s)."""
    scan_period: FloatArray
    """Controller sampling period, min (1/60, or 10 for the analyser loops; W3s)."""
    track_column: IntArray
    """0-based measurement index the set point tracks each step, -1 for none (loop 5 -> 11)."""
    register_slots: int
    """Analyser shift-register length K = max dead time / sampling period (1 here)."""
    deviations: tuple[str, ...]
    """Where the numbers used differ from W2 App. 2, and why (one line each)."""
    mv_loop: IntArray = field(init=False)
    """For each MV column (0..25), the loop column that drives it (inverse permutation)."""
    _derived: dict[str, Any] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        inv = np.empty_like(self.mv_column)
        inv[self.mv_column] = np.arange(self.mv_column.shape[0])
        object.__setattr__(self, "mv_loop", _frozen(inv))
        fixed = self.kind == KIND_FIXED
        derived = {
            "fixed": fixed,
            "pi": self.kind == KIND_PI,
            "analyser": self.dead_time > 0,
            "continuous": (self.kind != KIND_FIXED) & (self.dead_time == 0),
            "pv_col": np.maximum(self.pv_column, 0),
            "track_col": np.maximum(self.track_column, 0),
            "y_scale": 1.0 / (self.y_hi - self.y_lo),
            "u_span": self.u_hi - self.u_lo,
            "ka": self.kc * self.act,
            "ka_over_ti": np.where(self.kind == KIND_PI, self.kc * self.act / self.ti, 0.0),
            "has_lag": self.lag > 0,
            "inv_lag": np.where(self.lag > 0, 1.0 / np.where(self.lag > 0, self.lag, 1.0), 0.0),
        }
        for v in derived.values():
            v.setflags(write=False)
        object.__setattr__(self, "_derived", derived)

    @property
    def n_loops(self) -> int:
        return int(self.number.shape[0])

    def column(self, loop: int | str) -> int:
        """Loop column of a loop given by number (1..26) or by its controller or MV tag."""
        if isinstance(loop, str):
            for i, (tag, mv_tag) in enumerate(zip(self.tag, self.mv_tag, strict=True)):
                if loop in (tag, mv_tag):
                    return i
            raise KeyError(f"no loop tagged {loop!r}; tags: {', '.join(self.tag)}")
        hits = np.flatnonzero(self.number == loop)
        if hits.size != 1:
            raise KeyError(f"no loop number {loop}; loops are 1..{self.n_loops}")
        return int(hits[0])

    def to_mv_order(self, per_loop: FloatArray) -> FloatArray:
        """(n, 26) values in loop order -> (n, 26) in MV order (App. 1 numbering)."""
        return per_loop[..., self.mv_loop]


def _reference() -> Any:
    text = (
        resources.files("opsynth.simulator") / "data" / "vam_plant" / "reference.json"
    ).read_text(encoding="utf-8")
    return json.loads(text)


def load_loop_table(tunings: Literal["W3s", "W2"] = "W3s") -> LoopTable:
    """Build the loop table from ``reference.json``.

    ``tunings="W3s"`` (default) takes set point, gain, reset time and P-only flag from each
    loop's ``w3s_check`` block (the test script that reproduces W2's results); ``"W2"`` takes
    the printed App. 2 values. The two differ only in loop 1's Kc (5 vs 10) and loop 17's SP
    (0.0076393 vs 0.00764).
    """
    ref = _reference()
    loops: list[dict[str, Any]] = sorted(ref["control_loops"], key=lambda d: d["loop"])
    if [d["loop"] for d in loops] != list(range(1, N_LOOPS + 1)):
        raise RuntimeError("reference.json: control_loops are not loops 1..26")
    cols: dict[str, list[Any]] = {
        k: []
        for k in (
            "number",
            "tag",
            "mv_tag",
            "pv_tag",
            "kind",
            "mv_column",
            "pv_column",
            "setpoint",
            "y_lo",
            "y_hi",
            "u_lo",
            "u_hi",
            "kc",
            "ti",
            "act",
            "lag",
            "dead_time",
            "tx_period",
            "scan_period",
            "track_column",
        )
    }
    deviations: list[str] = []
    for d in loops:
        cols["number"].append(d["loop"])
        cols["tag"].append(d["tag"])
        cols["mv_tag"].append(d["mv_tag"])
        cols["pv_tag"].append(d["pv_tag"])
        cols["mv_column"].append(d["mv_index"] - 1)
        cols["u_lo"].append(float(d["mv_span"][0]))
        cols["u_hi"].append(float(d["mv_span"][1]))
        if d["type"] == "fixed":
            cols["kind"].append(KIND_FIXED)
            cols["pv_column"].append(-1)
            cols["setpoint"].append(float(d["setpoint"]))
            cols["y_lo"].append(0.0)
            cols["y_hi"].append(1.0)
            cols["kc"].append(0.0)
            cols["ti"].append(np.inf)
            cols["act"].append(0.0)
            cols["lag"].append(0.0)
            cols["dead_time"].append(0.0)
            cols["tx_period"].append(1.0 / 60.0)
            cols["scan_period"].append(1.0 / 60.0)
            cols["track_column"].append(-1)
            continue
        w3s = d["w3s_check"]
        if tunings == "W3s":
            p_only = bool(w3s["p_only"])
            sp, kc, span = float(w3s["setpoint"]), float(w3s["kc"]), w3s["cv_span"]
            ti = np.inf if p_only else float(w3s["ti_min"])
            if not w3s["agrees_with_appendix_2"] or sp != float(d["setpoint"]):
                deviations.append(
                    f"loop {d['loop']} ({d['tag']}): W3s SP {sp:g}, Kc {kc:g} used; "
                    f"W2 App. 2 prints SP {d['setpoint']:g}, Kc {d['kc']:g}"
                )
        else:
            p_only = d["type"] == "P"
            sp, kc, span = float(d["setpoint"]), float(d["kc"]), d["cv_span"]
            ti = np.inf if p_only else float(d["ti"]["value"])
        cols["kind"].append(KIND_P if p_only else KIND_PI)
        cols["pv_column"].append(d["pv_index"] - 1)
        cols["setpoint"].append(sp)
        cols["y_lo"].append(float(span[0]))
        cols["y_hi"].append(float(span[1]))
        cols["kc"].append(kc)
        cols["ti"].append(ti)
        cols["act"].append(float(d["act_sign"]))
        tx = d["transmitter"]
        cols["lag"].append(float(tx["lag"]["value"]))
        cols["dead_time"].append(float(tx["dead_time"]["value"]))
        cols["tx_period"].append(float(tx["sampling"]["value"]))
        cols["scan_period"].append(float(d["controller_sampling"]["value"]))
        # W3s: SP_PresVap = y_ss(12) every step (loop 5 follows the gas-loop pressure).
        cols["track_column"].append(11 if d["loop"] == 5 else -1)
    dead = np.array(cols["dead_time"])
    scan = np.array(cols["scan_period"])
    has_dead = dead > 0
    slots = np.rint(dead[has_dead] / scan[has_dead])
    if not np.allclose(slots * scan[has_dead], dead[has_dead]):
        raise RuntimeError("analyser dead time is not a whole number of sampling periods")
    f = np.float64
    return LoopTable(
        number=_frozen(np.array(cols["number"], dtype=np.int64)),
        tag=tuple(cols["tag"]),
        mv_tag=tuple(cols["mv_tag"]),
        pv_tag=tuple(cols["pv_tag"]),
        kind=_frozen(np.array(cols["kind"], dtype=np.int64)),
        mv_column=_frozen(np.array(cols["mv_column"], dtype=np.int64)),
        pv_column=_frozen(np.array(cols["pv_column"], dtype=np.int64)),
        setpoint=_frozen(np.array(cols["setpoint"], dtype=f)),
        y_lo=_frozen(np.array(cols["y_lo"], dtype=f)),
        y_hi=_frozen(np.array(cols["y_hi"], dtype=f)),
        u_lo=_frozen(np.array(cols["u_lo"], dtype=f)),
        u_hi=_frozen(np.array(cols["u_hi"], dtype=f)),
        kc=_frozen(np.array(cols["kc"], dtype=f)),
        ti=_frozen(np.array(cols["ti"], dtype=f)),
        act=_frozen(np.array(cols["act"], dtype=f)),
        lag=_frozen(np.array(cols["lag"], dtype=f)),
        dead_time=_frozen(dead.astype(f)),
        tx_period=_frozen(np.array(cols["tx_period"], dtype=f)),
        scan_period=_frozen(scan.astype(f)),
        track_column=_frozen(np.array(cols["track_column"], dtype=np.int64)),
        register_slots=int(max(1, slots.max(initial=1))),
        deviations=tuple(deviations),
    )


@cache
def default_loop_table() -> LoopTable:
    """The W3s loop table, built once."""
    return load_loop_table("W3s")


class ControllerState(NamedTuple):
    """Per-plant state of all 26 loops; every array is (n, 26) in loop order unless noted."""

    integral: FloatArray
    """I of the control law (scaled); the fixed bias of P-only loops."""
    filtered: FloatArray
    """Transmitter output, scaled to [0, 1] of the CV span (after the lag)."""
    register: FloatArray
    """(n, 26, K) analyser sample-and-hold shift register (scaled); slot K-1 is the oldest."""
    pv: FloatArray
    """What each controller saw at its last execution (scaled): the transmitter output, or the
    register's oldest sample on the analyser loops."""
    setpoint: FloatArray
    """Set point, engineering units."""
    track_setpoint: BoolArray
    """Set point follows the table's ``track_column`` measurement each step (loop 5, W3s)."""
    mode: NDArray[np.int8]
    """AUTO or MANUAL."""
    output: FloatArray
    """Last output of each loop, engineering units (the manual value in MANUAL)."""
    next_tx: FloatArray
    """Time of the next transmitter sample, min."""
    last_tx: FloatArray
    """Time of the last transmitter sample, min."""
    next_scan: FloatArray
    """Time of the next controller execution, min."""
    last_scan: FloatArray
    """Time of the last controller execution, min."""


def _batch(a: FloatArray | float, n: int, width: int) -> FloatArray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.shape[-1] != width:
        raise ValueError(f"expected last axis {width}, got shape {arr.shape}")
    return np.broadcast_to(arr, (n, width)).copy()


def _scaled_measurement(table: LoopTable, measurements: FloatArray) -> FloatArray:
    """Each loop's reading scaled to its CV span and clamped to [0, 1] (W3 ``Transmit.c``)."""
    d = table._derived
    scaled = (measurements[:, d["pv_col"]] - table.y_lo) * d["y_scale"]
    scaled = np.minimum(np.maximum(scaled, 0.0), 1.0)
    return np.where(d["fixed"], 0.0, scaled)


def _scaled_setpoint(table: LoopTable, setpoint: FloatArray) -> FloatArray:
    return (setpoint - table.y_lo) * table._derived["y_scale"]


def init_state(
    n: int,
    measurements_steady: FloatArray,
    mv_steady: FloatArray,
    t0: float = 0.0,
    table: LoopTable | None = None,
) -> ControllerState:
    """Controllers of n plants bumpless at a steady state.

    ``measurements_steady`` (43,) or (n, 43) in App. 3 order, ``mv_steady`` (26,) or (n, 26) in
    MV order. Transmitters and analyser registers start filled with the steady readings (W3s
    fills ``xxx_*``/``yyy_*`` so); I starts so that u equals the steady MV at the steady reading
    (W3s ``xi_*``); fixed loops take the steady MV as set point, loop 5 its tracked
    measurement; all loops in AUTO. The first
    transmitter sample and controller execution are one period after t0 (W3s skips k = 0).
    """
    table = default_loop_table() if table is None else table
    meas = _batch(measurements_steady, n, N_MEASUREMENTS)
    mv = _batch(mv_steady, n, N_MVS)
    out = mv[:, table.mv_column]
    y = _scaled_measurement(table, meas)
    sp = np.broadcast_to(table.setpoint, (n, table.n_loops)).copy()
    fixed = table.kind == KIND_FIXED
    sp = np.where(fixed, out, sp)
    # A tracking set point starts at its measurement (W3s starts loop 5 at 128 and switches to
    # measurement 12 at the first step, a 2e-5 psia bump at W3's steady state; ours is bumpless).
    tracking = table.track_column >= 0
    sp = np.where(tracking, meas[:, np.maximum(table.track_column, 0)], sp)
    u_s = (out - table.u_lo) / (table.u_hi - table.u_lo)
    integral = u_s - table.kc * table.act * (_scaled_setpoint(table, sp) - y)
    integral = np.where(fixed, u_s, integral)
    register = np.repeat(y[:, :, None], table.register_slots, axis=2)
    t = np.full((n, table.n_loops), float(t0))
    return ControllerState(
        integral=integral,
        filtered=y,
        register=register,
        pv=y.copy(),
        setpoint=sp,
        track_setpoint=np.broadcast_to(table.track_column >= 0, (n, table.n_loops)).copy(),
        mode=np.full((n, table.n_loops), AUTO, dtype=np.int8),
        output=out,
        next_tx=t + table.tx_period,
        last_tx=t.copy(),
        next_scan=t + table.scan_period,
        last_scan=t.copy(),
    )


def _advance(next_time: FloatArray, t: FloatArray, period: FloatArray, tol: float) -> FloatArray:
    """The first grid point next_time + k period (k >= 1) after t (keeps the grid anchored)."""
    k = np.maximum(np.floor((t - next_time + tol) / period) + 1.0, 1.0)
    return next_time + k * period


def step(
    state: ControllerState,
    measurements: FloatArray,
    t: float | FloatArray,
    h: float,
    table: LoopTable | None = None,
    lag: Literal["exact", "euler"] = "exact",
    continuous: bool = False,
) -> tuple[ControllerState, FloatArray]:
    """Transmitters, analysers and controllers of n plants at time t.

    ``measurements`` (n, 43) are the plant's readings at time t (App. 3 order); ``h`` is the
    step to the next call (the integration step, or W3s's 1/60 min scan; used for the timing
    tolerance). Due transmitters sample (lag over the time since their last sample), due
    analysers shift, due controllers execute with hc = time since their last execution (so one
    PI update per step when the step is longer than the scan, and W3s's 10-min analyser
    period). Returns the new state and the MVs (n, 26) in MV order, to hold until the next call.

    ``continuous=True``: the loops of ``continuous_loops`` are left to the integrator (see
    ``continuous_mv``); this call then only runs the analyser and fixed loops, the set-point
    tracking, and the manual-mode tracking of I.
    """
    table = default_loop_table() if table is None else table
    d = table._derived
    n = state.integral.shape[0]
    meas = np.asarray(measurements, dtype=np.float64)
    if meas.shape != (n, N_MEASUREMENTS):
        raise ValueError(f"measurements must be ({n}, {N_MEASUREMENTS}), got {meas.shape}")
    t_arr = np.asarray(t, dtype=np.float64)
    tt = t_arr.reshape(-1, 1) if t_arr.ndim else t_arr
    tol = _TIME_TOL * float(h)

    # Transmitters: scaled, clamped reading, first-order lag over dt since the last sample.
    x = _scaled_measurement(table, meas)
    tx_due = tt >= state.next_tx - tol
    cont = d["continuous"] if continuous else np.zeros(table.n_loops, dtype=bool)
    # Integrated loops keep their clocks running, so that a later discrete call sees one step
    # since their last sample and scan, not the whole continuous run.
    tx_clock = tx_due
    tx_due = tx_due & ~cont
    dt_tx = tt - state.last_tx
    if lag == "exact":
        decay = np.where(d["has_lag"], np.exp(-dt_tx * d["inv_lag"]), 0.0)
        lagged = x + (state.filtered - x) * decay
    else:
        gain = np.where(d["has_lag"], dt_tx * d["inv_lag"], 1.0)
        lagged = state.filtered + gain * (x - state.filtered)
    filtered = np.where(tx_due, lagged, state.filtered)
    next_tx = np.where(tx_clock, _advance(state.next_tx, tt, table.tx_period, tol), state.next_tx)
    last_tx = np.where(tx_clock, tt, state.last_tx)

    # Set-point tracking (loop 5 follows measurement 12, W3s), before the controllers run.
    sp = np.where(state.track_setpoint, meas[:, d["track_col"]], state.setpoint)

    # Controllers due now; analysers shift at their controller's sampling instants.
    scan_clock = tt >= state.next_scan - tol
    due = scan_clock & ~cont
    analyser = d["analyser"]
    if table.register_slots == 1:
        shifted = filtered[:, :, None]
    else:
        shifted = np.concatenate([filtered[:, :, None], state.register[:, :, :-1]], axis=2)
    register = np.where((due & analyser)[:, :, None], shifted, state.register)
    y = np.where(analyser, state.register[:, :, -1], filtered)

    hc = tt - state.last_scan
    e = _scaled_setpoint(table, sp) - y
    ka = d["ka"]
    pi = d["pi"]
    fixed = d["fixed"]
    u_span = d["u_span"]
    integ_rate = hc * d["ka_over_ti"] * e
    u = ka * e + integ_rate + state.integral
    u_c = np.minimum(np.maximum(u, 0.0), 1.0)
    # Anti-reset windup (W3 controller.c): I + hc Kc act e / Ti + (u_c - u); P-only: I fixed.
    integral_auto = np.where(pi, state.integral + integ_rate + (u_c - u), state.integral)
    # Fixed loops: the output is the set point (a perfect flow controller) within the range.
    sp_out = np.minimum(np.maximum(sp, table.u_lo), table.u_hi)
    out_auto = np.where(fixed, sp_out, table.u_lo + u_c * u_span)
    integral_auto = np.where(fixed, (sp_out - table.u_lo) / u_span, integral_auto)

    manual = state.mode == MANUAL
    out_man = np.minimum(np.maximum(state.output, table.u_lo), table.u_hi)
    # Manual: I tracks the held output so the return to AUTO is bumpless (ours).
    integral_man = (out_man - table.u_lo) / u_span - np.where(fixed, 0.0, ka * e)
    new_output = np.where(manual, out_man, out_auto)
    new_integral = np.where(manual, integral_man, integral_auto)

    output = np.where(due, new_output, state.output)
    integral = np.where(due, new_integral, state.integral)
    if continuous:
        # Integrated loops: hold the manual value and track it with I (bumpless return).
        cont_man = cont & manual
        output = np.where(cont_man, out_man, output)
        integral = np.where(cont_man, integral_man, integral)
    pv = np.where(due, y, state.pv)
    next_scan = np.where(
        scan_clock, _advance(state.next_scan, tt, table.scan_period, tol), state.next_scan
    )
    last_scan = np.where(scan_clock, tt, state.last_scan)
    new_state = ControllerState(
        integral=integral,
        filtered=filtered,
        register=register,
        pv=pv,
        setpoint=sp,
        track_setpoint=state.track_setpoint,
        mode=state.mode,
        output=output,
        next_tx=next_tx,
        last_tx=last_tx,
        next_scan=next_scan,
        last_scan=last_scan,
    )
    return new_state, output[:, table.mv_loop]


# ----------------------------------------------------------------------------- continuous loops
N_CONTROLLER_STATES = 2 * N_LOOPS
"""Width of the controller states integrated with the plant: [transmitter outputs | I]."""


def continuous_loops(table: LoopTable | None = None) -> BoolArray:
    """(26,) loops that ``continuous_mv``/``continuous_rhs`` integrate with the plant: every PI
    and P loop without an analyser (W3s scans them every 1 s). The analyser loops (10-min
    sample-and-hold) and the fixed loops stay discrete, in ``step(..., continuous=True)``."""
    table = default_loop_table() if table is None else table
    out: BoolArray = table._derived["continuous"].copy()
    return out


def pack(state: ControllerState) -> FloatArray:
    """(n, 52) controller states to integrate: transmitter outputs (scaled), then I."""
    return np.concatenate([state.filtered, state.integral], axis=1)


def _continuous_law(
    z: FloatArray, state: ControllerState, table: LoopTable
) -> tuple[FloatArray, FloatArray, FloatArray]:
    d = table._derived
    L = table.n_loops
    y, integral = z[:, :L], z[:, L:]
    e = _scaled_setpoint(table, state.setpoint) - y
    u = d["ka"] * e + integral
    return y, e, u


def continuous_mv(
    z: FloatArray, state: ControllerState, table: LoopTable | None = None
) -> FloatArray:
    """MVs (n, 26, MV order) at controller states z (n, 52): the continuous-time loops.

    Why: one PI update per 1-min step (the discrete ``step``) destabilises the fast, tight
    loops; measured on the column alone (loops 20-25, W3's steady state, SP of loop 20 to 0.10),
    scanning the controllers every 1 min instead of 1 s makes TC205 (Kc 20) and TC210 swing
    the reboiler and condenser duties between their limits, and even a 6-s scan moves the
    decanter T by 1.4 degC. Integrating the loops with the plant (an implicit step handles their
    fast modes) avoids that. The law is W3 ``controller.c``'s in continuous time:
    u = Kc act (SP_s - y) + I, MV = lo + clip(u, 0, 1) (hi - lo), with y the transmitter
    state. Loops not integrated (analysers, fixed, and any loop in MANUAL) give the output
    ``step`` left in ``state.output``. Set points are ``state.setpoint`` (held over the step;
    loop 5's tracking is updated by ``step``), so the MVs depend on z only: no algebraic loop.
    """
    table = default_loop_table() if table is None else table
    d = table._derived
    _, _, u = _continuous_law(z, state, table)
    u_c = np.minimum(np.maximum(u, 0.0), 1.0)
    live = d["continuous"] & (state.mode != MANUAL)
    out = np.where(live, table.u_lo + u_c * d["u_span"], state.output)
    return out[:, table.mv_loop]


def continuous_rhs(
    z: FloatArray,
    measurements: FloatArray,
    state: ControllerState,
    table: LoopTable | None = None,
) -> FloatArray:
    """d z / dt (n, 52) of the continuous loops at the plant's measurements (n, 43).

    Transmitter: dy/dt = (clip(scaled reading, 0, 1) - y) / tau (W3 ``Transmit.c`` in
    continuous time). Integral: dI/dt = Kc act e / Ti, frozen while the output is saturated in
    the direction e pushes it (clamping anti-windup: the continuous-time counterpart of W3's
    reset to the limit each scan, without adding a stiff tracking mode). P-only loops keep
    their bias; loops not integrated get 0.

    Use, per integration step of size h from time t (X = [plant states | z])::

        cstate, _ = step(cstate, measurements_at_t, t, h, continuous=True)

        def f(X):
            z = X[:, 246:]
            mv = continuous_mv(z, cstate)
            dx, meas = plant_rhs(X[:, :246], mv)  # the plant's derivatives and readings
            return np.concatenate([dx, continuous_rhs(z, meas, cstate)], axis=1)

        X = integrate.ros2(f, X, h, 1)
        cstate = unpack(cstate, X[:, 246:])
    """
    table = default_loop_table() if table is None else table
    d = table._derived
    cont = d["continuous"]
    y, e, u = _continuous_law(z, state, table)
    x = _scaled_measurement(table, np.asarray(measurements, dtype=np.float64))
    dy = np.where(cont & d["has_lag"], (x - y) * d["inv_lag"], 0.0)
    grow = d["ka_over_ti"] * e
    windup = ((u >= 1.0) & (grow > 0.0)) | ((u <= 0.0) & (grow < 0.0))
    live = cont & d["pi"] & (state.mode != MANUAL) & ~windup
    dI = np.where(live, grow, 0.0)
    return np.concatenate([dy, dI], axis=1)


def unpack(
    state: ControllerState, z: FloatArray, table: LoopTable | None = None
) -> ControllerState:
    """Write integrated controller states z (n, 52) back: transmitter outputs, I, the outputs
    of the live continuous loops and what they see (``pv``)."""
    table = default_loop_table() if table is None else table
    d = table._derived
    cont = d["continuous"]
    L = table.n_loops
    mv_loop_order = continuous_mv(z, state, table)[:, table.mv_column]
    live = cont & (state.mode != MANUAL)
    return state._replace(
        filtered=np.where(cont, z[:, :L], state.filtered),
        integral=np.where(live, z[:, L:], state.integral),
        output=np.where(live, mv_loop_order, state.output),
        pv=np.where(cont, z[:, :L], state.pv),
    )


def _plant_mask(n: int, plants: NDArray[Any] | list[int] | None) -> BoolArray:
    mask = np.zeros(n, dtype=bool)
    if plants is None:
        mask[:] = True
    else:
        mask[np.asarray(plants)] = True
    return mask


def set_setpoint(
    state: ControllerState,
    loop: int | str,
    value: float | FloatArray,
    plants: NDArray[Any] | list[int] | None = None,
    table: LoopTable | None = None,
) -> ControllerState:
    """New set point (engineering units) of one loop for the given plants (default all).

    On a tracking loop (loop 5) this also stops the tracking for those plants. On a fixed loop
    the set point is the MV itself (e.g. W3s disturbance 4: loop 26 to 2.64 kmol/min).
    """
    table = default_loop_table() if table is None else table
    col = table.column(loop)
    n = state.setpoint.shape[0]
    mask = _plant_mask(n, plants)
    sp = state.setpoint.copy()
    sp[:, col] = np.where(
        mask, np.broadcast_to(np.asarray(value, dtype=np.float64), (n,)), sp[:, col]
    )
    track = state.track_setpoint.copy()
    track[:, col] &= ~mask
    return state._replace(setpoint=sp, track_setpoint=track)


def set_mode(
    state: ControllerState,
    loop: int | str,
    mode: int,
    plants: NDArray[Any] | list[int] | None = None,
    output: float | FloatArray | None = None,
    table: LoopTable | None = None,
) -> ControllerState:
    """Switch one loop to AUTO or MANUAL for the given plants (default all).

    ``output`` (engineering units) is the manual value; without it the loop holds its last
    output. The change takes effect at the loop's next execution.
    """
    if mode not in (AUTO, MANUAL):
        raise ValueError(f"mode must be AUTO ({AUTO}) or MANUAL ({MANUAL}), got {mode}")
    table = default_loop_table() if table is None else table
    col = table.column(loop)
    n = state.mode.shape[0]
    mask = _plant_mask(n, plants)
    modes = state.mode.copy()
    modes[:, col] = np.where(mask, np.int8(mode), modes[:, col])
    out = state.output.copy()
    if output is not None:
        out[:, col] = np.where(
            mask, np.broadcast_to(np.asarray(output, dtype=np.float64), (n,)), out[:, col]
        )
    return state._replace(mode=modes, output=out)


def process_values(state: ControllerState, table: LoopTable | None = None) -> FloatArray:
    """(n, 26) what each controller last saw, in engineering units (NaN for fixed loops)."""
    table = default_loop_table() if table is None else table
    pv = table.y_lo + state.pv * (table.y_hi - table.y_lo)
    return np.where(table.kind == KIND_FIXED, np.nan, pv)
