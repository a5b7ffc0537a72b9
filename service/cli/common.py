"""Shared pieces of the CLI: errors, JSON output, parameter parsing, tables."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the simulator is imported where a command needs a plant, not at start
    from opsynth.simulator.plants import PlantDefinition

DEFAULT_PLANT = "vam-feed-section"
"""``opsynth.simulator.plants.DEFAULT_PLANT``, spelled out so that building the parser does not
import the simulator (a test checks they agree)."""


class CliError(Exception):
    """A user error the CLI reports as one line on stderr with exit code 2."""


def print_json(obj: Any) -> None:
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def parse_key_values(items: Sequence[str] | None, option: str) -> dict[str, str]:
    """Parse repeated ``KEY=VALUE`` options; the error names the option and the bad item."""
    out: dict[str, str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise CliError(f"{option} {item!r}: expected KEY=VALUE")
        out[key.strip()] = value.strip()
    return out


def format_table(headers: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """A plain fixed-width text table."""
    text_rows = [[str(c) for c in row] for row in rows]
    widths = [len(h) for h in headers]
    for row in text_rows:
        for i, cell in enumerate(row):
            widths[i] = max(widths[i], len(cell))
    line = "  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True))
    sep = "  ".join("-" * w for w in widths)
    body = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in text_rows]
    return "\n".join([line, sep, *body])


def parse_ranges(items: Sequence[str] | None) -> dict[str, list[float]]:
    """Repeated ``--range NAME=LO:HI`` options (a family of scenarios to train a policy for)."""
    out: dict[str, list[float]] = {}
    for name, value in parse_key_values(items, "--range").items():
        lo, sep, hi = value.partition(":")
        try:
            if not sep:
                raise ValueError
            out[name] = [float(lo), float(hi)]
        except ValueError:
            raise CliError(f"--range {name}={value}: expected NAME=LO:HI with numbers") from None
    return out


def add_plant_option(p: argparse.ArgumentParser) -> None:
    """``--plant ID``: which plant model (see ``opsynth plants``), default the feed section."""
    p.add_argument(
        "--plant",
        default=DEFAULT_PLANT,
        metavar="ID",
        help=f"plant model id (see `opsynth plants`; default {DEFAULT_PLANT})",
    )


def plant_from(args: argparse.Namespace) -> PlantDefinition:
    """The plant ``--plant`` names; a CliError naming the option and the known ids if none."""
    from opsynth.simulator.plants import PlantError, get_plant

    try:
        return get_plant(args.plant)
    except PlantError as exc:
        raise CliError(f"--plant {args.plant!r}: {exc}") from exc
