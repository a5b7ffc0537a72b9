"""A procedure in the client: submitted through the form with progress shown while it runs, then
the action card, the step list, the trends, the KPIs and the explanation with real data; why-not,
document links, history (and its outage), execution mode, the printed checklist, export; the
variants, a restart and a cancel as the API would show them (injected with page.route)."""

import csv
import io
import json
import re
import urllib.request
from pathlib import Path
from typing import Any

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
  return c.data.datasets.map((d, i) => ({
    label: d.label, run: d.opsynthRun || null, limit: d.opsynthLimit || null,
    value: d.opsynthValue ?? null, side: d.opsynthSide || null, fill: d.fill ?? null,
    markers: Boolean(d.opsynthMarkers), stepped: d.stepped || false, group: d.opsynthGroup,
    visible: c.isDatasetVisible(i), x: d.data.map(p => p.x), y: d.data.map(p => p.y),
  }));
}"""


def key_tags(body: dict[str, Any]) -> list[str]:
    """The plan's key tags as the client picks them for its small multiples (at most 6)."""
    proc, plan = body["procedure"], body["plan"]
    have = proc["trajectories"]["proposed"]["signals"]
    tags = [proc["objective"]["target"], *(g["tag"] for g in plan["goals"])]
    tags += [e["tag"] for e in proc["elements"]]
    for m in plan["manipulations"]:
        tags += [m["element"], *(x["tag"] for x in m["side_effects"])]
    tags += [v["tag"] for v in proc["limit_check"]["violations"]]
    return [t for t in dict.fromkeys(tags) if t in have][:6]


def test_mal03_through_the_form_shows_progress_then_the_result(page, service, shown, artifacts):
    page.add_init_script(PROGRESS_RECORDER)
    page.goto(f"{service.url}/")
    expect(page.locator("body")).to_have_attribute("data-ready", "true")
    page.select_option("#scenario", "mal03")
    page.fill("#param-magnitude", "1.2")
    page.click("#more-options summary")
    page.fill("#timesteps", "2560")
    page.click("#submit")

    # the page opens the new procedure and follows it until it is done
    expect(page).to_have_url(re.compile(r"#[^#]+$"))
    pid = page.url.rsplit("#", 1)[1]
    expect(page.locator("#progress-panel")).to_be_visible()
    shown(page, pid, timeout_s=RUN_TIMEOUT_S)
    expect(page.locator("#result")).to_be_visible()
    # the result opens at its action card and first step (before anything else scrolls)
    expect(page.get_by_test_id("action-card")).to_be_in_viewport()
    expect(page.locator("#steps tbody tr").first).to_be_in_viewport()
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
    # units in the legend
    assert labels[:3] == ["Procedure [MPaG]", "PID alone [MPaG]", "Oracle (best possible) [MPaG]"]
    traj = body["procedure"]["trajectories"]
    for run in ("proposed", "pid", "oracle"):
        assert runs[run]["x"] == traj[run]["t_min"]
        assert runs[run]["y"] == traj[run]["signals"]["PC130.PV"]
        assert runs[run]["stepped"] is False
    signal = {s["tag"]: s for s in service.get("/signals")}["PC130.PV"]
    limits = {(d["limit"], d["side"]): d for d in trend if d["limit"]}
    assert limits[("normal", None)]["y"] == [signal["normal"]] * 2
    assert limits[("alarm", "lo")]["value"] == signal["alarm_lo"]
    # the alarm band shaded from the alarm limit to the trip limit, the trip band beyond it
    assert limits[("alarm", "hi")]["value"] == signal["alarm_hi"]
    assert limits[("alarm", "hi")]["fill"] == {"value": signal["trip_hi"]}
    assert limits[("trip", "hi")]["value"] == signal["trip_hi"]
    assert limits[("trip", "hi")]["fill"] == "end"
    assert limits[("alarm", "lo")]["fill"] == "start"  # PC130.PV has no low trip
    assert page.locator("#trend-tag").input_value() == "PC130.PV"
    # a marker at every step, on the procedure's line
    steps = body["procedure"]["steps"]
    markers = next(d for d in trend if d["markers"])
    assert markers["x"] == [s["t_min"] for s in steps]
    assert markers["y"] == [traj["proposed"]["signals"]["PC130.PV"][s["t_min"]] for s in steps]

    # the action card: the diagnosis, the first step with its clock time, the expected effect
    card = page.get_by_test_id("action-card")
    cause = body["plan"]["diagnosis"][0]["causes"][0]
    expect(card.locator("#action-diagnosis")).to_contain_text(cause["title"])
    first_step = f"set PC130.SV to {steps[0]['value']:.3f} MPaG"
    expect(card.locator("#action-step")).to_contain_text(first_step)
    expect(card.locator("#action-step")).to_contain_text(
        re.compile(r"at \d\d:\d\d:\d\d if started now \(t\+0 min\)")
    )
    pid_cross = next(v for v in body["procedure"]["limit_check"]["violations"] if v["run"] == "pid")
    crossing = (
        f"PID alone crosses PC130.PV alarm hi {pid_cross['limit']:g} MPaG "
        f"at t+{pid_cross['t_min']:g} min"
    )
    expect(card.locator("#action-effect .abnormal")).to_have_text(crossing)
    explanation = service.get(f"/procedures/{pid}/explanation")
    evidence = explanation["evidence"]["steps"]
    expect(card.locator("#action-effect")).to_contain_text(
        f"PC130.PV at t+5 min {evidence[0]['proposed_5_min_later']:.3f} MPaG "
        f"(PID alone {evidence[0]['pid_5_min_later']:.3f}"
    )

    # the step list with the values the service computed and the per-step evidence
    assert steps[0]["element"] == "PC130.SV"
    listed = page.get_by_test_id("procedure-steps").locator("#steps tbody tr")
    expect(listed).to_have_count(len(steps))
    first = listed.first
    expect(first.locator("[data-col=minute]")).to_have_text("t+0 min")
    expect(first.locator("[data-col=element]")).to_have_text("PC130.SV")
    expect(first.locator("[data-col=value]")).to_have_text(f"{steps[0]['value']:.3f} MPaG")
    for i in (0, len(steps) - 1):
        e = evidence[i]
        expect(listed.nth(i).locator("[data-col=evidence]")).to_have_text(
            f"{e['proposed_5_min_later']:.3f} MPaG (PID alone {e['pid_5_min_later']:.3f})"
        )

    # the figures in plant words; colour only on what is abnormal, on a grey display
    expect(page.locator("#kpi-words li.abnormal").first).to_have_text(f"{crossing}.")
    ink = "rgb(17, 20, 24)"
    normal_line = page.locator("#kpi-words li[data-run=proposed]")
    assert normal_line.evaluate("e => getComputedStyle(e).color") == ink
    assert page.locator("#kpi-words li.abnormal").first.evaluate(
        "e => getComputedStyle(e).color"
    ) not in (ink, "rgb(0, 0, 0)")
    background = page.evaluate("() => getComputedStyle(document.body).backgroundColor")
    rgb = [int(c) for c in re.findall(r"\d+", background)[:3]]
    assert max(rgb) - min(rgb) <= 12 and max(rgb) < 230, background  # grey, not white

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

    # the legend is a row of buttons: Enter hides PID alone, and again shows it
    legend = page.locator("#trend-legend button")
    assert legend.all_inner_texts()[:3] == labels[:3]
    pid_button = page.locator("#trend-legend button[data-group=pid]")
    pid_button.focus()
    page.keyboard.press("Enter")
    expect(pid_button).to_have_attribute("aria-pressed", "false")
    hidden = {d["group"]: d["visible"] for d in page.evaluate(CHART, "#trend-chart")}
    assert hidden["pid"] is False and hidden["proposed"] is True
    page.keyboard.press("Enter")
    expect(pid_button).to_have_attribute("aria-pressed", "true")

    # small multiples of the plan's key tags, each the API's trajectories
    tags = key_tags(body)
    assert tags[:2] == ["PC130.PV", "PC130.SV"]
    figures = page.locator("#multiples .multiple")
    expect(figures).to_have_count(len(tags))
    assert figures.evaluate_all("fs => fs.map(f => f.dataset.tag)") == tags
    small = page.evaluate(CHART, "#multiples .multiple[data-tag='PC130.PV'] canvas")
    assert [d["run"] for d in small if d["run"]] == ["proposed", "pid"]
    assert small[0]["y"] == traj["proposed"]["signals"]["PC130.PV"]

    # the set value as a step line from the moves, aligned with the step list: the value of
    # step k holds from its minute on (the sampled PC130.SV lags a minute behind the moves)
    page.locator("#multiples button[data-tag='PC130.SV']").click()
    expect(page.locator("#trend-tag")).to_have_value("PC130.SV")
    sv = next(d for d in page.evaluate(CHART, "#trend-chart") if d["run"] == "proposed")
    assert sv["stepped"] == "before"
    held = dict(zip(sv["x"], sv["y"], strict=True))
    for s in steps:
        assert held[s["t_min"]] == pytest.approx(s["value"], abs=1e-6), s
    assert sv["y"] == [*traj["proposed"]["values"]["PC130.SV"], sv["y"][-1]]
    # ... and the same as a table, one row per minute
    page.click("#trend-data summary")
    rows = page.locator("#trend-table tbody tr")
    expect(rows).to_have_count(31)
    expect(rows.nth(0).locator("td").first).to_have_text(f"{steps[0]['value']:.3f}")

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
    # the service is out when the page loads: the banner says so, the history keeps trying,
    # and once the service is back the banner clears and a run started elsewhere is listed
    def listing(url: str) -> bool:
        return "/procedures?limit=" in url

    page.route(listing, lambda route: route.abort())
    open_client()
    expect(page.locator("#notice")).to_contain_text("History unavailable")
    elsewhere = service.submit({"scenario": {"name": "pcv101_stuck"}})
    page.unroute(listing)
    expect(page.locator("#notice")).to_be_hidden()
    history = page.locator("#history button")
    expect(page.locator(f"#history button[data-id='{elsewhere}']")).to_have_count(1)
    # the aborted requests are the only errors the page logged
    page.watch.errors[:] = [e for e in page.watch.errors if "net::ERR_FAILED" not in e]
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
    # a finished procedure reopened is ready (its replayed stream says "extracting" on the way)
    expect(page.locator("#stages li.current")).to_have_text("Procedure ready")
    # with the limits training ran against: the budget and the time limit
    training = done_mal03["request"]["training"]
    progress = page.locator("#progress-text")
    expect(progress).to_contain_text("Procedure ready. Trained ")
    expect(progress).to_contain_text(
        f"limits: {training['timesteps']:,} steps or {training['wall_time_s']:g} s"
    )
    # the address names the procedure: a reload shows it again
    page.reload()
    shown(page, done_mal03["id"])
    expect(page.locator("#result")).to_be_visible()
    expect(page).to_have_url(re.compile(f"#{re.escape(done_mal03['id'])}$"))
    page.watch.check()


def test_execution_mode_the_printed_checklist_and_the_exports(page, open_client, done_mal03):
    open_client(done_mal03["id"])
    steps = done_mal03["procedure"]["steps"]

    # execution: start, wall-clock times, the next step highlighted with a countdown, check-off
    page.click("#execute")
    table = page.locator("#steps")
    expect(table).to_have_class(re.compile(r"\bexecuting\b"))
    rows = table.locator("tbody tr")
    expect(rows.nth(0)).to_have_attribute("aria-current", "step")
    expect(rows.nth(0).locator("[data-col=clock]")).to_have_text(re.compile(r"^\d\d:\d\d:\d\d$"))
    countdown = page.locator("#exec-countdown")
    expect(countdown).to_contain_text(re.compile(r"^Next: step 1( at .*, in \d+:\d\d|, due )"))
    expect(countdown).to_contain_text(f"set PC130.SV to {steps[0]['value']:.3f} MPaG")
    rows.nth(0).locator("input.check-off").check()
    expect(rows.nth(1)).to_have_attribute("aria-current", "step")
    expect(rows.nth(0)).to_have_class(re.compile(r"\bchecked\b"))
    expect(page.locator("#exec-status")).to_contain_text(f"1 of {len(steps)} steps checked off")
    expect(page.locator("#action-step")).to_contain_text(f"Next, step 2 of {len(steps)}")
    # the start and the check-offs survive a reload (kept in the browser for this procedure)
    page.reload()
    expect(page.locator("#content")).to_have_attribute("data-shown", done_mal03["id"])
    expect(rows.nth(1)).to_have_attribute("aria-current", "step")

    # the printed checklist has its header
    page.emulate_media(media="print")
    header = page.locator("#print-header")
    expect(header).to_be_visible()
    plan = done_mal03["plan"]
    fields = {
        "scenario": "(mal03)",
        "parameters": "magnitude 1.2",
        "procedure": done_mal03["id"],
        "knowledge-base": f"{plan['knowledge_base']}, version {plan['knowledge_base_version']}",
        "variant": next(
            f"{v['label']} ({v['actions']} actions)"
            for v in done_mal03["procedure"]["variants"]
            if v["default"]
        ),
    }
    for name, text in fields.items():
        expect(header.locator(f"dd[data-field={name}]")).to_contain_text(text)
    expect(header.locator("dd[data-field=date]")).not_to_be_empty()
    expect(table.locator("thead [data-col=done]")).to_be_visible()
    page.emulate_media(media="screen")
    page.click("#execute")  # stop: the next test sees the procedure as it was
    expect(table).not_to_have_class(re.compile(r"\bexecuting\b"))
    expect(table.locator("thead [data-col=done]")).to_be_hidden()
    with page.expect_download() as download:
        page.click("#export-csv")
    assert download.value.suggested_filename.endswith(".csv")
    rows = list(csv.DictReader(io.StringIO(Path(download.value.path()).read_text())))
    assert [r["element"] for r in rows] == [s["element"] for s in steps]
    assert [int(r["t_min"]) for r in rows] == [s["t_min"] for s in steps]
    assert [float(r["value"]) for r in rows] == [s["value"] for s in steps]
    assert [float(r["change"]) for r in rows] == [s["change"] for s in steps]
    assert {r["unit"] for r in rows} == {"MPaG"}
    # complete: the set value goes back to normal at the end, in the CSV as in the API
    assert [r["action"] for r in rows] == [s["action"] for s in steps]
    assert rows[-1]["action"] == "end" and float(rows[-1]["value"]) == 0.784
    assert rows[-1]["note"] == steps[-1]["note"] and "settled" in rows[-1]["note"]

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


def test_a_forced_mv_procedure_starts_in_man_and_ends_in_auto_everywhere(
    page, open_client, done_forced_mv
):
    """The plan forced to PC130.MV: its steps, as the API gives them, start with the switch of
    PC130 to MAN and end with the hand-back to AUTO, on screen, in print, in the CSV and in
    the JSON export alike (one list)."""
    steps = done_forced_mv["procedure"]["steps"]
    assert (steps[0]["action"], steps[0]["mode"]) == ("mode", "MAN")
    assert (steps[-1]["action"], steps[-1]["mode"]) == ("mode", "AUTO")
    open_client(done_forced_mv["id"])
    rows = page.locator("#steps tbody tr")
    expect(rows).to_have_count(len(steps))
    expect(rows.first).to_have_attribute("data-action", "mode")
    expect(rows.first.locator("[data-col=value]")).to_contain_text("MAN")
    expect(rows.last).to_have_attribute("data-action", "mode")
    expect(rows.last.locator("[data-col=value]")).to_contain_text("AUTO")
    page.emulate_media(media="print")  # the printed checklist is the same table
    expect(rows.first).to_be_visible()
    expect(rows.last).to_be_visible()
    expect(rows.last.locator("[data-col=element]")).to_have_text("PC130")
    page.emulate_media(media="screen")
    with page.expect_download() as download:
        page.click("#export-csv")
    exported = list(csv.DictReader(io.StringIO(Path(download.value.path()).read_text())))
    assert [(r["action"], r["element"], r["mode"]) for r in exported] == [
        (s["action"], s["element"], s["mode"] or "") for s in steps
    ]
    assert (exported[0]["mode"], exported[-1]["mode"]) == ("MAN", "AUTO")
    with page.expect_download() as download:
        page.click("#export-json")
    assert json.loads(Path(download.value.path()).read_text())["steps"] == steps
    page.watch.check()


def events_with_a_restart(service, pid: str) -> str:
    """The finished procedure's event stream as the service sent it, with a service restart
    put in after the first training point: back to queued, planning and training again, and
    the training's events once more (the rerun is the same seeded run)."""
    with urllib.request.urlopen(f"{service.url}/procedures/{pid}/events", timeout=30) as r:
        text = r.read().decode()
    events = []
    for block in text.strip().split("\n\n"):
        fields = dict(line.split(": ", 1) for line in block.splitlines())
        if fields["event"] != "end":
            events.append((fields["event"], json.loads(fields["data"])["data"]))
    kinds = events
    first_point = next(i for i, (k, d) in enumerate(kinds) if k == "progress" and "timesteps" in d)
    oracle = next(i for i, (k, d) in enumerate(kinds) if k == "progress" and "oracle_reward" in d)
    restart = [
        ("status", {"status": "queued", "reason": "requeued after a restart"}),
        ("status", {"status": "planning"}),
        ("status", {"status": "training"}),
    ]
    replay = kinds[: first_point + 1] + restart + kinds[oracle:]
    out = []
    for seq, (kind, data) in enumerate(replay, start=1):
        body = {"seq": seq, "kind": kind, "data": data, "at": "2026-12-16T14:00:00+00:00"}
        out.append(f"id: {seq}\nevent: {kind}\ndata: {json.dumps(body)}\n\n")
    out.append('event: end\ndata: {"status": "done"}\n\n')
    return "".join(out)


def test_what_the_api_may_add_is_shown(page, service, open_client, done_mal03, failed_pcv101):
    """Fields the pipeline adds (top-k candidates, policy reuse, variants) and what the service
    may do (restart mid-training, ask for a token, cancel), injected with page.route."""
    pid = done_mal03["id"]
    kpis = done_mal03["kpis"]["proposed"]
    steps = done_mal03["procedure"]["steps"]
    short_steps = steps[:2]
    extra = {
        "reused": {"policy_id": "p-1", "ranges": {"magnitude": [0.9, 1.2]}, "trained_by": pid},
        "comparisons": "pending",
        "candidates": [
            {"rank": 1, "elements": ["PC130.SV"], "kpis": kpis, "chosen": True},
            {"rank": 2, "elements": ["PC130.MV"], "kpis": {**kpis, "reward": 3.5}, "chosen": False},
        ],
    }
    # a plan that overrides the controller: switch to MAN, move the output, hand back to AUTO
    forced = [
        {"t_min": 0, "action": "mode", "element": "PC130", "mode": "MAN", "value": "MAN"},
        {
            "t_min": 0,
            "action": "move",
            "element": "PC130.MV",
            "value": 40.0,
            "change": -10.0,
            "unit": "%",
        },
        {"t_min": 12, "action": "mode", "element": "PC130", "mode": "AUTO", "value": "AUTO"},
    ]
    variants = [
        {
            "name": "fewest",
            "label": "Fewest actions",
            "steps": short_steps,
            "kpis": {**kpis, "reward": 17.25},
            "default": True,
        },
        {"name": "full", "label": "Full", "steps": steps, "kpis": kpis},
        {"name": "forced", "label": "PC130.MV forced", "steps": forced},
    ]

    def with_extra(route):
        response = route.fetch()
        body = response.json()
        procedure = {**body["procedure"], "variants": variants}
        route.fulfill(response=response, json={**body, **extra, "procedure": procedure})

    stream = events_with_a_restart(service, pid)
    page.route(f"{service.url}/procedures/{pid}", with_extra)
    page.route(
        f"{service.url}/procedures/{pid}/events",
        lambda route: route.fulfill(status=200, content_type="text/event-stream", body=stream),
    )
    open_client(pid)
    note = page.locator("#reused-note")
    expect(note).to_be_visible()
    expect(note).to_contain_text("Reused policy")
    expect(note).to_contain_text("magnitude 0.9–1.2")
    expect(note).to_contain_text("Oracle comparison pending")
    rows = page.locator("#candidates tbody tr")
    expect(rows).to_have_count(2)
    for text in ("PC130.SV", "chosen", f"{kpis['reward']:.2f}"):
        expect(rows.nth(0)).to_contain_text(text)
    for text in ("PC130.MV", "3.50"):
        expect(rows.nth(1)).to_contain_text(text)

    # the variants: the default one shown, the others a choice away
    pick = page.locator("#variant")
    expect(pick).to_be_visible()
    expect(pick.locator("option")).to_have_text(
        [
            "Fewest actions: 2 actions, reward 17.25",
            f"Full: {len(steps)} actions, reward {kpis['reward']:.2f}",
            "PC130.MV forced: 3 actions",
        ]
    )
    listed = page.locator("#steps tbody tr")
    expect(listed).to_have_count(len(short_steps))
    expect(page.locator("#kpis tbody tr[data-run=proposed] td").first).to_have_text("17.25 of 30")
    pick.select_option("1")
    expect(listed).to_have_count(len(steps))
    trend = page.evaluate(CHART, "#trend-chart")
    assert next(d for d in trend if d["markers"])["x"] == [s["t_min"] for s in steps]
    # the forced plan's list starts with the switch to MAN and ends with the hand-back to AUTO,
    # on screen, in print, in the CSV and in the JSON
    pick.select_option("2")
    expect(listed).to_have_count(3)
    for row, (element, value, change) in zip(
        (listed.first, listed.last),
        (("PC130", "MAN", "mode switch"), ("PC130", "AUTO", "mode switch")),
        strict=True,
    ):
        expect(row.locator("[data-col=element]")).to_have_text(element)
        expect(row.locator("[data-col=value]")).to_have_text(value)
        expect(row.locator("[data-col=change]")).to_have_text(change)
    expect(page.locator("#action-step")).to_contain_text("switch PC130 to MAN")
    page.emulate_media(media="print")
    expect(page.locator("#print-header dd[data-field=variant]")).to_have_text(
        "PC130.MV forced (3 actions)"
    )
    expect(listed.first).to_be_visible()
    expect(listed.last.locator("[data-col=value]")).to_have_text("AUTO")
    page.emulate_media(media="screen")
    with page.expect_download() as download:
        page.click("#export-csv")
    rows = list(csv.DictReader(io.StringIO(Path(download.value.path()).read_text())))
    assert [r["value"] for r in rows[::2]] == ["MAN", "AUTO"] and float(rows[1]["value"]) == 40
    with page.expect_download() as download:
        page.click("#export-json")
    exported = json.loads(Path(download.value.path()).read_text())
    assert exported["variant"] == "forced" and exported["steps"] == forced

    # a service restart mid-training is said so, not drawn as a second plan
    expect(page.locator("#restart-note")).to_contain_text(
        "Training restarted after a service restart (requeued after a restart)"
    )
    expect(page.locator("#progress-text")).to_contain_text("Procedure ready.")
    curve = [d["label"] for d in page.evaluate(CHART, "#curve-chart")]
    assert curve == ["episode reward (mean)", "evaluation reward", "oracle (best possible)"]

    # why-not on a service that wants a token: the answer asks for it, then asks again with it
    sent = []

    def needs_token(route):
        sent.append(route.request.headers.get("authorization"))
        if route.request.headers.get("authorization") != "Bearer s3cret":
            route.fulfill(status=401, json={"detail": "missing or invalid API token"})
        else:
            route.continue_()

    page.route(f"{service.url}/procedures/{pid}/why-not", needs_token)
    block = page.locator("#alternatives .alternative[data-element='LC130.SV']")
    block.get_by_role("button", name="Why not LC130.SV?").click()
    token = block.get_by_label("API token")
    expect(token).to_be_focused()
    expect(block.locator(".why-not-answer .error")).to_contain_text("missing or invalid API token")
    token.fill("s3cret")
    block.get_by_role("button", name="Ask again with this token").click()
    expect(block.locator(".why-not-answer strong")).to_have_text("Not possible:")
    assert sent == [None, "Bearer s3cret"]

    # a cancelled procedure is neutral, not a failure
    gone = failed_pcv101["id"]

    def as_cancelled(route):
        response = route.fetch()
        route.fulfill(
            response=response, json={**response.json(), "status": "cancelled", "error": "cancelled"}
        )

    page.route(f"{service.url}/procedures/{gone}", as_cancelled)
    page.locator(f"#history button[data-id='{gone}']").click()
    expect(page.locator("#content")).to_have_attribute("data-shown", gone)
    expect(page.locator("#failure-title")).to_have_text("Cancelled")
    expect(page.locator("#failure-panel")).not_to_have_class(re.compile(r"\bfailure\b"))
    expect(page.locator("#failure-text")).to_contain_text("Cancelled on request.")
    expect(page.locator("#stages li.cancelled")).to_have_count(1)
    expect(page.locator("#stages li.failed")).to_have_count(0)
    page.watch.check(allow_http_errors=True)
