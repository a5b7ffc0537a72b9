"""Whole-plant malfunction scenarios: the data, the schedule, and how each moves the plant.

The closed-loop runs use a small runner of our own (``_run``): ``model.rhs`` with the control
structure in its continuous mode (``control.pack``/``continuous_mv``/``continuous_rhs``, the
analyser and fixed loops discrete in ``control.step(..., continuous=True)``) and ROS2 at
h = 1 min with a dense finite-difference Jacobian (stacked, one call) refreshed every 10 steps
and at every malfunction event, as helper E measured faithful to the 1-s scan. All scenarios
run together in one batch (one row each, plus the base case and three combinations) for 30
simulated minutes: about 4 s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields, replace
from typing import Any, NamedTuple

import numpy as np
import pytest

from opsynth.simulator.errors import ScenarioError
from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import control, model, steady, thermo
from opsynth.simulator.vam import integrate as ig
from opsynth.simulator.vam import layout as lay
from opsynth.simulator.vam import scenarios as sc
from opsynth.simulator.vam.reactor import catalyst_activity

N_X = lay.N_STATES
MI = lay.MEASUREMENT_INDEX
SOURCES = {"W1", "W2", "W3", "W3s", "W4", "ours"}


# ----------------------------------------------------------------------------- the runner
class Trace(NamedTuple):
    t: np.ndarray  # (k,) minutes, after each step
    true: np.ndarray  # (k, n, 43) process values
    seen: np.ndarray  # (k, n, 43) what the transmitters show
    mv: np.ndarray  # (k, n, 26) delivered by the final elements
    ctrl: np.ndarray  # (k, n, 26) what the controllers ask
    peak: np.ndarray  # (k, n) hottest reactor section
    c2h4: np.ndarray  # (k, n) fresh C2H4 delivered
    p_sep: np.ndarray  # (k, n) separator (suction) pressure
    x: np.ndarray  # (k, n, 246 + extra) states


def _tile(a: np.ndarray, reps: int) -> np.ndarray:
    return np.tile(a, (reps,) + (1,) * (a.ndim - 1))


def _tile_d(d: model.Disturbances, reps: int) -> model.Disturbances:
    kw = {
        f.name: _tile(getattr(d, f.name), reps) for f in fields(d) if getattr(d, f.name) is not None
    }
    return replace(d, **kw)


def _run(
    schedule: sc.FaultSchedule,
    minutes: int,
    h: float = 1.0,
    jac_every: int = 10,
    extra: Callable[[model.ModelResult], np.ndarray] | None = None,
) -> Trace:
    """Closed loop from W3's steady state; ``extra`` adds integrated quantities (d/dt =
    extra(result)) as states after the controller states."""
    n = schedule.n
    x = steady.states(n)
    u = steady.mvs(n)
    aux = model.initial_aux(x, u)
    r = model.rhs(x, u, model.Disturbances.none(n), aux)
    aux = r.aux_next
    cs = control.init_state(n, r.measurements, u)
    parts = [x, control.pack(cs)]
    n_extra = 0
    if extra is not None:
        n_extra = extra(r).shape[1]
        parts.append(np.zeros((n, n_extra)))
    X = np.concatenate(parts, axis=1)
    n_c = control.N_CONTROLLER_STATES
    mem = sc.FaultMemory.empty(n)
    events = schedule.events()
    stage: ig.StageMatrix | None = None
    rec: dict[str, list[np.ndarray]] = {k: [] for k in Trace._fields}
    for k in range(minutes):
        t = k * h
        mem = schedule.capture(t, r.measurements, r.delivered_mv, mem)
        d = schedule.disturbances(t, mem)
        moves = schedule.setpoints(t)
        for mv in moves:
            cs = control.set_setpoint(cs, mv.loop, mv.value, plants=mv.plants)
        cs, _ = control.step(cs, r.measurements, t, h, continuous=True)
        tiled: dict[int, tuple[Any, Any, Any]] = {}

        def f(
            Z: np.ndarray,
            d: Any = d,
            cs: Any = cs,
            aux: Any = aux,
            t: float = t,
            tiled: dict[int, tuple[Any, Any, Any]] = tiled,
        ) -> np.ndarray:
            reps = Z.shape[0] // n
            if reps > 1:
                if reps not in tiled:
                    tiled[reps] = (
                        _tile_d(d, reps),
                        type(cs)(*[_tile(a, reps) for a in cs]),
                        type(aux)(*[_tile(a, reps) for a in aux]),
                    )
                dd, cc, aa = tiled[reps]
            else:
                dd, cc, aa = d, cs, aux
            z = Z[:, N_X : N_X + n_c]
            res = model.rhs(Z[:, :N_X], control.continuous_mv(z, cc), dd, aa, t)
            out = [res.dx, control.continuous_rhs(z, res.measurements, cc)]
            if extra is not None:
                out.append(extra(res))
            return np.concatenate(out, axis=1)

        fx = None
        new_event = any(t - h < e <= t for e in events) or t == 0.0
        if stage is None or k % jac_every == 0 or new_event or moves:
            fx = f(X)
            stage = ig.stage_matrix(ig.fd_jacobian(f, X, fx, stack=True), h, "inverse")
        X = ig.ros2_step(f, X, stage, fx, step=k + 1)
        cs = control.unpack(cs, X[:, N_X : N_X + n_c])
        ctrl = control.continuous_mv(X[:, N_X : N_X + n_c], cs)
        r = model.rhs(X[:, :N_X], ctrl, d, aux, t + h)
        aux = r.aux_next
        for key, val in (
            ("t", np.array(t + h)),
            ("true", r.true_measurements),
            ("seen", r.measurements),
            ("mv", r.delivered_mv),
            ("ctrl", ctrl),
            ("peak", r.reactor_peak_temperature),
            ("c2h4", r.fresh_c2h4),
            ("p_sep", X[:, lay.SEPARATOR_P]),
            (
                "x",
                X[:, :N_X] if extra is None else np.concatenate([X[:, :N_X], X[:, -n_extra:]], 1),
            ),
        ):
            rec[key].append(np.array(val, copy=True))
    return Trace(*(np.stack(rec[k]) for k in Trace._fields))


# ----------------------------------------------------------------------------- data
def test_at_least_15_scenarios_with_params_sources_and_expectations():
    all_sc = sc.scenarios()
    assert len(all_sc) >= 15
    assert sc.DEFAULT_SCENARIO in all_sc
    assert "0.1 min" in all_sc["o2_feed_loss"].notes
    kinds = set()
    for name, s in all_sc.items():
        assert s.title and "\n" not in s.description and len(s.description) < 220, name
        assert {"start_min"} <= {p.name for p in s.params}, name
        for p in s.params:
            assert p.lo <= p.default <= p.hi and p.unit and p.description, (name, p.name)
        assert s.sources and all(src["document"] in SOURCES for src in s.sources), name
        assert s.expected and all(e for e in s.expected), name
        assert isinstance(s.notes, str)
        mals = s.malfunctions()
        assert mals
        kinds |= {m.kind for m in mals}
    # every kind of malfunction the brief names has a scenario
    assert kinds == set(sc.VamMalfunctionKind)


def test_mal03_has_the_feed_sections_parameters():
    from opsynth.simulator.scenarios import get_scenario as feed_scenario

    feed = {p.name: (p.lo, p.hi, p.default, p.unit) for p in feed_scenario("mal03").params}
    ours = {p.name: (p.lo, p.hi, p.default, p.unit) for p in sc.get_scenario("mal03").params}
    assert ours == feed


def test_resolve_rejects_bad_parameters_and_names():
    s = sc.get_scenario("pcv101_stuck")
    assert s.malfunctions({"position": 50})[0].magnitude == 0.5
    with pytest.raises(ScenarioError, match="outside its range"):
        s.resolve({"position": 150})
    with pytest.raises(ScenarioError, match="no parameter"):
        s.resolve({"nope": 1})
    with pytest.raises(ScenarioError, match="must be a number"):
        s.resolve({"position": "x"})
    with pytest.raises(ScenarioError, match="valid scenarios: mal03"):
        sc.get_scenario("nope")


def test_malfunction_validation_and_timing():
    K = sc.VamMalfunctionKind
    with pytest.raises(ScenarioError, match="not a kind"):
        sc.VamMalfunction("melt")  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="needs one of"):
        sc.VamMalfunction(K.VALVE_STUCK, 0.5, element="XV999")
    with pytest.raises(ScenarioError, match="acts on no element"):
        sc.VamMalfunction(K.COMPRESSOR_HEAD, 0.9, element="PCV101")
    with pytest.raises(ScenarioError, match="outside"):
        sc.VamMalfunction(K.FEED_LOSS, 1.5, element="O2")
    m = sc.VamMalfunction(K.COMPRESSOR_HEAD, 0.5, onset_min=10, ramp_min=4, duration_min=20)
    assert [m.progress(t) for t in (9, 10, 12, 14, 29, 30, 32, 34, 40)] == [
        0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 0.5, 0.0, 0.0,
    ]  # fmt: skip
    step = sc.VamMalfunction(K.FEED_LOSS, 0.0, onset_min=5, duration_min=5, element="HAc")
    assert [step.progress(t) for t in (4.9, 5, 9.9, 10)] == [0, 1, 1, 0]
    assert step.active(5) and not step.active(10)
    assert sc.FaultSchedule.build([[m], [step], []]).events() == (5, 10, 14, 30, 34)


def test_schedule_maps_malfunctions_to_the_models_hooks():
    K = sc.VamMalfunctionKind
    rows = [
        [],
        [sc.VamMalfunction(K.C2H4_SUPPLY_PRESSURE, 1.2)],
        [sc.VamMalfunction(K.VALVE_STUCK, 0.2, element="PCV101")],
        [sc.VamMalfunction(K.CATALYST_ACTIVITY, 0.8, ramp_min=10)],
        [
            sc.VamMalfunction(K.SENSOR_BIAS, 3.0, element="PC130.PV"),
            sc.VamMalfunction(K.SENSOR_FAIL, 0.6, element="LC211.PV"),
            sc.VamMalfunction(K.ANALYSER_ZERO, element="AI200"),
            sc.VamMalfunction(K.MV_FACTOR, 1.2, element="LCV130"),
        ],
        [sc.VamMalfunction(K.SETPOINT, 151.0, onset_min=2, ramp_min=4, element="TC140")],
    ]
    s = sc.FaultSchedule.build(rows)
    d = s.disturbances(20.0)
    none = model.Disturbances.none(6)
    p_nom = model.C2H4_SUPPLY_P_NOMINAL
    assert d.c2h4_supply_pressure[1] == pytest.approx(sc.P_ATM + 1.2 * (p_nom - sc.P_ATM))
    assert d.c2h4_supply_pressure[0] == p_nom
    assert d.mv_stuck is not None and np.isnan(d.mv_stuck[[0, 1, 3, 4, 5]]).all()
    assert d.mv_stuck[2, 1] == pytest.approx(0.2 * 7.56)
    assert d.catalyst_age is not None
    act = catalyst_activity(np.array([[150.0]]), d.catalyst_age[3:4])
    assert act[0, 0] == pytest.approx(0.8, rel=1e-12) and d.catalyst_age[0] == 0
    assert d.measurement_bias is not None and d.measurement_bias[4, MI["PC130.PV"]] == 3.0
    assert d.measurement_hold is not None and d.measurement_hold[4, MI["LC211.PV"]] == 0.6
    assert d.analyser_bottoms[4] == 0 and d.analyser_bottoms[0] == 1
    assert d.mv_factor is not None and d.mv_factor[4, 25] == 1.2 and d.mv_factor[0, 25] == 1
    # what the schedule leaves alone is the base case
    np.testing.assert_array_equal(d.o2_feed, none.o2_feed)
    assert d.compressor_head is None and d.reactor_cooling is None
    # a set point moves only while it ramps, then it is the operator's
    assert s.setpoints(1.0) == ()
    (move,) = s.setpoints(4.0)
    assert move.loop == "TC140" and list(move.plants) == [5]
    assert move.value[5] == pytest.approx(159.17 + (151.0 - 159.17) * 0.5)
    assert s.setpoints(6.0)[0].value[5] == pytest.approx(151.0) and s.setpoints(7.0) == ()
    # off the caller's grid: with its step dt, the ramp's end is applied at the next call
    assert s.setpoints(6.5) == () and s.setpoints(6.5, dt=1.0)[0].value[5] == pytest.approx(151.0)
    step = sc.FaultSchedule.build([[sc.VamMalfunction(K.SETPOINT, 160, 2.5, element="TC140")]])
    assert step.setpoints(3.0) == () and step.setpoints(3.0, dt=1.0)[0].value[0] == 160.0
    assert step.setpoints(4.0, dt=1.0) == ()
    # an empty schedule gives the base case
    empty = sc.FaultSchedule.build([[], []]).disturbances(3.0)
    for f in fields(empty):
        np.testing.assert_array_equal(
            getattr(empty, f.name), getattr(model.Disturbances.none(2), f.name)
        )


def test_capture_freezes_at_onset_and_clears_after():
    K = sc.VamMalfunctionKind
    s = sc.FaultSchedule.build(
        [
            [sc.VamMalfunction(K.SENSOR_FREEZE, element="AI190", onset_min=2, duration_min=3)],
            [sc.VamMalfunction(K.VALVE_STUCK, -1.0, onset_min=1, element="FV102")],
        ]
    )
    meas = np.tile(steady.W3_MEASUREMENTS, (2, 1))
    mv = steady.mvs(2)
    mem = s.capture(0.0, meas, mv)
    assert np.isnan(mem.hold).all() and np.isnan(mem.stuck).all()
    mem = s.capture(2.0, meas, mv, mem)
    cols = [MI[t] for t in lay.MEASUREMENT_TAGS if t.startswith("AI190.")]
    np.testing.assert_array_equal(mem.hold[0, cols], meas[0, cols])
    assert mem.stuck[1, 0] == mv[1, 0]
    later = meas + 1.0
    mem = s.capture(3.0, later, mv * 2, mem)  # keeps the onset values
    np.testing.assert_array_equal(mem.hold[0, cols], meas[0, cols])
    d = s.disturbances(3.0, mem)
    assert d.measurement_hold is not None and d.mv_stuck is not None
    np.testing.assert_array_equal(d.measurement_hold[0, cols], meas[0, cols])
    assert d.mv_stuck[1, 0] == mv[1, 0]
    r = model.rhs(steady.states(2), mv * 1.1, d, model.initial_aux(steady.states(2), mv))
    assert r.delivered_mv[1, 0] == mv[1, 0] and r.delivered_mv[0, 0] == mv[0, 0] * 1.1
    np.testing.assert_array_equal(r.measurements[0, cols], meas[0, cols])
    mem = s.capture(5.0, later, mv, mem)  # the freeze is over
    assert np.isnan(mem.hold).all()


def test_hooks_are_listed_for_the_plant_definition():
    hooks = {h.kind: h for h in sc.malfunction_hooks()}
    assert set(hooks) == {k.value for k in sc.VamMalfunctionKind}
    assert "PCV101" in hooks["valve_stuck"].elements
    assert "TC140" in hooks["setpoint"].elements
    assert hooks["compressor_head"].elements == ()


def test_mal03_pcv101_passes_flow_by_opening_and_sqrt_dp():
    """PCV101: F = MV 2 (the opening's flow at the base case) x Y p1 sqrt(x) / base; at the
    base-case pressures it passes MV 2 exactly, and at 1.2 x header gauge ~1.5 x."""
    x = steady.states(3)
    u = steady.mvs(3)
    s = sc.FaultSchedule.build(
        [[], *[sc.get_scenario("mal03").malfunctions({"magnitude": f}) for f in (1.2, 0.9)]]
    )
    r = model.rhs(x, u, s.disturbances(0.0), model.initial_aux(x, u))
    assert r.fresh_c2h4[0] == pytest.approx(u[0, 1], rel=1e-12)
    assert 1.4 < r.fresh_c2h4[1] / u[0, 1] < 1.6
    assert 0.5 < r.fresh_c2h4[2] / u[0, 1] < 0.7
    dp = np.array([r.absorber_pressure[0]])
    for f, flow in ((1.2, r.fresh_c2h4[1]), (0.9, r.fresh_c2h4[2])):
        p1 = np.array([sc.P_ATM + f * (model.C2H4_SUPPLY_P_NOMINAL - sc.P_ATM)])
        ratio = model.c2h4_valve_shape(p1, dp) / model.c2h4_valve_shape(
            np.array([model.C2H4_SUPPLY_P_NOMINAL]), dp
        )
        assert flow / (u[0, 1] * ratio[0]) == pytest.approx(1.0, rel=1e-9)


# ----------------------------------------------------------------------------- responses
COMBOS: dict[str, list[str]] = {
    "c2h6+AI190 hold": ["c2h6_feed_step", "analyser_gas_hold"],
    "decay+TC140 freeze": ["catalyst_decay", "tc140_freeze"],
}


@pytest.fixture(scope="module")
def batch() -> tuple[dict[str, int], Trace]:
    names = list(sc.scenarios())
    rows: list[tuple[sc.VamMalfunction, ...]] = [()]
    index = {"base": 0}
    for nm in names:
        index[nm] = len(rows)
        rows.append(sc.get_scenario(nm).malfunctions())
    index["mal03 0.9"] = len(rows)
    rows.append(sc.get_scenario("mal03").malfunctions({"magnitude": 0.9}))
    for label, parts in COMBOS.items():
        index[label] = len(rows)
        rows.append(tuple(m for p in parts for m in sc.get_scenario(p).malfunctions()))
    return index, _run(sc.FaultSchedule.build(rows), 30)


def _get(tr: Trace, row: int, tag: str, what: str = "true") -> np.ndarray:
    if what in ("mv", "ctrl"):
        return getattr(tr, what)[:, row, lay.MV_TAGS.index(tag)]
    return getattr(tr, what)[:, row, MI[tag]]


def _at(tr: Trace, minute: int) -> int:
    return int(np.flatnonzero(tr.t == minute)[0])


def test_base_case_holds_still(batch):
    ix, tr = batch
    b = ix["base"]
    for tag, tol in (("PC130.PV", 0.05), ("TC140.PV", 0.02), ("LC160.PV", 0.005)):
        v = _get(tr, b, tag)
        assert np.abs(v - v[0]).max() < tol, tag
    assert np.isfinite(tr.x).all()


def test_mal03_pressure_rises_pcv101_closes_not_settled_at_30_min(batch):
    ix, tr = batch
    i, b = ix["mal03"], ix["base"]
    p = _get(tr, i, "PC130.PV")
    mv2 = _get(tr, i, "PCV101", "mv")
    assert tr.c2h4[0, i] > 1.3 * tr.c2h4[0, b]  # the flow jumps at once
    assert np.all(np.diff(mv2[:15]) < 0) and mv2[-1] < 0.85 * _get(tr, b, "PCV101", "mv")[-1]
    assert p[_at(tr, 10)] > 132.0  # psia; SP 128
    assert abs(p[-1] - 128.0) > 3.0 and abs(p[-1] - p[-2]) > 0.02  # not settled at 30 min
    # downstream: more C2H4 in the reactor feed, and the vaporizer pressure follows the loop
    assert _get(tr, i, "AI140.C2H4")[_at(tr, 10)] > _get(tr, b, "AI140.C2H4")[_at(tr, 10)] + 0.01
    assert _get(tr, i, "PC131.PV")[_at(tr, 10)] > 132.0
    # the other direction: 0.9 x header pressure, less flow, PC130 opens PCV101
    j = ix["mal03 0.9"]
    assert tr.c2h4[0, j] < 0.85 * tr.c2h4[0, b]
    assert _get(tr, j, "PCV101", "mv")[-1] > 1.1 * _get(tr, b, "PCV101", "mv")[-1]
    assert _get(tr, j, "PC130.PV")[_at(tr, 10)] < 127.0


def test_c2h6_builds_up_and_the_purge_opens(batch):
    ix, tr = batch
    i, b = ix["c2h6_feed_step"], ix["base"]
    assert _get(tr, i, "AI190.C2H6")[-1] > _get(tr, b, "AI190.C2H6")[-1] + 5e-4
    assert _get(tr, i, "FV191", "mv")[-1] > 1.002 * _get(tr, b, "FV191", "mv")[-1]


def test_hac_feed_loss_dips_the_tank_and_lc220_recovers(batch):
    ix, tr = batch
    i, b = ix["hac_feed_loss"], ix["base"]
    lvl = _get(tr, i, "LC220.PV")
    assert lvl[: _at(tr, 6)].min() < _get(tr, b, "LC220.PV")[0] - 0.05
    assert _get(tr, i, "LCV220", "mv")[_at(tr, 5)] > 1.5 * _get(tr, b, "LCV220", "mv")[0]
    assert abs(lvl[-1] - _get(tr, b, "LC220.PV")[-1]) < 0.01


def test_o2_loss_goes_to_hot_recycle_and_does_not_run_away(batch):
    ix, tr = batch
    i, b = ix["o2_feed_loss"], ix["base"]
    o2 = _get(tr, i, "AI140.O2")
    assert o2[_at(tr, 2) : _at(tr, 5) + 1].max() < 0.035  # 7.5 % normally
    assert _get(tr, i, "FV102", "ctrl")[_at(tr, 2)] == pytest.approx(2.268)  # AC140 at its limit
    t_exit = _get(tr, i, "TC140.PV")
    assert t_exit[_at(tr, 5)] < _get(tr, b, "TC140.PV")[0] - 5.0  # no reaction: it cools
    assert _get(tr, i, "TC141", "mv")[_at(tr, 5)] > _get(tr, b, "TC141", "mv")[0] + 3.0
    assert abs(t_exit[-1] - 159.17) < 1.0


def test_o2_loss_restart_stays_below_200_degc():
    """When the O2 returns, AC140 is still at its limit (4.3 x the normal O2) for a moment: the
    hot spot must stay below W2's 200 degC. At h = 1 min ROS2 overshoots this transient (peak
    227-246 degC); the peak falls as h does (0.2 min: 202, 0.1: 186, 0.05: 176 degC), so the
    h = 0.1 min run here is conservative."""
    s = sc.FaultSchedule.build([sc.get_scenario("o2_feed_loss").malfunctions()])
    tr = _run(s, 100, h=0.1, jac_every=10)
    assert tr.peak.max() < 200.0
    assert tr.true[:, 0, MI["TC140.PV"]].min() < 159.17 - 10.0  # it did cool in hot recycle


def test_vaporizer_liquid_up(batch):
    ix, tr = batch
    i, b = ix["vaporizer_liquid_up"], ix["base"]
    assert _get(tr, i, "LCV130", "mv")[0] == pytest.approx(1.2 * 2.1924, rel=1e-6)
    k = _at(tr, 10)
    assert _get(tr, i, "LC220.PV")[k] < _get(tr, b, "LC220.PV")[k] - 0.02
    assert _get(tr, i, "HV130", "mv")[k] > 1.1 * _get(tr, b, "HV130", "mv")[k]
    assert _get(tr, i, "LCV220", "mv")[k] > 1.2 * _get(tr, b, "LCV220", "mv")[k]


def test_column_feed_loss_fills_the_bases_and_drains_the_column(batch):
    ix, tr = batch
    i, b = ix["column_feed_loss"], ix["base"]
    k5 = _at(tr, 5)
    assert _get(tr, i, "LC160.PV")[k5] > _get(tr, b, "LC160.PV")[k5] + 0.05
    assert _get(tr, i, "LC180.PV")[k5] > _get(tr, b, "LC180.PV")[k5] + 0.03
    assert _get(tr, i, "LC200.PV")[: _at(tr, 15)].min() < _get(tr, b, "LC200.PV")[0] - 0.05
    for tag in ("LC160.PV", "LC180.PV", "LC200.PV"):
        assert abs(_get(tr, i, tag)[-1] - 0.5) < 0.03, tag


def test_catalyst_decay_needs_a_hotter_shell(batch):
    ix, tr = batch
    i, b = ix["catalyst_decay"], ix["base"]
    assert _get(tr, i, "TC141", "mv")[-1] > _get(tr, b, "TC141", "mv")[-1] + 2.0
    assert _get(tr, i, "AI190.O2")[-1] > _get(tr, b, "AI190.O2")[-1] + 0.003
    assert _get(tr, i, "FV102", "mv")[-1] < 0.9 * _get(tr, b, "FV102", "mv")[-1]


def test_production_rate_change_by_the_reactor_temperature(batch):
    ix, tr = batch
    i, b = ix["production_rate_change"], ix["base"]
    assert abs(_get(tr, i, "TC140.PV")[-1] - 151.0) < 1.5
    assert _get(tr, i, "TC141", "mv")[-1] < _get(tr, b, "TC141", "mv")[-1] - 2.0
    assert _get(tr, i, "FV102", "mv")[-1] < 0.95 * _get(tr, b, "FV102", "mv")[-1]  # less O2 used


def test_analyser_holds_its_last_value_while_the_process_moves(batch):
    ix, tr = batch
    i, alone = ix["c2h6+AI190 hold"], ix["c2h6_feed_step"]
    seen = _get(tr, i, "AI190.C2H6", "seen")
    assert np.all(seen == seen[0])
    assert _get(tr, i, "AI190.C2H6")[-1] > seen[0] + 5e-4
    purge = _get(tr, i, "FV191", "mv")
    assert np.ptp(purge) < 1e-12 < np.ptp(_get(tr, alone, "FV191", "mv"))
    j = ix["analyser_bottoms_hold"]
    assert np.ptp(_get(tr, j, "AI200.H2O", "seen")) == 0.0
    # AC200 sees a constant sample (0.09344 against its SP 0.0934: the integral creeps by 2e-6)
    assert np.ptp(_get(tr, j, "FV201", "mv")) < 1e-4


def test_analyser_reading_zero_cuts_the_reflux(batch):
    ix, tr = batch
    i, b = ix["analyser_bottoms_zero"], ix["base"]
    assert np.all(_get(tr, i, "AI200.H2O", "seen") == 0.0)
    assert _get(tr, i, "FV201", "mv")[-1] < 0.7 * _get(tr, b, "FV201", "mv")[-1]


def test_stuck_valves(batch):
    ix, tr = batch
    i, b = ix["pcv101_stuck"], ix["base"]
    assert np.all(_get(tr, i, "PCV101", "mv") == pytest.approx(0.2 * 7.56))
    p = _get(tr, i, "PC130.PV")
    assert p[-1] > 136.0 and p[-1] > p[_at(tr, 15)]
    ctrl = _get(tr, i, "PCV101", "ctrl")  # PC130 closes the valve that does not move
    assert np.all(np.diff(ctrl) < 0) and ctrl[-1] < 0.7 * _get(tr, b, "PCV101", "mv")[-1]
    j = ix["lcv160_stuck"]
    assert np.all(_get(tr, j, "LCV160", "mv") == pytest.approx(0.4 * 4.536))
    lvl = _get(tr, j, "LC160.PV")
    assert lvl[-1] > _get(tr, b, "LC160.PV")[-1] + 0.1 and np.all(np.diff(lvl) > 0)


def test_transmitter_bias_moves_the_true_pressure(batch):
    ix, tr = batch
    i, b = ix["pc130_bias"], ix["base"]
    np.testing.assert_allclose(_get(tr, i, "PC130.PV", "seen") - _get(tr, i, "PC130.PV"), 3.0)
    assert _get(tr, i, "PCV101", "mv")[0] < _get(tr, b, "PCV101", "mv")[0]
    assert _get(tr, i, "PC130.PV")[-1] < 128.0 - 1.5


def test_frozen_transmitter_stops_its_loop(batch):
    ix, tr = batch
    i, alone = ix["decay+TC140 freeze"], ix["catalyst_decay"]
    assert np.ptp(_get(tr, i, "TC140.PV", "seen")) == 0.0
    assert np.ptp(_get(tr, i, "TC141", "mv")) < 1e-4  # TC140 holds its output (+3 alone)
    drop_frozen = 159.17 - _get(tr, i, "TC140.PV")[-1]
    drop_alone = 159.17 - _get(tr, alone, "TC140.PV")[-1]
    assert drop_frozen > drop_alone + 0.5  # no correction: the reactor cools further


def test_compressor_degradation(batch):
    ix, tr = batch
    i, b = ix["compressor_degradation"], ix["base"]
    k = _at(tr, 10)
    assert _get(tr, i, "PC130.PV")[k] < 128.0 - 2.0
    assert _get(tr, i, "PCV101", "mv")[k] > 1.03 * _get(tr, b, "PCV101", "mv")[k]
    assert tr.p_sep[k, i] > tr.p_sep[k, b] + 1.0  # the loss is taken up on the suction side


def test_separator_cooling_water_loss(batch):
    ix, tr = batch
    i, b = ix["separator_cw_loss"], ix["base"]
    assert _get(tr, i, "TC160.PV")[_at(tr, 4)] > 40.0 + 3.0
    assert _get(tr, i, "TCV160", "mv")[_at(tr, 10)] > _get(tr, b, "TCV160", "mv")[0] + 20.0
    assert _get(tr, i, "LC160.PV")[-1] < _get(tr, b, "LC160.PV")[-1] - 0.03
    assert _get(tr, i, "AI190.VAc")[-1] > 1.5 * _get(tr, b, "AI190.VAc")[-1]


def test_steam_drum_cooling_loss(batch):
    ix, tr = batch
    i, b = ix["steam_drum_cooling_loss"], ix["base"]
    t_exit = _get(tr, i, "TC140.PV")
    assert t_exit.max() > 159.17 + 10.0
    assert _get(tr, i, "TC141", "mv")[_at(tr, 10)] < _get(tr, b, "TC141", "mv")[0] - 10.0
    assert tr.peak[:, i].max() < 200.0 and abs(t_exit[-1] - 159.17) < 3.0


def test_decanter_level_instrument_failure_drains_the_decanter(batch):
    ix, tr = batch
    i, b = ix["decanter_level_failure"], ix["base"]
    assert np.all(_get(tr, i, "LC211.PV", "seen") == 0.6)
    assert _get(tr, i, "LC211.PV")[-1] < 0.2
    assert _get(tr, i, "LCV211", "mv")[-1] > 1.2 * _get(tr, b, "LCV211", "mv")[-1]


# ----------------------------------------------------------------------------- mass balances
_KPA_PER_PSI = 101.325 / 14.696
_R_KPA = 8.314
_SIX = [cst.O2, cst.CO2, cst.C2H4, cst.VAC, cst.H2O, cst.HAC]


def _seven(six: np.ndarray) -> np.ndarray:
    return np.concatenate([six[..., :3], 1.0 - six.sum(-1, keepdims=True), six[..., 3:]], -1)


def _three(vac: np.ndarray, hac: np.ndarray) -> np.ndarray:
    x = np.zeros((*vac.shape, 7))
    x[..., cst.VAC], x[..., cst.HAC], x[..., cst.H2O] = vac, hac, 1.0 - vac - hac
    return x


def _vessel(x7: np.ndarray, level: np.ndarray, volume: float) -> np.ndarray:
    return (thermo.liquid_molar_density(x7) * level * volume)[..., None] * x7


def holdup(x: np.ndarray, p_reactor: np.ndarray) -> np.ndarray:
    """(n, 7) kmol of each component held in the plant: the vaporizer, separator, absorber base,
    column base, decanter phases and HAc tank liquids (c level V), the absorber and column
    trays (M x), the gas loop (V P/(R T_V)) and the reactor gas (eps V C; C2H6 from the ideal
    gas total at ``p_reactor``, W3's reactor has no C2H6 state). Vapour elsewhere has no
    holdup in W3's model."""
    from opsynth.simulator.vam import absorber, column, hac_tank, reactor, separator, vaporizer

    v = x[:, lay.VAPORIZER]
    H = _vessel(_seven(v[:, :6]), v[:, 6], vaporizer.WORKING_VOLUME)
    r = x[:, lay.REACTOR].reshape(-1, 7, lay.N_REACTOR_SECTIONS)
    c_tot = p_reactor[:, None] * _KPA_PER_PSI / (_R_KPA * (r[:, 6] + cst.T_REF_K))
    C = np.zeros((x.shape[0], 7, lay.N_REACTOR_SECTIONS))
    C[:, _SIX], C[:, cst.C2H6] = r[:, :6], c_tot - r[:, :6].sum(1)
    H = H + C.sum(-1) * reactor.EPS * reactor.SECTION_VOLUME
    s = x[:, lay.SEPARATOR]
    H = H + _vessel(_seven(s[:, :6]), s[:, 6], separator.WORKING_VOLUME)
    N_gas = separator.GAS_VOLUME * s[:, 14] * _KPA_PER_PSI / (_R_KPA * (s[:, 15] + 273.15))
    H = H + N_gas[:, None] * _seven(s[:, 8:14])
    a = x[:, lay.ABSORBER]
    xa = _seven(a[:, :48].reshape(-1, 6, 8).transpose(0, 2, 1))
    H = H + (a[:, 48:56, None] * xa).sum(1)
    H = H + _vessel(_seven(a[:, 64:70]), a[:, 70], absorber.WORKING_VOLUME)
    col = x[:, lay.COLUMN]
    H = H + (col[:, 40:60, None] * _three(col[:, 0:20], col[:, 20:40])).sum(1)
    for i0, vol in ((60, column.V_BASE), (63, column.V_ORGANIC), (66, column.V_AQUEOUS)):
        H = H + _vessel(_three(col[:, i0], col[:, i0 + 1]), col[:, i0 + 2], vol)
    t = x[:, lay.HAC_TANK]
    return H + _vessel(_three(t[:, 0], t[:, 1]), t[:, 2], hac_tank.WORKING_VOLUME)


_NU = np.stack([cst.NU_R1, cst.NU_R2])


def _net(res: model.ModelResult) -> np.ndarray:
    """(n, 7) kmol/min: in - out across the plant boundary + made by the reactions. In: fresh
    O2 (FV102), fresh C2H4 + C2H6 (PCV101), fresh HAc (LCV220). Out: CO2 removed (FV190's
    unit), purge (FV191), organic product (LCV211), aqueous product (LCV212)."""
    out: np.ndarray = res.boundary_in - res.boundary_out + res.reaction_extents @ _NU
    return out


def test_every_unit_conserves_every_component_along_a_malfunction(batch):
    """d(holdup)/dt (by central differences along dx) = in - out + reactions at states of the
    closed-loop runs, within 1e-6 kmol/min for all but C2H6: the reactor has no C2H6 state (its
    C2H6 is the ideal-gas total minus the rest), so its C2H6 follows P and T, not a balance."""
    ix, tr = batch
    rows = [ix[nm] for nm in ("mal03", "o2_feed_loss", "column_feed_loss", "separator_cw_loss")]
    K = [0, 4, 14]  # after 1, 5 and 15 minutes
    X = tr.x[K][:, rows].reshape(-1, N_X)
    mal = [sc.get_scenario(nm).malfunctions() for nm in ("mal03", "o2_feed_loss")]
    mal += [sc.get_scenario(nm).malfunctions() for nm in ("column_feed_loss", "separator_cw_loss")]
    d = sc.FaultSchedule.build([m for _ in K for m in mal]).disturbances(1.0)
    u = tr.mv[K][:, rows].reshape(-1, lay.N_MVS)
    res = model.rhs(X, u, replace(d, mv_stuck=None, mv_factor=None), model.initial_aux(X, u))
    p = res.true_measurements[:, 0]
    eps = 1e-4
    dH = (holdup(X + eps * res.dx, p) - holdup(X - eps * res.dx, p)) / (2 * eps)
    err = np.abs(dH - _net(res))
    others = [j for j in range(7) if j != cst.C2H6]
    assert err[:, others].max() < 1e-6
    assert err[:, cst.C2H6].max() < 0.1  # kmol/min; reported, not a balance
    # W3's own formulation (density held constant in the level balances, the gas loop's psia
    # slip) does not conserve: the same check is off by up to ~0.1-1 kmol/min there
    res3 = model.rhs(X, u, d, model.initial_aux(X, u), w3_exact=True)
    dH3 = (holdup(X + eps * res3.dx, p) - holdup(X - eps * res3.dx, p)) / (2 * eps)
    assert np.abs(dH3 - _net(res3))[:, others].max() > 1e-3


def test_component_balances_close_over_60_minutes_of_mal03():
    """60 closed-loop minutes of MAL03 (header at 1.2 x): each component's holdup change equals
    the integrated boundary flows and reactions (``_net``: in = fresh O2, fresh C2H4 with its
    C2H6, fresh HAc; out = CO2 removed, purge, organic and aqueous products) within 0.1 % of
    the larger of its 60-min throughput and its holdup; C2H6 within 0.5 % (the reactor has no
    C2H6 state, above). The flows are integrated as extra states by the same ROS2 steps
    (h = 0.5 min). The model itself conserves to 1e-6 kmol/min (previous test); what is left
    is the integrator's: ROS2 keeps no nonlinear invariant (holdups are c l V x and M x). On the
    column-feed loss (a pump stop and restart) the same closure is 2.8 % (VAc) at h = 0.5 min
    and halves with h: the fast transients at the switches."""
    s = sc.FaultSchedule.build([sc.get_scenario("mal03").malfunctions()])
    tr = _run(
        s, 120, h=0.5, jac_every=10, extra=lambda r: np.concatenate([_net(r), r.boundary_in], 1)
    )
    x0, u0 = steady.states(1), steady.mvs(1)
    r0 = model.rhs(x0, u0, model.Disturbances.none(1), model.initial_aux(x0, u0))
    h0 = holdup(x0, r0.true_measurements[:, 0])
    h1 = holdup(tr.x[-1, :, :N_X], tr.true[-1, :, 0])
    cum_net, cum_in = tr.x[-1, :, N_X : N_X + 7], tr.x[-1, :, N_X + 7 :]
    assert tr.t[-1] == 60.0 and cum_in[0, cst.C2H4] > 45.0  # kmol of fresh C2H4 in the hour
    rel = np.abs(h1 - h0 - cum_net) / np.maximum(np.abs(cum_in), h0)
    others = [j for j in range(7) if j != cst.C2H6]
    assert rel[0, others].max() < 1e-3, rel
    assert rel[0, cst.C2H6] < 5e-3, rel


def test_vam_plant_runs_the_scenarios_as_this_runner_does(batch):
    """Helper G's running plant (``VamPlant``) drives the same schedule (capture, disturbances,
    set-point moves): after 30 min its readings agree with this file's runner within 2 % of
    each reading's size (both ROS2 at 1 min; the Jacobians are refreshed at other times). The
    rows chosen trip nothing (a stuck-open PCV101 trips the gas-loop pressure limit at 12 min
    there, and at 1 min steps the O2-loss restart overshoots the 200 degC peak trip)."""
    from opsynth.simulator.vam.plant import VamPlant

    ix, tr = batch
    names = ["mal03", "production_rate_change", "decay+TC140 freeze", "decanter_level_failure"]
    rows = [
        tuple(m for p in COMBOS.get(nm, [nm]) for m in sc.get_scenario(p).malfunctions())
        for nm in names
    ]
    plant = VamPlant(len(rows), rows)
    plant.advance(30)
    assert plant.trips() == ()
    ours = tr.seen[-1, [ix[nm] for nm in names]]
    size = np.abs(tr.seen[:, ix["base"]]).max(axis=0) + 1e-9
    np.testing.assert_array_less(np.abs(plant.readings.measurements - ours) / size, 2e-2)
    assert plant.readings.measurements[3, MI["LC211.PV"]] == 0.6  # the failed level reading
