"""The reason table (planner/reasons.py) and the encodings stay paired: parsed, not grepped."""

from __future__ import annotations

from importlib import resources

import clingo.ast as ast
import pytest

from opsynth.planner.reasons import (
    ASSUMPTIONS,
    BLOCKED_CONTEXT,
    BLOCKED_REASONS,
    REJECTION_REASONS,
    ReasonTemplate,
)

ENCODINGS = resources.files("opsynth.planner") / "encodings"


def _statements() -> list[ast.AST]:
    out: list[ast.AST] = []
    for lp in sorted(p for p in ENCODINGS.iterdir() if p.name.endswith(".lp")):
        ast.parse_string(lp.read_text(encoding="utf-8"), out.append)
    return out


def _name_arity(term: ast.AST) -> tuple[str, int]:
    if term.ast_type is ast.ASTType.Function:
        return term.name, len(term.arguments)
    if term.ast_type is ast.ASTType.SymbolicTerm:  # a constant such as not_needed
        return str(term.symbol), 0
    raise AssertionError(f"unexpected reason term {term}")


def heads(predicate: str) -> set[tuple[str, int]]:
    """(name, arity) of the second argument of every ``predicate(_, Why)`` rule head."""
    found: set[tuple[str, int]] = set()
    for stm in _statements():
        if stm.ast_type is not ast.ASTType.Rule or stm.head.ast_type is not ast.ASTType.Literal:
            continue  # choice rules and aggregates in heads show no reasons
        if stm.head.atom.ast_type is not ast.ASTType.SymbolicAtom:
            continue  # integrity constraints
        atom = stm.head.atom.symbol
        if atom.ast_type is ast.ASTType.Function and atom.name == predicate:
            assert len(atom.arguments) == 2, str(stm)
            found.add(_name_arity(atom.arguments[1]))
    return found


def externals() -> set[tuple[str, int]]:
    found: set[tuple[str, int]] = set()
    for stm in _statements():
        if stm.ast_type is ast.ASTType.External:
            found.add(_name_arity(stm.atom.symbol))
    return found


# diagnose.lp's assumptions: its cores are reported by the diagnosis step, not the reason table
DIAGNOSIS_EXTERNALS = {("obs_on", 2), ("frozen_on", 1)}


def _signature(table: tuple[ReasonTemplate, ...]) -> set[tuple[str, int]]:
    return {(r.code, r.arity) for r in table}


@pytest.mark.parametrize(
    ("table", "found"),
    [
        (REJECTION_REASONS, lambda: heads("rejected")),
        (BLOCKED_REASONS, lambda: heads("why_blocked")),
        (ASSUMPTIONS, lambda: {e for e in externals() if e not in DIAGNOSIS_EXTERNALS}),
    ],
    ids=["rejected", "why_blocked", "assumptions"],
)
def test_every_encoded_reason_has_an_entry_and_every_entry_is_encoded(table, found) -> None:
    encoded = found()
    assert encoded, "no heads found: the parser walk is broken"
    listed = _signature(table)
    assert encoded - listed == set(), "shown in the encodings, missing in planner/reasons.py"
    assert listed - encoded == set(), "in planner/reasons.py, used by no encoding"
    assert len({r.code for r in table}) == len(table)


def test_the_diagnosis_externals_are_not_reasons() -> None:
    # obs_on and frozen_on are diagnose.lp's assumptions; the diagnosis step reports their core
    assert externals() >= DIAGNOSIS_EXTERNALS


@pytest.mark.parametrize(
    ("entry", "context"),
    [(r, ()) for r in REJECTION_REASONS + ASSUMPTIONS]
    + [(r, BLOCKED_CONTEXT) for r in BLOCKED_REASONS],
    ids=lambda x: x.code if isinstance(x, ReasonTemplate) else "",
)
def test_every_template_uses_only_fields_its_arguments_provide(entry, context) -> None:
    assert entry.placeholders() <= entry.fields(context), entry.code
