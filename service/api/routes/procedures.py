"""POST /synthesize and the /procedures resource."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Any

from fastapi import APIRouter, Query, Response, status
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from service.api.deps import DispatcherDep, StoreDep, TokenDep
from service.api.schemas import Accepted, ProcedurePublic, ProcedureSummary, SynthesizeCreate
from service.storage import Status

router = APIRouter(tags=["procedures"])


@router.post(
    "/synthesize",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=Accepted,
    dependencies=[TokenDep],
    summary="Ask for a procedure; the job runs in a worker process",
)
def synthesize(
    body: SynthesizeCreate, store: StoreDep, dispatcher: DispatcherDep, response: Response
) -> Accepted:
    row = store.create(body.model_dump(mode="json"))
    dispatcher.wake()
    response.headers["Location"] = f"/procedures/{row['id']}"
    return Accepted(id=row["id"], status=row["status"])


@router.get("/procedures", response_model=list[ProcedureSummary])
def list_procedures(
    store: StoreDep,
    limit: int = Query(50, ge=1, le=500),
    offset: int = Query(0, ge=0),
) -> list[ProcedureSummary]:
    return [
        ProcedureSummary(
            id=r["id"],
            status=r["status"],
            scenario=r["request"].get("scenario"),
            error=r["error"],
            created_at=r["created_at"],
        )
        for r in store.recent(limit=limit, offset=offset)
    ]


@router.get("/procedures/{procedure_id}", response_model=ProcedurePublic)
def get_procedure(procedure_id: str, store: StoreDep) -> ProcedurePublic:
    return ProcedurePublic.from_row(store.get(procedure_id))


@router.delete(
    "/procedures/{procedure_id}",
    response_model=ProcedurePublic,
    dependencies=[TokenDep],
    summary="Cancel a queued or running procedure (a finished one is left as it is)",
)
def cancel_procedure(
    procedure_id: str, store: StoreDep, dispatcher: DispatcherDep
) -> ProcedurePublic:
    store.get(procedure_id)  # 404 for an unknown id
    dispatcher.cancel(procedure_id)
    return ProcedurePublic.from_row(store.get(procedure_id))


def _sse(event: dict[str, Any]) -> str:
    return f"id: {event['seq']}\nevent: {event['kind']}\ndata: {json.dumps(event)}\n\n"


@router.get(
    "/procedures/{procedure_id}/events",
    summary="Progress as server-sent events (status changes and training progress)",
    response_class=StreamingResponse,
)
async def procedure_events(
    procedure_id: str, store: StoreDep, poll_s: float = Query(0.5, ge=0.05, le=10.0)
) -> StreamingResponse:
    await run_in_threadpool(store.get, procedure_id)  # 404 before the stream starts

    async def stream() -> AsyncIterator[str]:
        seq = 0
        while True:
            events = await run_in_threadpool(store.events, procedure_id, seq)
            for e in events:
                seq = e["seq"]
                yield _sse(e)
            row = await run_in_threadpool(store.get, procedure_id)
            if Status(row["status"]).finished and not events:
                yield f"event: end\ndata: {json.dumps({'status': row['status']})}\n\n"
                return
            await asyncio.sleep(poll_s)

    return StreamingResponse(stream(), media_type="text/event-stream")
