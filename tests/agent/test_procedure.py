"""Procedure extraction: merged steps, KPIs on known trajectories, the limit check, JSON; the
complete step list (switches, moves, end state) replayed on the simulator; the variants."""

import json
from dataclasses import replace
from itertools import pairwise

import numpy as np
import pytest
from pydantic import TypeAdapter

from opsynth.agent import MAL03_STEP_ID, Element, Objective, spec_for
from opsynth.agent.baselines import oracle
from opsynth.agent.episodes import warm_up
from opsynth.agent.procedure import (
    HOLD_NOTE,
    ORACLE_VARIANT,
    Procedure,
    RewardSeries,
    Trajectory,
    add_oracle_variant,
    check_limits,
    compute_kpis,
    extract_steps,
    hold_procedure,
    synthesize_procedure,
)
from opsynth.agent.rollout import run_values
from opsynth.agent.steps import AUTO, ProcedureStep, complete, mode_step, replay
from opsynth.agent.variants import Scored, pick, shown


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


@pytest.fixture(scope="module")
def mal03_rule():
    """The rule policy's procedure for MAL03 1.2 with its variants (one oracle, 5 iterations)."""
    spec = spec_for(MAL03_STEP_ID)
    values = spec.scenario.definition().resolve({"magnitude": 1.2})
    orc = oracle(spec, warm_up("mal03", [values]), max_iter=5)
    return spec, orc, synthesize_procedure(spec, {"magnitude": 1.2}, _rule, oracle_result=orc)


def test_synthesize_procedure_with_a_rule_policy_is_json_safe(mal03_rule):
    _, _, proc = mal03_rule
    d = _json(proc)
    assert TypeAdapter(Procedure).validate_python(d) == proc  # the JSON reads back whole
    assert set(d["kpis"]) == {"proposed", "pid", "oracle"}
    assert d["kpis"]["proposed"]["reward"] > 20 > d["kpis"]["pid"]["reward"]
    # at t = 0 PV is still normal, so the rule's first move is at minute 1
    assert d["steps"][0]["t_min"] == 1 and d["steps"][0]["element"] == "PC130.SV"
    moves = [s for s in d["steps"] if s["action"] == "move"]
    assert all(abs(s["change"]) >= proc.tolerance["PC130.SV"] for s in moves)
    assert len(d["trajectories"]["pid"]["signals"]["FI101.PV"]) == 31
    assert d["limit_check"]["ok"] is True


def test_the_steps_end_with_the_set_value_back_to_normal_simulated(mal03_rule):
    spec, _, proc = mal03_rule
    end = proc.steps[-1]
    assert (end.action, end.element, end.value) == ("end", "PC130.SV", 0.784)
    assert end.t_min == proc.end_min and "settled" in end.note
    assert all(s.t_min < end.t_min for s in proc.steps[:-1])
    # the trajectory shown is the steps' own, end move included: the SV is normal after it
    sv = proc.trajectories["proposed"].signals["PC130.SV"]
    assert sv[end.t_min + 1] == pytest.approx(0.784) and sv[end.t_min] != pytest.approx(0.784)
    pv = proc.trajectories["proposed"].series("PC130.PV")
    assert np.all(np.abs(pv[end.t_min + 1 :] - 0.784) < spec.objective.settle_band)


def test_variants_trade_actions_for_reward_each_replayed_alone(mal03_rule):
    spec, orc, proc = mal03_rule
    names = [v.name for v in proc.variants]
    assert names[-1] == "full" and names[0] == "short" and proc.default_variant == "full"
    by = {v.name: v for v in proc.variants}
    best = max(v.kpis.reward for v in proc.variants)
    assert by["short"].actions < by["full"].actions
    assert by["short"].kpis.reward >= 0.95 * best - 1e-9
    assert by["full"].steps == proc.steps and by["full"].kpis == proc.kpis["proposed"]
    starts = warm_up("mal03", [spec.scenario.definition().resolve({"magnitude": 1.2})])
    again = replay(spec, starts.take([0] * len(names)), [v.steps for v in proc.variants])
    for i, v in enumerate(proc.variants):
        assert v.actions == len(v.steps)
        assert v.kpis.reward == pytest.approx(float(again.total_reward[i]))  # only its steps
        assert v.of_oracle == pytest.approx(v.kpis.reward / orc.total_reward[0])
        changes = [abs(s.change) for s in v.steps if s.change is not None]
        assert max(changes) <= spec.elements[0].max_step + 1e-9  # the rate limit holds
    # the variant asked for is the procedure's steps, KPIs and proposed run
    short = synthesize_procedure(
        spec, {"magnitude": 1.2}, _rule, oracle_result=orc, variant="short"
    )
    assert short.default_variant == "short" and short.steps == by["short"].steps
    assert short.kpis["proposed"] == by["short"].kpis
    assert [v.default for v in short.variants] == [v.name == "short" for v in short.variants]
    with pytest.raises(ValueError, match="variant must be one of short, middle, full"):
        synthesize_procedure(spec, {}, _rule, oracle_result=orc, variant="tiny")


def test_pick_takes_the_fewest_actions_within_the_fractions_and_the_full_one():
    scored = [Scored(0, 20, 29.0), Scored(1, 4, 27.0), Scored(2, 5, 28.0), Scored(3, 9, 28.8)]
    scored += [Scored(4, 6, 27.5), Scored(5, 3, 20.0)]  # dominated / too little
    got = pick(scored, full=0)
    assert {k: v.index for k, v in got.items()} == {"short": 2, "middle": 3, "full": 0}
    # a name whose list is another's is left out
    assert list(pick([Scored(0, 5, 29.0), Scored(1, 9, 29.1)], full=1)) == ["short", "full"]
    assert list(pick([Scored(0, 9, 29.0)], full=0)) == ["full"]


def _minutes(spec, minutes):
    return replace(spec, episode_minutes=minutes)


def _starts(params):
    spec = spec_for(MAL03_STEP_ID)
    return warm_up("mal03", [spec.scenario.definition().resolve(params)])


def test_the_default_variant_gives_way_to_one_shorter_and_better_unless_asked_for():
    # whole-plant mal03 at one PPO update: the policy's own moves (full) score 8.95, the
    # search's two-move list 21.06
    picked = {
        "short": Scored(1, 5, 21.06),
        "middle": Scored(2, 7, 21.5),
        "full": Scored(0, 12, 8.95),
    }
    assert shown(picked, "full") == "full"  # asked for by name: kept
    assert shown(picked, "full", keep_dominated=False) == "middle"  # the most reward of those
    assert shown(picked, "short", keep_dominated=False) == "short"  # nothing dominates it
    assert shown(picked, "tiny", keep_dominated=False) == "middle"  # not in the set: full's
    fine = {"short": Scored(1, 5, 28.2), "full": Scored(0, 12, 29.3)}
    assert shown(fine, "full", keep_dominated=False) == "full"  # longer, but better
    tie = {"short": Scored(1, 5, 29.3), "full": Scored(0, 12, 29.3)}
    assert shown(tie, "full", keep_dominated=False) == "full"  # no more reward: no change


def test_replay_of_moves_is_the_open_loop_run_of_the_values_in_force():
    spec = _minutes(spec_for(MAL03_STEP_ID), 8)
    starts = _starts({"magnitude": 1.2})
    moves = [
        ProcedureStep(0, "PC130.SV", 0.70, -0.084, "MPaG"),
        ProcedureStep(3, "PC130.SV", 0.74, 0.04, "MPaG"),
    ]
    values = np.array([0.70] * 3 + [0.74] * 5)[None, :, None]
    want = run_values(spec, starts, values)
    got = replay(spec, starts, [moves])
    np.testing.assert_allclose(got.signals["PC130.PV"], want.signals["PC130.PV"])
    np.testing.assert_allclose(got.values, values)
    too_far = [ProcedureStep(0, "PC130.SV", 0.60, -0.184, "MPaG")]  # beyond 0.1 per minute
    with pytest.raises(ValueError, match=r"rate limit 0\.1 per minute"):
        replay(spec, starts, [too_far])


def test_a_controller_output_is_moved_in_man_and_handed_back_to_auto():
    spec = _minutes(spec_for(MAL03_STEP_ID).with_elements((Element.for_tag("PC130.MV"),)), 10)
    starts = _starts({"magnitude": 1.2})
    moves = [
        ProcedureStep(0, "PC130.MV", 40.0, -10.0, "%"),
        ProcedureStep(1, "PC130.MV", 32.0, -8.0, "%"),
    ]
    held = [mode_step(0, "PC130", "MAN"), *moves]
    back = [*held, mode_step(4, "PC130", AUTO)]
    r = replay(spec, starts.take([0, 0]), [held, back])
    mv = r.signals["PC130.MV"]
    assert mv[0, 2:].tolist() == pytest.approx([32.0] * 9)  # held in MAN to the end
    np.testing.assert_allclose(mv[1, :5], mv[0, :5])  # the same run up to the hand-back
    assert np.abs(mv[1, 5:] - 32.0).max() > 0.1  # then PC130's PID moves its output again
    # complete() puts the switch first and the hand-back last, at a minute the target settled
    (done,), rollout = complete(spec, starts, [moves])
    first, last = done.steps[0], done.steps[-1]
    assert (first.action, first.element, first.mode, first.t_min) == ("mode", "PC130", "MAN", 0)
    assert (last.action, last.element, last.mode) == ("mode", "PC130", "AUTO")
    assert last.t_min == done.end_min and done.settled and "AUTO" in last.note
    pv = rollout.signals["PC130.PV"][0]
    assert np.all(np.abs(pv[done.end_min + 1 :] - 0.784) < spec.objective.settle_band)
    assert [s.action for s in done.steps[1:-1]] == ["move"] * (len(done.steps) - 2)


def _still(obs):  # PC130.SV held at normal, whatever the plant does: PID alone
    return np.full((len(obs), 1), 2 * (0.784 - 0.5) / 0.36 - 1)


def test_the_oracles_own_steps_are_offered_where_they_beat_every_variant(mal03_rule):
    spec, orc, _ = mal03_rule
    weak = synthesize_procedure(spec, {"magnitude": 1.2}, _still, oracle_result=orc)
    more = add_oracle_variant(spec, weak, orc)
    # the procedure an operator may already be carrying out does not change
    assert more.steps == weak.steps and more.default_variant == weak.default_variant
    assert more.kpis == weak.kpis and more.variants[:-1] == tuple(
        replace(v, of_best=v.kpis.reward / more.variants[-1].kpis.reward) for v in weak.variants
    )
    found = more.variants[-1]
    assert found.name == ORACLE_VARIANT and not found.default
    assert found.kpis.reward > max(v.kpis.reward for v in weak.variants) + 10
    assert found.of_best == 1.0
    assert found.of_oracle == pytest.approx(found.kpis.reward / orc.total_reward[0])
    # complete steps (MAN is not needed for a set value; the end state back to normal), each
    # move within the rate limit, and the reward is that of these steps replayed alone
    assert found.steps[-1].action == "end" and found.actions == len(found.steps)
    changes = [abs(s.change) for s in found.steps if s.change is not None]
    assert max(changes) <= spec.elements[0].max_step + 1e-9
    starts = warm_up("mal03", [spec.scenario.definition().resolve({"magnitude": 1.2})])
    again = replay(spec, starts, [found.steps])
    assert found.kpis.reward == pytest.approx(float(again.total_reward[0]))
    # nothing to add where a variant is as good, or where there is nothing to do
    assert add_oracle_variant(spec, more, orc) is more
    held = hold_procedure(spec, {"magnitude": 1.02}, with_oracle=False)
    assert add_oracle_variant(spec, held, orc) is held


def test_hold_procedure_has_the_same_shape_and_pid_as_the_proposed_run():
    spec = spec_for(MAL03_STEP_ID)
    held = hold_procedure(spec, {"magnitude": 1.02}, oracle_iterations=2)
    assert held.steps == () and held.note == HOLD_NOTE and held.policy_reward is None
    assert held.kpis["proposed"] == held.kpis["pid"]
    assert held.trajectories["proposed"].signals == held.trajectories["pid"].signals
    assert held.kpis["oracle"].reward >= held.kpis["pid"].reward - 1e-6
    d = _json(held)
    full = synthesize_procedure(spec, {}, _rule, oracle_iterations=2, search_variants=False)
    assert set(d) == set(_json(full))
    assert held.variants == () and held.end_min is None


def test_the_end_state_ramps_within_the_rate_limit_and_stops_at_the_plans_range():
    from opsynth.agent.steps import _end_steps

    el = Element.for_tag("PC130.SV", lo=0.5, hi=0.75, max_step=0.03)
    spec = spec_for(MAL03_STEP_ID).with_elements((el,))
    moves = [ProcedureStep(0, "PC130.SV", 0.68, -0.03, "MPaG")]
    end = _end_steps(spec, moves, {"PC130.SV": 0.784}, 10, "settled")
    assert [(s.t_min, s.action, s.value) for s in end] == [
        (10, "end", 0.71),
        (11, "end", 0.74),
        (12, "end", 0.75),
    ]
    assert "end of its range (normal 0.784)" in end[-1].note and not end[0].note
    assert _end_steps(spec, moves, {"PC130.SV": 0.784}, 29, "") is None  # no room to ramp


def test_the_end_ramps_values_are_rounded_towards_the_one_before_within_the_rate_limit():
    # vam-plant o2_feed_loss and mal03 (the whole-plant table): PC130.SV's rate limit is
    # 0.0689476 MPaG/min; 0.645204 + 0.0689476 rounded to 0.714152 was 4e-7 beyond it
    from opsynth.agent.steps import _end_steps

    el = Element.for_tag("PC130.SV", max_step=0.06894757293168362)
    spec = spec_for(MAL03_STEP_ID).with_elements((el,))
    moves = [ProcedureStep(1, "PC130.SV", 0.645204, -0.068, "MPaG")]
    end = _end_steps(spec, moves, {"PC130.SV": 0.784}, 2, "")
    assert [s.value for s in end] == [0.714151, 0.783098, 0.784]
    values = [0.645204, *(s.value for s in end)]
    assert all(abs(b - a) <= el.max_step for a, b in pairwise(values))
