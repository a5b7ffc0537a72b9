"""The OpenAPI contract: operation ids, security schemes, error responses, the event stream."""

import pytest
from fastapi.testclient import TestClient

from opsynth.service.api.errors import ErrorBody, ValidationErrorBody
from opsynth.service.api.main import create_app
from opsynth.service.settings import Settings

OPERATIONS = {
    ("post", "/synthesize"): "synthesize",
    ("get", "/procedures"): "list_procedures",
    ("get", "/procedures/{procedure_id}"): "get_procedure",
    ("delete", "/procedures/{procedure_id}"): "cancel_procedure",
    ("get", "/procedures/{procedure_id}/events"): "procedure_events",
    ("get", "/procedures/{procedure_id}/explanation"): "get_explanation",
    ("post", "/procedures/{procedure_id}/why-not"): "why_not_element",
    ("get", "/scenarios"): "list_scenarios",
    ("get", "/knowledge-bases"): "list_knowledge_bases",
    ("post", "/knowledge-bases"): "upload_knowledge_base",
    ("get", "/knowledge-bases/{kb_id}"): "get_knowledge_base",
    ("delete", "/knowledge-bases/{kb_id}"): "delete_knowledge_base",
    ("get", "/knowledge-bases/{kb_id}/documents/{doc_id}"): "document_page",
    ("get", "/health"): "health",
    ("get", "/health/ready"): "readiness",
    ("get", "/health/live"): "liveness",
    ("get", "/metrics"): "metrics",
    ("get", "/signals"): "signals",
    ("get", "/plants"): "list_plants",
}

# The error statuses each operation documents (beyond its success).
ERRORS = {
    "synthesize": {401, 413, 422},
    "list_procedures": {422},
    "get_procedure": {404, 422},
    "cancel_procedure": {401, 404, 422},
    "procedure_events": {404, 422, 503},
    "get_explanation": {404, 409, 422},
    "why_not_element": {401, 404, 409, 413, 422, 503},
    "list_scenarios": {422},
    "list_knowledge_bases": set(),
    "upload_knowledge_base": {401, 409, 413, 422},
    "get_knowledge_base": {404, 422},
    "delete_knowledge_base": {401, 404, 409, 422},
    "document_page": {404, 422},
    "health": {503},
    "readiness": {503},
    "liveness": set(),
    "metrics": set(),
    "signals": {422},
    "list_plants": set(),
}


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("var")))
    return app.openapi()


def operations(spec):
    for path, methods in spec["paths"].items():
        for method, op in methods.items():
            yield method, path, op


def test_every_operation_has_a_readable_id(spec) -> None:
    found = {(m, p): op["operationId"] for m, p, op in operations(spec)}
    assert found == OPERATIONS


def test_the_token_is_an_http_bearer_scheme_or_the_x_api_token_header(spec) -> None:
    schemes = spec["components"]["securitySchemes"]
    assert schemes["bearer"] == {
        "type": "http",
        "scheme": "bearer",
        "description": schemes["bearer"]["description"],
    }
    assert (schemes["apiToken"]["type"], schemes["apiToken"]["in"]) == ("apiKey", "header")
    assert schemes["apiToken"]["name"] == "X-API-Token"
    for method, path, op in operations(spec):
        if method in ("post", "delete"):
            assert op["security"] == [{"bearer": []}, {"apiToken": []}], (method, path)
        else:
            assert "security" not in op, (method, path)


def test_error_responses_are_documented_with_the_error_model(spec) -> None:
    for _method, _path, op in operations(spec):
        codes = {int(c) for c in op["responses"] if int(c) >= 400}
        assert codes == ERRORS[op["operationId"]], op["operationId"]
        for code in codes:
            schema = op["responses"][str(code)]["content"]["application/json"]["schema"]
            # a 503 of the health checks is the health body with its problems
            health = op["operationId"] in ("health", "readiness")
            model = {422: "ValidationErrorBody", 503: "Health" if health else "ErrorBody"}
            model = model.get(code, "ErrorBody")
            assert schema == {"$ref": f"#/components/schemas/{model}"}, (op["operationId"], code)
    schemas = spec["components"]["schemas"]
    assert "HTTPValidationError" not in schemas  # FastAPI's own 422 model is replaced
    assert schemas["ErrorBody"]["required"] == ["detail"]
    problem = schemas["FieldProblem"]
    assert set(problem["required"]) == {"loc", "msg", "type"}
    assert {"file", "line", "code", "message"} <= set(problem["properties"])


def test_the_event_stream_is_described_as_server_sent_events(spec) -> None:
    op = spec["paths"]["/procedures/{procedure_id}/events"]["get"]
    assert list(op["responses"]["200"]["content"]) == ["text/event-stream"]
    content = op["responses"]["200"]["content"]["text/event-stream"]
    assert "event: status\ndata: {" in content["example"]
    assert content["example"].endswith('data: {"status": "done"}\n\n')
    # FastAPI's own SSE support describes one event
    assert {"data", "event", "id", "retry"} == set(content["itemSchema"]["properties"])
    for name in (
        "event: status | progress",
        "event: end",
        "Last-Event-ID",
        "OPSYNTH_EVENT_KEEPALIVE_S",
        "X-Accel-Buffering: no",
        "OPSYNTH_MAX_EVENT_STREAMS",
        "Retry-After",
    ):
        assert name in op["description"]


def test_real_error_bodies_match_the_documented_models(tmp_path) -> None:
    settings = Settings(data_dir=tmp_path, workers=1, api_token="s3cret")
    with TestClient(create_app(settings, pipeline="unused:pipeline")) as client:
        denied = client.post("/synthesize", json={"scenario": {"name": "mal03"}})
        assert denied.status_code == 401 and denied.headers["www-authenticate"] == "Bearer"
        ErrorBody.model_validate(denied.json())
        missing = client.get("/knowledge-bases/nope")
        assert missing.status_code == 404
        assert ErrorBody.model_validate(missing.json()).detail.startswith("unknown knowledge")
        bad = client.post(
            "/synthesize",
            json={"scenario": {"name": "mal03"}, "knowledge_base": "nope"},
            headers={"Authorization": "Bearer s3cret"},
        )
        assert bad.status_code == 422
        body = ValidationErrorBody.model_validate(bad.json())
        assert body.detail[0].loc == ["body", "knowledge_base"]
        too_many = client.post(
            "/knowledge-bases",
            json={"id": "many", "files": {"base.yaml": "x", **{f"{i}.md": "" for i in range(64)}}},
            headers={"X-API-Token": "s3cret"},
        )
        assert too_many.status_code == 413
        assert "at most 64 files" in ErrorBody.model_validate(too_many.json()).detail
