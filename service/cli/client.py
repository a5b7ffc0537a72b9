"""``opsynth submit`` / ``status`` / ``explain``: talk to a running service over HTTP."""

from __future__ import annotations

import argparse
import json
import os
import time
import urllib.error
import urllib.request
from typing import Any

from opsynth.service.cli.common import CliError, parse_key_values, parse_ranges, print_json

DEFAULT_URL = "http://127.0.0.1:8000"


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--url",
        default=os.environ.get("OPSYNTH_URL", DEFAULT_URL),
        help=f"service address (default $OPSYNTH_URL or {DEFAULT_URL})",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("submit", help="ask a running service for a procedure")
    p.add_argument("--scenario", required=True)
    p.add_argument("--param", action="append", metavar="NAME=VALUE")
    p.add_argument("--kb", default="vam-feed", help="knowledge base id")
    p.add_argument("--timesteps", type=int, default=None)
    p.add_argument("--seed", type=int, default=None)
    p.add_argument(
        "--wall-time", type=float, default=None, metavar="S", help="training wall-time budget, s"
    )
    p.add_argument(
        "--range",
        action="append",
        metavar="NAME=LO:HI",
        help="train a reusable policy for this parameter range (repeatable)",
    )
    p.add_argument("--candidates", type=int, default=None, help="top-k plans to train")
    p.add_argument("--wait", action="store_true", help="wait until the procedure has finished")
    p.add_argument(
        "--token",
        default=os.environ.get("OPSYNTH_API_TOKEN"),
        help="API token (default $OPSYNTH_API_TOKEN)",
    )
    _add_common(p)
    p.set_defaults(handler=submit)
    s = sub.add_parser("status", help="status and result of a procedure")
    s.add_argument("id")
    _add_common(s)
    s.set_defaults(handler=status)
    e = sub.add_parser("explain", help="the explanation of a procedure")
    e.add_argument("id")
    _add_common(e)
    e.set_defaults(handler=explain)


def _request(method: str, url: str, body: Any = None, token: str | None = None) -> Any:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method)
    req.add_header("Accept", "application/json")
    if data is not None:
        req.add_header("Content-Type", "application/json")
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=30) as resp:
            return json.loads(resp.read() or b"null")
    except urllib.error.HTTPError as exc:
        try:
            detail = json.loads(exc.read()).get("detail")
        except (ValueError, AttributeError):
            detail = exc.reason
        if isinstance(detail, list):  # pydantic validation errors: name each field
            detail = "; ".join(
                f"{'.'.join(str(x) for x in d.get('loc', []))}: {d.get('msg')}" for d in detail
            )
        raise CliError(f"{method} {url}: HTTP {exc.code}: {detail}") from exc
    except (urllib.error.URLError, OSError) as exc:
        raise CliError(f"cannot reach the service at {url}: {exc}") from exc


def _floats(params: dict[str, str]) -> dict[str, float]:
    out = {}
    for k, v in params.items():
        try:
            out[k] = float(v)
        except ValueError:
            raise CliError(f"--param {k}={v}: value must be a number") from None
    return out


def submit(args: argparse.Namespace) -> int:
    training: dict[str, Any] = {}
    if args.range:
        training["ranges"] = parse_ranges(args.range)
    if args.candidates is not None:
        training["candidates"] = args.candidates
    if args.timesteps is not None:
        training["timesteps"] = args.timesteps
    if args.seed is not None:
        training["seed"] = args.seed
    if args.wall_time is not None:
        training["wall_time_s"] = args.wall_time
    body = {
        "scenario": {
            "name": args.scenario,
            "params": _floats(parse_key_values(args.param, "--param")),
        },
        "knowledge_base": args.kb,
        "training": training,
    }
    base = args.url.rstrip("/")
    accepted = _request("POST", f"{base}/synthesize", body, args.token)
    if not args.wait:
        _show(accepted, args.json)
        return 0
    while True:
        row = _request("GET", f"{base}/procedures/{accepted['id']}")
        if row["status"] in ("done", "failed", "cancelled"):
            _show(row, args.json)
            return 0 if row["status"] == "done" else 1
        time.sleep(1.0)


def status(args: argparse.Namespace) -> int:
    row = _request("GET", f"{args.url.rstrip('/')}/procedures/{args.id}")
    _show(row, args.json)
    return 0


def explain(args: argparse.Namespace) -> int:
    body = _request("GET", f"{args.url.rstrip('/')}/procedures/{args.id}/explanation")
    _show(body, args.json)
    return 0


def _show(obj: Any, as_json: bool) -> None:
    if as_json:
        print_json(obj)
        return
    if isinstance(obj, dict) and "status" in obj and "id" in obj:
        print(f"procedure {obj['id']}: {obj['status']}")
        if obj.get("error"):
            print(f"  error: {obj['error']}")
        for step in (obj.get("procedure") or {}).get("steps", []):
            print(f"  t+{step.get('t_min')} min  {step.get('element')} = {step.get('value')}")
        return
    print(json.dumps(obj, indent=2))
