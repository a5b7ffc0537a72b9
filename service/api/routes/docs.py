"""GET /docs: the interactive API docs (Swagger UI) from this service's own files, no CDN.

FastAPI's built-in /docs loads Swagger UI from jsDelivr, which an air-gapped plant network cannot
reach, and starts it with an inline script. Here the page comes from FastAPI's
``get_swagger_ui_html`` pointed at the swagger-ui-dist files the service serves under /vendor/
(pinned in service/web/package-lock.json, packaged in the wheel), and the inline start-up script
is replaced by /static/swagger-init.js, so the page runs under a CSP that allows scripts from
'self' only.
"""

from __future__ import annotations

import html
import re

from fastapi import APIRouter, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse

router = APIRouter()

SWAGGER_JS = "/vendor/swagger-ui-bundle.js"
SWAGGER_CSS = "/vendor/swagger-ui.css"
SWAGGER_FAVICON = "/vendor/swagger-ui-favicon-32x32.png"
SWAGGER_INIT = "/static/swagger-init.js"
# Scripts and styles from this origin only; Swagger UI's CSS draws its icons as data: images.
DOCS_CONTENT_SECURITY_POLICY = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
DOCS_HEADERS = {
    "Content-Security-Policy": DOCS_CONTENT_SECURITY_POLICY,
    "Cache-Control": "no-cache",
    "X-Content-Type-Options": "nosniff",
}
# a <script> element without attributes: get_swagger_ui_html's inline start-up code
_INLINE_SCRIPT = re.compile(r"<script>.*?</script>", re.DOTALL)


def swagger_page(openapi_url: str, title: str) -> str:
    """The Swagger UI page for ``openapi_url``: packaged assets, no inline script."""
    page = get_swagger_ui_html(
        openapi_url=openapi_url,
        title=title,
        swagger_js_url=SWAGGER_JS,
        swagger_css_url=SWAGGER_CSS,
        swagger_favicon_url=SWAGGER_FAVICON,
    ).body
    text = bytes(page).decode("utf-8")
    init = f'<script src="{SWAGGER_INIT}" data-openapi-url="{html.escape(openapi_url)}"></script>'
    return _INLINE_SCRIPT.sub(lambda _match: init, text, count=1)


@router.get("/docs", include_in_schema=False)
def docs(request: Request) -> HTMLResponse:
    """Swagger UI for this service's OpenAPI document."""
    openapi_url = request.app.openapi_url or "/openapi.json"
    return HTMLResponse(
        swagger_page(openapi_url, f"{request.app.title} API docs"), headers=DOCS_HEADERS
    )
