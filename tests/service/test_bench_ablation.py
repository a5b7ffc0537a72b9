"""The whole-plant ablation's building blocks (no training): its element sets and the CLI."""

from __future__ import annotations

import pytest

from opsynth.benchmarks import bench_ablation
from opsynth.service.cli import main
from opsynth.service.pipeline import load_base
from opsynth.simulator.plants import get_plant


@pytest.fixture(scope="module")
def variants() -> bench_ablation.Variants:
    plant = get_plant(bench_ablation.PLANT)
    the_plan = bench_ablation.plan_for("mal03", load_base(bench_ablation.PLANT), plant)
    return bench_ablation.variants_for(the_plan)


def test_planner_elements_are_among_all_26_manipulated_variables(
    variants: bench_ablation.Variants,
) -> None:
    every = {e.tag for e in variants.all}
    assert len(variants.all) == len(every) == 26
    assert variants.planner
    assert {e.tag for e in variants.planner} <= every


def test_wrong_subset_is_distillation_and_disjoint_from_the_plan(
    variants: bench_ablation.Variants,
) -> None:
    wrong = [e.tag for e in variants.wrong]
    assert len(wrong) == bench_ablation.WRONG_SIZE
    assert not set(wrong) & {e.tag for e in variants.planner}
    assert all(t.split(".")[0] in bench_ablation.WRONG_SECTION for t in wrong)
    assert set(wrong) <= {a.element for a in variants.plan.alternatives}


def test_every_element_is_banded_around_normal(variants: bench_ablation.Variants) -> None:
    for e in variants.all:
        sig = e.signal
        assert sig.set_lo is not None and sig.set_hi is not None
        assert e.lo <= sig.normal <= e.hi
        assert e.hi - e.lo <= 2 * bench_ablation.BAND * (sig.set_hi - sig.set_lo) + 1e-9


def test_cli_refuses_another_plant(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "ablation", "--json"]) == 2
    assert "--plant vam-plant only" in capsys.readouterr().err


def test_rate_limits_apply_to_their_element_only(variants: bench_ablation.Variants) -> None:
    limited = {e.tag: e.max_step for e in variants.all if e.tag in bench_ablation.RATE_LIMITS}
    assert limited == bench_ablation.RATE_LIMITS  # TC205.SV is among the 26, at its limit
    for e in variants.all:
        if e.tag not in bench_ablation.RATE_LIMITS:
            assert e.max_step == e.signal.max_step
    tc205 = next(e for e in variants.all if e.tag == "TC205.SV")
    assert tc205.signal.max_step is not None and tc205.max_step < tc205.signal.max_step


def test_summary_skips_a_failed_case() -> None:
    ok = {
        v: {"ppo_over_oracle_median": f, "reach_0.9_planner_oracle": [100, None]}
        for v, f in zip(bench_ablation.VARIANTS, (0.5, 1.0, None), strict=True)
    }
    out = bench_ablation.summary({"a": {"variants": ok}, "b": {"error": "IntegrationError: x"}})
    assert out["planner"] == {"ppo_over_oracle_median": 0.5, "reached_runs": 1, "runs": 2}
    assert out["wrong"]["ppo_over_oracle_median"] is None


def test_the_plan_is_for_the_scenarios_own_target() -> None:
    plant = get_plant(bench_ablation.PLANT)
    the_plan = bench_ablation.plan_for("hac_feed_loss", load_base(bench_ablation.PLANT), plant)
    assert "LC220.PV" in {g.tag for g in the_plan.goals}  # not the plant's reward tag PC130.PV
    assert the_plan.elements == ("LC220.SV",)


def test_figure_leaves_out_a_failed_case() -> None:
    row = {"ppo_over_oracle_median": 0.5}
    result = {
        "budget": {"timesteps_per_run": 480, "seeds": 1},
        "cases": {
            "mal03": {"variants": {v: row for v in bench_ablation.VARIANTS}},
            "o2_feed_loss": {"error": "IntegrationError: x"},
        },
    }
    svg = bench_ablation.figure_svg(result)
    assert ">mal03</text>" in svg and "o2_feed_loss" not in svg
    assert svg.count("<rect") == 2 * len(bench_ablation.VARIANTS)  # bars and legend


def test_reach_counts_the_final_evaluation_at_the_runs_last_timesteps() -> None:
    curve = [[480, 1.0], [960, 5.0], [1440, 8.0]]
    assert bench_ablation._reach(curve, 8.0, 4.5) == 960  # the first curve point at the target
    assert bench_ablation._reach(curve, 9.5, 9.0) == 1440  # only the final evaluation reached it
    assert bench_ablation._reach(curve, 8.0, 9.0) is None
    assert bench_ablation._reach(curve, 8.0, 0.0) is None  # no target: the oracle found nothing


def test_rescore_recomputes_reach_against_the_planner_variants_oracle() -> None:
    def row(oracle: float, best: list[float]) -> dict[str, object]:
        return {"oracle": oracle, "ppo_per_seed": best, "curves": [[[480, 1.0]]] * len(best)}

    case = {"variants": {"planner": row(10.0, [9.5, 2.0]), "all": row(10.0, [9.0, 9.2])}}
    out = bench_ablation.rescore(case)["variants"]
    assert out["planner"]["reach_0.9_planner_oracle"] == [480, None]
    assert out["planner"]["reach_0.9_planner_oracle_median"] is None
    assert out["all"]["reach_0.9_planner_oracle_median"] == 480
    assert bench_ablation.rescore({"error": "x"}) == {"error": "x"}
