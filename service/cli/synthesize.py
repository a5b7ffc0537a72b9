"""``opsynth synthesize``: the whole pipeline in-process (plan, train, procedure, explanation),
the same one the service's workers run, with a progress bar on stderr."""

from __future__ import annotations

import argparse
import os
import sys
import uuid
from dataclasses import replace
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from tqdm import tqdm

from opsynth.agent.errors import AgentError
from opsynth.agent.runs import CurvePoint
from opsynth.service.cli.common import (
    CliError,
    format_table,
    parse_key_values,
    parse_ranges,
    print_json,
)
from opsynth.service.jobs import JobContext, PipelineError
from opsynth.service.results import OracleProgress, Progress
from opsynth.service.serialization import dump
from opsynth.service.storage import Status
from opsynth.simulator import SimulationError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "synthesize", help="plan, learn and check a procedure for a scenario, in-process"
    )
    p.add_argument("--scenario", required=True, help="scenario name (see `opsynth scenarios`)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="scenario parameter")
    p.add_argument("--kb", default="vam-feed", help="knowledge base id (default vam-feed)")
    p.add_argument(
        "--plant",
        default=None,
        metavar="ID",
        help="plant model id (see `opsynth plants`; default the knowledge base's paired plant)",
    )
    p.add_argument("--target", default=None, help="objective: tag to hold normal (PC130.PV)")
    p.add_argument("--timesteps", type=int, default=200_000, help="training budget in env steps")
    p.add_argument("--seed", type=int, default=0, help="training seed")
    p.add_argument(
        "--wall-time",
        type=float,
        default=60.0,
        metavar="SECONDS",
        help="training wall-time budget (default 60)",
    )
    p.add_argument(
        "--stop-at",
        type=float,
        default=None,
        metavar="FRACTION",
        help="stop training at this fraction of the oracle's reward, which then runs first (0: "
        "never, the oracle follows the answer; default 0.99 on the feed section, 0 on the "
        "whole plant)",
    )
    p.add_argument(
        "--range",
        action="append",
        metavar="NAME=LO:HI",
        help="train a reusable policy for this parameter range (repeatable)",
    )
    p.add_argument(
        "--candidates",
        type=int,
        default=1,
        help="train the planner's top-k plans and keep the best (default 1)",
    )
    p.add_argument(
        "--force-element",
        metavar="TAG",
        help="plan with this element forced in (the why-not alternative)",
    )
    p.add_argument("--run-dir", help="run folder (default $OPSYNTH_DATA_DIR/runs/<id>)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(handler=run)


class BarReport:
    """The pipeline's progress as a tqdm bar on stderr."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.enabled = enabled
        self.bar: tqdm[Any] | None = None
        self.total = total
        self.oracle: float | None = None
        self._note("planning: diagnosis and choice of elements")

    def _note(self, text: str) -> None:
        if self.enabled:
            print(f"opsynth: {text}", file=sys.stderr)

    def stage(self, status: Status) -> None:
        if status is Status.TRAINING:
            self._note("training the procedure's values (PPO)")
            self.bar = tqdm(
                total=self.total,
                desc="training",
                unit="step",
                file=sys.stderr,
                disable=not self.enabled,
                dynamic_ncols=True,
            )

    def progress(self, data: Progress, force: bool = False) -> None:
        if isinstance(data, OracleProgress):
            self.oracle = data.oracle_reward
        if self.bar is None or not isinstance(data, CurvePoint):
            return
        self.bar.update(max(0, min(data.timesteps, self.total) - self.bar.n))
        if data.eval_reward is not None:
            post = {"reward": f"{data.eval_reward:.2f}"}
            if self.oracle is not None:
                post["oracle"] = f"{self.oracle:.2f}"
            self.bar.set_postfix(post)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _request(args: argparse.Namespace) -> dict[str, Any]:
    from opsynth.service.models import (
        RequestPlantError,
        SynthesizeCreate,
        _bundled_pairing,
        check_pairing,
    )

    params = parse_key_values(args.param, "--param")
    body: dict[str, Any] = {
        "scenario": {"name": args.scenario, "params": params},
        "knowledge_base": args.kb,
        **({"plant": args.plant} if args.plant is not None else {}),
        "training": {
            "candidates": args.candidates,
            "timesteps": args.timesteps,
            "seed": args.seed,
            "wall_time_s": args.wall_time,
            "stop_at": args.stop_at,
        },
    }
    ranges = parse_ranges(args.range)
    if ranges:
        body["training"]["ranges"] = ranges
    if args.target:
        body["objective"] = {"target": args.target}
    if args.force_element:
        body["force_element"] = args.force_element
    option = {
        "scenario": "--scenario/--param",
        "knowledge_base": "--kb",
        "plant": "--plant",
        "timesteps": "--timesteps",
        "seed": "--seed",
        "wall_time_s": "--wall-time",
        "stop_at": "--stop-at",
        "target": "--target",
        "force_element": "--force-element",
        "ranges": "--range",
        "candidates": "--candidates",
    }
    try:
        request = SynthesizeCreate.model_validate(body)
        # a bundled base's pairing is known now: a --plant it is not for fails before any
        # run folder is made (the pipeline checks uploaded bases)
        check_pairing(request.plant, request.knowledge_base, _bundled_pairing(args.kb))
        return request.model_dump(mode="json")
    except RequestPlantError as exc:
        raise CliError(f"{option.get(exc.loc[0], exc.loc[0])}: {exc.message}") from None
    except ValidationError as exc:
        msgs = []
        for e in exc.errors():
            loc = [str(x) for x in e["loc"]]
            if "params" in loc and loc.index("params") + 1 < len(loc):
                msgs.append(f"--param {loc[loc.index('params') + 1]}: {e['msg']}")
                continue
            if not loc:  # a check across fields: its message says which
                msg = e["msg"].removeprefix("Value error, ")
                msgs.append(f"--range: {msg}" if msg.startswith("training.ranges") else msg)
                continue
            field = next(
                (option[str(x)] for x in reversed(e["loc"]) if str(x) in option),
                ".".join(map(str, e["loc"])),
            )
            msgs.append(f"{field}: {e['msg'].removeprefix('Value error, ')}")
        raise CliError("; ".join(msgs)) from None


def synthesize(args: argparse.Namespace) -> dict[str, Any]:
    """The whole result object, in the shape of GET /procedures/{id}."""
    from opsynth.service.pipeline import complete_comparisons, run_pipeline
    from opsynth.service.settings import get_settings

    request = _request(args)
    proc_id = uuid.uuid4().hex[:12]
    data_dir = Path(os.environ.get("OPSYNTH_DATA_DIR", "var"))
    workdir = Path(args.run_dir) if args.run_dir else data_dir / "runs" / proc_id
    workdir.mkdir(parents=True, exist_ok=True)
    report = BarReport(args.timesteps, enabled=not args.no_progress)
    try:
        # the oracle's cache (as the service's: OPSYNTH_CACHE_DIR, else beside the runs)
        cache_dir = Path(os.environ.get("OPSYNTH_CACHE_DIR") or data_dir / "cache")
        ctx = JobContext(workdir, get_settings().knowledge_dir, cache_dir=cache_dir)
        result = run_pipeline(request, report, ctx)
        # a procedure answered first gets its oracle here (the service patches it later);
        # if that fails, the procedure stands without it, as in the service
        try:
            result = complete_comparisons(result, ctx)
        except (AgentError, SimulationError) as exc:
            print(f"oracle comparison unavailable: {exc}", file=sys.stderr)
            result = replace(result, comparisons="unavailable")
    except PipelineError as exc:
        partial = dump(exc.partial) if exc.partial is not None else {}
        return {
            "id": proc_id,
            "status": "failed",
            "request": request,
            "plan": None,
            "procedure": None,
            "kpis": None,
            "explanation": partial,
            "error": str(exc),
        }
    except (AgentError, SimulationError) as exc:
        raise CliError(str(exc)) from exc
    finally:
        report.close()
    return {
        "id": proc_id,
        "status": "done",
        "request": request,
        **dump(result),
        "kpis": dump(result.procedure)["kpis"],
        "error": None,
    }


def run(args: argparse.Namespace) -> int:
    out = synthesize(args)
    if args.json:
        print_json(out)
        return 0 if out["status"] == "done" else 1
    if out["status"] != "done":
        print(f"no procedure: {out['error']}")
        return 1
    proc, kpis = out["procedure"], out["kpis"]
    values = ", ".join(f"{k}={v:g}" for k, v in proc["scenario"]["params"].items())
    print(f"procedure {out['id']} for {proc['scenario']['name']} ({values})")
    plan = out["plan"]
    if plan and plan["diagnosis"]:
        d = plan["diagnosis"][0]
        print(
            "diagnosis: "
            + ", ".join(f"{c['title']} ({c['root']} {c['direction']})" for c in d["causes"])
        )
    if not proc["steps"]:
        print(proc.get("note", "no steps"))
    rows = [
        [f"t+{s['t_min']}", s["element"], f"mode {s['mode']}", "", s.get("note", "")]
        if s.get("action") == "mode"
        else [
            f"t+{s['t_min']}",
            s["element"],
            f"{s['value']:.4g} {s['unit']}",
            f"{s['change']:+.4g}",
            s.get("note", ""),
        ]
        for s in proc["steps"]
    ]
    if rows:
        print(format_table(["when", "element", "set to", "change", "note"], rows))
    variants = proc.get("variants") or []
    if len(variants) > 1:
        print(
            "variants: "
            + "; ".join(
                f"{v['name']}{' (shown)' if v['default'] else ''} {v['actions']} actions, "
                f"reward {v['kpis']['reward']:.2f}"
                for v in variants
            )
        )
    print()
    headers = ["run", "reward", "iae", "peak dev", "settle min", "limit margin"]
    table = [
        [
            name,
            f"{k['reward']:.2f}",
            f"{k['iae']:.4f}",
            f"{k['peak_deviation']:.4f}",
            "never" if k["settle_min"] is None else str(k["settle_min"]),
            "-"
            if k["limit_margin"] is None
            else f"{k['limit_margin']:.2f} ({k['limit_margin_tag']} {k['limit_margin_kind']})",
        ]
        for name, k in kpis.items()
        if k is not None
    ]
    print(format_table(headers, table))
    check = proc.get("limit_check")
    if check:
        flagged = [v for v in check["violations"] if v["run"] == "proposed"]
        print("limit check: " + ("ok" if check["ok"] else f"{len(flagged)} violation(s)"))
    tr = out.get("training")
    if tr:
        print(
            f"training: {tr['timesteps']} steps in {tr['elapsed_s']:.1f} s "
            f"(stopped by {tr['stopped']}), run folder {tr['run_dir']}"
        )
    return 0
