"""`opsynth plant check`: the steady state against the published reference, exit codes."""

import json

import pytest

from opsynth.service.cli import main


def _json(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    return (
        code,
        json.loads(captured.out) if captured.out.strip().startswith("{") else None,
        captured,
    )


def test_vam_plant_matches_appendix_3(capsys):
    code, out, _ = _json(capsys, ["plant", "check", "vam-plant", "--json"])
    assert code == 0
    assert out["passed"] is True and out["failed"] == []
    assert out["n_measurements"] == 43 == len(out["measurements"])
    rows = {m["tag"]: m for m in out["measurements"]}
    assert rows["PC131.PV"]["source"] == 128.0  # App. 3, vaporizer pressure
    assert rows["FI190.PV"]["ours"] == pytest.approx(16.529, rel=1e-3)  # gas recycle flow
    # only the one-digit bottoms VAc (1e-5) is judged on its span
    assert [m["tag"] for m in out["measurements"] if m["basis"] == "span"] == ["AI200.VAc"]
    assert out["max_error_pct"] == max(abs(m["error_pct"]) for m in out["measurements"])
    assert 0.01 < out["max_error_pct"] < 0.5


def test_a_tight_tolerance_fails_with_exit_code_1(capsys):
    code, out, _ = _json(capsys, ["plant", "check", "vam-plant", "--json", "--tolerance", "0.01"])
    assert code == 1
    assert out["passed"] is False
    assert "FI190.PV" in out["failed"] and "AI190.H2O" in out["failed"]
    assert all(m["passed"] == (abs(m["error_pct"]) <= 0.01) for m in out["measurements"])


def test_text_output_names_the_worst_measurement(capsys):
    assert main(["plant", "check", "vam-plant"]) == 0
    text = capsys.readouterr().out
    assert "AI190.H2O" in text.splitlines()[-1] and "all pass" in text
    assert len([ln for ln in text.splitlines() if ln.rstrip().endswith(" ok")]) == 43


def test_feed_section_against_its_signal_normals(capsys):
    code, out, _ = _json(capsys, ["plant", "check", "vam-feed-section", "--json", "--settle", "2"])
    assert code == 0, out
    assert {m["tag"] for m in out["measurements"]} >= {"PC130.PV", "LC130.PV", "TI130.PV"}
    assert "after 2 min" in out["ours"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["plant", "check", "no-such-plant"], "unknown plant"),
        (["plant", "check", "vam-plant", "--settle", "-1"], "--settle"),
        (["plant", "check", "vam-plant", "--tolerance", "0"], "--tolerance"),
        (["plant", "check", "vam-plant", "--hours", "0"], "--hours 0.0: must be"),
        (["plant", "check", "vam-feed-section", "--hours", "1"], "--hours: only vam-plant"),
    ],
)
def test_bad_input_is_a_one_line_error(capsys, argv, message):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_vam_plant_after_settling_closed_loop(capsys):
    """The running plant's readings (display units, converted back) after 5 min closed loop."""
    code, out, _ = _json(capsys, ["plant", "check", "vam-plant", "--json", "--settle", "5"])
    assert code == 0, out["failed"]
    assert "after 5 min" in out["ours"]
    rows = {m["tag"]: m for m in out["measurements"]}
    assert rows["PC131.PV"]["ours"] == pytest.approx(128.0, rel=2e-3)  # psia, not MPaG
    assert rows["AI140.O2"]["ours"] == pytest.approx(0.075, rel=5e-3)  # fraction, not mol%


def test_hours_add_the_closed_loop_drift_check(capsys):
    """``--hours``: the run without malfunction (6 min here; 24 h is the benchmark) under
    ``closed_loop``, each loop against its band; the text output says so too."""
    code, out, _ = _json(capsys, ["plant", "check", "vam-plant", "--json", "--hours", "0.1"])
    assert code == 0 and out["passed"] is True
    loop = out["closed_loop"]
    assert loop["hours"] == 0.1 and loop["samples"] == 2 and loop["passed"] is True
    assert {r["kind"] for r in loop["loops"]} == {"PI", "P", "PI sampled"}
    assert all(r["max_error_pct"] <= r["band_pct"] for r in loop["loops"])
    assert main(["plant", "check", "vam-plant", "--hours", "0.1"]) == 0
    assert "closed loop, 0.1 h without malfunction" in capsys.readouterr().out
