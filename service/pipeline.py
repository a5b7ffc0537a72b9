"""The pipeline that joins the packages, run by the API's workers and by ``opsynth synthesize``.

simulate the scenario up to the procedure start → qualify the readings → plan (diagnosis,
selection, ordering, with the planner's own explanation) → build the env from the plan →
train PPO → extract the procedure (with PID alone and the oracle beside it) → result.

The result is JSON-safe: ``plan``, ``procedure``, ``kpis``, ``explanation``, ``training``,
``observations`` (what the planner was given). A request the knowledge cannot serve ends in
:class:`~service.jobs.PipelineError` with the planner's reason in plant terms.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Protocol

from agent.baselines import oracle
from agent.episodes import warm_up
from agent.errors import AgentError
from agent.procedure import Trajectory, compute_kpis, synthesize_procedure
from agent.rollout import run_pid
from agent.spec import Element, EnvSpec, Objective, ScenarioSpace, default_elements
from agent.training import TrainingSpec, load_run, train
from knowledge import KnowledgeBase, KnowledgeError, bundled_bases, load_knowledge_base
from knowledge.loader import resolve_base
from planner import PlanningError, Unsatisfiable, make_request, plan, qualify_readings, why_not
from service.api.schemas import SynthesizeCreate
from service.jobs import JobContext, PipelineError
from service.storage import Status
from simulator import get_scenario
from simulator.run import prepare
from simulator.signals import SIGNALS_BY_TAG

logger = logging.getLogger(__name__)

# A malfunction shows no symptom at its onset: when the procedure starts earlier than this,
# the planner reads the plant this long after the onset (the seed's MAL03 case starts at 0).
OBSERVE_AFTER_MIN = 2.0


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
    return sorted(p.name for p in knowledge_dir.iterdir() if (p / "base.yaml").is_file())


def load_base(name: str, knowledge_dir: Path | None = None) -> KnowledgeBase:
    """The knowledge base ``name``, its tags checked against the simulator's signal table."""
    try:
        return load_knowledge_base(base_path(name, knowledge_dir), known_tags=set(SIGNALS_BY_TAG))
    except KnowledgeError as exc:
        raise PipelineError(f"knowledge base {name!r}: {exc}") from exc


def observe(scenario: str, values: dict[str, float]) -> tuple[float, dict[str, float]]:
    """The minute after onset the planner reads the plant, and every reading then."""
    at = max(values.get("start_min", 0.0), OBSERVE_AFTER_MIN)
    plant, _, _ = prepare(scenario, {**values, "start_min": at})
    return at, {tag: float(v[0]) for tag, v in plant.read().items()}


def objective_for(req: SynthesizeCreate) -> Objective:
    if req.objective is None:
        return Objective()
    o = req.objective
    normal = o.normal if o.normal is not None else SIGNALS_BY_TAG[o.target].normal
    try:
        return Objective(target=o.target, normal=normal, scale=o.scale)
    except AgentError as exc:
        raise PipelineError(f"objective: {exc}") from exc


def run_pipeline(request: dict[str, Any], report: Report, ctx: JobContext) -> dict[str, Any]:
    """Serve one synthesis request; see the module docstring."""
    req = SynthesizeCreate.model_validate(request)
    name = req.scenario.name
    values = get_scenario(name).resolve(req.scenario.params)
    objective = objective_for(req)

    # 1-2. the plant as the planner sees it, qualified against the knowledge base
    observed_at, readings = observe(name, values)
    kb = load_base(req.knowledge_base, ctx.knowledge_dir)
    observations = qualify_readings(readings, kb)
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

    # 4. env from the plan, PPO training
    elements = tuple(_element(m) for m in the_plan.manipulations if m.action == "move")
    env = EnvSpec(
        scenario=ScenarioSpace(name, params=values), elements=elements, objective=objective
    )
    report.stage(Status.TRAINING)
    # the oracle first: the ceiling the training curve is drawn against and stops near
    ceiling = oracle(env, warm_up(name, [values]))
    best = float(ceiling.total_reward[0])
    report.progress({"oracle_reward": best}, force=True)
    t = req.training
    spec = TrainingSpec(
        env=env,
        run_dir=str(ctx.workdir / "run"),
        timesteps=t.timesteps,
        seed=t.seed,
        reward_threshold=t.stop_at * best if t.stop_at > 0 else None,
        wall_time_s=t.wall_time_s,
    )
    trained = train(spec, progress=lambda p: report.progress(_jsonable(p)))
    if trained.curve:
        report.progress(_jsonable(trained.curve[-1]), force=True)
    policy = load_run(trained.run_dir)

    # 5. procedure with PID alone and the oracle beside it
    procedure = synthesize_procedure(env, values, policy.act, oracle_result=ceiling)
    proc = procedure.to_dict()
    kpis = proc["kpis"]
    return {
        "plan": plan_dict,
        "procedure": proc,
        "kpis": kpis,
        "explanation": explanation(plan_dict, proc, seen),
        "training": trained.to_dict(),
        "observations": seen,
    }


def _element(m: Any) -> Element:
    if m.range is None or m.max_step is None:
        return next(e for e in default_elements() if e.tag == m.element)
    return Element(m.element, float(m.range[0]), float(m.range[1]), float(m.max_step))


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
    """The goal already holds: the procedure is to change nothing; PID alone is the evidence."""
    env = EnvSpec(
        scenario=ScenarioSpace(name, params=values),
        elements=default_elements(),
        objective=objective,
    )
    pid = Trajectory.from_rollout("pid", run_pid(env, warm_up(name, [values])), env.elements)
    kpis = {
        "proposed": compute_kpis(objective, pid).to_dict(),
        "pid": compute_kpis(objective, pid).to_dict(),
        "oracle": None,
    }
    proc = {
        "scenario": {"name": name, "params": values},
        "steps": [],
        "note": "no manipulation needed: the goal already holds",
        "trajectories": {"pid": pid.to_dict(), "proposed": pid.to_dict()},
        "kpis": kpis,
    }
    return {
        "plan": plan_dict,
        "procedure": proc,
        "kpis": kpis,
        "explanation": explanation(plan_dict, proc, seen),
        "training": None,
        "observations": seen,
    }


def explanation(
    plan_dict: dict[str, Any], proc: dict[str, Any], seen: dict[str, Any]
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
    }
