"""Generated knowledge bases of any size (chains or trees of level loops), for benchmarks.

Each unit ``i`` has five elements: a feed ``F{i}``, an inlet valve ``CV{i}``, a flowmeter
``FI{i}``, a tank ``T{i}`` and its level controller ``LC{i}``, which holds the level by moving
the inlet valve. Each tank's outflow feeds the next tank (``chain``) or its parent's two
children (``tree``). Every rule cites a generated reference document, so the base passes the
same checks as a hand-written one.
"""

from __future__ import annotations

from typing import Any

from opsynth.knowledge.loader import knowledge_base_from_data
from opsynth.knowledge.model import KnowledgeBase

ELEMENTS_PER_UNIT = 5


def _rules(i: int, upstream: int | None) -> list[tuple[str, str, str, str, str, str, bool]]:
    """(id, cause, cause dir, effect, effect dir, delay, needs AUTO) for unit ``i``."""
    u = f"u{i}"
    rules = [
        (f"U{i}.SUPPLY", f"{u}_supply", "up", f"{u}_inflow", "up", "immediate", False),
        (f"U{i}.VALVE", f"{u}_position", "up", f"{u}_inflow", "up", "immediate", False),
        (f"U{i}.FOLLOW", f"{u}_output", "up", f"{u}_position", "up", "immediate", False),
        (f"U{i}.METER", f"{u}_inflow", "up", f"{u}_reading", "up", "immediate", False),
        (f"U{i}.FILL", f"{u}_inflow", "up", f"{u}_level", "up", "fast", False),
        (f"U{i}.CONTROL", f"{u}_level", "up", f"{u}_output", "down", "immediate", True),
        (f"U{i}.SETPOINT", f"{u}_setpoint", "up", f"{u}_output", "up", "immediate", True),
        (f"U{i}.DRAIN", f"{u}_level", "up", f"{u}_outflow", "up", "fast", False),
    ]
    if upstream is not None:
        rules.append(
            (f"U{i}.CASCADE", f"u{upstream}_outflow", "up", f"{u}_level", "up", "fast", False)
        )
    return rules


def _sentence(rule: tuple[str, str, str, str, str, str, bool]) -> str:
    rid, cause, cdir, effect, edir, _delay, _auto = rule
    verb = {"up": "rises", "down": "falls"}
    return f"Rule {rid}: when {cause} {verb[cdir]}, {effect} {verb[edir]}."


def generate_data(elements: int, topology: str = "chain") -> tuple[dict[str, Any], str]:
    """The base as plain data plus its reference document text."""
    if topology not in ("chain", "tree"):
        raise ValueError(f"topology must be 'chain' or 'tree', not {topology!r}")
    units = max(1, elements // ELEMENTS_PER_UNIT)
    data: dict[str, Any] = {
        "format_version": 1,
        "name": f"synthetic-{topology}-{units * ELEMENTS_PER_UNIT}",
        "title": f"Generated {topology} of {units} level loops",
        "version": "1.0.0",
        "documents": [{"id": "notes", "title": "Generated notes", "path": "notes.md"}],
        "elements": [],
        "controllers": [],
        "quantities": [],
        "tags": [],
        "manipulables": [],
        "rules": [],
        "malfunctions": [],
    }
    doc = ["# Generated plant notes {#notes}", ""]
    for i in range(units):
        upstream = None if i == 0 else (i - 1 if topology == "chain" else (i - 1) // 2)
        u = f"u{i}"
        lc = f"LC{i}"
        data["elements"] += [
            {"id": f"F{i}", "kind": "feed"},
            {"id": f"CV{i}", "kind": "valve", "tags": [f"CV{i}.POS"]},
            {"id": f"FI{i}", "kind": "sensor", "tags": [f"FI{i}.PV"]},
            {"id": f"T{i}", "kind": "vessel"},
            {"id": lc, "kind": "controller", "tags": [f"{lc}.PV", f"{lc}.SV", f"{lc}.MV"]},
        ]
        section = f"unit-{i}"
        cite = {"document": "notes", "section": section}
        data["controllers"].append({"id": lc, "pv": f"{lc}.PV", "sv": f"{lc}.SV", "mv": f"{lc}.MV"})
        for name in (
            "supply",
            "position",
            "inflow",
            "reading",
            "level",
            "output",
            "setpoint",
            "outflow",
        ):
            data["quantities"].append({"id": f"{u}_{name}"})
        data["tags"] += [
            {
                "tag": f"FI{i}.PV",
                "quantity": f"{u}_reading",
                "unit": "t/h",
                "normal": 10.0,
                "band": 0.5,
                "span": [0, 20],
            },
            {
                "tag": f"{lc}.PV",
                "quantity": f"{u}_level",
                "unit": "%",
                "normal": 50.0,
                "band": 1.0,
                "span": [0, 100],
                "protected": True,
            },
            {
                "tag": f"{lc}.SV",
                "quantity": f"{u}_setpoint",
                "unit": "%",
                "normal": 50.0,
                "band": 0.5,
                "span": [0, 100],
            },
            {
                "tag": f"{lc}.MV",
                "quantity": f"{u}_output",
                "unit": "%",
                "normal": 50.0,
                "band": 1.0,
                "span": [0, 100],
            },
            {
                "tag": f"CV{i}.POS",
                "quantity": f"{u}_position",
                "unit": "%",
                "normal": 50.0,
                "band": 1.0,
                "span": [0, 100],
                "observability": "field",
            },
        ]
        data["manipulables"] += [
            {
                "id": f"{lc}.SV",
                "kind": "setpoint",
                "tag": f"{lc}.SV",
                "controller": lc,
                "requires_mode": "AUTO",
                "range": [10, 90],
                "max_step": 5,
                "cost": 1,
            },
            {
                "id": f"{lc}.MV",
                "kind": "output",
                "tag": f"{lc}.MV",
                "controller": lc,
                "requires_mode": "MAN",
                "range": [0, 100],
                "max_step": 10,
                "cost": 2,
            },
            {"id": f"{lc}.MODE", "kind": "mode", "controller": lc, "cost": 2},
        ]
        doc += [f"## Unit {i} {{#{section}}}", ""]
        for rule in _rules(i, upstream):
            rid, cause, cdir, effect, edir, delay, auto = rule
            sentence = _sentence(rule)
            doc.append(sentence)
            data["rules"].append(
                {
                    "id": rid,
                    "text": sentence,
                    "if": {"quantity": cause, "direction": cdir},
                    "then": {"quantity": effect, "direction": edir},
                    "when": [{"controller": lc, "mode": "AUTO"}] if auto else [],
                    "delay": delay,
                    "citations": [{**cite, "excerpt": sentence}],
                }
            )
        doc.append("")
        data["malfunctions"] += [
            {
                "id": f"feed{i}",
                "title": f"feed {i} pressure change",
                "root": {"quantity": f"{u}_supply", "direction": "up"},
                "both_directions": True,
                "prior": 1,
            },
            {
                "id": f"stuck{i}",
                "title": f"CV{i} stuck",
                "root": {"quantity": f"{u}_position", "direction": "up"},
                "both_directions": True,
                "prior": 2,
                "disables": [f"U{i}.FOLLOW"],
            },
        ]
    return data, "\n".join(doc) + "\n"


def generate_knowledge_base(elements: int, topology: str = "chain") -> KnowledgeBase:
    """A checked base with about ``elements`` elements (rounded down to whole units of 5)."""
    data, document = generate_data(elements, topology)
    return knowledge_base_from_data(data, file=f"<{data['name']}>", documents={"notes": document})
