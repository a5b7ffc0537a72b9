"""``opsynth kb``: lint, list and describe knowledge bases."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from opsynth.service.cli.common import CliError, format_table, print_json

if TYPE_CHECKING:
    from opsynth.service.knowledge_bases import KnowledgeBaseRepository


def repository() -> KnowledgeBaseRepository:
    """The bundled bases and those uploaded to the service's data dir (OPSYNTH_DATA_DIR)."""
    from opsynth.service.knowledge_bases import KnowledgeBaseRepository
    from opsynth.service.settings import get_settings

    try:
        settings = get_settings()
    except ValueError as exc:  # pydantic's ValidationError names the OPSYNTH_ variable
        raise CliError(f"bad settings: {exc}") from exc
    return KnowledgeBaseRepository(settings.knowledge_dir)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("kb", help="knowledge bases: lint, list, schema")
    kb_sub = p.add_subparsers(dest="kb_command", required=True, metavar="KB_COMMAND")
    lint = kb_sub.add_parser("lint", help="check a knowledge base (file and line per problem)")
    lint.add_argument("path", help="knowledge base id, base directory or base.yaml")
    lint.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    lint.set_defaults(handler=run_lint)
    listing = kb_sub.add_parser("list", help="the bundled and uploaded knowledge bases")
    listing.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    listing.set_defaults(handler=run_list)
    schema = kb_sub.add_parser("schema", help="print the JSON Schema of the file format")
    schema.add_argument("--json", action="store_true", help="(always JSON)")
    schema.set_defaults(handler=run_schema)


def run_lint(args: argparse.Namespace) -> int:
    from opsynth.service.knowledge_bases import lint_source

    issues = lint_source(repository().source(args.path))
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
    rows = [
        {
            "name": info.id,
            "title": info.title,
            "version": info.version,
            "origin": info.origin,
            "paired_simulator": info.paired_simulator,
            "rules": info.rules,
            "malfunctions": info.malfunctions,
        }
        for info in repository().list()
    ]
    if args.json:
        print_json(rows)
    else:
        print(
            format_table(
                ["name", "origin", "version", "rules", "malfunctions", "title"],
                [
                    [
                        r["name"],
                        r["origin"],
                        r["version"],
                        r["rules"],
                        r["malfunctions"],
                        r["title"],
                    ]
                    for r in rows
                ],
            )
        )
    return 0


def run_schema(args: argparse.Namespace) -> int:
    from opsynth.knowledge.files import json_schema

    print_json(json_schema())
    return 0
