"""`opsynth synthesize`: the service's pipeline in-process, JSON shape, progress, bad input."""

import json

import pytest

from opsynth.service.cli import main


def test_json_output_mirrors_the_procedure_resource(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("OPSYNTH_DATA_DIR", str(tmp_path))
    code = main([
        "synthesize", "--scenario", "mal03", "--param", "magnitude=1.2", "--timesteps", "256",
        "--seed", "1", "--run-dir", str(tmp_path / "run"), "--json", "--stop-at", "0",
    ])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    out = json.loads(captured.out)
    assert {"id", "status", "plan", "procedure", "kpis", "explanation", "error"} <= set(out)
    assert out["status"] == "done" and out["error"] is None
    assert out["plan"]["diagnosis"][0]["malfunctions"] == ["mal03"]  # the planner's choice
    assert [m["element"] for m in out["plan"]["manipulations"]] == ["PC130.SV"]
    assert out["procedure"]["elements"][0]["tag"] == "PC130.SV"
    # no stop near the oracle: the answer came first and the CLI added the oracle after it
    assert set(out["kpis"]) == {"proposed", "pid", "oracle"} and out["comparisons"] == "done"
    assert out["kpis"]["oracle"]["reward"] > 28
    assert all(v["of_oracle"] is not None for v in out["procedure"]["variants"])
    for step in out["procedure"]["steps"]:
        assert {"t_min", "element", "value", "change"} <= set(step)
    assert "planning" in captured.err and "training" in captured.err  # stages and the bar
    assert (tmp_path / "run" / "run" / "model.zip").is_file()


def test_unsatisfiable_request_prints_the_reason(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("OPSYNTH_DATA_DIR", str(tmp_path))
    code = main(["synthesize", "--scenario", "pcv101_stuck", "--no-progress"])
    assert code == 1
    assert "no procedure: no plan:" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--scenario", "mal99"], "--scenario/--param: unknown scenario 'mal99'"),
        (["--scenario", "mal03", "--param", "magnitude"], "--param 'magnitude'"),
        (["--scenario", "mal03", "--param", "magnitude=2"], "outside its range"),
        (["--scenario", "mal03", "--timesteps", "0"], "--timesteps: Input should be greater"),
        (["--scenario", "mal03", "--stop-at", "2"], "--stop-at: Input should be less"),
        (["--scenario", "mal03", "--kb", "../x"], "--kb: knowledge_base must be the id"),
    ],
)
def test_bad_input_is_one_line_naming_the_option(capsys, argv, message):
    assert main(["synthesize", *argv, "--json"]) == 2
    captured = capsys.readouterr()
    assert message in captured.err and "Traceback" not in captured.err
    assert captured.out == ""


def test_a_non_numeric_parameter_is_named(capsys):
    assert main(["synthesize", "--scenario", "mal03", "--param", "magnitude=abc"]) == 2
    assert "--param magnitude: Input should be a valid number" in capsys.readouterr().err


def test_range_option_trains_a_family_policy(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("OPSYNTH_DATA_DIR", str(tmp_path))
    # the family of test_pipeline_training.py's policy test: in one run (one oracle cache) the
    # second of the two replays the first one's oracle
    code = main([
        "synthesize", "--scenario", "mal03", "--param", "magnitude=1.1", "--param", "ramp_min=5",
        "--range", "magnitude=1.0:1.2", "--range", "ramp_min=0:10", "--timesteps", "256",
        "--no-progress", "--json",
    ])  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    ranges = {"magnitude": [1.0, 1.2], "ramp_min": [0.0, 10.0]}
    assert code == 0 and out["request"]["training"]["ranges"] == ranges
    assert out["training"]["timesteps"] >= 256


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--range", "magnitude=1.0"], "--range magnitude=1.0: expected NAME=LO:HI"),
        (["--range", "magnitude=1.0:1.1"], "--range: training.ranges: magnitude = 1.2"),
        (["--candidates", "9"], "--candidates: Input should be less than or equal to 4"),
    ],
)
def test_bad_family_options_name_the_option(capsys, argv, message):
    assert main(["synthesize", "--scenario", "mal03", *argv]) == 2
    assert message in capsys.readouterr().err


def test_plant_option_reaches_the_request():
    """``--plant`` becomes the request's ``plant`` (no training: the request object only);
    without it the request leaves the plant to the knowledge base's pairing."""
    from opsynth.service.cli import build_parser
    from opsynth.service.cli.synthesize import _request

    def request(*argv):
        return _request(build_parser(["synthesize"]).parse_args(["synthesize", *argv]))

    req = request("--scenario", "mal03", "--kb", "vam-plant", "--plant", "vam-plant")
    assert req["plant"] == "vam-plant" and req["knowledge_base"] == "vam-plant"
    assert request("--scenario", "mal03")["plant"] is None


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--plant", "nope"], "--plant: unknown plant 'nope'; known plants: vam-feed-section"),
        (["--plant", "vam-plant"], "--plant: knowledge base 'vam-feed' is for plant"),
    ],
)
def test_a_bad_plant_is_one_line_naming_the_option(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.setenv("OPSYNTH_DATA_DIR", str(tmp_path))
    assert main(["synthesize", "--scenario", "mal03", *argv, "--json"]) == 2
    captured = capsys.readouterr()
    assert message in captured.err and "Traceback" not in captured.err
    assert captured.out == "" and not (tmp_path / "runs").exists()  # failed before any run
