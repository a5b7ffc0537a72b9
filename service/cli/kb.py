"""``opsynth kb``: lint, list and describe knowledge bases."""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from typing import TYPE_CHECKING

from opsynth.knowledge import (
    KnowledgeError,
    bundled_bases,
    lint_knowledge_base,
    load_knowledge_base,
    paired_simulator,
)
from opsynth.knowledge.files import json_schema
from opsynth.service.cli.common import CliError, format_table, print_json

if TYPE_CHECKING:
    from opsynth.simulator.signals import Signal

PAIRED_SIMULATOR = "vam-feed-section"


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("kb", help="knowledge bases: lint, list, schema")
    kb_sub = p.add_subparsers(dest="kb_command", required=True, metavar="KB_COMMAND")
    lint = kb_sub.add_parser("lint", help="check a knowledge base (file and line per problem)")
    lint.add_argument("path", help="bundled base name, base directory or base.yaml")
    lint.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    lint.set_defaults(handler=run_lint)
    listing = kb_sub.add_parser("list", help="the bundled knowledge bases")
    listing.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    listing.set_defaults(handler=run_list)
    schema = kb_sub.add_parser("schema", help="print the JSON Schema of the file format")
    schema.add_argument("--json", action="store_true", help="(always JSON)")
    schema.set_defaults(handler=run_schema)


def _known_tags(path: str) -> Mapping[str, Signal] | None:
    """The paired simulator's signal table if the base declares the pairing, else None."""
    if paired_simulator(path) == PAIRED_SIMULATOR:
        from opsynth.simulator.signals import SIGNALS_BY_TAG

        return SIGNALS_BY_TAG
    return None


def run_lint(args: argparse.Namespace) -> int:
    issues = lint_knowledge_base(args.path, _known_tags(args.path))
    if issues and issues[0].code == "not-found":
        raise CliError(f"{args.path!r}: {issues[0].message}")
    if args.json:
        print_json(
            {
                "path": args.path,
                "ok": not issues,
                "issues": [
                    {"code": i.code, "message": i.message, "file": i.file, "line": i.line}
                    for i in issues
                ],
            }
        )
    else:
        for issue in issues:
            print(issue)
        if not issues:
            print(f"{args.path}: ok")
    return 1 if issues else 0


def run_list(args: argparse.Namespace) -> int:
    rows = []
    for name in bundled_bases():
        try:
            kb = load_knowledge_base(name)
        except KnowledgeError as exc:
            raise CliError(str(exc)) from None
        rows.append(
            {
                "name": kb.name,
                "title": kb.title,
                "version": kb.version,
                "paired_simulator": kb.paired_simulator,
                "rules": len(kb.rules),
                "malfunctions": len(kb.malfunctions),
            }
        )
    if args.json:
        print_json(rows)
    else:
        print(
            format_table(
                ["name", "version", "rules", "malfunctions", "title"],
                [
                    [r["name"], r["version"], r["rules"], r["malfunctions"], r["title"]]
                    for r in rows
                ],
            )
        )
    return 0


def run_schema(args: argparse.Namespace) -> int:
    print_json(json_schema())
    return 0
