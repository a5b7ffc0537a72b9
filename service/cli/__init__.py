"""The ``opsynth`` command line: one module per command group, assembled here."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib import metadata

from opsynth.service.cli import (
    bench,
    client,
    gc,
    kb,
    plan,
    plant,
    plants,
    scenarios,
    serve,
    simulate,
    synthesize,
)
from opsynth.service.cli.common import CliError

COMMAND_MODULES = (
    plants,
    plant,
    simulate,
    scenarios,
    plan,
    kb,
    synthesize,
    serve,
    client,
    bench,
    gc,
)


def _version() -> str:
    try:
        return metadata.version("opsynth")
    except metadata.PackageNotFoundError:  # running from a source tree that is not installed
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="opsynth",
        description="Synthesize chemical-plant operation procedures with explanations.",
    )
    parser.add_argument("--version", action="version", version=f"opsynth {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.handler(args)
    except CliError as exc:
        print(f"opsynth {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
