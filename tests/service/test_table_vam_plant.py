"""The whole-plant table's own code (benchmarks/table_vam_plant.py): a row from a recorded job,
its markdown line, and a partial rerun merged into the table. No service is started."""

import json
from pathlib import Path

from opsynth.benchmarks import table_vam_plant as table


def _body(status="done", manipulations=None, kpis=None, error=None, plan=True):
    return {
        "id": "p-1",
        "status": status,
        "plan": None
        if not plan
        else {
            "status": "planned" if manipulations else "satisfied",
            "manipulations": manipulations or [],
            "diagnosis": [{"rank": 1, "malfunctions": ["from_plan"]}],
        },
        "procedure": {"steps": [{}, {}, {}], "note": "", "default_variant": "full"}
        if status == "done"
        else None,
        "kpis": kpis,
        "error": error,
    }


KPIS = {
    "proposed": {"reward": 13.4361, "settle_min": 12},
    "oracle": {"reward": 17.2712, "settle_min": 8},
    "pid": {"reward": 11.2339, "settle_min": None},
}
MOVES = [
    {"element": "PC130", "action": "switch_mode", "mode": "MAN", "direction": None},
    {"element": "PC130.MV", "action": "move", "mode": None, "direction": "down"},
    {"element": "FC130.SV", "action": "move", "mode": None, "direction": "up"},
]
EXPLANATION = {"diagnosis": [{"rank": 1, "malfunctions": ["vaporizer_level_up", "x"]}]}


def test_a_recorded_job_becomes_its_row_and_markdown_line():
    row = table.row_from(
        "vaporizer_liquid_up", "LC200.PV", _body("done", MOVES, KPIS), EXPLANATION, 83.26
    )
    assert row["elements"] == "PC130 → MAN, PC130.MV down, FC130.SV up"
    assert row["diagnosis"] == "vaporizer_level_up + x"  # the explanation's, before the plan's
    assert row["reward"] == {"ppo": 13.44, "oracle": 17.27, "pid": 11.23}
    assert row["settle_min"] == {"ppo": 12, "pid": None}
    assert (row["steps"], row["wall_s"], row["comparisons_s"]) == (3, 83.3, None)
    assert table.markdown_row(row) == (
        "| vaporizer_liquid_up | LC200.PV | vaporizer_level_up + x | PC130 → MAN, PC130.MV down, "
        "FC130.SV up | full, 3 actions | 13.44 / 17.27 / 11.23 | – | 12 / not settled | 83.3 |"
    )
    # answered first: the seconds to the answer, then to its oracle
    body = _body("done", MOVES, KPIS)
    body["procedure"]["variants"] = [
        {"name": "full", "actions": 3, "kpis": {"reward": 13.4361}},
        {"name": "oracle", "actions": 7, "kpis": {"reward": 17.0049}},
    ]
    first = table.row_from("mal03", "PC130.PV", body, {}, 61.04, 300.0)
    assert (first["wall_s"], first["comparisons_s"]) == (61.0, 300.0)
    assert first["oracle_steps"] == {"reward": 17.0, "actions": 7}
    assert table.markdown_row(first).endswith("| 17 (7 actions) | 12 / not settled | 61 / 300 |")


def test_no_move_and_no_plan_are_named_with_the_reason():
    held = table.row_from("normal", "PC130.PV", _body("done", [], KPIS), None, 5.0)
    assert held["elements"] == "none: PID holds"
    assert held["diagnosis"] == "from_plan"
    failed = table.row_from(
        "pcv101_stuck",
        "PC130.PV",
        _body("failed", error="no plan: PCV101 | stuck", plan=False),
        {},
        2.0,
    )
    assert failed["elements"] == "no plan: PCV101 | stuck"
    assert failed["reward"] == {"ppo": None, "oracle": None, "pid": None}
    line = table.markdown_row(failed)
    assert "PCV101 \\| stuck" in line and "– / – / –" in line and line.count(" | ") == 8
    assert line.endswith("| – | – / – / – | – | – | 2 |")
    long = {**failed, "elements": "no plan: " + "x" * 200}
    assert len(table.markdown_row(long)) < 200 and "…" in table.markdown_row(long)
    broke = table.row_from(
        "mal03", "PC130.PV", _body("failed", MOVES[1:], error="internal"), {}, 1.0
    )
    assert broke["elements"] == "PC130.MV down, FC130.SV up (job failed: internal)"


def test_a_partial_rerun_replaces_its_rows_and_keeps_the_others_in_order():
    def row(name, reward):
        return {"scenario": name, "reward": {"ppo": reward}}

    old = {"budget": {"timesteps": 960}, "rows": [row("a", 1.0), row("b", 2.0), row("c", 3.0)]}
    new = {"budget": {"timesteps": 1920}, "rows": [row("b", 20.0), row("d", 4.0)]}
    merged = table.merge(old, new)
    assert [(r["scenario"], r["reward"]["ppo"]) for r in merged["rows"]] == [
        ("a", 1.0),
        ("b", 20.0),
        ("c", 3.0),
        ("d", 4.0),
    ]
    # the table's budget stays; the rerun's is listed with the rows it ran
    assert merged["budget"] == {
        "timesteps": 960,
        "reruns": [{"timesteps": 1920, "rows": ["b", "d"]}],
    }
    again = table.merge(merged, {"budget": {"timesteps": 64}, "rows": [row("a", 9.0)]})
    assert [r["rows"] for r in again["budget"]["reruns"]] == [["b", "d"], ["a"]]
    assert table.merge(None, new) == new
    json.dumps(merged)  # still the JSON the file holds


def test_the_readme_table_is_the_recorded_json():
    root = Path(__file__).resolve().parents[2]
    recorded = json.loads((root / "docs" / "vam-plant-table.json").read_text())
    readme = (root / "README.md").read_text()
    section = readme[readme.index("## Whole plant, end to end") :]
    assert table.markdown(recorded) in section  # regenerate: --from-json --markdown
    assert {r["status"] for r in recorded["rows"]} == {"done"}
