"""Whole plant, end to end: every ``vam-plant`` scenario through ``POST /synthesize`` on a real
service, one row a scenario (issue 11 item 5).

Run: ``python -m opsynth.benchmarks.table_vam_plant [--timesteps T] [--workers N]
[--scenario NAME ...] [--markdown]`` (long: the budget is printed first, on stderr).

An ``opsynth serve`` is started on a free loopback port with its own data folder under a
temporary folder and ``N`` local workers (the service's defaults otherwise: forkserver workers,
SQLite). For each scenario of ``GET /scenarios?plant=vam-plant``, at its default parameters and
with the scenario's own objective (the request names none, so the pipeline holds the
scenario's default target, ``scenario_target``), the request is

    {"knowledge_base": "vam-plant", "scenario": {"name": ...},
     "training": {"timesteps": T, "seed": 0, "wall_time_s": WALL_TIME_S, "reuse": false}}

(``wall_time_s`` is raised above the default 60 s so that the timestep budget, not the clock
of a shared machine, ends the training; ``reuse`` is off so that every row is its own
training; ``stop_at`` is left to the plant's default, 0 on the whole plant: the procedure is
answered first and the oracle follows as its comparisons). At most ``N`` jobs are in flight;
each is followed to its end and, if answered first, on to its comparisons, then
``GET /procedures/{id}`` and ``GET /procedures/{id}/explanation`` are recorded as a row
(:func:`row_from`): status, the first diagnosis, the plan's elements (or "none: PID holds",
or "no plan" with the reason), the variant shown (the PPO policy's procedure: its steps and
KPIs), the procedure's / oracle's / PID's rewards and settle times (``reward.ppo`` is the
procedure shown), the reward and actions of the oracle's own steps where they were offered as
a variant (``oracle_steps``), and the wall times from submission to the answer (``wall_s``)
and to the comparisons (``comparisons_s``).

The JSON (stdout and ``docs/vam-plant-table.json``) is ``{"budget": ..., "rows": [...]}``;
with ``--scenario`` only those scenarios run and their rows replace the ones of the existing
file, whose budget stays, the rerun's listed under ``budget.reruns`` (:func:`merge`).
``--markdown`` prints the table (:func:`markdown`) instead of the JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

PLANT = "vam-plant"
KNOWLEDGE_BASE = "vam-plant"
DEFAULT_TIMESTEPS = 1920
"""PPO timesteps per scenario (4 rollouts of 16 slots x 30 steps): measured to keep the ~20
scenarios within an hour on one worker of a shared 2-core machine (see the README table)."""
SEED = 0
WALL_TIME_S = 1800.0
"""The training's wall-time cap per job: far above what ``DEFAULT_TIMESTEPS`` takes, so the
timestep budget is what ends a training."""
JOB_TIMEOUT_S = 1800.0
"""A job not finished after this long is cancelled and recorded as such; one answered first
whose comparisons are still pending after this long is recorded as it stands."""
POLL_S = 1.0
OUT = Path(__file__).resolve().parents[1] / "docs" / "vam-plant-table.json"
OPSYNTH = Path(sys.executable).parent / "opsynth"
FINISHED = ("done", "failed", "cancelled")


class Service:
    """A running ``opsynth serve`` on ``127.0.0.1:port`` (JSON over HTTP, stdlib only)."""

    def __init__(self, port: int) -> None:
        self.base = f"http://127.0.0.1:{port}"

    def call(self, method: str, path: str, body: Mapping[str, Any] | None = None) -> Any:
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(
            self.base + path,
            data=data,
            method=method,
            headers={"content-type": "application/json"},
        )
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                return json.loads(r.read())
        except urllib.error.HTTPError as exc:
            raise RuntimeError(f"{method} {path}: {exc.code} {exc.read().decode()[:500]}") from exc

    def get(self, path: str) -> Any:
        return self.call("GET", path)

    def post(self, path: str, body: Mapping[str, Any]) -> Any:
        return self.call("POST", path, body)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def served(
    workers: int,
    data_dir: Path,
    cache_dir: Path | None = None,
    start_method: str = "forkserver",
) -> Iterator[Service]:
    """``opsynth serve`` with ``workers`` local workers (started by ``start_method``), its data
    in ``data_dir`` (its log in ``data_dir/serve.log``) and the oracle's cache in ``cache_dir``
    (default: under ``data_dir``), until the block ends."""
    port = _free_port()
    env = {
        **os.environ,
        "OPSYNTH_DATA_DIR": str(data_dir),
        "OPSYNTH_WORKERS": str(workers),
        "OPSYNTH_START_METHOD": start_method,
        "OPSYNTH_LOG_FORMAT": "text",
    }
    if cache_dir is not None:
        env["OPSYNTH_CACHE_DIR"] = str(cache_dir)
    data_dir.mkdir(parents=True, exist_ok=True)
    with open(data_dir / "serve.log", "wb") as log:
        proc = subprocess.Popen(
            [str(OPSYNTH), "serve", "--port", str(port), "--log-level", "info"],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        try:
            service = Service(port)
            deadline = time.monotonic() + 120
            while True:
                try:
                    service.get("/health/ready")
                    break
                except (OSError, RuntimeError):
                    if proc.poll() is not None or time.monotonic() > deadline:
                        raise RuntimeError(
                            f"opsynth serve did not start (log: {data_dir / 'serve.log'})"
                        ) from None
                    time.sleep(0.5)
            yield service
        finally:
            proc.terminate()
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def request_for(scenario: str, timesteps: int) -> dict[str, Any]:
    """The synthesis request of one row (see the module docstring)."""
    return {
        "knowledge_base": KNOWLEDGE_BASE,
        "scenario": {"name": scenario},
        "training": {
            "timesteps": timesteps,
            "seed": SEED,
            "wall_time_s": WALL_TIME_S,
            "reuse": False,
        },
    }


def _move(m: Mapping[str, Any]) -> str:
    if m.get("action") == "switch_mode":
        return f"{m['element']} → {m.get('mode')}"
    return f"{m['element']} {m.get('direction') or ''}".strip()


def _rounded(x: Any, digits: int = 2) -> float | None:
    return None if x is None else round(float(x), digits)


def row_from(
    scenario: str,
    target: str,
    body: Mapping[str, Any],
    explanation: Mapping[str, Any] | None,
    wall_s: float,
    comparisons_s: float | None = None,
) -> dict[str, Any]:
    """One row of the table from a finished job's ``GET /procedures/{id}`` (``body``) and
    ``GET /procedures/{id}/explanation``: rewards are of the objective's target, over the
    procedure's episode; settle times in minutes from the procedure start (None: not settled
    within the episode); ``wall_s`` to the answer, ``comparisons_s`` to its oracle (None: it
    came with the answer, or never)."""
    status = body["status"]
    plan = body.get("plan") or {}
    expl = explanation or {}
    diagnoses = expl.get("diagnosis") or plan.get("diagnosis") or []
    diagnosis = " + ".join(diagnoses[0]["malfunctions"]) if diagnoses else ""
    manipulations = plan.get("manipulations") or []
    error = str(body.get("error") or status)
    if status != "done" and manipulations:
        moves = ", ".join(_move(m) for m in manipulations)
        elements = f"{moves} (job {status}: {error})"
    elif status != "done":
        elements = f"no plan: {error.removeprefix('no plan: ')}"
    elif not manipulations:
        elements = "none: PID holds"
    else:
        elements = ", ".join(_move(m) for m in manipulations)
    kpis = body.get("kpis") or {}

    def k(run: str, field: str, digits: int = 2) -> float | None:
        v = (kpis.get(run) or {}).get(field)
        return _rounded(v, digits)

    procedure = body.get("procedure") or {}
    # the oracle's own steps, offered with the comparisons where they beat every variant
    found = next((v for v in procedure.get("variants") or [] if v.get("name") == "oracle"), None)
    oracle_steps = (
        None
        if found is None
        else {"reward": _rounded(found["kpis"]["reward"]), "actions": found["actions"]}
    )
    return {
        "scenario": scenario,
        "id": body["id"],
        "status": status,
        "target": target,
        "diagnosis": diagnosis or None,  # None: no diagnosis, or one with no malfunction
        "plan_status": plan.get("status"),
        "elements": elements,
        "steps": len(procedure.get("steps") or []),
        "variant": procedure.get("default_variant"),  # the variant shown: its steps, its KPIs
        "reward": {
            "ppo": k("proposed", "reward"),
            "oracle": k("oracle", "reward"),
            "pid": k("pid", "reward"),
        },
        "settle_min": {"ppo": k("proposed", "settle_min", 0), "pid": k("pid", "settle_min", 0)},
        "oracle_steps": oracle_steps,
        "note": procedure.get("note") or "",
        "error": body.get("error"),
        "comparisons": body.get("comparisons"),
        "wall_s": round(wall_s, 1),
        "comparisons_s": _rounded(comparisons_s, 1),
    }


def not_run(scenario: str, target: str) -> dict[str, Any]:
    """The row of a scenario the run's wall budget left no time for."""
    return {
        "scenario": scenario,
        "id": None,
        "status": "not run",
        "target": target,
        "diagnosis": None,
        "plan_status": None,
        "elements": "not run: the run's wall budget ended",
        "steps": 0,
        "variant": None,
        "reward": {"ppo": None, "oracle": None, "pid": None},
        "settle_min": {"ppo": None, "pid": None},
        "oracle_steps": None,
        "note": "",
        "error": None,
        "comparisons": None,
        "wall_s": None,
        "comparisons_s": None,
    }


def _cell(x: float | None) -> str:
    return "–" if x is None else f"{x:g}"


def _settle(x: float | None) -> str:
    return "not settled" if x is None else f"{x:g}"


MAX_CELL = 110
"""Characters of a plan-elements cell in the markdown (a planner's reason can be long)."""


def markdown_row(row: Mapping[str, Any]) -> str:
    """One line of the README table for a recorded row."""
    r, s = row["reward"], row["settle_min"]
    rewards = f"{_cell(r['ppo'])} / {_cell(r['oracle'])} / {_cell(r['pid'])}"
    settle = f"{_settle(s['ppo'])} / {_settle(s['pid'])}" if row["status"] == "done" else "–"
    elements = str(row["elements"])
    if len(elements) > MAX_CELL:  # the JSON keeps the whole text
        elements = elements[: MAX_CELL - 1].rstrip() + "…"
    elements = elements.replace("|", "\\|")
    diagnosis = row["diagnosis"] or "–"
    wall = _cell(row["wall_s"])
    if row.get("comparisons_s") is not None:
        wall += f" / {_cell(row['comparisons_s'])}"
    found = row.get("oracle_steps")
    steps = "–" if not found else f"{_cell(found['reward'])} ({found['actions']} actions)"
    variant = "–" if not row.get("variant") else f"{row['variant']}, {row['steps']} actions"
    return (
        f"| {row['scenario']} | {row['target']} | {diagnosis} | {elements} | {variant} | "
        f"{rewards} | {steps} | {settle} | {wall} |"
    )


HEADER = (
    "| scenario | target | diagnosis (first) | plan elements | procedure shown "
    "| reward procedure / oracle / PID | oracle's steps | settle min procedure / PID "
    "| s to answer / oracle |\n|---|---|---|---|---|---|---|---|---|"
)


def markdown(table: Mapping[str, Any]) -> str:
    """The README table: a header and one row a scenario."""
    return "\n".join([HEADER, *(markdown_row(r) for r in table["rows"])])


def merge(old: Mapping[str, Any] | None, new: Mapping[str, Any]) -> dict[str, Any]:
    """``new``'s rows over ``old``'s, by scenario, in ``old``'s order (new scenarios after);
    ``old``'s budget, with ``new``'s appended to its ``reruns`` (each row keeps the timesteps
    and date it ran under)."""
    if not old:
        return dict(new)
    by_name = {r["scenario"]: r for r in new["rows"]}
    rows = [by_name.pop(r["scenario"], r) for r in old["rows"]]
    rows += list(by_name.values())
    budget = dict(old["budget"])
    rerun = {**new["budget"], "rows": [r["scenario"] for r in new["rows"]]}
    budget["reruns"] = [*budget.get("reruns", []), rerun]
    return {"budget": budget, "rows": rows}


def _stamp(rows: Sequence[dict[str, Any]], budget: Mapping[str, Any]) -> None:
    for r in rows:
        r["timesteps"] = budget["timesteps"]
        r["date"] = budget["date"]


def run(
    scenarios: Sequence[str] | None,
    timesteps: int,
    workers: int,
    max_wall_min: float | None = None,
    cache_dir: Path | None = None,
    start_method: str = "forkserver",
) -> dict[str, Any]:
    """Every (or each named) scenario through a fresh service; the table as JSON. After
    ``max_wall_min`` no job is submitted any more (the running ones finish): the scenarios
    left are rows "not run"."""
    t0 = time.monotonic()
    with (
        tempfile.TemporaryDirectory(prefix="opsynth-table-") as tmp,
        served(workers, Path(tmp) / "var", cache_dir, start_method) as svc,
    ):
        known = {s["name"]: s for s in svc.get(f"/scenarios?plant={PLANT}")}
        names = list(scenarios or known)
        unknown = [n for n in names if n not in known]
        if unknown:
            raise SystemExit(f"--scenario: unknown {unknown}; known: {', '.join(known)}")
        budget = {
            "plant": PLANT,
            "knowledge_base": KNOWLEDGE_BASE,
            "scenarios": len(names),
            "timesteps": timesteps,
            "seed": SEED,
            "wall_time_s": WALL_TIME_S,
            "stop_at": None,  # the plant's default: 0, the oracle follows the answer
            "workers": workers,
            "start_method": start_method,
            "max_wall_min": max_wall_min,
            "date": datetime.now(UTC).strftime("%Y-%m-%d"),
            "command": "python -m opsynth.benchmarks.table_vam_plant "
            f"--timesteps {timesteps} --workers {workers}",
        }
        print(
            f"budget: {len(names)} scenarios of {PLANT} x {timesteps} PPO timesteps "
            f"(seed {SEED}, training wall cap {WALL_TIME_S:g} s, the oracle after the "
            f"answer), {workers} worker(s), through POST /synthesize on {svc.base}",
            file=sys.stderr,
            flush=True,
        )
        stop_at = None if max_wall_min is None else t0 + 60 * max_wall_min
        rows = _run_jobs(svc, names, known, timesteps, workers, stop_at)
    budget["total_wall_s"] = round(time.monotonic() - t0, 1)
    _stamp(rows, budget)
    return {"budget": budget, "rows": rows}


def _run_jobs(
    svc: Service,
    names: Sequence[str],
    known: Mapping[str, Mapping[str, Any]],
    timesteps: int,
    workers: int,
    stop_at: float | None,
) -> list[dict[str, Any]]:
    todo = list(names)
    running: dict[str, tuple[str, float]] = {}  # id -> (scenario, submitted at)
    answered: dict[str, float] = {}  # id -> seconds to the answer, while its oracle runs
    done: dict[str, dict[str, Any]] = {}
    while todo or running:
        if todo and stop_at is not None and time.monotonic() > stop_at:
            for name in todo:
                done[name] = not_run(name, known[name]["target"])
            todo = []
        # a job counts until its comparisons are done (the service's local workers would start
        # the next job beside a worker computing its oracle; the table runs one at a time per
        # worker, so that each job's times are its own)
        while todo and len(running) < workers:
            name = todo.pop(0)
            pid = svc.post("/synthesize", request_for(name, timesteps))["id"]
            running[pid] = (name, time.monotonic())
        time.sleep(POLL_S)
        for pid, (name, t0) in list(running.items()):
            body = svc.get(f"/procedures/{pid}")
            elapsed = time.monotonic() - t0
            if body["status"] not in FINISHED and elapsed > JOB_TIMEOUT_S:
                svc.call("DELETE", f"/procedures/{pid}")
                body = {**body, "status": "cancelled", "error": f"timeout {JOB_TIMEOUT_S:g} s"}
            elif body["status"] not in FINISHED:
                continue
            if body["status"] == "done" and body.get("comparisons") == "pending":
                if pid not in answered:
                    answered[pid] = elapsed
                    print(f"{name}: answered in {elapsed:.1f} s", file=sys.stderr, flush=True)
                if elapsed <= JOB_TIMEOUT_S:
                    continue
            explanation = svc.get(f"/procedures/{pid}/explanation")
            first = answered.pop(pid, None)
            wall, later = (elapsed, None) if first is None else (first, elapsed)
            row = row_from(name, known[name]["target"], body, explanation, wall, later)
            print(
                f"{name}: {row['status']} in {row['wall_s']:g} s (oracle at "
                f"{row['comparisons_s']} s), {row['elements']}, reward {row['reward']}",
                file=sys.stderr,
                flush=True,
            )
            done[name] = row
            del running[pid]
    return [done[n] for n in names]


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m opsynth.benchmarks.table_vam_plant", description=__doc__.split("\n")[0]
    )
    p.add_argument("--scenario", action="append", help="run only this one (repeatable); merged")
    p.add_argument("--timesteps", type=int, default=DEFAULT_TIMESTEPS)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument(
        "--max-wall-min", type=float, help="submit no job after this many minutes of the run"
    )
    p.add_argument("--cache-dir", type=Path, help="the oracle's cache (kept across runs)")
    p.add_argument("--start-method", choices=("forkserver", "spawn"), default="forkserver")
    p.add_argument("--out", type=Path, default=OUT, help=f"the JSON file (default {OUT})")
    p.add_argument("--markdown", action="store_true", help="print the table, not the JSON")
    p.add_argument(
        "--from-json", action="store_true", help="run nothing: the table of the existing --out"
    )
    args = p.parse_args(argv)
    if args.timesteps < 64:
        p.error("--timesteps: at least 64")
    if args.workers < 1:
        p.error("--workers: at least 1")
    old = json.loads(args.out.read_text()) if args.out.exists() else None
    if args.from_json:
        if old is None:
            p.error(f"--from-json: no {args.out}")
        table = old
    else:
        new = run(
            args.scenario,
            args.timesteps,
            args.workers,
            args.max_wall_min,
            args.cache_dir,
            args.start_method,
        )
        table = merge(old, new) if args.scenario else new
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(table, indent=2) + "\n")
    print(markdown(table) if args.markdown else json.dumps(table, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
