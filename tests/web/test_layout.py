"""Usable at 1280×800, 1024×768, a tablet's 768×1024 and a phone's 390×844 (the action card and the
first step on the first screen of a result), keyboard reachable with a visible focus, one label per
landmark, and readable in a control room: no small or low-contrast text, chart text as large as
the page's."""

import re

import pytest
from playwright.sync_api import expect

DESKTOP = {"width": 1280, "height": 800}
SMALL_DESKTOP = {"width": 1024, "height": 768}
TABLET = {"width": 768, "height": 1024}
PHONE = {"width": 390, "height": 844}

# Every visible element that overflows the viewport on the right (the page must not scroll
# sideways) and every table container that would need its own scroll bar.
OVERFLOW = """() => {
  const width = document.documentElement.clientWidth;
  const out = [];
  const page = document.documentElement.scrollWidth;
  if (page > width) out.push(`page ${page} > ${width}`);
  for (const e of document.querySelectorAll("body *")) {
    const r = e.getBoundingClientRect();
    if (r.width === 0 || r.height === 0 || e.closest("[hidden]")) continue;
    if (r.right > width + 0.5) out.push(`${e.tagName}#${e.id}.${e.className} right ${r.right}`);
  }
  for (const w of document.querySelectorAll(".table-wrap")) {
    if (w.offsetParent && w.scrollWidth > w.clientWidth + 1) {
      out.push(`table scrolls: ${w.querySelector("table").id}`);
    }
  }
  return out;
}"""


@pytest.mark.parametrize("viewport", [DESKTOP, TABLET], ids=["1280x800", "768x1024"])
def test_nothing_overflows_sideways(
    page, open_client, done_mal03, failed_pcv101, artifacts, viewport
):
    page.set_viewport_size(viewport)
    size = f"{viewport['width']}x{viewport['height']}"
    open_client()
    assert page.evaluate(OVERFLOW) == []
    page.screenshot(path=artifacts / f"form-{size}.png")
    open_client(done_mal03["id"])
    expect(page.locator("#curve-box")).to_be_visible()
    page.screenshot(path=artifacts / f"result-{size}-first-screen.png")
    first = page.locator("#alternatives .alternative").first
    first.locator(".why-not").click()
    expect(first.locator(".why-not-answer strong")).to_be_visible()
    assert page.evaluate(OVERFLOW) == []
    page.screenshot(path=artifacts / f"result-{size}.png", full_page=True)
    open_client(failed_pcv101["id"])
    expect(page.locator("#failure-details h3").first).to_be_visible()
    assert page.evaluate(OVERFLOW) == []
    page.screenshot(path=artifacts / f"failed-{size}.png", full_page=True)
    page.watch.check()


FOCUS = """() => {
  const e = document.activeElement;
  const s = getComputedStyle(e);
  return {
    key: e.id || e.dataset.element || e.dataset.id || e.dataset.group || e.dataset.tag
      || (e.tagName === "SUMMARY" ? `summary:${e.parentElement.id}` : e.tagName.toLowerCase()),
    cls: e.className, tag: e.tagName,
    outline: s.outlineStyle, width: parseFloat(s.outlineWidth),
  };
}"""


@pytest.mark.parametrize("viewport", [DESKTOP, TABLET], ids=["1280x800", "768x1024"])
def test_everything_is_reachable_by_keyboard_with_a_visible_focus(
    page, open_client, done_mal03, viewport
):
    page.set_viewport_size(viewport)
    open_client(done_mal03["id"])
    expect(page.locator("#curve-box")).to_be_visible()
    page.evaluate("() => document.activeElement.blur()")
    stops = []
    for _ in range(120):
        page.keyboard.press("Tab")
        stop = page.evaluate(FOCUS)
        stops.append(stop)
        assert stop["outline"] != "none" and stop["width"] >= 3, f"focus not visible on {stop}"
        if stop["cls"].startswith("secondary why-not") and stop["key"] == "HV130.MV":
            break
    keys = [s["key"] for s in stops]

    def at(key):
        assert key in keys, f"{key} not reached by Tab; stops: {keys}"
        return keys.index(key)

    order = [
        "scenario",
        "summary:scenario-about",
        "param-magnitude",
        "param-ramp_min",
        "param-start_min",
        "knowledge-base",
        "summary:more-options",
        "submit",
        done_mal03["id"],
        "execute",
        "print",
        "export-csv",
        "export-json",
        "trend-tag",
        "proposed",  # the legend's buttons
        "pid",
        "alarm",
        "summary:trend-data",
        "PC130.SV",  # a small multiple's button
    ]
    positions = [at(k) for k in order]
    assert positions == sorted(positions), list(zip(order, positions, strict=True))
    why_not = [s["key"] for s in stops if s["cls"].startswith("secondary why-not")]
    assert why_not == ["PC130.MV", "LC130.SV", "LC130.MV", "HV130.MV"]
    assert keys.index("summary:trend-data") < keys.index("PC130.MV")
    # the first stop is the skip link, and it moves focus to the procedure
    assert stops[0]["cls"] == "skip"
    page.focus(".skip")
    page.keyboard.press("Enter")
    expect(page.locator("#content")).to_be_focused()
    expect(page).to_have_url(re.compile(f"#{re.escape(done_mal03['id'])}$"))

    # keys act: Enter on a why-not button asks the planner
    page.locator("#alternatives .why-not[data-element='LC130.SV']").focus()
    page.keyboard.press("Enter")
    answer = "#alternatives .alternative[data-element='LC130.SV'] .why-not-answer strong"
    expect(page.locator(answer)).to_be_visible()
    page.watch.check()


# Text smaller than 15 px, or with a contrast under 4.5:1 against what is behind it (WCAG AA;
# the palette aims at 7:1), on every visible element that holds text.
READABILITY = """() => {
  const rgb = (c) => {
    const m = c.match(/rgba?\\(([^)]+)\\)/);
    if (!m) return null;
    const p = m[1].split(/[ ,\\/]+/).filter(Boolean).map(Number);
    return { c: p.slice(0, 3), a: p.length > 3 ? p[3] : 1 };
  };
  const lum = (c) => {
    const lin = (x) => (x <= 0.03928 ? x / 12.92 : ((x + 0.055) / 1.055) ** 2.4);
    const v = c.map((x) => lin(x / 255));
    return 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2];
  };
  const background = (e) => {
    for (let n = e; n; n = n.parentElement) {
      const b = rgb(getComputedStyle(n).backgroundColor);
      if (b && b.a > 0.5) return b.c;
    }
    return [255, 255, 255];
  };
  const bad = [];
  let smallest = 99;
  let lowest = 99;
  for (const e of document.querySelectorAll("body *")) {
    if (e.closest("[hidden]") || e.closest(".skip") || e.disabled) continue;
    if (!e.getClientRects().length) continue;
    const own = [...e.childNodes].filter((n) => n.nodeType === 3).map((n) => n.textContent);
    const text = own.join("").trim();
    if (!text) continue;
    const s = getComputedStyle(e);
    if (s.visibility === "hidden" || s.display === "none") continue;
    const size = parseFloat(s.fontSize);
    const [hi, lo] = [lum(rgb(s.color).c), lum(background(e))].sort((a, b) => b - a);
    const ratio = (hi + 0.05) / (lo + 0.05);
    smallest = Math.min(smallest, size);
    lowest = Math.min(lowest, ratio);
    if (size < 15 || ratio < 4.5) {
      const what = `${e.tagName}.${e.className} "${text.slice(0, 30)}"`;
      bad.push(`${what} ${size}px ${ratio.toFixed(1)}:1`);
    }
  }
  return { bad, smallest, lowest };
}"""

# Chart text: the defaults the client sets, no smaller size in a chart's own options, and the
# size Chart.js resolves for the y ticks.
CHART_TEXT = """sel => {
  const c = Chart.getChart(document.querySelector(sel));
  const sizes = [];
  const walk = (o) => { for (const [k, v] of Object.entries(o || {})) {
    if (k === "size" && typeof v === "number") sizes.push(v);
    else if (v && typeof v === "object") walk(v); } };
  walk(c.config.options);
  return {
    base: Chart.defaults.font.size, color: Chart.defaults.color, own: sizes,
    tick: c.scales.y._resolveTickFontOptions(0).size, tickColor: c.scales.y.options.ticks.color,
  };
}"""


def test_text_is_large_and_dark_enough_for_a_control_room(
    page, open_client, done_mal03, failed_pcv101
):
    for pid in (done_mal03["id"], failed_pcv101["id"]):
        open_client(pid)
        expect(page.locator("#progress-text")).not_to_be_empty()
        page.locator("details").evaluate_all("ds => ds.forEach(d => { d.open = true; })")
        expect(page.locator("details:not([open])")).to_have_count(0)
        found = page.evaluate(READABILITY)
        assert found["bad"] == [], found
    open_client(done_mal03["id"])
    expect(page.locator("#curve-box")).to_be_visible()
    for chart in ("#trend-chart", "#curve-chart"):
        text = page.evaluate(CHART_TEXT, chart)
        assert min(text["base"], text["tick"], *text["own"]) >= 15, text
        assert text["tickColor"] == text["color"] == "#111418", text
    page.watch.check()


# Every landmark of the page with its role and its label(s): one label per landmark, unique.
LANDMARKS = """() => {
  const roles = { HEADER: "banner", MAIN: "main", NAV: "navigation", ASIDE: "complementary",
    FORM: "form", SECTION: "region", FOOTER: "contentinfo" };
  const out = [];
  const landmark = ["banner", "main", "navigation", "complementary", "form", "region",
    "contentinfo", "search"];
  const tags = "header, main, nav, aside, form, section, footer, [role]";
  for (const e of document.querySelectorAll(tags)) {
    const role = e.getAttribute("role") || roles[e.tagName];
    const labels = ["aria-label", "aria-labelledby"].filter((a) => e.hasAttribute(a));
    const name = e.getAttribute("aria-label")
      || (e.getAttribute("aria-labelledby") || "").split(" ")
        .map((id) => document.getElementById(id)?.textContent).join(" ");
    // a section or form is a landmark only with a name
    if ((role === "region" || role === "form") && !name) continue;
    if (!landmark.includes(role)) continue;
    out.push({ role, labels: labels.length, name: name.trim() });
  }
  return { landmarks: out, alerts: document.querySelectorAll("[role=alert]").length };
}"""


# The client's viewport box of an element: inside the first screen (a pixel of rounding allowed).
def on_first_screen(page, selector, viewport):
    box = page.locator(selector).bounding_box()
    assert box is not None, selector
    inside = box["y"] >= -1 and box["y"] + box["height"] <= viewport["height"] + 1
    assert inside and box["x"] >= -1 and box["x"] + box["width"] <= viewport["width"] + 1, (
        selector,
        box,
    )


@pytest.mark.parametrize(
    "viewport", [DESKTOP, SMALL_DESKTOP, PHONE], ids=["1280x800", "1024x768", "390x844"]
)
def test_the_first_screen_holds_the_button_then_the_action_and_the_first_step(
    page, open_client, done_mal03, artifacts, viewport
):
    page.set_viewport_size(viewport)
    size = f"{viewport['width']}x{viewport['height']}"
    if viewport is not PHONE:
        # the form fits: Synthesize is on the first screen at load
        open_client()
        on_first_screen(page, "#submit", viewport)
        found = page.evaluate(LANDMARKS)
        assert found["alerts"] == 0, found  # nothing shouts while nothing is wrong
        names = [(m["role"], m["name"]) for m in found["landmarks"]]
        assert all(m["labels"] <= 1 for m in found["landmarks"]), found
        assert len(names) == len(set(names)), names
        assert ("region", "Selected procedure") in names and ("form", "New procedure") in names
    # a deep link to a finished result: scrolled to it once drawn, the action card and the
    # first step (its time and value) on the first screen
    open_client(done_mal03["id"])
    card = page.get_by_test_id("action-card")
    expect(card).to_contain_text("First step")
    on_first_screen(page, "[data-testid=action-card]", viewport)
    on_first_screen(page, "[data-testid=procedure-steps] #steps tbody tr:first-child", viewport)
    page.screenshot(path=artifacts / f"result-{size}-first-screen.png")
    if viewport is PHONE:
        # nothing scrolls sideways, and the KPI table shows every column (one card per run)
        assert page.evaluate(OVERFLOW) == []
        cells = page.locator("#kpis tbody tr[data-run=pid] > *")
        expect(cells).to_have_count(5)
        for i in range(5):
            box = cells.nth(i).bounding_box()
            assert box and box["width"] > 0 and box["x"] + box["width"] <= viewport["width"], i
        labels = cells.evaluate_all("cs => cs.map(c => getComputedStyle(c, '::before').content)")
        assert labels == [
            '"Run"',
            '"Reward"',
            '"Settles at"',
            '"Peak deviation"',
            '"Limit margin"',
        ], labels
    page.watch.check()
