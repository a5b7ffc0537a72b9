"""From a trained policy to a Procedure: complete timed steps, variants, trajectories, KPIs and
a limit check.

The policy is rolled out deterministically on the requested scenario; its per-minute values
become timed moves (a change smaller than the element's tolerance is merged into the next
step, measured from the last value actually emitted). Each list of moves is completed with
what an operator does around it (:mod:`opsynth.agent.steps`: the switch to MAN of every
controller whose output is moved, the end state with the set values back to normal and the
hand-back to AUTO at the earliest minute the target has settled) and replayed open loop, end
state included, so the "proposed" trajectory is exactly what an operator following the steps
would see. Shorter lists (:mod:`opsynth.agent.variants`) give the variants: the fewest
actions within 95 % of the best reward, a middle one, the full one. PID alone and the oracle
run beside it on the same start state.

The objects are frozen dataclasses whose fields are their JSON form: the service serialises
them once, at its edge. :func:`synthesize_procedure` is the one way from a policy to the
procedure an operator gets; :func:`hold_procedure` is the procedure "change nothing", in the
same shape.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from opsynth.agent.baselines import OracleCache, OracleResult, oracle
from opsynth.agent.episodes import StartStates, warm_up
from opsynth.agent.rollout import BatchPolicy, BatchRollout, run_pid, run_policy
from opsynth.agent.spec import Element, EnvSpec, Objective, plant_definition
from opsynth.agent.steps import Completed, ProcedureStep, complete
from opsynth.agent.variants import (
    LABELS,
    VARIANT_NAMES,
    Scored,
    on_grid,
    pick,
    polish,
    shorter_moves,
)
from opsynth.agent.variants import shown as shown_variant
from opsynth.simulator.plants import DEFAULT_PLANT
from opsynth.simulator.run import RewardSeries, ScenarioValues
from opsynth.simulator.signals import Signal

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

DEFAULT_TOLERANCE_FRACTION = 0.005  # of an element's range
# Coarsest first: the fraction of each element's range below which a change is merged into
# the step before. An operator reads a few deliberate moves better than a drizzle of tiny ones.
MERGE_FRACTIONS = (0.05, 0.02, 0.01, 0.005)
HOLD_NOTE = "no manipulation needed: the goal already holds"
DEFAULT_VARIANT = "full"  # the variant whose steps are the procedure's (short, middle, full)
# The search for shorter procedures starts from the coarsest merge with at least this many
# moves, thinned to CHAIN_MAX_MOVES; lists of up to POLISH_MAX_MOVES moves are polished.
CHAIN_FROM_MOVES = 8
CHAIN_MAX_MOVES = 16
POLISH_MAX_MOVES = 6
POLISH_ROUNDS = 8


def _f(x: float) -> float | None:
    """A JSON-safe float (None for NaN / inf)."""
    return float(x) if np.isfinite(x) else None


@dataclass(frozen=True)
class Trajectory:
    """One run minute by minute: every sensor (t = 0..T; None where a value is not finite),
    the element values in force during each minute (T entries; empty for PID alone) and the
    reward per step."""

    label: str
    t_min: tuple[float, ...]
    signals: dict[str, tuple[float | None, ...]]
    values: dict[str, tuple[float, ...]]
    reward: RewardSeries
    tripped: bool
    trip_min: int | None

    @classmethod
    def from_rollout(
        cls, label: str, r: BatchRollout, elements: Sequence[Element], row: int = 0
    ) -> Trajectory:
        values: dict[str, tuple[float, ...]] = {}
        if r.values is not None:
            values = {e.tag: tuple(map(float, r.values[row, :, j])) for j, e in enumerate(elements)}
        reward = tuple(map(float, r.reward[row]))
        return cls(
            label,
            tuple(map(float, r.t_min)),
            {tag: tuple(_f(v) for v in s[row]) for tag, s in r.signals.items()},
            values,
            RewardSeries(reward, float(sum(reward))),
            bool(r.tripped[row]),
            int(r.trip_step[row]) if r.tripped[row] else None,
        )

    @property
    def total_reward(self) -> float:
        return self.reward.total

    def series(self, tag: str) -> FloatArray:
        """The signal ``tag`` as floats (NaN where it was not finite)."""
        return np.array([np.nan if v is None else v for v in self.signals[tag]], dtype=float)


@dataclass(frozen=True)
class Kpis:
    """Figures of one run on the objective's target.

    ``reward`` cumulative objective reward; ``iae`` Σ|s − σ|·1 min over the T minutes (unit ·
    min); ``peak_deviation`` max |s − σ|; ``settle_min`` first minute after which |s − σ| stays
    below the objective's ``settle_band`` to the end (None if it never does);
    ``limit_margin`` the smallest margin to any alarm or trip limit of the signal table over
    the run, as a fraction of the normal-to-limit distance (1 at normal, 0 at the limit,
    negative beyond; None if no limited tag is recorded), with the tag and limit where it
    occurs.
    """

    reward: float
    iae: float
    peak_deviation: float
    settle_min: int | None
    limit_margin: float | None
    limit_margin_tag: str
    limit_margin_kind: str
    tripped: bool


@dataclass(frozen=True)
class LimitViolation:
    """A run crossed a limit: first minute, worst value."""

    run: str
    tag: str
    kind: str  # alarm_lo | alarm_hi | trip_lo | trip_hi
    limit: float
    t_min: float
    worst: float


@dataclass(frozen=True)
class LimitCheck:
    """Every alarm or trip limit crossed, per run; ``ok`` is about the proposed procedure."""

    ok: bool
    violations: tuple[LimitViolation, ...]


def _limits(sig: Signal) -> list[tuple[str, float]]:
    out = []
    for kind in ("alarm_lo", "alarm_hi", "trip_lo", "trip_hi"):
        limit = getattr(sig, kind)
        if limit is not None:
            out.append((kind, float(limit)))
    return out


def limited_signals(plant: str = DEFAULT_PLANT) -> tuple[Signal, ...]:
    """The rows of ``plant``'s signal table with an alarm or a trip limit, in table order."""
    return tuple(s for s in plant_definition(plant).signals if _limits(s))


def compute_kpis(objective: Objective, traj: Trajectory) -> Kpis:
    """The KPIs of one trajectory (see :class:`Kpis`), against the limits of the objective's
    plant."""
    e = np.abs(traj.series(objective.target) - objective.normal)
    outside = np.flatnonzero(e >= objective.settle_band)
    if len(outside) == 0:
        settle: int | None = 0
    elif outside[-1] == len(e) - 1:
        settle = None
    else:
        settle = int(traj.t_min[outside[-1] + 1])
    margin, where, which = np.inf, "", ""
    for sig in limited_signals(objective.plant):
        tag = sig.tag
        if tag not in traj.signals:
            continue
        v = traj.series(tag)
        normal = sig.normal
        for kind, limit in _limits(sig):
            if limit == normal:
                continue
            m = float(np.min((limit - v) / (limit - normal)))
            if m < margin:
                margin, where, which = m, tag, kind
    return Kpis(
        reward=traj.total_reward,
        iae=float(e[1:].sum()),
        peak_deviation=float(e.max()),
        settle_min=settle,
        limit_margin=_f(margin),
        limit_margin_tag=where,
        limit_margin_kind=which,
        tripped=traj.tripped,
    )


def check_limits(trajectories: Mapping[str, Trajectory], plant: str = DEFAULT_PLANT) -> LimitCheck:
    """Every alarm/trip limit of ``plant``'s signal table crossed in each run (first minute
    and worst value)."""
    found: list[LimitViolation] = []
    limited = limited_signals(plant)
    for run, traj in trajectories.items():
        for sig in limited:
            tag = sig.tag
            if tag not in traj.signals:
                continue
            v = traj.series(tag)
            for kind, limit in _limits(sig):
                bad = v > limit if kind.endswith("_hi") else v < limit
                if bad.any():
                    worst = float(v.max() if kind.endswith("_hi") else v.min())
                    t = traj.t_min[int(np.flatnonzero(bad)[0])]
                    found.append(LimitViolation(run, tag, kind, limit, t, worst))
    ok = not any(v.run == "proposed" for v in found)
    return LimitCheck(ok, tuple(found))


def extract_steps(
    values: FloatArray,
    initial: FloatArray,
    elements: Sequence[Element],
    tolerance: Mapping[str, float],
) -> tuple[tuple[ProcedureStep, ...], FloatArray]:
    """Timed steps from per-minute values (T, k), and the values in force under them.

    A step is emitted at minute t for element j when its value differs from the last emitted
    one (or the initial value) by at least ``tolerance[tag]``; smaller changes are merged
    into a later step.
    """
    T = values.shape[0]
    last = np.asarray(initial, dtype=float).copy()
    in_force = np.empty_like(values)
    steps: list[ProcedureStep] = []
    for t in range(T):
        for j, e in enumerate(elements):
            change = values[t, j] - last[j]
            if abs(change) >= tolerance[e.tag]:
                steps.append(
                    ProcedureStep(
                        t, e.tag, round(float(values[t, j]), 6), round(float(change), 6), e.unit
                    )
                )
                last[j] = values[t, j]
        in_force[t] = last
    return tuple(steps), in_force


@dataclass(frozen=True)
class Variant:
    """One procedure of the Pareto set (:mod:`opsynth.agent.variants`): ``name`` (short,
    middle, full) and its ``label``, its complete ``steps`` and their number ``actions`` (every
    step counts: switches, moves, end state), the KPIs and trajectory of the steps replayed
    alone, the minute of its end state (``end_min``, None if it has none inside the horizon)
    and whether the target had settled then, its reward as a fraction of the best variant's
    (``of_best``) and of the oracle's (``of_oracle``), whether it is the one shown first
    (``default``) and its limit check."""

    name: str
    label: str
    steps: tuple[ProcedureStep, ...]
    actions: int
    kpis: Kpis
    trajectory: Trajectory
    end_min: int | None
    settled: bool
    of_best: float
    of_oracle: float | None
    default: bool = False
    limit_check: LimitCheck = field(default_factory=lambda: LimitCheck(True, ()))


@dataclass(frozen=True)
class Procedure:
    """The synthesized procedure for one scenario, with its evidence.

    ``steps`` are complete (switches to MAN, moves, end state with the hand-back to AUTO) and
    are the steps of the variant ``default_variant`` of ``variants`` (the Pareto set of
    operator actions against reward; empty for :func:`hold_procedure`); ``kpis`` has the runs
    "proposed" (those steps replayed open loop, end state included), "pid" and "oracle";
    ``end_min`` is the minute of the end state (None if none); ``policy_reward`` is the
    closed-loop policy's reward before small changes were merged (None for
    :func:`hold_procedure`); ``note`` says why there are no steps, if there are none;
    ``plant`` is the id of the plant it is for.
    """

    scenario: ScenarioValues
    objective: Objective
    steps: tuple[ProcedureStep, ...]
    trajectories: dict[str, Trajectory]
    kpis: dict[str, Kpis]
    elements: tuple[Element, ...] = ()
    tolerance: dict[str, float] = field(default_factory=dict)
    limit_check: LimitCheck = field(default_factory=lambda: LimitCheck(True, ()))
    policy_reward: float | None = None
    note: str = ""
    plant: str = DEFAULT_PLANT
    variants: tuple[Variant, ...] = ()
    default_variant: str | None = None
    end_min: int | None = None


def default_tolerance(elements: Sequence[Element]) -> dict[str, float]:
    """Half a percent of each element's range."""
    return {e.tag: DEFAULT_TOLERANCE_FRACTION * (e.hi - e.lo) for e in elements}


def _procedure(
    spec: EnvSpec,
    values: Mapping[str, float],
    steps: tuple[ProcedureStep, ...],
    tolerance: Mapping[str, float],
    trajectories: dict[str, Trajectory],
    policy_reward: float | None,
    note: str = "",
    variants: tuple[Variant, ...] = (),
    default_variant: str | None = None,
    end_min: int | None = None,
) -> Procedure:
    kpis = {k: compute_kpis(spec.objective, t) for k, t in trajectories.items()}
    return Procedure(
        scenario=ScenarioValues(spec.scenario.name, dict(values)),
        elements=spec.elements,
        objective=spec.objective,
        steps=steps,
        tolerance=dict(tolerance),
        trajectories=trajectories,
        kpis=kpis,
        limit_check=check_limits(trajectories, spec.plant),
        policy_reward=policy_reward,
        note=note,
        plant=spec.plant,
        variants=variants,
        default_variant=default_variant,
        end_min=end_min,
    )


def _merges(
    spec: EnvSpec,
    values: FloatArray,
    initial: FloatArray,
    tolerances: Sequence[Mapping[str, float]],
) -> list[tuple[ProcedureStep, ...]]:
    """Per tolerance, the moves of the per-minute ``values`` (T, k) from ``initial``, smaller
    changes merged, put on the operator's grid."""
    at_start = {e.tag: float(initial[j]) for j, e in enumerate(spec.elements)}
    return [
        on_grid(spec, extract_steps(values, initial, spec.elements, t)[0], at_start)
        for t in tolerances
    ]


def _variant(
    spec: EnvSpec,
    name: str,
    label: str,
    completed: Completed,
    rollout: BatchRollout,
    row: int,
    best: float,
    oracle_reward: float,
    default: bool = False,
) -> Variant:
    """The variant of the completed list replayed in ``rollout``'s ``row``."""
    traj = Trajectory.from_rollout("proposed", rollout, spec.elements, row=row)
    reward = float(rollout.total_reward[row])
    return Variant(
        name=name,
        label=label,
        steps=completed.steps,
        actions=len(completed.steps),
        kpis=compute_kpis(spec.objective, traj),
        trajectory=traj,
        end_min=completed.end_min,
        settled=completed.settled,
        of_best=reward / best if best > 0 else 1.0,
        of_oracle=reward / oracle_reward if oracle_reward > 0 else None,
        default=default,
        limit_check=check_limits({"proposed": traj}, spec.plant),
    )


def _chain_start(lists: Sequence[tuple[ProcedureStep, ...]]) -> tuple[ProcedureStep, ...]:
    """Where the search for shorter lists starts: the coarsest merge with at least
    ``CHAIN_FROM_MOVES`` moves (else the finest), thinned to its ``CHAIN_MAX_MOVES`` largest
    changes if it has more."""
    start = next((m for m in lists if len(m) >= CHAIN_FROM_MOVES), lists[-1])
    if len(start) > CHAIN_MAX_MOVES:
        keep = sorted(start, key=lambda s: -abs(s.change or 0.0))[:CHAIN_MAX_MOVES]
        start = tuple(s for s in start if s in keep)
    return start


def synthesize_procedure(
    spec: EnvSpec,
    params: Mapping[str, Any] | None,
    policy: BatchPolicy,
    oracle_result: OracleResult | None = None,
    tolerance: Mapping[str, float] | None = None,
    oracle_iterations: int = 40,
    merge_fractions: Sequence[float] = MERGE_FRACTIONS,
    variant: str = DEFAULT_VARIANT,
    search_variants: bool = True,
    oracle_cache: OracleCache | None = None,
    with_oracle: bool = True,
    keep_dominated: bool = True,
) -> Procedure:
    """Roll ``policy`` out on scenario ``params`` and build the operator's :class:`Procedure`.

    The policy, PID alone and the oracle (``oracle_result`` if given, else computed for the
    same spec and parameters, through ``oracle_cache`` if given) run once. Each of
    ``merge_fractions`` (of each element's range) merges smaller changes into the step before
    (``tolerance``, per tag in the element's unit, replaces them with one fixed tolerance);
    the values are put on what an operator reads
    (:func:`opsynth.agent.variants.resolution`: 0.001 MPaG, 0.1 %). Every merge, and
    with ``search_variants`` the shorter lists of :mod:`opsynth.agent.variants`, is completed
    with its switches and end state (:func:`opsynth.agent.steps.complete`) and replayed, all
    in one batch. The full variant is the merge with the most reward (``tolerance`` of the
    procedure is its tolerance); short and middle come from the Pareto set of actions against
    reward. The procedure's steps, "proposed" run and KPIs are those of ``variant`` (full if
    that one is not in the set; without ``keep_dominated``, the best of the variants that
    dominate it, if any: :func:`opsynth.agent.variants.shown`). Without ``with_oracle`` the
    oracle is not run: the procedure has no "oracle" run and its variants no ``of_oracle``
    (:func:`add_oracle` adds them later).
    """
    if variant not in VARIANT_NAMES:
        raise ValueError(f"variant must be one of {', '.join(VARIANT_NAMES)}, got {variant!r}")
    values = spec.scenario.definition().resolve(params)
    starts: StartStates = warm_up(spec.scenario.name, [values], spec.plant)
    closed = run_policy(spec, starts, policy)
    assert closed.values is not None
    policy_reward = float(closed.total_reward[0])
    initial = np.array([closed.signals[e.tag][0, 0] for e in spec.elements])
    at_start = {e.tag: float(initial[j]) for j, e in enumerate(spec.elements)}
    orc = None
    if with_oracle:
        orc = oracle_result or oracle(spec, starts, max_iter=oracle_iterations, cache=oracle_cache)
    fixed = {"pid": Trajectory.from_rollout("pid", run_pid(spec, starts), spec.elements)}
    if orc is not None:
        fixed["oracle"] = Trajectory.from_rollout("oracle", orc.rollout, spec.elements)
    if tolerance is not None:
        tolerances = [{**default_tolerance(spec.elements), **tolerance}]
    else:
        tolerances = [
            {e.tag: frac * (e.hi - e.lo) for e in spec.elements} for frac in merge_fractions
        ]
    if not tolerances:
        raise ValueError("merge_fractions must not be empty")
    lists = _merges(spec, closed.values[0], initial, tolerances)
    candidates = list(lists)
    if search_variants and any(lists):
        chain = shorter_moves(spec, starts, _chain_start(lists), at_start)
        short = [c for c in chain if len(c) <= POLISH_MAX_MOVES]
        candidates += chain + polish(spec, starts, short, at_start, rounds=POLISH_ROUNDS)
    unique = list(dict.fromkeys(candidates))
    completed, rollout = complete(spec, starts, unique)
    rewards = rollout.total_reward
    scored = [Scored(i, len(c.steps), float(rewards[i])) for i, c in enumerate(completed)]
    merged = [unique.index(m) for m in lists]
    full = max(merged, key=lambda i: (float(rewards[i]), -len(completed[i].steps)))
    picked = pick(scored, full) if search_variants else {"full": scored[full]}
    shown = shown_variant(picked, variant, keep_dominated)
    best = max(float(r) for r in rewards)
    oracle_reward = float(orc.total_reward[0]) if orc is not None else 0.0
    variants = [
        _variant(
            spec,
            name,
            LABELS[name],
            completed[sc.index],
            rollout,
            sc.index,
            best,
            oracle_reward,
            default=name == shown,
        )
        for name, sc in picked.items()
    ]
    chosen = next(v for v in variants if v.default)
    procedure = _procedure(
        spec,
        values,
        chosen.steps,
        tolerances[lists.index(unique[full])],
        {"proposed": chosen.trajectory, **fixed},
        policy_reward,
        variants=tuple(variants),
        default_variant=shown,
        end_min=chosen.end_min,
    )
    logger.info(
        "procedure for %s %s: %s (%s), reward %.3f (policy %.3f, PID %.3f, oracle %s)",
        spec.scenario.name,
        values,
        ", ".join(f"{v.name} {v.actions} actions {v.kpis.reward:.3f}" for v in variants),
        shown,
        procedure.kpis["proposed"].reward,
        policy_reward,
        procedure.kpis["pid"].reward,
        f"{orc.total_reward[0]:.3f}" if orc is not None else "later",
    )
    return procedure


def add_oracle(procedure: Procedure, orc: OracleResult) -> Procedure:
    """``procedure`` (built without the oracle) with the oracle's run ``orc`` beside it: its
    trajectory and KPIs, each variant's ``of_oracle`` and the limit check of every run. The
    steps, the proposed run and the variants' own figures are unchanged."""
    traj = Trajectory.from_rollout("oracle", orc.rollout, procedure.elements)
    oracle_reward = float(orc.total_reward[0])
    trajectories = {**procedure.trajectories, "oracle": traj}
    variants = tuple(
        replace(v, of_oracle=v.kpis.reward / oracle_reward if oracle_reward > 0 else None)
        for v in procedure.variants
    )
    return replace(
        procedure,
        trajectories=trajectories,
        kpis={**procedure.kpis, "oracle": compute_kpis(procedure.objective, traj)},
        limit_check=check_limits(trajectories, procedure.plant),
        variants=variants,
    )


ORACLE_VARIANT = "oracle"
ORACLE_LABEL = "Open-loop optimum (the oracle's steps)"


def add_oracle_variant(
    spec: EnvSpec,
    procedure: Procedure,
    orc: OracleResult,
    merge_fractions: Sequence[float] = MERGE_FRACTIONS,
    starts: StartStates | None = None,
) -> Procedure:
    """``procedure`` (with its oracle, :func:`add_oracle`) with the oracle's own values as
    steps too, when they beat every variant: the variant ``oracle``, appended. Its values
    are merged and put on the operator's grid as a policy's are (each of ``merge_fractions``,
    the one with the most reward kept), completed with their switches and end state and
    replayed. The procedure's steps and shown variant do not change; ``of_best`` of every
    variant is then against the best of all. A procedure with no variants (to change
    nothing) is returned as it is. ``starts``: the procedure's start state, if the caller has
    it (else warmed up again).

    On the whole plant one PPO update in a minute often does no better than PID alone, while
    the oracle, which follows the answer, finds a procedure for the same scenario: the
    operator gets its steps as soon as it has run."""
    if not procedure.variants:
        return procedure
    if starts is None:
        values = dict(procedure.scenario.params)
        starts = warm_up(spec.scenario.name, [values], spec.plant)
    initial = np.array([orc.rollout.signals[e.tag][0, 0] for e in spec.elements])
    tolerances = [{e.tag: f * (e.hi - e.lo) for e in spec.elements} for f in merge_fractions]
    lists = _merges(spec, orc.values[0], initial, tolerances)
    unique = list(dict.fromkeys(m for m in lists if m))
    if not unique:
        return procedure
    completed, rollout = complete(spec, starts, unique)
    rewards = rollout.total_reward
    finite = [j for j in range(len(unique)) if np.isfinite(rewards[j])]
    if not finite:
        return procedure
    i = max(finite, key=lambda j: (float(rewards[j]), -len(completed[j].steps)))
    reward = float(rewards[i])
    shown = [v.kpis.reward for v in procedure.variants if np.isfinite(v.kpis.reward)]
    if shown and reward <= max(shown):
        return procedure
    oracle_reward = float(orc.total_reward[0])
    found = _variant(
        spec, ORACLE_VARIANT, ORACLE_LABEL, completed[i], rollout, i, reward, oracle_reward
    )
    variants = tuple(
        replace(v, of_best=v.kpis.reward / reward if reward > 0 else 1.0)
        for v in procedure.variants
    )
    logger.info(
        "oracle variant for %s: %d actions, reward %.3f (shown %.3f)",
        spec.scenario.name,
        found.actions,
        reward,
        procedure.kpis["proposed"].reward,
    )
    return replace(procedure, variants=(*variants, found))


def hold_procedure(
    spec: EnvSpec,
    params: Mapping[str, Any] | None,
    oracle_result: OracleResult | None = None,
    oracle_iterations: int = 40,
    note: str = HOLD_NOTE,
    oracle_cache: OracleCache | None = None,
    with_oracle: bool = True,
) -> Procedure:
    """The procedure "change nothing": no steps, the plant under PID alone as "proposed",
    with the oracle on ``spec``'s elements beside it (how much better any procedure could
    do); without ``with_oracle`` it has none (:func:`add_oracle` adds it later)."""
    values = spec.scenario.definition().resolve(params)
    starts = warm_up(spec.scenario.name, [values], spec.plant)
    pid = Trajectory.from_rollout("pid", run_pid(spec, starts), spec.elements)
    trajectories = {"proposed": replace(pid, label="proposed"), "pid": pid}
    if with_oracle:
        orc = oracle_result or oracle(spec, starts, max_iter=oracle_iterations, cache=oracle_cache)
        trajectories["oracle"] = Trajectory.from_rollout("oracle", orc.rollout, spec.elements)
    return _procedure(spec, values, (), default_tolerance(spec.elements), trajectories, None, note)
