"""The operator web client: the page, its static files, Chart.js from npm, document pages."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse, HTMLResponse

from service.api.deps import SettingsDep
from service.jobs import PipelineError
from service.pipeline import load_base
from simulator.signals import FEED_SECTION_SIGNALS

WEB = Path(__file__).resolve().parents[2] / "web"
STATIC = WEB / "static"
# Installed by `npm ci --prefix service/web` (the Makefile does it): nothing from a CDN.
VENDOR = {"chart.umd.min.js": WEB / "node_modules" / "chart.js" / "dist" / "chart.umd.min.js"}

router = APIRouter()


@router.get("/", include_in_schema=False)
def index() -> FileResponse:
    return FileResponse(STATIC / "index.html", media_type="text/html")


@router.get("/static/{name}", include_in_schema=False)
def static_file(name: str) -> FileResponse:
    path = STATIC / name
    if "/" in name or not path.is_file():
        raise HTTPException(404, f"no static file {name!r}")
    return FileResponse(path)


@router.get("/vendor/{name}", include_in_schema=False)
def vendor_file(name: str) -> FileResponse:
    path = VENDOR.get(name)
    if path is None:
        raise HTTPException(404, f"no vendor file {name!r}")
    if not path.is_file():
        raise HTTPException(
            404, f"{name} is not installed: run `make serve` (it runs npm ci in service/web)"
        )
    return FileResponse(path, media_type="text/javascript")


@router.get("/signals", tags=["scenarios"], summary="The simulator's signal table")
def signals() -> list[dict[str, Any]]:
    return [
        {
            "tag": s.tag,
            "description": s.description,
            "unit": s.unit,
            "kind": s.kind.value,
            "lo": s.lo,
            "hi": s.hi,
            "normal": s.normal,
            "alarm_lo": s.alarm_lo,
            "alarm_hi": s.alarm_hi,
            "trip_lo": s.trip_lo,
            "trip_hi": s.trip_hi,
            "set_lo": s.set_lo,
            "set_hi": s.set_hi,
        }
        for s in FEED_SECTION_SIGNALS
    ]


@router.get(
    "/knowledge-bases/{kb_id}/documents/{doc_id}",
    response_class=HTMLResponse,
    tags=["knowledge bases"],
    summary="A reference document as a page, each section at its anchor",
)
def document_page(kb_id: str, doc_id: str, settings: SettingsDep) -> HTMLResponse:
    try:
        kb = load_base(kb_id, settings.knowledge_dir)
    except PipelineError as exc:
        raise HTTPException(404, str(exc)) from exc
    doc = next((d for d in kb.documents if d.id == doc_id), None)
    if doc is None:
        known = ", ".join(d.id for d in kb.documents)
        raise HTTPException(
            404, f"knowledge base {kb_id!r} has no document {doc_id!r}; known: {known}"
        )
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{html.escape(doc.title)}</title>",
        "<link rel='stylesheet' href='/static/app.css'></head><body><main class='panel'>",
        f"<h1>{html.escape(doc.title)}</h1>",
    ]
    for s in doc.sections.values():
        level = min(max(s.level, 2), 4)
        parts.append(
            f"<section id='{html.escape(s.anchor)}'><h{level}>{html.escape(s.title)}</h{level}>"
            f"<div style='white-space: pre-wrap'>{html.escape(s.text.strip())}</div></section>"
        )
    parts.append("</main></body></html>")
    return HTMLResponse("".join(parts))
