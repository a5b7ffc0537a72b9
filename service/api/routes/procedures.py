"""POST /synthesize and the /procedures resource."""

from __future__ import annotations

import math
import re
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Depends, Header, Path, Query, Response, status
from fastapi.sse import EventSourceResponse, ServerSentEvent
from starlette.concurrency import run_in_threadpool

from opsynth.knowledge import KnowledgeBase, ManipulableKind
from opsynth.planner import (
    InvalidRequestError,
    PlannerProcess,
    PlanningError,
    PlanningLimitError,
    make_request,
)
from opsynth.service.api.deps import (
    DispatcherDep,
    EventStreamsDep,
    KnowledgeBasesDep,
    PlannerSlotsDep,
    SettingsDep,
    StoreDep,
    TokenDep,
)
from opsynth.service.api.errors import error_responses
from opsynth.service.errors import (
    ConflictError,
    InvalidInputError,
    NotFoundError,
    NotReadyError,
)
from opsynth.service.knowledge_bases import quoted
from opsynth.service.models import (
    Accepted,
    ExplanationPublic,
    ProcedurePublic,
    ProcedureSummary,
    RequestPlantError,
    SynthesizeCreate,
    WhyNotCreate,
    WhyNotPublic,
    WhyNotTraining,
    check_pairing,
    check_request,
    request_plant,
    stored_result,
)
from opsynth.service.results import Partial, SynthesisResult
from opsynth.service.storage import EventRecord, Status, comparisons_state
from opsynth.simulator.plants import PlantError, get_plant, scenario_target

router = APIRouter(tags=["procedures"])

ProcedureId = Annotated[str, Path(max_length=64, description="the id POST /synthesize gave")]


@router.post(
    "/synthesize",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=Accepted,
    dependencies=[TokenDep],
    summary="Ask for a procedure; the job runs in a worker process",
    responses=error_responses(401, 413, 422),
)
def synthesize(
    body: SynthesizeCreate,
    store: StoreDep,
    dispatcher: DispatcherDep,
    knowledge_bases: KnowledgeBasesDep,
    response: Response,
) -> Accepted:
    try:
        kb = knowledge_bases.load(body.knowledge_base)
    except NotFoundError as exc:  # unknown, or a stored base that no longer loads
        raise InvalidInputError(("body", "knowledge_base"), str(exc)) from exc
    check_against_base(body, kb)
    # the plant: the body's, else the base's paired simulator, else the feed section; the
    # body is checked against it (the model alone cannot know an uploaded base's pairing)
    paired = kb.paired_simulator
    try:
        plant = get_plant(request_plant(body.plant, paired))
    except PlantError as exc:
        field = "plant" if body.plant else "knowledge_base"
        raise InvalidInputError(("body", field), str(exc)) from exc
    try:
        check_pairing(body.plant, body.knowledge_base, paired)
        check_request(body, plant)
    except RequestPlantError as exc:
        raise InvalidInputError(("body", *exc.loc), exc.message) from exc
    row = store.create(body.model_dump(mode="json"))
    dispatcher.wake()
    response.headers["Location"] = f"/procedures/{row.id}"
    return Accepted(id=row.id, status=row.status)


def check_against_base(body: SynthesizeCreate, kb: KnowledgeBase) -> None:
    """What a request names in its knowledge base, checked at submission (a 422 naming the
    field, not a job that fails later): the operator's observations (tags the base can
    observe), the equipment (its elements) and ``force_element`` (a manipulable element)."""
    observed = [(o.tag, o.reading) for o in body.observations]
    try:
        make_request(kb, observed, [], equipment=body.equipment, auto_goals=False)
    except InvalidRequestError as exc:
        raise InvalidInputError(_loc_of(body, exc), str(exc)) from exc
    if body.force_element is not None:
        manipulable = sorted(m.id for m in kb.manipulables if m.kind is not ManipulableKind.MODE)
        if body.force_element not in manipulable:
            raise InvalidInputError(
                ("body", "force_element"),
                f"{quoted(body.force_element)} is not a manipulable element of knowledge base "
                f"{kb.name!r} (known: {', '.join(manipulable)})",
            )


def _loc_of(body: SynthesizeCreate, exc: InvalidRequestError) -> tuple[str | int, ...]:
    """The request field an :class:`InvalidRequestError` of the planner names."""
    if exc.field == "equipment":
        return ("body", "equipment", exc.item)
    if exc.field == "observations":
        tag = exc.item.partition("=")[0]
        index = next((i for i, o in enumerate(body.observations) if o.tag == tag), None)
        return ("body", "observations") if index is None else ("body", "observations", index)
    return ("body", exc.field)


MAX_OFFSET = 2**31 - 1  # an OFFSET every SQL database takes


@router.get("/procedures", response_model=list[ProcedureSummary], responses=error_responses(422))
def list_procedures(
    store: StoreDep,
    limit: int = Query(50, ge=1, le=500),
    offset: int = Query(0, ge=0, le=MAX_OFFSET),
) -> list[ProcedureSummary]:
    return [
        ProcedureSummary(
            id=r.id,
            status=r.status,
            scenario=r.request.get("scenario"),
            error=r.error,
            created_at=r.created_at,
            reused=r.reused,
        )
        for r in store.recent(limit=limit, offset=offset)
    ]


@router.get(
    "/procedures/{procedure_id}",
    response_model=ProcedurePublic,
    responses=error_responses(404, 422),
)
def get_procedure(procedure_id: ProcedureId, store: StoreDep) -> ProcedurePublic:
    return ProcedurePublic.from_row(store.get(procedure_id))


@router.delete(
    "/procedures/{procedure_id}",
    response_model=ProcedurePublic,
    dependencies=[TokenDep],
    summary="Cancel a queued or running procedure (a finished one is left as it is)",
    responses=error_responses(401, 404, 422),
)
def cancel_procedure(
    procedure_id: ProcedureId, store: StoreDep, dispatcher: DispatcherDep
) -> ProcedurePublic:
    store.get(procedure_id)  # 404 for an unknown id
    dispatcher.cancel(procedure_id)
    return ProcedurePublic.from_row(store.get(procedure_id))


async def event_stream_slot(
    procedure_id: ProcedureId, store: StoreDep, streams: EventStreamsDep
) -> AsyncIterator[None]:
    """Before the stream starts: a 503 when OPSYNTH_MAX_EVENT_STREAMS are open (or the server
    is stopping), a 404 for an unknown procedure; then the slot is held until the response
    has ended (the client went away, the procedure finished, or the server stops)."""
    with streams.slot():
        await run_in_threadpool(store.get, procedure_id)
        yield


def _event(event: EventRecord) -> ServerSentEvent:
    return ServerSentEvent(raw_data=event.model_dump_json(), event=event.kind, id=str(event.seq))


# What GET /procedures/{id}/events sends, for its OpenAPI description.
EVENTS_DESCRIPTION = """\
A `text/event-stream` (server-sent events). Each stored event of the procedure comes as

```
event: status | progress | comparisons
data: {"seq": <seq>, "kind": <the event>, "data": {...}, "at": "<ISO 8601 time>"}
id: <seq>
```

- `status`: `data.status` is the new status (`queued`, `planning`, `training`, `done`,
  `failed`, `cancelled`), with `data.error` when it failed.
- `progress`: what the pipeline reports while it runs, e.g. `{"oracle_reward", "elements"}`,
  a training point (`timesteps`, `episode_reward_mean`, ...) or `{"stage": "extracting"}`.
- `comparisons`: after `done`, when the answer came first (`comparisons: "pending"`: a
  stored policy's, a procedure to change nothing, one whose training did not stop near the
  oracle): the oracle comparison was added to the result (or its worker ended first),
  `{"comparisons": "done" | "unavailable", "oracle_reward"}`; GET the procedure for its KPIs.

When the procedure has finished and every event has been sent, one last
`event: end` with `data: {"status": "<final status>"}` closes the stream. A client that
reconnects with `Last-Event-ID: <seq>` gets only the events after that one.

A quiet stream sends a keep-alive comment (`: ping`) every `OPSYNTH_EVENT_KEEPALIVE_S`
(default 15 s); responses carry `Cache-Control: no-cache` and `X-Accel-Buffering: no` (no
proxy buffering). When the server stops, open streams end without `end` (after a comment
`: server stopping`): an EventSource reconnects by itself, with `Last-Event-ID`. At most
`OPSYNTH_MAX_EVENT_STREAMS` (default 64) streams are open at once; one more is a 503 with
`Retry-After`.
"""

SSE_EXAMPLE = (
    'event: status\ndata: {"seq": 1, "kind": "status", "data": {"status": "planning"}, '
    '"at": "2026-12-16T14:00:00+00:00"}\nid: 1\n\n'
    ": ping\n\n"
    'event: end\ndata: {"status": "done"}\n\n'
)


@router.get(
    "/procedures/{procedure_id}/events",
    summary="Progress as server-sent events (status changes and training progress)",
    description=EVENTS_DESCRIPTION,
    response_class=EventSourceResponse,
    dependencies=[Depends(event_stream_slot, scope="request")],
    responses={
        200: {
            "description": "the procedure's events, then `end`",
            "content": {
                # FastAPI adds the itemSchema of one event (data, event, id, retry)
                "text/event-stream": {"example": SSE_EXAMPLE}
            },
        },
        **error_responses(404, 422, 503, non_json_route=True),
    },
)
async def procedure_events(
    procedure_id: ProcedureId,
    store: StoreDep,
    streams: EventStreamsDep,
    poll_s: float = Query(0.5, ge=0.05, le=10.0),
    last_event_id: Annotated[str | None, Header()] = None,
) -> AsyncIterator[ServerSentEvent]:
    valid = last_event_id is not None and re.fullmatch(r"[0-9]{1,18}", last_event_id)
    seq = int(last_event_id) if valid and last_event_id else 0
    # a reconnecting EventSource resumes after the last event it saw; a ping after
    # keepalive_s without an event, counted in polls. The stream reads the store when the
    # app's poller wakes it (a new event of this procedure), and once per keep-alive interval
    quiet_polls = max(1, math.ceil(streams.keepalive_s / poll_s))
    quiet = 0
    with streams.follow(procedure_id, poll_s, store) as follower:
        while True:
            events = await run_in_threadpool(store.events, procedure_id, seq)
            for e in events:
                seq = e.seq
                yield _event(e)
            row = await run_in_threadpool(store.get, procedure_id)
            # a done row's pending comparisons come as one more event (docs/service.md)
            if row.status.finished and comparisons_state(row) != "pending":
                if not events:
                    yield ServerSentEvent(data={"status": row.status.value}, event="end")
                    return
                continue  # the end comes after a read with nothing more, at once
            quiet = 0 if events else quiet + 1
            if quiet >= quiet_polls:
                quiet = 0
                yield ServerSentEvent(comment="ping")
            woken = await follower.wait(poll_s * (quiet_polls - quiet))
            if streams.closing:
                yield ServerSentEvent(comment="server stopping")
                return
            if not woken:  # quiet until the keep-alive: the next read pings if still quiet
                quiet = quiet_polls - 1


@router.get(
    "/procedures/{procedure_id}/explanation",
    response_model=ExplanationPublic,
    summary="Diagnosis, selection and ordering, rule chains with citations, alternatives, "
    "and the simulated evidence per step",
    responses=error_responses(404, 409, 422),
)
def get_explanation(procedure_id: ProcedureId, store: StoreDep) -> ExplanationPublic:
    row = store.get(procedure_id)
    result = stored_result(row)
    st = row.status
    if isinstance(result, SynthesisResult):
        return ExplanationPublic(id=procedure_id, status=st, **vars(result.explanation))
    if st in (Status.FAILED, Status.CANCELLED):
        partial = result if isinstance(result, Partial) else Partial()
        return ExplanationPublic(
            id=procedure_id,
            status=st,
            error=row.error,
            observations=partial.observations,
            planning=partial.planning,
        )
    raise NotReadyError(
        f"procedure {procedure_id} is {st.value}; its explanation is ready when it is done"
    )


@router.post(
    "/procedures/{procedure_id}/why-not",
    response_model=WhyNotPublic,
    dependencies=[TokenDep],
    summary="The contrastive answer for one element: the plan re-solved with it forced",
    description=(
        "Planned in a child process under one deadline (the base's `planner.timeout_s`, "
        "capped by OPSYNTH_PLANNER_DEADLINE_S) and a memory limit "
        "(OPSYNTH_PLANNER_MEMORY_MB); past either, a 413 names it. At most "
        "OPSYNTH_MAX_PLANNER_PROCESSES plan at once; one more is a 503 with Retry-After."
    ),
    responses=error_responses(401, 404, 409, 413, 422, 503),
)
def why_not_element(
    procedure_id: ProcedureId,
    body: WhyNotCreate,
    store: StoreDep,
    dispatcher: DispatcherDep,
    knowledge_bases: KnowledgeBasesDep,
    settings: SettingsDep,
    planner_slots: PlannerSlotsDep,
) -> WhyNotPublic:
    row = store.get(procedure_id)
    result = stored_result(row)
    seen = result.observations if result is not None else None
    if seen is None:
        raise NotReadyError(
            f"procedure {procedure_id} has no observations yet "
            f"({row.status.value}); ask again when it has been planned"
        )
    request = row.request
    kb_id = request.get("knowledge_base", "vam-feed")
    try:
        kb = knowledge_bases.load(kb_id)
    except NotFoundError as exc:  # the procedure's base was removed or no longer loads
        raise ConflictError(str(exc)) from exc
    goals = [g.tag for g in result.plan.goals] if isinstance(result, SynthesisResult) else []
    if not goals:  # the request's target, else the scenario's (the plant's reward tag)
        target = (request.get("objective") or {}).get("target")
        if not target:
            try:
                plant = get_plant(request_plant(request.get("plant"), kb.paired_simulator))
            except PlantError as exc:
                raise ConflictError(str(exc)) from exc
            target = scenario_target(plant, (request.get("scenario") or {}).get("name"))
        goals = [target]
    # the server never grounds a base itself: the planner runs in a child, killed at the limits
    planner = PlannerProcess(settings.planner_deadline_s, settings.planner_memory_mb)
    try:
        with planner_slots.slot():  # a 503 past OPSYNTH_MAX_PLANNER_PROCESSES
            asked = make_request(kb, seen.qualified, goals, forecast=seen.forecast_goals())
            answer = planner.why_not(asked, body.element)
    except InvalidRequestError as exc:
        raise InvalidInputError(("body", "element"), str(exc)) from exc
    except PlanningLimitError:
        raise  # a 413 naming the limit (api/errors.py)
    except PlanningError as exc:
        raise ConflictError(str(exc)) from exc
    training = None
    if body.train:
        if not answer.feasible:
            training = WhyNotTraining(started=False, reason="no plan uses this element")
        else:
            forced = store.create({**request, "force_element": body.element})
            dispatcher.wake()
            training = WhyNotTraining(
                started=True, procedure_id=forced.id, location=f"/procedures/{forced.id}"
            )
    return WhyNotPublic(id=procedure_id, **vars(answer), training=training)
