"""Planner benchmark: wall-clock planning time (diagnosis + selection, grounding included).

Cases: the bundled vam-feed base on the MAL03 symptoms, and generated chains of level loops
with 100, 1,000 and 5,000 elements (a malfunction in the middle unit, every DCS tag observed).
Prints JSON; ``opsynth bench planner`` calls ``run()``.

``run_whole_plant()`` (``opsynth bench planner --kb vam-plant``) is diagnosis at scale: every
malfunction scenario of the ``vam-plant`` simulator at its default parameters, read when the
operator would look (``look_minute``: 5 plant minutes after the onset, or the first minute after
that at which a tag of the base reads off normal or a measurement reads frozen, up to 30),
qualified by ``qualify_observations`` (and ``frozen_tags`` over the trend since the onset: a
measurement flat for ``FROZEN_MIN`` minutes while the others move, judged against the same
minutes of normal operation), diagnosed and planned with no goal given (the protected tags off
normal become the goals). Per scenario: the true cause's rank (the first diagnosis naming it),
the planning time, the elements chosen, and for ties the tags that would separate them. A
scenario with no symptom at all within 30 minutes is reported as ``silent`` with the base's
own check for it (the malfunction's cited sentence): the readings cannot separate it from
normal operation.
"""

from __future__ import annotations

import json
import statistics
import time
from typing import Any

from opsynth.knowledge import KnowledgeBase, load_knowledge_base
from opsynth.knowledge.synthetic import generate_knowledge_base
from opsynth.planner import (
    PlanRequest,
    Unsatisfiable,
    frozen_tags,
    make_request,
    moving_tags,
    plan,
    qualify_observations,
)

TARGETS_S = {"vam-feed": 0.2, "generated-1000": 5.0, "generated-10000": 5.0}
GENERATED_AT_SCALE = 10_000
"""The generated base ``opsynth bench planner --kb vam-plant`` also plans (issue 11: <= 5 s)."""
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
    times, cpu = [], []
    last = None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        last = plan(request)
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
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
        "median_cpu_s": round(statistics.median(cpu), 4),
        "first_s": round(times[0], 4),  # includes building the base's graph facts (then cached)
        "min_s": round(min(times), 4),
        "stages_s": {k: round(v, 4) for k, v in last.timings_s.items()},
        "diagnosis": [list(d.malfunctions) for d in last.diagnosis],
        "plan": [m.element for m in last.manipulations],
    }


def run(sizes: tuple[int, ...] = (100, 1000, 5000, 10_000), repeats: int = 5) -> dict[str, Any]:
    """Median planning time per case, in seconds, with the targets."""
    cases: dict[str, Any] = {}
    vam = load_knowledge_base("vam-feed")
    cases["vam-feed"] = _measure(make_request(vam, MAL03_OBSERVATIONS, ["PC130.PV"]), repeats)
    for size in sizes:
        kb = generate_knowledge_base(size)
        cases[f"generated-{size}"] = _measure(
            _generated_request(kb), repeats if size <= 1000 else (3 if size <= 5000 else 1)
        )
    for name, target in TARGETS_S.items():
        if name in cases:
            cases[name]["target_s"] = target
            cases[name]["within_target"] = cases[name]["median_s"] <= target
    return {"benchmark": "planner", "unit": "s", "cases": cases}


WHOLE_PLANT = "vam-plant"
FIRST_LOOK_MIN = 5
LAST_LOOK_MIN = 30
WHOLE_PLANT_TARGETS = {"rank1_fraction": 0.8, "median_planning_s": 0.2}


Rows = list[dict[str, float]]


def frozen_at(rows: Rows, minute: int, kb: KnowledgeBase, normal: Rows) -> tuple[str, ...]:
    """The measurements of ``kb`` frozen at ``minute`` (``planner.frozen_tags`` over the rows up
    to it), among those that move in normal operation over the same minutes."""
    return frozen_tags(rows[: minute + 1], kb, live=moving_tags(normal[: minute + 1]))


def look_minute(rows: Rows, kb: KnowledgeBase, normal: Rows | None = None) -> int | None:
    """The first minute (>= ``FIRST_LOOK_MIN``) at which a tag of ``kb`` reads off normal, or,
    given the ``normal`` rows, a measurement reads frozen; ``rows[k]`` are the readings k plant
    minutes after the onset. None: nothing shows."""
    for k in range(FIRST_LOOK_MIN, len(rows)):
        if any(r.value != "normal" for r in qualify_observations(rows[k], kb).values()):
            return k
        if normal is not None and k < len(normal) and frozen_at(rows, k, kb, normal):
            return k
    return None


def simulate_whole_plant(name: str, minutes: int = LAST_LOOK_MIN) -> Rows:
    """Readings of scenario ``name`` of ``vam-plant`` at its default parameters, one snapshot
    per plant minute from the onset (index = minutes after the onset), PID alone."""
    from opsynth.simulator.run import prepare

    plant, _values, _history = prepare(name, {"start_min": 0}, plant=WHOLE_PLANT)
    rows = []
    for k in range(minutes + 1):
        rows.append({tag: float(v[0]) for tag, v in plant.read().items()})
        if k < minutes:
            plant.advance(1.0)
    return rows


def scenario_readings(
    name: str, kb: KnowledgeBase, normal: Rows | None = None
) -> tuple[int | None, dict[str, float], tuple[str, ...]]:
    """(look minute, readings then, measurements frozen then) of one whole-plant scenario; for
    a silent scenario the readings at ``LAST_LOOK_MIN``. ``normal``: the rows of the scenario
    ``normal`` (simulated here if not given), the reference for frozen readings."""
    rows = simulate_whole_plant(name)
    normal = simulate_whole_plant("normal") if normal is None else normal
    k = look_minute(rows, kb, normal)
    at = LAST_LOOK_MIN if k is None else k
    return k, rows[at], frozen_at(rows, at, kb, normal)


def _step(m: Any) -> str:
    """One manipulation as text: 'switch_mode PC130.MODE MAN', 'move PC130.MV down'."""
    what = m.direction.value if m.direction is not None else (m.mode or "")
    return f"{m.action} {m.element} {what}".strip()


def diagnose_scenario(
    name: str,
    readings: dict[str, float],
    kb: KnowledgeBase,
    repeats: int = 3,
    frozen: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Qualify, diagnose and plan one scenario's readings (``frozen``: the measurements read
    frozen then): the true cause's rank and timings."""
    observations = qualify_observations(readings, kb)
    deviating = {t: r.value for t, r in observations.items() if r.value != "normal"}
    if not deviating and not frozen:
        silent = kb.malfunctions_by_id.get(name)
        check = silent.citations[0].excerpt if silent is not None and silent.citations else ""
        return {
            "rank": None,
            "silent": True,
            "cannot_separate": f"no reading is off normal; {check}",
        }
    request = make_request(kb, observations, [], frozen=frozen)
    times, cpu, status, elements, steps = [], [], "", [], []
    diagnoses: tuple[Any, ...] = ()
    discriminators: tuple[Any, ...] = ()
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        try:
            result = plan(request)
            status, diagnoses = result.status, result.diagnosis
            discriminators = result.discriminators
            elements = [m.element for m in result.manipulations]
            steps = [_step(m) for m in result.manipulations]
        except Unsatisfiable as e:
            status, diagnoses, elements, steps = "no plan", e.diagnosis or (), [], []
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    ranked = [list(d.malfunctions) for d in diagnoses]
    rank = next((i + 1 for i, m in enumerate(ranked) if name in m), None)
    out: dict[str, Any] = {
        "rank": rank,
        "silent": False,
        "observed_off_normal": deviating,
        "frozen": list(frozen),
        "diagnoses": ranked[:3],
        "planning_s": round(statistics.median(times), 4),
        "planning_cpu_s": round(statistics.median(cpu), 4),
        "status": status,
        "plan": steps,
        "elements": elements,
    }
    if rank != 1:
        out["cannot_separate"] = _cannot_separate(kb, name, diagnoses, discriminators)
    return out


CHECK_WORDS = ("check", "compare")
"""A malfunction's cited sentence that contains one of these words names the field check (or
the measurement) that tells it from what it looks like."""


def _cannot_separate(
    kb: KnowledgeBase, name: str, diagnoses: tuple[Any, ...], discriminators: tuple[Any, ...]
) -> str:
    """The explicit answer when the true cause is not first: which diagnoses the readings fit
    as well, and the tag or the base's cited field check that would tell them apart."""
    ranked = [d.malfunctions for d in diagnoses]
    rank = next((i for i, m in enumerate(ranked) if name in m), None)
    if rank is None:
        first = " + ".join(ranked[0]) if ranked else "-"
        return f"the readings do not point at {name}; first: {first}"
    same = [d for d in diagnoses[:rank] if d.cost == diagnoses[rank].cost]
    ahead = ", ".join(" + ".join(d.malfunctions) for d in same) or "-"
    how = "the same cost, the priors rank" if same else "a lower cost for"
    text = f"cannot separate {name} from {ahead} with these readings ({how} {ahead} first)"
    if discriminators:
        return text + "; check " + ", ".join(d.tag for d in discriminators)
    involved = {name} | {m for d in same for m in d.malfunctions}
    checks = [
        c.excerpt
        for m in sorted(involved)
        for c in kb.malfunctions_by_id[m].citations
        if any(w in c.excerpt.lower() for w in CHECK_WORDS)
    ]
    if checks:
        return text + "; check: " + " ".join(dict.fromkeys(checks))
    return text + "; no tag of the base separates them"


def run_whole_plant(
    readings: dict[str, tuple[int | None, dict[str, float], tuple[str, ...]]] | None = None,
    repeats: int = 3,
    generated_size: int | None = GENERATED_AT_SCALE,
) -> dict[str, Any]:
    """Diagnosis and planning per whole-plant scenario with the ``vam-plant`` base.

    ``readings`` maps scenario -> (look minute, readings, frozen measurements) (e.g. the tests'
    cache); by default every scenario is simulated (about 1 s each, and the normal plant once
    as the reference for frozen readings). ``generated_size``: also plan a generated
    base of that many elements once (``generated``, with its target; None skips it)."""
    from opsynth.simulator.plants import resolve_plant
    from opsynth.simulator.vam.signals import SIGNALS_BY_TAG

    kb = load_knowledge_base(WHOLE_PLANT, known_tags=SIGNALS_BY_TAG)
    names = sorted(n for n in resolve_plant(WHOLE_PLANT).scenarios if n != "normal")
    cases: dict[str, Any] = {}
    normal = simulate_whole_plant("normal") if readings is None else None
    for name in names:
        look, values, frozen = (
            readings[name] if readings is not None else scenario_readings(name, kb, normal)
        )
        cases[name] = {"look_min": look} | diagnose_scenario(name, values, kb, repeats, frozen)
    ranks = [c["rank"] for c in cases.values()]
    times = [c["planning_s"] for c in cases.values() if "planning_s" in c]
    rank1 = sum(1 for r in ranks if r == 1) / len(ranks)
    showing = [c["rank"] for c in cases.values() if not c["silent"]]
    rank1_showing = sum(1 for r in showing if r == 1) / len(showing) if showing else 0.0
    top3_or_explicit = all(
        (c["rank"] is not None and c["rank"] <= 3) or "cannot_separate" in c for c in cases.values()
    )
    median = statistics.median(times) if times else 0.0
    cpus = [c["planning_cpu_s"] for c in cases.values() if "planning_cpu_s" in c]
    return {
        "benchmark": "planner",
        "knowledge_base": WHOLE_PLANT,
        "unit": "s",
        "scenarios": len(cases),
        "rank1_fraction": round(rank1, 3),
        "rank1_fraction_with_symptoms": round(rank1_showing, 3),
        "top3_or_cannot_separate": top3_or_explicit,
        "silent": sorted(n for n, c in cases.items() if c["silent"]),
        "median_planning_s": round(median, 4),
        "median_planning_cpu_s": round(statistics.median(cpus), 4) if cpus else 0.0,
        "targets": WHOLE_PLANT_TARGETS,
        "within_target": {
            "rank1_fraction": rank1 >= WHOLE_PLANT_TARGETS["rank1_fraction"],
            "median_planning_s": median <= WHOLE_PLANT_TARGETS["median_planning_s"],
            "top3_or_cannot_separate": top3_or_explicit,
        },
        "cases": cases,
    } | ({"generated": _at_scale(generated_size)} if generated_size else {})


def _at_scale(size: int) -> dict[str, Any]:
    """Plans of a generated base of ``size`` elements (median of 3; ``first_s`` is the first,
    which builds the base's graph facts), against its target."""
    case = _measure(_generated_request(generate_knowledge_base(size)), 3)
    target = TARGETS_S.get(f"generated-{size}")
    return case | (
        {"target_s": target, "within_target": case["median_s"] <= target} if target else {}
    )


if __name__ == "__main__":
    import sys

    print(json.dumps(run_whole_plant() if "--kb" in sys.argv else run(), indent=2))
