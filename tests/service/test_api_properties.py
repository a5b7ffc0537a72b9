"""A property-based run of the whole API (a Hypothesis state machine over the in-process app):
requests drawn from the app's own OpenAPI schema, valid and not, against procedures that it
creates and cancels. Every response must be one the operation documents, never a 5xx, of the
documented media type, its JSON body valid against the documented schema.

No job runs: the app's job backend has no workers (submissions stay queued), so the run is a
few hundred in-process requests, derandomized (the same run every time)."""

import json
import string
from urllib.parse import quote

import jsonschema
import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    Bundle,
    RuleBasedStateMachine,
    initialize,
    invariant,
    rule,
    run_state_machine_as_test,
)

from opsynth.service.api import main
from opsynth.service.settings import Settings

RUN = settings(
    max_examples=3,
    stateful_step_count=12,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    # no shrinking: a failure is reported as found (shrinking a run of requests costs minutes)
    phases=[Phase.explicit, Phase.generate],
)


class NoWorkers:
    """A job backend that runs nothing (capacity 0: the dispatcher never claims a job)."""

    capacity = 0

    def submit(self, spec):
        raise AssertionError("no job should be submitted")

    def cancel(self, procedure_id):
        return False

    def poll(self):
        return []

    def active(self):
        return []

    def shutdown(self):
        pass


# -- values drawn from a JSON Schema (the subset FastAPI's schemas use) ----------------------


# values at the edges that broke the service before (issue 13): integers past SQL's and JSON's
# ranges, a lone surrogate, a long name, a path outside, a deep nesting
def _nested(depth: int) -> list:
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


EDGE_VALUES = [2**63, -(2**63) - 1, 2**31, 10**30, 1e308, -1, 0, "", "\ud800", "x" * 300]
EDGE_VALUES += ["../etc", _nested(600)]
EDGES = st.sampled_from(EDGE_VALUES)
JSON_SCALARS = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False)
    | st.text(max_size=8)
    | EDGES
)
ANY_JSON = st.recursive(
    JSON_SCALARS,
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)


def from_schema(schema: dict, components: dict, depth: int = 0) -> st.SearchStrategy:
    """Values valid against ``schema`` (mostly: a string's pattern and format are ignored),
    its ``examples`` among them."""
    if "$ref" in schema:
        schema = components[schema["$ref"].rsplit("/", 1)[1]]
    strategies = []
    if "examples" in schema:
        strategies.append(st.sampled_from(schema["examples"]))
    if "default" in schema:
        strategies.append(st.just(schema["default"]))
    if "enum" in schema:
        strategies.append(st.sampled_from(schema["enum"]))
    elif "const" in schema:
        strategies.append(st.just(schema["const"]))
    elif "anyOf" in schema or "oneOf" in schema:
        options = schema.get("anyOf") or schema["oneOf"]
        strategies += [from_schema(s, components, depth) for s in options]
    else:
        strategies.append(_typed(schema, components, depth))
    return st.one_of(strategies)


def _typed(schema: dict, components: dict, depth: int) -> st.SearchStrategy:
    kind = schema.get("type")
    if kind == "string":
        return st.text(
            min_size=schema.get("minLength", 0), max_size=min(schema.get("maxLength", 12), 12)
        )
    if kind == "integer":
        return st.integers(schema.get("minimum"), schema.get("maximum"))
    if kind == "number":
        low, high = schema.get("minimum"), schema.get("maximum")
        if "exclusiveMinimum" in schema:
            low = schema["exclusiveMinimum"] + 1e-6
        if "exclusiveMaximum" in schema:
            high = schema["exclusiveMaximum"] - 1e-6
        return st.floats(low, high, allow_nan=False, allow_infinity=False)
    if kind == "boolean":
        return st.booleans()
    if kind == "null":
        return st.none()
    if kind == "array":
        items = (
            from_schema(schema.get("items", {}), components, depth + 1) if depth < 4 else ANY_JSON
        )
        return st.lists(items, max_size=min(schema.get("maxItems", 3), 3))
    if kind == "object" or "properties" in schema:
        if depth >= 4:
            return st.just({})
        props = schema.get("properties", {})
        required = set(schema.get("required", ()))
        body = st.fixed_dictionaries(
            {k: from_schema(v, components, depth + 1) for k, v in props.items() if k in required},
            optional={
                k: from_schema(v, components, depth + 1)
                for k, v in props.items()
                if k not in required
            },
        )
        extra = schema.get("additionalProperties")
        if isinstance(extra, dict) and not props:
            return st.dictionaries(
                st.text(max_size=8), from_schema(extra, components, depth + 1), max_size=3
            )
        return body
    return ANY_JSON


def sendable_in_a_url(value) -> bool:
    """Whether a client can put ``value`` in a query string (a scalar; no lone surrogate)."""
    return not isinstance(value, list | dict) and "\ud800" not in str(value)


# a path parameter as a client can send it: not empty, not `.`/`..` (which a client resolves),
# no `/` (Starlette routes the decoded path: `%2F` is another path, not another id)
PATH_TEXT = st.text(min_size=1, max_size=70).filter(lambda s: s not in (".", "..") and "/" not in s)
HEADER_TEXT = st.text(string.printable.strip(), max_size=24)


class Api:
    """The app, its schema and one validator per documented JSON response."""

    def __init__(self, client: TestClient) -> None:
        self.client = client
        self.spec = client.get("/openapi.json").json()
        self.components = self.spec["components"]["schemas"]
        self.operations = sorted(
            (method, path) for path, methods in self.spec["paths"].items() for method in methods
        )
        self.called: set[tuple[str, str]] = set()
        self._validators: dict[tuple[str, str, str], jsonschema.protocols.Validator] = {}

    def operation(self, method: str, path: str) -> dict:
        return self.spec["paths"][path][method]

    def call(self, method: str, path: str, params: dict, body=None, headers=None):
        """The request, and every check on its response; the response."""
        url = path.format(**{k: quote(str(v), safe="") for k, v in params.get("path", {}).items()})
        kwargs = {
            "params": params.get("query") or None,
            "headers": headers,
            "follow_redirects": False,
        }
        if body is not None:
            kwargs["content"] = json.dumps(body)
            kwargs["headers"] = {**(headers or {}), "Content-Type": "application/json"}
        r = self.client.request(method.upper(), url, **kwargs)
        self.called.add((method, path))
        where = f"{method.upper()} {url} -> {r.status_code}: {r.text[:300]}"
        assert r.status_code < 500, where
        documented = self.operation(method, path)["responses"]
        assert str(r.status_code) in documented, f"undocumented status: {where}"
        content = documented[str(r.status_code)].get("content")
        if not content:
            assert not r.content, where
            return r
        media = r.headers["content-type"].split(";")[0].strip()
        types = {m.split(";")[0].strip(): v for m, v in content.items()}
        assert media in types, f"media type {media!r} not documented: {where}"
        schema = types[media].get("schema")
        if media == "application/json" and schema is not None:
            self._validator(method, path, str(r.status_code), schema).validate(r.json())
        return r

    def _validator(self, method, path, code, schema):
        key = (method, path, code)
        if key not in self._validators:
            root = {**schema, "components": self.spec["components"]}
            self._validators[key] = jsonschema.Draft202012Validator(root)
        return self._validators[key]


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setattr(main, "make_backend", lambda *args, **kwargs: NoWorkers())
    app = main.create_app(Settings(data_dir=tmp_path_factory.mktemp("var")), pipeline="none:none")
    try:
        with TestClient(app) as client:
            yield Api(client)
    finally:
        mp.undo()


def test_every_response_is_documented_and_matches_its_schema(api) -> None:
    class ApiMachine(RuleBasedStateMachine):
        """Procedures are submitted (and stay queued), cancelled, read; every operation is
        called with drawn parameters and bodies, valid ones and not."""

        queued = Bundle("queued")
        finished = Bundle("finished")

        def __init__(self) -> None:
            super().__init__()
            self.cancelled: set[str] = set()

        def draw_request(self, data, method, path, ids):
            op = api.operation(method, path)
            params: dict[str, dict] = {"path": {}, "query": {}}
            headers = {}
            for p in op.get("parameters", []):
                if p["in"] == "path":
                    value = data.draw(st.sampled_from(ids) | PATH_TEXT if ids else PATH_TEXT)
                elif p["in"] == "header":
                    value = data.draw(st.none() | HEADER_TEXT)
                else:
                    schema = p["schema"]
                    value = data.draw(
                        (st.none() | from_schema(schema, api.components) | JSON_SCALARS).filter(
                            sendable_in_a_url
                        )
                    )
                if value is None:
                    continue
                if p["in"] == "header":
                    headers[p["name"]] = value
                else:
                    params[p["in"]][p["name"]] = value
            body = None
            content = op.get("requestBody", {}).get("content", {})
            if "application/json" in content:
                schema = content["application/json"]["schema"]
                body = data.draw(from_schema(schema, api.components) | ANY_JSON)
            return params, body, headers or None

        @initialize(data=st.data())
        def every_operation_once(self, data) -> None:
            for method, path in api.operations:
                self.any_operation(data, method, path, [])

        @rule(target=queued, scenario=st.sampled_from(["mal03", "pcv101_stuck", "lcv130_stuck"]))
        def submit(self, scenario):
            body = {"scenario": {"name": scenario}, "training": {"timesteps": 64}}
            r = api.call("post", "/synthesize", {}, body)
            assert r.status_code == 202, r.text
            assert r.json()["status"] == "queued"
            pid = r.json()["id"]
            got = api.call("get", "/procedures/{procedure_id}", {"path": {"procedure_id": pid}})
            assert (got.json()["attempts"], got.json()["lease"]) == (0, None)  # not claimed
            return pid

        @rule(target=finished, pid=queued)
        def cancel(self, pid):
            r = api.call("delete", "/procedures/{procedure_id}", {"path": {"procedure_id": pid}})
            assert r.status_code == 200 and r.json()["status"] == "cancelled"
            self.cancelled.add(pid)
            return pid

        @rule(pid=finished)
        def follow_a_finished_run(self, pid):
            path = "/procedures/{procedure_id}/events"
            r = api.call("get", path, {"path": {"procedure_id": pid}, "query": {"poll_s": 0.05}})
            assert r.status_code == 200
            assert r.text.endswith('event: end\ndata: {"status": "cancelled"}\n\n'), r.text

        @rule(
            data=st.data(),
            operation=st.sampled_from(
                sorted((m, p) for p, ms in api.spec["paths"].items() for m in ms)
            ),
        )
        def any_call(self, data, operation):
            method, path = operation
            self.any_operation(data, method, path, sorted(self.cancelled))

        def any_operation(self, data, method, path, ids):
            params, body, headers = self.draw_request(data, method, path, ids)
            if path == "/procedures/{procedure_id}/events":
                params["query"]["poll_s"] = 0.05
                pid = params["path"]["procedure_id"]
                known = api.client.get(f"/procedures/{quote(pid, safe='')}").status_code == 200
                if known and pid not in self.cancelled:
                    return  # a queued procedure's stream lasts until it ends: never, here
            r = api.call(method, path, params, body, headers)
            if method == "delete" and path == "/procedures/{procedure_id}" and r.status_code == 200:
                self.cancelled.add(params["path"]["procedure_id"])

        @invariant()
        def cancelled_ones_stay_cancelled(self) -> None:
            for pid in sorted(self.cancelled)[:3]:
                r = api.call("get", "/procedures/{procedure_id}", {"path": {"procedure_id": pid}})
                assert r.json()["status"] == "cancelled"

    run_state_machine_as_test(ApiMachine, settings=RUN)
    assert api.called == set(api.operations)  # every operation was exercised


def _leaves(value, path=()):
    """The paths of the scalar leaves of a JSON value."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _leaves(v, (*path, i))
    else:
        yield path


def _replaced(value, path, new):
    if not path:
        return new
    copy = dict(value) if isinstance(value, dict) else list(value)
    copy[path[0]] = _replaced(value[path[0]], path[1:], new)
    return copy


def test_every_parameter_and_body_field_at_its_edges_is_answered_as_documented(api) -> None:
    """The edges, one at a time: every parameter, and every field of each request body's
    documented example, set to each of EDGE_VALUES (what a client can send of them)."""
    scalars = [v for v in EDGE_VALUES if not isinstance(v, list)]
    sent = 0
    for method, path in api.operations:
        op = api.operation(method, path)
        for p in op.get("parameters", []):
            for value in scalars:
                text = str(value)
                if "\ud800" in text or (p["in"] == "header" and not text.isascii()):
                    continue  # not encodable in a URL or a header
                if p["in"] == "path" and (not text or text in (".", "..") or "/" in text):
                    continue  # not a path a client can send
                params: dict[str, dict] = {"path": {}, "query": {}}
                for other in op.get("parameters", []):
                    if other["in"] == "path":
                        params["path"][other["name"]] = "nope"
                headers = None
                if p["in"] == "header":
                    headers = {p["name"]: text}
                else:
                    params[p["in"]][p["name"]] = value
                if path.endswith("/events"):
                    params["query"].setdefault("poll_s", 0.05)
                api.call(method, path, params, None, headers)
                sent += 1
        content = op.get("requestBody", {}).get("content", {})
        if "application/json" not in content:
            continue
        ref = content["application/json"]["schema"]["$ref"].rsplit("/", 1)[1]
        for example in api.components[ref].get("examples", []):
            params = {"path": {p["name"]: "nope" for p in op.get("parameters", [])}}
            for leaf in _leaves(example):
                for value in EDGE_VALUES:
                    api.call(method, path, params, _replaced(example, leaf, value))
                    sent += 1
    assert sent > 100
