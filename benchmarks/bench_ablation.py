"""Element ablation at whole-plant scale: PPO on the planner's elements against all MVs and a
wrong subset (issue 11 item 4; the 2021 paper's Fig. 2 on ``vam-plant``).

Run: ``opsynth bench ablation --plant vam-plant --json`` (long: the budget is printed with the
figures) or ``python -m opsynth.benchmarks.bench_ablation [--timesteps N --seeds S ...]``.

Per malfunction of :data:`SCENARIOS` (at its default parameters), as the pipeline does it: the
plant is simulated up to when the planner reads it (:func:`opsynth.service.pipeline.observe`),
the readings are qualified against the ``vam-plant`` base, the planner plans for the objective's
target (the scenario's own, :meth:`Objective.for_plant` with the scenario, as the pipeline
uses it; the reward is on the same tag) and its moves become the agent's elements
(:func:`opsynth.service.pipeline.element_for`). Three variants, each trained with PPO at the same
budget (``timesteps``) for ``seeds`` seeds on the same fixed scenario:

* ``planner`` — the planner's elements;
* ``all`` — every manipulated variable of the plant: the set value of each of its 26 loops (the
  loop's output instead where the plan moves that output), so ``planner`` ⊂ ``all``;
* ``wrong`` — a plausible wrong subset: the set values among the planner's rejected alternatives
  that belong to the distillation section (column and decanter loops, :data:`WRONG_SECTION`),
  the first :data:`WRONG_SIZE` of them; disjoint from the plan.

Every element of every variant moves within ±:data:`BAND` of its settable span around its
normal value, at its signal's rate limit or :data:`RATE_LIMITS`' tighter one (TC205.SV: its
set-point steps make the integrator reject and redo most one-minute steps).

Each variant's reward (the best deterministic evaluation of a run) is divided by that
variant's oracle (:func:`opsynth.agent.baselines.oracle` with ``max_iter`` capped at
``oracle_max_iter``: on 26 elements a batch of the finite-difference search is 781 whole-plant
episodes). A capped oracle is only a lower bound of the optimum; since a subset's open-loop
values are feasible on a superset, the ``all`` variant's ceiling is the better of its own capped
oracle and the ``planner`` variant's (both are reported). ``reach_0.9_planner_oracle`` is, per
seed, the first timesteps of the training curve whose evaluation reaches 0.9 of the planner
variant's oracle, or the run's last timesteps where only the final evaluation (of the policy
after the last update, which the curve does not hold) reaches it (None: not within the
budget); :func:`rescore` recomputes it for a stored result.
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from opsynth.agent.baselines import oracle, pid_baseline
from opsynth.agent.episodes import warm_up
from opsynth.agent.errors import AgentError
from opsynth.agent.spec import Element, EnvSpec, Objective, all_elements
from opsynth.agent.training import TrainingSpec, train
from opsynth.knowledge import KnowledgeBase
from opsynth.planner import Plan, make_request, plan
from opsynth.planner.errors import PlanningError
from opsynth.simulator.errors import SimulationError
from opsynth.simulator.plants import PlantDefinition, get_plant

logger = logging.getLogger(__name__)

PLANT = "vam-plant"
SCENARIOS = (
    "mal03",
    "steam_drum_cooling_loss",
    "hac_feed_loss",
    "o2_feed_loss",
    "column_feed_loss",
)
"""Whole-plant malfunctions whose plan, for the scenario's own objective target
(:func:`opsynth.simulator.plants.scenario_target`), moves at least one element: four targets
(PC130.PV, LC220.PV, LC211.PV, TC140.PV) and three planned elements (PC130.SV, LC220.SV,
LC211.SV) among them."""
WRONG_SECTION = ("AC200", "TC205", "TC210", "LC211", "LC212", "LC200")
"""The distillation section's loops (column bottoms, 5th tray, decanter), loops 20-25."""
WRONG_SIZE = 2
VARIANTS = ("planner", "all", "wrong")
REACH = 0.9
BAND = 0.1
"""Every element of every variant may move within ±BAND of its settable span around its
normal value: with the full ranges, PPO's exploration on 26 set values drives the whole plant
out of its physical states (the integrator refuses the step)."""
RATE_LIMITS = {"TC205.SV": 0.5}
"""Rate limits (display unit per one-minute step) tighter than the signal table's, applied to
that element in every variant (only ``all`` has it). TC205 (column tray 5 by the reboiler duty,
Kc 20) kicks the reboiler duty on every set-point step: at PPO's initial exploration a plant
moving TC205.SV alone has its one-minute step rejected and redone in sub-steps 190 times in
240 steps at the table's 6 degC/min, 98 at 1 and none at 0.5, and those sub-steps were 76 % of
the 26-MV variant's CPU. At 0.5 degC/min it still crosses its band (±11 degC) in 22 minutes of
a 30-minute episode."""
TIMESTEPS = 1_920
"""Timesteps per PPO run by default: the budget of the run in docs/ablation.md (4 rollouts of
16 x 30 min; 5 scenarios x 3 variants x 3 seeds in about an hour on a shared 2-core machine)."""
N_ENVS = 16
"""Slots per PPO rollout (16 x 30 min = 480 steps a rollout, so the curve has a point every 480
timesteps; the default 64 gives one every 1,920)."""


def banded(e: Element) -> Element:
    """``e`` limited to ±BAND of its settable span around the tag's normal value (and to its
    :data:`RATE_LIMITS` rate, if it has one)."""
    sig = e.signal
    half = BAND * (e.hi - e.lo)
    step = min(e.max_step, RATE_LIMITS.get(e.tag, e.max_step))
    return Element(e.tag, max(e.lo, sig.normal - half), min(e.hi, sig.normal + half), step, e.plant)


@dataclass(frozen=True)
class Variants:
    """The element sets of one scenario: the plan's, every MV, a wrong subset."""

    plan: Plan
    planner: tuple[Element, ...]
    all: tuple[Element, ...]
    wrong: tuple[Element, ...]

    def of(self, name: str) -> tuple[Element, ...]:
        return {"planner": self.planner, "all": self.all, "wrong": self.wrong}[name]


def plan_for(name: str, kb: KnowledgeBase, plant: PlantDefinition) -> Plan:
    """The planner's plan for scenario ``name`` at its default parameters, from the readings
    the pipeline would take (``observe``) and the plant's objective target as the goal."""
    from opsynth.service.pipeline import observe

    values = plant.scenario(name).resolve({})
    target = Objective.for_plant(plant.id, scenario=name).target
    seen = observe(name, values, kb, target, plant)
    return plan(
        make_request(kb, list(seen.qualified.items()), [target], forecast=seen.forecast_goals())
    )


def variants_for(the_plan: Plan, plant: str = PLANT) -> Variants:
    """The three element sets of a plan (see the module docstring); a plan with no move is
    refused (nothing to ablate)."""
    from opsynth.service.pipeline import element_for

    planner = tuple(element_for(m, plant) for m in the_plan.manipulations if m.action == "move")
    if not planner:
        raise ValueError(f"the plan moves nothing (status {the_plan.status}): nothing to ablate")
    by_loop = {e.signal.controller: e for e in planner}
    every = tuple(by_loop.get(e.signal.controller, e) for e in all_elements(plant=plant))
    missing = [e.tag for e in planner if e not in every]
    if missing:
        raise ValueError(f"planned elements {missing} are not manipulated variables of {plant}")
    chosen = {e.tag for e in planner}
    wrong = [
        a.element
        for a in the_plan.alternatives
        if a.element.endswith(".SV")
        and a.element.split(".")[0] in WRONG_SECTION
        and a.element not in chosen
    ][:WRONG_SIZE]
    if not wrong:
        raise ValueError("the planner rejected no set value of the distillation section")
    wrong_elements = tuple(Element.for_tag(t, plant=plant) for t in wrong)
    return Variants(
        the_plan,
        tuple(map(banded, planner)),
        tuple(map(banded, every)),
        tuple(map(banded, wrong_elements)),
    )


def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs))


def _fraction(x: float, of: float) -> float | None:
    return round(x / of, 4) if of > 0 else None


def _reach(curve: Sequence[Sequence[float]], best: float, target: float) -> int | None:
    """The first timesteps of ``curve`` ([timesteps, eval reward] per rollout) at ``target`` or
    above; else, if the run's ``best`` evaluation reaches it, it was the final evaluation, after
    the last update: the run's last timesteps. None: not reached (or no target)."""
    if target <= 0:
        return None
    for t, reward in curve:
        if reward >= target:
            return int(t)
    return int(curve[-1][0]) if curve and best >= target else None


def rescore(case: dict[str, Any]) -> dict[str, Any]:
    """``case`` (one scenario of :func:`run`'s result) with its reach fields computed from its
    stored curves and best evaluations (:func:`_reach`); a failed case is returned as it is."""
    if "variants" not in case:
        return case
    target = REACH * case["variants"]["planner"]["oracle"]
    for row in case["variants"].values():
        hits = [
            _reach(c, b, target) for c, b in zip(row["curves"], row["ppo_per_seed"], strict=True)
        ]
        row[f"reach_{REACH:g}_planner_oracle"] = hits
        row[f"reach_{REACH:g}_planner_oracle_median"] = (
            _median([h for h in hits if h is not None])
            if all(h is not None for h in hits)
            else None
        )
    return case


def bench_scenario(
    name: str,
    kb: KnowledgeBase,
    plant: PlantDefinition,
    root: Path,
    seeds: int,
    timesteps: int,
    oracle_max_iter: int,
    all_oracle_max_iter: int,
) -> dict[str, Any]:
    """The three variants of one scenario: oracle, PPO per seed, fractions and reach."""
    t0 = time.perf_counter()
    var = variants_for(plan_for(name, kb, plant), plant.id)
    values = plant.scenario(name).resolve({})
    starts = warm_up(name, [values], plant.id)
    objective = Objective.for_plant(plant.id, scenario=name)
    specs = {
        v: EnvSpec.for_plant(plant.id, name, values, elements=var.of(v), objective=objective)
        for v in VARIANTS
    }
    pid = float(pid_baseline(specs["planner"], starts).total_reward[0])
    out: dict[str, Any] = {
        "target": objective.target,
        "plan": [m.element for m in var.plan.manipulations],
        "pid_reward": round(pid, 4),
        "variants": {},
    }
    oracles: dict[str, float] = {}
    for v in VARIANTS:
        t1 = time.perf_counter()
        cap = all_oracle_max_iter if v == "all" else oracle_max_iter
        # cap 0 on the 26 MVs: not run (its ceiling is then the planner variant's oracle)
        own = float(oracle(specs[v], starts, max_iter=cap).total_reward[0]) if cap else 0.0
        oracle_s = time.perf_counter() - t1
        ceiling = max(own, oracles["planner"]) if v == "all" else own
        oracles[v] = ceiling
        runs = []
        for s in range(seeds):
            spec = TrainingSpec(
                specs[v],
                str(root / f"{name}-{v}-{s}"),
                timesteps=timesteps,
                seed=s,
                overrides={"n_envs": N_ENVS},
            )
            runs.append(train(spec))
            logger.info("%s %s seed %d: best %.3f", name, v, s, runs[-1].best_eval_reward or 0)
        ppo = [float(r.best_eval_reward or 0.0) for r in runs]
        out["variants"][v] = {
            "elements": [e.tag for e in var.of(v)],
            "oracle_own": round(own, 4),
            "oracle": round(ceiling, 4),
            "oracle_s": round(oracle_s, 1),
            "ppo_per_seed": [round(x, 4) for x in ppo],
            "ppo_median": round(_median(ppo), 4),
            # None: the oracle found no reward at all (the target is out of the elements' reach)
            "ppo_over_oracle_per_seed": [_fraction(x, ceiling) for x in ppo],
            "ppo_over_oracle_median": _fraction(_median(ppo), ceiling),
            "train_s": [round(r.elapsed_s, 1) for r in runs],
            "curves": [
                [[p.timesteps, p.eval_reward] for p in r.curve if p.eval_reward is not None]
                for r in runs
            ],
        }
    rescore(out)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return out


def budget(
    scenarios: Sequence[str] = SCENARIOS,
    seeds: int = 3,
    timesteps: int = TIMESTEPS,
    oracle_max_iter: int = 1,
    all_oracle_max_iter: int = 0,
) -> dict[str, Any]:
    """What :func:`run` spends with these arguments (printed before it starts)."""
    return {
        "scenarios": list(scenarios),
        "variants": list(VARIANTS),
        "seeds": seeds,
        "timesteps_per_run": timesteps,
        "runs": len(scenarios) * len(VARIANTS) * seeds,
        "n_envs": N_ENVS,
        "oracle_max_iter": oracle_max_iter,
        "all_oracle_max_iter": all_oracle_max_iter,
        "element_band": BAND,
        "episode_minutes": 30,
    }


def run(
    plant: PlantDefinition | str = PLANT,
    scenarios: Sequence[str] = SCENARIOS,
    seeds: int = 3,
    timesteps: int = TIMESTEPS,
    oracle_max_iter: int = 1,
    all_oracle_max_iter: int = 0,
    out_path: Path | None = None,
) -> dict[str, Any]:
    """The ablation on ``plant`` (only ``vam-plant`` has the whole-plant base). With
    ``out_path`` the result so far is written there (JSON) after each case. A case that fails
    (e.g. the plant leaves its physical states under a variant's exploration) is recorded as
    ``{"error": ...}`` and the run goes on."""
    from opsynth.service.pipeline import load_base

    definition = get_plant(plant) if isinstance(plant, str) else plant
    if definition.id != PLANT:
        raise ValueError(f"plant {definition.id!r}: the whole-plant ablation runs on {PLANT} only")
    torch.set_num_threads(1)
    kb = load_base(PLANT)
    budget_ = budget(scenarios, seeds, timesteps, oracle_max_iter, all_oracle_max_iter)
    logger.info("ablation budget: %s", budget_)
    out: dict[str, Any] = {"benchmark": "ablation", "plant": PLANT, "budget": budget_, "cases": {}}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="opsynth-ablation-") as tmp:
        for name in scenarios:
            try:
                out["cases"][name] = bench_scenario(
                    name,
                    kb,
                    definition,
                    Path(tmp),
                    seeds,
                    timesteps,
                    oracle_max_iter,
                    all_oracle_max_iter,
                )
            except (SimulationError, AgentError, PlanningError, ValueError) as exc:
                logger.error("%s: %s", name, exc)
                out["cases"][name] = {"error": f"{type(exc).__name__}: {exc}"}
            out["wall_s"] = round(time.perf_counter() - t0, 1)
            if out_path is not None:
                out_path.write_text(json.dumps(out, indent=2, allow_nan=False))
    out["summary"] = summary(out["cases"])
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    if out_path is not None:
        out_path.write_text(json.dumps(out, indent=2, allow_nan=False))
    return out


def summary(cases: dict[str, Any]) -> dict[str, Any]:
    """Per variant over the scenarios: the median fraction of its own oracle and the number of
    (scenario, seed) runs that reached 0.9 of the planner variant's oracle."""
    out: dict[str, Any] = {}
    for v in VARIANTS:
        rows = [c["variants"][v] for c in cases.values() if "variants" in c]
        hits = [h for r in rows for h in r[f"reach_{REACH:g}_planner_oracle"]]
        fractions = [f for r in rows if (f := r["ppo_over_oracle_median"]) is not None]
        out[v] = {
            "ppo_over_oracle_median": round(_median(fractions), 4) if fractions else None,
            "reached_runs": sum(h is not None for h in hits),
            "runs": len(hits),
        }
    return out


COLOURS = {"planner": "#1f77b4", "all": "#ff7f0e", "wrong": "#7f7f7f"}


def figure_svg(result: dict[str, Any]) -> str:
    """A grouped bar chart (SVG text) of a result of :func:`run`: per scenario and variant the
    median PPO reward as a fraction of that variant's oracle (bars clipped at 2; the number
    is written above each bar)."""
    cases = {n: c for n, c in result["cases"].items() if "variants" in c}  # not failed ones
    w, h, left, bottom, top = max(560, 120 * len(cases) + 120), 320, 60, 60, 40
    scale = (h - bottom - top) / 2.0
    y0 = h - bottom
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
        f'font-family="sans-serif" font-size="11">',
        f'<text x="{left}" y="20" font-size="13">PPO reward / own oracle, vam-plant, '
        f"{result['budget']['timesteps_per_run']} timesteps x {result['budget']['seeds']} "
        "seed(s) (median)</text>",
    ]
    for frac in (0.0, 0.5, 1.0, 1.5, 2.0):
        y = y0 - frac * scale
        out.append(f'<line x1="{left}" x2="{w - 20}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{left - 8}" y="{y + 4:.1f}" text-anchor="end">{frac:g}</text>')
    for i, (name, case) in enumerate(cases.items()):
        x = left + 20 + 120 * i
        for j, v in enumerate(VARIANTS):
            f = case["variants"][v]["ppo_over_oracle_median"] or 0.0
            bar = min(max(f, 0.0), 2.0) * scale
            bx = x + 28 * j
            out.append(
                f'<rect x="{bx}" y="{y0 - bar:.1f}" width="24" height="{bar:.1f}" '
                f'fill="{COLOURS[v]}"/>'
            )
            out.append(
                f'<text x="{bx + 12}" y="{y0 - bar - 3:.1f}" text-anchor="middle" '
                f'font-size="9">{f:.2f}</text>'
            )
        out.append(f'<text x="{x + 40}" y="{y0 + 16}" text-anchor="middle">{name}</text>')
    for j, v in enumerate(VARIANTS):
        out.append(
            f'<rect x="{left + 150 * j}" y="{h - 22}" width="10" height="10" fill="{COLOURS[v]}"/>'
        )
        label = {"planner": "planner's elements", "all": "all 26 MVs", "wrong": "wrong subset"}
        out.append(f'<text x="{left + 150 * j + 14}" y="{h - 13}">{label[v]}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", action="append", help=f"default: {', '.join(SCENARIOS)}")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--timesteps", type=int, default=TIMESTEPS)
    p.add_argument("--oracle-max-iter", type=int, default=1)
    p.add_argument("--all-oracle-max-iter", type=int, default=0, help="0: not run")
    p.add_argument("--out", type=Path, help="also write the result there, after each case")
    p.add_argument(
        "--rescore", metavar="RESULT_JSON", help="recompute its reach and summary in place"
    )
    p.add_argument("--figure", nargs=2, metavar=("RESULT_JSON", "OUT_SVG"), help="draw only")
    a = p.parse_args(argv)
    if a.rescore:
        path = Path(a.rescore)
        result = json.loads(path.read_text())
        result["cases"] = {k: rescore(c) for k, c in result["cases"].items()}
        result["summary"] = summary(result["cases"])
        path.write_text(json.dumps(result, indent=2, allow_nan=False) + "\n")
        return
    if a.figure:
        src, dst = a.figure
        Path(dst).write_text(figure_svg(json.loads(Path(src).read_text())))
        return
    logging.basicConfig(level=logging.INFO)
    result = run(
        PLANT,
        a.scenario or SCENARIOS,
        a.seeds,
        a.timesteps,
        a.oracle_max_iter,
        a.all_oracle_max_iter,
        a.out,
    )
    print(json.dumps(result, indent=2, allow_nan=False))


if __name__ == "__main__":
    main()
