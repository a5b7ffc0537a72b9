"""The pipeline that joins the packages, run by the API's workers and by ``opsynth synthesize``.

find the plant (the request's ``plant``, else the knowledge base's ``paired_simulator``, else
the feed section) and check the request against it → simulate the scenario up to the
procedure start → qualify the readings → plan (diagnosis, selection, ordering, with the
planner's own explanation) → build the env from the plan → train PPO → extract the
procedure (with PID alone and the oracle beside it) → result.

The result is a typed :class:`~opsynth.service.results.SynthesisResult` (plan, procedure with
its KPIs, explanation, training, observations); the worker and the CLI serialise it. A
request the knowledge cannot serve ends in :class:`~opsynth.service.errors.PipelineError` with
the planner's reason in plant terms and a :class:`~opsynth.service.results.Partial`.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from pydantic import ValidationError

from opsynth.agent.baselines import OracleCache, OracleResult, oracle
from opsynth.agent.config import dump
from opsynth.agent.episodes import warm_up
from opsynth.agent.errors import AgentError
from opsynth.agent.procedure import (
    Procedure,
    add_oracle,
    add_oracle_variant,
    hold_procedure,
    synthesize_procedure,
)
from opsynth.agent.runs import CurvePoint
from opsynth.agent.spec import Element, EnvSpec, Objective, ScenarioSpace
from opsynth.agent.training import TrainingResult, TrainingSpec, load_run, train
from opsynth.knowledge import Direction, KnowledgeBase
from opsynth.planner import (
    Plan,
    PlannerProcess,
    PlanningError,
    PlanningLimitError,
    Unsatisfiable,
    frozen_tags,
    make_request,
    moving_tags,
    qualify_readings,
)
from opsynth.planner.explanation import Manipulation
from opsynth.planner.request import PlanRequest
from opsynth.planner.solving import Deadline
from opsynth.service.context import JobContext
from opsynth.service.errors import NotFoundError, PipelineError
from opsynth.service.knowledge_bases import KnowledgeBaseRepository
from opsynth.service.models import (
    RequestPlantError,
    SynthesizeCreate,
    check_pairing,
    check_request,
    request_plant,
)
from opsynth.service.planning import job_planner
from opsynth.service.results import (
    Candidate,
    Evidence,
    Forecast,
    Observed,
    OracleProgress,
    Partial,
    PlanningFailure,
    ProcedureExplanation,
    Progress,
    Reused,
    StageProgress,
    StepEvidence,
    SynthesisResult,
)
from opsynth.service.settings import get_settings
from opsynth.service.storage import Status, Store
from opsynth.simulator.plants import (
    DEFAULT_PLANT,
    PlantDefinition,
    PlantError,
    RunningPlant,
    get_plant,
    resolve_plant,
    scenario_target,
)
from opsynth.simulator.run import SEED_SCALE, prepare

logger = logging.getLogger(__name__)

# A malfunction shows no symptom at its onset. The planner reads the plant at the procedure
# start, but not before OBSERVE_AFTER_MIN after the onset (the seed's MAL03 case starts at
# 0); if the objective's target and every other reading are still inside their bands then, it
# keeps watching minute by minute, up to WATCH_MIN more, until one leaves it (a slow ramp
# shows late; a sensor fault may never move the target): the first symptom, as an operator
# reads the first alarm (on the whole plant, read later, a malfunction has travelled through
# the recycles and its diagnosis over 20 moved tags ran past the time limit). The elements
# chosen then are moved from the procedure start.
OBSERVE_AFTER_MIN = 2.0
WATCH_MIN = 15
# If the target is still inside its band at the end of the watch, "nothing to do" is decided
# on a forecast: the running plant as observed is run on (snapshot, run, restore) under PID
# alone for the objective's horizon, the disturbance going on as the plant has it; when PID
# alone is forecast to lose more than ACT_THRESHOLD of the objective's maximum, the target is
# given to the planner as a goal to correct on the side of its forecast peak deviation
# (Observed.forecast_goals), so a procedure is made. A forecast is not a reading: the
# diagnosis still reads the target as it reads (normal), and abduces the cause from the
# readings alone.
HORIZON_MIN = EnvSpec.episode_minutes  # the objective's horizon: the episode it is summed over
ACT_THRESHOLD = 0.02  # the default of OPSYNTH_ACT_THRESHOLD and a request's act_threshold
# the oracle's iterations, before the training or after the answer alike (so that a result's
# oracle does not depend on when it ran; synthesize_procedure's default)
ORACLE_ITERATIONS = 40
# A training stops at a request's ``stop_at`` of the oracle, which must then run before it.
# Where the request leaves it out: 0.99 on the feed section (its oracle takes seconds) and 0
# elsewhere: on the whole plant the oracle takes 0.4-17 min (docs/vam-plant-table.json), far
# more than the 1,920 timesteps that training there gets, so the answer comes first and the
# oracle follows as the result's comparisons.
STOP_AT = {DEFAULT_PLANT: 0.99}

# one candidate plan's outcome: its procedure, the training (None: a stored policy's), the
# stored policy used (if any) and the spec its oracle is left to run on (None: it ran)
CandidateRun = tuple[Procedure, TrainingResult | None, Reused | None, EnvSpec | None]


class Report(Protocol):
    """Where the pipeline tells its progress (the job's Reporter, or the CLI's bar)."""

    def stage(self, status: Status) -> None: ...

    def progress(self, data: Progress, force: bool = False) -> None: ...


def load_base(name: str, knowledge_dir: Path | None = None) -> KnowledgeBase:
    """The knowledge base ``name`` (bundled, or uploaded in ``knowledge_dir``), from the
    repository; one that is unknown or does not load fails the job with the reason."""
    try:
        return KnowledgeBaseRepository(knowledge_dir).load(name)
    except NotFoundError as exc:
        raise PipelineError(str(exc)) from exc


def plant_for(req: SynthesizeCreate, kb: KnowledgeBase) -> PlantDefinition:
    """The plant the request runs on (its ``plant``, else ``kb``'s ``paired_simulator``, else
    the feed section), with the request checked against it: a PipelineError names the field
    that does not fit (a plant the base is not for, an unknown scenario or tag, a parameter
    out of range)."""
    plant_id = request_plant(req.plant, kb.paired_simulator)
    try:
        plant = get_plant(plant_id)
    except PlantError as exc:
        raise PipelineError(f"plant: {exc}") from exc
    try:
        check_pairing(req.plant, kb.name, kb.paired_simulator)
        check_request(req, plant)
    except RequestPlantError as exc:
        field = ".".join(exc.loc)
        raise PipelineError(f"{field}: {exc.message}" if field else exc.message) from exc
    return plant


def observe(
    scenario: str,
    values: dict[str, float],
    kb: KnowledgeBase,
    target: str,
    plant: PlantDefinition | str | None = None,
    *,
    objective: Objective | None = None,
    act_threshold: float = ACT_THRESHOLD,
) -> Observed:
    """When the planner reads ``plant`` (minutes after onset; default the feed section), the
    readings of the tags ``kb`` qualifies and their qualification (see OBSERVE_AFTER_MIN).

    A ``target`` inside its band at the end of the watch stays qualified as it reads (normal);
    the forecast of PID alone over HORIZON_MIN (:func:`forecast`, on ``objective``, default
    the plant's seed-style objective on ``target``) comes beside it (``Observed.forecast``),
    and when it loses more than ``act_threshold`` the target is a goal to correct on the
    forecast's side (``Observed.forecast_goals``), not an observation.

    Where a malfunction of ``kb`` holds a reading (``holds``), the watch's trend is also read
    for frozen measurements (``planner.frozen_tags``: flat for FROZEN_MIN minutes while the
    plant moves), judged against the plant in normal operation over the same minutes (run
    alongside): ``Observed.frozen``."""
    definition = resolve_plant(plant)
    at = max(values.get("start_min", 0.0), OBSERVE_AFTER_MIN)
    running, _, _ = prepare(scenario, {**values, "start_min": at}, plant=definition)
    reference = None
    if any(m.holds for m in kb.malfunctions) and "normal" in definition.scenarios:
        reference, _, _ = prepare("normal", {"start_min": at}, plant=definition)
    trend: list[dict[str, float]] = []
    normal: list[dict[str, float]] = []
    for k in range(WATCH_MIN + 1):
        readings = {tag: float(v[0]) for tag, v in running.read().items()}
        trend.append(readings)
        if reference is not None:
            normal.append({tag: float(v[0]) for tag, v in reference.read().items()})
        qualified = qualify_readings(readings, kb)
        inside = qualified.get(target, Direction.NORMAL) is Direction.NORMAL
        symptom = any(d is not Direction.NORMAL for d in qualified.values())
        if k == WATCH_MIN or not inside or symptom:
            seen = {t: readings[t] for t in qualified}
            frozen = (
                frozen_tags(trend, kb, live=moving_tags(normal)) if reference is not None else ()
            )
            frozen = tuple(t for t in frozen if t in qualified)
            if not inside:
                return Observed(at + k, seen, dict(qualified), frozen=frozen)
            goal = objective or Objective.for_plant(
                definition.id, target=target, normal=definition.signal(target).normal
            )
            ahead = forecast(running, goal, at + k, act_threshold, definition.signal(target).unit)
            return Observed(at + k, seen, dict(qualified), ahead, frozen)
        running.advance(1.0)
        if reference is not None:
            reference.advance(1.0)
    raise AssertionError("unreachable")  # pragma: no cover


def forecast(
    running: RunningPlant[Any],
    objective: Objective,
    at_min: float,
    act_threshold: float = ACT_THRESHOLD,
    unit: str = "",
    minutes: int = HORIZON_MIN,
) -> Forecast:
    """What PID alone would do from ``running``'s state now (``at_min`` after the onset, row 0):
    the same plant run on for ``minutes`` with set points as they are, its malfunction going on
    as the plant has it (the forecast knows nothing more of it), then put back as it was.

    The objective's reward per minute counts as in an episode (a trip ends it: the minutes
    left earn nothing); the decision is to act when ``maximum − reward`` exceeds
    ``act_threshold`` of the maximum (one per minute) and the target deviates at all.
    ``unit`` is the target's, for the sentence."""
    target = objective.target
    snap = running.snapshot()
    try:
        now = float(running.read([target])[target][0])
        peak, peak_min = now - objective.normal, at_min
        reward = 0.0
        for k in range(1, minutes + 1):
            before = np.asarray(running.tripped, dtype=bool).copy()
            running.advance(1.0)
            readings = running.read()
            tripped = np.asarray(running.tripped, dtype=bool)
            reward += float(objective.step_reward(readings, tripped & ~before)[0])
            dev = float(readings[target][0]) - objective.normal
            if abs(dev) > abs(peak):
                peak, peak_min = dev, at_min + k
            if tripped[0]:
                break
    finally:
        running.restore(snap)
    maximum = float(minutes)
    loss = maximum - reward
    direction = Direction.UP if peak > 0 else Direction.DOWN if peak < 0 else Direction.NORMAL
    act = loss > act_threshold * maximum and direction is not Direction.NORMAL
    side = "above" if peak > 0 else "below"
    size = np.format_float_positional(abs(peak), precision=4, unique=False, fractional=False)
    text = (
        f"Forecast of PID alone from the plant as read {at_min:g} min after the onset, over "
        f"the objective's {minutes} min: reward {reward:.2f} of {maximum:g}, a loss of "
        f"{loss:.2f}, {'above' if loss > act_threshold * maximum else 'within'} the threshold "
        f"{act_threshold * maximum:.2f} ({act_threshold * 100:g}% of the maximum); "
        + (
            f"{target} is furthest from normal {peak_min:g} min after the onset, "
            f"{size}{' ' + unit if unit else ''} {side} it"
            if peak
            else f"{target} stays at normal"
        )
        + (
            f". {target}, inside its band now, is given to the planner as a goal forecast "
            f"{direction.value} (not as a reading): act."
            if act
            else ": nothing to do."
        )
    )
    return Forecast(
        at_min=at_min,
        minutes=minutes,
        target=target,
        pid_reward=reward,
        maximum=maximum,
        loss=loss,
        threshold=act_threshold,
        peak_deviation=peak,
        peak_min=peak_min,
        direction=direction,
        act=act,
        text=text,
    )


def objective_for(req: SynthesizeCreate, plant: PlantDefinition | None = None) -> Objective:
    """The agent's objective on ``plant`` (default the feed section) from the (already
    validated) request: the seed-style objective on the scenario's target
    (:meth:`Objective.for_plant`: the scenario's own target where it names one, as every
    whole-plant scenario does, else the plant's reward tag) with the request's target, normal
    and scale where it gives them (on the feed section the scale defaults to the seed's 50,
    whatever the target)."""
    plant_id = plant.id if plant is not None else DEFAULT_PLANT
    name = req.scenario.name
    fields: dict[str, Any] = {}
    o = req.objective
    if o is not None:
        target = o.target or (scenario_target(plant, name) if plant is not None else "PC130.PV")
        try:
            normal = get_plant(plant_id).signal(target).normal if o.normal is None else o.normal
        except KeyError as exc:
            raise PipelineError(f"objective.target: {exc.args[0]}") from exc
        fields = {"target": target, "normal": normal}
        if o.scale is not None:
            fields["scale"] = o.scale
        elif plant_id == DEFAULT_PLANT:
            fields["scale"] = SEED_SCALE
    try:
        return Objective.for_plant(plant_id, scenario=name, **fields)
    except AgentError as exc:
        raise PipelineError(str(exc)) from exc


def run_pipeline(
    request: dict[str, Any] | SynthesizeCreate, report: Report, ctx: JobContext
) -> SynthesisResult:
    """Serve one synthesis request; see the module docstring."""
    req = (
        request
        if isinstance(request, SynthesizeCreate)
        else SynthesizeCreate.model_validate(request)
    )
    name = req.scenario.name
    kb = load_base(req.knowledge_base, ctx.knowledge_dir)
    plant = plant_for(req, kb)
    values = plant.scenario(name).resolve(req.scenario.params)
    objective = objective_for(req, plant)

    # 1-2. the plant as the planner sees it, qualified against the knowledge base
    seen = observe(
        name, values, kb, objective.target, plant, objective=objective, act_threshold=act_for(req)
    )

    # 3. plan (or, for a why-not training, the plan re-solved with the element forced), in a
    # child process, under one deadline and the memory limit for the whole stage (the
    # candidates' plans included)
    planner = job_planner()
    plan_request, the_plan, deadline = plan_stage(req, kb, seen, objective.target, planner)
    logger.info(
        "plan for %s %s on %s: %s (%s)", name, values, plant.id, the_plan.elements, the_plan.status
    )

    if not the_plan.elements:
        # the goal already holds: the procedure is to change nothing, answered at once; the
        # oracle (on the base's default element) follows: how much better any procedure
        # could do
        env = EnvSpec.for_plant(plant.id, name, values, objective=objective)
        held = hold_procedure(env, values, with_oracle=False)
        return SynthesisResult(
            the_plan,
            held,
            explanation(the_plan, held, seen),
            seen,
            comparisons="pending",
            oracle_spec=env,
        )

    # 4-5. for each candidate plan: env from the plan, PPO (or a stored policy), procedure
    plans = [the_plan]
    if req.training.candidates > 1 and not req.force_element:
        # the next plans by the planner's cost, within what is left of the stage's deadline
        try:
            plans += planner.next_plans(
                plan_request, the_plan, req.training.candidates - 1, deadline=deadline
            )
        except PlanningLimitError as exc:
            logger.warning("candidate plans: %s; going on with the best plan alone", exc)
    report.stage(Status.TRAINING)
    subdirs = [ctx.workdir / f"candidate-{r}" for r in range(1, len(plans) + 1)]
    if len(plans) == 1:
        subdirs = [ctx.workdir]
    here = plans
    others = None
    if ctx.on_ray and len(plans) > 1:
        # on Ray the runners-up train side by side with the first, each as its own task
        # anywhere in the cluster; the first trains here and reports its progress live
        here = plans[:1]
        jobs = [
            CandidateJob(req.model_dump(mode="json"), p, str(subdirs[i]), _context_fields(ctx))
            for i, p in enumerate(plans[1:], start=1)
        ]
        others = ctx.side_by_side(train_candidate, jobs)
    runs = [
        _procedure_for(p, req, plant, name, values, objective, kb, ctx, subdirs[i], report)
        for i, p in enumerate(here)
    ]
    if others is not None:
        runs += others()
    best = max(range(len(runs)), key=lambda i: runs[i][0].kpis["proposed"].reward)
    chosen_plan, (procedure, training, reused, oracle_spec) = plans[best], runs[best]
    candidates = None
    if len(plans) > 1:
        candidates = tuple(
            Candidate(i + 1, p.elements, p.cost, runs[i][0].kpis["proposed"], i == best)
            for i, p in enumerate(plans)
        )
    return SynthesisResult(
        plan=chosen_plan,
        procedure=procedure,
        explanation=explanation(chosen_plan, procedure, seen, candidates or ()),
        observations=seen,
        training=training,
        reused=reused,
        candidates=candidates,
        # a procedure without its oracle comes first; the oracle follows (complete_comparisons)
        comparisons="done" if "oracle" in procedure.kpis else "pending",
        oracle_spec=oracle_spec,
    )


def complete_comparisons(result: SynthesisResult, ctx: JobContext) -> SynthesisResult:
    """``result`` with what its first answer left out, when its comparisons are pending: the
    oracle of the request's parameters (through the job's oracle cache) on the procedure's
    ``oracle_spec``; for a stored policy's answer, also, if the full variant was shown, the
    search for the shorter ones, as the procedure had them before (same policy, same rollout,
    so the same steps); and the oracle's own steps as the variant ``oracle`` where they beat
    every variant (:func:`~opsynth.agent.procedure.add_oracle_variant`; the procedure's steps
    stay). ``comparisons`` is ``done``, or ``unavailable`` if the policy's run folder is
    gone. A result not pending is returned as it is."""
    if result.comparisons != "pending":
        return result
    first = result.procedure
    policy = None
    if result.reused is None:
        if result.oracle_spec is None:
            return replace(result, comparisons="unavailable")
        spec = result.oracle_spec
    else:
        stored = ctx.store.policy(result.reused.policy_id) if ctx.store is not None else None
        try:
            if stored is None:
                raise AgentError(f"stored policy {result.reused.policy_id} is gone")
            policy = load_run(stored.run_dir)
        except AgentError as exc:
            logger.warning("oracle comparison unavailable: %s", exc)
            return replace(result, comparisons="unavailable")
        spec = policy.spec
    values = dict(first.scenario.params)
    starts = warm_up(spec.scenario.name, [values], spec.plant)
    orc = oracle(spec, starts, max_iter=ORACLE_ITERATIONS, cache=oracle_cache(ctx))
    done = add_oracle(first, orc)
    if policy is not None and len(first.variants) == 1:  # the shorter variants were left
        again = synthesize_procedure(
            spec, values, policy.act, oracle_result=orc, variant=first.default_variant or "full"
        )
        if again.steps == first.steps:
            done = again
        else:  # not expected (the same rollout); the steps an operator has keep
            logger.warning("variants of %s: steps differ from the first answer's", values)
    done = add_oracle_variant(spec, done, orc, starts=starts)
    return replace(
        result,
        procedure=done,
        explanation=explanation(result.plan, done, result.observations, result.candidates or ()),
        comparisons="done",
    )


@dataclass(frozen=True)
class CandidateJob:
    """A runner-up plan to train elsewhere (a Ray task): the request as JSON data, the plan,
    its run folder and what its job context needs, all picklable."""

    request: dict[str, Any]
    plan: Plan
    workdir: str
    context: dict[str, Any]


def _context_fields(ctx: JobContext) -> dict[str, Any]:
    url = ctx.store.engine.url.render_as_string(hide_password=False) if ctx.store else None
    return {
        "knowledge_dir": str(ctx.knowledge_dir) if ctx.knowledge_dir else None,
        "database_url": url,
        "procedure_id": ctx.procedure_id,
        "cache_dir": str(ctx.cache_dir) if ctx.cache_dir else None,
    }


class _Quiet:
    """The report of a candidate trained elsewhere: its result is what counts, its progress
    is not streamed (the first candidate's is)."""

    def stage(self, status: Status) -> None:
        pass

    def progress(self, data: Progress, force: bool = False) -> None:
        pass


def train_candidate(job: CandidateJob) -> CandidateRun:
    """Train one candidate plan from scratch in this process (a Ray task's body): the base,
    plant, scenario and objective are resolved again from the request, as the job did."""

    c = job.context
    req = SynthesizeCreate.model_validate(job.request)
    kdir = Path(c["knowledge_dir"]) if c["knowledge_dir"] else None
    kb = load_base(req.knowledge_base, kdir)
    plant = plant_for(req, kb)
    name = req.scenario.name
    values = plant.scenario(name).resolve(req.scenario.params)
    store = Store(c["database_url"], migrate=False) if c["database_url"] else None
    cache = Path(c["cache_dir"]) if c["cache_dir"] else None
    workdir = Path(job.workdir)
    ctx = JobContext(workdir, kdir, store, c["procedure_id"], cache)
    objective = objective_for(req, plant)
    return _procedure_for(job.plan, req, plant, name, values, objective, kb, ctx, workdir, _Quiet())


def plan_stage(
    req: SynthesizeCreate,
    kb: KnowledgeBase,
    seen: Observed,
    target: str,
    planner: PlannerProcess,
) -> tuple[PlanRequest, Plan, Deadline]:
    """The planning stage of a job: the plan for what was ``seen`` (and the operator's
    observations) toward ``target``, or, with ``force_element``, the plan re-solved with it
    forced; with the request it was made from and the stage's deadline (the candidates' plans
    share it). A plan that cannot be made, or planning past a limit, is a PipelineError with
    the planner's reason (a limit's names its setting)."""
    try:
        operator = [(o.tag, o.reading) for o in req.observations]
        given = {tag for tag, _ in operator}
        simulated = [(t, d) for t, d in seen.qualified.items() if t not in given]
        plan_request = make_request(
            kb,
            [*simulated, *operator],
            [target],
            equipment=req.equipment,
            frozen=[t for t in seen.frozen if t not in given],
            # a forecast is a goal's deviation to correct, not a reading (an operator's reading
            # of the tag comes first)
            forecast={t: d for t, d in seen.forecast_goals().items() if t not in given},
        )
        deadline = planner.deadline(plan_request)
        if req.force_element:
            forced = planner.why_not(plan_request, req.force_element, deadline=deadline)
            if forced.forced_plan is None:
                raise PipelineError(
                    f"no plan uses {req.force_element}: {forced.summary}", Partial(seen)
                )
            return plan_request, forced.forced_plan, deadline
        return plan_request, planner.plan(plan_request, deadline=deadline), deadline
    except Unsatisfiable as exc:
        failure = PlanningFailure(
            exc.stage,
            exc.reason,
            tuple(exc.core),
            exc.diagnosis,
            exc.alternatives,
        )
        raise PipelineError(f"no plan: {exc.reason}", Partial(seen, failure)) from exc
    except PlanningError as exc:
        raise PipelineError(f"planning failed: {exc}", Partial(seen)) from exc


def family_key(
    kb: KnowledgeBase,
    scenario: str,
    elements: tuple[Element, ...],
    objective: Objective,
    plant: str = DEFAULT_PLANT,
) -> str:
    """What a stored policy is for, as a JSON key (knowledge, scenario, elements, objective,
    and the plant unless it is the feed section, whose keys stay as they were)."""
    key: dict[str, Any] = {
        "knowledge_base": [kb.name, kb.version],
        "scenario": scenario,
        "elements": [dump(e) for e in elements],
        "objective": dump(objective),
    }
    if plant != DEFAULT_PLANT:
        key["plant"] = plant
    return json.dumps(key, sort_keys=True)


def _procedure_for(
    the_plan: Plan,
    req: SynthesizeCreate,
    plant: PlantDefinition,
    name: str,
    values: dict[str, float],
    objective: Objective,
    kb: KnowledgeBase,
    ctx: JobContext,
    workdir: Path,
    report: Report,
) -> CandidateRun:
    """The procedure of ``the_plan``: from a stored policy, or trained. The oracle runs
    before training when the training stops near it (``stop_at``), else it is left to
    :func:`complete_comparisons` on the spec returned last (None: the procedure has it)."""
    elements = tuple(element_for(m, plant.id) for m in the_plan.manipulations if m.action == "move")
    t = req.training
    family = family_key(kb, name, elements, objective, plant.id)
    stored = ctx.store.find_policy(family, values) if (ctx.store and t.reuse) else None
    variant = variant_for(req)
    if stored is not None:
        report.progress(StageProgress("extracting", reused=stored.id), force=True)
        policy = load_run(stored.run_dir)
        # the answer first: the oracle and, when the full variant is shown, the search for
        # shorter ones (most of a reuse's time) follow as an update (complete_comparisons)
        procedure = synthesize_procedure(
            policy.spec,
            values,
            policy.act,
            variant=variant,
            search_variants=variant != "full",
            with_oracle=False,
        )
        logger.info("procedure for %s %s from stored policy %s", name, values, stored.id)
        reused = Reused(stored.id, dict(stored.ranges), stored.trained_by)
        return procedure, None, reused, None

    ranges = {k: (float(lo), float(hi)) for k, (lo, hi) in (t.ranges or {}).items()}
    fixed = {k: v for k, v in values.items() if k not in ranges}
    env = EnvSpec.for_plant(
        plant.id,
        name,
        params=fixed,
        ranges=ranges,
        elements=elements,
        objective=objective,
        time_feature=any(hi > lo for lo, hi in ranges.values()),
    )
    space = env.scenario
    here = replace(env, scenario=ScenarioSpace(name, params=values, plant=plant.id))
    # a family policy is judged on many scenarios, not against this one's oracle
    stop_at = 0.0 if space.randomized else stop_at_for(req, plant)
    ceiling: OracleResult | None = None
    threshold = None
    if stop_at > 0:
        # the oracle first: the ceiling the training curve is drawn against and stops near
        ceiling = oracle(
            here,
            warm_up(name, [values], plant.id),
            max_iter=ORACLE_ITERATIONS,
            cache=oracle_cache(ctx),
        )
        best = float(ceiling.total_reward[0])
        tags = tuple(e.tag for e in elements)
        report.progress(OracleProgress(best, tags, ceiling.cached), force=True)
        threshold = stop_at * best
    spec = TrainingSpec(
        env=env,
        run_dir=str(workdir / "run"),
        timesteps=t.timesteps,
        seed=t.seed,
        reward_threshold=threshold,
        wall_time_s=t.wall_time_s,
    )
    first = [True]  # each candidate's first point is always sent (the throttle is shared)

    def progress(point: CurvePoint) -> None:
        report.progress(point, force=first[0])
        first[0] = False

    trained = train(spec, progress=progress)
    if trained.curve:
        report.progress(trained.curve[-1], force=True)
    report.progress(StageProgress("extracting"), force=True)
    policy = load_run(trained.run_dir)
    procedure = synthesize_procedure(
        env,
        values,
        policy.act,
        oracle_result=ceiling,
        variant=variant,
        with_oracle=ceiling is not None,
        # the setting's default gives way to a variant that dominates it; a request's own not
        keep_dominated=req.variant is not None,
    )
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
    return procedure, trained, None, None if ceiling is not None else here


def _setting(name: str) -> Any:
    """The service setting ``name``; settings that do not validate fail the job naming the
    variable."""
    try:
        return getattr(get_settings(), name)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = "OPSYNTH_" + "_".join(str(p) for p in first["loc"]).upper()
        raise PipelineError(f"settings: {where}: {first['msg']}") from None


def variant_for(req: SynthesizeCreate) -> str:
    """The variant whose steps are the procedure's: the request's, else the setting
    ``OPSYNTH_DEFAULT_VARIANT``."""
    return req.variant if req.variant is not None else str(_setting("default_variant"))


def stop_at_for(req: SynthesizeCreate, plant: PlantDefinition) -> float:
    """The fraction of the oracle a fixed scenario's training stops at: the request's
    ``training.stop_at``, else the plant's default (:data:`STOP_AT`; 0: the oracle follows
    the answer)."""
    if req.training.stop_at is not None:
        return req.training.stop_at
    return STOP_AT.get(plant.id, 0.0)


def act_for(req: SynthesizeCreate) -> float:
    """The forecast loss above which a target inside its band is acted on: the request's
    ``act_threshold``, else the setting ``OPSYNTH_ACT_THRESHOLD``."""
    if req.act_threshold is not None:
        return req.act_threshold
    return float(_setting("act_threshold"))


def oracle_cache(ctx: JobContext) -> OracleCache | None:
    """The oracle's cache in the job's cache folder (shared by the jobs of one data folder), if
    it has one."""
    return OracleCache(ctx.cache_dir / "oracle") if ctx.cache_dir is not None else None


def element_for(m: Manipulation, plant: str = DEFAULT_PLANT) -> Element:
    """The agent's element on ``plant`` for a planned move: the range and rate limit the
    knowledge base gives, else the plant's signal table (settable range, rate limit per
    minute)."""
    lo, hi = (None, None) if m.range is None else (float(m.range[0]), float(m.range[1]))
    step = None if m.max_step is None else float(m.max_step)
    try:
        return Element.for_tag(m.element, lo, hi, step, plant)
    except AgentError as exc:
        raise PipelineError(
            f"the plan moves {m.element}, which the simulator cannot: {exc}"
        ) from exc


def explanation(
    the_plan: Plan,
    procedure: Procedure,
    seen: Observed,
    candidates: tuple[Candidate, ...] = (),
) -> ProcedureExplanation:
    """The planner's reasoning with, per procedure step, the simulated evidence."""
    target = procedure.objective.target
    proposed = procedure.trajectories["proposed"].signals.get(target, ())
    pid = procedure.trajectories["pid"].signals.get(target, ())

    def at(series: tuple[float | None, ...], t: int) -> float | None:
        return series[min(t, len(series) - 1)] if series else None

    steps = tuple(
        StepEvidence(
            s.t_min,
            s.element,
            s.value,
            at(proposed, s.t_min),
            at(proposed, s.t_min + 5),
            at(pid, s.t_min),
            at(pid, s.t_min + 5),
            s.action,
            s.mode,
        )
        for s in procedure.steps
    )
    return ProcedureExplanation(
        observations=seen,
        diagnosis=the_plan.diagnosis,
        discriminators=the_plan.discriminators,
        reasoning=the_plan.reasoning,
        manipulations=the_plan.manipulations,
        alternatives=the_plan.alternatives,
        evidence=Evidence(target, steps, procedure.kpis),
        candidates=candidates,
    )
