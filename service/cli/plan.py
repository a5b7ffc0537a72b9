"""``opsynth plan``: diagnose, select and order manipulations, with cited explanations."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from opsynth.service.cli.common import CliError, parse_key_values, print_json
from opsynth.service.cli.kb import repository

if TYPE_CHECKING:  # the knowledge package and the planner (clingo) load when the command runs
    from opsynth.knowledge import KnowledgeBase
    from opsynth.planner import InvalidRequestError, Plan, RuleStep, Unsatisfiable

OPTION_OF_FIELD = {
    "observations": "--observe",
    "goals": "--goal",
    "protect": "--protect",
    "modes": "--mode",
    "exclude": "--exclude",
    "hold_modes": "--hold-mode",
    "element": "--why-not",
    "readings": "--readings",
    "tolerance": "--tolerance",
    "equipment": "--equipment",
}


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "plan",
        help="diagnose a malfunction and choose which elements to manipulate",
        description="Diagnose from qualitative observations, select and order the "
        "manipulations that restore the goals, and explain each choice with cited rules.",
    )
    p.add_argument("--kb", default="vam-feed", help="bundled base name or path (default vam-feed)")
    p.add_argument(
        "--observe",
        action="append",
        metavar="TAG=up|down|normal|at-high-limit|at-low-limit",
        help="a qualitative observation (repeat); at-high-limit / at-low-limit: an actuator at "
        "the end of its travel",
    )
    p.add_argument(
        "--readings",
        metavar="FILE.json",
        help="numeric snapshot {tag: value} to qualify with the base's bands",
    )
    p.add_argument(
        "--tolerance",
        type=float,
        metavar="FRACTION",
        help="override every band by this fraction of the tag's span",
    )
    p.add_argument("--goal", action="append", metavar="TAG=normal", help="a goal (repeat)")
    p.add_argument("--protect", action="append", metavar="TAG", help="also protect this tag")
    p.add_argument(
        "--mode",
        action="append",
        metavar="CONTROLLER=MODE",
        help="current controller mode (default: its normal mode)",
    )
    p.add_argument("--exclude", action="append", metavar="ELEMENT", help="do not use this element")
    p.add_argument(
        "--equipment",
        action="append",
        metavar="ELEMENT=in-service|out-of-service|locked",
        help="the state of a piece of equipment now (over the knowledge base's; repeat)",
    )
    p.add_argument(
        "--no-protected-goals",
        dest="protected_goals",
        action="store_false",
        help="with no --goal, do not make protected tags observed off-normal the goals",
    )
    p.add_argument(
        "--hold-mode",
        action="append",
        metavar="CONTROLLER",
        help="this controller's mode must not change",
    )
    p.add_argument("--max-steps", type=int, metavar="N", help="longest procedure")
    p.add_argument("--timeout", type=float, metavar="SECONDS", help="solver time limit per call")
    p.add_argument(
        "--why-not",
        action="append",
        metavar="ELEMENT",
        help="also explain why ELEMENT is not in the plan (repeat)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(handler=run)


def load_base(name_or_path: str) -> KnowledgeBase:
    """A base by id (bundled, or uploaded to the service's data dir) or by path, with the
    repository's tag-check rule (against the paired simulator's signal table)."""
    from opsynth.knowledge import KnowledgeError
    from opsynth.service.knowledge_bases import load_source

    try:
        return load_source(repository().source(name_or_path))
    except KnowledgeError as exc:
        raise CliError(f"--kb {name_or_path!r}: {exc}") from None


def _readings(path: str) -> dict[str, float]:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise CliError(f"--readings {path!r}: {exc}") from None
    if isinstance(data, dict) and isinstance(data.get("signals"), dict):
        data = data["signals"]  # the output of `opsynth simulate --json`: take t = 0
    if not isinstance(data, dict):
        raise CliError(f"--readings {path!r}: expected a JSON object {{tag: value}}")
    out: dict[str, float] = {}
    for tag, value in data.items():
        out[tag] = value[0] if isinstance(value, list) and value else value
    return out


def parse_pairs(items: list[str] | None, option: str) -> list[tuple[str, str]]:
    """Repeated ``KEY=VALUE`` options in order, repeats kept (the request judges them)."""
    out: list[tuple[str, str]] = []
    for item in items or ():
        out.extend(parse_key_values([item], option).items())
    return out


def _invalid(exc: InvalidRequestError) -> CliError:
    option = OPTION_OF_FIELD.get(exc.field, exc.field)
    return CliError(f"{option} {exc.item!r}: {exc.reason}")


def run(args: argparse.Namespace) -> int:
    from opsynth.planner import (
        InvalidRequestError,
        PlanningError,
        Unsatisfiable,
        make_request,
        plan,
        qualify_observations,
        why_not,
    )
    from opsynth.service.serialization import dump

    kb = load_base(args.kb)
    observations: dict[str, str] = {}
    try:
        if args.readings:
            qualified = qualify_observations(_readings(args.readings), kb, args.tolerance)
            observations.update({t: d.value for t, d in qualified.items()})
        observed = parse_pairs(args.observe, "--observe")
        for tag, _ in observed:
            observations.pop(tag, None)  # an explicit observation replaces the reading
        goals = parse_key_values(args.goal, "--goal")
        modes = parse_key_values(args.mode, "--mode")
        request = make_request(
            kb,
            [*observations.items(), *observed],
            goals,
            protect=args.protect or (),
            modes=modes,
            exclude=args.exclude or (),
            hold_modes=args.hold_mode or (),
            max_steps=args.max_steps,
            timeout_s=args.timeout,
            equipment=parse_key_values(args.equipment, "--equipment"),
            auto_goals=args.protected_goals,
        )
    except InvalidRequestError as exc:
        raise _invalid(exc) from None
    if not request.observations:
        raise CliError("--observe: give at least one observation (or --readings FILE)")
    try:
        result = plan(request)
    except Unsatisfiable as exc:
        return _report_unsatisfiable(args, exc)
    except PlanningError as exc:
        raise CliError(str(exc)) from None
    answers = []
    for element in args.why_not or ():
        try:
            answers.append(why_not(request, element, result))
        except InvalidRequestError as exc:
            raise _invalid(exc) from None
        except PlanningError as exc:
            raise CliError(str(exc)) from None
    if args.json:
        data = dump(result)
        if answers:
            data["why_not"] = [dump(a) for a in answers]
        print_json(data)
        return 0
    print(format_plan(result))
    for answer in answers:
        print(f"\nWhy not {answer.element}? {answer.summary}")
        for reason in answer.reasons:
            print(f"  - {reason}")
    return 0


def _report_unsatisfiable(args: argparse.Namespace, exc: Unsatisfiable) -> int:
    from opsynth.service.serialization import dump

    if args.json:
        print_json(
            {
                "status": "unsatisfiable",
                "stage": exc.stage,
                "reason": exc.reason,
                "core": list(exc.core),
                "diagnosis": dump(exc.diagnosis),
                "goals": dump(exc.goals),
                "alternatives": dump(exc.alternatives),
            }
        )
        return 1
    print(f"No plan ({exc.stage}): {exc.reason}")
    print("Every fact of the unsatisfiable core:")
    for item in exc.core:
        print(f"  - {item}")
    if exc.diagnosis:
        print(
            "Diagnosis: "
            + "; ".join(f"#{d.rank} " + " + ".join(d.malfunctions) for d in exc.diagnosis)
        )
    for alt in exc.alternatives:
        reasons = "; ".join(r.text for r in alt.rejected_because)
        print(f"  {alt.element}: {reasons}")
    return 1


def _cite(step: RuleStep) -> str:
    return "; ".join(f'{c.document} #{c.section}: "{c.excerpt}"' for c in step.citations)


def _chain_lines(chain: tuple[RuleStep, ...], indent: str) -> list[str]:
    lines = []
    for s in chain:
        lines.append(
            f"{indent}{s.rule}: {s.cause} {s.cause_direction.value} -> "
            f"{s.effect} {s.effect_direction.value}   ({s.text})"
        )
        if s.citations:
            lines.append(f"{indent}    [{_cite(s)}]")
    return lines


def format_plan(p: Plan) -> str:
    """The plan as a readable explanation, in the order of the reasoning steps."""
    obs = ", ".join(f"{t} {d.value}" for t, d in p.observations.items())
    lines = [f"Knowledge base {p.knowledge_base} {p.knowledge_base_version}", f"Observed: {obs}"]
    for r in p.restrictions:
        lines.append(f"Cannot act: {r.text}")
    for g in p.goals:
        lines.append(f"Goal: {g.tag} normal (now {g.current.value}, {g.source})")
    lines += ["", "1. Diagnosis (fewest known malfunctions explaining the observations)"]
    if not p.diagnosis:
        lines.append("   no malfunction indicated")
    for d in p.diagnosis:
        names = " + ".join(f"{c.malfunction} ({c.direction.value})" for c in d.causes) or "none"
        lines.append(f"   #{d.rank} {names}")
        for c in d.causes:
            lines.append(f"      {c.title}; root {c.root} {c.direction.value}")
            for e in c.explains:
                rules = ", ".join(s.rule for s in e.rules) or "(read directly)"
                lines.append(f"      explains {e.tag} {e.direction.value} via {rules}")
            for e in c.weakly_explains:
                rules = ", ".join(s.rule for s in e.rules) or "(read directly)"
                lines.append(
                    f"      explains {e.tag} {e.direction.value} only weakly via {rules} "
                    "(its predicted effect is undetermined: chains of equal length move it "
                    "both ways)"
                )
            for e in c.masked:
                lines.append(f"      {e.tag} held at its set point by its controller")
    for disc in p.discriminators:
        preds = ", ".join(f"#{p.rank} {p.direction.value}" for p in disc.predictions)
        lines.append(f"   to tell them apart check {disc.tag} ({disc.observability}): {preds}")
    lines += ["", "2.-3. Selected manipulations, in order"]
    if not p.manipulations:
        lines.append("   none needed: every goal is already normal")
    for m in p.manipulations:
        if m.action == "switch_mode":
            lines.append(f"   step {m.step}: switch {m.controller} to {m.mode}")
            lines += _chain_lines(m.because, "      ")
            continue
        span = f"range {m.range[0]:g}..{m.range[1]:g} {m.unit or ''}" if m.range else ""
        limit = f", at most {m.max_step:g} per step" if m.max_step else ""
        direction = m.direction.value if m.direction else ""
        lines.append(f"   step {m.step}: move {m.element} {direction}   ({span}{limit})")
        for served in m.serves:
            lines.append(f"      brings {served.goal} {served.moves_goal.value}, because:")
            lines += _chain_lines(served.rules, "        ")
        for s in m.side_effects:
            kind = "ADVERSE" if s.adverse else "side effect"
            lines.append(f"      {kind}: {s.tag} {s.direction.value} ({s.delay})")
    lines += ["", "4. Why not the others"]
    for a in p.alternatives:
        lines.append(f"   {a.element}: " + "; ".join(r.text for r in a.rejected_because))
    return "\n".join(lines)
