"""The request form: every scenario with its parameters bounded by their ranges, the knowledge
base, and the server's 422 messages shown next to the field they name."""

import urllib.request

import pytest


def test_the_page_and_everything_it_loads_come_from_opsynth(page, service, open_client):
    with urllib.request.urlopen(f"{service.url}/", timeout=10) as r:
        csp = r.headers["Content-Security-Policy"]
    assert "default-src 'self'" in csp
    open_client()
    assert page.evaluate("typeof Chart === 'function' && Chart.version.startsWith('4.')")
    assert page.locator("#notice").is_hidden()
    page.watch.check()  # no script error, no CSP refusal, no request to another host


def test_every_scenario_has_its_parameters_bounded_by_their_ranges(page, service, open_client):
    scenarios = service.get("/scenarios")
    open_client()
    options = page.locator("#scenario option")
    assert options.evaluate_all("os => os.map(o => o.value)") == [s["name"] for s in scenarios]
    for sc in scenarios:
        page.select_option("#scenario", sc["name"])
        inputs = page.locator("[data-param]")
        assert inputs.count() == len(sc["params"])
        for p in sc["params"]:
            field = page.locator(f"#param-{p['name']}")
            assert float(field.get_attribute("min")) == p["min"]
            assert float(field.get_attribute("max")) == p["max"]
            assert float(field.input_value()) == p["default"]
            label = page.locator(f"label[for='param-{p['name']}']").inner_text()
            assert p["name"] in label and p["unit"] in label
        assert page.locator("#scenario-description").inner_text() == sc["description"]
    kbs = service.get("/knowledge-bases")
    assert page.locator("#knowledge-base").input_value() == kbs[0]["id"]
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
    error = page.locator(f"#error-{field[1:]}")
    error.wait_for(state="visible")
    assert error.inner_text() == expected
    assert page.locator(field).get_attribute("aria-invalid") == "true"
    assert page.evaluate("document.activeElement.id") == field[1:]
    assert page.locator("#error-form").is_hidden()  # nothing left over without a field
    assert len(service.get("/procedures")) == before
    if field == "#param-magnitude":
        page.locator(".side").screenshot(path=artifacts / "form-bad-magnitude.png")
    # another scenario: the messages go with the old form
    page.select_option("#scenario", "pcv101_stuck")
    assert page.locator(".field-error:visible").count() == 0
    page.watch.check(allow_http_errors=True)


def test_an_unknown_knowledge_base_is_shown_next_to_its_select(page, open_client):
    open_client()
    # a knowledge base that vanished between loading the page and submitting
    page.evaluate(
        "() => { const o = document.createElement('option'); o.value = 'gone'; o.text = 'gone';"
        " document.querySelector('#knowledge-base').append(o); }"
    )
    page.select_option("#knowledge-base", "gone")
    page.click("#submit")
    error = page.locator("#error-knowledge-base")
    error.wait_for(state="visible")
    assert "unknown knowledge base 'gone'" in error.inner_text()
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
    page.wait_for_function("document.querySelector('#error-form').textContent.length > 0")
    scenario = next(s for s in service.get("/scenarios") if s["name"] == "mal03")
    assert sent[0]["training"]["ranges"] == {
        p["name"]: [p["min"], p["max"]] for p in scenario["params"]
    }
    assert sent[0]["training"]["timesteps"] == 200000  # the default budget, early-stopped
