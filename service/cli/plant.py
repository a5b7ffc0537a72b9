"""``opsynth plant check ID``: a plant model's steady state against its published reference.

For ``vam-plant`` the reference is the 43 measurements of Chen et al. (2003), Appendix 3 (W2
p.17, ``simulator/data/vam_plant/reference.json``). Ours are the whole-plant model's
measurements (``opsynth.simulator.vam.model.rhs``) at W3's steady state (``steady.py``), or,
with ``--settle N``, the running plant's readings of the same tags after N minutes closed loop
(this needs the plant to load: ``opsynth plants``).

For any other plant the reference is the signal table's normal values (each ``Signal.normal``
of a measurement), read from a fresh running plant (after ``--settle`` minutes): for the feed
section that is the seed manual's operating point. A plant without normal values gets a clear
error.

Error: relative to the source value, except near zero (|source| <= 0.01 % of the span, where a
relative error says little: App. 3 prints the bottoms VAc fraction 1e-5 with one digit), where
it is the error in % of the span. Span: the instrument span of the signal table, for the VAM
measurements the CV span of the loop that reads it (W2 App. 2), else 1 for fractions. A
measurement passes at ``--tolerance`` (0.5 %); the exit code is 1 if any fails.

``--hours H`` (``vam-plant``): also run the plant closed loop for H simulated hours without a
malfunction and check that no controller leaves its band (``opsynth.simulator.vam.drift``:
PI loops 0.2 % of their CV span, P-only and analyser loops 1 %, levels 10-90 %, no alarm, no
trip), reported under ``closed_loop``; 24 h take tens of CPU seconds.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass
from importlib import resources
from typing import Any

import numpy as np

from opsynth.service.cli.common import CliError, format_table, print_json
from opsynth.simulator.plants import PlantError, get_plant
from opsynth.simulator.signals import SignalKind

VAM_PLANT = "vam-plant"
NEAR_ZERO = 1e-4
"""A source value within this fraction of the span is 'near zero': error in % of span."""


@dataclass(frozen=True)
class Comparison:
    """One measurement: ours against the source."""

    index: int
    tag: str
    description: str
    unit: str
    ours: float
    source: float
    span: float
    basis: str
    """'relative' (error / |source|) or 'span' (error / span, near zero)."""
    error_pct: float
    """Signed error in % of the basis."""
    passed: bool


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("plant", help="check a plant model against its reference")
    psub = p.add_subparsers(dest="plant_command", required=True, metavar="ACTION")
    c = psub.add_parser(
        "check",
        help="steady state against the published values (exit 1 if any is off)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    c.add_argument("id", metavar="ID", help="plant model id (see `opsynth plants`)")
    c.add_argument(
        "--settle",
        type=float,
        default=0.0,
        metavar="MIN",
        help="minutes to run the plant closed loop first (default 0: the model's steady state)",
    )
    c.add_argument(
        "--tolerance",
        type=float,
        default=0.5,
        metavar="PCT",
        help="pass limit, %% of the value (or of the span near zero); default 0.5",
    )
    c.add_argument(
        "--hours",
        type=float,
        default=None,
        metavar="H",
        help="vam-plant: also run H simulated hours closed loop and check the controllers' bands",
    )
    c.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    c.set_defaults(handler=run)


def _compare(
    index: int,
    tag: str,
    description: str,
    unit: str,
    ours: float,
    source: float,
    span: float,
    tolerance_pct: float,
) -> Comparison:
    err = ours - source
    if abs(source) <= NEAR_ZERO * span:
        basis, scale = "span", span
    else:
        basis, scale = "relative", abs(source)
    pct = 100.0 * err / scale
    ok = math.isfinite(pct) and abs(pct) <= tolerance_pct
    return Comparison(index, tag, description, unit, ours, source, span, basis, pct, ok)


def _vam_reference() -> list[dict[str, Any]]:
    path = resources.files("opsynth.simulator") / "data" / "vam_plant" / "reference.json"
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    rows: list[dict[str, Any]] = data["measurements"]
    return rows


def _vam_spans(n: int) -> list[float]:
    """CV span of the loop reading each measurement (W2 App. 2), else 1 (fractions)."""
    from opsynth.simulator.vam import control

    table = control.default_loop_table()
    spans = [1.0] * n
    for col, lo, hi in zip(table.pv_column, table.y_lo, table.y_hi, strict=True):
        if col >= 0:
            spans[int(col)] = float(hi - lo)
    return spans


def _vam_ours(settle: float) -> tuple[np.ndarray, str]:
    from opsynth.simulator.vam import model, steady

    ref = _vam_reference()
    if settle <= 0.0:
        x = steady.states(1)
        u = steady.mvs(1)
        r = model.rhs(x, u, model.Disturbances.none(1), model.initial_aux(x, u))
        return r.measurements[0], "model.rhs at W3's steady state (ccode/steadystate.c)"
    try:
        definition = get_plant(VAM_PLANT)
    except PlantError as exc:
        raise CliError(f"--settle needs the running plant {VAM_PLANT!r}: {exc}") from exc
    plant = definition.plant(1)
    plant.advance(settle)
    tags = [str(m["tag"]) for m in ref]
    try:
        values = plant.read(tags)
    except (KeyError, PlantError) as exc:
        raise CliError(
            f"{VAM_PLANT}: the running plant does not read App. 3's tags: {exc}"
        ) from exc
    from opsynth.simulator.vam.signals import P_ATM_PSIA

    # the plant shows display units (MPaG, %, kmol/h, mol%): back to W3's, as App. 3 has them
    ours = np.array(
        [
            float(
                definition.signal(t).scaling.to_internal(
                    np.asarray(values[t], dtype=np.float64).reshape(-1)[0], P_ATM_PSIA
                )
            )
            for t in tags
        ]
    )
    return ours, f"the running plant after {settle:g} min closed loop from W3's steady state"


def check_vam_plant(settle: float = 0.0, tolerance_pct: float = 0.5) -> dict[str, Any]:
    """The 43 App. 3 measurements, ours against W2's (see the module docstring)."""
    ref = _vam_reference()
    ours, basis = _vam_ours(settle)
    spans = _vam_spans(len(ref))
    rows = [
        _compare(
            int(m["index"]),
            str(m["tag"]),
            str(m["description"]),
            str(m["unit"]),
            float(ours[i]),
            float(m["value"]),
            spans[i],
            tolerance_pct,
        )
        for i, m in enumerate(ref)
    ]
    return _summary(VAM_PLANT, "W2 Appendix 3, measurements at steady state (p.17)", basis, rows,
                    tolerance_pct)  # fmt: skip


def check_signal_normals(
    plant_id: str, settle: float = 0.0, tolerance_pct: float = 0.5
) -> dict[str, Any]:
    """A plant's measurements against its signal table's normal values."""
    try:
        definition = get_plant(plant_id)
    except PlantError as exc:
        raise CliError(f"plant {plant_id!r}: {exc}") from exc
    signals = [
        s
        for s in definition.signals
        if s.kind == SignalKind.MEASUREMENT and math.isfinite(s.normal)
    ]
    if not signals:
        raise CliError(
            f"plant {plant_id!r} has no reference to check against (no measurement with a "
            "normal value in its signal table)"
        )
    plant = definition.plant(1)
    if settle > 0.0:
        plant.advance(settle)
    values = plant.read([s.tag for s in signals])
    rows = [
        _compare(
            i + 1,
            s.tag,
            s.description,
            s.unit,
            float(np.asarray(values[s.tag]).reshape(-1)[0]),
            float(s.normal),
            float(s.hi - s.lo),
            tolerance_pct,
        )
        for i, s in enumerate(signals)
    ]
    when = f"after {settle:g} min" if settle > 0 else "at the start"
    return _summary(plant_id, "the signal table's normal values", f"the running plant {when}",
                    rows, tolerance_pct)  # fmt: skip


def _summary(
    plant_id: str, source: str, ours: str, rows: list[Comparison], tolerance_pct: float
) -> dict[str, Any]:
    worst = max(rows, key=lambda r: abs(r.error_pct) if math.isfinite(r.error_pct) else math.inf)
    failed = [r.tag for r in rows if not r.passed]
    return {
        "plant": plant_id,
        "source": source,
        "ours": ours,
        "tolerance_pct": tolerance_pct,
        "passed": not failed,
        "n_measurements": len(rows),
        "failed": failed,
        "max_error_pct": abs(worst.error_pct),
        "max_error_tag": worst.tag,
        "measurements": [asdict(r) for r in rows],
    }


def run(args: argparse.Namespace) -> int:
    if args.settle < 0 or not math.isfinite(args.settle):
        raise CliError(f"--settle {args.settle}: must be a finite number of minutes >= 0")
    if args.tolerance <= 0 or not math.isfinite(args.tolerance):
        raise CliError(f"--tolerance {args.tolerance}: must be a positive number (%)")
    if args.hours is not None:
        if args.id != VAM_PLANT:
            raise CliError(f"--hours: only {VAM_PLANT} has a closed-loop drift check")
        if not (math.isfinite(args.hours) and 0 < args.hours <= 24 * 30):
            raise CliError(f"--hours {args.hours}: must be a number of hours in (0, 720]")
    if args.id == VAM_PLANT:
        report = check_vam_plant(args.settle, args.tolerance)
    else:
        report = check_signal_normals(args.id, args.settle, args.tolerance)
    if args.hours is not None:
        from opsynth.simulator.vam.drift import drift_check

        report["closed_loop"] = asdict(drift_check(args.hours))
        report["passed"] = report["passed"] and report["closed_loop"]["passed"]
    if args.json:
        print_json(report)
    else:
        rows = [
            [
                m["index"],
                m["tag"],
                f"{m['ours']:.6g}",
                f"{m['source']:.6g}",
                m["unit"],
                f"{m['error_pct']:+.3f}" + (" (span)" if m["basis"] == "span" else ""),
                "ok" if m["passed"] else "FAIL",
            ]
            for m in report["measurements"]
        ]
        headers = ["#", "tag", "ours", "source", "unit", "error %", ""]
        print(f"{report['plant']}: {report['ours']} against {report['source']}")
        print(format_table(headers, rows))
        verdict = "all pass" if report["passed"] else f"{len(report['failed'])} FAIL"
        print(
            f"{report['n_measurements']} measurements, max error {report['max_error_pct']:.3f} % "
            f"({report['max_error_tag']}), tolerance {report['tolerance_pct']:g} %: {verdict}"
        )
        loop = report.get("closed_loop")
        if loop is not None:
            _print_drift(loop)
    return 0 if report["passed"] else 1


def _print_drift(loop: dict[str, Any]) -> None:
    rows = [
        [r["controller"], r["kind"], f"{r['max_error_pct']:.3f}", f"{r['band_pct']:g}",
         f"{r['at_min']:g}", "ok" if r["passed"] else "FAIL"]
        for r in loop["loops"]
    ]  # fmt: skip
    print()
    print(f"closed loop, {loop['hours']:g} h without malfunction ({loop['cpu_s']:.1f} s CPU):")
    print(format_table(["loop", "kind", "max |PV-SV| % span", "band %", "at min", ""], rows))
    print(
        f"levels {loop['level_min_pct']:.1f}-{loop['level_max_pct']:.1f} %, alarms "
        f"{', '.join(loop['alarms']) or 'none'}, trips {', '.join(loop['trips']) or 'none'}; "
        f"moved > 0.5 % of span from the start: {', '.join(loop['drifting']) or 'none'}: "
        + ("all loops in their bands" if loop["passed"] else "FAIL")
    )
