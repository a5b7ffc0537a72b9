"""Planner benchmark: wall-clock planning time (diagnosis + selection, grounding included).

Cases: the bundled vam-feed base on the MAL03 symptoms, and generated chains of level loops
with 100, 1,000 and 5,000 elements (a malfunction in the middle unit, every DCS tag observed).
Prints JSON; ``opsynth bench planner`` calls ``run()``.
"""

from __future__ import annotations

import json
import statistics
import time
from typing import Any

from opsynth.knowledge import KnowledgeBase, load_knowledge_base
from opsynth.knowledge.synthetic import generate_knowledge_base
from opsynth.planner import PlanRequest, make_request, plan

TARGETS_S = {"vam-feed": 0.2, "generated-1000": 5.0}
MAL03_OBSERVATIONS = {
    "FI101.PV": "up",
    "PC130.PV": "up",
    "PC130.MV": "down",
    "PC130.SV": "normal",
    "LC130.PV": "normal",
    "LC130.SV": "normal",
    "LC130.MV": "normal",
    "FI130.PV": "normal",
    "TI130.PV": "normal",
    "HV130.MV": "normal",
}


def _generated_request(kb: KnowledgeBase) -> PlanRequest:
    k = len(kb.controllers) // 2
    obs = {t.tag: "normal" for t in kb.tags if t.observability.value == "dcs"}
    obs |= {f"FI{k}.PV": "up", f"LC{k}.PV": "up", f"LC{k}.MV": "down"}
    if k + 1 < len(kb.controllers):
        obs |= {f"LC{k + 1}.PV": "up", f"LC{k + 1}.MV": "down"}
    return make_request(kb, obs, [f"LC{k}.PV"], timeout_s=60.0)


def _measure(request: PlanRequest, repeats: int) -> dict[str, Any]:
    times = []
    last = None
    for _ in range(repeats):
        start = time.perf_counter()
        last = plan(request)
        times.append(time.perf_counter() - start)
    assert last is not None
    kb = request.kb
    return {
        "elements": len(kb.elements),
        "quantities": len(kb.quantities),
        "rules": len(kb.rules),
        "malfunctions": len(kb.malfunctions),
        "observations": len(request.observations),
        "repeats": repeats,
        "median_s": round(statistics.median(times), 4),
        "min_s": round(min(times), 4),
        "stages_s": {k: round(v, 4) for k, v in last.timings_s.items()},
        "diagnosis": [list(d.malfunctions) for d in last.diagnosis],
        "plan": [m.element for m in last.manipulations],
    }


def run(sizes: tuple[int, ...] = (100, 1000, 5000), repeats: int = 5) -> dict[str, Any]:
    """Median planning time per case, in seconds, with the targets."""
    cases: dict[str, Any] = {}
    vam = load_knowledge_base("vam-feed")
    cases["vam-feed"] = _measure(make_request(vam, MAL03_OBSERVATIONS, ["PC130.PV"]), repeats)
    for size in sizes:
        kb = generate_knowledge_base(size)
        cases[f"generated-{size}"] = _measure(
            _generated_request(kb), repeats if size <= 1000 else 3
        )
    for name, target in TARGETS_S.items():
        if name in cases:
            cases[name]["target_s"] = target
            cases[name]["within_target"] = cases[name]["median_s"] <= target
    return {"benchmark": "planner", "unit": "s", "cases": cases}


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
