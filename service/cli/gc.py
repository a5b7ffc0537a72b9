"""``opsynth gc``: delete finished procedures past their retention, with their artifacts."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from opsynth.service.cli.common import CliError, print_json


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "gc",
        help="delete finished procedures older than the retention, with their artifacts",
        description=(
            "Delete the procedures that finished (done, failed, cancelled) more than the "
            "retention ago: their rows, events, the family policies they trained and their "
            "artifact folders. Queued and running procedures are never touched. Reads "
            "OPSYNTH_DATA_DIR, OPSYNTH_DATABASE_URL and OPSYNTH_RETENTION_DAYS."
        ),
    )
    p.add_argument(
        "--older-than-days",
        type=float,
        metavar="DAYS",
        help="retention in days (default OPSYNTH_RETENTION_DAYS)",
    )
    p.add_argument("--dry-run", action="store_true", help="say what would go; delete nothing")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from opsynth.service.settings import get_settings

    try:
        settings = get_settings()
    except ValueError as exc:  # pydantic's ValidationError names the OPSYNTH_ variable
        raise CliError(f"bad settings: {exc}") from exc
    days = args.older_than_days
    if days is None:
        days = settings.retention_days
        if days == 0:
            raise CliError(
                "retention is off (OPSYNTH_RETENTION_DAYS=0): pass --older-than-days DAYS"
            )
    elif not math.isfinite(days) or days <= 0:
        raise CliError(f"--older-than-days {days:g}: must be a positive number of days")
    url = settings.resolved_database_url
    if url.startswith("sqlite:///") and not Path(url.removeprefix("sqlite:///")).exists():
        raise CliError(f"no database at {url.removeprefix('sqlite:///')} (OPSYNTH_DATA_DIR)")

    from opsynth.service.jobs import collect_garbage
    from opsynth.service.storage import Store

    store = Store(url)
    try:
        report = collect_garbage(store, settings.artifacts_dir, days, dry_run=args.dry_run)
    finally:
        store.engine.dispose()
    if args.json:
        print_json(
            {
                "cutoff": report.cutoff.isoformat(),
                "dry_run": report.dry_run,
                "procedures": list(report.procedures),
                "artifact_folders": list(report.folders),
                "bytes_freed": report.bytes_freed,
            }
        )
        return 0
    verb = "would delete" if report.dry_run else "deleted"
    print(
        f"{verb} {len(report.procedures)} procedures finished before "
        f"{report.cutoff:%Y-%m-%d %H:%M} UTC and {len(report.folders)} artifact folders "
        f"({report.bytes_freed / 1e6:.2f} MB)"
    )
    return 0
