"""``opsynth kb lint PATH`` (and ``kb list``, ``kb schema``)."""

from __future__ import annotations

import argparse
import json
import shutil
import sys

from opsynth.knowledge import resolve_base
from opsynth.service.cli import kb as kb_cli
from opsynth.service.cli.common import CliError


def cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="opsynth")
    sub = parser.add_subparsers(dest="command", required=True)
    kb_cli.register(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except CliError as exc:
        print(f"opsynth {args.command}: error: {exc}", file=sys.stderr)
        return 2


def test_lint_clean(capsys) -> None:
    assert cli(["kb", "lint", "vam-feed"]) == 0
    assert capsys.readouterr().out.strip() == "vam-feed: ok"


def test_lint_reports_file_and_line(tmp_path, capsys) -> None:
    base = tmp_path / "vam-feed"
    shutil.copytree(resolve_base("vam-feed").parent, base)
    path = base / "base.yaml"
    text = path.read_text()
    line = text[: text.index("  - id: R02\n")].count("\n") + 1
    path.write_text(
        text.replace("  - id: R02\n", "  - id: R01\n").replace(
            "TI130.PV, quantity", "TI131.PV, quantity"
        )
    )
    assert cli(["kb", "lint", str(base), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    found = {(i["code"], i["line"]) for i in data["issues"]}
    assert ("duplicate-id", line) in found
    assert "not-in-simulator" in {c for c, _ in found}  # paired with the simulator


def test_lint_missing_path(capsys) -> None:
    assert cli(["kb", "lint", "/no/such/base"]) == 2
    assert "no such file" in capsys.readouterr().err


def test_list_and_schema(capsys) -> None:
    assert cli(["kb", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["name"] == "vam-feed" and rows[0]["rules"] >= 25
    assert cli(["kb", "schema"]) == 0
    assert json.loads(capsys.readouterr().out)["title"] == "KnowledgeBaseFile"
