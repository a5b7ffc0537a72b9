"""An operator's step list: mode switches, moves and the end state, and its replay.

A procedure is carried out as a list of :class:`ProcedureStep` s, each one operator action at a
minute after the procedure start:

* ``"mode"`` — switch a controller (``element`` is its id, ``mode`` the new mode): MAN at t+0
  for every element that is a controller output, AUTO again at the hand-back;
* ``"move"`` — set ``element`` to ``value`` (a change of ``change`` from the value in force);
* ``"end"`` — the end state: a set value back to its normal value (or left at a stated one),
  once the simulated target has settled.

:func:`replay` runs step lists open loop on the simulator, several side by side, exactly as an
operator following them would: values held between steps, the hand-back switching the loop to
AUTO (bumpless: the PID's integral tracked the output in MAN), the end moves simulated.
:func:`complete` turns timed moves into a complete list: the switches to MAN first, the moves,
and the earliest end state (set values back to normal, controllers back to AUTO) after which
the target stays inside its settle band to the end of the horizon, found by replaying every
candidate hand-back minute in one batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from opsynth.agent.episodes import MANUAL, EpisodeBatch, StartStates
from opsynth.agent.rollout import BatchRollout, Recorder
from opsynth.agent.spec import Element, EnvSpec
from opsynth.simulator.plants import PlantDefinition

FloatArray = NDArray[np.float64]

AUTO = "AUTO"  # the mode a controller is handed back in (every plant's modes have it)
# An end state is taken at the earliest safe minute whose reward keeps this much of the best
# hand-back minute's.
KEEP_END_REWARD = 0.99

Action = Literal["mode", "move", "end"]


@dataclass(frozen=True)
class ProcedureStep:
    """At ``t_min`` after the procedure start, one operator action (see the module docstring).

    A move or an end step sets ``element`` to ``value`` (a change of ``change`` from the value
    in force before) in ``unit`` (values rounded to 1e-6); a mode step switches the controller
    ``element`` to ``mode`` (``value`` and ``change`` None, ``unit`` empty). ``note`` says why,
    in plant words, where a step needs it (the switches and the end state).
    """

    t_min: int
    element: str
    value: float | None
    change: float | None
    unit: str
    action: Action = "move"
    mode: str | None = None
    note: str = ""


def mode_step(t_min: int, controller: str, mode: str, note: str = "") -> ProcedureStep:
    """The step "switch ``controller`` to ``mode``"."""
    return ProcedureStep(t_min, controller, None, None, "", "mode", mode, note)


def moves_of(steps: Sequence[ProcedureStep]) -> tuple[ProcedureStep, ...]:
    """The moves of a step list (no switches, no end state)."""
    return tuple(s for s in steps if s.action == "move")


def switched(elements: Sequence[Element]) -> tuple[str, ...]:
    """The controllers the elements put in MAN, each once, in element order."""
    return tuple(dict.fromkeys(c for e in elements if (c := e.manual_controller) is not None))


def _order(s: ProcedureStep) -> tuple[int, int]:
    rank = {"mode": 0, "move": 1, "end": 2}[s.action]
    if s.action == "mode" and s.mode == AUTO:
        rank = 3  # the hand-back comes after the end moves of its minute
    return s.t_min, rank


def ordered(steps: Sequence[ProcedureStep]) -> tuple[ProcedureStep, ...]:
    """Steps by minute; within a minute: switches to MAN, moves, end moves, hand-backs."""
    return tuple(sorted(steps, key=_order))


def replay(
    spec: EnvSpec,
    starts: StartStates,
    schedules: Sequence[Sequence[ProcedureStep]],
    plant: PlantDefinition | None = None,
) -> BatchRollout:
    """Run each step list of ``schedules`` open loop on its row of ``starts`` (one start
    state each, e.g. ``starts.take([0] * n)``).

    Every element is held at its value in force (its reading at the procedure start until a
    step sets it); a controller output is set only while its controller is in MAN, which it
    is from t+0 (as in training) until the step handing it back to AUTO. ``values`` of the
    rollout are the element readings at the start of each minute (after that minute's steps).
    Values outside an element's range or beyond its rate limit are refused, not clipped.
    """
    if len(schedules) != starts.m:
        raise ValueError(f"{len(schedules)} step lists for {starts.m} start states")
    els = spec.elements
    col = {e.tag: j for j, e in enumerate(els)}
    T, m, k = spec.episode_minutes, starts.m, len(els)
    batch = EpisodeBatch(spec, plant)
    batch.begin(starts, manipulate=True)  # the switches to MAN of t+0
    running = batch.plant
    assert running is not None
    tags = [e.tag for e in els]
    first = running.read(tags)
    target = np.full((m, T, k), np.nan)  # what the steps ask, NaN: nothing set this minute
    handback: dict[tuple[int, str], list[int]] = {}  # (minute, controller) -> rows
    manual_until = np.full((m, k), T)  # a controller output is set before this minute
    for r, steps in enumerate(schedules):
        for s in steps:
            if not 0 <= s.t_min < T:
                raise ValueError(f"step at t+{s.t_min} is outside the episode (0..{T - 1})")
            if s.action == "mode":
                if s.mode == AUTO:
                    handback.setdefault((s.t_min, s.element), []).append(r)
                    for j, e in enumerate(els):
                        if e.manual_controller == s.element:
                            manual_until[r, j] = min(manual_until[r, j], s.t_min)
                elif s.mode != MANUAL or s.t_min != 0:
                    raise ValueError(
                        f"unsupported switch of {s.element} to {s.mode} at t+{s.t_min}"
                    )
                continue
            if s.element not in col or s.value is None:
                raise ValueError(f"step {s.action} of {s.element!r}: not an element with a value")
            target[r, s.t_min, col[s.element]] = s.value
    # values in force: forward-filled from the readings at the start
    held = np.empty((m, T, k))
    now = np.stack([first[t] for t in tags], axis=1)
    for t in range(T):
        now = np.where(np.isnan(target[:, t]), now, target[:, t])
        held[:, t] = now
    lo = np.array([e.lo for e in els]) - 1e-9
    hi = np.array([e.hi for e in els]) + 1e-9
    step = np.array([e.max_step for e in els]) * (1 + 1e-9) + 1e-9
    prev = np.concatenate([np.stack([first[t] for t in tags], axis=1)[:, None], held[:, :-1]], 1)
    asked = ~np.isnan(target)
    bad = asked & ((held < lo) | (held > hi) | (np.abs(held - prev) > step))
    if bad.any():
        r, t, j = map(int, np.argwhere(bad)[0])
        raise ValueError(
            f"step list {r}: {els[j].tag} = {held[r, t, j]:g} at t+{t} is outside its range "
            f"{els[j].lo:g}..{els[j].hi:g} or beyond its rate limit {els[j].max_step:g} per minute"
        )
    manual = np.array([e.manual_controller is not None for e in els])
    rec = Recorder(batch, T, m)
    values = np.empty((m, T, k))
    for t in range(T):
        for (minute, controller), back in handback.items():
            if minute == t:
                running.set_mode(controller, AUTO, plants=np.array(back))
        for j, e in enumerate(els):
            rows = np.flatnonzero(~manual[j] | (t < manual_until[:, j]))
            if len(rows):
                running.set(e.tag, held[rows, t, j], plants=rows)
        in_force = running.read(tags)
        values[:, t] = np.stack([in_force[tag] for tag in tags], axis=1)
        rec.record(t, batch.advance())
    return rec.rollout(values)


@dataclass(frozen=True)
class Completed:
    """A complete step list, its rollout row, and when its end state is reached."""

    steps: tuple[ProcedureStep, ...]
    end_min: int | None  # the hand-back / end-state minute (None: no end state was needed)
    settled: bool  # the target stays inside its settle band from ``end_min`` on


def _end_steps(
    spec: EnvSpec,
    moves: Sequence[ProcedureStep],
    initial: dict[str, float],
    t_end: int,
    band_note: str,
) -> list[ProcedureStep] | None:
    """The end state at ``t_end``: each set value moved since the start ramps back to its
    normal value (at most its rate limit a minute; to the end of the element's range where
    that stops short of normal, a stated value), then every switched controller goes back to
    AUTO; None if the ramp does not fit in the episode."""
    out: list[ProcedureStep] = []
    last = dict(initial)
    for s in moves:
        if s.t_min < t_end and s.value is not None:
            last[s.element] = s.value
    ramp_end = t_end
    for e in spec.elements:
        if e.manual_controller is not None:
            continue
        normal = e.signal.normal
        end = min(max(normal, e.lo), e.hi)  # the plan's range may stop short of normal
        to = (
            f"back to normal {normal:g} {e.unit}"
            if end == normal
            else f"to {end:g} {e.unit}, the end of its range (normal {normal:g})"
        )
        normal = end
        v = last[e.tag]
        if abs(v - normal) < 1e-9:
            continue
        # each value of the ramp one rate limit from the one before, rounded (6 decimals)
        # towards it: rounded away, a step could exceed the rate limit (by < 1e-6)
        goal, sign = round(float(normal), 6), float(np.sign(normal - v))
        toward = np.floor if sign > 0 else np.ceil
        ramp: list[float] = []
        prev = v
        while abs(goal - prev) > e.max_step:
            nv = float(toward((prev + sign * e.max_step) * 1e6) / 1e6)
            ramp.append(nv if nv != prev else prev + sign * e.max_step)
            prev = ramp[-1]
        ramp.append(goal)
        n = len(ramp)
        if t_end + n > spec.episode_minutes:
            return None
        for i, (before, nv) in enumerate(zip([v, *ramp], ramp, strict=False), start=1):
            note = f"{e.tag} {to}: {band_note}" if i == n else ""
            out.append(
                ProcedureStep(
                    t_end + i - 1, e.tag, nv, round(nv - before, 6), e.unit, "end", None, note
                )
            )
        ramp_end = max(ramp_end, t_end + n - 1)
    for c in switched(spec.elements):
        out.append(mode_step(ramp_end, c, AUTO, f"hand {c} back to AUTO: {band_note}"))
    return out


def complete(
    spec: EnvSpec,
    starts: StartStates,
    candidates: Sequence[Sequence[ProcedureStep]],
    plant: PlantDefinition | None = None,
    keep_reward: float = KEEP_END_REWARD,
) -> tuple[list[Completed], BatchRollout]:
    """Each list of timed moves of ``candidates`` as a complete step list, on row 0 of
    ``starts``: the switches to MAN at t+0, the moves before the end state, the end state.

    For every minute after the first move (moves after it are dropped: the hand-back ends
    them) the end state is replayed, all candidates and minutes in one batch; the end is the
    earliest minute after which the target stays inside the objective's settle band to the end
    of the horizon (and nothing trips) whose reward keeps ``keep_reward`` of the best end
    minute's; if no minute is safe, the best one, said so in its notes. A list with no moves
    is returned as it is (nothing to switch or hand back). Returns the completed lists and
    their rollout (row i is candidate i).
    """
    obj = spec.objective
    T = spec.episode_minutes
    first = EpisodeBatch(spec, plant)
    first.begin(starts.take([0]), manipulate=True)
    initial = {e.tag: float(first.values[0, j]) for j, e in enumerate(spec.elements)}
    unit = spec.definition().signal(obj.target).unit
    band = f"±{obj.settle_band:g} {unit}".strip()
    begin = [
        mode_step(
            0,
            c,
            MANUAL,
            f"{c} to MAN so that "
            + ", ".join(e.tag for e in spec.elements if e.manual_controller == c)
            + " can be moved",
        )
        for c in switched(spec.elements)
    ]

    def steps_for(moves: Sequence[ProcedureStep], t_end: int, note: str = "") -> list[Any]:
        end = _end_steps(spec, moves, initial, t_end, note) if t_end < T else []
        if end is None:
            return []
        return [*begin, *(s for s in moves if s.t_min < t_end), *end]

    rows: list[tuple[int, int]] = []  # (candidate, end minute; T: no end, -1: no moves)
    schedules: list[tuple[ProcedureStep, ...]] = []
    lists = [ordered(moves_of(c)) for c in candidates]
    for i, mv in enumerate(lists):
        if not mv:
            rows.append((i, -1))
            schedules.append(())
            continue
        for t_end in range(mv[0].t_min + 1, T + 1):
            steps = steps_for(mv, t_end)
            if steps:
                rows.append((i, t_end))
                schedules.append(ordered(steps))
    rollout = replay(spec, starts.take([0] * len(rows)), schedules, plant)
    e = np.abs(rollout.signals[obj.target][:, 1:] - obj.normal)  # minutes t+1 .. T
    total = rollout.total_reward
    chosen: list[Completed] = []
    picked: list[int] = []
    for i, mv in enumerate(lists):
        mine = [j for j, r in enumerate(rows) if r[0] == i]
        if rows[mine[0]][1] < 0:
            chosen.append(Completed((), None, True))
            picked.append(mine[0])
            continue
        best = max(float(total[j]) for j in mine)
        ends = [j for j in mine if rows[j][1] < T]
        ok = [
            j
            for j in ends
            if (e[j, rows[j][1] :] < obj.settle_band).all()
            and not rollout.tripped[j]
            and total[j] >= keep_reward * best
        ]
        if ok:
            j = min(ok, key=lambda j: rows[j][1])
        elif ends:
            j = max(ends, key=lambda j: (float(total[j]), rows[j][1]))
        else:
            j = mine[-1]
        t_end = rows[j][1]
        if t_end >= T:
            chosen.append(Completed(schedules[j], None, False))
        else:
            note = (
                f"{obj.target} inside {band} of {obj.normal:g} from t+{t_end} and settled"
                if ok
                else f"{obj.target} not settled inside {band} of {obj.normal:g} by t+{T}; "
                f"this minute loses the least, watch {obj.target}"
            )
            chosen.append(Completed(ordered(steps_for(mv, t_end, note)), t_end, bool(ok)))
        picked.append(j)
    return chosen, _rows(rollout, picked)


def _rows(r: BatchRollout, rows: Sequence[int]) -> BatchRollout:
    idx = np.asarray(rows, dtype=np.int64)
    return BatchRollout(
        r.t_min,
        {tag: s[idx] for tag, s in r.signals.items()},
        None if r.values is None else r.values[idx],
        r.reward[idx],
        r.tripped[idx],
        r.trip_step[idx],
        r.observations[idx],
    )
