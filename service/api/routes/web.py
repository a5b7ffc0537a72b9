"""The operator web client: the page, its static files, Chart.js from npm, document pages.

Everything the page loads comes from this service (no CDN); the Content-Security-Policy below
makes the browser refuse anything else, so a missing local asset shows up at once instead of
being fetched from the internet.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse, HTMLResponse

from opsynth.service.api.deps import KnowledgeBasesDep
from opsynth.service.api.errors import error_responses

WEB = Path(__file__).resolve().parents[2] / "web"
STATIC = WEB / "static"
# A built wheel carries the vendor files in web/vendor/ (setup.py copies them there); a source
# checkout or editable install serves them from node_modules (`npm ci --prefix service/web`,
# the Makefile does it). package.json's opsynth.vendor names them: served name -> npm path.
PACKAGED_VENDOR = WEB / "vendor"
NODE_MODULES = WEB / "node_modules"
VENDOR_TYPES = {
    ".js": "text/javascript",
    ".css": "text/css",
    ".map": "application/json",
    ".png": "image/png",
    ".md": "text/plain; charset=utf-8",
    ".txt": "text/plain; charset=utf-8",
}


def _vendor_table() -> dict[str, Path]:
    """Served name -> file on disk for every third-party file the service serves."""
    table: dict[str, str] = json.loads((WEB / "package.json").read_text(encoding="utf-8"))[
        "opsynth"
    ]["vendor"]
    if PACKAGED_VENDOR.is_dir():
        return {name: PACKAGED_VENDOR / name for name in table}
    return {name: NODE_MODULES / rel for name, rel in table.items()}


VENDOR = _vendor_table()
STATIC_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css"}

# Only this origin: scripts, styles, fetch and server-sent events; data: for the empty favicon,
# blob: for the CSV/JSON downloads.
CONTENT_SECURITY_POLICY = (
    "default-src 'self'; img-src 'self' data: blob:; object-src 'none'; base-uri 'none'; "
    "form-action 'self'; frame-ancestors 'none'"
)
# Revalidate on every load (ETag / Last-Modified): an upgraded service never runs an old client.
PAGE_HEADERS = {
    "Content-Security-Policy": CONTENT_SECURITY_POLICY,
    "Cache-Control": "no-cache",
    "X-Content-Type-Options": "nosniff",
}

router = APIRouter()


@router.get("/", include_in_schema=False)
def index() -> FileResponse:
    return FileResponse(STATIC / "index.html", media_type="text/html", headers=PAGE_HEADERS)


@router.get("/static/{name}", include_in_schema=False)
def static_file(name: str) -> FileResponse:
    path = STATIC / name
    if "/" in name or "\\" in name or name.startswith(".") or not path.is_file():
        raise HTTPException(404, f"no static file {name!r}")
    media_type = STATIC_TYPES.get(path.suffix, "application/octet-stream")
    return FileResponse(path, media_type=media_type, headers=PAGE_HEADERS)


@router.get("/vendor/{name}", include_in_schema=False)
def vendor_file(name: str) -> FileResponse:
    path = VENDOR.get(name)
    if path is None:
        raise HTTPException(404, f"no vendor file {name!r}; served: {', '.join(VENDOR)}")
    if not path.is_file():
        raise HTTPException(
            404,
            f"{name} is not installed: run `npm ci --prefix service/web` "
            "(`make serve` and `make test` do it)",
        )
    # LICENSE/NOTICE files have no suffix
    media_type = VENDOR_TYPES.get(path.suffix, "text/plain; charset=utf-8")
    return FileResponse(path, media_type=media_type, headers=PAGE_HEADERS)


@router.get(
    "/knowledge-bases/{kb_id}/documents/{doc_id}",
    response_class=HTMLResponse,
    tags=["knowledge bases"],
    summary="A reference document as a page, each section at its anchor",
    responses=error_responses(404, 422, non_json_route=True),
)
def document_page(kb_id: str, doc_id: str, knowledge_bases: KnowledgeBasesDep) -> HTMLResponse:
    _kb, doc = knowledge_bases.document(kb_id, doc_id)
    title = html.escape(doc.title)
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>{title}</title><link rel='icon' href='data:,'>",
        "<link rel='stylesheet' href='/static/app.css'></head><body>",
        f"<header class='top'><h1>{title}</h1>",
        f"<p class='tagline'>Reference document {html.escape(doc.id)} of knowledge base ",
        f"{html.escape(kb_id)} · <a href='/' class='back'>back to opsynth</a></p></header>",
        "<main class='panel document'>",
    ]
    for s in doc.sections.values():
        level = min(max(s.level, 2), 4)
        parts.append(
            f"<section id='{html.escape(s.anchor)}'><h{level}>{html.escape(s.title)}</h{level}>"
            f"<div class='section-text'>{html.escape(s.text.strip())}</div></section>"
        )
    parts.append("</main></body></html>")
    return HTMLResponse("".join(parts), headers=PAGE_HEADERS)
