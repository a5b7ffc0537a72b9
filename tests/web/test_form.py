"""The request form: every scenario with its parameters bounded by their ranges, the knowledge
base, and the server's 422 messages shown next to the field they name."""

import re
import urllib.request

import pytest
from playwright.sync_api import Route, expect


def test_the_page_and_everything_it_loads_come_from_opsynth(page, service, open_client):
    with urllib.request.urlopen(f"{service.url}/", timeout=10) as r:
        csp = r.headers["Content-Security-Policy"]
    assert "default-src 'self'" in csp
    open_client()
    # data-ready is set after the charts were set up: Chart.js ran under the CSP
    assert page.evaluate("() => typeof Chart === 'function' && Chart.version.startsWith('4.')")
    expect(page.locator("#notice")).to_be_hidden()
    page.watch.check()  # no script error, no CSP refusal, no request to another host


def test_every_scenario_has_its_parameters_bounded_by_their_ranges(page, service, open_client):
    scenarios = service.get("/scenarios")
    open_client()
    options = page.locator("#scenario option")
    expect(options).to_have_count(len(scenarios))
    assert [o.get_attribute("value") for o in options.all()] == [s["name"] for s in scenarios]
    for sc in scenarios:
        page.select_option("#scenario", sc["name"])
        # the description and the fields are drawn together: once one shows, both do
        expect(page.locator("#scenario-description")).to_have_text(sc["description"])
        expect(page.locator("[data-param]")).to_have_count(len(sc["params"]))
        for p in sc["params"]:
            field = page.locator(f"#param-{p['name']}")
            assert float(field.get_attribute("min")) == p["min"]
            assert float(field.get_attribute("max")) == p["max"]
            assert float(field.input_value()) == p["default"]
            label = page.locator(f"label[for='param-{p['name']}']").inner_text()
            assert p["name"] in label and p["unit"] in label
    kbs = service.get("/knowledge-bases")
    expect(page.locator("#knowledge-base")).to_have_value(kbs[0]["id"])
    # when training stops is said above the button (the fields are under "More options")
    expect(page.locator("#budget-summary")).to_have_text(
        "Training stops at 200,000 steps or 60 s, whichever first."
    )
    page.click("#more-options summary")
    page.fill("#wall-time", "120")
    expect(page.locator("#budget-summary")).to_contain_text("or 120 s")
    page.watch.check()


def server_messages(service, body):
    status, answer = service.post("/synthesize", body)
    assert status == 422
    return [d["msg"].removeprefix("Value error, ") for d in answer["detail"]]


@pytest.mark.parametrize(
    ("fill", "field", "body"),
    [
        (
            {"#param-magnitude": "2.0"},
            "#param-magnitude",
            {"scenario": {"name": "mal03", "params": {"magnitude": 2.0, "ramp_min": 0}}},
        ),
        (
            {"#param-start_min": "61"},
            "#param-start_min",
            {"scenario": {"name": "mal03", "params": {"start_min": 61}}},
        ),
        (
            {"#param-ramp_min": ""},
            "#param-ramp_min",
            {"scenario": {"name": "mal03", "params": {"ramp_min": None}}},
        ),
        (
            {"#timesteps": "10"},
            "#timesteps",
            {"scenario": {"name": "mal03"}, "training": {"timesteps": 10}},
        ),
        ({"#seed": "-1"}, "#seed", {"scenario": {"name": "mal03"}, "training": {"seed": -1}}),
        (
            {"#candidates": "9"},
            "#candidates",
            {"scenario": {"name": "mal03"}, "training": {"candidates": 9}},
        ),
    ],
    ids=["magnitude", "start_min", "empty-ramp", "timesteps", "seed", "candidates"],
)
def test_a_bad_value_shows_the_servers_message_next_to_its_field(
    page, service, open_client, artifacts, fill, field, body
):
    expected = server_messages(service, body)[0]
    open_client()
    before = len(service.get("/procedures"))
    page.click("#more-options summary")
    for selector, value in fill.items():
        page.fill(selector, value)
    page.click("#submit")
    expect(page.locator(f"#error-{field[1:]}")).to_have_text(expected)
    expect(page.locator(field)).to_have_attribute("aria-invalid", "true")
    expect(page.locator(field)).to_be_focused()
    expect(page.locator("#error-form")).to_be_hidden()  # nothing left over without a field
    # the answer came back (the button is enabled again) and nothing was stored
    expect(page.locator("#submit")).to_be_enabled()
    assert len(service.get("/procedures")) == before
    if field == "#param-magnitude":
        page.locator(".side").screenshot(path=artifacts / "form-bad-magnitude.png")
    # another scenario: the messages go with the old form
    page.select_option("#scenario", "pcv101_stuck")
    expect(page.locator(".field-error:visible")).to_have_count(0)
    page.watch.check(allow_http_errors=True)


def test_every_invalid_parameter_is_reported_at_once(page, service, open_client):
    # the server names the first parameter out of range; the client checks the others
    expected = server_messages(
        service, {"scenario": {"name": "mal03", "params": {"magnitude": 2.0, "start_min": 61}}}
    )
    assert len(expected) == 1 and "'magnitude'" in expected[0]
    open_client()
    page.fill("#param-magnitude", "2.0")
    page.fill("#param-start_min", "61")
    page.click("#submit")
    expect(page.locator("#error-param-magnitude")).to_have_text(expected[0])
    expect(page.locator("#error-param-start_min")).to_have_text(
        "parameter 'start_min' = 61 is outside its range 0..60 min"
    )
    for field in ("#param-magnitude", "#param-start_min"):
        expect(page.locator(field)).to_have_attribute("aria-invalid", "true")
    expect(page.locator("#param-magnitude")).to_be_focused()
    expect(page.locator("#error-param-ramp_min")).to_be_hidden()
    page.watch.check(allow_http_errors=True)


def test_an_unknown_knowledge_base_is_shown_next_to_its_select(page, service, open_client):
    # a knowledge base that vanished between loading the page and submitting: the page is
    # told of one more base than the service has
    def with_gone(route: Route) -> None:
        response = route.fetch()
        route.fulfill(response=response, json=[*response.json(), {"id": "gone", "title": "gone"}])

    page.route(f"{service.url}/knowledge-bases", with_gone)
    open_client()
    page.select_option("#knowledge-base", "gone")
    page.click("#submit")
    error = page.locator("#error-knowledge-base")
    expect(error).to_contain_text("unknown knowledge base 'gone'")
    expect(page.locator("#knowledge-base")).to_have_attribute("aria-invalid", "true")
    page.watch.check(allow_http_errors=True)


def test_the_family_option_asks_for_the_scenarios_whole_ranges(page, service, open_client):
    open_client()
    sent = []
    page.route(
        "**/synthesize", lambda route: (sent.append(route.request.post_data_json), route.abort())
    )
    page.click("#more-options summary")
    page.check("#family")
    page.click("#submit")
    # the aborted request is reported on the form: by then it has been sent
    expect(page.locator("#error-form")).to_have_text(re.compile(r"^Cannot send: "))
    assert len(sent) == 1
    scenario = next(s for s in service.get("/scenarios") if s["name"] == "mal03")
    assert sent[0]["training"]["ranges"] == {
        p["name"]: [p["min"], p["max"]] for p in scenario["params"]
    }
    assert sent[0]["training"]["timesteps"] == 200000  # the default budget, early-stopped
    assert sent[0]["training"]["wall_time_s"] == 60  # and the time limit, as the form shows it
