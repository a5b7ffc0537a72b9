"""The clingo driver: load packaged encodings, add facts, ground, solve under a time limit.

Facts are added through clingo's backend as typed symbols; the encodings are ``.lp`` files in
``planner/encodings`` found with importlib.resources. Solving runs asynchronously and is
cancelled at the time limit, raising ``PlanningTimeoutError``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property
from importlib import resources

import clingo
from clingo import Symbol

from opsynth.planner.errors import PlanningTimeoutError

logger = logging.getLogger(__name__)

Assumption = tuple[Symbol, bool]


@dataclass(frozen=True)
class Model:
    """One answer set: its shown atoms, optimisation cost (highest priority first)."""

    symbols: tuple[Symbol, ...]
    cost: tuple[int, ...]
    optimal: bool

    def atoms(self, name: str, arity: int) -> list[tuple[Symbol, ...]]:
        """Arguments of the shown atoms ``name/arity``."""
        return list(self._by_signature.get((name, arity), ()))

    @cached_property
    def _by_signature(self) -> dict[tuple[str, int], list[tuple[Symbol, ...]]]:
        # one pass over the shown atoms instead of one per predicate asked for
        out: dict[tuple[str, int], list[tuple[Symbol, ...]]] = {}
        for s in self.symbols:
            arguments = tuple(s.arguments)
            out.setdefault((s.name, len(arguments)), []).append(arguments)
        return out


@dataclass(frozen=True)
class Outcome:
    """The result of one solve call."""

    satisfiable: bool
    models: tuple[Model, ...]
    core: tuple[Symbol, ...]  # assumptions in the unsat core (empty when satisfiable)
    solve_s: float


def _clingo_logger(code: clingo.MessageCode, message: str) -> None:
    # AtomUndefined is expected (the facts come through the backend, after the encodings are
    # read); every other message (operation undefined, unbounded variable, ...) is a warning
    level = logging.DEBUG if code == clingo.MessageCode.AtomUndefined else logging.WARNING
    logger.log(level, "clingo %s: %s", code.name, " ".join(message.split()))


def value(symbol: Symbol) -> str | int:
    """A clingo string or number as Python str/int; other terms as their text."""
    if symbol.type == clingo.SymbolType.String:
        return symbol.string
    if symbol.type == clingo.SymbolType.Number:
        return symbol.number
    return str(symbol)


class GroundProgram:
    """Encodings plus facts, ground once, solvable many times under different assumptions.

    ``levels`` are the encoding's optimisation priorities, highest first; model costs are
    reported aligned with them (a level without ground literals costs 0). ``ground_s`` is the
    time spent loading, adding facts and grounding.
    """

    def __init__(
        self,
        encodings: Sequence[str],
        facts: Iterable[Symbol],
        *,
        options: Sequence[str] = (),
        stage: str = "solving",
        levels: Sequence[int] = (),
    ) -> None:
        start = time.perf_counter()
        self.stage = stage
        self.levels = tuple(levels)
        self.control = clingo.Control(list(options), logger=_clingo_logger, message_limit=200)
        for name in encodings:
            resource = resources.files("opsynth.planner") / "encodings" / name
            with resources.as_file(resource) as path:
                self.control.load(str(path))
        with self.control.backend() as backend:
            for symbol in facts:
                backend.add_rule([backend.add_atom(symbol)])
        self.control.ground([("base", [])])
        self.ground_s = time.perf_counter() - start

    def solve(self, assumptions: Sequence[Assumption], timeout_s: float) -> Outcome:
        """Solve; collect optimal models (or all models if not optimising) and the core."""
        present: list[Assumption] = []
        literal_of: dict[int, Symbol] = {}
        for symbol, truth in assumptions:
            found = self.control.symbolic_atoms[symbol]
            if found is not None:
                present.append((symbol, truth))
                literal_of[found.literal] = symbol
        models: list[Model] = []
        core: list[int] = []

        def on_model(model: clingo.Model) -> None:
            cost = tuple(model.cost)
            if self.levels:
                by_level = dict(zip(model.priority, model.cost, strict=True))
                cost = tuple(by_level.get(level, 0) for level in self.levels)
            models.append(Model(tuple(model.symbols(shown=True)), cost, model.optimality_proven))

        def on_core(literals: Sequence[int]) -> None:
            core.extend(literals)

        # the stage's time limit covers its grounding too (a limit the grounding already used
        # up fails at once, whatever the solver would have done)
        remaining = timeout_s - self.ground_s
        if remaining <= 0:
            raise PlanningTimeoutError(self.stage, timeout_s)
        start = time.perf_counter()
        with self.control.solve(
            assumptions=present, on_model=on_model, on_core=on_core, async_=True
        ) as handle:
            if not handle.wait(remaining):
                handle.cancel()
                raise PlanningTimeoutError(self.stage, timeout_s)
            result = handle.get()
        elapsed = time.perf_counter() - start
        core_symbols = tuple(literal_of[lit] for lit in core if lit in literal_of)
        return Outcome(bool(result.satisfiable), tuple(models), core_symbols, elapsed)

    def minimal_core(
        self, assumptions: Sequence[Assumption], timeout_s: float
    ) -> tuple[Symbol, ...]:
        """A subset-minimal set of true assumptions that is unsatisfiable with the program.

        Starts from the solver's core and drops each assumption that is not needed
        (deletion-based minimisation; cores here are a handful of literals).
        """
        fixed_false: list[Assumption] = [(s, v) for s, v in assumptions if not v]
        outcome = self.solve(assumptions, timeout_s)
        if outcome.satisfiable:
            return ()
        core = list(outcome.core) or [s for s, v in assumptions if v]
        index = 0
        while index < len(core):
            trial = core[:index] + core[index + 1 :]
            probe: list[Assumption] = [(s, True) for s in trial]
            if self.solve(probe + fixed_false, timeout_s).satisfiable:
                index += 1  # core[index] is needed
            else:
                core = trial
        return tuple(core)
