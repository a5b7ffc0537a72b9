"""The clingo driver: load packaged encodings, add facts, ground, solve under a time limit.

Facts are added through clingo's backend as typed symbols; the encodings are ``.lp`` files in
``planner/encodings`` found with importlib.resources. Solving runs asynchronously and is
cancelled at the time limit, raising ``PlanningTimeoutError``.

The time limit is one :class:`Deadline` for a whole planning call when one is active
(:func:`within`; ``planner.plan`` and ``planner.why_not`` open one): every program ground and
every solve of the call, the unsat-core loop included, draws on the same absolute deadline.
Grounding cannot be interrupted in-process, so it is checked before and after; the planner's
child process (``planner.bounded``) is killed at the deadline, grounding or not.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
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


class Deadline:
    """One absolute deadline (``time.monotonic``) for everything a planning call grounds and
    solves. ``seconds`` is the limit it was started with and ``limit`` what set it (a setting
    or a knowledge-base field), both named in the ``PlanningTimeoutError`` it raises.
    ``stage`` is what the planner is doing (``on_stage`` is told each change: the child
    process reports it to its parent, which names it when it kills the child)."""

    def __init__(
        self,
        seconds: float,
        limit: str = "planner.timeout_s",
        *,
        at: float | None = None,
        on_stage: Callable[[str], None] | None = None,
    ) -> None:
        self.seconds = seconds
        self.limit = limit
        self.at = time.monotonic() + seconds if at is None else at
        self.stage = "planning"
        self.on_stage = on_stage

    def remaining(self) -> float:
        return self.at - time.monotonic()

    def enter(self, stage: str) -> None:
        self.stage = stage
        if self.on_stage is not None:
            self.on_stage(stage)

    def expired(self, stage: str | None = None) -> PlanningTimeoutError:
        return PlanningTimeoutError(stage or self.stage, self.seconds, self.limit)

    def check(self, stage: str | None = None) -> float:
        """The seconds left; ``PlanningTimeoutError`` if none are."""
        left = self.remaining()
        if left <= 0:
            raise self.expired(stage)
        return left


_active: ContextVar[Deadline | None] = ContextVar("opsynth_planner_deadline", default=None)


def active_deadline() -> Deadline | None:
    """The deadline of the planning call in progress (None outside one)."""
    return _active.get()


@contextmanager
def within(deadline: Deadline) -> Iterator[Deadline]:
    """Run the enclosed planning under ``deadline``; inside an earlier deadline, the earlier
    of the two holds (a nested call cannot extend its caller's time)."""
    outer = _active.get()
    chosen = outer if outer is not None and outer.at <= deadline.at else deadline
    token = _active.set(chosen)
    try:
        yield chosen
    finally:
        _active.reset(token)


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
    time spent loading, adding facts and grounding. Under an active :class:`Deadline` the
    grounding is checked against it before and after, and every solve waits at most until it.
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
        self.deadline = _active.get()
        if self.deadline is not None:
            self.deadline.enter(f"grounding for {stage}")
            self.deadline.check()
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
        if self.deadline is not None:
            self.deadline.check()

    def solve(self, assumptions: Sequence[Assumption], timeout_s: float) -> Outcome:
        """Solve; collect optimal models (or all models if not optimising) and the core.

        ``timeout_s`` bounds this stage (its grounding included) when no deadline is active;
        under one, the deadline alone does."""
        return self._solve(assumptions, timeout_s, f"solving for {self.stage}")

    def _solve(self, assumptions: Sequence[Assumption], timeout_s: float, step: str) -> Outcome:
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

        # the deadline of the call in progress (a program may be reused across calls: the
        # diagnosis's is ground once per base); the one it was ground under otherwise
        deadline = _active.get() or self.deadline
        if deadline is not None:
            deadline.enter(step)
            remaining = deadline.check()
            expired = deadline.expired()
        else:
            # the stage's time limit covers its grounding too (a limit the grounding already
            # used up fails at once, whatever the solver would have done)
            remaining = timeout_s - self.ground_s
            expired = PlanningTimeoutError(self.stage, timeout_s)
            if remaining <= 0:
                raise expired
        start = time.perf_counter()
        with self.control.solve(
            assumptions=present, on_model=on_model, on_core=on_core, async_=True
        ) as handle:
            if not handle.wait(remaining):
                handle.cancel()
                raise expired
            result = handle.get()
        elapsed = time.perf_counter() - start
        core_symbols = tuple(literal_of[lit] for lit in core if lit in literal_of)
        return Outcome(bool(result.satisfiable), tuple(models), core_symbols, elapsed)

    def minimal_core(
        self, assumptions: Sequence[Assumption], timeout_s: float
    ) -> tuple[Symbol, ...]:
        """A subset-minimal set of true assumptions that is unsatisfiable with the program.

        Starts from the solver's core and drops each assumption that is not needed
        (deletion-based minimisation; cores here are a handful of literals). Under a deadline
        the whole loop draws on it (a stage named "unsat core for ...").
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
            step = f"unsat core for {self.stage}"
            if self._solve(probe + fixed_false, timeout_s, step).satisfiable:
                index += 1  # core[index] is needed
            else:
                core = trial
        return tuple(core)
