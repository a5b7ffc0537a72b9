"""The REST API through the real app (job mechanics with a quick test pipeline)."""

import json
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from opsynth.service.api.main import create_app
from opsynth.service.jobs import PipelineError
from opsynth.service.settings import Settings
from opsynth.service.storage import Status

HERE = __file__  # spawned workers load the pipelines from this file


def quick_result():
    """A small but real result: the planner's plan for MAL03 and a hand-made procedure."""
    from opsynth.agent.procedure import (
        Kpis,
        Procedure,
        ProcedureStep,
        RewardSeries,
        Trajectory,
    )
    from opsynth.agent.spec import Element, Objective
    from opsynth.planner import make_request, plan
    from opsynth.service.pipeline import explanation, load_base
    from opsynth.service.results import Observed, SynthesisResult
    from opsynth.simulator.run import ScenarioValues

    qualified = {"FI101.PV": "up", "PC130.PV": "up"}
    the_plan = plan(make_request(load_base("vam-feed"), qualified, ["PC130.PV"]))
    seen = Observed(2.0, {"FI101.PV": 110.0, "PC130.PV": 0.80}, qualified)

    def run(label, reward):
        series = RewardSeries((reward,), reward)
        return Trajectory(label, (0.0, 1.0), {"PC130.PV": (0.784, 0.79)}, {}, series, False, None)

    def kpis(reward):
        return Kpis(reward, 0.006, 0.006, None, 0.88, "PC130.PV", "alarm_hi", False)

    rewards = {"proposed": 27.0, "pid": 0.9, "oracle": 28.0}
    procedure = Procedure(
        scenario=ScenarioValues("mal03", {"magnitude": 1.2, "ramp_min": 0.0, "start_min": 0.0}),
        objective=Objective(),
        steps=(ProcedureStep(0, "PC130.SV", 0.70, -0.084, "MPaG"),),
        trajectories={k: run(k, r) for k, r in rewards.items()},
        kpis={k: kpis(r) for k, r in rewards.items()},
        elements=(Element.for_tag("PC130.SV"),),
    )
    return SynthesisResult(the_plan, procedure, explanation(the_plan, procedure, seen), seen)


def quick(request, report, ctx):
    report.stage(Status.TRAINING)
    report.progress({"timesteps": 128, "episode_reward_mean": 12.5}, force=True)
    return quick_result()


def refuses(request, report, ctx):
    raise PipelineError("no manipulable element reaches PC130.PV while PCV101 is stuck")


def sleeps(request, report, ctx):
    report.stage(Status.TRAINING)
    time.sleep(60)
    return {}


def client_for(tmp_path, fn, token=None):
    settings = Settings(data_dir=tmp_path, workers=2, api_token=token)
    app = create_app(settings, pipeline=f"{HERE}:{fn}")
    return TestClient(app)


def wait_finished(client, pid, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        body = client.get(f"/procedures/{pid}").json()
        if body["status"] in ("done", "failed", "cancelled"):
            return body
        time.sleep(0.05)
    raise AssertionError(body)


BODY = {"scenario": {"name": "mal03", "params": {"magnitude": 1.2}}, "training": {"timesteps": 64}}


def test_synthesize_returns_202_with_location_and_finishes(tmp_path):
    with client_for(tmp_path, "quick") as client:
        r = client.post("/synthesize", json=BODY)
        assert r.status_code == 202
        pid = r.json()["id"]
        assert r.headers["location"] == f"/procedures/{pid}"
        body = wait_finished(client, pid)
        assert body["status"] == "done"
        assert body["procedure"]["steps"][0]["element"] == "PC130.SV"
        assert body["kpis"]["proposed"]["reward"] == 27.0
        assert body["request"]["scenario"]["params"] == {"magnitude": 1.2}
        listed = client.get("/procedures").json()
        assert [p["id"] for p in listed] == [pid]


def test_events_stream_status_changes_and_progress_then_ends(tmp_path):
    with client_for(tmp_path, "quick") as client:
        pid = client.post("/synthesize", json=BODY).json()["id"]
        wait_finished(client, pid)
        text = client.get(f"/procedures/{pid}/events", params={"poll_s": 0.05}).text
        events = [json.loads(line[6:]) for line in text.splitlines() if line.startswith("data: ")]
        statuses = [e["data"]["status"] for e in events if e.get("kind") == "status"]
        assert statuses == ["planning", "training", "done"]
        assert any(e.get("kind") == "progress" for e in events)
        assert text.rstrip().endswith('data: {"status": "done"}')


def test_unsatisfiable_request_is_a_failed_procedure_not_a_500(tmp_path):
    with client_for(tmp_path, "refuses") as client:
        pid = client.post("/synthesize", json=BODY).json()["id"]
        body = wait_finished(client, pid)
        assert body["status"] == "failed"
        assert "PCV101 is stuck" in body["error"]


def test_delete_cancels_a_running_procedure(tmp_path):
    with client_for(tmp_path, "sleeps") as client:
        pid = client.post("/synthesize", json=BODY).json()["id"]
        end = time.monotonic() + 30
        while client.get(f"/procedures/{pid}").json()["status"] != "training":
            assert time.monotonic() < end
            time.sleep(0.05)
        r = client.delete(f"/procedures/{pid}")
        assert r.status_code == 200 and r.json()["status"] == "cancelled"
        assert client.get("/health").json()["active_jobs"] == 0


@pytest.mark.parametrize(
    ("body", "field", "message"),
    [
        ({"scenario": {"name": "mal99"}}, ["body", "scenario"], "unknown scenario 'mal99'"),
        (
            {"scenario": {"name": "mal03", "params": {"magnitude": 2}}},
            ["body", "scenario"],
            "'magnitude' = 2 is outside its range",
        ),
        (
            {"scenario": {"name": "mal03"}, "training": {"timesteps": 1}},
            ["body", "training", "timesteps"],
            "greater than or equal to 64",
        ),
        (
            {"scenario": {"name": "mal03"}, "knowledge_base": "../etc"},
            ["body", "knowledge_base"],
            "id of a stored knowledge base",
        ),
        ({"scenario": {"name": "mal03"}, "colour": "red"}, ["body", "colour"], "Extra inputs"),
        ({}, ["body", "scenario"], "Field required"),
    ],
)
def test_bad_bodies_are_422_naming_the_field(tmp_path, body, field, message):
    with client_for(tmp_path, "quick") as client:
        r = client.post("/synthesize", json=body)
        assert r.status_code == 422
        detail = r.json()["detail"]
        assert any(d["loc"][: len(field)] == field and message in d["msg"] for d in detail), detail
        assert client.get("/procedures").json() == []


def test_unknown_ids_are_404(tmp_path):
    with client_for(tmp_path, "quick") as client:
        for method, path in [
            ("get", "/procedures/nope"),
            ("delete", "/procedures/nope"),
            ("get", "/procedures/nope/events"),
        ]:
            r = client.request(method.upper(), path)
            assert r.status_code == 404 and "no procedure with id 'nope'" in r.json()["detail"]


def test_token_guards_post_and_delete_only(tmp_path):
    with client_for(tmp_path, "quick", token="s3cret") as client:
        assert client.post("/synthesize", json=BODY).status_code == 401
        ok = client.post("/synthesize", json=BODY, headers={"Authorization": "Bearer s3cret"})
        assert ok.status_code == 202
        assert client.get(f"/procedures/{ok.json()['id']}").status_code == 200
        assert client.delete(f"/procedures/{ok.json()['id']}").status_code == 401
        r = client.delete(f"/procedures/{ok.json()['id']}", headers={"X-API-Token": "s3cret"})
        assert r.status_code == 200


def test_scenarios_health_and_openapi(tmp_path):
    with client_for(tmp_path, "quick") as client:
        names = [s["name"] for s in client.get("/scenarios").json()]
        assert "mal03" in names and len(names) >= 8
        h = client.get("/health").json()
        assert h["status"] == "ok" and h["database"] == "sqlite" and h["workers"] == 2
        spec = client.get("/openapi.json").json()
        assert "/synthesize" in spec["paths"]
        assert client.get("/docs").status_code == 200


def test_events_resume_after_the_last_event_id(tmp_path):
    with client_for(tmp_path, "quick") as client:
        pid = client.post("/synthesize", json=BODY).json()["id"]
        wait_finished(client, pid)
        url = f"/procedures/{pid}/events"
        full = client.get(url, params={"poll_s": 0.05}).text
        seqs = [int(line[4:]) for line in full.splitlines() if line.startswith("id: ")]
        resumed = client.get(url, params={"poll_s": 0.05}, headers={"Last-Event-ID": str(seqs[1])})
        later = [int(line[4:]) for line in resumed.text.splitlines() if line.startswith("id: ")]
        assert later == seqs[2:]


def test_token_guards_why_not_and_uploads_too(tmp_path):
    with client_for(tmp_path, "quick", token="s3cret") as client:
        assert (
            client.post("/procedures/nope/why-not", json={"element": "PC130.MV"}).status_code == 401
        )
        r = client.post(
            "/procedures/nope/why-not",
            json={"element": "PC130.MV"},
            headers={"X-API-Token": "s3cret"},
        )
        assert r.status_code == 404
        assert client.post("/knowledge-bases", json={"id": "x", "files": {}}).status_code == 401
        odd = client.delete("/procedures/nope", headers={"X-API-Token": b"caf\xe9"})
        assert odd.status_code == 401  # a non-ASCII token is refused, not a 500


def test_bad_last_event_ids_start_from_the_beginning(tmp_path):
    with client_for(tmp_path, "quick") as client:
        pid = client.post("/synthesize", json=BODY).json()["id"]
        wait_finished(client, pid)
        url = f"/procedures/{pid}/events"
        full = client.get(url, params={"poll_s": 0.05}).text
        for bad in (b"\xc2\xb2", b"99999999999999999999999", b"-3"):
            r = client.get(url, params={"poll_s": 0.05}, headers={"Last-Event-ID": bad})
            assert r.status_code == 200 and r.text == full


@pytest.mark.parametrize(
    ("objective", "loc", "message"),
    [
        ({"target": "NOPE.PV"}, ["body", "objective", "target"], "unknown measured tag"),
        ({"target": "PC130.SV"}, ["body", "objective", "target"], "unknown measured tag"),
        ({"normal": 7.0}, ["body", "objective"], "outside PC130.PV's span 0..1.5 MPaG"),
        ({"scale": 0}, ["body", "objective", "scale"], "greater than 0"),
    ],
)
def test_bad_objectives_are_422_at_submission(tmp_path, objective, loc, message):
    with client_for(tmp_path, "quick") as client:
        r = client.post("/synthesize", json={**BODY, "objective": objective})
        assert r.status_code == 422
        d = r.json()["detail"][0]
        assert d["loc"][: len(loc)] == loc and message in d["msg"]


def test_non_finite_numbers_are_422(tmp_path):
    with client_for(tmp_path, "quick") as client:
        raw = '{"scenario": {"name": "mal03"}, "objective": {"normal": NaN}}'
        r = client.post("/synthesize", content=raw, headers={"content-type": "application/json"})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"][:2] == ["body", "objective"]


VAM = Path(__file__).resolve().parents[2] / "knowledge" / "bases" / "vam-feed"


def vam_upload(base_id, **changes):
    text = (VAM / "base.yaml").read_text()
    for old, new in changes.items():
        text = text.replace(old, new, 1)
    files = {"base.yaml": text}
    for doc in (VAM / "docs").glob("*.md"):
        files[f"docs/{doc.name}"] = doc.read_text()
    return {"id": base_id, "files": files}


def test_knowledge_bases_upload_list_show_and_documents(tmp_path):
    with client_for(tmp_path, "quick", token="s3cret") as client:
        auth = {"Authorization": "Bearer s3cret"}
        ok = client.post("/knowledge-bases", json=vam_upload("vam-copy"), headers=auth)
        assert ok.status_code == 201 and ok.headers["location"] == "/knowledge-bases/vam-copy"
        assert ok.json() == {
            "id": "vam-copy",
            "title": client.get("/knowledge-bases/vam-feed").json()["title"],
            "version": "1.0.0",
            "origin": "uploaded",
            "rules": len(client.get("/knowledge-bases/vam-feed").json()["rules"]),
        }
        listed = [(k["id"], k["origin"]) for k in client.get("/knowledge-bases").json()]
        assert listed == [
            ("vam-feed", "bundled"),
            ("vam-plant", "bundled"),
            ("vam-copy", "uploaded"),
        ]
        page = client.get("/knowledge-bases/vam-copy/documents/manual")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert "<section id='" in page.text
        missing = client.get("/knowledge-bases/vam-copy/documents/nope")
        assert missing.status_code == 404
        assert missing.json() == {
            "detail": "knowledge base 'vam-copy' has no document 'nope'; known: manual, seed"
        }
        unknown = client.get("/knowledge-bases/nope/documents/manual")
        assert (
            unknown.status_code == 404
            and "known: vam-feed, vam-plant, vam-copy" in unknown.json()["detail"]
        )
        again = client.post("/knowledge-bases", json=vam_upload("vam-copy"), headers=auth)
        assert again.status_code == 409 and "exists already" in again.json()["detail"]


def test_lint_problems_are_422_naming_file_line_and_field(tmp_path):
    with client_for(tmp_path, "quick") as client:
        body = vam_upload("vam-broken", **{"{tag: FI101.PV": "{tag: FI999.PV"})
        r = client.post("/knowledge-bases", json=body)
        assert r.status_code == 422
        problem = next(p for p in r.json()["detail"] if "FI999.PV" in p["msg"])
        assert problem["loc"] == ["body", "files", "base.yaml"]
        assert (problem["type"], problem["code"]) == ("knowledge_base_lint", "not-in-simulator")
        assert (problem["file"], problem["line"]) == ("base.yaml", 93)
        assert problem["message"] == problem["msg"]


def test_size_limits_of_uploads_are_413(tmp_path):
    with client_for(tmp_path, "quick") as client:
        many = {"base.yaml": "x", **{f"d{i}.md": "y" for i in range(64)}}
        r = client.post("/knowledge-bases", json={"id": "many", "files": many})
        assert r.status_code == 413
        assert r.json() == {
            "detail": "files: at most 64 files per knowledge base (OPSYNTH_MAX_UPLOAD_FILES); "
            "65 given"
        }
        big = {"base.yaml": "x", "big.md": "y" * 2_000_001}
        r = client.post("/knowledge-bases", json={"id": "big", "files": big})
        assert r.status_code == 413 and r.json()["detail"].startswith("files['big.md']")


def test_a_refused_token_says_bearer_and_either_header_works(tmp_path):
    with client_for(tmp_path, "quick", token="s3cret") as client:
        r = client.post("/synthesize", json=BODY, headers={"Authorization": "Bearer wrong"})
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
        assert r.json() == {"detail": "this request needs the API token"}
        other_scheme = {"Authorization": "Basic eDp5", "X-API-Token": "s3cret"}
        assert client.post("/synthesize", json=BODY, headers=other_scheme).status_code == 202


def test_explanation_and_why_not_before_planning_are_409(tmp_path):
    with client_for(tmp_path, "sleeps") as client:
        pid = client.post("/synthesize", json=BODY).json()["id"]
        e = client.get(f"/procedures/{pid}/explanation")
        assert e.status_code == 409 and "ready when it is done" in e.json()["detail"]
        w = client.post(f"/procedures/{pid}/why-not", json={"element": "PC130.MV"})
        assert w.status_code == 409 and "has no observations yet" in w.json()["detail"]
        client.delete(f"/procedures/{pid}")
