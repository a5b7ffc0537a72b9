"""The real pipeline behind the real app, in worker processes (tiny PPO budgets): planning,
explanations, why-not and knowledge-base uploads. The trainings of candidates and policy
families are tests/service/test_pipeline_training.py, so that a parallel run (xdist) runs the
two modules side by side."""

import json
from pathlib import Path

import pytest

VAM = Path(__file__).resolve().parents[2] / "knowledge" / "bases" / "vam-feed"


@pytest.fixture(scope="module")
def client(pipeline_client):
    return pipeline_client


@pytest.fixture(scope="module")
def mal03(client, submit, finished):
    pid = submit(client, "mal03", {"magnitude": 1.2})
    return pid, finished(client, pid)


def test_mal03_gives_a_procedure_on_pc130_sv_better_than_pid(mal03):
    _, body = mal03
    assert body["status"] == "done", body["error"]
    steps = body["procedure"]["steps"]
    assert steps and {s["element"] for s in steps} == {"PC130.SV"}
    assert steps[0]["t_min"] == 0 and steps[0]["value"] < 0.784  # lower the SV against the rise
    k = body["kpis"]
    assert k["proposed"]["reward"] > k["pid"]["reward"] + 5
    # the full variant by default (the merge of small changes with the most reward, complete)
    # unless a variant dominates it: as few actions or fewer and more reward
    proc = body["procedure"]
    frac = proc["tolerance"]["PC130.SV"] / (0.86 - 0.50)
    assert any(abs(frac - f) < 1e-9 for f in (0.05, 0.02, 0.01, 0.005))
    variants = {v["name"]: v for v in proc["variants"]}
    full, shown = variants["full"], variants[proc["default_variant"]]
    better = [v for v in variants.values() if v["kpis"]["reward"] > full["kpis"]["reward"] + 1e-9]
    assert (shown is full) == (not better)
    assert shown["kpis"]["reward"] == max(v["kpis"]["reward"] for v in [full, *better])
    assert shown["steps"] == steps and shown["kpis"] == k["proposed"] and shown["default"]
    assert all(v["actions"] <= full["actions"] for v in variants.values())
    # ending with the set value back to normal, at the minute the end state is safe
    assert steps[-1]["action"] == "end" and steps[-1]["value"] == 0.784
    end = [s for s in steps if s["action"] == "end"]
    assert end[0]["t_min"] == proc["end_min"] and "settled" in steps[-1]["note"]
    assert all(s["action"] == "move" and s["t_min"] < proc["end_min"] for s in steps[: -len(end)])
    for run in ("proposed", "pid", "oracle"):
        assert {"reward", "iae", "peak_deviation", "settle_min", "limit_margin"} <= set(k[run])


def test_mal03_explanation_cites_the_rules_and_rejects_alternatives(client, mal03):
    pid, _ = mal03
    e = client.get(f"/procedures/{pid}/explanation").json()
    assert e["diagnosis"][0]["malfunctions"] == ["mal03"]
    move = next(m for m in e["manipulations"] if m["element"] == "PC130.SV")
    assert move["direction"] == "down"
    assert move["because"] and all(r["citations"] for r in move["because"])
    cited = {c["document"] for r in move["because"] for c in r["citations"]}
    assert "manual" in cited
    rejected = {a["element"]: a["rejected_because"] for a in e["alternatives"]}
    assert "LC130.SV" in rejected and rejected["LC130.SV"][0]["text"]
    assert e["evidence"]["steps"][0]["element"] == "PC130.SV"
    assert e["observations"]["qualified"]["FI101.PV"] == "up"


def test_why_not_answers_in_plant_terms(client, mal03):
    pid, _ = mal03
    no = client.post(f"/procedures/{pid}/why-not", json={"element": "LC130.SV"}).json()
    assert no["feasible"] is False and no["reasons"]
    alt = client.post(f"/procedures/{pid}/why-not", json={"element": "PC130.MV"}).json()
    assert alt["feasible"] is True and alt["forced_plan"]["manipulations"]
    bad = client.post(f"/procedures/{pid}/why-not", json={"element": "XX9.SV"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "element"]


def test_why_not_with_training_runs_the_forced_plan(client, mal03, finished):
    pid, _ = mal03
    r = client.post(f"/procedures/{pid}/why-not", json={"element": "PC130.MV", "train": True})
    forced = r.json()["training"]["procedure_id"]
    body = finished(client, forced)
    assert body["status"] == "done", body["error"]
    steps = body["procedure"]["steps"]
    assert {s["element"] for s in steps if s["action"] != "mode"} <= {"PC130.MV"}
    # the plan's switch to MAN first, the hand-back to AUTO last, in the JSON and in each variant
    first, last = steps[0], steps[-1]
    assert (first["action"], first["element"], first["mode"], first["t_min"]) == (
        "mode",
        "PC130",
        "MAN",
        0,
    )
    assert (last["action"], last["element"], last["mode"]) == ("mode", "PC130", "AUTO")
    assert last["t_min"] == body["procedure"]["end_min"]
    for v in body["procedure"]["variants"]:
        assert v["steps"][0]["mode"] == "MAN" and v["steps"][-1]["mode"] == "AUTO"


def test_stuck_valve_has_no_plan_and_fails_with_the_reason(client, submit, finished):
    pid = submit(client, "pcv101_stuck")
    body = finished(client, pid)
    assert body["status"] == "failed"
    assert "no plan" in body["error"] and "PC130.PV" in body["error"]
    e = client.get(f"/procedures/{pid}/explanation")
    assert e.status_code == 200 and e.json()["planning"]["reason"]


def test_instrument_fault_needs_no_manipulation(client, submit, finished):
    pid = submit(client, "fi101_bias")
    body = finished(client, pid)
    assert body["status"] == "done" and body["procedure"]["steps"] == []
    assert body["plan"]["status"] == "satisfied"
    assert body["kpis"]["oracle"]["reward"] >= body["kpis"]["pid"]["reward"] - 1e-6
    ahead = client.get(f"/procedures/{pid}/explanation").json()["observations"]["forecast"]
    assert ahead["act"] is False and ahead["text"].endswith("nothing to do.")


def test_unknown_knowledge_base_is_422(client):
    r = client.post("/synthesize", json={"scenario": {"name": "mal03"}, "knowledge_base": "nope"})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "knowledge_base"]
    assert "known: vam-feed" in r.json()["detail"][0]["msg"]


def test_knowledge_bases_listed_shown_and_uploaded_with_lint_errors(client, submit, finished):
    listed = client.get("/knowledge-bases").json()
    assert {"id": "vam-feed", "origin": "bundled"}.items() <= listed[0].items()
    kb = client.get("/knowledge-bases/vam-feed").json()
    assert len(kb["rules"]) >= 25 and kb["rules"][0]["citations"]
    assert client.get("/knowledge-bases/nope").status_code == 404
    files = {"base.yaml": (VAM / "base.yaml").read_text()}
    for doc in (VAM / "docs").glob("*.md"):
        files[f"docs/{doc.name}"] = doc.read_text()
    ok = client.post("/knowledge-bases", json={"id": "vam-copy", "files": files})
    assert ok.status_code == 201, ok.text
    again = client.post("/knowledge-bases", json={"id": "vam-copy", "files": files})
    assert again.status_code == 409
    broken = dict(files)
    broken["base.yaml"] = files["base.yaml"].replace("FI101.PV", "FI999.PV", 1)
    bad = client.post("/knowledge-bases", json={"id": "vam-broken", "files": broken})
    assert bad.status_code == 422
    problem = bad.json()["detail"][0]
    assert problem["file"] == "base.yaml" and problem["line"] and "FI999.PV" in problem["message"]
    assert "vam-broken" not in {k["id"] for k in client.get("/knowledge-bases").json()}
    # an uploaded base serves synthesis like a bundled one
    pid = submit(client, "mal03", {"magnitude": 1.2}, timesteps=256, knowledge_base="vam-copy")
    body = finished(client, pid)
    assert body["status"] == "done", body["error"]
    assert body["plan"]["knowledge_base"] == "vam-feed"  # the copy keeps the base's own name


@pytest.mark.parametrize(
    ("change", "where", "message"),
    [
        ("path: docs/operating-manual.md", "path: ../../../../etc/hostname", "inside the base"),
        ("path: docs/operating-manual.md", "path: /etc/hostname", "inside the base"),
    ],
)
def test_documents_outside_the_uploaded_base_are_refused(client, change, where, message):
    text = (VAM / "base.yaml").read_text()
    assert change in text
    files = {"base.yaml": text.replace(change, where, 1)}
    for doc in (VAM / "docs").glob("*.md"):
        files[f"docs/{doc.name}"] = doc.read_text()
    r = client.post("/knowledge-bases", json={"id": "escape", "files": files})
    assert r.status_code == 422
    assert any(
        p["code"] == "document-outside-base" and message in p["message"] for p in r.json()["detail"]
    )


ODD_UPLOADS = [
    ("nl\n", {"base.yaml": "x"}, "id", "lower-case"),
    ("a", {"base.yaml": "x", "a\x00.md": "y"}, "a\x00.md", "relative"),
    ("a", {"base.yaml": "x", "d.md": "y", "d.md/e.md": "z"}, "d.md", "file and a folder"),
    # an error echoes at most 200 characters of the input, a file name in loc too
    ("a", {"base.yaml": "x", "n" * 300 + ".md": "y"}, "n" * 200 + "...", "relative"),
    ("a", {"base.yaml": "\ud800"}, "base.yaml", "not valid Unicode"),
]


@pytest.mark.parametrize(("kb_id", "files", "loc_end", "message"), ODD_UPLOADS)
def test_odd_uploads_are_422_naming_the_file(client, kb_id, files, loc_end, message):
    body = json.dumps({"id": kb_id, "files": files})  # ASCII-escaped: surrogates survive
    r = client.post("/knowledge-bases", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["loc"][-1] == loc_end and message in d["msg"]


def test_the_variant_shown_is_the_requests_else_the_setting(monkeypatch):
    from opsynth.service.errors import PipelineError
    from opsynth.service.models import SynthesizeCreate
    from opsynth.service.pipeline import variant_for
    from opsynth.service.settings import get_settings

    req = SynthesizeCreate.model_validate({"scenario": {"name": "mal03"}})
    get_settings.cache_clear()
    monkeypatch.setenv("OPSYNTH_DEFAULT_VARIANT", "short")
    try:
        assert variant_for(req) == "short"
        assert variant_for(req.model_copy(update={"variant": "middle"})) == "middle"
        monkeypatch.setenv("OPSYNTH_DEFAULT_VARIANT", "tiny")
        get_settings.cache_clear()
        with pytest.raises(PipelineError, match="OPSYNTH_DEFAULT_VARIANT"):
            variant_for(req)
    finally:
        get_settings.cache_clear()
