"""A procedure in the client: submitted through the form with progress shown while it runs, then
the trend chart, the step list, the KPI table and the explanation with real data; why-not,
document links, history, export."""

import csv
import io
import json
import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

# Seconds the run submitted through the form may take (2,560 PPO steps on a shared machine).
RUN_TIMEOUT_S = 180

# Records, from the first paint on, every stage the page's stage indicator shows and every value
# the training progress bar shows while it is visible: what the page did while the run went on,
# read after the run instead of caught in passing.
PROGRESS_RECORDER = """
window.__seen = { stages: [], bar: [] };
document.addEventListener("DOMContentLoaded", () => {
  const stages = document.getElementById("stages");
  new MutationObserver(() => {
    const s = stages.dataset.stage;
    const seen = window.__seen.stages;
    if (s && seen[seen.length - 1] !== s) seen.push(s);
  }).observe(stages, { attributes: true, attributeFilter: ["data-stage"] });
  const bar = document.getElementById("train-progress");
  new MutationObserver(() => {
    if (!bar.hidden) window.__seen.bar.push(bar.value);
  }).observe(bar, { attributes: true, attributeFilter: ["hidden", "value"] });
});
"""

CHART = """sel => {
  const c = Chart.getChart(document.querySelector(sel));
  return c.data.datasets.map(d => ({
    label: d.label, run: d.opsynthRun || null, limit: d.opsynthLimit || null,
    values: d.opsynthValues || null, x: d.data.map(p => p.x), y: d.data.map(p => p.y),
  }));
}"""


def test_mal03_through_the_form_shows_progress_then_the_result(page, service, shown, artifacts):
    page.add_init_script(PROGRESS_RECORDER)
    page.goto(f"{service.url}/")
    expect(page.locator("body")).to_have_attribute("data-ready", "true")
    page.select_option("#scenario", "mal03")
    page.fill("#param-magnitude", "1.2")
    page.fill("#timesteps", "2560")
    page.click("#submit")

    # the page opens the new procedure and follows it until it is done
    expect(page).to_have_url(re.compile(r"#[^#]+$"))
    pid = page.url.rsplit("#", 1)[1]
    expect(page.locator("#progress-panel")).to_be_visible()
    shown(page, pid, timeout_s=RUN_TIMEOUT_S)
    expect(page.locator("#result")).to_be_visible()
    expect(page.locator("#diagnosis h3")).to_be_visible()
    expect(page.locator("#progress-title")).to_have_text("How it was trained")
    page.locator("#progress-panel").screenshot(path=artifacts / "progress.png")

    # progress while it ran: the stages in order, the progress bar filling up
    seen = page.evaluate("() => window.__seen")
    stages = seen["stages"]
    assert stages[-1] == "done"
    assert {"planning", "training", "extracting"} <= set(stages), stages
    assert stages.index("planning") < stages.index("training") < stages.index("extracting")
    assert seen["bar"] and all(0 < v <= 1 for v in seen["bar"]), seen["bar"]
    assert seen["bar"] == sorted(seen["bar"]), seen["bar"]

    body = service.get(f"/procedures/{pid}")
    assert body["status"] == "done"
    # the training curve drawn while it ran, under the oracle's line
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
    assert steps[0]["element"] == "PC130.SV"
    expect(page.locator("#steps tbody tr")).to_have_count(len(steps))
    first = page.locator("#steps tbody tr").first.locator("td")
    expect(first.nth(0)).to_have_text("t+0 min")
    expect(first.nth(1)).to_have_text("PC130.SV")
    expect(first.nth(2)).to_have_text(f"{steps[0]['value']:.3f} MPaG")

    # KPIs of the three runs
    rows = page.locator("#kpis tbody tr")
    expect(rows).to_have_count(3)
    for i, run in enumerate(("proposed", "pid", "oracle")):
        cells = rows.nth(i).locator("td")
        expect(cells.nth(0)).to_have_text(
            re.compile("^" + re.escape(f"{body['kpis'][run]['reward']:.2f} of 30"))
        )
        settle = body["kpis"][run]["settle_min"]
        expect(cells.nth(1)).to_have_text("not settled" if settle is None else f"t+{settle} min")
    page.screenshot(path=artifacts / "result-1280.png", full_page=True)

    # another sensor: the caption and the chart are redrawn together
    page.select_option("#trend-tag", "FI101.PV")
    fi101 = {s["tag"]: s for s in service.get("/signals")}["FI101.PV"]
    expect(page.locator("#trend-caption")).to_contain_text(fi101["description"])
    trend = page.evaluate(CHART, "#trend-chart")
    assert next(d["y"] for d in trend if d["run"] == "pid") == traj["pid"]["signals"]["FI101.PV"]
    y_title = (
        "() => Chart.getChart(document.querySelector('#trend-chart')).options.scales.y.title.text"
    )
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
    expect(target).to_have_attribute("id", citation["section"])
    expect(target).to_contain_text(" ".join(citation["excerpt"].split())[:40])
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
        expect(answer.locator("strong")).to_have_text(expected.strip())
        _, planner = service.post(f"/procedures/{pid}/why-not", {"element": element})
        assert answer.inner_text().startswith(expected + planner["summary"])
        for r in planner["reasons"]:
            assert r in answer.inner_text()
    page.locator("#explanation").screenshot(path=artifacts / "explanation.png")
    page.watch.check()


def test_history_reopens_earlier_procedures_and_shows_why_one_failed(
    page, service, open_client, shown, done_mal03, failed_pcv101, artifacts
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
    shown(page, failed_pcv101["id"])
    expect(page.locator("#failure-panel")).to_be_visible()
    expect(page.locator("#failure-text")).to_have_text(failed_pcv101["error"])
    expect(page.locator("#failure-details h3").first).to_be_visible()
    core = service.get(f"/procedures/{failed_pcv101['id']}/explanation")["planning"]["core"]
    assert core
    for condition in core:
        expect(page.locator("#failure-details")).to_contain_text(condition)
    expect(page.locator("#result")).to_be_hidden()
    expect(page.locator("#stages li.failed")).to_have_text(re.compile("Planning$"))
    expect(failed).to_have_attribute("aria-current", "true")
    page.locator("#content").screenshot(path=artifacts / "failed.png")

    page.locator(f"#history button[data-id='{done_mal03['id']}']").click()
    shown(page, done_mal03["id"])
    expect(page.locator("#result")).to_be_visible()
    expect(page.locator("#diagnosis h3")).to_be_visible()
    expect(page.locator("#failure-panel")).to_be_hidden()
    expect(page.locator("#steps tbody tr")).to_have_count(len(done_mal03["procedure"]["steps"]))
    # the address names the procedure: a reload shows it again
    page.reload()
    shown(page, done_mal03["id"])
    expect(page.locator("#result")).to_be_visible()
    expect(page).to_have_url(re.compile(f"#{re.escape(done_mal03['id'])}$"))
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
    expect(note).to_be_visible()
    expect(note).to_contain_text("Reused policy")
    expect(note).to_contain_text("magnitude 0.9–1.2")
    rows = page.locator("#candidates tbody tr")
    expect(rows).to_have_count(2)
    for text in ("PC130.SV", "chosen", f"{kpis['reward']:.2f}"):
        expect(rows.nth(0)).to_contain_text(text)
    for text in ("PC130.MV", "3.50"):
        expect(rows.nth(1)).to_contain_text(text)
    page.watch.check()
