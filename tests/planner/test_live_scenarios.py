"""The knowledge base agrees with the simulator: every registered malfunction, read live from
the simulator at its procedure start, is diagnosed among the best explanations."""

from __future__ import annotations

import pytest

from opsynth.knowledge import load_knowledge_base
from opsynth.planner import diagnose, make_request, qualify_readings
from opsynth.simulator import SCENARIOS
from opsynth.simulator.run import prepare
from opsynth.simulator.signals import SIGNALS_BY_TAG


@pytest.fixture(scope="module")
def vam_live():
    return load_knowledge_base("vam-feed", known_tags=set(SIGNALS_BY_TAG))


# Two malfunctions that move every reading the same way tie on cost; the planner orders them
# by prior and names the field check that separates them. pc130_drift ties with a fall of
# the reactor uptake (both: PC130.PV down, PC130.MV up) - only the hidden true pressure
# tells them apart - so it may come second.
SECOND_BY_PRIOR = {"pc130_drift"}

# Known gap, kept visible: since the simulator carries V130's acid vapour into the gas-loop
# balance, a steam loss also dips PC130.PV (and PC130 opens). The vam-feed base has no rule
# from evaporation to the loop pressure: one would close a feedback loop with R27 (pressure
# up -> evaporation down), which the qualitative planner reads as "both directions" and which
# breaks the other diagnoses. Until the knowledge format can state that feedback, the best
# explanation adds pc130_drift to steam_loss. strict: a fix makes this xfail fail, on purpose.
KNOWN_GAPS = {
    "steam_loss": "the base lacks the evaporation -> loop pressure feedback (PC130.PV dips)"
}


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=KNOWN_GAPS[n]))
        if n in KNOWN_GAPS
        else n
        for n in sorted(SCENARIOS)
    ],
)
def test_malfunction_read_from_the_simulator_is_diagnosed(vam_live, name):
    start = 2.0 if name == "mal03" else 5.0
    plant, _values, _history = prepare(name, {"start_min": start})
    readings = {tag: float(v[0]) for tag, v in plant.read().items()}
    observations = qualify_readings(readings, vam_live)
    assert any(d.value != "normal" for d in observations.values()), "no symptom at all"
    result = diagnose(make_request(vam_live, observations, ["PC130.PV"]))
    ranked = [d.malfunctions for d in result.diagnoses]
    best_cost = result.diagnoses[0].cost
    if name in SECOND_BY_PRIOR:
        assert (name,) in ranked[:2], ranked
        tied = next(d for d in result.diagnoses if d.malfunctions == (name,))
        assert tied.cost == best_cost
    else:
        assert ranked[0] == (name,), ranked
