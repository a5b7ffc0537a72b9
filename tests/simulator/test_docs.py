"""docs/simulator.md stays true to the code: its parameter table is the dataclass's."""

from pathlib import Path

from opsynth.simulator import FeedSectionParams

DOC = Path(__file__).resolve().parents[2] / "docs" / "simulator.md"


def test_every_parameter_is_documented_with_its_value_unit_and_source():
    text = DOC.read_text()
    rows = {
        line.split("|")[1].strip().strip("`"): line
        for line in text.splitlines()
        if line.startswith("| `")
    }
    for p in FeedSectionParams.describe():
        assert p["name"] in rows, p["name"]
        row = rows[p["name"]]
        assert p["unit"] in row and p["source"] in row, p["name"]
        value = p["value"]
        shown = f"Kc {value.kc:g}" if hasattr(value, "kc") else str(value)
        assert shown in row, p["name"]
