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
