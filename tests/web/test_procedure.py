"""A procedure in the client: submitted through the form with progress shown while it runs, then
the trend chart, the step list, the KPI table and the explanation with real data; why-not,
document links, history, export."""

import csv
import io
import json
from pathlib import Path

import pytest

# Records every stage the page's stage indicator shows, from the first paint on.
STAGE_RECORDER = """
window.__stages = [];
document.addEventListener("DOMContentLoaded", () => {
  const stages = document.getElementById("stages");
  new MutationObserver(() => {
    const s = stages.dataset.stage;
    if (s && window.__stages[window.__stages.length - 1] !== s) window.__stages.push(s);
  }).observe(stages, { attributes: true, attributeFilter: ["data-stage"] });
});
"""

CHART = """sel => {
  const c = Chart.getChart(document.querySelector(sel));
  return c.data.datasets.map(d => ({
    label: d.label, run: d.opsynthRun || null, limit: d.opsynthLimit || null,
    values: d.opsynthValues || null, x: d.data.map(p => p.x), y: d.data.map(p => p.y),
  }));
}"""


def test_mal03_through_the_form_shows_progress_then_the_result(page, service, artifacts):
    page.add_init_script(STAGE_RECORDER)
    page.goto(f"{service.url}/")
    page.wait_for_selector("body[data-ready='true']")
    page.select_option("#scenario", "mal03")
    page.fill("#param-magnitude", "1.2")
    page.fill("#timesteps", "4096")
    page.click("#submit")

    # progress: the stage indicator moves, the training curve grows under the oracle's line
    page.wait_for_selector("#progress-panel:not([hidden])")
    page.wait_for_function(
        "() => { const c = Chart.getChart(document.querySelector('#curve-chart'));"
        " return c && c.data.datasets.length >= 3 && c.data.datasets[0].data.length >= 1"
        " && c.data.datasets[2].data.length === 2; }",
        timeout=90_000,
    )
    page.locator("#content").screenshot(path=artifacts / "progress.png")
    pid = page.evaluate("location.hash.slice(1)")
    page.wait_for_selector("#result:not([hidden])", timeout=90_000)
    page.wait_for_selector("#diagnosis h3")
    stages = page.evaluate("window.__stages")
    assert stages[-1] == "done"
    assert {"planning", "training", "extracting"} <= set(stages), stages
    assert stages.index("planning") < stages.index("training") < stages.index("extracting")

    body = service.get(f"/procedures/{pid}")
    assert body["status"] == "done"
    curve = {d["label"]: d for d in page.evaluate(CHART, "#curve-chart")}
    mean = curve["episode reward (mean)"]
    assert mean["x"] and all(x > 0 for x in mean["x"]) and mean["x"] == sorted(mean["x"])
    oracle = curve["oracle (best possible)"]
    assert oracle["y"][0] == oracle["y"][1] == pytest.approx(body["kpis"]["oracle"]["reward"])

    # trend of the target under the procedure, PID alone and the oracle, with its limits
    trend = page.evaluate(CHART, "#trend-chart")
    runs = {d["run"]: d for d in trend if d["run"]}
    assert set(runs) == {"proposed", "pid", "oracle"}
    labels = [d["label"] for d in trend]
    assert labels[:3] == ["Procedure", "PID alone", "Oracle (best possible)"]
    traj = body["procedure"]["trajectories"]
    for run in ("proposed", "pid", "oracle"):
        assert runs[run]["x"] == traj[run]["t_min"]
        assert runs[run]["y"] == traj[run]["signals"]["PC130.PV"]
    signal = {s["tag"]: s for s in service.get("/signals")}["PC130.PV"]
    limits = {d["limit"]: d["values"] for d in trend if d["limit"]}
    assert limits["normal"] == [signal["normal"]]
    assert limits["alarm"] == [signal["alarm_lo"], signal["alarm_hi"]]
    assert limits["trip"] == [signal["trip_hi"]]
    assert page.locator("#trend-tag").input_value() == "PC130.PV"

    # the step list with the values the service computed
    steps = body["procedure"]["steps"]
    first = page.locator("#steps tbody tr").first.locator("td")
    assert first.nth(0).inner_text() == "t+0 min"
    assert first.nth(1).inner_text() == "PC130.SV" == steps[0]["element"]
    assert first.nth(2).inner_text() == f"{steps[0]['value']:.3f} MPaG"
    assert page.locator("#steps tbody tr").count() == len(steps)

    # KPIs of the three runs
    rows = page.locator("#kpis tbody tr")
    assert rows.count() == 3
    for i, run in enumerate(("proposed", "pid", "oracle")):
        cells = rows.nth(i).locator("td")
        assert cells.nth(0).inner_text().startswith(f"{body['kpis'][run]['reward']:.2f} of 30")
        settle = body["kpis"][run]["settle_min"]
        assert cells.nth(1).inner_text() == ("not settled" if settle is None else f"t+{settle} min")
    page.screenshot(path=artifacts / "result-1280.png", full_page=True)

    # another sensor
    page.select_option("#trend-tag", "FI101.PV")
    trend = page.evaluate(CHART, "#trend-chart")
    assert next(d["y"] for d in trend if d["run"] == "pid") == traj["pid"]["signals"]["FI101.PV"]
    y_title = "Chart.getChart(document.querySelector('#trend-chart')).options.scales.y.title.text"
    assert page.evaluate(y_title) == "FI101.PV [kmol/h]"
    page.watch.check()


def test_the_explanation_cites_its_documents_and_answers_why_not(
    page, service, open_client, done_mal03, artifacts, browser_context
):
    pid = done_mal03["id"]
    open_client(pid)
    explanation = service.get(f"/procedures/{pid}/explanation")
    assert "mal03" in page.locator("#diagnosis .malfunction").first.inner_text()
    move = explanation["manipulations"][0]
    choice = page.locator(f"#choices .choice[data-element='{move['element']}']")
    assert "Step 1:" in choice.inner_text() and f"move {move['element']}" in choice.inner_text()
    chain = choice.locator(".chain > li")
    assert chain.count() == len(move["because"])
    rule = move["because"][0]
    assert chain.first.get_attribute("data-rule") == rule["rule"]
    citation = rule["citations"][0]
    quote = chain.first.locator("blockquote").first
    assert citation["excerpt"] in quote.inner_text()

    # the citation's link opens the document at the cited section
    href = quote.locator("a").get_attribute("href")
    assert href.endswith(f"/documents/{citation['document']}#{citation['section']}")
    doc = browser_context.new_page()
    doc.goto(f"{service.url}{href}")
    target = doc.locator(":target")
    assert target.get_attribute("id") == citation["section"]
    section_text = " ".join(target.inner_text().split())
    assert " ".join(citation["excerpt"].split())[:40] in section_text
    doc.screenshot(path=artifacts / "document-section.png")
    doc.close()

    # rejected alternatives, each with the planner's answer to "why not?"
    alternatives = {a["element"]: a for a in explanation["alternatives"]}
    shown = page.locator("#alternatives .alternative").evaluate_all(
        "els => els.map(e => e.dataset.element)"
    )
    assert shown == list(alternatives)
    asked = (("LC130.SV", "Not possible: "), ("PC130.MV", "Possible, but worse: "))
    for element, expected in asked:
        reason = alternatives[element]["rejected_because"][0]["text"]
        block = page.locator(f"#alternatives .alternative[data-element='{element}']")
        assert reason in block.inner_text()
        block.get_by_role("button", name=f"Why not {element}?").click()
        answer = block.locator(".why-not-answer")
        answer.locator("strong").wait_for()
        _, planner = service.post(f"/procedures/{pid}/why-not", {"element": element})
        assert answer.inner_text().startswith(expected + planner["summary"])
        for r in planner["reasons"]:
            assert r in answer.inner_text()
    page.locator("#explanation").screenshot(path=artifacts / "explanation.png")
    page.watch.check()


def test_history_reopens_earlier_procedures_and_shows_why_one_failed(
    page, service, open_client, done_mal03, failed_pcv101, artifacts
):
    open_client()
    history = page.locator("#history button")
    ids = history.evaluate_all("bs => bs.map(b => b.dataset.id)")
    assert done_mal03["id"] in ids and failed_pcv101["id"] in ids
    failed = page.locator(f"#history button[data-id='{failed_pcv101['id']}']")
    assert "failed" in failed.locator(".badge").inner_text().lower()
    assert failed_pcv101["error"].startswith("no plan: ")
    assert failed_pcv101["error"][:60] in failed.inner_text()

    failed.click()
    page.wait_for_selector("#failure-panel:not([hidden])")
    assert page.locator("#failure-text").inner_text() == failed_pcv101["error"]
    page.wait_for_selector("#failure-details h3")
    core = service.get(f"/procedures/{failed_pcv101['id']}/explanation")["planning"]["core"]
    for condition in core:
        assert condition in page.locator("#failure-details").inner_text()
    assert page.locator("#result").is_hidden()
    assert page.locator("#stages li.failed").inner_text().endswith("Planning")
    assert failed.get_attribute("aria-current") == "true"
    page.locator("#content").screenshot(path=artifacts / "failed.png")

    page.locator(f"#history button[data-id='{done_mal03['id']}']").click()
    page.wait_for_selector("#result:not([hidden])")
    page.wait_for_selector("#diagnosis h3")
    assert page.locator("#failure-panel").is_hidden()
    assert page.locator("#steps tbody tr").count() == len(done_mal03["procedure"]["steps"])
    # the address names the procedure: a reload shows it again
    page.reload()
    page.wait_for_selector("#result:not([hidden])")
    assert page.evaluate("location.hash") == f"#{done_mal03['id']}"
    page.watch.check()


def test_export_csv_and_json_hold_the_procedure(page, open_client, done_mal03):
    open_client(done_mal03["id"])
    steps = done_mal03["procedure"]["steps"]
    with page.expect_download() as download:
        page.click("#export-csv")
    assert download.value.suggested_filename.endswith(".csv")
    rows = list(csv.DictReader(io.StringIO(Path(download.value.path()).read_text())))
    assert [r["element"] for r in rows] == [s["element"] for s in steps]
    assert [int(r["t_min"]) for r in rows] == [s["t_min"] for s in steps]
    assert [float(r["value"]) for r in rows] == [s["value"] for s in steps]
    assert [float(r["change"]) for r in rows] == [s["change"] for s in steps]
    assert {r["unit"] for r in rows} == {"MPaG"}

    with page.expect_download() as download:
        page.click("#export-json")
    assert download.value.suggested_filename.endswith(".json")
    exported = json.loads(Path(download.value.path()).read_text())
    assert exported["id"] == done_mal03["id"]
    assert exported["steps"] == steps
    assert exported["kpis"] == done_mal03["kpis"]
    assert exported["scenario"]["name"] == "mal03"
    assert exported["scenario"]["params"]["magnitude"] == 1.2
    page.watch.check()


def test_candidate_plans_and_a_reused_policy_are_shown(page, service, open_client, done_mal03):
    """The fields the pipeline adds for top-k candidates and policy reuse, when present."""
    pid = done_mal03["id"]
    kpis = done_mal03["kpis"]["proposed"]
    extra = {
        "reused": {"policy_id": "p-1", "ranges": {"magnitude": [0.9, 1.2]}, "trained_by": pid},
        "candidates": [
            {"rank": 1, "elements": ["PC130.SV"], "kpis": kpis, "chosen": True},
            {"rank": 2, "elements": ["PC130.MV"], "kpis": {**kpis, "reward": 3.5}, "chosen": False},
        ],
    }

    def with_extra(route):
        response = route.fetch()
        route.fulfill(response=response, json={**response.json(), **extra})

    page.route(f"{service.url}/procedures/{pid}", with_extra)
    open_client(pid)
    note = page.locator("#reused-note")
    assert note.is_visible() and "Reused policy" in note.inner_text()
    assert "magnitude 0.9–1.2" in note.inner_text()
    rows = page.locator("#candidates tbody tr")
    assert rows.count() == 2
    assert "PC130.SV" in rows.nth(0).inner_text() and "chosen" in rows.nth(0).inner_text()
    assert f"{kpis['reward']:.2f}" in rows.nth(0).inner_text()
    assert "PC130.MV" in rows.nth(1).inner_text() and "3.50" in rows.nth(1).inner_text()
    page.watch.check()
