"""ASP answer-set table tests (potassco style): facts in, expected shown atoms or UNSAT out."""

from __future__ import annotations

from importlib import resources

import clingo
import pytest


def solve(encodings: tuple[str, ...], facts: str, *options: str) -> list[set[str]]:
    """Optimal answer sets (all atoms if the encoding shows none) as sets of strings."""
    ctl = clingo.Control([*options, "--warn=none"])
    for name in encodings:
        ctl.add("base", [], (resources.files("opsynth.planner") / "encodings" / name).read_text())
    ctl.add("base", [], facts)
    ctl.ground([("base", [])])
    externals = [(a.symbol, True) for a in ctl.symbolic_atoms if a.is_external]
    models: list[tuple[list[int], set[str]]] = []
    ctl.solve(
        assumptions=externals,
        on_model=lambda m: models.append((list(m.cost), {str(s) for s in m.symbols(shown=True)})),
    )
    if not models:
        return []
    best = min(cost for cost, _ in models)
    unique = {frozenset(atoms) for cost, atoms in models if cost == best}
    return sorted((set(m) for m in unique), key=sorted)


INFLUENCE = ("influence.lp",)
SHOW_EFF = "#show eff/4. #show amb/2. #show cls/4. use(s,R) :- arc(R,_,_,_). horizon(6)."

INFLUENCE_TABLE = [
    # a chain: signs multiply, distances count rules
    (
        "src(s,a). arc(r1,a,b,1). arc(r2,b,c,-1). delay(r1,0). delay(r2,1).",
        {
            "eff(s,a,1,0)",
            "eff(s,b,1,1)",
            "eff(s,c,-1,2)",
            "cls(s,a,1,0)",
            "cls(s,b,1,0)",
            "cls(s,c,-1,1)",
        },
    ),
    # a negative feedback loop does not reverse the direct effect (shortest path wins)
    (
        "src(s,pv). arc(c,pv,mv,-1). arc(v,mv,pv,1). delay(c,0). delay(v,0).",
        {"eff(s,pv,1,0)", "eff(s,mv,-1,1)", "cls(s,pv,1,0)", "cls(s,mv,-1,0)"},
    ),
    # two chains of equal length and opposite sign: the effect is undetermined
    (
        "src(s,a). arc(r1,a,b,1). arc(r2,a,c,1). arc(r3,b,d,1). arc(r4,c,d,-1). "
        "delay(r1,0). delay(r2,0). delay(r3,0). delay(r4,2).",
        {
            "eff(s,a,1,0)",
            "eff(s,b,1,1)",
            "eff(s,c,1,1)",
            "eff(s,d,1,2)",
            "eff(s,d,-1,2)",
            "amb(s,d)",
            "cls(s,a,1,0)",
            "cls(s,b,1,0)",
            "cls(s,c,1,0)",
            "cls(s,d,1,0)",
            "cls(s,d,-1,2)",
        },
    ),
]


@pytest.mark.parametrize(("facts", "expected"), INFLUENCE_TABLE)
def test_influence(facts: str, expected: set[str]) -> None:
    assert solve(INFLUENCE, facts + SHOW_EFF) == [expected]


def test_influence_respects_the_horizon() -> None:
    facts = "src(s,a). arc(r1,a,b,1). arc(r2,b,c,1). delay(r1,0). delay(r2,0). "
    facts += "#show eff/4. use(s,R) :- arc(R,_,_,_). horizon(1)."
    assert solve(INFLUENCE, facts) == [{"eff(s,a,1,0)", "eff(s,b,1,1)"}]


DIAGNOSE = ("influence.lp", "diagnose.lp")
GRAPH = (
    'arc("r1","supply","flow",1). arc("r2","flow","fi",1). arc("r3","flow","p",1). '
    'arc("r4","bias","fi",1). arc("r5","p","mv",-1). '
    'delay("r1",0). delay("r2",0). delay("r3",1). delay("r4",0). delay("r5",0). '
    'cond("r5","PC","AUTO"). pv("PC","p"). control_mode("PC","AUTO"). '
    'tagged("fi"). tagged("p"). tagged("mv"). horizon(6). max_causes(2). '
    'malfunction("feed","supply",1). malfunction("feed","supply",-1). '
    'malfunction("meter","bias",1). malfunction("meter","bias",-1). '
)


def causes(models: list[set[str]]) -> list[set[str]]:
    return [{a for a in m if a.startswith("cause(")} for m in models]


DIAGNOSE_TABLE = [
    # flow and pressure up: the feed, not the meter
    ('obs("fi",1). obs("p",1).', [{'cause("feed",1)'}]),
    # only the meter moves, pressure normal: the meter (the feed would be masked, cost 1)
    ('obs("fi",1). obs("p",0). obs("mv",0).', [{'cause("meter",1)'}]),
    # nothing deviates: the empty diagnosis
    ('obs("fi",0). obs("p",0).', [set()]),
    # meter down while pressure is up: two causes are needed
    ('obs("fi",-1). obs("p",1).', [{'cause("meter",-1)', 'cause("feed",1)'}]),
]


@pytest.mark.parametrize(("facts", "expected"), DIAGNOSE_TABLE)
def test_diagnose(facts: str, expected: list[set[str]]) -> None:
    got = causes(solve(DIAGNOSE, GRAPH + 'mode("PC","AUTO"). ' + facts, "--opt-mode=optN", "0"))
    assert got == expected


def test_diagnose_shows_the_chain() -> None:
    facts = GRAPH + 'mode("PC","AUTO"). obs("fi",1). obs("p",1).'
    (model,) = solve(DIAGNOSE, facts, "--opt-mode=optN", "0")
    assert 'chain("feed",1,"fi",1,"r2","flow",1,2)' in model
    assert 'chain("feed",1,"flow",1,"r1","supply",1,1)' in model
    assert 'explains("feed",1,"p")' in model


# A pump stopping empties one vessel's outlet at once (lvl rises) and another's (alvl, held by
# controller AC through its output amv; dn lies downstream of alvl).
EVIDENT = (
    'arc("r1","pump","sepout",1). arc("r2","sepout","lvl",-1). arc("r3","pump","absout",1). '
    'arc("r4","absout","alvl",-1). arc("r5","alvl","amv",1). arc("r6","alvl","dn",1). '
    'delay("r1",0). delay("r2",1). delay("r3",0). delay("r4",1). delay("r5",1). delay("r6",1). '
    'cond("r5","AC","AUTO"). pv("AC","alvl"). mv("AC","amv"). control_mode("AC","AUTO"). '
    'mode("AC","AUTO"). tagged("lvl"). tagged("alvl"). tagged("amv"). tagged("dn"). '
    'horizon(6). max_causes(1). evident_depth(3). malfunction("pump","pump",-1). '
    'obs("lvl",1). obs("alvl",0). obs("dn",0). '
)


def test_a_held_pv_is_masked_only_while_its_output_shows_the_holding() -> None:
    """alvl normal with amv up: AC holds it (masked), and dn behind it is not expected to
    move; alvl normal with amv normal too: the strong prediction did not show (absent, a
    contradiction), and neither did dn's."""
    (held,) = solve(DIAGNOSE, EVIDENT + 'obs("amv",1).', "--opt-mode=optN", "0")
    assert 'masked("pump",-1,"alvl")' in held
    assert not any(a.startswith(("absent(", "contra(")) for a in held), held
    (unmoved,) = solve(DIAGNOSE, EVIDENT + 'obs("amv",0).', "--opt-mode=optN", "0")
    assert {'absent("pump",-1,"alvl")', 'absent("pump",-1,"dn")'} <= unmoved
    assert {'contra("pump",-1,"alvl")', 'contra("pump",-1,"dn")'} <= unmoved
    assert 'masked("pump",-1,"alvl")' not in unmoved


def test_a_deep_prediction_that_reads_normal_is_not_held_against_a_cause() -> None:
    """Beyond evident_depth rules a fast effect may still be too small to read."""
    (model,) = solve(
        DIAGNOSE,
        EVIDENT.replace("evident_depth(3)", "evident_depth(1)") + 'obs("amv",0).',
        "--opt-mode=optN",
        "0",
    )
    assert not any(a.startswith("absent(") for a in model), model


def test_diagnose_unsat_when_nothing_explains() -> None:
    assert solve(DIAGNOSE, GRAPH + 'obs("mv",1). obs("p",0). mode("PC","MAN").') == []


PLAN = ("influence.lp", "plan.lp")
PLANT = (
    'arc("k","sv","mv",1). arc("v","mv","pos",1). arc("f","pos","p",1). arc("c","p","mv",-1). '
    'arc("h","hand","p",-1). arc("s","hand","t",1). '
    'delay("k",0). delay("v",0). delay("f",1). delay("c",0). delay("h",1). delay("s",0). '
    'cond("k","PC","AUTO"). cond("c","PC","AUTO"). '
    'manip("PC.SV","sv"). cost("PC.SV",1). requires("PC.SV","PC","AUTO"). '
    'manip("PC.MV","mv"). cost("PC.MV",2). requires("PC.MV","PC","MAN"). '
    'manip("HV","hand"). cost("HV",1). switch_cost("PC",2). '
    'mode_opt("PC","AUTO"). mode_opt("PC","MAN"). '
    'goal("p"). cur("p",1). protect("t"). cur("t",0). horizon(8). max_steps(3). '
)


def steps(models: list[set[str]]) -> list[set[str]]:
    return [{a for a in m if a.startswith(("act(", "switch("))} for m in models]


PLAN_TABLE = [
    # AUTO: the set point wins (cheaper than an override; the hand valve disturbs t)
    ('mode_init("PC","AUTO").', [{'act("PC.SV",-1,1)'}]),
    # MAN: the output is moved directly, no switch needed (the SV path needs AUTO)
    ('mode_init("PC","MAN").', [{'act("PC.MV",-1,1)'}]),
    # the valve path is broken: only the hand valve is left
    ('mode_init("PC","AUTO"). disabled("v").', [{'act("HV",1,1)'}]),
    # AUTO held and SV excluded: switch-then-override is impossible, the hand valve remains
    ('mode_init("PC","AUTO"). excluded("PC.SV"). hold("PC").', [{'act("HV",1,1)'}]),
    # AUTO, SV and hand valve excluded: switch to MAN first, then move the output
    (
        'mode_init("PC","AUTO"). excluded("PC.SV"). excluded("HV").',
        [{'switch("PC","MAN",1)', 'act("PC.MV",-1,2)'}],
    ),
    # broken valve path and no hand valve: no plan
    ('mode_init("PC","AUTO"). disabled("v"). excluded("HV").', []),
]


@pytest.mark.parametrize(("facts", "expected"), PLAN_TABLE)
def test_plan(facts: str, expected: list[set[str]]) -> None:
    assert steps(solve(PLAN, PLANT + facts, "--opt-mode=opt")) == expected


def test_plan_shows_rejections() -> None:
    (model,) = solve(PLAN, PLANT + 'mode_init("PC","AUTO").', "--opt-mode=opt")
    assert 'rejected("PC.MV",needs_mode("PC","MAN"))' in model
    assert 'rejected("HV",adverse("t",1))' in model
    assert 'serves("PC.SV","p",3)' in model


def test_a_moved_set_point_put_back_is_preferred() -> None:
    """Moving PC.SV also moves the protected t2 (adverse, as the hand valve moves t), so the
    override without side effects wins (switch to MAN, then PC.MV) until PC.SV reads up
    (moved): lowering it then undoes the move, which is neither adverse nor costed."""
    facts = PLANT + 'mode_init("PC","AUTO"). arc("w","sv","t2",1). delay("w",0). '
    facts += 'protect("t2"). cur("t2",0). '
    plain = steps(solve(PLAN, facts, "--opt-mode=opt"))
    assert plain == [{'switch("PC","MAN",1)', 'act("PC.MV",-1,2)'}]
    (model,) = solve(PLAN, facts + 'moved("PC.SV",1).', "--opt-mode=opt")
    assert steps([model]) == [{'act("PC.SV",-1,1)'}]
    assert 'reverting("PC.SV")' in model and not any(a.startswith("adverse(") for a in model)
