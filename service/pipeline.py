"""The pipeline that joins the packages, run by the API's workers and by ``opsynth synthesize``.

simulate the scenario up to the procedure start → qualify the readings → plan (diagnosis,
selection, ordering, with the planner's own explanation) → build the env from the plan →
train PPO → extract the procedure (with PID alone and the oracle beside it) → result.

The result is JSON-safe: ``plan``, ``procedure``, ``kpis``, ``explanation``, ``training``,
``observations`` (what the planner was given). A request the knowledge cannot serve ends in
:class:`~service.jobs.PipelineError` with the planner's reason in plant terms.
"""

from __future__ import annotations

import json
import logging
from dataclasses import replace
from pathlib import Path
from typing import Any, Protocol

from opsynth.agent.baselines import oracle
from opsynth.agent.episodes import warm_up
from opsynth.agent.errors import AgentError
from opsynth.agent.procedure import Procedure, Trajectory, compute_kpis, synthesize_procedure
from opsynth.agent.rollout import run_pid
from opsynth.agent.spec import Element, EnvSpec, Objective, ScenarioSpace, default_elements
from opsynth.agent.training import TrainingSpec, load_run, train
from opsynth.knowledge import (
    Direction,
    KnowledgeBase,
    KnowledgeError,
    bundled_bases,
    load_knowledge_base,
)
from opsynth.knowledge.loader import resolve_base
from opsynth.planner import (
    PlanningError,
    Unsatisfiable,
    make_request,
    plan,
    qualify_readings,
    why_not,
)
from opsynth.service.api.schemas import SynthesizeCreate
from opsynth.service.jobs import JobContext, PipelineError
from opsynth.service.storage import Status
from opsynth.simulator import get_scenario
from opsynth.simulator.run import prepare
from opsynth.simulator.signals import SIGNALS_BY_TAG

logger = logging.getLogger(__name__)

# A malfunction shows no symptom at its onset. The planner reads the plant at the procedure
# start, but not before OBSERVE_AFTER_MIN after the onset (the seed's MAL03 case starts at
# 0); if the objective's target is still inside its band then, it keeps watching minute by
# minute, up to WATCH_MIN more, until the target leaves it (a slow ramp shows late; a sensor
# fault never moves it). The elements chosen then are moved from the procedure start.
OBSERVE_AFTER_MIN = 2.0
WATCH_MIN = 15


class Report(Protocol):
    """Where the pipeline tells its progress (the job's Reporter, or the CLI's bar)."""

    def stage(self, status: Status) -> None: ...

    def progress(self, data: dict[str, Any], force: bool = False) -> None: ...


def base_path(name: str, knowledge_dir: Path | None) -> Path:
    """Where base ``name`` lives: an uploaded one in ``knowledge_dir``, else a bundled one."""
    if knowledge_dir is not None and (knowledge_dir / name / "base.yaml").is_file():
        return knowledge_dir / name / "base.yaml"
    if name in bundled_bases():
        return resolve_base(name)
    known = sorted({*bundled_bases(), *uploaded_bases(knowledge_dir)})
    raise PipelineError(f"unknown knowledge base {name!r}; known: {', '.join(known)}")


def uploaded_bases(knowledge_dir: Path | None) -> list[str]:
    if knowledge_dir is None or not knowledge_dir.is_dir():
        return []
    return sorted(
        p.name
        for p in knowledge_dir.iterdir()
        if not p.name.startswith(".") and (p / "base.yaml").is_file()
    )


def load_base(name: str, knowledge_dir: Path | None = None) -> KnowledgeBase:
    """The knowledge base ``name``, its tags checked against the simulator's signal table."""
    try:
        return load_knowledge_base(base_path(name, knowledge_dir), known_tags=SIGNALS_BY_TAG)
    except KnowledgeError as exc:
        raise PipelineError(f"knowledge base {name!r}: {exc}") from exc


def observe(
    scenario: str, values: dict[str, float], kb: KnowledgeBase, target: str
) -> tuple[float, dict[str, float], dict[str, Direction]]:
    """When the planner reads the plant (minutes after onset), the readings and their
    qualification against ``kb`` (see OBSERVE_AFTER_MIN)."""
    at = max(values.get("start_min", 0.0), OBSERVE_AFTER_MIN)
    plant, _, _ = prepare(scenario, {**values, "start_min": at})
    for k in range(WATCH_MIN + 1):
        readings = {tag: float(v[0]) for tag, v in plant.read().items()}
        qualified = qualify_readings(readings, kb)
        if k == WATCH_MIN or qualified.get(target, Direction.NORMAL) is not Direction.NORMAL:
            return at + k, readings, qualified
        plant.advance(1.0)
    raise AssertionError("unreachable")  # pragma: no cover


def objective_for(req: SynthesizeCreate) -> Objective:
    """The agent's objective from the (already validated) request."""
    if req.objective is None:
        return Objective()
    o = req.objective
    normal = o.normal if o.normal is not None else SIGNALS_BY_TAG[o.target].normal
    try:
        return Objective(target=o.target, normal=normal, scale=o.scale)
    except AgentError as exc:
        raise PipelineError(str(exc)) from exc


def run_pipeline(request: dict[str, Any], report: Report, ctx: JobContext) -> dict[str, Any]:
    """Serve one synthesis request; see the module docstring."""
    req = SynthesizeCreate.model_validate(request)
    name = req.scenario.name
    values = get_scenario(name).resolve(req.scenario.params)
    objective = objective_for(req)

    # 1-2. the plant as the planner sees it, qualified against the knowledge base
    kb = load_base(req.knowledge_base, ctx.knowledge_dir)
    observed_at, readings, observations = observe(name, values, kb, objective.target)
    seen = {
        "at_min": observed_at,
        "readings": {t: readings[t] for t in observations},
        "qualified": {t: d.value for t, d in observations.items()},
    }

    # 3. plan (or, for a why-not training, the plan re-solved with the element forced)
    try:
        plan_request = make_request(kb, observations, [objective.target])
        if req.force_element:
            forced = why_not(plan_request, req.force_element)
            if forced.forced_plan is None:
                raise PipelineError(
                    f"no plan uses {req.force_element}: {forced.summary}", {"observations": seen}
                )
            the_plan = forced.forced_plan
        else:
            the_plan = plan(plan_request)
    except Unsatisfiable as exc:
        partial = {
            "observations": seen,
            "planning": {
                "stage": exc.stage,
                "reason": exc.reason,
                "core": list(exc.core),
                "details": exc.details,
            },
        }
        raise PipelineError(f"no plan: {exc.reason}", partial) from exc
    except PlanningError as exc:
        raise PipelineError(f"planning failed: {exc}", {"observations": seen}) from exc
    plan_dict = the_plan.to_dict()
    logger.info("plan for %s %s: %s (%s)", name, values, the_plan.elements, the_plan.status)

    if not the_plan.elements:
        return _nothing_to_do(name, values, objective, plan_dict, seen)

    # 4-5. for each candidate plan: env from the plan, PPO (or a stored policy), procedure
    plans = [the_plan]
    if req.training.candidates > 1 and not req.force_element:
        plans += _runner_up_plans(plan_request, the_plan, req.training.candidates - 1)
    report.stage(Status.TRAINING)
    runs = []
    for rank, candidate in enumerate(plans, start=1):
        sub = ctx.workdir if len(plans) == 1 else ctx.workdir / f"candidate-{rank}"
        runs.append(_procedure_for(candidate, req, name, values, objective, kb, ctx, sub, report))
    best = max(range(len(runs)), key=lambda i: runs[i]["procedure"]["kpis"]["proposed"]["reward"])
    chosen_plan, chosen = plans[best], runs[best]
    plan_dict = chosen_plan.to_dict()
    proc = chosen["procedure"]
    result: dict[str, Any] = {
        "plan": plan_dict,
        "procedure": proc,
        "kpis": proc["kpis"],
        "training": chosen["training"],
        "reused": chosen["reused"],
        "observations": seen,
    }
    if len(plans) > 1:
        result["candidates"] = [
            {
                "rank": i + 1,
                "elements": list(p.elements),
                "plan_cost": p.to_dict()["cost"],
                "kpis": runs[i]["procedure"]["kpis"]["proposed"],
                "chosen": i == best,
            }
            for i, p in enumerate(plans)
        ]
    result["explanation"] = explanation(plan_dict, proc, seen, result.get("candidates"))
    return result


def _runner_up_plans(plan_request: Any, best: Any, k: int) -> list[Any]:
    """The next ``k`` plans by the planner's cost: each rejected element forced in turn."""
    forced = []
    for alt in best.alternatives:
        try:
            answer = why_not(plan_request, alt.element, baseline=best)
        except PlanningError:
            continue
        if answer.forced_plan is not None and answer.forced_plan.elements != best.elements:
            forced.append(answer.forced_plan)
    forced.sort(key=lambda p: tuple(p.cost))
    unique: list[Any] = []
    for p in forced:
        if all(p.elements != q.elements for q in unique):
            unique.append(p)
    return unique[:k]


def family_key(
    kb: KnowledgeBase, scenario: str, elements: tuple[Element, ...], objective: Objective
) -> str:
    """What a stored policy is for, as a JSON key (knowledge, scenario, elements, objective)."""
    return json.dumps(
        {
            "knowledge_base": [kb.name, kb.version],
            "scenario": scenario,
            "elements": [e.to_dict() for e in elements],
            "objective": objective.to_dict(),
        },
        sort_keys=True,
    )


def _procedure_for(
    the_plan: Any,
    req: SynthesizeCreate,
    name: str,
    values: dict[str, float],
    objective: Objective,
    kb: KnowledgeBase,
    ctx: JobContext,
    workdir: Path,
    report: Report,
) -> dict[str, Any]:
    elements = tuple(_element(m) for m in the_plan.manipulations if m.action == "move")
    t = req.training
    family = family_key(kb, name, elements, objective)
    stored = ctx.store.find_policy(family, values) if (ctx.store and t.reuse) else None
    if stored is not None:
        report.progress({"stage": "extracting", "reused": stored["id"]}, force=True)
        policy = load_run(stored["run_dir"])
        procedure = operator_procedure(policy.spec, values, policy.act)
        logger.info("procedure for %s %s from stored policy %s", name, values, stored["id"])
        return {
            "procedure": procedure.to_dict(),
            "training": None,
            "reused": {
                "policy_id": stored["id"],
                "ranges": stored["ranges"],
                "trained_by": stored["trained_by"],
            },
        }

    ranges = {k: (float(lo), float(hi)) for k, (lo, hi) in (t.ranges or {}).items()}
    fixed = {k: v for k, v in values.items() if k not in ranges}
    space = ScenarioSpace(name, params=fixed, ranges=ranges)
    env = EnvSpec(
        scenario=space, elements=elements, objective=objective, time_feature=space.randomized
    )
    # the oracle first: the ceiling the training curve is drawn against and stops near
    ceiling = oracle(
        replace(env, scenario=ScenarioSpace(name, params=values)), warm_up(name, [values])
    )
    best = float(ceiling.total_reward[0])
    report.progress({"oracle_reward": best, "elements": [e.tag for e in elements]}, force=True)
    spec = TrainingSpec(
        env=env,
        run_dir=str(workdir / "run"),
        timesteps=t.timesteps,
        seed=t.seed,
        # a family policy is judged on many scenarios, not against this one's oracle
        reward_threshold=t.stop_at * best if t.stop_at > 0 and not space.randomized else None,
        wall_time_s=t.wall_time_s,
    )
    first = [True]  # each candidate's first point is always sent (the throttle is shared)

    def progress(point: Any) -> None:
        report.progress(_jsonable(point), force=first[0])
        first[0] = False

    trained = train(spec, progress=progress)
    if trained.curve:
        report.progress(_jsonable(trained.curve[-1]), force=True)
    report.progress({"stage": "extracting"}, force=True)
    policy = load_run(trained.run_dir)
    procedure = operator_procedure(env, values, policy.act, ceiling)
    if space.randomized and ctx.store is not None:
        ctx.store.add_policy(
            family,
            name,
            fixed,
            {k: [lo, hi] for k, (lo, hi) in ranges.items()},
            trained.run_dir,
            ctx.procedure_id,
            {"best_eval_reward": trained.best_eval_reward, "timesteps": trained.timesteps},
        )
    return {"procedure": procedure.to_dict(), "training": trained.to_dict(), "reused": None}


# Coarsest first: the fraction of each element's range below which a change is merged into
# the step before. An operator reads a few deliberate moves better than a drizzle of tiny ones.
MERGE_FRACTIONS = (0.05, 0.02, 0.01, 0.005)
# A coarser procedure is taken while it keeps this much of the policy's own reward.
KEEP_REWARD = 0.99


def operator_procedure(
    env: EnvSpec, values: dict[str, float], act: Any, ceiling: Any = None
) -> Procedure:
    """The policy's procedure with the fewest steps that keeps KEEP_REWARD of its reward.

    Each candidate is the policy's value sequence with small changes merged, replayed open
    loop on the simulator, so its KPIs are those of the steps an operator would follow.
    """
    if ceiling is None:
        ceiling = oracle(
            replace(env, scenario=ScenarioSpace(env.scenario.name, params=values)),
            warm_up(env.scenario.name, [values]),
        )
    finest = None
    for frac in MERGE_FRACTIONS:
        tol = {e.tag: frac * (e.hi - e.lo) for e in env.elements}
        proc = synthesize_procedure(env, values, act, oracle_result=ceiling, tolerance=tol)
        finest = proc
        if proc.kpis["proposed"].reward >= KEEP_REWARD * proc.policy_reward:
            return proc
    assert finest is not None
    return finest


def _element(m: Any) -> Element:
    """The plan's element; what the base leaves out comes from the simulator's signal table."""
    lo, hi = (None, None) if m.range is None else (float(m.range[0]), float(m.range[1]))
    step = None if m.max_step is None else float(m.max_step)
    return Element.for_tag(m.element, lo, hi, step)


def _jsonable(p: Any) -> dict[str, Any]:
    d = p.to_dict() if hasattr(p, "to_dict") else dict(p)
    return {k: v for k, v in d.items() if v is None or isinstance(v, (int, float, str, bool))}


def _nothing_to_do(
    name: str,
    values: dict[str, float],
    objective: Objective,
    plan_dict: dict[str, Any],
    seen: dict[str, Any],
) -> dict[str, Any]:
    """The goal already holds: the procedure is to change nothing. PID alone is the evidence;
    the oracle (on the base's default element, PC130.SV) says how much better any procedure
    could do."""
    env = EnvSpec(
        scenario=ScenarioSpace(name, params=values),
        elements=default_elements(),
        objective=objective,
    )
    starts = warm_up(name, [values])
    pid = Trajectory.from_rollout("pid", run_pid(env, starts), env.elements)
    best = oracle(env, starts)
    orc = Trajectory.from_rollout("oracle", best.rollout, env.elements)
    pid_kpis = compute_kpis(objective, pid).to_dict()
    kpis = {"proposed": pid_kpis, "pid": pid_kpis, "oracle": compute_kpis(objective, orc).to_dict()}
    proc = {
        "scenario": {"name": name, "params": values},
        "objective": objective.to_dict(),
        "steps": [],
        "note": "no manipulation needed: the goal already holds",
        "trajectories": {"pid": pid.to_dict(), "proposed": pid.to_dict(), "oracle": orc.to_dict()},
        "kpis": kpis,
    }
    return {
        "plan": plan_dict,
        "procedure": proc,
        "kpis": kpis,
        "explanation": explanation(plan_dict, proc, seen),
        "training": None,
        "reused": None,
        "observations": seen,
    }


def explanation(
    plan_dict: dict[str, Any],
    proc: dict[str, Any],
    seen: dict[str, Any],
    candidates: list[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """The planner's reasoning with, per procedure step, the simulated evidence."""
    traj = proc.get("trajectories", {})
    target = (proc.get("objective") or {}).get("target", "PC130.PV")
    evidence = []
    for step in proc.get("steps", []):
        t = int(step["t_min"])
        row: dict[str, Any] = {"t_min": t, "element": step["element"], "value": step["value"]}
        for run in ("proposed", "pid"):
            series = traj.get(run, {}).get("signals", {}).get(target)
            if series:
                later = min(len(series) - 1, t + 5)
                row[f"{run}_{target}_at_step"] = series[t]
                row[f"{run}_{target}_5_min_later"] = series[later]
        evidence.append(row)
    return {
        "observations": seen,
        "diagnosis": plan_dict.get("diagnosis", []),
        "discriminators": plan_dict.get("discriminators", []),
        "reasoning": plan_dict.get("reasoning", []),
        "manipulations": plan_dict.get("manipulations", []),
        "alternatives": plan_dict.get("alternatives", []),
        "evidence": {"target": target, "steps": evidence, "kpis": proc.get("kpis")},
        "candidates": candidates or [],
    }
