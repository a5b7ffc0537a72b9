"""The whole-plant controllers, transmitters and analysers (opsynth.simulator.vam.control)."""

from __future__ import annotations

import json
from collections import deque
from importlib import resources

import numpy as np
import pytest

from opsynth.simulator.vam import control as c
from opsynth.simulator.vam import integrate as ig

REF = json.loads(
    (resources.files("opsynth.simulator") / "data" / "vam_plant" / "reference.json").read_text(
        encoding="utf-8"
    )
)
MEAS = np.array([m["value"] for m in REF["measurements"]], dtype=np.float64)
MVS = np.array([m["value"] for m in REF["manipulated_variables"]], dtype=np.float64)
T = c.default_loop_table()


def col(loop: int) -> int:
    return T.column(loop)


# ----------------------------------------------------------------------------- the table


def test_table_has_w3s_loops_tags_and_pairing():
    assert T.n_loops == 26
    assert sorted(T.mv_column.tolist()) == list(range(26))
    # App. 2 loop 13 is the scrub flow (MV 15), loop 15 the circulation flow (MV 13).
    assert T.mv_column[col(13)] == 14 and T.mv_column[col(15)] == 12
    assert T.mv_loop[14] == col(13)
    # The seed's feed-section tags keep reference.json's mapping.
    assert (T.tag[col(2)], T.mv_tag[col(2)], T.pv_tag[col(2)]) == ("PC130", "PCV101", "PC130.PV")
    assert (T.tag[col(4)], T.mv_tag[col(4)]) == ("LC130", "HV130")
    assert (T.tag[col(26)], T.mv_tag[col(26)]) == ("FC130", "LCV130")
    assert T.column("PCV101") == col(2) and T.column("AC190") == col(17)
    assert len(set(T.tag)) == 26
    # W3s where it differs from W2 App. 2, and recorded.
    assert T.kc[col(1)] == 5.0
    assert T.setpoint[col(17)] == 0.0076393
    assert len(T.deviations) == 2
    assert load_w2().kc[col(1)] == 10.0 and load_w2().setpoint[col(17)] == 0.00764
    p_only = [int(n) for n in T.number[T.kind == c.KIND_P]]
    assert p_only == [3, 8, 12, 17, 18, 23, 24, 25]
    assert np.all(np.isinf(T.ti[T.kind != c.KIND_PI]))
    fixed = [int(n) for n in T.number[T.kind == c.KIND_FIXED]]
    assert fixed == [10, 13, 15, 26]
    analysers = [int(n) for n in T.number[T.dead_time > 0]]
    assert analysers == [17, 18, 20]
    assert np.all(T.scan_period[T.dead_time > 0] == 10.0)
    assert T.register_slots == 1
    assert T.track_column[col(5)] == 11 and np.sum(T.track_column >= 0) == 1


def load_w2() -> c.LoopTable:
    return c.load_loop_table("W2")


# ----------------------------------------------------------------------------- steady state


@pytest.mark.parametrize(("h", "minutes"), [(1.0, 300.0), (0.5, 60.0), (1.0 / 60.0, 5.0)])
def test_steady_measurements_give_steady_mvs(h, minutes):
    n = 2
    s = c.init_state(n, MEAS, MVS)
    meas = np.tile(MEAS, (n, 1))
    integral0 = s.integral.copy()
    steps = round(minutes / h)
    for k in range(1, steps + 1):
        s, mv = c.step(s, meas, k * h, h)
    np.testing.assert_allclose(mv, np.tile(MVS, (n, 1)), rtol=1e-13, atol=0)
    np.testing.assert_allclose(s.integral, integral0, rtol=0, atol=1e-15)
    # P-only loops hold their App. 3 offset: CO2 0.7304 % against SP 0.76393 %.
    assert MEAS[30] != T.setpoint[col(17)]


# ----------------------------------------------------------------------------- control law


def test_one_pi_execution_is_w3_controller_formula():
    s = c.init_state(1, MEAS, MVS)
    m = MEAS.copy()
    m[3] = 151.0  # heater exit T, loop 6 (TC131, PI, act +1)
    h = 1.0 / 60.0
    s, mv = c.step(s, m[None, :], h, h)
    L = col(6)
    lo, hi = T.y_lo[L], T.y_hi[L]
    x = (151.0 - lo) / (hi - lo)
    y0 = (150.0 - lo) / (hi - lo)
    y = x + (y0 - x) * np.exp(-h / 0.05)
    e = (150.0 - lo) / (hi - lo) - y
    u0 = MVS[5] / 15000.0
    u = 1.0 * 1.0 * (e + h * e / 5.0) + u0
    assert mv[0, 5] == pytest.approx(u * 15000.0, rel=1e-12)
    assert mv[0, 5] < MVS[5]  # hotter than SP -> less heat (positive process gain)
    assert s.integral[0, L] == pytest.approx(u0 + h * e / 5.0, rel=1e-12)


def run_first_order(s, loop, sp_new, h, minutes, gain, tau, y_col, mv_col, y0, u0, table=T):
    """Closed loop on a toy process dy/dt = (y0 + gain (u - u0) - y) / tau, exact over h."""
    s = c.set_setpoint(s, loop, sp_new)
    y = y0
    meas = MEAS.copy()
    ys, us = [], []
    for k in range(1, round(minutes / h) + 1):
        meas[y_col] = y
        s, mv = c.step(s, meas[None, :], k * h, h, table=table)
        u = mv[0, mv_col]
        target = y0 + gain * (u - u0)
        y = target + (y - target) * np.exp(-h / tau)
        ys.append(y)
        us.append(u)
    return s, np.array(ys), np.array(us)


@pytest.mark.parametrize(("h", "minutes"), [(0.1, 60.0), (0.5, 80.0), (1.0, 80.0)])
def test_pi_step_response_reaches_setpoint_without_offset(h, minutes):
    s = c.init_state(1, MEAS, MVS)
    # loop 6 (Kc 1, Ti 5): heater duty -> heater exit T, +100 degC per full heater range
    # (2 CV spans: loop gain 2), 2 min lag; closed-loop poles -0.148 and -1.35 per min.
    gain = 100.0 / 15000.0
    _, ys, us = run_first_order(s, 6, 152.0, h, minutes, gain, 2.0, 3, 5, 150.0, MVS[5])
    tol = 2.0 * np.exp(-0.14 * minutes) * 3.0
    assert ys[-1] == pytest.approx(152.0, abs=tol)
    assert us[-1] == pytest.approx(MVS[5] + 2.0 / gain, abs=tol / gain)
    assert np.all(us >= MVS[5])  # more heat for a higher SP, never the wrong way
    assert ys.max() < 152.0 + 0.2  # overdamped on this toy: no real overshoot
    # the first execution is the proportional kick plus one integral step (W3 controller.c)
    e0 = 2.0 / 50.0  # the SP step over the 50 degC span; the reading has not moved yet
    assert us[0] == pytest.approx(MVS[5] + 15000.0 * e0 * (1.0 + h / 5.0), rel=1e-9)


def test_p_only_loop_settles_with_the_proportional_offset():
    s = c.init_state(1, MEAS, MVS)
    L = col(3)  # LC220: HAc tank level by fresh HAc feed (MV 3), Kc 2, act +1
    h, cap, f_out = 0.25, 10.0, 1.0  # level fraction per kmol: 1/cap; outflow stepped up
    level = 0.5
    meas = MEAS.copy()
    for k in range(1, 481):
        meas[22] = level
        s, mv = c.step(s, meas[None, :], k * h, h)
        level += h * (mv[0, 2] - f_out) / cap
    expected = 0.5 - (f_out - MVS[2]) / (T.u_hi[L] * T.kc[L])
    assert level == pytest.approx(expected, abs=1e-6)
    assert mv[0, 2] == pytest.approx(f_out, rel=1e-6)
    assert s.integral[0, L] == pytest.approx(MVS[2] / T.u_hi[L], rel=1e-14)  # bias fixed


def test_anti_reset_windup_keeps_the_integral_at_the_limit():
    s = c.init_state(1, MEAS, MVS)
    L = col(6)
    # The toy process tops out at 150 + 20 * (1 - 0.6) = 158 degC: SP 169 is unreachable.
    s, ys, us = run_first_order(s, 6, 169.0, 0.1, 30.0, 20.0 / 15000.0, 2.0, 3, 5, 150.0, MVS[5])
    assert us.max() == 15000.0 and us.min() >= 0.0
    assert np.all(us[-100:] == 15000.0)
    e = (169.0 - T.y_lo[L]) / (T.y_hi[L] - T.y_lo[L]) - s.pv[0, L]
    # Back-calculation: I = u_c - Kc act e, not an integral grown over 30 min.
    assert s.integral[0, L] == pytest.approx(1.0 - T.kc[L] * T.act[L] * e, abs=1e-12)
    # SP back to a reachable value: the output leaves the limit at the next scan.
    meas = MEAS.copy()
    meas[3] = ys[-1]
    s = c.set_setpoint(s, 6, 150.0)
    s, mv = c.step(s, meas[None, :], 30.1, 0.1)
    assert mv[0, 5] < 15000.0


# ----------------------------------------------------------------------------- analysers


@pytest.mark.parametrize("h", [1.0, 1.0 / 12.0])
def test_analyser_dead_time_is_exactly_ten_minutes(h):
    s = c.init_state(1, MEAS, MVS)
    L = col(17)  # AC190 on measurement 31 (gas recycle CO2), analyser 10 min / 10 min
    meas = MEAS.copy()
    filtered_at: dict[int, float] = {}
    seen_at: dict[int, float] = {}
    mvs = []
    steps = round(40.0 / h)
    for k in range(1, steps + 1):
        t = k * h
        meas[30] = MEAS[30] + 1e-4 * t  # a ramp in CO2
        s, mv = c.step(s, meas[None, :], t, h)
        mvs.append(mv[0, 16])
        if abs(t / 10.0 - round(t / 10.0)) < 1e-9:
            filtered_at[round(t)] = s.filtered[0, L]
            seen_at[round(t)] = s.pv[0, L]
    for tk in (20, 30, 40):
        assert seen_at[tk] == filtered_at[tk - 10]
    assert seen_at[10] == MEAS[30] / 0.5  # at 10 min it still sees the initial sample
    mvs = np.array(mvs)
    # The MV moves, and moves only, at the 10-min instants.
    t_change = (np.flatnonzero(np.diff(mvs) != 0) + 2) * h
    np.testing.assert_allclose(t_change, [20.0, 30.0, 40.0], rtol=0, atol=1e-9)


def test_analyser_step_seen_ten_minutes_after_its_sample():
    h = 0.25
    s = c.init_state(1, MEAS, MVS)
    meas = MEAS.copy()
    first_move = None
    for k in range(1, round(21.0 / h) + 1):
        t = k * h
        if t >= 10.0 - 1e-9:
            meas[30] = 0.009  # CO2 steps at the 10-min sample
        s, mv = c.step(s, meas[None, :], t, h)
        if first_move is None and mv[0, 16] != MVS[16]:
            first_move = t
    assert first_move == pytest.approx(20.0, abs=1e-9)
    assert mv[0, 16] > MVS[16]  # more CO2 -> more gas to the CO2 removal (act -1)


def test_o2_analyser_and_fast_loops_run_every_step_at_one_minute():
    s = c.init_state(1, MEAS, MVS)
    meas = MEAS.copy()
    meas[36] = 0.076
    s, mv = c.step(s, meas[None, :], 1.0, 1.0)
    assert mv[0, 0] < MVS[0]  # O2 above SP -> less O2, at the first step
    assert s.last_scan[0, col(1)] == 1.0 and s.last_scan[0, col(17)] == 0.0


def test_scan_period_respected_for_sub_second_steps():
    h = 1.0 / 180.0  # W3s's 1/3-s integration step
    s = c.init_state(1, MEAS, MVS)
    meas = MEAS.copy()
    meas[3] = 151.0
    runs = []
    for k in range(1, 10):
        s, _ = c.step(s, meas[None, :], k * h, h)
        runs.append(s.last_scan[0, col(6)])
    # executes at k = 3, 6, 9 (every 1 s), not at every 1/3 s
    assert runs == pytest.approx([0, 0, 3 * h, 3 * h, 3 * h, 6 * h, 6 * h, 6 * h, 9 * h])


# ----------------------------------------------------------------------------- per-plant settings


def test_loop5_setpoint_tracks_gas_loop_pressure_until_set():
    s = c.init_state(2, MEAS, MVS)
    meas = np.tile(MEAS, (2, 1))
    meas[:, 11] = 130.0
    s, _ = c.step(s, meas, 1.0, 1.0)
    assert np.all(s.setpoint[:, col(5)] == 130.0)
    s = c.set_setpoint(s, 5, 125.0, plants=[1])
    s, _ = c.step(s, meas, 2.0, 1.0)
    assert s.setpoint[0, col(5)] == 130.0 and s.setpoint[1, col(5)] == 125.0


def test_manual_mode_holds_output_and_returns_bumpless():
    s = c.init_state(2, MEAS, MVS)
    meas = np.tile(MEAS, (2, 1))
    s = c.set_mode(s, "TC131", c.MANUAL, plants=[0], output=10000.0)
    s, mv = c.step(s, meas, 1.0, 1.0)
    assert mv[0, 5] == 10000.0 and mv[1, 5] == pytest.approx(MVS[5], rel=1e-14)
    s, mv = c.step(s, meas, 2.0, 1.0)
    s = c.set_mode(s, "TC131", c.AUTO, plants=[0])
    s, mv = c.step(s, meas, 3.0, 1.0)
    assert mv[0, 5] == pytest.approx(10000.0, rel=1e-14)  # no bump at e = 0
    # a fixed loop's set point is its MV (W3s disturbance 4: MV 26 to 2.64)
    s = c.set_setpoint(s, 26, 2.64, plants=[1])
    s, mv = c.step(s, meas, 4.0, 1.0)
    assert mv[1, 25] == 2.64 and mv[0, 25] == MVS[25]


def test_batched_equals_single_bit_for_bit():
    n = 4
    rng = np.random.default_rng(7)
    noise = rng.normal(size=(120, n, 43)) * 0.002 * np.abs(MEAS)

    def configure(s, plants):
        sel = np.asarray(plants)
        for i, p in enumerate(sel):
            s = c.set_setpoint(s, 7, 159.17 + p, plants=[i])
            s = c.set_setpoint(s, 20, 0.09 + 0.01 * p, plants=[i])
            if p == 2:
                s = c.set_mode(s, 21, c.MANUAL, plants=[i], output=60000.0)
        return s

    def run(plants):
        s = configure(c.init_state(len(plants), MEAS, MVS), plants)
        out = []
        for k in range(120):
            meas = MEAS + noise[k, plants]
            s, mv = c.step(s, meas, (k + 1) * 0.5, 0.5)
            out.append(mv)
        return np.array(out), s

    batch, sb = run(list(range(n)))
    for p in range(n):
        single, ss = run([p])
        assert np.array_equal(batch[:, p], single[:, 0])
        assert np.array_equal(sb.integral[p], ss.integral[0])
    assert not np.array_equal(batch[:, 0], batch[:, 1])


def test_measurement_shape_checked():
    s = c.init_state(2, MEAS, MVS)
    with pytest.raises(ValueError, match="measurements"):
        c.step(s, MEAS[None, :], 1.0, 1.0)


# ----------------------------------------------------------------------------- W3 and W3s


def test_w3_steady_state_mvs_drift_less_than_1e5_of_range_in_5_hours():
    """At W3's own steady point (steadystate.c) the PI loops sit within rounding of their SPs
    (e.g. column-bottom H2O 0.09343974 against SP 0.09344), so the MVs move, but by < 1e-5 of
    their range in 300 min (measured: 3.2e-6 on AC200, the largest)."""
    from opsynth.simulator.vam import steady

    s = c.init_state(1, steady.MEASUREMENTS, steady.MVS)
    meas = steady.MEASUREMENTS[None, :]
    for k in range(1, 301):
        s, mv = c.step(s, meas, float(k), 1.0)
    span = (T.u_hi - T.u_lo)[T.mv_loop]
    drift = np.abs(mv[0] - steady.MVS) / span
    assert drift.max() < 1e-5
    assert drift.max() > 0  # W3's point is not exactly at the set points


class W3sLoop:
    """One loop as W3s runs it, scalar, written from W3 Transmit.c / controller.c: a shift
    register of 1 + dead time x 60 slots at 1 s, an explicit-Euler lag, a positional PI."""

    def __init__(self, loop, meas0, mv0):
        L = col(loop)
        self.L = L
        self.lo, self.hi = T.y_lo[L], T.y_hi[L]
        self.ulo, self.uhi = T.u_lo[L], T.u_hi[L]
        self.kc, self.ti, self.act = T.kc[L], T.ti[L], T.act[L]
        self.p_only = T.kind[L] == c.KIND_P
        self.sp = T.setpoint[L]
        self.hc = T.scan_period[L]
        self.every = round(T.scan_period[L] * 60)  # in 1-s transmitter samples
        n_ded = 1 + round(T.dead_time[L] * 60)
        x0 = (meas0 - self.lo) / (self.hi - self.lo)
        self.reg = deque([x0] * n_ded, maxlen=n_ded)
        self.y = x0
        self.mv = mv0
        self.xi = (mv0 - self.ulo) / (self.uhi - self.ulo) - self.kc * self.act * (
            (self.sp - self.lo) / (self.hi - self.lo) - self.y
        )

    def sample(self, k, meas):
        x = min(max((meas - self.lo) / (self.hi - self.lo), 0.0), 1.0)
        self.reg.appendleft(x)  # shifts the register by one slot
        self.y = self.y + (self.reg[-1] - self.y) / 0.05 * (1.0 / 60.0)
        if k % self.every:
            return
        e = (self.sp - self.lo) / (self.hi - self.lo) - self.y
        if self.p_only:
            u = self.kc * self.act * e + self.xi
        else:
            u = self.kc * self.act * (e + self.hc * e / self.ti) + self.xi
        uc = min(max(u, 0.0), 1.0)
        if not self.p_only:
            self.xi = self.xi + self.hc * self.kc * self.act * e / self.ti + (uc - u)
        self.mv = uc * (self.uhi - self.ulo) + self.ulo


def test_reproduces_w3s_at_its_one_second_scan():
    """lag='euler' at h = 1 s is W3s's transmitter and controller procedure, analysers
    included (their 601-slot register at 1 s against our one-slot sample-and-hold)."""
    loops = [1, 6, 17, 20, 3]
    h = 1.0 / 60.0
    minutes = 21
    rng = np.random.default_rng(11)
    ref = {lp: W3sLoop(lp, MEAS[T.pv_column[col(lp)]], MVS[T.mv_column[col(lp)]]) for lp in loops}
    s = c.init_state(1, MEAS, MVS)
    meas = MEAS.copy()
    walk = np.cumsum(rng.normal(size=(minutes * 60, 43)), axis=0) * 2e-4 * np.abs(MEAS)
    worst = 0.0
    for k in range(1, minutes * 60 + 1):
        meas = MEAS + walk[k - 1]
        s, mv = c.step(s, meas[None, :], k * h, h, lag="euler")
        for lp, r in ref.items():
            r.sample(k, meas[T.pv_column[col(lp)]])
            j = T.mv_column[col(lp)]
            worst = max(worst, abs(mv[0, j] - r.mv) / (r.uhi - r.ulo))
    assert worst < 1e-12
    for lp, r in ref.items():  # and the loops did move
        assert r.mv != MVS[T.mv_column[col(lp)]], lp


# ----------------------------------------------------------------------------- continuous loops


def test_continuous_loops_are_steady_at_the_steady_state():
    s = c.init_state(3, MEAS, MVS)
    z = c.pack(s)
    assert z.shape == (3, c.N_CONTROLLER_STATES)
    dz = c.continuous_rhs(z, np.tile(MEAS, (3, 1)), s)
    assert np.all(dz == 0.0)
    np.testing.assert_allclose(c.continuous_mv(z, s), np.tile(MVS, (3, 1)), rtol=1e-14)
    cont = c.continuous_loops()
    assert [int(n) for n in T.number[~cont]] == [10, 13, 15, 17, 18, 20, 26]
    # continuous steps keep the clocks, so switching back to discrete steps has no jump
    for k in range(1, 4):
        s, _ = c.step(s, np.tile(MEAS, (3, 1)), float(k), 1.0, continuous=True)
        s = c.unpack(s, c.pack(s))
    assert np.all(s.last_scan[:, cont] == 3.0) and np.all(s.last_tx == 3.0)
    s, mv = c.step(s, np.tile(MEAS, (3, 1)), 4.0, 1.0)
    np.testing.assert_allclose(mv, np.tile(MVS, (3, 1)), rtol=1e-13)


def _tc205_toy(h_plant, minutes, drive):
    """Loop 21 (TC205: Kc 20, Ti 30) on a fast toy tray: dT/dt = (110 + g (Q - Q0) - T)/0.5,
    g = 60 degC per full reboiler range (half the CV span: loop gain 10). SP 110 -> 111."""
    g, tau = 60.0 / 1e5, 0.5
    q0 = MVS[20]

    def process(temp, q):
        return (110.0 + g * (q - q0) - temp) / tau

    return drive(process, c.set_setpoint(c.init_state(1, MEAS, MVS), 21, 111.0))


def _meas_with(temp):
    m = np.tile(MEAS, (np.shape(temp)[0], 1))
    m[:, 21] = temp
    return m


def _drive_discrete(h):
    def drive(process, s):
        temp = np.array([110.0])
        out = []
        for k in range(1, round(30.0 / h) + 1):
            s, mv = c.step(s, _meas_with(temp), k * h, h, lag="euler" if h < 0.05 else "exact")
            temp = temp + h * process(temp, mv[:, 20])  # explicit Euler on the toy at h
            if abs(k * h - round(k * h)) < 1e-9:
                out.append(temp[0])
        return np.array(out)

    return drive


def _toy_pattern():
    """Toy + controller states: each transmitter state sees itself; the tray T, TC205's
    transmitter and its I couple (3 colours instead of 53 columns)."""
    m = 1 + c.N_CONTROLLER_STATES
    sp = np.eye(m, dtype=bool)
    block = [0, 1 + col(21), 1 + 26 + col(21)]
    sp[np.ix_(block, block)] = True
    return ig.JacobianPattern.from_sparsity(sp)


TOY_PATTERN = _toy_pattern()


def _drive_continuous(h):
    def drive(process, s):
        X = np.concatenate([np.array([[110.0]]), c.pack(s)], axis=1)
        out = []
        for k in range(1, round(30.0 / h) + 1):
            s, _ = c.step(s, _meas_with(X[:, 0]), (k - 1) * h, h, continuous=True)

            def f(Z, s=s):
                mv = c.continuous_mv(Z[:, 1:], s)
                return np.concatenate(
                    [
                        process(Z[:, 0], mv[:, 20])[:, None],
                        c.continuous_rhs(Z[:, 1:], _meas_with(Z[:, 0]), s),
                    ],
                    axis=1,
                )

            X = ig.ros2(f, X, h, 1, pattern=TOY_PATTERN)
            s = c.unpack(s, X[:, 1:])
            out.append(X[0, 0])
        return np.array(out), s

    return drive


def test_continuous_loop_with_implicit_1min_steps_matches_the_1s_scan():
    """A tight loop (TC205, Kc 20) scanned once per 1-min step goes unstable; integrated with the
    plant by ROS2 at h = 1 min it follows W3s's 1-s scan."""
    ref = _tc205_toy(1.0 / 60.0, 30.0, _drive_discrete(1.0 / 60.0))
    per_step = _tc205_toy(1.0, 30.0, _drive_discrete(1.0))
    cont, s = _tc205_toy(1.0, 30.0, _drive_continuous(1.0))
    assert abs(ref[-1] - 111.0) < 0.05  # the reference settles on the new SP
    assert np.max(np.abs(per_step[10:] - 111.0)) > 5.0  # one PI update per minute: unstable
    assert np.max(np.abs(cont - ref)) < 0.1  # degC, over the whole 30 min
    assert abs(cont[-1] - 111.0) < 0.05
    assert s.pv[0, col(21)] == pytest.approx((cont[-1] - 0.0) / 120.0, abs=1e-3)


def test_continuous_clamp_stops_windup_and_manual_is_bumpless():
    s = c.init_state(2, MEAS, MVS)
    z = c.pack(s)
    L = col(6)
    m = np.tile(MEAS, (2, 1))
    s = c.set_setpoint(s, 6, 160.0)
    # SP 160, reading 150: e = 0.2 of span, u = 0.2 + I (0.6): inside the range
    dz = c.continuous_rhs(z, m, s)
    assert np.all(dz[:, 26 + L] > 0)  # not saturated yet: integrates
    z[:, 26 + L] = 1.0  # push u above 1
    assert np.all(c.continuous_mv(z, s)[:, 5] == 15000.0)
    dz = c.continuous_rhs(z, m, s)
    assert np.all(dz[:, 26 + L] == 0.0)  # saturated in the direction e pushes: frozen
    # manual on plant 0: the held value, I tracks it, AUTO again without a bump
    s = c.unpack(s, z)
    s = c.set_mode(s, 6, c.MANUAL, plants=[0], output=5000.0)
    s, _ = c.step(s, m, 1.0, 1.0, continuous=True)
    mv = c.continuous_mv(c.pack(s), s)
    assert mv[0, 5] == 5000.0 and mv[1, 5] == 15000.0
    assert c.continuous_rhs(c.pack(s), m, s)[0, 26 + L] == 0.0
    s = c.set_mode(s, 6, c.AUTO, plants=[0])
    assert c.continuous_mv(c.pack(s), s)[0, 5] == pytest.approx(5000.0, rel=1e-12)
