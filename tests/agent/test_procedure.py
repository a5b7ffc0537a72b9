"""Procedure extraction: merged steps, KPIs on known trajectories, the limit check, JSON."""

import json

import numpy as np
import pytest
from pydantic import TypeAdapter

from opsynth.agent import MAL03_STEP_ID, Element, Objective, spec_for
from opsynth.agent.procedure import (
    HOLD_NOTE,
    KEEP_REWARD,
    Procedure,
    RewardSeries,
    Trajectory,
    check_limits,
    compute_kpis,
    extract_steps,
    hold_procedure,
    synthesize_procedure,
)


def _traj(pv, label="proposed"):
    t = tuple(float(i) for i in range(len(pv)))
    signals = {"PC130.PV": tuple(pv)}
    reward = tuple(float(max(0, 1 - 50 * abs(p - 0.784))) for p in pv[1:])
    return Trajectory(label, t, signals, {}, RewardSeries(reward, sum(reward)), False, None)


def test_small_changes_merge_into_the_next_step():
    el = (Element.for_tag("PC130.SV"),)
    values = np.array([[0.70], [0.701], [0.703], [0.703], [0.72]])
    steps, in_force = extract_steps(values, np.array([0.784]), el, {"PC130.SV": 0.0025})
    assert [(s.t_min, round(s.value, 3), round(s.change, 3)) for s in steps] == [
        (0, 0.70, -0.084),
        (2, 0.703, 0.003),
        (4, 0.72, 0.017),
    ]
    np.testing.assert_allclose(in_force[:, 0], [0.70, 0.70, 0.703, 0.703, 0.72])


def test_kpis_on_a_known_trajectory():
    pv = [0.784, 0.804, 0.794, 0.786, 0.787, 0.785, 0.784]
    k = compute_kpis(Objective(), _traj(pv))
    assert k.reward == pytest.approx(0 + 0.5 + 0.9 + 0.85 + 0.95 + 1.0)
    assert k.iae == pytest.approx(0.020 + 0.010 + 0.002 + 0.003 + 0.001 + 0.0)
    assert k.peak_deviation == pytest.approx(0.020)
    assert k.settle_min == 3  # from minute 3 on within 0.005 MPa
    # PC130.PV alarm_hi 0.834 is 0.05 above normal: margin 1 - 0.020/0.05
    assert k.limit_margin == pytest.approx(0.6)
    assert (k.limit_margin_tag, k.limit_margin_kind) == ("PC130.PV", "alarm_hi")


def test_never_settling_gives_none():
    k = compute_kpis(Objective(), _traj([0.784, 0.80, 0.80]))
    assert k.settle_min is None


def test_limit_check_flags_every_crossing_and_judges_the_proposed_run():
    ok = check_limits({"pid": _traj([0.784, 0.84, 0.87], "pid")})
    kinds = {(v.run, v.kind) for v in ok.violations}
    assert kinds == {("pid", "alarm_hi"), ("pid", "trip_hi")}
    assert ok.ok  # the proposed run is clean (absent)
    bad = check_limits({"proposed": _traj([0.784, 0.70])})
    assert not bad.ok
    assert [(v.kind, v.t_min, v.worst) for v in bad.violations] == [("alarm_lo", 1.0, 0.70)]


def _rule(obs):  # obs[:, 1] is PC130.PV as (PV - 0.784) / 0.75
    pv = 0.784 + 0.75 * obs[:, 1]
    sv = np.clip(0.784 - 20 * (pv - 0.784), 0.5, 0.86)
    return (2 * (sv - 0.5) / 0.36 - 1)[:, None]


def _json(proc):
    return json.loads(
        json.dumps(TypeAdapter(Procedure).dump_python(proc, mode="json"), allow_nan=False)
    )


def test_synthesize_procedure_with_a_rule_policy_is_json_safe():
    spec = spec_for(MAL03_STEP_ID)
    proc = synthesize_procedure(spec, {"magnitude": 1.2}, _rule, oracle_iterations=5)
    d = _json(proc)
    assert TypeAdapter(Procedure).validate_python(d) == proc  # the JSON reads back whole
    assert set(d["kpis"]) == {"proposed", "pid", "oracle"}
    assert d["kpis"]["proposed"]["reward"] > 20 > d["kpis"]["pid"]["reward"]
    assert d["kpis"]["oracle"]["reward"] >= d["kpis"]["proposed"]["reward"] - 0.5
    # at t = 0 PV is still normal, so the rule's first move is at minute 1
    assert d["steps"][0]["t_min"] == 1 and d["steps"][0]["element"] == "PC130.SV"
    assert all(abs(s["change"]) >= proc.tolerance["PC130.SV"] for s in d["steps"])
    assert len(d["trajectories"]["pid"]["signals"]["FI101.PV"]) == 31
    assert d["kpis"]["proposed"]["reward"] >= KEEP_REWARD * proc.policy_reward
    assert d["limit_check"]["ok"] is True


def test_the_operator_procedure_is_the_coarsest_merge_that_keeps_the_reward():
    spec = spec_for(MAL03_STEP_ID)
    params = {"magnitude": 1.2}
    fine = synthesize_procedure(spec, params, _rule, oracle_iterations=5, merge_fractions=(0.005,))
    chosen = synthesize_procedure(spec, params, _rule, oracle_iterations=5, keep_reward=0.95)
    assert len(chosen.steps) < len(fine.steps)
    assert chosen.kpis["proposed"].reward >= 0.95 * chosen.policy_reward
    # a coarser tolerance than the chosen one loses more than the 5 % it may lose
    coarsest = synthesize_procedure(
        spec, params, _rule, oracle_iterations=5, merge_fractions=(0.05,)
    )
    if coarsest.tolerance != chosen.tolerance:
        assert coarsest.kpis["proposed"].reward < 0.95 * coarsest.policy_reward


def test_hold_procedure_has_the_same_shape_and_pid_as_the_proposed_run():
    spec = spec_for(MAL03_STEP_ID)
    held = hold_procedure(spec, {"magnitude": 1.02}, oracle_iterations=2)
    assert held.steps == () and held.note == HOLD_NOTE and held.policy_reward is None
    assert held.kpis["proposed"] == held.kpis["pid"]
    assert held.trajectories["proposed"].signals == held.trajectories["pid"].signals
    assert held.kpis["oracle"].reward >= held.kpis["pid"].reward - 1e-6
    d = _json(held)
    assert set(d) == set(_json(synthesize_procedure(spec, {}, _rule, oracle_iterations=2)))
