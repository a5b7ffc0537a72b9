"""The ``opsynth`` command line: one module per command group, assembled here.

Only the module of the command being run is imported (``opsynth status`` never loads the
simulator, ``opsynth plan`` never loads torch or SQLAlchemy); the others are listed by name
and help line from :data:`COMMANDS`, so ``opsynth --help`` stays quick too.
A reader that closes the pipe (``opsynth scenarios | head``) ends the command quietly.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from types import ModuleType

# command -> (module under opsynth.service.cli, the help line `opsynth --help` shows); the
# module's register() adds the command's full parser (tests check the two agree)
COMMANDS: dict[str, tuple[str, str]] = {
    "plants": ("plants", "list the plant models (simulators)"),
    "plant": ("plant", "check a plant model against its reference"),
    "simulate": ("simulate", "simulate a scenario under PID control alone"),
    "scenarios": ("scenarios", "list the malfunction scenarios"),
    "plan": ("plan", "diagnose a malfunction and choose which elements to manipulate"),
    "kb": ("kb", "knowledge bases: lint, list, schema"),
    "synthesize": ("synthesize", "plan, learn and check a procedure for a scenario, in-process"),
    "serve": ("serve", "run the service (API and web client)"),
    "submit": ("client", "ask a running service for a procedure"),
    "status": ("client", "status and result of a procedure"),
    "explain": ("client", "the explanation of a procedure"),
    "bench": ("bench", "run a benchmark (JSON figures)"),
    "gc": ("gc", "delete finished procedures older than the retention, with their artifacts"),
}


class _Version(argparse.Action):
    """``--version``, reading the installed version only when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, help="show the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *_args: object) -> None:
        from importlib import metadata

        try:
            version = metadata.version("opsynth")
        except metadata.PackageNotFoundError:  # a source tree that is not installed
            version = "unknown"
        print(f"opsynth {version}")  # on stdout, like argparse's own version action
        parser.exit()


def command_module(name: str) -> ModuleType:
    """The module that defines command ``name`` (imported now)."""
    return importlib.import_module(f"opsynth.service.cli.{COMMANDS[name][0]}")


def _chosen(argv: Sequence[str]) -> str | None:
    """The command named on the command line (the first word that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; with ``argv``, only the named command's module is imported and the other
    commands are stubs with their help line (None: every command in full)."""
    parser = argparse.ArgumentParser(
        prog="opsynth",
        description="Synthesize chemical-plant operation procedures with explanations.",
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = _chosen(argv) if argv is not None else None
    full = {m for m, _ in COMMANDS.values()} if argv is None else set()
    if chosen in COMMANDS:
        full.add(COMMANDS[chosen][0])
    registered: set[str] = set()
    for name, (module, help_line) in COMMANDS.items():
        if module in full:
            if module not in registered:
                command_module(name).register(sub)
                registered.add(module)
        else:
            sub.add_parser(name, help=help_line, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from opsynth.service.cli.common import CliError

    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser(args_list).parse_args(args_list)  # --help and --version print
        try:
            code: int = args.handler(args)
        except CliError as exc:
            print(f"opsynth {args.command}: error: {exc}", file=sys.stderr)
            return 2
        sys.stdout.flush()  # a closed pipe shows here, not at exit
    except BrokenPipeError:
        # the reader has gone (`| head`): stop quietly, and let no later flush complain
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141  # what a shell shows for a command ended by SIGPIPE (128 + 13)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
