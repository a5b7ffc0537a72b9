"""``opsynth plan``: JSON contract, readable output, one-line errors with exit code 2."""

from __future__ import annotations

import argparse
import json

import pytest

from opsynth.service.cli import plan as plan_cli
from opsynth.service.cli.common import CliError


def cli(argv: list[str]) -> int:
    """The plan command as service.cli.main runs it (registered into a fresh parser)."""
    parser = argparse.ArgumentParser(prog="opsynth")
    sub = parser.add_subparsers(dest="command", required=True)
    plan_cli.register(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except CliError as exc:
        print(f"opsynth {args.command}: error: {exc}", file=__import__("sys").stderr)
        return 2


SEED_ARGS = [
    "plan",
    "--kb",
    "vam-feed",
    "--observe",
    "FI101.PV=up",
    "--observe",
    "PC130.PV=up",
    "--goal",
    "PC130.PV=normal",
]


def test_design_contract_json(capsys) -> None:
    assert cli([*SEED_ARGS, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["diagnosis"][0]["malfunctions"] == ["mal03"]
    assert data["diagnosis"][0]["causes"][0]["explains"][0]["rules"]
    step = data["manipulations"][0]
    assert (step["element"], step["direction"]) == ("PC130.SV", "down")
    assert step["because"][0]["citations"][0].keys() >= {"document", "section", "excerpt"}
    assert {a["element"] for a in data["alternatives"]} >= {"PC130.MV", "LC130.SV", "HV130.MV"}
    assert all(a["rejected_because"] for a in data["alternatives"])


def test_readable_output(capsys) -> None:
    assert cli([*SEED_ARGS, "--why-not", "HV130.MV"]) == 0
    out = capsys.readouterr().out
    assert "1. Diagnosis" in out and "#1 mal03 (up)" in out
    assert "step 1: move PC130.SV down" in out
    assert "R12: PC130.SV down -> PC130.MV down" in out
    assert "Why not HV130.MV?" in out


def test_readings_file(tmp_path, capsys) -> None:
    readings = {"PC130.PV": 0.799, "FI101.PV": 75.0, "PC130.MV": 47.0, "LC130.PV": 70.1}
    path = tmp_path / "snapshot.json"
    path.write_text(json.dumps({"signals": {k: [v, v] for k, v in readings.items()}}))
    assert cli(["plan", "--readings", str(path), "--goal", "PC130.PV=normal", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["observations"]["PC130.MV"] == "down"
    assert data["manipulations"][0]["element"] == "PC130.SV"


def test_unsatisfiable_is_reported_in_plant_terms(capsys) -> None:
    argv = [
        "plan",
        "--observe",
        "FI101.PV=up",
        "--observe",
        "PC130.PV=up",
        "--observe",
        "PC130.MV=down",
        "--observe",
        "PCV101.POS=up",
        "--goal",
        "PC130.PV=normal",
        "--json",
    ]
    assert cli(argv) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "unsatisfiable"
    assert "PCV101" in data["reason"] or "R05" in data["reason"]
    assert data["diagnosis"][0]["malfunctions"] == ["pcv101_stuck"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--observe", "XX101.PV=up"], "--observe 'XX101.PV': unknown tag"),
        (["--observe", "FI101.PV=sideways"], "--observe 'FI101.PV=sideways': direction must be"),
        (["--observe", "FI101.PV"], "--observe 'FI101.PV': expected KEY=VALUE"),
        (["--goal", "PC130.PV=up"], "--goal 'PC130.PV=up': a goal must be normal"),
        (["--mode", "PC130=CAS"], "--mode 'PC130=CAS'"),
        (["--why-not", "XV1"], "--why-not 'XV1': not a manipulable element"),
        (["--kb", "no-such-base"], "--kb 'no-such-base': no-such-base: not-found"),
    ],
)
def test_bad_input_is_one_line_with_exit_2(capsys, extra: list[str], message: str) -> None:
    assert cli([*SEED_ARGS, *extra]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


def test_invalid_knowledge_base_names_file_and_line(tmp_path, capsys) -> None:
    base = tmp_path / "base.yaml"
    base.write_text(
        "format_version: 1\nname: x\ntitle: t\nversion: '1'\ndocuments: []\n"
        "quantities: []\nrules:\n  - id: R1\n    text: t\n    if: {quantity: a, direction: up}\n"
        "    then: {quantity: b, direction: sideways}\n"
    )
    assert cli(["plan", "--kb", str(base), "--observe", "A=up"]) == 2
    err = capsys.readouterr().err.strip()
    assert f"{base}:11: schema" in err and "\n" not in err
