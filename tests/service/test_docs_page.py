"""GET /docs: Swagger UI from this service's own files, under a CSP that allows no inline script."""

import re
from urllib.parse import urlsplit

import pytest
from fastapi.testclient import TestClient

from opsynth.service.api.main import create_app
from opsynth.service.api.routes import web
from opsynth.service.settings import Settings

EXTERNAL_URL = re.compile(r"https?://", re.IGNORECASE)
SCRIPT = re.compile(r"<script\b([^>]*)>(.*?)</script>", re.IGNORECASE | re.DOTALL)
ASSET = re.compile(r"""\b(?:src|href)=["']([^"']+)["']""", re.IGNORECASE)


@pytest.fixture
def client(tmp_path):
    with TestClient(create_app(Settings(data_dir=tmp_path, workers=1))) as c:
        yield c


def script_src(directives: str) -> list[str]:
    """The sources the CSP allows for scripts (script-src, else default-src)."""
    table = {}
    for part in directives.split(";"):
        words = part.split()
        if words:
            table[words[0]] = words[1:]
    return table.get("script-src", table.get("default-src", []))


def test_docs_page_loads_swagger_ui_from_this_service_only(client):
    r = client.get("/docs")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    page = r.text
    assert "<title>opsynth API docs</title>" in page
    assert not EXTERNAL_URL.search(page), "the docs page names an external URL"
    assets = ASSET.findall(page)
    assert set(assets) == {
        "/vendor/swagger-ui.css",
        "/vendor/swagger-ui-favicon-32x32.png",
        "/vendor/swagger-ui-bundle.js",
        "/static/swagger-init.js",
    }
    for asset in assets:
        assert not urlsplit(asset).netloc
        got = client.get(asset)
        assert got.status_code == 200, (asset, got.text[:200])
        assert got.content, asset
    bundle = client.get("/vendor/swagger-ui-bundle.js")
    assert bundle.headers["content-type"].startswith("text/javascript")
    assert client.get("/vendor/swagger-ui.css").headers["content-type"].startswith("text/css")
    assert client.get("/vendor/swagger-ui-favicon-32x32.png").content.startswith(b"\x89PNG")


def test_docs_page_has_no_inline_script_and_a_self_only_script_policy(client):
    r = client.get("/docs")
    allowed = script_src(r.headers["content-security-policy"])
    assert allowed == ["'self'"]
    scripts = SCRIPT.findall(r.text)
    assert len(scripts) == 2
    for attributes, body in scripts:
        assert "src=" in attributes and not body.strip(), "inline script: blocked by the CSP"
    init = client.get("/static/swagger-init.js")
    assert not EXTERNAL_URL.search(init.text)
    assert "SwaggerUIBundle(" in init.text
    assert 'data-openapi-url="/openapi.json"' in r.text


def test_the_openapi_document_is_served_and_the_cdn_pages_are_gone(client):
    assert client.get("/openapi.json").json()["info"]["title"] == "opsynth"
    assert client.get("/redoc").status_code == 404
    assert client.get("/docs/oauth2-redirect").status_code == 404


def test_every_vendor_file_is_served_and_unknown_names_are_refused(client):
    for name in web.VENDOR:
        assert client.get(f"/vendor/{name}").status_code == 200, name
    r = client.get("/vendor/swagger-ui-bundle.js.map")
    assert r.status_code == 404
    assert "swagger-ui-bundle.js" in r.json()["detail"]


def test_the_vendor_table_prefers_the_packaged_folder(tmp_path, monkeypatch):
    packaged = tmp_path / "vendor"
    packaged.mkdir()
    monkeypatch.setattr(web, "PACKAGED_VENDOR", packaged)
    table = web._vendor_table()
    assert table["chart.umd.min.js"] == packaged / "chart.umd.min.js"
    monkeypatch.setattr(web, "PACKAGED_VENDOR", tmp_path / "absent")
    table = web._vendor_table()
    assert table["chart.umd.min.js"] == web.NODE_MODULES / "chart.js/dist/chart.umd.min.js"
    assert table["swagger-ui.css"] == web.NODE_MODULES / "swagger-ui-dist/swagger-ui.css"
