"""Every input bounded (issue #13): the attacks, each answered within its limit, never a 500.

The app is driven without its lifespan (no dispatcher, no worker processes): the routes get a
real store and repository and a dispatcher stub, so each attack costs milliseconds.
"""

import json
import os
import time
import tracemalloc
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from opsynth.knowledge import Direction, load_knowledge_base
from opsynth.knowledge.loader import (
    MAX_PLANNER_TIMEOUT_S,
    MAX_YAML_DEPTH,
    lint_knowledge_base,
    parse_yaml,
)
from opsynth.planner.solving import GroundProgram
from opsynth.service.api.errors import EXCERPT_CHARS, MAX_MESSAGE_CHARS, MAX_PROBLEMS
from opsynth.service.api.main import create_app, knowledge_repository
from opsynth.service.knowledge_bases import (
    BrokenKnowledgeBaseError,
    KnowledgeBaseRepository,
    UploadLimits,
)
from opsynth.service.results import Observed, Partial
from opsynth.service.serialization import dump
from opsynth.service.settings import Settings
from opsynth.service.storage import Status, Store

BODY = {"scenario": {"name": "mal03", "params": {"magnitude": 1.2}}, "training": {"timesteps": 64}}


class NoDispatcher:
    """What the routes use of the dispatcher, doing nothing (no job ever runs here)."""

    class backend:  # noqa: N801 - mirrors Dispatcher.backend
        @staticmethod
        def active() -> list[str]:
            return []

    def wake(self) -> None:
        pass

    def cancel(self, procedure_id: str) -> None:
        pass


def bare_client(tmp_path: Path, **settings: object) -> TestClient:
    """The real app and routes, a real store and repository, no lifespan and no workers."""
    config = Settings(data_dir=tmp_path, **settings)
    app = create_app(config)
    tmp_path.mkdir(parents=True, exist_ok=True)
    app.state.settings = config
    app.state.store = Store(config.resolved_database_url)
    app.state.knowledge_bases = knowledge_repository(config)
    app.state.dispatcher = NoDispatcher()
    return TestClient(app, raise_server_exceptions=False)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    """One app for the attacks that change nothing stored (its base cache warms once)."""
    return bare_client(tmp_path_factory.mktemp("limits"))


def post_raw(client: TestClient, path: str, raw: str | bytes):
    return client.post(path, content=raw, headers={"content-type": "application/json"})


def assert_bounded(r, status: int, problems: int = 1) -> None:
    """The status, and a body no longer than ``problems`` bounded problems, whatever the
    input was."""
    assert r.status_code == status, r.text[:500]
    assert len(r.content) < problems * (MAX_MESSAGE_CHARS + 3 * EXCERPT_CHARS + 200)
    json.loads(r.content)  # valid JSON (UTF-8: no lone surrogate got through)


# -- request bodies -----------------------------------------------------------------------


def test_a_body_over_the_limit_is_413_naming_the_setting(tmp_path):
    client = bare_client(tmp_path, max_body_bytes=10_000)
    r = post_raw(client, "/synthesize", json.dumps({**BODY, "pad": "x" * 20_000}))
    assert_bounded(r, 413)
    assert r.json() == {
        "detail": "the request body is larger than 10000 bytes (OPSYNTH_MAX_BODY_BYTES)"
    }


def test_the_default_body_limit_refuses_a_large_body_unread(client):
    r = post_raw(client, "/synthesize", b" " * 1_000_001)
    assert_bounded(r, 413)
    assert "1000000 bytes (OPSYNTH_MAX_BODY_BYTES)" in r.json()["detail"]


def test_a_chunked_body_is_counted_as_it_arrives(tmp_path):
    client = bare_client(tmp_path, max_body_bytes=10_000)

    def chunks():
        for _ in range(100):
            yield b"[" * 1000

    r = client.post("/synthesize", content=chunks(), headers={"content-type": "application/json"})
    assert_bounded(r, 413)


def test_uploads_have_their_own_body_limit(tmp_path):
    client = bare_client(tmp_path, max_body_bytes=10_000, max_upload_body_bytes=20_000)
    small_upload = {"id": "tiny", "files": {"base.yaml": "x" * 12_000}}
    assert client.post("/knowledge-bases", json=small_upload).status_code == 422  # linted
    r = client.post("/knowledge-bases", json={"id": "big", "files": {"base.yaml": "x" * 30_000}})
    assert_bounded(r, 413)
    assert "OPSYNTH_MAX_UPLOAD_BODY_BYTES" in r.json()["detail"]


def test_deep_json_is_422_before_validation(client):
    for depth in (40, 500, 100_000):
        r = post_raw(client, "/synthesize", "[" * depth + "]" * depth)
        assert_bounded(r, 422)
        assert r.json()["detail"] == [
            {
                "loc": ["body"],
                "msg": "JSON nested deeper than 32 levels (OPSYNTH_MAX_JSON_DEPTH)",
                "type": "json_too_deep",
            }
        ]
    nested = {"scenario": {"name": "mal03", "params": {"magnitude": 1.2}}}
    for _ in range(25):
        nested = {"a": nested}
    assert post_raw(client, "/synthesize", json.dumps(nested)).json()["detail"][0]["type"] != (
        "json_too_deep"
    )


def test_json_the_parser_refuses_is_a_422_and_null_is_just_invalid(client):
    digits = '{"scenario": {"name": "mal03"}, "training": {"seed": ' + "1" * 5000 + "}}"
    r = post_raw(client, "/synthesize", digits)
    assert_bounded(r, 422)
    assert r.json()["detail"][0]["type"] == "json_invalid"
    r = post_raw(client, "/synthesize", "null")
    assert_bounded(r, 422)
    assert r.json()["detail"][0]["type"] != "json_too_deep"


def test_a_lone_surrogate_is_escaped_in_the_422(client):
    r = post_raw(client, "/synthesize", '{"scenario": {"name": "\\ud800"}, "x": "\\udfff"}')
    assert_bounded(r, 422)
    assert "\\ud800" in r.text or "\\\\ud800" in r.text


def test_a_large_invalid_body_is_echoed_as_an_excerpt(client):
    r = client.post("/synthesize", json={"scenario": {"name": "y" * 900_000}})
    assert_bounded(r, 422)
    problem = r.json()["detail"][0]
    assert problem["loc"][:2] == ["body", "scenario"]
    assert len(problem["input"]) <= EXCERPT_CHARS + 3 and len(problem["msg"]) <= 503
    r = post_raw(client, "/synthesize", "{" + "x" * 900_000)  # not JSON at all
    assert_bounded(r, 422)


def test_many_problems_are_listed_up_to_the_limit(client):
    body = {**BODY, "observations": [{"tag": "FI101.PV", "reading": "x"}] * 150}
    r = client.post("/synthesize", json=body)
    assert_bounded(r, 422, problems=MAX_PROBLEMS + 1)
    detail = r.json()["detail"]
    assert len(detail) == MAX_PROBLEMS + 1 and detail[-1]["type"] == "too_many_errors"


def test_an_upload_with_many_lint_problems_lists_the_first_ones(client):
    many = "".join(f"k: {i}\n" for i in range(120))  # 119 duplicate keys
    r = client.post("/knowledge-bases", json={"id": "dups", "files": {"base.yaml": many}})
    assert_bounded(r, 422, problems=MAX_PROBLEMS + 1)
    detail = r.json()["detail"]
    assert len(detail) == MAX_PROBLEMS + 1 and detail[0]["code"] == "duplicate-key"
    assert detail[-1]["type"] == "too_many_errors" and "more problems" in detail[-1]["msg"]


# -- request fields, checked at submission -------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "loc", "message"),
    [
        ({"force_element": "NOPE"}, ["body", "force_element"], "not a manipulable element"),
        ({"force_element": "x" * 101}, ["body", "force_element"], "at most 100 characters"),
        (
            {"observations": [{"tag": "XX1.PV", "reading": "up"}]},
            ["body", "observations", 0],
            "unknown",
        ),
        ({"equipment": {"NOPE": "locked"}}, ["body", "equipment", "NOPE"], "unknown element"),
        ({"knowledge_base": "k" * 300}, ["body", "knowledge_base"], "at most 63 characters"),
        ({"knowledge_base": "nope"}, ["body", "knowledge_base"], "unknown knowledge base"),
        (
            {"training": {"ranges": {"magnitude": [1.2, 0.9]}}},
            ["body", "training", "ranges"],
            "must be [low, high]",
        ),
    ],
)
def test_request_fields_are_checked_at_submission(client, extra, loc, message):
    queued = len(client.get("/procedures").json())
    r = client.post("/synthesize", json={**BODY, **extra})
    assert_bounded(r, 422)
    problem = r.json()["detail"][0]
    assert problem["loc"][: len(loc)] == loc and message in problem["msg"], problem
    assert len(client.get("/procedures").json()) == queued  # nothing was queued


def test_a_valid_forced_element_is_accepted(client):
    r = client.post("/synthesize", json={**BODY, "force_element": "PC130.SV"})
    assert r.status_code == 202


@pytest.mark.parametrize(
    "query", ["offset=9223372036854775808", "offset=2147483648", "offset=-1", "limit=501"]
)
def test_query_parameters_stay_in_sql_ranges(client, query):
    assert_bounded(client.get(f"/procedures?{query}"), 422)


def test_long_ids_are_refused_without_touching_the_filesystem(client, vam_files):
    long_id = "a" * 300
    assert_bounded(client.get(f"/knowledge-bases/{long_id}"), 404)
    assert_bounded(client.get(f"/knowledge-bases/{long_id}/documents/{'d' * 5000}"), 404)
    assert_bounded(client.get(f"/procedures/{'p' * 300}"), 422)
    r = client.post("/knowledge-bases", json={"id": long_id, "files": vam_files()})
    assert_bounded(r, 422)
    assert r.json()["detail"][0]["loc"] == ["body", "id"]
    r = client.post("/knowledge-bases", json={"id": "ok", "files": {"é" * 200 + ".md": "x"}})
    assert_bounded(r, 422)  # a file name over 255 bytes


# -- uploads --------------------------------------------------------------------------------


def test_upload_bytes_per_file_and_per_base_are_bounded(tmp_path):
    client = bare_client(tmp_path, max_upload_file_bytes=5_000, max_upload_base_bytes=9_000)
    r = client.post("/knowledge-bases", json={"id": "a", "files": {"base.yaml": "é" * 2_600}})
    assert_bounded(r, 413)  # 2 600 characters, 5 200 bytes
    assert r.json()["detail"] == (
        "files['base.yaml']: at most 5000 bytes per file (OPSYNTH_MAX_UPLOAD_FILE_BYTES)"
    )
    files = {"base.yaml": "x" * 4_000, "a.md": "y" * 4_000, "b.md": "z" * 4_000}
    r = client.post("/knowledge-bases", json={"id": "a", "files": files})
    assert_bounded(r, 413)
    assert "OPSYNTH_MAX_UPLOAD_BASE_BYTES" in r.json()["detail"]


def test_uploaded_bases_are_bounded_in_number_and_can_be_deleted(tmp_path, vam_files):
    client = bare_client(tmp_path, max_uploaded_bases=1, api_token="s3cret")
    auth = {"Authorization": "Bearer s3cret"}
    first = {"id": "one", "files": vam_files()}
    assert client.post("/knowledge-bases", json=first, headers=auth).status_code == 201
    r = client.post("/knowledge-bases", json={"id": "two", "files": vam_files()}, headers=auth)
    assert_bounded(r, 413)
    assert "OPSYNTH_MAX_UPLOADED_BASES=1" in r.json()["detail"]
    assert client.delete("/knowledge-bases/one").status_code == 401
    assert client.delete("/knowledge-bases/one", headers=auth).status_code == 204
    assert client.get("/knowledge-bases/one").status_code == 404
    assert client.delete("/knowledge-bases/one", headers=auth).status_code == 404
    assert_bounded(client.delete("/knowledge-bases/vam-feed", headers=auth), 409)
    assert [k["id"] for k in client.get("/knowledge-bases").json()] == ["vam-feed", "vam-plant"]
    assert sorted(p.name for p in (tmp_path / "knowledge-bases").iterdir()) == []


def test_the_repository_defaults_are_the_settings_defaults():
    limits, fields = UploadLimits(), Settings.model_fields
    assert (limits.files, limits.file_bytes, limits.base_bytes, limits.bases) == tuple(
        fields[name].default
        for name in (
            "max_upload_files",
            "max_upload_file_bytes",
            "max_upload_base_bytes",
            "max_uploaded_bases",
        )
    )


def test_stale_staging_folders_are_removed_at_start_up(tmp_path):
    root = tmp_path / "kbs"
    stale, fresh, base = root / ".crashed-x1", root / ".running-x2", root / "kept"
    for folder in (stale, fresh, base):
        (folder / "docs").mkdir(parents=True)
    old = time.time() - 3600
    os.utime(stale, (old, old))
    repository = KnowledgeBaseRepository(root)
    assert repository.remove_stale_staging() == (".crashed-x1",)
    assert sorted(p.name for p in root.iterdir()) == [".running-x2", "kept"]


def test_listing_does_not_reload_unchanged_or_broken_bases(tmp_path, monkeypatch, vam_files):
    root = tmp_path / "kbs"
    repository = KnowledgeBaseRepository(root, UploadLimits())
    write_base(root, vam_files(), "copy")
    (root / "broken").mkdir()
    (root / "broken" / "base.yaml").write_text("format_version: 1\n")
    calls = []
    import opsynth.service.knowledge_bases as module

    real = module.load_source
    monkeypatch.setattr(module, "load_source", lambda p: calls.append(p) or real(p))
    first = [i.id for i in repository.list()]
    second = [i.id for i in repository.list()]
    assert first == second == ["vam-feed", "vam-plant", "copy"]
    assert len(calls) == 4  # each base once, the broken one too
    with pytest.raises(BrokenKnowledgeBaseError):
        repository.load("broken")
    assert len(calls) == 4


# -- knowledge-base files ------------------------------------------------------------------

ALIAS_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 9)}]\n" for i in range(8)
)  # 9**9 (387 million) strings from 400 bytes


def test_the_yaml_alias_bomb_is_refused_with_little_memory(client):
    assert len(ALIAS_BOMB) < 450
    tracemalloc.start()
    try:
        r = client.post("/knowledge-bases", json={"id": "bomb", "files": {"base.yaml": ALIAS_BOMB}})
        _now, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert_bounded(r, 422)
    problem = r.json()["detail"][0]
    assert (problem["code"], problem["file"], problem["line"]) == ("yaml-alias", "base.yaml", 1)
    assert peak < 100e6, f"{peak / 1e6:.1f} MB"


@pytest.mark.parametrize(
    ("text", "code"),
    [
        ("a: &x 1\nb: *x\n", "yaml-alias"),
        ("base: &b {x: 1}\nother:\n  <<: *b\n", "yaml-alias"),
        ("a: " + "[" * (MAX_YAML_DEPTH + 1) + "]" * (MAX_YAML_DEPTH + 1) + "\n", "yaml-too-deep"),
    ],
)
def test_yaml_past_its_bounds_is_an_issue_not_an_expansion(text, code):
    data, _lines, issues = parse_yaml(text, "base.yaml")
    assert data is None and [i.code for i in issues] == [code]


def write_base(tmp_path: Path, files: dict[str, str], name: str = "base") -> Path:
    folder = tmp_path / name
    for name, text in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)
    return folder


def test_the_bundled_base_is_within_every_bound():
    assert lint_knowledge_base("vam-feed") == ()
    assert load_knowledge_base("vam-feed").planner.timeout_s <= MAX_PLANNER_TIMEOUT_S


@pytest.mark.parametrize(
    ("old", "new", "code", "message"),
    [
        ("timeout_s: 10", "timeout_s: 1.0e+9", "out-of-range", "planner.timeout_s 1e+09 s"),
        ("timeout_s: 10", "timeout_s: .inf", "not-finite", "planner.timeout_s: inf"),
        ("max_step: 0.1", "max_step: .inf", "not-finite", "max_step: inf"),
        ("normal: 0.784, band: 0.005", "normal: .nan, band: 0.005", "not-finite", "normal: nan"),
        ("normal: 0.784, band: 0.005", "normal: 7, band: 0.005", "out-of-range", "outside"),
        ("cost: 1", "cost: 99999999999", "out-of-range", "integers lie within"),
        ("cost: 1", "cost: 1000001", "out-of-range", "cost at most 1000000"),
    ],
)
def test_knowledge_numbers_are_finite_and_in_range(tmp_path, old, new, code, message, vam_files):
    issues = lint_knowledge_base(write_base(tmp_path, vam_files(**{old: new})))
    assert [i.code for i in issues] == [code], issues
    assert message in issues[0].message and issues[0].line is not None


# -- planning (issue #13 item 2) ----------------------------------------------------------------


def observed_procedure(client: TestClient) -> str:
    """A failed procedure with its observations stored: what a why-not plans from."""
    store = client.app.state.store
    row = store.create(BODY)
    up = {"FI101.PV": Direction.UP, "PC130.PV": Direction.UP}
    seen = Observed(2.0, {"FI101.PV": 1.1, "PC130.PV": 0.8}, up)
    store.update(row.id, Status.FAILED, result=dump(Partial(seen)), error="stopped here")
    return row.id


def test_why_not_plans_in_a_child_process_not_in_the_server(client, monkeypatch):
    def in_the_server(*args: object, **kwargs: object) -> None:
        raise AssertionError("the server process grounded a knowledge base")

    # the child imports the planner afresh (fork server): only this process is patched
    monkeypatch.setattr(GroundProgram, "__init__", in_the_server)
    r = client.post(
        f"/procedures/{observed_procedure(client)}/why-not", json={"element": "PC130.MV"}
    )
    assert r.status_code == 200, r.text
    assert r.json()["feasible"] is True and r.json()["forced_plan"]["manipulations"]


def test_why_not_past_the_planner_deadline_is_a_413_naming_it(tmp_path):
    client = bare_client(tmp_path, planner_deadline_s=1e-9)
    r = client.post(
        f"/procedures/{observed_procedure(client)}/why-not", json={"element": "PC130.MV"}
    )
    assert_bounded(r, 413)
    assert r.json()["detail"].startswith(
        "planning stopped at the time limit of 1e-09 s (OPSYNTH_PLANNER_DEADLINE_S=1e-09)"
    )
