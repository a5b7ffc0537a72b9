"""Shorter procedures on purpose: fewer operator actions against the objective.

From the policy's own timed moves, :func:`shorter_moves` removes one move at a time, each time
the one whose loss of reward is least: every candidate removal ("drop" a move, so the value
before it holds longer; or "advance" it, so its value is set at the previous move's minute in
place of that one's) is replayed open loop, all side by side in one batch, and removals that
would need a change beyond an element's rate limit are not candidates. That gives one list of
moves for every count from the policy's down to one. Completed with their end state
(:func:`opsynth.agent.steps.complete`) they are scored by the number of operator actions (every
step: switches, moves, end state) and the reward; :func:`pick` takes the Pareto set and from it
the named variants:

* ``short`` — the fewest actions within ``SHORT_FRACTION`` (0.95) of the best reward,
* ``middle`` — the fewest within ``MIDDLE_FRACTION`` (0.99) of it,
* ``full`` — the procedure as merged from the policy (the coarsest merge of small changes that
  keeps 99 % of the policy's reward), complete.

A variant identical to another (same steps) is left out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from opsynth.agent.episodes import StartStates
from opsynth.agent.spec import Element, EnvSpec
from opsynth.agent.steps import ProcedureStep, moves_of, ordered, replay
from opsynth.simulator.plants import PlantDefinition

SHORT_FRACTION = 0.95
MIDDLE_FRACTION = 0.99
VARIANT_NAMES = ("short", "middle", "full")
LABELS = {
    "short": "Fewest actions",
    "middle": "Middle",
    "full": "Full",
}


def _rechange(
    moves: Sequence[ProcedureStep], initial: dict[str, float]
) -> tuple[ProcedureStep, ...]:
    """Moves with each ``change`` measured again from the value in force before it."""
    last = dict(initial)
    out = []
    for s in ordered(moves):
        assert s.value is not None
        out.append(
            ProcedureStep(
                s.t_min, s.element, s.value, round(s.value - last[s.element], 6), s.unit, "move"
            )
        )
        last[s.element] = s.value
    return tuple(out)


def _within_rate(spec: EnvSpec, moves: Sequence[ProcedureStep]) -> bool:
    step = {e.tag: e.max_step for e in spec.elements}
    return all(abs(s.change or 0.0) <= step[s.element] * (1 + 1e-9) + 1e-9 for s in moves)


def _removals(moves: tuple[ProcedureStep, ...]) -> list[list[ProcedureStep]]:
    """Every list of one move fewer: each move dropped, and each move advanced to the minute
    of the previous move of its element (replacing that one)."""
    out = []
    for i in range(len(moves)):
        out.append([s for j, s in enumerate(moves) if j != i])
        prev = next((j for j in range(i - 1, -1, -1) if moves[j].element == moves[i].element), None)
        if prev is not None:
            advanced = ProcedureStep(
                moves[prev].t_min, moves[i].element, moves[i].value, 0.0, moves[i].unit
            )
            out.append([advanced if j == prev else s for j, s in enumerate(moves) if j != i])
    return out


def shorter_moves(
    spec: EnvSpec,
    starts: StartStates,
    moves: Sequence[ProcedureStep],
    initial: dict[str, float],
    plant: PlantDefinition | None = None,
    min_moves: int = 1,
) -> list[tuple[ProcedureStep, ...]]:
    """Greedy backward elimination from ``moves`` (on row 0 of ``starts``): the best list of
    each length from ``len(moves) - 1`` down to ``min_moves`` (see the module docstring);
    ``initial`` holds each element's value at the start. Longest first."""
    current = _rechange(moves_of(moves), initial)
    chain: list[tuple[ProcedureStep, ...]] = []
    while len(current) > min_moves:
        options = [_rechange(c, initial) for c in _removals(current)]
        options = [c for c in options if _within_rate(spec, c)]
        if not options:
            break
        rollout = replay(spec, starts.take([0] * len(options)), options, plant)
        current = options[int(np.argmax(rollout.total_reward))]
        chain.append(current)
    return chain


def resolution(e: Element) -> float:
    """The finest value an operator reads off the element's faceplate: the power of ten that
    resolves a thousandth of its signal's span (0.001 MPaG, 0.1 %), as the web client shows."""
    sig = e.signal
    return float(10.0 ** math.floor(math.log10((sig.hi - sig.lo) / 1000.0)))


def _on_grid(e: Element, v: float) -> float:
    res = resolution(e)
    return round(float(np.clip(round(v / res) * res, e.lo, e.hi)), 6)


def _rounded(spec: EnvSpec, moves: Sequence[ProcedureStep]) -> list[ProcedureStep]:
    el = {e.tag: e for e in spec.elements}
    return [
        replace(s, value=_on_grid(el[s.element], s.value)) if s.value is not None else s
        for s in moves
    ]


def on_grid(
    spec: EnvSpec, moves: Sequence[ProcedureStep], initial: dict[str, float]
) -> tuple[ProcedureStep, ...]:
    """The moves with their values on the elements' :func:`resolution` (what is shown is what
    is simulated), each change measured again; a move that no longer changes anything is left
    out, and one that rounding would carry past the rate limit is rounded towards the value
    before it."""
    el = {e.tag: e for e in spec.elements}
    last = dict(initial)
    out = []
    for s in ordered(moves_of(moves)):
        assert s.value is not None
        e = el[s.element]
        v = _on_grid(e, s.value)
        if abs(v - last[s.element]) > e.max_step * (1 + 1e-9):
            res = resolution(e)
            room = math.floor(e.max_step / res + 1e-9) * res
            v = round(last[s.element] + math.copysign(room, v - last[s.element]), 6)
        if abs(v - last[s.element]) < 1e-12:
            continue
        out.append(replace(s, value=v, change=round(v - last[s.element], 6)))
        last[s.element] = v
    return tuple(out)


def _nudges(
    spec: EnvSpec, moves: tuple[ProcedureStep, ...], delta: dict[str, float]
) -> list[list[ProcedureStep]]:
    """Every list with one move's value up or down by ``delta`` of its element (inside its
    range, on its :func:`resolution`), or one move a minute earlier or later (not onto another
    move of its element)."""
    el = {e.tag: e for e in spec.elements}
    out = []
    for i, s in enumerate(moves):
        assert s.value is not None
        e = el[s.element]
        for d in (delta[s.element], -delta[s.element]):
            v = _on_grid(e, s.value + d)
            if v != s.value:
                moved = ProcedureStep(s.t_min, s.element, v, 0.0, s.unit)
                out.append([moved if j == i else q for j, q in enumerate(moves)])
        taken = {q.t_min for q in moves if q.element == s.element}
        for dt in (-1, 1):
            t = s.t_min + dt
            if 0 <= t < spec.episode_minutes and t not in taken:
                moved = ProcedureStep(t, s.element, s.value, 0.0, s.unit)
                out.append([moved if j == i else q for j, q in enumerate(moves)])
    return out


def polish(
    spec: EnvSpec,
    starts: StartStates,
    lists: Sequence[Sequence[ProcedureStep]],
    initial: dict[str, float],
    plant: PlantDefinition | None = None,
    rounds: int = 12,
) -> list[tuple[ProcedureStep, ...]]:
    """Each list of moves with its values and minutes improved by a pattern search (on row 0
    of ``starts``), the number of moves kept, its values on the elements' :func:`resolution`
    (what an operator can read and type): per round every one-move nudge of every list
    (:func:`_nudges`, starting at a quarter of each element's rate limit) is replayed, all
    lists in one batch; a list takes its best nudge if it gains reward, else its step halves.
    Rate limits hold throughout (a nudge beyond one is not a candidate)."""
    current = [_rechange(_rounded(spec, moves_of(c)), initial) for c in lists]
    current = [c for c in current if _within_rate(spec, c)]
    if not current:
        return []
    base = replay(spec, starts.take([0] * len(current)), current, plant).total_reward
    reward = [float(r) for r in base]
    deltas = [{e.tag: 0.25 * e.max_step for e in spec.elements} for _ in current]
    for _ in range(rounds):
        options: list[tuple[int, tuple[ProcedureStep, ...]]] = []
        for i, c in enumerate(current):
            for n in _nudges(spec, c, deltas[i]):
                o = _rechange(n, initial)
                if _within_rate(spec, o):
                    options.append((i, o))
        if not options:
            break
        r = replay(spec, starts.take([0] * len(options)), [o for _, o in options], plant)
        gained = [False] * len(current)
        for (i, o), total in zip(options, r.total_reward, strict=True):
            if total > reward[i] + 1e-9:
                reward[i], current[i], gained[i] = float(total), o, True
        for i, g in enumerate(gained):
            if not g:
                deltas[i] = {k: 0.5 * v for k, v in deltas[i].items()}
    return current


@dataclass(frozen=True)
class Scored:
    """A complete step list with its number of actions and reward."""

    index: int  # in the list scored
    actions: int
    reward: float


def pareto(scored: Sequence[Scored]) -> list[Scored]:
    """The non-dominated lists (no other has as few actions and more reward), fewest first."""
    front: list[Scored] = []
    for s in sorted(scored, key=lambda s: (s.actions, -s.reward)):
        if not front or s.reward > front[-1].reward + 1e-9:
            front.append(s)
    return front


def pick(scored: Sequence[Scored], full: int) -> dict[str, Scored]:
    """The named variants (module docstring) from ``scored``; ``full`` is the index of the
    full procedure. Names whose list is another's are left out (short before middle)."""
    by_index = {s.index: s for s in scored}
    front = pareto(scored)
    best = max(s.reward for s in scored)
    out: dict[str, Scored] = {}
    for name, frac in (("short", SHORT_FRACTION), ("middle", MIDDLE_FRACTION)):
        within = [s for s in front if s.reward >= frac * best - 1e-9]
        if within:
            out[name] = within[0]
    out["full"] = by_index[full]
    kept: dict[str, Scored] = {}
    for name in ("full", "short", "middle"):
        fewer = name == "full" or (name in out and out[name].actions < out["full"].actions)
        if name in out and fewer and all(out[name].index != s.index for s in kept.values()):
            kept[name] = out[name]
    return {name: kept[name] for name in VARIANT_NAMES if name in kept}


def shown(picked: dict[str, Scored], variant: str, keep_dominated: bool = True) -> str:
    """The variant whose steps are the procedure's: ``variant`` (``full`` if it is not among
    ``picked``). Without ``keep_dominated`` (the request named no variant, the setting's
    default stands) a variant that another dominates, as few actions or fewer and more
    reward, gives way to the one of those with the most reward: no operator is shown a
    procedure that is both longer and worse than one beside it."""
    name = variant if variant in picked else "full"
    if keep_dominated:
        return name
    mine = picked[name]
    better = [
        n
        for n, sc in picked.items()
        if sc.actions <= mine.actions and sc.reward > mine.reward + 1e-9
    ]
    if not better:
        return name
    return max(better, key=lambda n: (picked[n].reward, -picked[n].actions))
