"""`opsynth simulate` and `opsynth scenarios`, through the real console entry point."""

import json

import pytest

from opsynth.service.cli import main


def test_simulate_json_follows_the_contract(capsys):
    code = main(["simulate", "--scenario", "mal03", "--param", "magnitude=1.2", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["t_min"] == [float(k) for k in range(31)]
    assert len(out["signals"]["PC130.PV"]) == 31
    assert len(out["reward"]["per_step"]) == 30
    assert out["reward"]["total"] == pytest.approx(sum(out["reward"]["per_step"]))
    assert out["reward"]["total"] < 5.0
    assert out["scenario"] == {
        "name": "mal03",
        "params": {"magnitude": 1.2, "ramp_min": 0.0, "start_min": 0.0},
    }


def test_simulate_table_is_readable(capsys):
    assert main(["simulate", "--scenario", "steam_loss", "--minutes", "5"]) == 0
    out = capsys.readouterr().out
    assert "PC130.PV [MPaG]" in out and "cumulative seed reward" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--scenario", "nope"], "unknown scenario 'nope'; valid scenarios: mal03"),
        (["--scenario", "mal03", "--param", "magnitude=2"], "'magnitude' = 2 is outside"),
        (["--scenario", "mal03", "--param", "magnitude"], "--param 'magnitude': expected"),
        (["--scenario", "mal03", "--minutes", "0"], "--minutes 0: must be between"),
    ],
)
def test_bad_input_is_one_clear_line(capsys, argv, message):
    assert main(["simulate", *argv, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert message in captured.err
    assert "Traceback" not in captured.err


def test_scenarios_json_lists_parameters_and_ranges(capsys):
    assert main(["scenarios", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    mal03 = next(s for s in out if s["name"] == "mal03")
    assert {p["name"]: (p["min"], p["max"]) for p in mal03["params"]} == {
        "magnitude": (0.9, 1.2),
        "ramp_min": (0.0, 30.0),
        "start_min": (0.0, 60.0),
    }
    assert main(["scenarios"]) == 0
    assert "pcv101_stuck" in capsys.readouterr().out


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.startswith("opsynth 0.")
